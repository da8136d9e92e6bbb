//! The window: three linked views, the method selector and the pose controls, colour maps with
//! legends, files in and out. All state lives in [`ViewerApp`]; transfers run on the
//! [`Worker`].

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use eframe::egui;
use eframe::egui_wgpu::RenderState;
use iep_geom::Mesh;
use iep_infer::{Device, Metadata};

use crate::camera::OrbitCamera;
use crate::colormap::Legend;
use crate::inference::{Codes, Job, Reply, Request, Worker};
use crate::render::Renderer;
use crate::scene::{ColourMap, Colouring, Controls, Loaded, Method, Role, Scene};
use crate::views::Views;

/// The views' aspect ratio before the first layout (about that of a 1400 × 720 window).
const VIEW_ASPECT: f32 = 0.47;

/// How the viewer starts.
#[derive(Debug, Clone)]
pub struct Options {
    /// The pose source a.
    pub pose: PathBuf,
    /// The shape source b.
    pub shape: PathBuf,
    /// The model, if any.
    pub model: Option<PathBuf>,
    /// The method asked for; `None`: geometric where a and b share faces, the model otherwise.
    pub method: Option<Method>,
    /// Refine the model's results by the geometric transfer onto b (b's edges, the result's
    /// pose).
    pub refine: bool,
    /// Where inference runs.
    pub device: Device,
    /// Save a screenshot of the whole window here once the result is shown, then close.
    pub window_screenshot: Option<PathBuf>,
}

/// The model's state.
enum ModelState {
    /// None loaded, and why.
    Missing(String),
    /// Loading this file.
    Loading(PathBuf),
    /// Ready.
    Ready {
        metadata: Box<Metadata>,
        path: PathBuf,
    },
}

/// What a file dialog was opened for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Purpose {
    Open(Role),
    Model,
    ExportResult,
    Screenshot,
}

/// The GPU side of the window.
struct Gpu {
    state: RenderState,
    renderer: Renderer,
    views: Views,
    textures: [egui::TextureId; 3],
}

/// The viewer.
pub struct ViewerApp {
    scene: Scene,
    camera: OrbitCamera,
    maps: [ColourMap; 3],
    colourings: [Option<Colouring>; 3],
    wireframe: bool,
    controls: Controls,
    /// The method in use for the current pair.
    method: Method,
    /// The method the user asked for, kept across pairs (`None`: the pair's default).
    preferred: Option<Method>,
    /// Refine the model's results by the geometric transfer onto b.
    refine: bool,
    model: ModelState,
    codes: Option<Codes>,
    generation: u64,
    next_id: u64,
    shown_id: u64,
    sent: Vec<(u64, Instant)>,
    latency: Option<Duration>,
    transfer_time: Option<Duration>,
    draw_time: Option<Duration>,
    worker: Worker,
    gpu: Gpu,
    redraw: bool,
    error: Option<String>,
    message: Option<String>,
    export_path: String,
    screenshot_path: String,
    dialog: Option<Receiver<(Purpose, Option<PathBuf>)>>,
    window_screenshot: Option<PathBuf>,
    screenshot_requested: bool,
    measure: Measure,
}

/// Frames measured by `--window-screenshot` before it captures.
const MEASURED_FRAMES: u32 = 30;

/// `--window-screenshot`'s frame count and summed frame times.
#[derive(Default)]
struct Measure {
    frames: u32,
    seconds: f32,
}

