//! The side panel: the meshes, the method and model, the pose controls, the colour maps with
//! their legends, export, and the timings.

use super::widgets::{legend_ui, path_row};
use super::*;
use crate::camera::Preset;

/// What an edit or a click in the side panel asks for. The panel only reads the state and
/// draws; the frame carries these out afterwards with [`ViewerApp::apply`], so that every
/// change of state happens in one place and drawing never does I/O.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Action {
    /// Hide the error.
    DismissError,
    /// New pose controls: ask for a new result.
    SetControls(Controls),
    /// Refine the model's results, or not: ask for a new result.
    SetRefine(bool),
    /// Use another method for the pair.
    ChooseMethod(Route),
    /// Show a view with another colour map.
    SetMap(Role, ColourMap),
    /// Draw the wireframe, or not.
    SetWireframe(bool),
    /// Turn the camera about the vertical, or stop.
    SetTurntable(bool),
    /// Look from a preset direction.
    LookFrom(Preset),
    /// Swap a and b.
    Swap,
    /// Frame the meshes.
    Fit,
    /// A path typed into a field.
    SetPath(PathField, String),
    /// Open a file dialog.
    Pick(Purpose),
    /// Write the result to the export path.
    ExportResult,
    /// Write the views to the screenshot path.
    SaveScreenshot,
    /// Play the motion, or pause it.
    SetPlaying(bool),
    /// Loop the motion, or stop at its end.
    SetLooping(bool),
    /// The motion's frames a second.
    SetFps(f32),
    /// Show this frame of the motion as a.
    ShowFrame(usize),
    /// Retarget the whole motion onto b and write it to the motion export folder.
    ExportMotion,
}

/// The panel's path fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum PathField {
    Result,
    Screenshot,
    MotionExport,
}

impl ViewerApp {
    /// Draws the side panel from the state; returns what its edits and clicks asked for.
    pub(super) fn side_panel(&self, ui: &mut egui::Ui) -> Vec<Action> {
        let mut actions = Vec::new();
        if let Some(error) = &self.status.error {
            // Plain words: the default fonts have no warning sign (it would show as a box).
            ui.colored_label(
                egui::Color32::from_rgb(230, 80, 80),
                format!("error: {error}"),
            );
            if ui.button("dismiss").clicked() {
                actions.push(Action::DismissError);
            }
            ui.separator();
        }
        if self.motion.is_some() {
            self.timeline_ui(ui, &mut actions);
            path_row(
                ui,
                "motion export folder",
                (PathField::MotionExport, &self.files.motion_export_path),
                ("export motion", Action::Pick(Purpose::MotionExport)),
                Action::ExportMotion,
                &mut actions,
            );
            self.export_ui(ui);
            ui.separator();
        }
        self.model_ui(ui);
        ui.separator();
        self.method_ui(ui, &mut actions);
        ui.separator();
        self.controls_ui(ui, &mut actions);
        ui.separator();
        self.maps_ui(ui, &mut actions);
        ui.separator();
        self.view_ui(ui, &mut actions);
        ui.separator();
        self.files_ui(ui, &mut actions);
        ui.separator();
        ui.small(self.timings(ui.ctx()));
        actions
    }

