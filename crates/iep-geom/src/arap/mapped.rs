//! Deformation transfer through a surface map: the poses of one mesh (a motion's frames, with
//! the pose source's faces) carried to a shape source of other faces, once the shape source is
//! known in one of those poses.
//!
//! Given the pose source at rest `a₀` (a motion's first frame), the shape source `b` and `b`
//! posed as `a₀` (`x₀`: a registered result, lying on `a₀`'s surface), each vertex of `b` maps
//! to the nearest point of `a₀`'s surface on a face that faces its way ([`SurfaceMap`]). For a
//! frame `aₜ`, the local step of the pose source's own ARAP (its one-rings at rest against
//! `aₜ`'s) gives a rotation a vertex of the pose source; each vertex of `b` takes the blend of
//! its mapped face's three (the map's weights on their quaternions, normalised), composed with
//! its own rotation from `b` to `x₀`; and the shape source's transfer ([`ShapeTransfer::solve`],
//! factored once) rebuilds `b`'s edges so turned, pulled weakly to the mapped points of `aₜ`.
//! At `aₜ = a₀` that is `x₀`'s rotations, so the first frame comes back as `x₀` rebuilt on
//! `b`'s edges; every rotation is the pose source's own, so frames change as smoothly as the
//! motion does.

use glam::{DMat3, DQuat, Vec3};
use rayon::prelude::*;

use super::{ShapeTransfer, TransferOptions};
use crate::error::{GeomError, Result};
use crate::mesh::Mesh;
use crate::surface_map::SurfaceMap;

/// The transfer of one pose source's deformations onto one shape source of other faces (see
/// the module's documentation): built once from the pose source at rest and the shape source
/// posed there, then any number of frames.
///
/// ```
/// use glam::{Quat, Vec3};
/// use iep_geom::{MappedTransfer, TransferOptions};
/// use iep_geom::primitives::cylinder;
/// // A tube (the pose source) and a finer tube of other faces (the shape source), the same
/// // body: b posed as a₀ is b itself.
/// let a = cylinder(9, 12, 0.3, 2.0);
/// let b = cylinder(17, 20, 0.3, 2.0);
/// let transfer = MappedTransfer::new(&a, &b, b.positions(), TransferOptions::default()).unwrap();
/// // A frame of a: the whole tube turned and moved; b follows it.
/// let turn = Quat::from_rotation_x(0.6);
/// let frame: Vec<Vec3> = a.positions().iter().map(|&p| turn * p + Vec3::Y).collect();
/// let moved = transfer.transfer(&frame).unwrap();
/// for (p, q) in moved.positions().iter().zip(b.positions()) {
///     assert!(p.distance(turn * *q + Vec3::Y) < 0.02); // a's chords are within 1 cm of b
/// }
/// ```
#[derive(Debug)]
pub struct MappedTransfer {
    /// The pose source at rest, for its local steps.
    pose: ShapeTransfer,
    /// The shape source, for its global step.
    shape: ShapeTransfer,
    map: SurfaceMap,
    /// Each vertex of the shape source's rotation into the pose source's rest pose.
    posed: Vec<DMat3>,
}

impl MappedTransfer {
    /// The transfer from `pose` (the pose source at rest) onto `shape`, `posed` being the
    /// shape source's vertices in `pose`'s pose, solved on the shape source with `options`
    /// (its position weight: how hard each vertex is pulled to its mapped point). Errors:
    /// `posed` of another vertex count than `shape`, or a mesh the transfer cannot factor.
    pub fn new(
        pose: &Mesh,
        shape: &Mesh,
        posed: &[Vec3],
        options: TransferOptions,
    ) -> Result<MappedTransfer> {
        if posed.len() != shape.vertex_count() {
            return Err(GeomError::TopologyMismatch(format!(
                "{} posed vertices for a shape source of {}",
                posed.len(),
                shape.vertex_count()
            )));
        }
        let posed_mesh = shape.with_positions(posed.to_vec())?;
        let normals = posed_mesh.vertex_normals();
        let map = SurfaceMap::nearest(posed, Some(&normals), pose)?;
        let shape_transfer = ShapeTransfer::new(shape, options)?;
        let rotations = shape_transfer.rotations(&posed_mesh)?;
        Ok(MappedTransfer {
            pose: ShapeTransfer::new(pose, TransferOptions::default())?,
            shape: shape_transfer,
            map,
            posed: rotations,
        })
    }

    /// The shape source in the pose of `frame` (the pose source's vertices in another pose).
    /// Errors: another vertex count than the pose source's.
    pub fn transfer(&self, frame: &[Vec3]) -> Result<Mesh> {
        let rest = self.pose.rest();
        let frame_mesh = rest.with_positions(frame.to_vec())?;
        let turns: Vec<DQuat> = self
            .pose
            .rotations(&frame_mesh)?
            .par_iter()
            .map(|r| DQuat::from_mat3(r).normalize())
            .collect();
        let rotations: Vec<DMat3> = self
            .map
            .blend(|[a, b, c], w| {
                // The weighted mean of the three quaternions, each on the first one's side
                // (q and −q are one rotation), normalised: the blend of nearby rotations.
                let first = turns[a as usize];
                let side = |q: DQuat| if q.dot(first) < 0.0 { -q } else { q };
                let blended = first * f64::from(w.x)
                    + side(turns[b as usize]) * f64::from(w.y)
                    + side(turns[c as usize]) * f64::from(w.z);
                DMat3::from_quat(blended.normalize())
            })
            .into_par_iter()
            .zip(&self.posed)
            .map(|(turn, &posed)| turn * posed)
            .collect();
        let targets = self.map.apply(frame)?;
        self.shape.solve(&rotations, &targets)
    }
}
