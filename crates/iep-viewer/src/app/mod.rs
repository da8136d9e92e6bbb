//! The window: three linked views, the method selector and the pose controls, colour maps with
//! legends, files in and out. All state lives in [`ViewerApp`]; transfers run on the
//! [`Worker`].

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use eframe::egui;
use eframe::egui_wgpu::RenderState;
use iep_geom::{Axes, Mesh};
use iep_infer::{Device, Metadata, Method, Route};

use crate::camera::OrbitCamera;
use crate::colormap::Legend;
use crate::controls::Controls;
use crate::error::ViewerError;
use crate::inference::{Encoded, Request};
use crate::render::Renderer;
use crate::role::{PerRole, Role};
use crate::scene::{ColourMap, Colouring, Loaded, Scene};
use crate::views::Views;
use crate::worker::{Job, Key, Reply, Worker};
use capture::Measure;
use colours::Colourer;
use export::Export;
use files::Purpose;
use motion::Motion;
use panel::{Action, PathField};
use requests::{Requests, Timings};
use soak::Soak;
use state::{Capture, FileState, ModelState, Status, TransferState, ViewState};

mod capture;
mod colours;
mod export;
mod files;
mod motion;
mod panel;
mod requests;
mod soak;
mod state;
mod viewport;
mod widgets;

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
    /// The meshes' up and front where known (`--up`, `--front`); detected where not.
    pub axes: Axes,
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

/// The GPU side of the window.
struct Gpu {
    state: RenderState,
    renderer: Renderer,
    views: Views,
    textures: PerRole<egui::TextureId>,
}

/// The viewer: the scene, the state of each concern (views, transfer, files, status), the
/// motion and its export, the worker and the GPU. Panels read the state and return
/// actions (`panel::Action`); `apply` and the reply handlers change it.
pub struct ViewerApp {
    scene: Scene,
    view: ViewState,
    transfer: TransferState,
    files: FileState,
    status: Status,
    /// The motion played as a, if one was opened.
    motion: Option<Motion>,
    /// The motion export under way, if any.
    export: Option<Export>,
    capture: Capture,
    worker: Worker,
    colourer: Colourer,
    gpu: Gpu,
    /// Where inference runs (the motion export loads its own model there).
    device: Device,
}

impl ViewerApp {
    /// Builds the viewer in eframe's creation context (wgpu renderer required).
    pub fn new(cc: &eframe::CreationContext<'_>, options: Options) -> Result<Self, ViewerError> {
        let state = cc.wgpu_render_state.clone().ok_or(ViewerError::NoWgpu)?;
        let pose = Loaded::read(&options.pose)?;
        let shape = Loaded::read(&options.shape)?;
        let scene = Scene {
            pose,
            shape,
            result: None,
        };
        let camera = scene.camera(options.axes, VIEW_ASPECT);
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
        let worker = Worker::spawn(options.device, options.axes, move || ctx.request_repaint());
        let ctx = cc.egui_ctx.clone();
        let colourer = Colourer::spawn(move || ctx.request_repaint());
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
            view: ViewState::new(camera),
            transfer: TransferState::new(options.method, options.refine, options.axes, model),
            files: FileState::default(),
            status: Status::default(),
            motion: None,
            export: None,
            capture: Capture {
                window_screenshot: options.window_screenshot,
                screenshot_requested: false,
                measure: Measure::default(),
                soak: options.soak.map(Soak::new),
            },
            worker,
            colourer,
            gpu: Gpu {
                state,
                renderer,
                views,
                textures,
            },
            device: options.device,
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
        &self.transfer.controls
    }

    /// The route the current pair's results take.
    pub fn method(&self) -> Route {
        self.transfer.route
    }

    /// The error shown at the top of the panel, until dismissed.
    pub fn error(&self) -> Option<&ViewerError> {
        self.status.error.as_ref()
    }

    /// The model's file once it loaded.
    pub fn model_path(&self) -> Option<&Path> {
        match &self.transfer.model {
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
        let vertex = self.view.picked[role]?;
        let mesh = self.scene.mesh(role)?;
        if vertex >= mesh.vertex_count() {
            return None; // picked on a mesh since replaced
        }
        let colouring = self.view.colourings[role].as_ref();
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
        (
            self.transfer.requests.next_id,
            self.transfer.requests.sent.len(),
        )
    }

    // --- state changes ---------------------------------------------------------------------

    /// The pair changed: drop the result, choose the method for it, and ask the worker for
    /// the new codes (and, with the geometric method, the result).
    fn new_pair(&mut self) {
        self.transfer.requests.generation += 1;
        // Requests for the old pair will not be answered (the worker drops them).
        self.transfer.requests.sent.clear();
        self.forget_frames();
        self.transfer.codes = None;
        self.scene.result = None;
        self.view.outdated = PerRole::from_fn(|_| true);
        self.transfer.route = self
            .scene
            .route(self.transfer.preferred)
            .unwrap_or_else(|why| {
                self.status.message = Some(why.to_string());
                Route::Model
            });
        // A motion on the model's route is anchored at its frame posed most like b (as `iep
        // retarget` anchors it); on the geometric route every frame is answered alike.
        let (anchor, pose) = match &self.motion {
            Some(m) if self.transfer.route == Route::Model => {
                let shape = &self.scene.shape.mesh;
                let anchor = iep_geom::nearest_pose(m.sequence.frames(), shape, self.transfer.axes)
                    .unwrap_or(0);
                (anchor, Loaded::frame(&m.sequence, anchor).mesh)
            }
            Some(m) => (0, Loaded::frame(&m.sequence, 0).mesh),
            None => (0, self.scene.pose.mesh.clone()),
        };
        self.worker.send(Job::Pair {
            generation: self.transfer.requests.generation,
            anchor,
            pose,
            shape: self.scene.shape.mesh.clone(),
        });
        self.transfer.codes_asked = true; // a new pair is encoded
        if self.frame() != anchor {
            self.worker.send(Job::Frame {
                generation: self.transfer.requests.generation,
                frame: self.frame(),
                pose: self.scene.pose.mesh.clone(),
                encode: !self.maps_frames(),
            });
        }
        self.request_result();
    }

    /// The controls (or the refinement) changed: results so far no longer hold; ask for the
    /// new one.
    fn controls_changed(&mut self) {
        self.forget_frames();
        self.request_result();
    }

    /// The user chose a method.
    fn choose_method(&mut self, method: Route) {
        self.transfer.preferred = Method::from(method);
        self.transfer.route = method;
        self.forget_frames();
        self.scene.result = None;
        self.view.outdate(Role::Result);
        self.request_result();
    }

    pub(super) fn fit(&mut self) {
        let (w, h) = self.gpu.views.size();
        self.view.camera = self.scene.camera(self.transfer.axes, w as f32 / h as f32);
        self.view.redraw = true;
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.handle_replies();
        self.poll_export();
        self.play(&ctx);
        if self.view.turntable {
            self.view.camera.yaw += ctx.input(|i| i.stable_dt).min(0.25) * TURNTABLE_SPEED;
            self.view.redraw = true;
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
        if self.files.dialog.is_some() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }
}
