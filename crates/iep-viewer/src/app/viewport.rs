//! The three views in the window: rendering them (colours from the colouring thread), laying
//! them out with their titles, picking a vertex, and the camera's mouse input.

use super::*;

impl ViewerApp {
    // --- GPU -------------------------------------------------------------------------------

    /// Brings the views to `size` pixels and re-renders what changed.
    fn render(&mut self, size: (u32, u32)) {
        let state = &self.gpu.state;
        if self.gpu.views.resize(&state.device, size.0, size.1) {
            let mut egui_renderer = state.renderer.write();
            for (role, &id) in self.gpu.textures.iter() {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    &state.device,
                    self.gpu.views.target(role).display_view(),
                    wgpu::FilterMode::Linear,
                    id,
                );
            }
            self.view.redraw = true;
        }
        for role in Role::ALL {
            if !std::mem::take(&mut self.view.outdated[role]) {
                continue;
            }
            // The new mesh at once, in the colours it had (plain where the count changed); its
            // map's colours come from the colouring thread (plain ones at once).
            let map = self.view.maps[role];
            if map == ColourMap::Plain {
                self.view.colourings[role] = Some(self.scene.colouring(map, role));
            } else if self.scene.mesh(role).is_some() {
                self.colourer.ask(role, map, &self.scene);
            }
            self.upload(role);
        }
        for (role, colouring) in self.colourer.answers() {
            self.view.colourings[role] = Some(colouring);
            self.upload(role);
        }
        if self.view.redraw {
            let state = &self.gpu.state;
            let start = Instant::now();
            self.gpu.views.draw(
                &self.gpu.renderer,
                &state.device,
                &state.queue,
                &self.view.camera,
                self.view.wireframe,
            );
            self.transfer.timings.draw = Some(start.elapsed());
            self.view.redraw = false;
        }
    }

    /// Uploads `role`'s mesh with its colours, plain where they are for another vertex count.
    fn upload(&mut self, role: Role) {
        let state = &self.gpu.state;
        let drawn = self.scene.drawn(role, self.transfer.axes);
        let mesh = drawn.as_deref();
        let colours: Option<Vec<[f32; 3]>> = mesh.map(|m| match &self.view.colourings[role] {
            Some(c) if c.colours.len() == m.vertex_count() => c.colours.clone(),
            _ => vec![crate::colormap::PLAIN; m.vertex_count()],
        });
        let shown = mesh.zip(colours.as_deref());
        self.gpu
            .views
            .set_mesh(&state.device, &state.queue, role, shown);
        self.view.redraw = true;
    }

    // --- UI --------------------------------------------------------------------------------

    pub(super) fn views_ui(&mut self, ui: &mut egui::Ui) -> PerRole<egui::Rect> {
        let available = ui.available_size();
        let title_height = 18.0;
        let width = (available.x / 3.0 - 6.0).max(16.0);
        let height = (available.y - title_height - 8.0).max(16.0);
        let ppp = ui.ctx().pixels_per_point();
        self.render(((width * ppp) as u32, (height * ppp) as u32));
        let mut rects = PerRole::from_fn(|_| egui::Rect::NOTHING);
        ui.horizontal(|ui| {
            for role in Role::ALL {
                ui.vertical(|ui| {
                    ui.horizontal(|ui| {
                        ui.label(role.title());
                        if let Some(text) = self.picked(role) {
                            ui.small(text);
                        }
                    });
                    let image = egui::Image::from_texture((
                        self.gpu.textures[role],
                        egui::vec2(width, height),
                    ))
                    .alt_text(role.title())
                    .sense(egui::Sense::click_and_drag());
                    let response = ui.add(image);
                    rects[role] = response.rect;
                    self.camera_input(ui, &response, height);
                    if response.clicked() {
                        self.pick_vertex(role, &response);
                    }
                    if role == Role::Result && self.scene.result.is_none() {
                        let why = match (&self.transfer.route, &self.transfer.model) {
                            (Route::Model, ModelState::Missing(why)) => why.as_str(),
                            _ => "computing …",
                        };
                        ui.painter().text(
                            response.rect.center(),
                            egui::Align2::CENTER_CENTER,
                            why,
                            egui::FontId::proportional(14.0),
                            egui::Color32::LIGHT_GRAY,
                        );
                    }
                });
            }
        });
        rects
    }

    /// Picks the vertex under the click on `role`'s view (none where the click missed).
    fn pick_vertex(&mut self, role: Role, response: &egui::Response) {
        let drawn = self.scene.drawn(role, self.transfer.axes);
        let (Some(at), Some(mesh)) = (response.interact_pointer_pos(), drawn) else {
            return;
        };
        let rect = response.rect;
        let ndc = glam::Vec2::new(
            (at.x - rect.left()) / rect.width() * 2.0 - 1.0,
            1.0 - (at.y - rect.top()) / rect.height() * 2.0,
        );
        // Within 8 pixels, in the view's normalised units (2 across its height).
        let radius = 16.0 / rect.height().max(1.0);
        self.view.picked[role] = self.view.camera.pick(
            rect.width() / rect.height().max(1.0),
            mesh.positions(),
            ndc,
            radius,
        );
    }

    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response, height: f32) {
        let delta = response.drag_delta();
        if response.dragged_by(egui::PointerButton::Primary) && delta != egui::Vec2::ZERO {
            self.view.camera.orbit(delta.x, delta.y);
            self.view.redraw = true;
        }
        if (response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle))
            && delta != egui::Vec2::ZERO
        {
            self.view.camera.pan(delta.x, delta.y, height);
            self.view.redraw = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.view.camera.zoom(scroll / 50.0);
                self.view.redraw = true;
            }
        }
        if response.double_clicked() {
            self.fit();
        }
    }
}
