//! What a pipeline's inputs come from: a pose source (a mesh, or a point set) and the model.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use iep_geom::Mesh;
use iep_geom::glam::Vec3;

use crate::Model;
use crate::error::{InferError, Result};

/// A pose source: a mesh, or a point set (a file without faces), whose pose only the model
/// can read (its pose encoder takes points).
#[derive(Debug, Clone)]
pub enum PoseSource {
    /// A mesh.
    Mesh(Arc<Mesh>),
    /// Points without faces.
    Points(Vec<Vec3>),
}

impl PoseSource {
    /// Reads a mesh, or a point set where the file has no faces (OBJ or PLY by extension).
    pub fn read(path: impl AsRef<Path>) -> Result<PoseSource> {
        let path = path.as_ref();
        match iep_geom::load_mesh(path) {
            Ok(mesh) => Ok(PoseSource::from(mesh)),
            // Only a file without faces reads as points where it does not read as a mesh.
            Err(not_a_mesh) => match iep_geom::load_points(path) {
                Ok(points) => Ok(PoseSource::Points(points)),
                Err(_) => Err(InferError::Geom(not_a_mesh)),
            },
        }
    }

    /// The mesh, or `None` for a point set.
    pub fn mesh(&self) -> Option<&Mesh> {
        match self {
            PoseSource::Mesh(mesh) => Some(mesh),
            PoseSource::Points(_) => None,
        }
    }
}

impl From<Mesh> for PoseSource {
    fn from(mesh: Mesh) -> PoseSource {
        PoseSource::Mesh(Arc::new(mesh))
    }
}

impl From<Arc<Mesh>> for PoseSource {
    fn from(mesh: Arc<Mesh>) -> PoseSource {
        PoseSource::Mesh(mesh)
    }
}

/// Where a pipeline's model comes from.
#[derive(Debug, Clone)]
pub enum ModelSource {
    /// The bundled `model.pt` (found by [`crate::bundled`]), loaded the first time a pose
    /// needs it.
    Bundled,
    /// This file, loaded the first time a pose needs it.
    File(PathBuf),
    /// This model, loaded already.
    Loaded(Arc<Model>),
    /// None: only the geometric method works.
    None,
}
