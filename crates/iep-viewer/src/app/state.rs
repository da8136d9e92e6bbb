//! The viewer's state, one type per concern: what the views show and how, how the result is
//! made, the paths typed in the panel, the status line, and the automatic captures.

use super::*;

/// The model's state.
pub(super) enum ModelState {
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
pub(super) struct Status {
    /// Shown in red at the top of the panel until dismissed.
    pub(super) error: Option<ViewerError>,
    /// The last thing done (a file opened, a result exported).
    pub(super) message: Option<String>,
}

/// What the views show and how: the camera, each view's colour map and its colouring, the
/// wireframe, the turntable and the picked vertices.
pub(super) struct ViewState {
    pub(super) camera: OrbitCamera,
    pub(super) maps: PerRole<ColourMap>,
    /// Each view's last colours computed (shown until newer ones come), if any.
    pub(super) colourings: PerRole<Option<Colouring>>,
    /// The views whose mesh or map changed since their colours were asked for.
    pub(super) outdated: PerRole<bool>,
    pub(super) wireframe: bool,
    /// Turn the camera about the vertical while on.
    pub(super) turntable: bool,
    /// The vertex picked (clicked) on each view.
    pub(super) picked: PerRole<Option<usize>>,
    /// The views must be drawn again.
    pub(super) redraw: bool,
}

impl ViewState {
    /// What `role`'s view shows (its mesh or its map) changed.
    pub(super) fn outdate(&mut self, role: Role) {
        self.outdated[role] = true;
    }

    pub(super) fn new(camera: OrbitCamera) -> ViewState {
        ViewState {
            camera,
            maps: PerRole::default(),
            colourings: PerRole::default(),
            outdated: PerRole::from_fn(|_| true),
            wireframe: false,
            turntable: false,
            picked: PerRole::default(),
            redraw: true,
        }
    }
}

/// How the result is made: the route and the method asked for, refinement, the model, the
/// pair's codes, the controls, and the requests to the worker with their timings.
pub(super) struct TransferState {
    /// The route the current pair's results take.
    pub(super) route: Route,
    /// The method the user asked for, kept across pairs.
    pub(super) preferred: Method,
    /// Refine the model's results by the geometric transfer onto b.
    pub(super) refine: bool,
    /// The meshes' up and front where given, detected where not (the model's frames and the
    /// camera's).
    pub(super) axes: Axes,
    pub(super) model: ModelState,
    pub(super) codes: Option<Encoded>,
    /// Whether the worker was asked for the codes of the pair's or frame's a (a motion played
    /// through its correspondence asks for none).
    pub(super) codes_asked: bool,
    pub(super) controls: Controls,
    pub(super) requests: Requests,
    pub(super) timings: Timings,
}

impl TransferState {
    pub(super) fn new(
        preferred: Method,
        refine: bool,
        axes: Axes,
        model: ModelState,
    ) -> TransferState {
        TransferState {
            route: Route::Model,
            preferred,
            refine,
            axes,
            model,
            codes: None,
            codes_asked: false,
            controls: Controls::reset(0),
            requests: Requests::default(),
            timings: Timings::default(),
        }
    }
}

/// The paths typed in the panel, and the file dialog open, if any.
pub(super) struct FileState {
    pub(super) export_path: String,
    pub(super) screenshot_path: String,
    /// The folder the motion export writes.
    pub(super) motion_export_path: String,
    pub(super) dialog: Option<Receiver<(Purpose, Option<PathBuf>)>>,
}

impl FileState {
    /// The text of a path field.
    pub(super) fn path_mut(&mut self, field: PathField) -> &mut String {
        match field {
            PathField::Result => &mut self.export_path,
            PathField::Screenshot => &mut self.screenshot_path,
            PathField::MotionExport => &mut self.motion_export_path,
        }
    }
}

impl Default for FileState {
    fn default() -> FileState {
        FileState {
            export_path: "result.obj".into(),
            screenshot_path: "iep-screenshot.png".into(),
            motion_export_path: "retargeted".into(),
            dialog: None,
        }
    }
}

/// `--window-screenshot` and `--soak`.
pub(super) struct Capture {
    pub(super) window_screenshot: Option<PathBuf>,
    pub(super) screenshot_requested: bool,
    pub(super) measure: Measure,
    pub(super) soak: Option<Soak>,
}
