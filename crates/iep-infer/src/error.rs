//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in iep-infer. Each says what was expected and what was found.
#[derive(Debug, thiserror::Error)]
pub enum InferError {
    /// A device name that is not `cpu`, `cuda`, `cuda:N` or `best`.
    #[error("unknown device {0:?}: expected cpu, cuda, cuda:N or best")]
    UnknownDevice(String),
    /// A CUDA device that the linked libtorch does not see.
    #[error("CUDA device {index} was asked for, but libtorch sees {available} CUDA device(s)")]
    CudaUnavailable {
        /// The index asked for.
        index: usize,
        /// How many devices libtorch sees (0 with a CPU-only libtorch or no GPU).
        available: usize,
    },
    /// The model file does not exist or cannot be read.
    #[error("{}: cannot read the model: {error}", path.display())]
    Io {
        /// The model file.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// libtorch could not load the file as a TorchScript archive.
    #[error("{}: not a TorchScript model (expected a file saved by torch.jit.save, as `python -m iep_train.export` writes): {message}", path.display())]
    NotTorchScript {
        /// The model file.
        path: PathBuf,
        /// libtorch's first line.
        message: String,
    },
    /// The model lacks a method of the model contract, or it failed on a probe input.
    #[error("{}: the model has no working `{method}` method as the model contract needs: {message}", path.display())]
    MissingMethod {
        /// The model file.
        path: PathBuf,
        /// The method.
        method: &'static str,
        /// What libtorch said.
        message: String,
    },
    /// The metadata is not the contract's JSON.
    #[error("{}: bad metadata: {message}", path.display())]
    Metadata {
        /// The model file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The model's metadata format is not the one this version reads.
    #[error("{}: model format {found}, but this iep-infer reads format {expected}", path.display())]
    Format {
        /// The model file.
        path: PathBuf,
        /// The format this crate supports.
        expected: i64,
        /// The model's.
        found: i64,
    },
    /// A tensor of the wrong shape, from the model or given to it.
    #[error("{what}: expected shape {expected}, found {found:?}")]
    Shape {
        /// Which tensor.
        what: String,
        /// The shape expected, in words.
        expected: String,
        /// The shape found.
        found: Vec<i64>,
    },
    /// libtorch failed while running the model.
    #[error("libtorch: {0}")]
    Torch(String),
    /// The model's result is not a valid mesh (NaN, say).
    #[error("the model's result: {0}")]
    Mesh(#[from] iep_geom::GeomError),
    /// A mesh or point set that cannot be read or written (the error names the file), or a
    /// pair the geometric method cannot take.
    #[error(transparent)]
    Geom(iep_geom::GeomError),
    /// A folder for results that cannot be made.
    #[error("{}: cannot create the folder: {error}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// Two results of a batch would be written to one file.
    #[error("{first} and {second} would both be written to {}: rename one", path.display())]
    SameOutput {
        /// The first job's pose source.
        first: String,
        /// The second's.
        second: String,
        /// The output both would write.
        path: PathBuf,
    },
    /// The geometric transfer (or the refinement of a model's result) failed.
    #[error("the geometric transfer: {0}")]
    Transfer(iep_geom::GeomError),
    /// A bundled file (the model, a sample mesh) is in none of the places it is looked for.
    #[error(
        "there is no bundled {name}: looked in {}",
        looked.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    MissingAsset {
        /// The file's name.
        name: String,
        /// Every place it was looked for, in order.
        looked: Vec<PathBuf>,
    },
    /// A pose needs the model (it does not share the shape source's faces, or the model
    /// method was asked for), and the model could not be had.
    #[error("{why}, so it needs the model: {source}")]
    ModelNeeded {
        /// Why the model is needed.
        why: &'static str,
        /// Why there is none.
        source: Box<InferError>,
    },
    /// A pipeline told to work without a model was asked for the model.
    #[error("no model was given (only the geometric method works without one)")]
    NoModel,
}

impl From<tch::TchError> for InferError {
    fn from(e: tch::TchError) -> Self {
        InferError::Torch(first_line(&e.to_string()))
    }
}

/// libtorch errors carry a C++ backtrace after the first line.
pub(crate) fn first_line(message: &str) -> String {
    message.lines().next().unwrap_or("").trim().to_string()
}

/// Shorthand for results in this crate.
pub type Result<T> = std::result::Result<T, InferError>;
