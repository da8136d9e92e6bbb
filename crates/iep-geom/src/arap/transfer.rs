//! The pose transfer through vertex correspondence: [`ShapeTransfer`] factors a shape source
//! once and puts any number of poses (or blends of one) on it.

use glam::{DMat3, Vec3};
use rayon::prelude::*;

use super::{Arap, Constraints, rotation_power};
use crate::error::{GeomError, Result};
use crate::mesh::Mesh;

/// The options of the pose transfer through vertex correspondence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferOptions {
    /// Local–global iterations (≥ 1). The first takes its rotations from the pose source, each
    /// further one from the previous result; with the weak position pull, further iterations
    /// drift back towards the shape source's pose, so one is the default.
    pub iterations: usize,
    /// The soft weight pulling every vertex to the pose source, relative to the stiffness
    /// matrix's mean diagonal (see [`Constraints`]): small, so that it only fixes the
    /// position; larger values keep more of the pose source's own edge lengths.
    pub position_weight: f64,
    /// Whether the shape source's parts (where it is made of several) are linked into one body
    /// ([`Arap::with_linked_parts`]): for carrying it onto a model's result, whose parts may
    /// have drifted apart; not for the transfer through correspondence, where the pose
    /// source's own parts articulate.
    pub link_parts: bool,
}

impl Default for TransferOptions {
    /// One iteration, position weight `1e-5`, parts not linked.
    fn default() -> Self {
        Self {
            iterations: 1,
            position_weight: 1e-5,
            link_parts: false,
        }
    }
}

impl TransferOptions {
    /// The options for refining a learned model's result (which has the shape source's
    /// vertices) onto the shape source: 30 iterations with position weight `2e-4`. The
    /// result's rotations are inconsistent where a network distorts the body, and the position
    /// pull holds on to that distortion: more local–global iterations with a weak pull rebuild
    /// the shape source's edges while keeping the result's pose (a weaker pull or many more
    /// iterations drift back towards the shape source's own pose). Chosen on 24 pairs of the
    /// default synthetic set's unseen_both split with the bundled model of the time (its
    /// 22,044-iteration predecessor; the table is in docs/TRAINING.md): 15.4 cm / 4.5 % from
    /// the ground truth (vertex / edge-length error), against 15.3 cm / 6.3 % with 10
    /// iterations at `1e-3`; smoothing the rotations over neighbourhoods before the solve did
    /// worse. The shape source's parts are linked, so that a character made of many comes
    /// back in one piece (characters of the shared data folder: 1.99× "shape unchanged"
    /// without links, 1.20× with, docs/EVALUATION.md).
    pub const REFINE: TransferOptions = TransferOptions {
        iterations: 30,
        position_weight: 2e-4,
        link_parts: true,
    };
}

/// A prefactored pose transfer onto one shape source: build once, transfer many poses (or
/// blends of one pose, see [`ShapeTransfer::transfer_blend`]).
///
/// ```
/// use iep_geom::{ShapeTransfer, TransferOptions, primitives};
/// let shape = primitives::icosphere(2);
/// let transfer = ShapeTransfer::new(&shape, TransferOptions::default()).unwrap();
/// let same = transfer.transfer(&shape).unwrap();
/// assert!(same.positions().iter().zip(shape.positions()).all(|(a, b)| a.distance(*b) < 1e-5));
/// ```
#[derive(Debug)]
pub struct ShapeTransfer {
    arap: Arap,
    options: TransferOptions,
}

impl ShapeTransfer {
    /// Factors the transfer's system for `shape` (the shape source).
    pub fn new(shape: &Mesh, options: TransferOptions) -> Result<Self> {
        if options.iterations == 0 {
            return Err(GeomError::InvalidArgument(
                "the transfer needs at least one iteration".into(),
            ));
        }
        if !(options.position_weight.is_finite() && options.position_weight > 0.0) {
            return Err(GeomError::InvalidArgument(format!(
                "the position weight must be finite and positive, not {}",
                options.position_weight
            )));
        }
        let constraints =
            Constraints::soft_everywhere(shape.vertex_count(), options.position_weight);
        Ok(Self {
            arap: if options.link_parts {
                Arap::with_linked_parts(shape, &constraints)?
            } else {
                Arap::new(shape, &constraints)?
            },
            options,
        })
    }

