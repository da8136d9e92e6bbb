//! Exporting the motion retargeted onto b: every frame with the current method and controls
//! (frames already on screen reused), written as `{frame}.obj` and `motion.glb` into a folder
//! on a thread of its own, with a progress bar; the views stay live meanwhile.

use std::collections::HashMap;
use std::sync::mpsc::TryRecvError;

use iep_geom::Sequence;
use iep_infer::{Batch, InferError, Model, Retarget};

use super::*;
use crate::controls::Controls;
use crate::inference::{pipeline, result_for};

/// The glTF file's frame rate is the timeline's.
const GLB_NAME: &str = "motion.glb";

/// What the export thread reports.
enum Progress {
    /// Frames written so far.
    Frames(usize),
    /// The folder written, or why not.
    Done(Result<PathBuf, InferError>),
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
    route: Route,
    controls: Controls,
    refine: bool,
    axes: Axes,
    model: Option<(PathBuf, Device)>,
    cached: HashMap<usize, Arc<Mesh>>,
    out: PathBuf,
    fps: f32,
}

impl Work {
    /// Retargets and writes every frame, reporting each; then the glTF file.
    fn run(self, report: &dyn Fn(Progress)) -> Result<PathBuf, InferError> {
        let model = match (&self.model, self.route) {
            (Some((path, device)), Route::Model) => Some(Arc::new(Model::load(path, *device)?)),
            // Without a model, the model's route says there is none.
            _ => None,
        };
        let mut pipeline = pipeline(self.shape.clone(), model, self.refine, self.axes);
        let jobs: Vec<iep_infer::Job> = self
            .sequence
            .names()
            .iter()
            .map(|name| iep_infer::Job {
                name: name.clone(),
                origin: format!("{}, frame {name}", self.sequence.source()),
            })
            .collect();
        let glb = self.out.join(GLB_NAME);
        let batch = Batch {
            out: &self.out,
            skip_existing: false,
            glb: Some((&glb, self.fps)),
        };
        let frames = self.sequence.frames();
        // At rest the model's frames follow their anchor's correspondence, as on screen and
        // in `iep retarget`.
        let mapped = self.route == Route::Model && self.refine && self.controls.at_rest();
        let anchor = if mapped {
            pipeline.anchor_frame(frames)?
        } else {
            0
        };
        let mut motion = Retarget::new(anchor, frames[anchor].clone());
        batch.write(
            &jobs,
            |k| match self.cached.get(&k) {
                Some(mesh) => Ok(mesh.as_ref().clone()),
                None if mapped => motion.frame(&mut pipeline, k, &frames[k]),
                None => result_for(&mut pipeline, &frames[k], self.route, &self.controls),
            },
            |done, _| report(Progress::Frames(done)),
        )?;
        Ok(self.out)
    }
}

impl ViewerApp {
    /// Starts exporting the motion onto b into the motion export folder.
    pub(super) fn export_motion(&mut self, ctx: &egui::Context) {
        let Some(motion) = &self.motion else {
            self.status.error = Some(ViewerError::NoMotion);
            return;
        };
        if self.export.is_some() {
            return; // one at a time
        }
        let model = match &self.transfer.model {
            ModelState::Ready { path, .. } => Some((path.clone(), self.device)),
            _ => None,
        };
        let work = Work {
            sequence: motion.sequence.clone(),
            shape: self.scene.shape.mesh.clone(),
            route: self.transfer.route,
            controls: self.transfer.controls.clone(),
            refine: self.transfer.refine,
            axes: self.transfer.axes,
            model,
            cached: motion.cache.clone(),
            out: PathBuf::from(self.files.motion_export_path.trim()),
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

    /// Takes the export thread's reports.
    pub(super) fn poll_export(&mut self) {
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
                        Err(e) => self.status.error = Some(ViewerError::Export(e)),
                    }
                    self.export = None;
                    return;
                }
                Err(TryRecvError::Empty) => return,
                Err(TryRecvError::Disconnected) => {
                    self.status.error = Some(ViewerError::ExportStopped);
                    self.export = None;
                    return;
                }
            }
        }
    }

    /// The progress bar while an export runs.
    pub(super) fn export_ui(&self, ui: &mut egui::Ui) {
        if let Some(export) = &self.export {
            ui.add(
                egui::ProgressBar::new(export.written as f32 / export.total.max(1) as f32).text(
                    format!("exporting {} of {} frames", export.written, export.total),
                ),
            );
        }
    }

    /// Whether an export is under way.
    pub fn exporting(&self) -> bool {
        self.export.is_some()
    }
}
