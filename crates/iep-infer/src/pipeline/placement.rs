//! Where the model reads a mesh: turned into its canonical frame, then scaled into its units.

use iep_geom::glam::Vec3;
use iep_geom::{Frame, Mesh, Surface, unit_factor};

use crate::error::Result;
use crate::{Model, PoseCode};

/// How a mesh is put where the model reads it: turned into the canonical frame, then scaled
/// into the model's units.
#[derive(Debug, Clone, Copy)]
pub(super) struct Placement {
    frame: Frame,
    factor: f32,
}

impl Placement {
    /// The placement of `points` (their own frame: `frame`) for `model`.
    pub(super) fn new(frame: Frame, points: &[Vec3], model: &Model) -> Placement {
        let reference = model.metadata().normalisation.scale;
        let factor = unit_factor(&frame.to_canonical(points), reference) as f32;
        Placement { frame, factor }
    }

    pub(super) fn to_model(self, points: &[Vec3]) -> Vec<Vec3> {
        let turned = self.frame.to_canonical(points);
        turned.into_iter().map(|p| p * self.factor).collect()
    }

    pub(super) fn back_from_model(self, points: &[Vec3]) -> Vec<Vec3> {
        let scaled: Vec<Vec3> = points.iter().map(|&p| p / self.factor).collect();
        self.frame.from_canonical(&scaled)
    }
}

/// A pose source where the model reads it.
pub(super) enum Placed {
    Mesh(Mesh),
    Points(Vec<Vec3>),
}

impl Placed {
    /// The model's pose code of it.
    pub(super) fn encode(&self, model: &Model) -> Result<PoseCode> {
        match self {
            Placed::Mesh(mesh) => model.encode_pose(mesh),
            Placed::Points(points) => model.encode_points(points),
        }
    }

    /// Its surface, for the fit and the registration to match.
    pub(super) fn surface(&self) -> Surface {
        match self {
            Placed::Mesh(mesh) => Surface::of_mesh(mesh),
            Placed::Points(points) => Surface::of_points(points),
        }
    }
}