    fn model_ui(&self, ui: &mut egui::Ui) {
        ui.heading("Model");
        match &self.transfer.model {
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
    }

    fn method_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        ui.heading("Method");
        let shared = self.scene.route(Method::Geometric);
        let mut chosen = self.transfer.route;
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
            let mut refine = self.transfer.refine;
            let checkbox = ui
                .add_enabled(
                    chosen == Route::Model,
                    egui::Checkbox::new(&mut refine, "refine"),
                )
                .on_hover_text(
                    "fit a's code to a's surface and restore b's body (b's own edges, turned as \
                     the model's result is); at rest, also register onto a's surface, as `iep \
                     transfer` does. Off: the network's raw result",
                );
            if checkbox.changed() {
                actions.push(Action::SetRefine(refine));
            }
        });
        if chosen != self.transfer.route {
            actions.push(Action::ChooseMethod(chosen));
        }
    }

    fn controls_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        let route = self.transfer.route;
        let model_ready = matches!(self.transfer.model, ModelState::Ready { .. })
            && self.transfer.codes.is_some();
        let (heading, blend_text, blend_hover) = match route {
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
        let mut controls = self.transfer.controls.clone();
        let mut changed = false;
        ui.add_enabled_ui(route == Route::Geometric || model_ready, |ui| {
            changed |= ui
                .add(egui::Slider::new(&mut controls.blend, Controls::BLEND_RANGE).text(blend_text))
                .on_hover_text(blend_hover)
                .changed();
            ui.add_enabled_ui(route == Route::Model, |ui| {
                for (k, value) in controls.pca.iter_mut().enumerate() {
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
                    controls = Controls::reset(controls.pca.len());
                    changed = true;
                }
            });
        });
        if changed {
            actions.push(Action::SetControls(controls));
        }
    }

    fn maps_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        ui.heading("Colour maps");
        for role in Role::ALL {
            let mut map = self.view.maps[role];
            egui::ComboBox::new(("map", role as usize), role.title())
                .selected_text(map.name())
                .show_ui(ui, |ui| {
                    for option in ColourMap::ALL {
                        ui.selectable_value(&mut map, option, option.name());
                    }
                });
            if map != self.view.maps[role] {
                actions.push(Action::SetMap(role, map));
            }
            if let Some(c) = &self.view.colourings[role] {
                if let Some(note) = &c.note {
                    ui.small(note.as_str());
                }
                if let Some(legend) = &c.legend {
                    legend_ui(ui, legend);
                }
            }
        }
    }

    fn view_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        ui.heading("View");
        ui.horizontal(|ui| {
            let mut wireframe = self.view.wireframe;
            if ui.checkbox(&mut wireframe, "wireframe").changed() {
                actions.push(Action::SetWireframe(wireframe));
            }
            if ui.button("fit").clicked() {
                actions.push(Action::Fit);
            }
            let mut turntable = self.view.turntable;
            if ui.checkbox(&mut turntable, "turntable").changed() {
                actions.push(Action::SetTurntable(turntable));
            }
        });
        ui.horizontal(|ui| {
            for preset in Preset::ALL {
                if ui.button(preset.name()).clicked() {
                    actions.push(Action::LookFrom(preset));
                }
            }
        });
        ui.small("click a view to pick a vertex");
    }

    fn files_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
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
        path_row(
            ui,
            "result file",
            (PathField::Result, &self.files.export_path),
            ("export result", Action::Pick(Purpose::ExportResult)),
            Action::ExportResult,
            actions,
        );
        path_row(
            ui,
            "screenshot file",
            (PathField::Screenshot, &self.files.screenshot_path),
            ("screenshot", Action::Pick(Purpose::Screenshot)),
            Action::SaveScreenshot,
            actions,
        );
        if let Some(message) = &self.status.message {
            ui.small(message.as_str());
        }
    }

    /// Carries out what the panel asked for, in order.
    pub(super) fn apply(&mut self, ctx: &egui::Context, actions: Vec<Action>) {
        for action in actions {
            match action {
                Action::DismissError => self.status.error = None,
                Action::SetControls(controls) => {
                    self.transfer.controls = controls;
                    self.controls_changed();
                }
                Action::SetRefine(refine) => {
                    self.transfer.refine = refine;
                    self.controls_changed();
                }
                Action::ChooseMethod(method) => self.choose_method(method),
                Action::SetMap(role, map) => {
                    self.view.maps[role] = map;
                    self.view.outdate(role);
                }
                Action::SetWireframe(on) => {
                    self.view.wireframe = on;
                    self.view.redraw = true;
                }
                Action::SetTurntable(on) => self.view.turntable = on,
                Action::LookFrom(preset) => {
                    self.view.camera.look_from(preset);
                    self.view.redraw = true;
                }
                Action::Swap => {
                    self.motion = None; // a frame becomes b: the motion ends
                    self.scene.swap();
                    self.new_pair();
                }
                Action::Fit => self.fit(),
                Action::SetPath(field, path) => *self.files.path_mut(field) = path,
                Action::Pick(purpose) => self.pick(purpose),
                Action::ExportResult => self.export_result(),
                Action::SaveScreenshot => self.save_screenshot(),
                Action::SetPlaying(on) => self.set_playing(on),
                Action::SetLooping(on) => {
                    if let Some(motion) = &mut self.motion {
                        motion.looping = on;
                    }
                }
                Action::SetFps(fps) => {
                    if let Some(motion) = &mut self.motion {
                        motion.fps = fps;
                    }
                }
                Action::ShowFrame(frame) => self.show_frame(frame),
                Action::ExportMotion => self.export_motion(ctx),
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
            ms(self.transfer.timings.draw),
            ms(self.transfer.timings.transfer),
            ms(self.transfer.timings.latency)
        )
    }
}
