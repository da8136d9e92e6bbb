//! Files in and out: dialogs, dropped files, opening meshes and models, exporting the result
//! and saving a screenshot of the views.

use super::*;

/// What a file dialog was opened for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Purpose {
    Open(Role),
    /// A folder of frames to play as a.
    OpenMotion,
    /// The folder the motion export writes.
    MotionExport,
    Model,
    ExportResult,
    Screenshot,
}

impl ViewerApp {
    pub(super) fn open_mesh(&mut self, role: Role, path: &Path) {
        match Loaded::read(path) {
            Ok(loaded) => {
                match role {
                    Role::Pose => {
                        self.scene.pose = loaded;
                        self.motion = None;
                    }
                    _ => self.scene.shape = loaded,
                }
                self.fit();
                self.new_pair();
                self.status.message = Some(format!("opened {}", path.display()));
            }
            Err(e) => self.status.error = Some(e.into()),
        }
    }

    pub(super) fn open_model(&mut self, path: &Path) {
        self.worker.send(Job::Model(path.to_path_buf()));
        if !matches!(self.transfer.model, ModelState::Ready { .. }) {
            self.transfer.model = ModelState::Loading(path.to_path_buf());
        }
        self.status.message = Some(format!("loading {}", path.display()));
    }

    pub(super) fn handle_dialog(&mut self) {
        let Some(rx) = &self.files.dialog else { return };
        let Ok((purpose, path)) = rx.try_recv() else {
            return;
        };
        self.files.dialog = None;
        let Some(path) = path else {
            self.status.message = Some(
                "no file chosen (the file dialog needs an XDG desktop portal; you can also drop \
                 files on the window or type a path)"
                    .into(),
            );
            return;
        };
        match purpose {
            Purpose::Open(role) => self.open_mesh(role, &path),
            Purpose::OpenMotion => self.open_motion(&path.to_string_lossy()),
            Purpose::MotionExport => self.files.motion_export_path = path.display().to_string(),
            Purpose::Model => self.open_model(&path),
            Purpose::ExportResult => {
                self.files.export_path = path.display().to_string();
                self.export_result();
            }
            Purpose::Screenshot => {
                self.files.screenshot_path = path.display().to_string();
                self.save_screenshot();
            }
        }
    }

    pub(super) fn pick(&mut self, purpose: Purpose) {
        let (tx, rx) = channel();
        self.files.dialog = Some(rx);
        std::thread::spawn(move || {
            let dialog = rfd::FileDialog::new();
            let path = match purpose {
                Purpose::Open(_) => dialog
                    .add_filter("mesh", &["obj", "ply", "glb", "gltf"])
                    .pick_file(),
                Purpose::OpenMotion | Purpose::MotionExport => dialog.pick_folder(),
                Purpose::Model => dialog.add_filter("TorchScript model", &["pt"]).pick_file(),
                Purpose::ExportResult => dialog.add_filter("mesh", &["obj", "ply"]).save_file(),
                Purpose::Screenshot => dialog.add_filter("PNG", &["png"]).save_file(),
            };
            let _ = tx.send((purpose, path));
        });
    }

    pub(super) fn handle_drops(&mut self, ctx: &egui::Context, view_rects: &PerRole<egui::Rect>) {
        let (files, pointer) = ctx.input(|i| (i.raw.dropped_files.clone(), i.pointer.latest_pos()));
        if files.is_empty() {
            return;
        }
        // Opening happens after this frame's panel was drawn: draw again to show what came of it.
        ctx.request_repaint();
        let (folders, files): (Vec<PathBuf>, Vec<PathBuf>) = files
            .iter()
            .map(|f| f.path().to_path_buf())
            .partition(|p| p.is_dir());
        if let Some(folder) = folders.last() {
            self.open_motion(&folder.to_string_lossy()); // a folder of frames: a motion as a
        }
        let (models, meshes): (Vec<PathBuf>, Vec<PathBuf>) = files
            .into_iter()
            .partition(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("pt")));
        if let Some(model) = models.last() {
            self.open_model(model);
        }
        let over = pointer.and_then(|p| {
            view_rects
                .iter()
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

    pub(super) fn export_result(&mut self) {
        let Some(result) = &self.scene.result else {
            self.status.error = Some(ViewerError::NoResult);
            return;
        };
        let path = PathBuf::from(self.files.export_path.trim());
        match iep_geom::save_mesh(&path, result) {
            Ok(()) => self.status.message = Some(format!("wrote {}", path.display())),
            Err(e) => self.status.error = Some(e.into()),
        }
    }

    pub(super) fn save_screenshot(&mut self) {
        let path = PathBuf::from(self.files.screenshot_path.trim());
        let state = &self.gpu.state;
        let outcome = self
            .gpu
            .views
            .read(&state.device, &state.queue)
            .map_err(ViewerError::from)
            .and_then(|image| Ok(crate::save_png(&path, &image)?));
        match outcome {
            Ok(()) => self.status.message = Some(format!("wrote {}", path.display())),
            Err(e) => self.status.error = Some(e),
        }
    }
}
