//! # iep-infer
//!
//! Runs the TorchScript pose-transfer models that python-train exports, through `tch`
//! (libtorch 2.15.0), on CPU or CUDA.
//!
//! A model follows the model contract (`docs/MODEL_CONTRACT.md`): `encode_pose`, `decode`,
//! `forward` and `metadata`. [`Model::load`] checks it and turns every mismatch into an
//! [`InferError`] that says what was expected and what was found; libtorch's own errors are
//! caught, never a panic. [`Pipeline`] is the one transfer policy every front end follows: the
//! method ([`Method`]: geometric where pose and shape source share faces, the model
//! otherwise), the refinement of the model's results, and the shape source's factorisations,
//! kept for every pose put on it; [`Batch`] writes many results into a folder, and
//! [`bundled`] finds the bundled model and sample meshes at run time. The `iep` binary does
//! batch work from the command line.
//!
//! ```
//! use iep_infer::Device;
//! assert_eq!("cuda:1".parse::<Device>().unwrap(), Device::Cuda(1));
//! assert_eq!(Device::Cpu.to_string(), "cpu");
//! ```

mod assets;
mod batch;
mod device;
mod error;
mod metadata;
mod model;
mod pipeline;
mod pose;
mod source;

pub use assets::bundled;
pub use batch::{Batch, Job, Written};
pub use device::Device;
pub use error::{InferError, Result};
pub use iep_geom::{Method, Route};
pub use metadata::{Metadata, Normalisation, PosePca};
pub use model::{FORMAT, MIN_VERTICES, Model};
pub use pipeline::{Codes, MAPPED_POSITION_WEIGHT, Motion, Pipeline, Retarget, Settings};
pub use pose::PoseCode;
pub use source::{ModelSource, PoseSource};
