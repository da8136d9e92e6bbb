//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in `iep-geom`.
///
/// File errors name the file (and the line, where the format has lines); mesh errors name the
/// element (face or vertex index) that is wrong.
#[derive(Debug, thiserror::Error)]
pub enum GeomError {
    /// The file could not be opened, read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (part of the message, so not also a `source`).
        error: std::io::Error,
    },
    /// A write ran out of room: the disk is full or a file-size limit (`ulimit -f`) was
    /// reached. The file written to is as it was before the write.
    #[error("{}: no space to write it ({error}); the previous file, if any, is unchanged", path.display())]
    NoSpace {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// A line of a text file (OBJ, ASCII PLY) or a PLY header could not be parsed.
    #[error("{}, line {line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The 1-based line number.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The file is readable but does not hold what a mesh file must (no vertex element, an
    /// unknown extension, a binary payload cut short…).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The mesh read from `origin` (a file, or "mesh" for one built in memory) is invalid.
    #[error("{origin}: {problem}")]
    InvalidMesh {
        /// Where the mesh came from.
        origin: String,
        /// The element that is wrong.
        problem: MeshProblem,
    },
    /// A frame of a sequence cannot be read or does not share the first frame's faces.
    #[error("{sequence}, frame {frame} ({name}): {error}")]
    Frame {
        /// The sequence (a folder, or `FILE.hdf5:KEY`).
        sequence: String,
        /// The frame's index, from 0.
        frame: usize,
        /// The frame's name (its file's stem, or its number).
        name: String,
        /// What is wrong with it.
        error: Box<GeomError>,
    },
    /// Two meshes that must share one topology do not.
    #[error("the meshes do not share one topology: {0}")]
    TopologyMismatch(String),
    /// The geometric method was asked for a pose source without the shape source's faces.
    #[error(
        "the geometric method needs a pose source with the shape source's faces ({0}); use \
         the model or auto method"
    )]
    NeedsSharedFaces(String),
    /// A vertex index passed to a query is not a vertex of the mesh.
    #[error("vertex {vertex} is out of range: the mesh has {vertex_count} vertices")]
    VertexOutOfRange {
        /// The index given.
        vertex: usize,
        /// The mesh's vertex count.
        vertex_count: usize,
    },
    /// A patch of `k` vertices was asked for around `seed`, but fewer are reachable from it.
    #[error(
        "a patch of {k} vertices around vertex {seed} was asked for, but only {reachable} vertices are reachable from it"
    )]
    PatchTooLarge {
        /// The seed vertex.
        seed: u32,
        /// The patch size asked for.
        k: usize,
        /// The size of the seed's connected component.
        reachable: usize,
    },
    /// A dense result would exceed the memory budget it was given.
    #[error("{what} needs {needed_bytes} bytes, over the budget of {budget_bytes} bytes")]
    MemoryBudget {
        /// What was asked for.
        what: String,
        /// The bytes it would take.
        needed_bytes: u64,
        /// The budget.
        budget_bytes: u64,
    },
    /// A linear system that must be positive definite is not (and so cannot be factored).
    #[error("{0}")]
    NotPositiveDefinite(String),
    /// An argument outside its documented range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
}

/// What is wrong with a mesh's elements. Wrapped in [`GeomError::InvalidMesh`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshProblem {
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has {vertex_count} vertices")]
    FaceIndexOutOfRange {
        /// The 0-based face index.
        face: usize,
        /// The offending 0-based vertex index.
        index: i64,
        /// The mesh's vertex count.
        vertex_count: usize,
    },
    /// A vertex has a NaN or infinite coordinate.
    #[error("vertex {vertex} has a non-finite coordinate {position:?}")]
    NonFiniteCoordinate {
        /// The 0-based vertex index.
        vertex: usize,
        /// Its coordinates.
        position: [f32; 3],
    },
    /// The mesh has no faces.
    #[error("the mesh has no faces")]
    NoFaces,
}

/// Shorthand for results in this crate.
pub type Result<T> = std::result::Result<T, GeomError>;
