//! The side panel: the meshes, the method and model, the pose controls, the colour maps with
//! their legends, export, and the timings.

use super::*;

/// A labelled path field with its action button and a "…" button for the file dialog; returns
/// whether each button was clicked.
fn path_row(ui: &mut egui::Ui, label: &str, path: &mut String, action: &str) -> (bool, bool) {
    let label = ui.small(label);
    ui.horizontal(|ui| {
        ui.text_edit_singleline(path).labelled_by(label.id);
        (ui.button(action).clicked(), ui.button("…").clicked())
    })
    .inner
}

/// A legend: a viridis bar with its ends, or named swatches.
fn legend_ui(ui: &mut egui::Ui, legend: &Legend) {
    let swatch = |c: [f32; 3]| {
        egui::Color32::from_rgb(
            (c[0] * 255.0) as u8,
            (c[1] * 255.0) as u8,
            (c[2] * 255.0) as u8,
        )
    };
    match legend {
        Legend::Scale { title, min, max } => {
            ui.small(title.as_str());
            let (rect, _) = ui.allocate_exact_size(egui::vec2(200.0, 10.0), egui::Sense::hover());
            let steps = 32;
            for s in 0..steps {
                let t0 = s as f32 / steps as f32;
                let x0 = rect.left() + rect.width() * t0;
                let x1 = rect.left() + rect.width() * (s + 1) as f32 / steps as f32;
                let r = egui::Rect::from_x_y_ranges(x0..=x1, rect.y_range());
                ui.painter()
                    .rect_filled(r, 0.0, swatch(crate::colormap::viridis(t0)));
            }
            ui.small(format!("{min:.4} … {max:.4}"));
        }
        Legend::Categories { title, entries } => {
            ui.small(title.as_str());
            for (name, colour) in entries {
                ui.horizontal(|ui| {
                    let (rect, _) =
                        ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
                    ui.painter().rect_filled(rect, 2.0, swatch(*colour));
                    ui.small(name.as_str());
                });
            }
        }
    }
}

/// What a click in the side panel asks for. The panel only draws and edits plain state; the
/// frame carries these out afterwards with [`ViewerApp::apply`], so drawing never does I/O.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Action {
    /// The controls changed: ask for a new result.
    Transfer,
    /// Use another method for the pair.
    ChooseMethod(Route),
    /// Swap a and b.
    Swap,
    /// Frame the meshes.
    Fit,
    /// Open a file dialog.
    Pick(Purpose),
    /// Write the result to the export path.
    ExportResult,
    /// Write the views to the screenshot path.
    SaveScreenshot,
    /// Show this frame of the motion as a.
    ShowFrame(usize),
    /// Retarget the whole motion onto b and write it to the motion export folder.
    ExportMotion,
}

