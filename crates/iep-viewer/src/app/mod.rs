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
use iep_infer::{Codes, Device, Metadata, Method, Route};

use crate::camera::OrbitCamera;
use crate::colormap::Legend;
use crate::inference::{Job, Key, Reply, Request, Worker};
use crate::render::Renderer;
use crate::role::{PerRole, Role};
use crate::scene::{ColourMap, Colouring, Controls, Loaded, Scene};
use crate::views::Views;
use capture::Measure;
use export::Export;
use files::Purpose;
use motion::Motion;
use requests::{Requests, Timings};
use soak::Soak;

mod capture;
mod export;
mod files;
mod motion;
mod panel;
mod requests;
mod soak;

/// The turntable's turn, radians a second.
const TURNTABLE_SPEED: f32 = 0.6;

/// The views' aspect ratio before the first layout (about that of a 1400 × 720 window).
const VIEW_ASPECT: f32 = 0.47;

/// How the viewer starts.
#[derive(Debug, Clone)]
pub struct Options {
    /// The pose source a.
    pub pose: PathBuf,
    /// A motion to play as a instead (a folder of frames, or `FILE.hdf5:KEY`).
    pub motion: Option<String>,
    /// The shape source b.
    pub shape: PathBuf,
    /// The model, if any.
    pub model: Option<PathBuf>,
    /// The method asked for (auto: geometric where a and b share faces, the model otherwise).
    pub method: Method,
    /// Refine the model's results by the geometric transfer onto b (b's edges, the result's
    /// pose).
    pub refine: bool,
    /// Where inference runs.
    pub device: Device,
    /// Save a screenshot of the whole window here once the result is shown, then close.
    pub window_screenshot: Option<PathBuf>,
    /// Move the blend slider every frame for this long once the result is shown, report the
    /// requests and memory, then close (`--soak`).
    pub soak: Option<Duration>,
}

/// Where a motion played as a stands (see [`ViewerApp::motion`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotionState {
    /// The frame on screen, from 0.
    pub frame: usize,
    /// How many frames the motion has.
    pub frames: usize,
    /// Whether the timeline plays.
    pub playing: bool,
    /// Frames whose result is cached.
    pub cached: usize,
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

/// What the panel reports: the last error (until dismissed) and the last message.
#[derive(Debug, Default)]
struct Status {
    /// Shown in red at the top of the panel until dismissed.
    error: Option<String>,
    /// The last thing done (a file opened, a result exported).
    message: Option<String>,
}

/// The GPU side of the window.
struct Gpu {
    state: RenderState,
    renderer: Renderer,
    views: Views,
    textures: PerRole<egui::TextureId>,
}

