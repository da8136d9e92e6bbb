//! The viewer's one error type: what the panel shows in red, and what `ViewerApp::new`
//! returns. Each says what went wrong and, where there is one, which file.

use iep_geom::GeomError;
use iep_infer::InferError;

use crate::render::RenderError;

/// Everything that can go wrong in the viewer.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// A mesh, motion or image that cannot be read or written (the error names the file).
    #[error(transparent)]
    Geom(#[from] GeomError),
    /// The model, or a transfer (the model, the geometric transfer, the refinement).
    #[error(transparent)]
    Infer(#[from] InferError),
    /// The GPU side: no adapter, or reading the views back.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// Exporting the motion failed.
    #[error("exporting the motion: {0}")]
    Export(InferError),
    /// The export thread ended without saying how.
    #[error("the motion export stopped")]
    ExportStopped,
    /// An export of the result before there is one.
    #[error("no result to export yet")]
    NoResult,
    /// An export of the motion without one.
    #[error("no motion to export: open one (--motion or drop a folder)")]
    NoMotion,
    /// eframe was started with another renderer.
    #[error("the viewer needs eframe's wgpu renderer")]
    NoWgpu,
}
