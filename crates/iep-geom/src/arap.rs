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
//! [`Arap`] factors `K + C` once (sparse Cholesky, faer's supernodal LLᵀ with a fill-reducing
//! ordering) and answers any number of local and global steps for that rest shape and those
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

use faer::linalg::solvers::{ShapeCore, Solve};
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use glam::{DMat3, DQuat, DVec3, Vec3};
use rayon::prelude::*;

use crate::error::{GeomError, Result};
use crate::laplacian::cotan_weights;
use crate::mesh::Mesh;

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
    /// Clamped cotangent weight of every edge, in [`crate::Topology::edges`] order.
    weights: Vec<f64>,
    /// For every vertex, its unknown's index, or `None` for a hard-constrained vertex.
    unknown: Vec<Option<u32>>,
    /// The soft constraints with absolute weights, as a diagonal over the vertices.
    soft: Vec<f64>,
    mean_diagonal: f64,
    factor: Llt<usize, f64>,
}

impl std::fmt::Debug for Arap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Arap")
            .field("vertices", &self.rest.vertex_count())
            .field("hard", &self.unknown.iter().filter(|u| u.is_none()).count())
            .field("soft", &self.soft.iter().filter(|&&w| w > 0.0).count())
            .finish()
    }
}

impl Arap {
    /// Builds and factors the global step's system for `rest` with `constraints`.
    ///
    /// Errors: a constrained vertex out of range, a vertex both hard and soft or listed twice,
    /// a soft weight that is not finite and positive, no constraint at all, or a system that is
    /// not positive definite (a connected component with no constrained vertex, for instance).
    pub fn new(rest: &Mesh, constraints: &Constraints) -> Result<Self> {
        let n = rest.vertex_count();
        let weights: Vec<f64> = cotan_weights(rest)
            .into_iter()
            .map(|w| w.max(0.0))
            .collect();
        let topology = rest.topology();
        let mut diagonal = vec![0.0f64; n];
        for (&[a, b], &w) in topology.edges().iter().zip(&weights) {
            diagonal[a as usize] += w;
            diagonal[b as usize] += w;
        }
        let mean_diagonal = diagonal.iter().sum::<f64>() / n as f64;
        if mean_diagonal <= 0.0 {
            return Err(GeomError::InvalidArgument(
                "the rest shape has no edge of positive cotangent weight".into(),
            ));
        }

        let (unknown, soft) = constrained_vertices(n, constraints, mean_diagonal)?;
        check_every_component_is_held(rest, &unknown, &soft)?;
        let factor = factor_system(rest, &weights, &diagonal, &unknown, &soft)?;
        Ok(Self {
            rest: rest.clone(),
            weights,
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
                for (&j, &e) in topology.neighbors(i).iter().zip(topology.neighbor_edges(i)) {
                    let s = s_i - rest[j as usize].as_dvec3();
                    let x = x_i - deformed[j as usize].as_dvec3();
                    covariance += outer(x * self.weights[e as usize], s);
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
        let unknowns = self.factor.nrows();
        // Right-hand side, one column per coordinate, in unknown order.
        let rows: Vec<(usize, DVec3)> = (0..rest.len())
            .into_par_iter()
            .filter_map(|i| {
                let row = self.unknown[i]? as usize;
                let s_i = rest[i].as_dvec3();
                let mut b = targets[i].as_dvec3() * self.soft[i];
                for (&j, &e) in topology.neighbors(i).iter().zip(topology.neighbor_edges(i)) {
                    let (j, w) = (j as usize, self.weights[e as usize]);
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
}

impl Default for TransferOptions {
    /// One iteration, position weight `1e-5`.
    fn default() -> Self {
        Self {
            iterations: 1,
            position_weight: 1e-5,
        }
    }
}

impl TransferOptions {
    /// The options for refining a learned model's result (which has the shape source's
    /// vertices) onto the shape source: 10 iterations with position weight `1e-3`. The result's
    /// rotations are noisy where a network distorts the body; more local–global iterations with
    /// a firmer position pull smooth them while keeping the result's pose. On the default
    /// synthetic test splits, refining a teacher-trained network's results this way gave
    /// 18.2 cm / 5.9 % (vertex / edge-length error to the ground truth) against 21.0 cm / 9.5 %
    /// with [`TransferOptions::default`] and 18.7 cm / 34 % raw.
    pub const REFINE: TransferOptions = TransferOptions {
        iterations: 10,
        position_weight: 1e-3,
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
            arap: Arap::new(shape, &constraints)?,
            options,
        })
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
        let mut current = self.arap.solve(&blended, &targets)?;
        for _ in 1..self.options.iterations {
            current = self.arap.solve(&self.arap.rotations(&current)?, &targets)?;
        }
        shape.with_positions(current)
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

/// The rotation nearest (in the Frobenius norm) to `m`: `U Vᵀ` from the SVD `m = U Σ Vᵀ`, with
/// the column of `U` of the smallest singular value negated where that is needed for
/// `det = +1` (a reflection is never returned).
///
/// ```
/// use glam::{DMat3, DVec3};
/// let turn = DMat3::from_rotation_x(0.7);
/// let stretched = turn * DMat3::from_diagonal(DVec3::new(2.0, 0.5, 1.0));
/// let r = iep_geom::arap::nearest_rotation(stretched);
/// assert!((r - turn).to_cols_array().iter().all(|d| d.abs() < 1e-12));
/// // A reflection's nearest rotation has det +1.
/// let mirror = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -0.1));
/// assert!((iep_geom::arap::nearest_rotation(mirror).determinant() - 1.0).abs() < 1e-12);
/// ```
pub fn nearest_rotation(m: DMat3) -> DMat3 {
    let m = nalgebra::Matrix3::from_column_slice(&m.to_cols_array());
    let svd = m.svd_unordered(true, true);
    let (mut u, v_t) = (
        svd.u.expect("u was asked for"),
        svd.v_t.expect("v was asked for"),
    );
    if (u * v_t).determinant() < 0.0 {
        let smallest = svd.singular_values.imin();
        u.column_mut(smallest).neg_mut();
    }
    DMat3::from_cols_slice((u * v_t).as_slice())
}

/// `r` raised to the power `t`: the rotation about the same axis by `t` times the angle
/// (identity at 0, `r` at 1; any real `t`).
///
/// ```
/// use glam::DMat3;
/// let half = iep_geom::arap::rotation_power(DMat3::from_rotation_z(0.8), 0.5);
/// assert!((half - DMat3::from_rotation_z(0.4)).to_cols_array().iter().all(|d| d.abs() < 1e-12));
/// ```
pub fn rotation_power(r: DMat3, t: f64) -> DMat3 {
    let (axis, angle) = DQuat::from_mat3(&r).normalize().to_axis_angle();
    DMat3::from_axis_angle(axis, angle * t)
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Checks the constraints and turns them into the unknowns' numbering and a diagonal of
/// absolute soft weights.
fn constrained_vertices(
    n: usize,
    constraints: &Constraints,
    mean_diagonal: f64,
) -> Result<(Vec<Option<u32>>, Vec<f64>)> {
    let in_range = |v: u32| {
        if (v as usize) < n {
            Ok(v as usize)
        } else {
            Err(GeomError::VertexOutOfRange {
                vertex: v as usize,
                vertex_count: n,
            })
        }
    };
    let mut hard = vec![false; n];
    let mut soft = vec![0.0f64; n];
    for &v in &constraints.hard {
        let v = in_range(v)?;
        if std::mem::replace(&mut hard[v], true) {
            return Err(GeomError::InvalidArgument(format!(
                "vertex {v} is listed twice as a hard constraint"
            )));
        }
    }
    for &(v, weight) in &constraints.soft {
        let v = in_range(v)?;
        if !(weight.is_finite() && weight > 0.0) {
            return Err(GeomError::InvalidArgument(format!(
                "the soft weight of vertex {v} must be finite and positive, not {weight}"
            )));
        }
        if hard[v] || soft[v] > 0.0 {
            return Err(GeomError::InvalidArgument(format!(
                "vertex {v} is constrained twice"
            )));
        }
        soft[v] = weight * mean_diagonal;
    }
    if constraints.hard.is_empty() && constraints.soft.is_empty() {
        return Err(GeomError::InvalidArgument(
            "ARAP needs at least one constrained vertex: without one the position is free".into(),
        ));
    }
    let mut next = 0u32;
    let unknown = hard
        .iter()
        .map(|&h| {
            (!h).then(|| {
                next += 1;
                next - 1
            })
        })
        .collect();
    Ok((unknown, soft))
}

/// Without a constrained vertex, a connected component is free to move and the system is
/// singular (numerically it may still factor, into garbage): refuse it by name.
fn check_every_component_is_held(rest: &Mesh, unknown: &[Option<u32>], soft: &[f64]) -> Result<()> {
    let labels = rest.topology().component_labels();
    let mut held = vec![false; labels.iter().max().map_or(0, |&l| l as usize + 1)];
    for (v, &label) in labels.iter().enumerate() {
        held[label as usize] |= unknown[v].is_none() || soft[v] > 0.0;
    }
    match held.iter().position(|&h| !h) {
        None => Ok(()),
        Some(free) => {
            let vertex = labels
                .iter()
                .position(|&l| l as usize == free)
                .unwrap_or_default();
            Err(GeomError::InvalidArgument(format!(
                "the connected component of vertex {vertex} has no constrained vertex, so its \
                 position is free"
            )))
        }
    }
}

/// Factors `K + C` over the unknowns (free vertices): `K_ii = Σ_j w_ij`, `K_ij = −w_ij`.
fn factor_system(
    rest: &Mesh,
    weights: &[f64],
    diagonal: &[f64],
    unknown: &[Option<u32>],
    soft: &[f64],
) -> Result<Llt<usize, f64>> {
    let unknowns = unknown.iter().flatten().count();
    if unknowns == 0 {
        return Err(GeomError::InvalidArgument(
            "every vertex is a hard constraint: nothing is left to solve".into(),
        ));
    }
    let mut triplets = sprs::TriMat::new((unknowns, unknowns));
    for (v, row) in unknown.iter().enumerate() {
        if let Some(row) = row {
            triplets.add_triplet(*row as usize, *row as usize, diagonal[v] + soft[v]);
        }
    }
    for (&[a, b], &w) in rest.topology().edges().iter().zip(weights) {
        if let (Some(i), Some(j), true) = (unknown[a as usize], unknown[b as usize], w > 0.0) {
            triplets.add_triplet(i as usize, j as usize, -w);
            triplets.add_triplet(j as usize, i as usize, -w);
        }
    }
    let csc: sprs::CsMat<f64> = triplets.to_csc();
    let symbolic = SymbolicSparseColMat::new_checked(
        unknowns,
        unknowns,
        csc.indptr().raw_storage().to_vec(),
        None,
        csc.indices().to_vec(),
    );
    SparseColMat::new(symbolic, csc.data().to_vec())
        .sp_cholesky(faer::Side::Lower)
        .map_err(|e| {
            GeomError::NotPositiveDefinite(format!(
                "the ARAP system of {unknowns} unknowns is not positive definite ({e:?})"
            ))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;
    use glam::Quat;
    use proptest::prelude::*;

    const RINGS: usize = 21;
    const SEGMENTS: usize = 16;
    const LENGTH: f32 = 4.0;

    fn body() -> Mesh {
        crate::load_mesh(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/body_6890.obj"
        ))
        .expect("the bundled body")
    }

    /// `mesh` bent about the y axis so that its z axis (the tube's centre line, `0..LENGTH`)
    /// becomes a quarter circle of the same length: isometric along the centre line.
    fn bend(mesh: &Mesh) -> Mesh {
        let radius = LENGTH / std::f32::consts::FRAC_PI_2;
        let bent = mesh
            .positions()
            .iter()
            .map(|p| {
                let theta = p.z / radius;
                let centre = Vec3::new(radius * (1.0 - theta.cos()), 0.0, radius * theta.sin());
                let outward = Vec3::new(theta.cos(), 0.0, -theta.sin());
                centre + outward * p.x + Vec3::Y * p.y
            })
            .collect();
        mesh.with_positions(bent).unwrap()
    }

    fn ring_centre(mesh: &Mesh, ring: usize) -> Vec3 {
        let ring = &mesh.positions()[ring * SEGMENTS..(ring + 1) * SEGMENTS];
        ring.iter().sum::<Vec3>() / SEGMENTS as f32
    }

    fn mean_ring_radius(mesh: &Mesh) -> f32 {
        let total: f32 = (0..RINGS)
            .map(|ring| {
                let centre = ring_centre(mesh, ring);
                mesh.positions()[ring * SEGMENTS..(ring + 1) * SEGMENTS]
                    .iter()
                    .map(|p| p.distance(centre))
                    .sum::<f32>()
            })
            .sum();
        total / (RINGS * SEGMENTS) as f32
    }

    /// The direction of the tube's centre line at its far end.
    fn end_direction(mesh: &Mesh) -> Vec3 {
        (ring_centre(mesh, RINGS - 1) - ring_centre(mesh, RINGS - 2)).normalize()
    }

    fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
        a.iter()
            .zip(b)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f32::max)
    }

    fn moved(mesh: &Mesh, turn: Quat, shift: Vec3) -> Mesh {
        mesh.with_positions(mesh.positions().iter().map(|&p| turn * p + shift).collect())
            .unwrap()
    }

    #[test]
    fn the_shape_as_its_own_pose_comes_back_unchanged() {
        let shape = body();
        let result = correspondence_transfer(&shape, &shape, &TransferOptions::default()).unwrap();
        let error = max_distance(result.positions(), shape.positions());
        assert!(error < 1e-5, "moved by up to {error}");
    }

    #[test]
    fn a_rigid_motion_of_the_pose_moves_the_result_rigidly() {
        let shape = primitives::cylinder(RINGS, SEGMENTS, 0.5, LENGTH);
        let pose = bend(&primitives::cylinder(RINGS, SEGMENTS, 0.2, LENGTH));
        let options = TransferOptions::default();
        let result = correspondence_transfer(&pose, &shape, &options).unwrap();
        let (turn, shift) = (
            Quat::from_euler(glam::EulerRot::YXZ, 0.4, -1.1, 2.0),
            Vec3::new(3.0, -1.0, 0.5),
        );
        let moved_result =
            correspondence_transfer(&moved(&pose, turn, shift), &shape, &options).unwrap();
        let error = max_distance(
            moved_result.positions(),
            moved(&result, turn, shift).positions(),
        );
        assert!(error < 1e-4, "off a rigid motion by {error}");
        // And the shape's own rigid motion comes back as that motion.
        let rigid = correspondence_transfer(&moved(&shape, turn, shift), &shape, &options).unwrap();
        let error = max_distance(rigid.positions(), moved(&shape, turn, shift).positions());
        assert!(error < 1e-4, "off the shape's rigid motion by {error}");
    }

    #[test]
    fn a_bend_of_a_thin_tube_bends_a_fat_tube_and_keeps_its_radius() {
        let shape = primitives::cylinder(RINGS, SEGMENTS, 0.5, LENGTH);
        let pose = bend(&primitives::cylinder(RINGS, SEGMENTS, 0.2, LENGTH));
        let result = correspondence_transfer(&pose, &shape, &TransferOptions::default()).unwrap();
        let radius = mean_ring_radius(&result);
        assert!(
            (radius - 0.5).abs() < 0.01,
            "radius {radius}, the shape's is 0.5"
        );
        // The far end points where the pose's does (a quarter turn), not where the shape's does.
        let angle = end_direction(&result)
            .angle_between(end_direction(&pose))
            .to_degrees();
        assert!(angle < 3.0, "end direction {angle}° off the pose's");
        assert!(
            end_direction(&shape)
                .angle_between(end_direction(&pose))
                .to_degrees()
                > 80.0
        );
        // The tube keeps its length along the centre line.
        let arc: f32 = (1..RINGS)
            .map(|r| ring_centre(&result, r).distance(ring_centre(&result, r - 1)))
            .sum();
        assert!(
            (arc - LENGTH).abs() < 0.02 * LENGTH,
            "centre line {arc} long"
        );
    }

    #[test]
    fn meshes_of_other_topologies_are_refused_with_a_typed_error() {
        let shape = primitives::icosphere(2);
        let fewer = primitives::icosphere(1);
        let err = correspondence_transfer(&fewer, &shape, &TransferOptions::default()).unwrap_err();
        assert!(matches!(err, GeomError::TopologyMismatch(_)), "{err}");
        // The same vertex count with other faces.
        let mut faces = shape.faces().to_vec();
        faces[3].swap(0, 1);
        let flipped = Mesh::new(shape.positions().to_vec(), faces).unwrap();
        let err =
            correspondence_transfer(&flipped, &shape, &TransferOptions::default()).unwrap_err();
        assert!(err.to_string().contains("face 3"), "{err}");
    }

    #[test]
    fn bad_options_and_constraints_are_named() {
        let mesh = primitives::icosphere(1);
        let no_iterations = TransferOptions {
            iterations: 0,
            ..Default::default()
        };
        assert!(matches!(
            ShapeTransfer::new(&mesh, no_iterations),
            Err(GeomError::InvalidArgument(_))
        ));
        let zero_weight = TransferOptions {
            position_weight: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            ShapeTransfer::new(&mesh, zero_weight),
            Err(GeomError::InvalidArgument(_))
        ));
        let none = Arap::new(&mesh, &Constraints::default()).unwrap_err();
        assert!(
            none.to_string().contains("at least one constrained vertex"),
            "{none}"
        );
        let out = Arap::new(
            &mesh,
            &Constraints {
                hard: vec![42],
                soft: vec![],
            },
        )
        .unwrap_err();
        assert!(
            matches!(
                out,
                GeomError::VertexOutOfRange {
                    vertex: 42,
                    vertex_count: 42
                }
            ),
            "{out}"
        );
        let twice = Arap::new(
            &mesh,
            &Constraints {
                hard: vec![3],
                soft: vec![(3, 1.0)],
            },
        )
        .unwrap_err();
        assert!(twice.to_string().contains("vertex 3"), "{twice}");
        let negative = Arap::new(
            &mesh,
            &Constraints {
                hard: vec![],
                soft: vec![(1, -1.0)],
            },
        )
        .unwrap_err();
        assert!(negative.to_string().contains("vertex 1"), "{negative}");
        let arap = Arap::new(
            &mesh,
            &Constraints {
                hard: vec![0],
                soft: vec![],
            },
        )
        .unwrap();
        let short = arap.rotations(&mesh.positions()[1..]).unwrap_err();
        assert!(matches!(short, GeomError::TopologyMismatch(_)), "{short}");
    }

    #[test]
    fn a_component_without_a_constraint_is_refused() {
        let two = crate::primitives::two_triangles();
        let err = Arap::new(
            &two,
            &Constraints {
                hard: vec![0],
                soft: vec![],
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("component of vertex 3"), "{err}");
    }

    #[test]
    fn handles_move_a_strip_and_the_energy_falls_with_iterations() {
        let strip = primitives::grid(16, 2, 0.125);
        let (left, right): (Vec<u32>, Vec<u32>) = (0..strip.vertex_count() as u32)
            .filter(|&v| {
                strip.positions()[v as usize].x < 0.01 || strip.positions()[v as usize].x > 1.99
            })
            .partition(|&v| strip.positions()[v as usize].x < 1.0);
        let constraints = Constraints {
            hard: left.clone(),
            soft: right.iter().map(|&v| (v, 1e3)).collect(),
        };
        let arap = Arap::new(&strip, &constraints).unwrap();
        // Swing the right end up by a quarter turn about the left end (an isometric target).
        let turn = Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2);
        let mut targets = strip.positions().to_vec();
        for &v in &right {
            targets[v as usize] = turn * targets[v as usize];
        }
        let energy = |x: &[Vec3]| -> f64 {
            let r = arap.rotations(x).unwrap();
            strip
                .topology()
                .edges()
                .iter()
                .zip(&arap.weights)
                .map(|(&[a, b], &w)| {
                    let (a, b) = (a as usize, b as usize);
                    let s = (strip.positions()[a] - strip.positions()[b]).as_dvec3();
                    let d = (x[a] - x[b]).as_dvec3();
                    w * ((d - r[a] * s).length_squared() + (-d + r[b] * s).length_squared())
                })
                .sum()
        };
        let one = arap.deform(strip.positions(), &targets, 1).unwrap();
        let many = arap.deform(strip.positions(), &targets, 30).unwrap();
        assert!(
            energy(&many) < 0.5 * energy(&one),
            "{} then {}",
            energy(&one),
            energy(&many)
        );
        for &v in &left {
            assert_eq!(many[v as usize], strip.positions()[v as usize]);
        }
        for &v in &right {
            assert!(many[v as usize].distance(targets[v as usize]) < 0.02);
        }
        // After many iterations the strip is nearly rigid: edge lengths kept within 5 %.
        for (&[a, b], rest) in strip.topology().edges().iter().zip(strip.edge_lengths()) {
            let length = many[a as usize].distance(many[b as usize]);
            assert!(
                (length / rest - 1.0).abs() < 0.05,
                "edge {a}-{b}: {length} against {rest}"
            );
        }
    }

    #[test]
    fn blending_the_rotations_walks_from_the_shape_to_the_transfer() {
        let shape = primitives::cylinder(RINGS, SEGMENTS, 0.5, LENGTH);
        let pose = bend(&primitives::cylinder(RINGS, SEGMENTS, 0.2, LENGTH));
        let transfer = ShapeTransfer::new(&shape, TransferOptions::default()).unwrap();
        let rotations = transfer.rotations(&pose).unwrap();
        let at = |t| transfer.solve_blend(&pose, &rotations, t).unwrap();
        assert!(max_distance(at(0.0).positions(), shape.positions()) < 1e-4);
        assert!(
            max_distance(
                at(1.0).positions(),
                transfer.transfer(&pose).unwrap().positions()
            ) < 1e-5
        );
        // Half way, the far end has turned about half the quarter turn.
        let half = end_direction(&at(0.5)).angle_between(Vec3::Z).to_degrees();
        assert!((half - 45.0).abs() < 4.0, "{half}°");
        let beyond = end_direction(&at(1.5)).angle_between(Vec3::Z).to_degrees();
        assert!((beyond - 135.0).abs() < 6.0, "{beyond}°");
    }

    #[test]
    fn rotation_powers_compose() {
        let r = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.1);
        let close = |a: DMat3, b: DMat3| (a - b).to_cols_array().iter().all(|d| d.abs() < 1e-10);
        assert!(close(rotation_power(r, 0.0), DMat3::IDENTITY));
        assert!(close(rotation_power(r, 1.0), r));
        assert!(close(rotation_power(r, 2.0), r * r));
        assert!(close(rotation_power(r, -1.0), r.transpose()));
    }

    proptest! {
        #[test]
        fn nearest_rotation_is_a_rotation_that_no_other_beats(
            entries in prop::array::uniform9(-1.0f64..1.0),
            angles in prop::array::uniform3(-3.0f64..3.0),
        ) {
            let m = DMat3::from_cols_array(&entries);
            let r = nearest_rotation(m);
            prop_assert!((r.determinant() - 1.0).abs() < 1e-9);
            prop_assert!((r.transpose() * r - DMat3::IDENTITY).to_cols_array().iter().all(|d| d.abs() < 1e-9));
            // It maximises tr(Rᵀ M) over rotations: try another one.
            let other = DMat3::from_euler(glam::EulerRot::XYZ, angles[0], angles[1], angles[2]);
            let score = |q: DMat3| (q.transpose() * m).to_cols_array().iter().step_by(4).sum::<f64>();
            prop_assert!(score(r) >= score(other) - 1e-9);
        }
    }
}