impl ViewerApp {
    /// Builds the viewer in eframe's creation context (wgpu renderer required).
    pub fn new(cc: &eframe::CreationContext<'_>, options: Options) -> Result<Self, String> {
        let state = cc
            .wgpu_render_state
            .clone()
            .ok_or("the viewer needs eframe's wgpu renderer")?;
        let pose = Loaded::read(&options.pose)?;
        let shape = Loaded::read(&options.shape)?;
        let scene = Scene {
            pose,
            shape,
            result: None,
        };
        let (min, max) = scene.bounds();
        let renderer = Renderer::new(&state.device);
        let views = Views::new(&state.device, 320, 480);
        let textures = {
            let mut egui_renderer = state.renderer.write();
            Role::ALL.map(|role| {
                egui_renderer.register_native_texture(
                    &state.device,
                    views.target(role).display_view(),
                    wgpu::FilterMode::Linear,
                )
            })
        };
        let ctx = cc.egui_ctx.clone();
        let worker = Worker::spawn(options.device, move || ctx.request_repaint());
        let model = match options.model {
            Some(path) => {
                worker.send(Job::Model(path.clone()));
                ModelState::Loading(path)
            }
            None => ModelState::Missing(
                "no model: assets/model.pt is missing; open one (Model…) or drop a .pt file".into(),
            ),
        };
        let mut app = ViewerApp {
            scene,
            camera: OrbitCamera::fit(min, max, VIEW_ASPECT),
            maps: [ColourMap::Plain; 3],
            colourings: [None, None, None],
            wireframe: false,
            controls: Controls::reset(0),
            method: Method::Model,
            preferred: options.method,
            refine: options.refine,
            model,
            codes: None,
            generation: 0,
            next_id: 0,
            shown_id: 0,
            sent: Vec::new(),
            latency: None,
            transfer_time: None,
            draw_time: None,
            worker,
            gpu: Gpu {
                state,
                renderer,
                views,
                textures,
            },
            redraw: true,
            error: None,
            message: None,
            export_path: "result.obj".into(),
            screenshot_path: "iep-screenshot.png".into(),
            dialog: None,
            window_screenshot: options.window_screenshot,
            screenshot_requested: false,
            measure: Measure::default(),
        };
        app.new_pair();
        Ok(app)
    }

    // --- state changes ---------------------------------------------------------------------

    /// The pair changed: drop the result, choose the method for it, and ask the worker for
    /// the new codes (and, with the geometric method, the result).
    fn new_pair(&mut self) {
        self.generation += 1;
        self.codes = None;
        self.scene.result = None;
        self.colourings = [None, None, None];
        let shared = self.scene.shared_faces();
        if let (Some(Method::Geometric), Err(why)) = (self.preferred, &shared) {
            self.message = Some(format!("the geometric method needs shared faces ({why})"));
        }
        self.method = match (self.preferred, shared) {
            (Some(Method::Model), _) | (_, Err(_)) => Method::Model,
            (Some(Method::Geometric) | None, Ok(())) => Method::Geometric,
        };
        self.worker.send(Job::Pair {
            generation: self.generation,
            pose: self.scene.pose.mesh.clone(),
            shape: self.scene.shape.mesh.clone(),
        });
        self.request_result();
    }

    /// Asks for the result of the current method and controls.
    fn request_result(&mut self) {
        let request = match self.method {
            Method::Geometric => Request::Geometric {
                blend: self.controls.blend,
            },
            Method::Model => {
                let (Some(codes), ModelState::Ready { metadata, .. }) = (&self.codes, &self.model)
                else {
                    return;
                };
                Request::Model {
                    code: self
                        .controls
                        .code(&codes.pose, &codes.shape, &metadata.pose_pca),
                    refine: self.refine,
                }
            }
        };
        self.next_id += 1;
        self.sent.push((self.next_id, Instant::now()));
        self.worker.send(Job::Result {
            generation: self.generation,
            id: self.next_id,
            request,
        });
    }

    /// The user chose a method.
    fn choose_method(&mut self, method: Method) {
        self.preferred = Some(method);
        self.method = method;
        self.scene.result = None;
        self.colourings[2] = None;
        self.request_result();
    }