/// The viewer.
pub struct ViewerApp {
    scene: Scene,
    camera: OrbitCamera,
    maps: PerRole<ColourMap>,
    colourings: PerRole<Option<Colouring>>,
    wireframe: bool,
    controls: Controls,
    /// The route the current pair's results take.
    method: Route,
    /// The method the user asked for, kept across pairs.
    preferred: Method,
    /// Refine the model's results by the geometric transfer onto b.
    refine: bool,
    model: ModelState,
    codes: Option<Codes>,
    requests: Requests,
    timings: Timings,
    worker: Worker,
    gpu: Gpu,
    redraw: bool,
    status: Status,
    export_path: String,
    screenshot_path: String,
    dialog: Option<Receiver<(Purpose, Option<PathBuf>)>>,
    window_screenshot: Option<PathBuf>,
    screenshot_requested: bool,
    measure: Measure,
    soak: Option<Soak>,
    /// The motion played as a, if one was opened.
    motion: Option<Motion>,
    /// The vertex picked (clicked) on each view.
    picked: PerRole<Option<usize>>,
    /// Turn the camera about the vertical while on.
    turntable: bool,
    /// Where inference runs (the motion export loads its own model there).
    device: Device,
    /// The folder the motion export writes.
    motion_export_path: String,
    /// The motion export under way, if any.
    export: Option<Export>,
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
        let views = Views::new(&state.device, &renderer, 320, 480);
        let textures = {
            let mut egui_renderer = state.renderer.write();
            PerRole::from_fn(|role| {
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
            maps: PerRole::default(),
            colourings: PerRole::default(),
            wireframe: false,
            controls: Controls::reset(0),
            method: Route::Model,
            preferred: options.method,
            refine: options.refine,
            model,
            codes: None,
            requests: Requests::default(),
            timings: Timings::default(),
            worker,
            gpu: Gpu {
                state,
                renderer,
                views,
                textures,
            },
            redraw: true,
            status: Status::default(),
            export_path: "result.obj".into(),
            screenshot_path: "iep-screenshot.png".into(),
            dialog: None,
            window_screenshot: options.window_screenshot,
            screenshot_requested: false,
            measure: Measure::default(),
            soak: options.soak.map(Soak::new),
            motion: None,
            picked: PerRole::default(),
            turntable: false,
            device: options.device,
            motion_export_path: "retargeted".into(),
            export: None,
        };
        match &options.motion {
            Some(spec) => {
                app.open_motion(spec);
                if let Some(e) = app.status.error.take() {
                    return Err(e);
                }
            }
            None => app.new_pair(),
        }
        Ok(app)
    }

    // --- what is on screen (read by the UI tests and the soak) -------------------------------

    /// The meshes on screen: a, b and the result once it came.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The pose controls as they are now.
    pub fn controls(&self) -> &Controls {
        &self.controls
    }

    /// The route the current pair's results take.
    pub fn method(&self) -> Route {
        self.method
    }

    /// The error shown at the top of the panel, until dismissed.
    pub fn error(&self) -> Option<&str> {
        self.status.error.as_deref()
    }

    /// The model's file once it loaded.
    pub fn model_path(&self) -> Option<&Path> {
        match &self.model {
            ModelState::Ready { path, .. } => Some(path),
            ModelState::Missing(_) | ModelState::Loading(_) => None,
        }
    }

    /// The motion played as a, if any: the frame on screen, the frame count, whether it
    /// plays, and how many frames' results are cached.
    pub fn motion(&self) -> Option<MotionState> {
        self.motion.as_ref().map(|m| MotionState {
            frame: m.frame,
            frames: m.sequence.len(),
            playing: m.playing,
            cached: m.cache.len(),
        })
    }

    /// The vertex picked on `role`'s view and what it shows: "vertex 1234" and, where the
    /// view's colour map has values, the value.
    pub fn picked(&self, role: Role) -> Option<String> {
        let vertex = self.picked[role]?;
        let mesh = self.scene.mesh(role)?;
        if vertex >= mesh.vertex_count() {
            return None; // picked on a mesh since replaced
        }
        let colouring = self.colourings[role].as_ref();
        let value =
            colouring.and_then(|c| Some((c.values.as_ref()?.get(vertex)?, c.legend.as_ref()?)));
        Some(match value {
            Some((value, Legend::Scale { title, .. } | Legend::Categories { title, .. })) => {
                format!("vertex {vertex} · {title} {value:.4}")
            }
            None => format!("vertex {vertex}"),
        })
    }

    /// Result requests sent so far, and how many of them are still unanswered (a request is
    /// answered when its result, or a newer one, is on screen).
    pub fn requests(&self) -> (u64, usize) {
        (self.requests.next_id, self.requests.sent.len())
    }

    // --- state changes ---------------------------------------------------------------------

    /// The pair changed: drop the result, choose the method for it, and ask the worker for
    /// the new codes (and, with the geometric method, the result).
    fn new_pair(&mut self) {
        self.requests.generation += 1;
        // Requests for the old pair will not be answered (the worker drops them).
        self.requests.sent.clear();
        self.forget_frames();
        self.codes = None;
        self.scene.result = None;
        self.colourings = PerRole::default();
        self.method = self.scene.route(self.preferred).unwrap_or_else(|why| {
            self.status.message = Some(why.to_string());
            Route::Model
        });
        self.worker.send(Job::Pair {
            generation: self.requests.generation,
            pose: self.scene.pose.mesh.clone(),
            shape: self.scene.shape.mesh.clone(),
        });
        if self.frame() != 0 {
            self.worker.send(Job::Frame {
                generation: self.requests.generation,
                frame: self.frame(),
                pose: self.scene.pose.mesh.clone(),
            });
        }
        self.request_result();
    }

    /// The user chose a method.
    fn choose_method(&mut self, method: Route) {
        self.preferred = Method::from(method);
        self.method = method;
        self.forget_frames();
        self.scene.result = None;
        self.colourings[Role::Result] = None;
        self.request_result();
    }

    fn fit(&mut self) {
        let (min, max) = self.scene.bounds();
        let (w, h) = self.gpu.views.size();
        self.camera = OrbitCamera::fit(min, max, w as f32 / h as f32);
        self.redraw = true;
    }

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
            self.redraw = true;
        }
        for role in Role::ALL {
            if self.colourings[role].is_none() {
                let colouring = self.scene.colouring(self.maps[role], role);
                let mesh = self.scene.mesh(role).map(AsRef::as_ref);
                let mesh = mesh.map(|m| (m, colouring.colours.as_slice()));
                self.gpu
                    .views
                    .set_mesh(&state.device, &state.queue, role, mesh);
                self.colourings[role] = Some(colouring);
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
            self.timings.draw = Some(start.elapsed());
            self.redraw = false;
        }
    }

    // --- UI --------------------------------------------------------------------------------

    fn views_ui(&mut self, ui: &mut egui::Ui) -> PerRole<egui::Rect> {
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
                        let why = match (&self.method, &self.model) {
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
        let (Some(at), Some(mesh)) = (response.interact_pointer_pos(), self.scene.mesh(role))
        else {
            return;
        };
        let rect = response.rect;
        let ndc = glam::Vec2::new(
            (at.x - rect.left()) / rect.width() * 2.0 - 1.0,
            1.0 - (at.y - rect.top()) / rect.height() * 2.0,
        );
        // Within 8 pixels, in the view's normalised units (2 across its height).
        let radius = 16.0 / rect.height().max(1.0);
        self.picked[role] = self.camera.pick(
            rect.width() / rect.height().max(1.0),
            mesh.positions(),
            ndc,
            radius,
        );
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
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.handle_replies();
        self.play(&ctx);
        if self.turntable {
            self.camera.yaw += ctx.input(|i| i.stable_dt).min(0.25) * TURNTABLE_SPEED;
            self.redraw = true;
            ctx.request_repaint();
        }
        self.handle_dialog();
        let actions = egui::Panel::left("controls")
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .show(ui, |ui| self.side_panel(ui))
                    .inner
            })
            .inner;
        self.apply(&ctx, actions);
        let rects = egui::CentralPanel::default()
            .show(ui, |ui| self.views_ui(ui))
            .inner;
        self.handle_drops(&ctx, &rects);
        self.automatic_screenshot(&ctx);
        self.soak_frame(&ctx);
        if self.dialog.is_some() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }
}
