//! As-rigid-as-possible deformation (Sorkine and Alexa 2007) and the pose transfer through
//! vertex correspondence built on it.
//!
//! The ARAP energy of positions `x` against a rest shape `s` is
//! `Σ_i Σ_{j ∈ N(i)} w_ij ‖(x_i − x_j) − R_i (s_i − s_j)‖²` with `w_ij` the rest shape's
//! cotangent weights, clamped at zero so that the system stays positive semi-definite. It is
//! minimised by alternating two steps:
//! - the **local step** ([`Arap::rotations`]): each `R_i` is the rotation nearest to the
//!   cotangent-weighted covariance `Σ_j w_ij (x_i − x_j)(s_i − s_j)ᵀ` of the vertex's one-ring
//!   (3 × 3 SVD, the sign fixed so that `det R_i = +1`), all vertices in parallel;
//! - the **global step** ([`Arap::solve`]): with the rotations fixed the energy is quadratic,
//!   `(K + C) x = b + C t` with `K` the stiffness matrix (`−L`, see [`crate::laplacian`]),
//!   `b_i = Σ_j (w_ij / 2)(R_i + R_j)(s_i − s_j)`, `C` the diagonal of soft constraint weights
//!   and `t` their targets; hard constraints are eliminated from the unknowns.
//!
//! [`Arap`] factors `K + C` once (sparse Cholesky, faer's LLᵀ, its unknowns in the topology's
//! fill-reducing [`crate::Topology::elimination_order`]) and answers any number of local and global steps for that rest shape and those
//! constrained vertices; targets can change between solves.
//!
//! **Pose transfer through vertex correspondence** ([`correspondence_transfer`]): the rest shape
//! is the shape source, the rotations are those that take its one-rings to the pose source's,
//! every vertex is pulled to the pose source with a tiny weight (which only fixes the
//! position: the Laplacian alone does not see translations), and one global solve rebuilds
//! the shape source's own edges, rotated. Meshes must share one topology (one vertex order).
//!
//! ```
//! use glam::{Quat, Vec3};
//! use iep_geom::{correspondence_transfer, primitives, TransferOptions};
//! let shape = primitives::icosphere(2);
//! // The pose source: the same mesh, turned a quarter about z and moved.
//! let turn = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
//! let pose = shape
//!     .with_positions(shape.positions().iter().map(|&p| turn * p + Vec3::X).collect())
//!     .unwrap();
//! let result = correspondence_transfer(&pose, &shape, &TransferOptions::default()).unwrap();
//! for (r, p) in result.positions().iter().zip(pose.positions()) {
//!     assert!(r.distance(*p) < 1e-4);
//! }
//! ```

mod mapped;
mod rotation;
mod springs;
mod system;
#[cfg(test)]
mod tests;
mod transfer;

use glam::{DMat3, DVec3, Vec3};
use rayon::prelude::*;

use crate::error::{GeomError, Result};
use crate::mesh::Mesh;
pub use mapped::MappedTransfer;
use rotation::outer;
pub use rotation::{nearest_rotation, rotation_power};
use springs::Springs;
use system::{Factor, check_every_body_is_held, constrained_vertices, factor_system};
pub use transfer::{ShapeTransfer, TransferOptions, correspondence_transfer};

/// The vertices an [`Arap`] solver holds at targets.
///
/// Soft weights are relative to the mean diagonal of the stiffness matrix (the mean over
/// vertices of `Σ_j w_ij`), so the same weight means the same on any mesh and at any scale: `1`
/// pulls a vertex about as hard as its neighbours hold it, `1e3` pins it nearly exactly.
///
/// ```
/// let pins = iep_geom::Constraints { hard: vec![0, 1], soft: vec![(5, 10.0)] };
/// assert_eq!(pins.hard.len(), 2);
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Constraints {
    /// Vertices held exactly at their targets (removed from the unknowns).
    pub hard: Vec<u32>,
    /// Vertices pulled towards their targets, each with its relative weight (> 0).
    pub soft: Vec<(u32, f64)>,
}

impl Constraints {
    /// Every one of `n` vertices pulled softly with the same relative `weight`.
    ///
    /// ```
    /// let all = iep_geom::Constraints::soft_everywhere(3, 1e-5);
    /// assert_eq!(all.soft, vec![(0, 1e-5), (1, 1e-5), (2, 1e-5)]);
    /// ```
    pub fn soft_everywhere(n: usize, weight: f64) -> Self {
        Self {
            hard: Vec::new(),
            soft: (0..n as u32).map(|v| (v, weight)).collect(),
        }
    }
}