    fn open_mesh(&mut self, role: Role, path: &Path) {
        match Loaded::read(path) {
            Ok(loaded) => {
                match role {
                    Role::Pose => self.scene.pose = loaded,
                    _ => self.scene.shape = loaded,
                }
                self.fit();
                self.new_pair();
                self.message = Some(format!("opened {}", path.display()));
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn open_model(&mut self, path: &Path) {
        self.worker.send(Job::Model(path.to_path_buf()));
        if !matches!(self.model, ModelState::Ready { .. }) {
            self.model = ModelState::Loading(path.to_path_buf());
        }
        self.message = Some(format!("loading {}", path.display()));
    }

    fn fit(&mut self) {
        let (min, max) = self.scene.bounds();
        let (w, h) = self.gpu.views.size();
        self.camera = OrbitCamera::fit(min, max, w as f32 / h as f32);
        self.redraw = true;
    }

    fn handle_replies(&mut self) {
        while let Some(reply) = self.worker.try_recv() {
            match reply {
                Reply::Model(Ok((metadata, path))) => {
                    self.controls = Controls::reset(metadata.pose_pca.std.len());
                    self.message = Some(format!("model {}", path.display()));
                    self.model = ModelState::Ready {
                        metadata: Box::new(metadata),
                        path,
                    };
                }
                Reply::Model(Err(e)) => {
                    if let ModelState::Loading(path) = &self.model {
                        self.model = ModelState::Missing(format!("{}: unusable", path.display()));
                    }
                    self.error = Some(e);
                }
                Reply::Codes { generation, codes } if generation == self.generation => {
                    match codes {
                        Ok(codes) => {
                            self.codes = Some(codes);
                            if self.method == Method::Model {
                                self.request_result();
                            }
                        }
                        Err(e) => self.error = Some(e),
                    }
                }
                Reply::Result {
                    generation,
                    id,
                    result,
                    elapsed,
                } if generation == self.generation && id > self.shown_id => match result {
                    Ok(mesh) => {
                        self.shown_id = id;
                        self.transfer_time = Some(elapsed);
                        if let Some(pos) = self.sent.iter().position(|(i, _)| *i == id) {
                            self.latency = Some(self.sent[pos].1.elapsed());
                            self.sent.drain(..=pos);
                        }
                        self.set_result(mesh);
                    }
                    Err(e) => self.error = Some(e),
                },
                _ => {} // a reply for a pair that is gone
            }
        }
    }

    fn set_result(&mut self, mesh: Arc<Mesh>) {
        self.scene.result = Some(mesh);
        // Maps of b and the result depend on the result.
        self.colourings[1] = None;
        self.colourings[2] = None;
    }

    fn handle_dialog(&mut self) {
        let Some(rx) = &self.dialog else { return };
        let Ok((purpose, path)) = rx.try_recv() else {
            return;
        };
        self.dialog = None;
        let Some(path) = path else {
            self.message = Some(
                "no file chosen (the file dialog needs an XDG desktop portal; you can also drop \
                 files on the window or type a path)"
                    .into(),
            );
            return;
        };
        match purpose {
            Purpose::Open(role) => self.open_mesh(role, &path),
            Purpose::Model => self.open_model(&path),
            Purpose::ExportResult => {
                self.export_path = path.display().to_string();
                self.export_result();
            }
            Purpose::Screenshot => {
                self.screenshot_path = path.display().to_string();
                self.save_screenshot();
            }
        }
    }

    fn pick(&mut self, purpose: Purpose) {
        let (tx, rx) = channel();
        self.dialog = Some(rx);
        std::thread::spawn(move || {
            let dialog = rfd::FileDialog::new();
            let path = match purpose {
                Purpose::Open(_) => dialog.add_filter("mesh", &["obj", "ply"]).pick_file(),
                Purpose::Model => dialog.add_filter("TorchScript model", &["pt"]).pick_file(),
                Purpose::ExportResult => dialog.add_filter("mesh", &["obj", "ply"]).save_file(),
                Purpose::Screenshot => dialog.add_filter("PNG", &["png"]).save_file(),
            };
            let _ = tx.send((purpose, path));
        });
    }

    fn handle_drops(&mut self, ctx: &egui::Context, view_rects: &[egui::Rect; 3]) {
        let (files, pointer) = ctx.input(|i| (i.raw.dropped_files.clone(), i.pointer.latest_pos()));
        if files.is_empty() {
            return;
        }
        let (models, meshes): (Vec<PathBuf>, Vec<PathBuf>) = files
            .iter()
            .map(|f| f.path().to_path_buf())
            .partition(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("pt")));
        if let Some(model) = models.last() {
            self.open_model(model);
        }
        let over = pointer.and_then(|p| {
            Role::ALL
                .into_iter()
                .zip(view_rects)
                .find(|(_, r)| r.contains(p))
                .map(|(role, _)| role)
        });
        match meshes.as_slice() {
            [] => {}
            [one] => self.open_mesh(
                if over == Some(Role::Pose) {
                    Role::Pose
                } else {
                    Role::Shape
                },
                one,
            ),
            [a, b, ..] => {
                self.open_mesh(Role::Pose, a);
                self.open_mesh(Role::Shape, b);
            }
        }
    }

    fn export_result(&mut self) {
        let Some(result) = &self.scene.result else {
            self.error = Some("no result to export yet".into());
            return;
        };
        let path = PathBuf::from(self.export_path.trim());
        match iep_geom::save_mesh(&path, result) {
            Ok(()) => self.message = Some(format!("wrote {}", path.display())),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn save_screenshot(&mut self) {
        let path = PathBuf::from(self.screenshot_path.trim());
        let state = &self.gpu.state;
        let outcome = self
            .gpu
            .views
            .read(&state.device, &state.queue)
            .map_err(|e| e.to_string())
            .and_then(|image| crate::save_png(&path, &image).map_err(|e| e.to_string()));
        match outcome {
            Ok(()) => self.message = Some(format!("wrote {}", path.display())),
            Err(e) => self.error = Some(e),
        }
    }

    // --- GPU -------------------------------------------------------------------------------

    /// Brings the views to `size` pixels and re-renders what changed.
    fn render(&mut self, size: (u32, u32)) {
        let state = &self.gpu.state;
        if self.gpu.views.resize(&state.device, size.0, size.1) {
            let mut egui_renderer = state.renderer.write();
            for (role, id) in Role::ALL.into_iter().zip(self.gpu.textures) {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    &state.device,
                    self.gpu.views.target(role).display_view(),
                    wgpu::FilterMode::Linear,
                    id,
                );
            }
            self.redraw = true;
        }
        for (i, role) in Role::ALL.into_iter().enumerate() {
            if self.colourings[i].is_none() {
                let colouring = self.scene.colouring(self.maps[i], role);
                let mesh = self.scene.mesh(role).map(AsRef::as_ref);
                let mesh = mesh.map(|m| (m, colouring.colours.as_slice()));
                self.gpu
                    .views
                    .set_mesh(&state.device, &state.queue, role, mesh);
                self.colourings[i] = Some(colouring);
                self.redraw = true;
            }
        }
        if self.redraw {
            let start = Instant::now();
            self.gpu.views.draw(
                &self.gpu.renderer,
                &state.device,
                &state.queue,
                &self.camera,
                self.wireframe,
            );
            self.draw_time = Some(start.elapsed());
            self.redraw = false;
        }
    }

    // --- UI --------------------------------------------------------------------------------

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        if let Some(error) = self.error.clone() {
            ui.colored_label(egui::Color32::from_rgb(230, 80, 80), format!("⚠ {error}"));
            if ui.button("dismiss").clicked() {
                self.error = None;
            }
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
        let shared = self.scene.shared_faces();
        let mut chosen = self.method;
        ui.add_enabled_ui(shared.is_ok(), |ui| {
            ui.radio_value(&mut chosen, Method::Geometric, Method::Geometric.name())
                .on_hover_text("ARAP through vertex correspondence: b's own edges, a's rotations")
                .on_disabled_hover_text(format!(
                    "a and b must share faces: {}",
                    shared.as_ref().err().map_or("", String::as_str)
                ));
        });
        ui.horizontal(|ui| {
            ui.radio_value(&mut chosen, Method::Model, Method::Model.name());
            let refine = ui
                .add_enabled(
                    chosen == Method::Model,
                    egui::Checkbox::new(&mut self.refine, "refine"),
                )
                .on_hover_text("restore b's body: b's own edges, turned as the model's result is");
            if refine.changed() {
                self.request_result();
            }
        });
        if chosen != self.method {
            self.choose_method(chosen);
        }
        ui.separator();
        let model_ready = matches!(self.model, ModelState::Ready { .. }) && self.codes.is_some();
        let (heading, blend_text, blend_hover) = match self.method {
            Method::Geometric => (
                "Pose",
                "blend rotations b to a",
                "each vertex's rotation from identity (0: b as it is) to a's (1); outside \
                 [0, 1] extrapolates",
            ),
            Method::Model => (
                "Pose code",
                "blend b to a",
                "0: b's own pose code, 1: a's; outside [0, 1] extrapolates",
            ),
        };
        ui.heading(heading);
        let mut changed = false;
        ui.add_enabled_ui(self.method == Method::Geometric || model_ready, |ui| {
            changed |= ui
                .add(
                    egui::Slider::new(&mut self.controls.blend, Controls::BLEND_RANGE)
                        .text(blend_text),
                )
                .on_hover_text(blend_hover)
                .changed();
            ui.add_enabled_ui(self.method == Method::Model, |ui| {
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
                    self.scene.swap();
                    self.new_pair();
                }
                if ui.button("reset").clicked() {
                    self.controls = Controls::reset(self.controls.pca.len());
                    changed = true;
                }
            });
        });
        if changed {
            self.request_result();
        }
        ui.separator();
        ui.heading("Colour maps");
        for (i, role) in Role::ALL.into_iter().enumerate() {
            let before = self.maps[i];
            egui::ComboBox::from_id_salt(("map", i))
                .selected_text(self.maps[i].name())
                .show_ui(ui, |ui| {
                    for map in ColourMap::ALL {
                        ui.selectable_value(&mut self.maps[i], map, map.name());
                    }
                });
            ui.label(role.title());
            if self.maps[i] != before {
                self.colourings[i] = None;
            }
            if let Some(c) = &self.colourings[i] {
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
                self.fit();
            }
        });
        ui.separator();
        ui.heading("Files");
        ui.horizontal(|ui| {
            if ui.button("open a…").clicked() {
                self.pick(Purpose::Open(Role::Pose));
            }
            if ui.button("open b…").clicked() {
                self.pick(Purpose::Open(Role::Shape));
            }
            if ui.button("model…").clicked() {
                self.pick(Purpose::Model);
            }
        });
        let (export, pick_export) = path_row(ui, &mut self.export_path, "export result");
        if export {
            self.export_result();
        }
        if pick_export {
            self.pick(Purpose::ExportResult);
        }
        let (shot, pick_shot) = path_row(ui, &mut self.screenshot_path, "screenshot");
        if shot {
            self.save_screenshot();
        }
        if pick_shot {
            self.pick(Purpose::Screenshot);
        }
        if let Some(message) = &self.message {
            ui.small(message.as_str());
        }
        ui.separator();
        ui.small(self.timings(ui.ctx()));
    }

    /// The last frame's time, our views' draw, the transfer (model or solver) and the slider-to-result
    /// latency.
    fn timings(&self, ctx: &egui::Context) -> String {
        let ms = |d: Option<Duration>| {
            d.map_or("–".to_string(), |d| {
                format!("{:.1} ms", d.as_secs_f64() * 1e3)
            })
        };
        format!(
            "frame {:.1} ms · views {} · transfer {} · slider to result {}",
            ctx.input(|i| i.unstable_dt) * 1e3,
            ms(self.draw_time),
            ms(self.transfer_time),
            ms(self.latency)
        )
    }

    fn views_ui(&mut self, ui: &mut egui::Ui) -> [egui::Rect; 3] {
        let available = ui.available_size();
        let title_height = 18.0;
        let width = (available.x / 3.0 - 6.0).max(16.0);
        let height = (available.y - title_height - 8.0).max(16.0);
        let ppp = ui.ctx().pixels_per_point();
        self.render(((width * ppp) as u32, (height * ppp) as u32));
        let mut rects = [egui::Rect::NOTHING; 3];
        ui.horizontal(|ui| {
            for (i, role) in Role::ALL.into_iter().enumerate() {
                ui.vertical(|ui| {
                    ui.label(role.title());
                    let image = egui::Image::from_texture((
                        self.gpu.textures[i],
                        egui::vec2(width, height),
                    ))
                    .sense(egui::Sense::click_and_drag());
                    let response = ui.add(image);
                    rects[i] = response.rect;
                    self.camera_input(ui, &response, height);
                    if role == Role::Result && self.scene.result.is_none() {
                        let why = match (&self.method, &self.model) {
                            (Method::Model, ModelState::Missing(why)) => why.as_str(),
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

    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response, height: f32) {
        let delta = response.drag_delta();
        if response.dragged_by(egui::PointerButton::Primary) && delta != egui::Vec2::ZERO {
            self.camera.orbit(delta.x, delta.y);
            self.redraw = true;
        }
        if (response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle))
            && delta != egui::Vec2::ZERO
        {
            self.camera.pan(delta.x, delta.y, height);
            self.redraw = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
                self.redraw = true;
            }
        }
        if response.double_clicked() {
            self.fit();
        }
    }

    /// `--window-screenshot`: once the views show what they will show, measure
    /// [`MEASURED_FRAMES`] frames and one more (warm) slider-to-result round trip with the same
    /// controls, print them, and capture the window.
    fn automatic_screenshot(&mut self, ctx: &egui::Context) {
        let Some(path) = self.window_screenshot.clone() else {
            return;
        };
        ctx.request_repaint();
        let settled = match (self.method, &self.model) {
            (Method::Geometric, _) | (Method::Model, ModelState::Ready { .. }) => {
                self.scene.result.is_some()
            }
            (Method::Model, ModelState::Missing(_)) => true,
            (Method::Model, ModelState::Loading(_)) => false,
        };
        if !settled || self.screenshot_requested || self.colourings.iter().any(Option::is_none) {
            return;
        }
        if self.measure.frames == 0 {
            self.request_result(); // a warm round trip, timed like a slider change
        } else {
            self.measure.seconds += ctx.input(|i| i.unstable_dt);
        }
        self.measure.frames += 1;
        let answered = self.shown_id == self.next_id;
        if self.measure.frames <= MEASURED_FRAMES || !answered {
            return;
        }
        self.screenshot_requested = true;
        let frames = self.measure.frames - 1;
        eprintln!(
            "window: mean frame {:.1} ms over {frames} frames; {}",
            self.measure.seconds / frames as f32 * 1e3,
            self.timings(ctx)
        );
        let ctx2 = ctx.clone();
        ctx.request_screenshot(move |image| {
            let [w, h] = image.size;
            let pixels = image
                .pixels
                .iter()
                .flat_map(egui::Color32::to_array)
                .collect();
            let outcome = image::RgbaImage::from_raw(w as u32, h as u32, pixels)
                .ok_or_else(|| "screenshot size mismatch".to_string())
                .and_then(|img| crate::save_png(&path, &img).map_err(|e| e.to_string()));
            match outcome {
                Ok(()) => eprintln!("{}: window screenshot", path.display()),
                Err(e) => eprintln!("error: {e}"),
            }
            ctx2.send_viewport_cmd(egui::ViewportCommand::Close);
        });
        ctx.request_repaint();
    }
}

/// A path field with its action button and a "…" button for the file dialog; returns whether
/// each button was clicked.
fn path_row(ui: &mut egui::Ui, path: &mut String, action: &str) -> (bool, bool) {
    ui.horizontal(|ui| {
        ui.text_edit_singleline(path);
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

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.handle_replies();
        self.handle_dialog();
        egui::Panel::left("controls")
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.side_panel(ui));
            });
        let rects = egui::CentralPanel::default()
            .show(ui, |ui| self.views_ui(ui))
            .inner;
        self.handle_drops(&ctx, &rects);
        self.automatic_screenshot(&ctx);
        if self.dialog.is_some() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }
}
