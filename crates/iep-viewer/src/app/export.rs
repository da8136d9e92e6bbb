//! Exporting the motion retargeted onto b: every frame with the current method and controls
//! (frames already on screen reused), written as `{frame}.obj` and `motion.glb` into a folder
//! on a thread of its own, with a progress bar; the views stay live meanwhile.

use std::collections::HashMap;
use std::sync::mpsc::TryRecvError;

use iep_geom::Sequence;

use super::*;
use crate::inference::{Geometric, Transfer};
use crate::scene::Controls;

/// The glTF file's frame rate is the timeline's.
const GLB_NAME: &str = "motion.glb";

/// What the export thread reports.
enum Progress {
    /// Frames written so far.
    Frames(usize),
    /// The folder written, or why not.
    Done(Result<PathBuf, String>),
}

/// An export under way.
pub(super) struct Export {
    progress: Receiver<Progress>,
    written: usize,
    total: usize,
}

/// Everything the thread needs: the motion, b, how to transfer, and the frames already done.
struct Work {
    sequence: Arc<Sequence>,
    shape: Arc<Mesh>,
    method: Method,
    controls: Controls,
    refine: bool,
    model: Option<(PathBuf, Device)>,
    cached: HashMap<usize, Arc<Mesh>>,
    out: PathBuf,
    fps: f32,
}

impl Work {
    /// Retargets and writes every frame, reporting each; then the glTF file.
    fn run(self, report: &dyn Fn(Progress)) -> Result<PathBuf, String> {
        std::fs::create_dir_all(&self.out)
            .map_err(|e| format!("{}: cannot create the folder: {e}", self.out.display()))?;
        let transfer = match (&self.model, self.method) {
            (Some((path, device)), Method::Model) => Some(Transfer::load(path, *device)?),
            (None, Method::Model) => return Err("exporting with the model needs a model".into()),
            _ => None,
        };
        let frames = self.sequence.frames();
        let base = Geometric::new(Arc::new(frames[0].clone()), self.shape.clone());
        let mut results = Vec::with_capacity(frames.len());
        for (k, frame) in frames.iter().enumerate() {
            let result = match self.cached.get(&k) {
                Some(mesh) => mesh.as_ref().clone(),
                None => base.with_pose(Arc::new(frame.clone())).result_for(
                    transfer.as_ref(),
                    self.method,
                    &self.controls,
                    self.refine,
                )?,
            };
            let name = &self.sequence.names()[k];
            iep_geom::save_mesh(self.out.join(format!("{name}.obj")), &result)
                .map_err(|e| e.to_string())?;
            results.push(result);
            report(Progress::Frames(k + 1));
        }
        let glb = self.out.join(GLB_NAME);
        iep_geom::io::write_motion_glb(&glb, &results, self.sequence.names(), self.fps)
            .map_err(|e| e.to_string())?;
        Ok(self.out)
    }
}

impl ViewerApp {
    /// Starts exporting the motion onto b into the motion export folder.
    pub(super) fn export_motion(&mut self, ctx: &egui::Context) {
        let Some(motion) = &self.motion else {
            self.status.error =
                Some("no motion to export: open one (--motion or drop a folder)".into());
            return;
        };
        if self.export.is_some() {
            return; // one at a time
        }
        let model = match &self.model {
            ModelState::Ready { path, .. } => Some((path.clone(), self.device)),
            _ => None,
        };
        let work = Work {
            sequence: motion.sequence.clone(),
            shape: self.scene.shape.mesh.clone(),
            method: self.method,
            controls: self.controls.clone(),
            refine: self.refine,
            model,
            cached: motion.cache.clone(),
            out: PathBuf::from(self.motion_export_path.trim()),
            fps: motion.fps,
        };
        let (tx, rx) = channel();
        let ctx = ctx.clone();
        std::thread::spawn(move || {
            let report = |p| {
                let _ = tx.send(p);
                ctx.request_repaint();
            };
            let outcome = work.run(&report);
            report(Progress::Done(outcome));
        });
        self.export = Some(Export {
            progress: rx,
            written: 0,
            total: motion.sequence.len(),
        });
    }

    /// Takes the export thread's reports; the progress bar while it runs.
    pub(super) fn export_ui(&mut self, ui: &mut egui::Ui) {
        let Some(export) = &mut self.export else {
            return;
        };
        loop {
            match export.progress.try_recv() {
                Ok(Progress::Frames(n)) => export.written = n,
                Ok(Progress::Done(outcome)) => {
                    match outcome {
                        Ok(dir) => {
                            self.status.message = Some(format!(
                                "wrote {} frames and {GLB_NAME} to {}",
                                export.total,
                                dir.display()
                            ));
                        }
                        Err(e) => self.status.error = Some(format!("exporting the motion: {e}")),
                    }
                    self.export = None;
                    return;
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.status.error = Some("the motion export stopped".into());
                    self.export = None;
                    return;
                }
            }
        }
        ui.add(
            egui::ProgressBar::new(export.written as f32 / export.total.max(1) as f32).text(
                format!("exporting {} of {} frames", export.written, export.total),
            ),
        );
    }

    /// Whether an export is under way.
    pub fn exporting(&self) -> bool {
        self.export.is_some()
    }
}