    /// The shape source.
    pub fn rest(&self) -> &Mesh {
        self.arap.rest()
    }

    /// The shape source in the pose of `pose`, which must share its topology.
    pub fn transfer(&self, pose: &Mesh) -> Result<Mesh> {
        self.transfer_blend(pose, 1.0)
    }

    /// The per-vertex rotations from the shape source's one-rings to `pose`'s: the local step
    /// of the transfer's first iteration.
    pub fn rotations(&self, pose: &Mesh) -> Result<Vec<DMat3>> {
        self.arap.rest().same_topology(pose)?;
        self.arap.rotations(pose.positions())
    }

    /// The transfer with the rotations blended from identity (`t = 0`, the shape source as it
    /// is) to the pose's (`t = 1`, [`ShapeTransfer::transfer`]); `t` outside `[0, 1]`
    /// extrapolates. Each rotation is raised to the power `t` (same axis, `t` times the angle)
    /// and the position target moves from the shape source to the pose source.
    pub fn transfer_blend(&self, pose: &Mesh, t: f64) -> Result<Mesh> {
        let rotations = self.rotations(pose)?;
        self.solve_blend(pose, &rotations, t)
    }

    /// [`ShapeTransfer::transfer_blend`] with the rotations already computed by
    /// [`ShapeTransfer::rotations`] (a slider over `t` needs them once).
    pub fn solve_blend(&self, pose: &Mesh, rotations: &[DMat3], t: f64) -> Result<Mesh> {
        let shape = self.arap.rest();
        shape.same_topology(pose)?;
        let blended: Vec<DMat3> = rotations
            .par_iter()
            .map(|&r| rotation_power(r, t))
            .collect();
        let targets: Vec<Vec3> = shape
            .positions()
            .iter()
            .zip(pose.positions())
            .map(|(&s, &p)| s.lerp(p, t as f32))
            .collect();
        self.solve(&blended, &targets)
    }

    /// The shape source with its one-rings turned by `rotations` (one a vertex) and pulled,
    /// with the transfer's weak position weight, to `targets` (one a vertex): the global step,
    /// then the options' further iterations. What [`ShapeTransfer::transfer`] does with the
    /// rotations of a pose source; a deformation carried from elsewhere brings its own
    /// ([`super::MappedTransfer`]).
    ///
    /// ```
    /// use glam::{DMat3, Vec3};
    /// use iep_geom::{ShapeTransfer, TransferOptions, primitives};
    /// let shape = primitives::icosphere(2);
    /// let transfer = ShapeTransfer::new(&shape, TransferOptions::default()).unwrap();
    /// let turn = DMat3::from_rotation_z(0.5);
    /// let targets: Vec<Vec3> =
    ///     shape.positions().iter().map(|p| (turn * p.as_dvec3()).as_vec3()).collect();
    /// let turned = transfer.solve(&vec![turn; shape.vertex_count()], &targets).unwrap();
    /// assert!(turned.positions().iter().zip(&targets).all(|(a, b)| a.distance(*b) < 1e-4));
    /// ```
    pub fn solve(&self, rotations: &[DMat3], targets: &[Vec3]) -> Result<Mesh> {
        let mut current = self.arap.solve(rotations, targets)?;
        for _ in 1..self.options.iterations {
            current = self.arap.solve(&self.arap.rotations(&current)?, targets)?;
        }
        self.arap.rest().with_positions(current)
    }
}

/// The shape source `shape` in the pose of `pose`, through their shared vertex order: one
/// [`ShapeTransfer`] built and used once (build a [`ShapeTransfer`] to transfer many poses onto
/// one shape).
///
/// Errors: the meshes do not share one topology ([`GeomError::TopologyMismatch`]), or options
/// out of range.
pub fn correspondence_transfer(
    pose: &Mesh,
    shape: &Mesh,
    options: &TransferOptions,
) -> Result<Mesh> {
    shape.same_topology(pose)?;
    ShapeTransfer::new(shape, *options)?.transfer(pose)
}
