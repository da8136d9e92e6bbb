//! The constrained system of an [`super::Arap`] solver: the unknowns' numbering, the check
//! that every connected component is held, and the sparse Cholesky factorisation.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Side};

use super::Constraints;
use super::springs::Springs;
use crate::error::{GeomError, Result};
use crate::mesh::Mesh;

/// Checks the constraints and turns them into the unknowns' numbering and a diagonal of
/// absolute soft weights. The free vertices are numbered in the topology's
/// [`crate::Topology::elimination_order`], so the system needs no permutation of its own.
pub(super) fn constrained_vertices(
    rest: &Mesh,
    constraints: &Constraints,
    mean_diagonal: f64,
) -> Result<(Vec<Option<u32>>, Vec<f64>)> {
    let n = rest.vertex_count();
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
    let mut unknown = vec![None; n];
    let mut next = 0u32;
    for &v in rest.topology().elimination_order() {
        if !hard[v as usize] {
            unknown[v as usize] = Some(next);
            next += 1;
        }
    }
    Ok((unknown, soft))
}

/// Without a constrained vertex, a body (a connected component, with the parts linked to it)
/// is free to move and the system is singular (numerically it may still factor, into
/// garbage): refuse it by name.
pub(super) fn check_every_body_is_held(
    bodies: &[u32],
    unknown: &[Option<u32>],
    soft: &[f64],
) -> Result<()> {
    let count = bodies.iter().max().map_or(0, |&l| l as usize + 1);
    // Labels merged into another body are in no vertex: only the ones in use must be held.
    let (mut used, mut held) = (vec![false; count], vec![false; count]);
    for (v, &body) in bodies.iter().enumerate() {
        used[body as usize] = true;
        held[body as usize] |= unknown[v].is_none() || soft[v] > 0.0;
    }
    match (0..count).find(|&b| used[b] && !held[b]) {
        None => Ok(()),
        Some(free) => {
            let vertex = bodies
                .iter()
                .position(|&l| l as usize == free)
                .unwrap_or_default();
            Err(GeomError::InvalidArgument(format!(
                "the connected component of vertex {vertex} (with the parts linked to it) has no \
                 constrained vertex, so its position is free"
            )))
        }
    }
}

/// The sparse Cholesky factor `L Lᵀ` of the ARAP system, its unknowns in elimination order.
pub(super) struct Factor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl Factor {
    /// The number of unknowns (free vertices).
    pub(super) fn unknowns(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Solves the system for every column of `rhs`, in place.
    pub(super) fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        let (columns, par) = (rhs.ncols(), faer::get_global_parallelism());
        let mut scratch = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(columns, par));
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut scratch),
        );
    }
}

/// faer factors column by column (simplicial) or by dense blocks (supernodal), choosing by the
/// flops per nonzero of the factor: supernodal above `40 ×` this. Measured here (one thread):
/// a 6,890-vertex body has 12.8 and factors in 2.1 ms simplicial against 3.0 ms supernodal
/// (solves 0.33 against 0.75 ms); a 2,562-vertex sphere has 38 and factors in 3.1 against
/// 1.7 ms; denser meshes favour supernodal more.
const SUPERNODAL_ABOVE: SupernodalThreshold = SupernodalThreshold(0.5);

/// Factors `K + C` over the unknowns (free vertices): `K_ii = Σ_j w_ij`, `K_ij = −w_ij`. The
/// upper triangle alone is built, column by column, straight into compressed columns (what the
/// simplicial Cholesky reads, and what faer's symbolic analysis reads without an ordering of
/// its own), from the edges.
pub(super) fn factor_system(
    rest: &Mesh,
    springs: &Springs,
    diagonal: &[f64],
    unknown: &[Option<u32>],
    soft: &[f64],
) -> Result<Factor> {
    let unknowns = unknown.iter().flatten().count();
    if unknowns == 0 {
        return Err(GeomError::InvalidArgument(
            "every vertex is a hard constraint: nothing is left to solve".into(),
        ));
    }
    // Column `c` is the free vertex numbered `c`; its entries above the diagonal are its
    // neighbours numbered below it.
    let mut vertex_of = vec![0; unknowns];
    for (v, &column) in unknown.iter().enumerate() {
        if let Some(column) = column {
            vertex_of[column as usize] = v;
        }
    }
    let topology = rest.topology();
    let mut starts = Vec::with_capacity(unknowns + 1);
    let mut rows = Vec::with_capacity(unknowns + topology.edges().len());
    let mut values = Vec::with_capacity(rows.capacity());
    let mut above = Vec::new();
    for (column, &v) in vertex_of.iter().enumerate() {
        starts.push(rows.len());
        above.clear();
        for (j, w) in springs.ring(topology, v) {
            match unknown[j] {
                Some(row) if (row as usize) < column && w > 0.0 => above.push((row as usize, -w)),
                _ => {}
            }
        }
        above.sort_unstable_by_key(|&(row, _)| row);
        for &(row, value) in &above {
            rows.push(row);
            values.push(value);
        }
        rows.push(column);
        values.push(diagonal[v] + soft[v]);
    }
    starts.push(rows.len());
    let pattern = SymbolicSparseColMat::new_checked(unknowns, unknowns, starts, None, rows);
    let matrix = SparseColMat::new(pattern, values);
    let not_positive_definite = |what: String| {
        GeomError::NotPositiveDefinite(format!(
            "the ARAP system of {unknowns} unknowns is not positive definite ({what})"
        ))
    };
    let symbolic = factorize_symbolic_cholesky(
        matrix.symbolic(),
        Side::Upper,
        SymmetricOrdering::Identity,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SUPERNODAL_ABOVE,
            ..Default::default()
        },
    )
    .map_err(|e| not_positive_definite(format!("{e:?}")))?;
    let par = faer::get_global_parallelism();
    let mut values = vec![0.0; symbolic.len_val()];
    let mut scratch =
        MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
    symbolic
        .factorize_numeric_llt(
            &mut values,
            matrix.as_ref(),
            Side::Upper,
            Default::default(),
            par,
            MemStack::new(&mut scratch),
            Default::default(),
        )
        .map_err(|e| not_positive_definite(format!("{e:?}")))?;
    Ok(Factor { symbolic, values })
}
