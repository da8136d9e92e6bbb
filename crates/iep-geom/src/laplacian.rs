//! Uniform and cotangent Laplacians and the lumped mass matrix, as `sprs` CSR matrices.
//!
//! **Sign convention (the whole crate):** the Laplacian is *negative* semi-definite, as libigl's
//! `cotmatrix`: off-diagonal entries are the positive edge weights `w_ij`, the diagonal is
//! `-Σ_j w_ij`, so `(L x)_i = Σ_j w_ij (x_j − x_i)` and every row sums to zero. `−L` is the
//! positive semi-definite stiffness matrix.

use glam::DVec3;
use sprs::CsMat;

use crate::mesh::Mesh;
use crate::topology::Topology;

/// The graph (uniform, "umbrella") Laplacian: `w_ij = 1` for every edge.
///
/// `D⁻¹ L x` is "mean of the one-ring minus x", the step of [`crate::smooth`].
///
/// ```
/// let mesh = iep_geom::primitives::icosphere(0);
/// let l = iep_geom::uniform_laplacian(&mesh);
/// assert_eq!(l.get(0, 0), Some(&-5.0)); // icosahedron vertices have 5 neighbours
/// assert_eq!(l.get(0, 1), Some(&1.0));
/// ```
pub fn uniform_laplacian(mesh: &Mesh) -> CsMat<f64> {
    let topology = mesh.topology();
    from_edge_weights(topology, &vec![1.0; topology.edges().len()])
}

/// The cotangent Laplacian: `w_ij = (cot α_ij + cot β_ij) / 2`, with `α, β` the angles opposite
/// edge `ij` (the weights of [`cotan_weights`]). Zero-area faces contribute nothing (their
/// cotangents are undefined); find them with [`Mesh::validate`].
///
/// ```
/// use glam::Vec3;
/// // A right isosceles triangle: the right angle at vertex 0 is opposite edge 1–2.
/// let mesh = iep_geom::Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap();
/// let l = iep_geom::cotan_laplacian(&mesh);
/// assert!((l.get(0, 1).unwrap() - 0.5).abs() < 1e-12); // ½ cot 45°
/// assert!(l.get(1, 2).unwrap().abs() < 1e-12); // ½ cot 90°
/// ```
pub fn cotan_laplacian(mesh: &Mesh) -> CsMat<f64> {
    from_edge_weights(mesh.topology(), &cotan_weights(mesh))
}

/// The cotangent weight `w_e = (cot α + cot β) / 2` of every edge, in the order of
/// [`Topology::edges`]: the off-diagonal entries of [`cotan_laplacian`]. An edge opposite an
/// obtuse angle can have a negative weight; zero-area faces contribute nothing.
///
/// ```
/// use glam::Vec3;
/// let mesh = iep_geom::Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap();
/// // Edges [0,1], [0,2], [1,2]: ½ cot 45°, ½ cot 45°, ½ cot 90°.
/// let w = iep_geom::laplacian::cotan_weights(&mesh);
/// assert!((w[0] - 0.5).abs() < 1e-12 && (w[1] - 0.5).abs() < 1e-12 && w[2].abs() < 1e-12);
/// ```
pub fn cotan_weights(mesh: &Mesh) -> Vec<f64> {
    let topology = mesh.topology();
    let p = mesh.positions();
    let mut weights = vec![0.0f64; topology.edges().len()];
    for &face in mesh.faces() {
        let corners = face.map(|i| p[i as usize].as_dvec3());
        let twice_area = (corners[1] - corners[0])
            .cross(corners[2] - corners[0])
            .length();
        if twice_area <= f64::MIN_POSITIVE {
            continue;
        }
        for apex in 0..3 {
            let (i, j) = ((apex + 1) % 3, (apex + 2) % 3);
            let (u, v) = (corners[i] - corners[apex], corners[j] - corners[apex]);
            let edge = topology.edge_index(face[i], face[j]);
            weights[edge.expect("face edges are in the topology")] += u.dot(v) / twice_area / 2.0;
        }
    }
    weights
}

/// The lumped (barycentric) mass matrix: diagonal, `M_ii` = a third of the area of the faces
/// around vertex `i`. Its trace is the surface area.
///
/// ```
/// use glam::Vec3;
/// let mesh = iep_geom::Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap();
/// let m = iep_geom::mass_matrix(&mesh);
/// assert!((m.get(2, 2).unwrap() - 1.0 / 6.0).abs() < 1e-12);
/// ```
pub fn mass_matrix(mesh: &Mesh) -> CsMat<f64> {
    let n = mesh.vertex_count();
    let p = mesh.positions();
    let mut mass = vec![0.0f64; n];
    for &[a, b, c] in mesh.faces() {
        let [pa, pb, pc]: [DVec3; 3] = [a, b, c].map(|i| p[i as usize].as_dvec3());
        let third_area = (pb - pa).cross(pc - pa).length() / 6.0;
        for i in [a, b, c] {
            mass[i as usize] += third_area;
        }
    }
    CsMat::new((n, n), (0..=n).collect(), (0..n).collect(), mass)
}