/// An ARAP solver for one rest shape and one set of constrained vertices: the system is
/// factored once, in [`Arap::new`]; local and global steps are then cheap.
///
/// ```
/// use glam::Vec3;
/// use iep_geom::{Arap, Constraints, primitives};
/// // A strip of 8 × 1 cells: hold the left end, lift the right end.
/// let strip = primitives::grid(8, 1, 0.25);
/// let ends: Vec<u32> = (0..strip.vertex_count() as u32)
///     .filter(|&v| {
///         let x = strip.positions()[v as usize].x;
///         x < 0.01 || x > 1.99
///     })
///     .collect();
/// let arap = Arap::new(&strip, &Constraints { hard: ends.clone(), soft: vec![] }).unwrap();
/// let mut targets = strip.positions().to_vec();
/// for &v in &ends {
///     if targets[v as usize].x > 1.0 {
///         targets[v as usize].z += 0.5;
///     }
/// }
/// let bent = arap.deform(strip.positions(), &targets, 10).unwrap();
/// assert_eq!(bent[ends[0] as usize], targets[ends[0] as usize]); // hard: exact
/// assert!(bent.iter().any(|p| p.z > 0.1 && p.z < 0.4)); // the middle follows
/// ```
pub struct Arap {
    rest: Mesh,
    /// The rest shape's edges with their clamped cotangent weights, and the links between its
    /// parts.
    springs: Springs,
    /// For every vertex, its unknown's index, or `None` for a hard-constrained vertex.
    unknown: Vec<Option<u32>>,
    /// The soft constraints with absolute weights, as a diagonal over the vertices.
    soft: Vec<f64>,
    mean_diagonal: f64,
    factor: Factor,
}

impl std::fmt::Debug for Arap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Arap")
            .field("vertices", &self.rest.vertex_count())
            .field("part links", &self.springs.link_count())
            .field("hard", &self.unknown.iter().filter(|u| u.is_none()).count())
            .field("soft", &self.soft.iter().filter(|&&w| w > 0.0).count())
            .finish()
    }
}

impl Arap {
    /// Builds and factors the global step's system for `rest` with `constraints`, every
    /// connected component of `rest` its own body.
    ///
    /// Errors: a constrained vertex out of range, a vertex both hard and soft or listed twice,
    /// a soft weight that is not finite and positive, no constraint at all, or a system that is
    /// not positive definite (a connected component with no constrained vertex, for instance).
    pub fn new(rest: &Mesh, constraints: &Constraints) -> Result<Self> {
        Self::build(rest, constraints, false)
    }

    /// [`Arap::new`] with the parts of a mesh made of several (a robot's plates, clothes, a
    /// character's separate eyes) linked where they lie close at rest, so that they turn and
    /// move as one body: each vertex to the nearest vertex of another part within twice the
    /// mean edge length (or 1.5 times its part's smallest gap, so that every part is linked to
    /// its nearest), with a typical edge's weight. A component is then refused only where no
    /// vertex of it or of the parts linked to it is constrained.
    ///
    /// ```
    /// use glam::Vec3;
    /// use iep_geom::{Arap, Constraints, Mesh};
    /// // Two triangles a hair apart: hold the first, pull nothing on the second.
    /// let two = Mesh::new(
    ///     vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::X * 1.01, Vec3::X * 2.0, Vec3::new(1.01, 1.0, 0.0)],
    ///     vec![[0, 1, 2], [3, 4, 5]],
    /// ).unwrap();
    /// let held = Constraints { hard: vec![0, 1, 2], soft: vec![] };
    /// assert!(Arap::new(&two, &held).is_err()); // the second triangle is free
    /// assert!(Arap::with_linked_parts(&two, &held).is_ok()); // it hangs on the first
    /// ```
    pub fn with_linked_parts(rest: &Mesh, constraints: &Constraints) -> Result<Self> {
        Self::build(rest, constraints, true)
    }

    fn build(rest: &Mesh, constraints: &Constraints, link_parts: bool) -> Result<Self> {
        let n = rest.vertex_count();
        let springs = Springs::of(rest, link_parts);
        let topology = rest.topology();
        let diagonal: Vec<f64> = (0..n)
            .map(|i| springs.ring(topology, i).map(|(_, w)| w).sum())
            .collect();
        let mean_diagonal = diagonal.iter().sum::<f64>() / n as f64;
        if mean_diagonal <= 0.0 {
            return Err(GeomError::InvalidArgument(
                "the rest shape has no edge of positive cotangent weight".into(),
            ));
        }

        let (unknown, soft) = constrained_vertices(rest, constraints, mean_diagonal)?;
        check_every_body_is_held(springs.bodies(), &unknown, &soft)?;
        let factor = factor_system(rest, &springs, &diagonal, &unknown, &soft)?;
        Ok(Self {
            rest: rest.clone(),
            springs,
            unknown,
            soft,
            mean_diagonal,
            factor,
        })
    }

    /// The rest shape.
    pub fn rest(&self) -> &Mesh {
        &self.rest
    }

    /// The mean over vertices of `Σ_j w_ij` (clamped cotangent weights): the unit of the soft
    /// weights in [`Constraints`].
    pub fn mean_diagonal(&self) -> f64 {
        self.mean_diagonal
    }

