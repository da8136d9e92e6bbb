//! # iep-geom
//!
//! The geometry of IEP-GAN pose transfer, in one place: meshes and their [`Topology`], OBJ and
//! PLY [`io`], uniform and cotangent Laplacians, Laplacian smoothing and the smoothing group
//! `L_group`, the per-vertex distortion ranking that picks patch seeds, Dijkstra patch
//! geodesics, the evaluation metrics, and an as-rigid-as-possible ([`Arap`]) solver with the pose
//! transfer through vertex correspondence ([`correspondence_transfer`]). python-train uses these same functions through the
//! `iep_geom` Python binding.
//!
//! Conventions: positions are `f32` ([`glam::Vec3`]), sums accumulate in `f64`; the Laplacian is
//! negative semi-definite (libigl's sign, see [`laplacian`]); geodesic distances are `f32`
//! with `INFINITY` for unreachable vertices.
//!
//! Feature `motion` (on by default): motion sequences, `Sequence` (a folder of frames or a
//! DFAUST HDF5 entry) and `io::write_motion_glb` (animated glTF). The Python binding builds
//! without it.
//!
//! ```
//! use iep_geom::{Connectivity, GeodesicGraph, distortion_ranking, primitives, top_n};
//! let body = primitives::icosphere(3);
//! let seeds = top_n(&distortion_ranking(&body), 4);
//! let graph = GeodesicGraph::new(&body, Connectivity::Edges);
//! let patches = graph.regional(&seeds, 100).unwrap();
//! assert_eq!(patches[0].distances.size(), 100);
//! ```

mod allocator;
pub mod arap;
pub mod error;
pub mod frame;
pub mod fs;
pub mod geodesic;
pub mod io;
pub mod laplacian;
pub mod mesh;
pub mod method;
pub mod metrics;
pub mod nearest_pose;
pub mod primitives;
pub mod ranking;
pub mod register;
#[cfg(feature = "motion")]
pub mod sequence;
#[cfg(test)]
mod shared_data;
pub mod smoothing;
pub mod surface;
pub mod surface_map;
pub mod topology;
pub mod units;

pub use allocator::keep_freed_memory;
pub use arap::{
    Arap, Constraints, MappedTransfer, ShapeTransfer, TransferOptions, correspondence_transfer,
};
pub use error::{GeomError, MeshProblem, Result};
pub use frame::{Axes, Axis, Frame};
pub use geodesic::{
    Connectivity, DEFAULT_ALL_PAIRS_BUDGET, DEFAULT_PATCH_SIZE, DistanceMatrix, GeodesicGraph,
    Patch, PathIncidence, PathTrees, links, regional_batch,
};
pub use io::{load_mesh, load_points, save_mesh};
pub use laplacian::{cotan_laplacian, cotan_weights, mass_matrix, uniform_laplacian};
pub use mesh::{Mesh, Validation, bounding_box, bounding_box_center};
pub use method::{Method, Route};
pub use metrics::{
    DEFAULT_DISTORTION_SAMPLES, disentanglement_error, edge_length_error, geodesic_distortion,
    geodesic_distortion_per_vertex, pmd,
};
pub use nearest_pose::nearest_pose;
pub use ranking::{DEFAULT_SEEDS, distortion_ranking, distortion_ranking_pair, top_n};
pub use register::{RegisterOptions, Registration};
#[cfg(feature = "motion")]
pub use sequence::Sequence;
pub use smoothing::{
    DEFAULT_LAMBDA, GROUP_ITERATIONS, SmoothedCopy, laplacian_group, smooth, smooth_many,
};
pub use surface::Surface;
pub use surface_map::SurfaceMap;
pub use topology::Topology;
pub use units::unit_factor;

pub use glam;
pub use sprs;
