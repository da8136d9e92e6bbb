//! The constrained system of an [`super::Arap`] solver: the unknowns' numbering, the check
//! that every connected component is held, and the sparse Cholesky factorisation.

use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::Constraints;
use crate::error::{GeomError, Result};
use crate::mesh::Mesh;

/// Checks the constraints and turns them into the unknowns' numbering and a diagonal of
/// absolute soft weights.
pub(super) fn constrained_vertices(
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
pub(super) fn check_every_component_is_held(
    rest: &Mesh,
    unknown: &[Option<u32>],
    soft: &[f64],
) -> Result<()> {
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

/// Factors `K + C` over the unknowns (free vertices): `K_ii = Σ_j w_ij`, `K_ij = −w_ij`. The
/// lower triangle alone is built, column by column, straight into compressed columns (what the
/// Cholesky reads), from the edges.
pub(super) fn factor_system(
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
    // Each column's entries below the diagonal: (row, value).
    let mut below: Vec<Vec<(usize, f64)>> = vec![Vec::new(); unknowns];
    for (&[a, b], &w) in rest.topology().edges().iter().zip(weights) {
        if let (Some(i), Some(j), true) = (unknown[a as usize], unknown[b as usize], w > 0.0) {
            let (row, column) = (i.max(j) as usize, i.min(j) as usize);
            below[column].push((row, -w));
        }
    }
    let mut diagonal_of = vec![0.0; unknowns];
    for (v, row) in unknown.iter().enumerate() {
        if let Some(row) = row {
            diagonal_of[*row as usize] = diagonal[v] + soft[v];
        }
    }
    let mut starts = Vec::with_capacity(unknowns + 1);
    let mut rows = Vec::new();
    let mut values = Vec::new();
    for (column, mut entries) in below.into_iter().enumerate() {
        starts.push(rows.len());
        rows.push(column);
        values.push(diagonal_of[column]);
        entries.sort_unstable_by_key(|&(row, _)| row);
        for (row, value) in entries {
            rows.push(row);
            values.push(value);
        }
    }
    starts.push(rows.len());
    let symbolic = SymbolicSparseColMat::new_checked(unknowns, unknowns, starts, None, rows);
    SparseColMat::new(symbolic, values)
        .sp_cholesky(faer::Side::Lower)
        .map_err(|e| {
            GeomError::NotPositiveDefinite(format!(
                "the ARAP system of {unknowns} unknowns is not positive definite ({e:?})"
            ))
        })
}