/// The Laplacian with off-diagonal `w_e` on both entries of each edge `e` and `-Σ w` on the
/// diagonal, written straight into CSR from the topology's sorted adjacency.
fn from_edge_weights(topology: &Topology, weights: &[f64]) -> CsMat<f64> {
    let n = topology.vertex_count();
    let nnz = n + 2 * topology.edges().len();
    let (mut indptr, mut indices, mut data) = (
        Vec::with_capacity(n + 1),
        Vec::with_capacity(nnz),
        Vec::with_capacity(nnz),
    );
    indptr.push(0);
    for v in 0..n {
        let ring = topology.neighbors(v);
        let row_weights = topology
            .neighbor_edges(v)
            .iter()
            .map(|&e| weights[e as usize]);
        let diagonal = -row_weights.clone().sum::<f64>();
        // Neighbours are ascending: the diagonal goes before the first larger one.
        let split = ring.partition_point(|&u| (u as usize) < v);
        let entries = ring.iter().map(|&u| u as usize).zip(row_weights);
        for (column, w) in entries.clone().take(split) {
            indices.push(column);
            data.push(w);
        }
        indices.push(v);
        data.push(diagonal);
        for (column, w) in entries.skip(split) {
            indices.push(column);
            data.push(w);
        }
        indptr.push(indices.len());
    }
    CsMat::new((n, n), indptr, indices, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;
    use glam::Vec3;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn noisy_sphere() -> Mesh {
        let sphere = primitives::icosphere(2);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let moved = sphere
            .positions()
            .iter()
            .map(|&p| p * rng.random_range(0.8..1.2))
            .collect();
        sphere.with_positions(moved).unwrap()
    }

    fn check_laplacian_structure(l: &CsMat<f64>) {
        let n = l.rows();
        let mut row_sums = vec![0.0; n];
        for (&w, (i, j)) in l.iter() {
            row_sums[i] += w;
            let mirror = l.get(j, i).copied().unwrap_or(f64::NAN);
            assert!(
                (w - mirror).abs() <= 1e-12 * w.abs().max(1.0),
                "asymmetric at {i},{j}"
            );
        }
        for (i, s) in row_sums.iter().enumerate() {
            assert!(s.abs() < 1e-9, "row {i} sums to {s}");
        }
        // xᵀ(−L)x ≥ 0 for random x.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let lx = apply(l, &x);
            let quad: f64 = x.iter().zip(&lx).map(|(a, b)| a * b).sum();
            assert!(quad <= 1e-9, "xᵀLx = {quad} > 0");
        }
    }

    fn apply(l: &CsMat<f64>, x: &[f64]) -> Vec<f64> {
        l.outer_iterator()
            .map(|row| row.iter().map(|(j, w)| w * x[j]).sum())
            .collect()
    }

    #[test]
    fn uniform_laplacian_is_symmetric_with_zero_rows_and_nsd() {
        check_laplacian_structure(&uniform_laplacian(&noisy_sphere()));
    }

    #[test]
    fn cotan_laplacian_is_symmetric_with_zero_rows_and_nsd() {
        check_laplacian_structure(&cotan_laplacian(&noisy_sphere()));
    }

    #[test]
    fn cotan_laplacian_reproduces_linear_functions_on_a_planar_grid() {
        let grid = primitives::grid(6, 5, 0.3);
        let l = cotan_laplacian(&grid);
        let f: Vec<f64> = grid
            .positions()
            .iter()
            .map(|p| 2.0 * f64::from(p.x) - 3.0 * f64::from(p.y) + 1.0)
            .collect();
        let lf = apply(&l, &f);
        let (lo, hi) = grid.bounding_box();
        for (i, p) in grid.positions().iter().enumerate() {
            let interior = p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y;
            if interior {
                assert!(lf[i].abs() < 1e-9, "(L f)_{i} = {}", lf[i]);
            }
        }
        // On the boundary a linear function is not harmonic for the discrete operator.
        assert!(lf.iter().any(|v| v.abs() > 1e-3));
    }

    #[test]
    fn mass_matrix_sums_to_the_area() {
        let grid = primitives::grid(4, 3, 0.5);
        let total: f64 = mass_matrix(&grid).iter().map(|(w, _)| *w).sum();
        assert!((total - 2.0 * 1.5).abs() < 1e-9);
        // A fine icosphere approaches the unit sphere's 4π from below.
        let sphere: f64 = mass_matrix(&primitives::icosphere(4))
            .iter()
            .map(|(w, _)| *w)
            .sum();
        assert!(sphere < 4.0 * std::f64::consts::PI && sphere > 0.995 * 4.0 * std::f64::consts::PI);
    }

    #[test]
    fn degenerate_face_contributes_nothing_to_cotan() {
        let mesh = Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::Y],
            vec![[0, 1, 2], [0, 1, 3]],
        )
        .unwrap();
        let l = cotan_laplacian(&mesh);
        assert!(l.iter().all(|(w, _)| w.is_finite()));
        assert_eq!(l.get(1, 2).copied().unwrap_or(0.0), 0.0);
    }
}