    /// The local step: for every vertex, the rotation nearest to the covariance of its one-ring
    /// in `deformed` against the rest shape's (`R_i (s_i − s_j) ≈ x_i − x_j`).
    ///
    /// `deformed` must have the rest shape's vertex count.
    ///
    /// ```
    /// use glam::{DMat3, DVec3};
    /// use iep_geom::{Arap, Constraints, primitives};
    /// let sphere = primitives::icosphere(1);
    /// let arap = Arap::new(&sphere, &Constraints::soft_everywhere(sphere.vertex_count(), 1.0)).unwrap();
    /// let turn = DMat3::from_rotation_y(0.3);
    /// let turned: Vec<_> = sphere.positions().iter()
    ///     .map(|p| (turn * p.as_dvec3()).as_vec3()).collect();
    /// let rotations = arap.rotations(&turned).unwrap();
    /// assert!((rotations[0] * DVec3::X - turn * DVec3::X).length() < 1e-5);
    /// ```
    pub fn rotations(&self, deformed: &[Vec3]) -> Result<Vec<DMat3>> {
        self.check_count(deformed.len(), "deformed positions")?;
        let topology = self.rest.topology();
        let rest = self.rest.positions();
        Ok((0..rest.len())
            .into_par_iter()
            .map(|i| {
                let (s_i, x_i) = (rest[i].as_dvec3(), deformed[i].as_dvec3());
                let mut covariance = DMat3::ZERO;
                for (j, w) in self.springs.ring(topology, i) {
                    let s = s_i - rest[j].as_dvec3();
                    let x = x_i - deformed[j].as_dvec3();
                    covariance += outer(x * w, s);
                }
                nearest_rotation(covariance)
            })
            .collect())
    }

    /// The global step: the positions that best fit the rest shape's edges turned by
    /// `rotations` (one per vertex), with the constrained vertices at (hard) or pulled towards
    /// (soft) their entries of `targets` (one per vertex; the others are not read).
    pub fn solve(&self, rotations: &[DMat3], targets: &[Vec3]) -> Result<Vec<Vec3>> {
        self.check_count(rotations.len(), "rotations")?;
        self.check_count(targets.len(), "targets")?;
        let topology = self.rest.topology();
        let rest = self.rest.positions();
        let unknowns = self.factor.unknowns();
        // Right-hand side, one column per coordinate, in unknown order.
        let rows: Vec<(usize, DVec3)> = (0..rest.len())
            .into_par_iter()
            .filter_map(|i| {
                let row = self.unknown[i]? as usize;
                let s_i = rest[i].as_dvec3();
                let mut b = targets[i].as_dvec3() * self.soft[i];
                for (j, w) in self.springs.ring(topology, i) {
                    b += (rotations[i] + rotations[j]) * (s_i - rest[j].as_dvec3()) * (w / 2.0);
                    if self.unknown[j].is_none() {
                        b += targets[j].as_dvec3() * w;
                    }
                }
                Some((row, b))
            })
            .collect();
        let mut rhs = faer::Mat::<f64>::zeros(unknowns, 3);
        for (row, b) in rows {
            for (c, value) in b.to_array().into_iter().enumerate() {
                rhs[(row, c)] = value;
            }
        }
        self.factor.solve_in_place(rhs.as_mut());
        Ok((0..rest.len())
            .map(|i| match self.unknown[i] {
                Some(row) => {
                    let row = row as usize;
                    DVec3::new(rhs[(row, 0)], rhs[(row, 1)], rhs[(row, 2)]).as_vec3()
                }
                None => targets[i],
            })
            .collect())
    }

    /// `iterations` local–global steps from `initial` positions (at least one). The hard
    /// constrained vertices are put at their targets before the first local step (as libigl's
    /// `arap_solve` does), so that its rotations already see them there.
    pub fn deform(
        &self,
        initial: &[Vec3],
        targets: &[Vec3],
        iterations: usize,
    ) -> Result<Vec<Vec3>> {
        if iterations == 0 {
            return Err(GeomError::InvalidArgument(
                "ARAP needs at least one local–global iteration".into(),
            ));
        }
        self.check_count(initial.len(), "initial positions")?;
        self.check_count(targets.len(), "targets")?;
        let initial: Vec<Vec3> = (0..initial.len())
            .map(|i| match self.unknown[i] {
                Some(_) => initial[i],
                None => targets[i],
            })
            .collect();
        let mut current = self.solve(&self.rotations(&initial)?, targets)?;
        for _ in 1..iterations {
            current = self.solve(&self.rotations(&current)?, targets)?;
        }
        Ok(current)
    }

    fn check_count(&self, count: usize, what: &str) -> Result<()> {
        if count == self.rest.vertex_count() {
            return Ok(());
        }
        Err(GeomError::TopologyMismatch(format!(
            "{count} {what} given for a rest shape of {} vertices",
            self.rest.vertex_count()
        )))
    }
}