impl ViewerApp {
    /// Draws the side panel; returns what its clicks asked for.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) -> Vec<Action> {
        let mut actions = Vec::new();
        if let Some(error) = self.status.error.clone() {
            // Plain words: the default fonts have no warning sign (it would show as a box).
            ui.colored_label(
                egui::Color32::from_rgb(230, 80, 80),
                format!("error: {error}"),
            );
            if ui.button("dismiss").clicked() {
                self.status.error = None;
            }
            ui.separator();
        }
        if let Some(frame) = self.timeline_ui(ui) {
            actions.push(Action::ShowFrame(frame));
        }
        if self.motion.is_some() {
            let (export, pick) = path_row(
                ui,
                "motion export folder",
                &mut self.motion_export_path,
                "export motion",
            );
            if export {
                actions.push(Action::ExportMotion);
            }
            if pick {
                actions.push(Action::Pick(Purpose::MotionExport));
            }
            self.export_ui(ui);
            ui.separator();
        }
        ui.heading("Model");
        match &self.model {
            ModelState::Missing(why) => {
                ui.label(why);
            }
            ModelState::Loading(path) => {
                ui.label(format!("loading {} …", path.display()));
            }
            ModelState::Ready { metadata, path } => {
                ui.label(format!(
                    "{} (pose code {})",
                    path.file_name().unwrap_or_default().to_string_lossy(),
                    metadata.pose_dim
                ));
            }
        }
        ui.separator();
        ui.heading("Method");
        let shared = self.scene.route(Method::Geometric);
        let mut chosen = self.method;
        ui.add_enabled_ui(shared.is_ok(), |ui| {
            ui.radio_value(&mut chosen, Route::Geometric, Route::Geometric.name())
                .on_hover_text("ARAP through vertex correspondence: b's own edges, a's rotations")
                .on_disabled_hover_text(
                    shared
                        .as_ref()
                        .err()
                        .map_or(String::new(), ToString::to_string),
                );
        });
        ui.horizontal(|ui| {
            ui.radio_value(&mut chosen, Route::Model, Route::Model.name());
            let refine = ui
                .add_enabled(
                    chosen == Route::Model,
                    egui::Checkbox::new(&mut self.refine, "refine"),
                )
                .on_hover_text("restore b's body: b's own edges, turned as the model's result is");
            if refine.changed() {
                actions.push(Action::Transfer);
            }
        });
        if chosen != self.method {
            actions.push(Action::ChooseMethod(chosen));
        }
        ui.separator();
        let model_ready = matches!(self.model, ModelState::Ready { .. }) && self.codes.is_some();
        let (heading, blend_text, blend_hover) = match self.method {
            Route::Geometric => (
                "Pose",
                "blend rotations b to a",
                "each vertex's rotation from identity (0: b as it is) to a's (1); outside \
                 [0, 1] extrapolates",
            ),
            Route::Model => (
                "Pose code",
                "blend b to a",
                "0: b's own pose code, 1: a's; outside [0, 1] extrapolates",
            ),
        };
        ui.heading(heading);
        let mut changed = false;
        ui.add_enabled_ui(self.method == Route::Geometric || model_ready, |ui| {
            changed |= ui
                .add(
                    egui::Slider::new(&mut self.controls.blend, Controls::BLEND_RANGE)
                        .text(blend_text),
                )
                .on_hover_text(blend_hover)
                .changed();
            ui.add_enabled_ui(self.method == Route::Model, |ui| {
                for (k, value) in self.controls.pca.iter_mut().enumerate() {
                    changed |= ui
                        .add(
                            egui::Slider::new(value, Controls::PCA_RANGE)
                                .text(format!("PC {} (σ)", k + 1)),
                        )
                        .on_disabled_hover_text("the model's latent directions")
                        .changed();
                }
            });
            ui.horizontal(|ui| {
                if ui.button("swap a and b").clicked() {
                    actions.push(Action::Swap);
                }
                if ui.button("reset").clicked() {
                    self.controls = Controls::reset(self.controls.pca.len());
                    changed = true;
                }
            });
        });
        if changed {
            actions.push(Action::Transfer);
        }
        ui.separator();
        ui.heading("Colour maps");
        for role in Role::ALL {
            let before = self.maps[role];
            egui::ComboBox::new(("map", role as usize), role.title())
                .selected_text(self.maps[role].name())
                .show_ui(ui, |ui| {
                    for map in ColourMap::ALL {
                        ui.selectable_value(&mut self.maps[role], map, map.name());
                    }
                });
            if self.maps[role] != before {
                self.colourings[role] = None;
            }
            if let Some(c) = &self.colourings[role] {
                if let Some(note) = &c.note {
                    ui.small(note.as_str());
                }
                if let Some(legend) = &c.legend {
                    legend_ui(ui, legend);
                }
            }
        }
        ui.separator();
        ui.heading("View");
        ui.horizontal(|ui| {
            if ui.checkbox(&mut self.wireframe, "wireframe").changed() {
                self.redraw = true;
            }
            if ui.button("fit").clicked() {
                actions.push(Action::Fit);
            }
            ui.checkbox(&mut self.turntable, "turntable");
        });
        ui.horizontal(|ui| {
            for preset in crate::camera::Preset::ALL {
                if ui.button(preset.name()).clicked() {
                    self.camera.look_from(preset);
                    self.redraw = true;
                }
            }
        });
        ui.small("click a view to pick a vertex");
        ui.separator();
        ui.heading("Files");
        ui.horizontal(|ui| {
            for (label, purpose) in [
                ("open a…", Purpose::Open(Role::Pose)),
                ("motion…", Purpose::OpenMotion),
                ("open b…", Purpose::Open(Role::Shape)),
                ("model…", Purpose::Model),
            ] {
                if ui.button(label).clicked() {
                    actions.push(Action::Pick(purpose));
                }
            }
        });
        let (export, pick_export) =
            path_row(ui, "result file", &mut self.export_path, "export result");
        if export {
            actions.push(Action::ExportResult);
        }
        if pick_export {
            actions.push(Action::Pick(Purpose::ExportResult));
        }
        let (shot, pick_shot) = path_row(
            ui,
            "screenshot file",
            &mut self.screenshot_path,
            "screenshot",
        );
        if shot {
            actions.push(Action::SaveScreenshot);
        }
        if pick_shot {
            actions.push(Action::Pick(Purpose::Screenshot));
        }
        if let Some(message) = &self.status.message {
            ui.small(message.as_str());
        }
        ui.separator();
        ui.small(self.timings(ui.ctx()));
        actions
    }

    /// Carries out what the panel asked for, in order.
    pub(super) fn apply(&mut self, ctx: &egui::Context, actions: Vec<Action>) {
        for action in actions {
            match action {
                Action::Transfer => {
                    self.forget_frames();
                    self.request_result();
                }
                Action::ShowFrame(frame) => self.show_frame(frame),
                Action::ExportMotion => self.export_motion(ctx),
                Action::ChooseMethod(method) => self.choose_method(method),
                Action::Swap => {
                    self.motion = None; // a frame becomes b: the motion ends
                    self.scene.swap();
                    self.new_pair();
                }
                Action::Fit => self.fit(),
                Action::Pick(purpose) => self.pick(purpose),
                Action::ExportResult => self.export_result(),
                Action::SaveScreenshot => self.save_screenshot(),
            }
        }
    }

    /// The last frame's time, our views' draw, the transfer (model or solver) and the slider-to-result
    /// latency.
    pub(super) fn timings(&self, ctx: &egui::Context) -> String {
        let ms = |d: Option<Duration>| {
            d.map_or("–".to_string(), |d| {
                format!("{:.1} ms", d.as_secs_f64() * 1e3)
            })
        };
        format!(
            "frame {:.1} ms · views {} · transfer {} · slider to result {}",
            ctx.input(|i| i.unstable_dt) * 1e3,
            ms(self.timings.draw),
            ms(self.timings.transfer),
            ms(self.timings.latency)
        )
    }
}
