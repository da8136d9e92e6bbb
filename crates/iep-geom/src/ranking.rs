//! The per-vertex distortion ranking that picks IEP-GAN's patch seeds.

use crate::error::Result;
use crate::mesh::Mesh;

/// The paper's number of patch seeds N.
pub const DEFAULT_SEEDS: usize = 4;

/// The paper's one-mesh score `r_j = Σ_{u ∈ one-ring(j)} ‖p_j − u‖²`.
///
/// ```
/// use glam::Vec3;
/// let mesh = iep_geom::Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y * 2.0], vec![[0, 1, 2]]).unwrap();
/// // Vertex 0: 1² + 2²; vertex 1: 1² + 5; vertex 2: 2² + 5.
/// let r = iep_geom::distortion_ranking(&mesh);
/// assert!(r.iter().zip([5.0, 6.0, 9.0]).all(|(x, y)| (x - y).abs() < 1e-12));
/// ```
pub fn distortion_ranking(mesh: &Mesh) -> Vec<f64> {
    let squared: Vec<f64> = edge_lengths_f64(mesh).iter().map(|l| l * l).collect();
    edge_sums(mesh, &squared)
}

/// The two-mesh score training uses (one topology): `r_j = Σ_u (‖p_j − u‖_a − ‖p_j − u‖_b)²`,
/// the squared change of each incident edge length between `a` and `b`.
///
/// ```
/// let a = iep_geom::primitives::grid(2, 2, 1.0);
/// let b = a.with_positions(a.positions().iter().map(|p| *p * 2.0).collect()).unwrap();
/// // Scaling by 2 changes every edge by its own length, so the score is the one-mesh one.
/// let pair = iep_geom::distortion_ranking_pair(&a, &b).unwrap();
/// let one = iep_geom::distortion_ranking(&a);
/// assert!(pair.iter().zip(&one).all(|(x, y)| (x - y).abs() < 1e-12));
/// ```
pub fn distortion_ranking_pair(a: &Mesh, b: &Mesh) -> Result<Vec<f64>> {
    a.same_topology(b)?;
    let (la, lb) = (edge_lengths_f64(a), edge_lengths_f64(b));
    let squared_change: Vec<f64> = la.iter().zip(&lb).map(|(x, y)| (x - y).powi(2)).collect();
    Ok(edge_sums(a, &squared_change))
}

/// The `n` highest-scoring vertices, highest first (ties: lower index first; NaN scores last).
///
/// ```
/// assert_eq!(iep_geom::top_n(&[0.5, 3.0, 1.0, 3.0], 3), vec![1, 3, 2]);
/// ```
pub fn top_n(scores: &[f64], n: usize) -> Vec<u32> {
    let mut order: Vec<u32> = (0..scores.len() as u32).collect();
    let key = |&i: &u32| {
        let s = scores[i as usize];
        (
            if s.is_nan() { f64::NEG_INFINITY } else { s },
            std::cmp::Reverse(i),
        )
    };
    let n = n.min(order.len());
    if n == 0 {
        return Vec::new();
    }
    order.select_nth_unstable_by(n - 1, |x, y| key(y).partial_cmp(&key(x)).unwrap());
    order.truncate(n);
    order.sort_unstable_by(|x, y| key(y).partial_cmp(&key(x)).unwrap());
    order
}

/// Edge lengths in `f64`, in [`crate::Topology::edges`] order.
fn edge_lengths_f64(mesh: &Mesh) -> Vec<f64> {
    let p = mesh.positions();
    mesh.topology()
        .edges()
        .iter()
        .map(|&[a, b]| p[a as usize].as_dvec3().distance(p[b as usize].as_dvec3()))
        .collect()
}

/// `Σ_{edges e at j} values[e]` for every vertex `j`.
fn edge_sums(mesh: &Mesh, values: &[f64]) -> Vec<f64> {
    let topology = mesh.topology();
    (0..mesh.vertex_count())
        .map(|v| {
            topology
                .neighbor_edges(v)
                .iter()
                .map(|&e| values[e as usize])
                .sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;

    #[test]
    fn pair_score_is_zero_for_a_rigid_motion_and_peaks_at_a_stretched_vertex() {
        let a = primitives::icosphere(2);
        let rotation = glam::Quat::from_rotation_y(0.7);
        let moved: Vec<_> = a
            .positions()
            .iter()
            .map(|&p| rotation * p + glam::Vec3::X)
            .collect();
        let b = a.with_positions(moved.clone()).unwrap();
        let rigid = distortion_ranking_pair(&a, &b).unwrap();
        assert!(
            rigid.iter().all(|&r| r < 1e-10),
            "{:?}",
            rigid.iter().cloned().fold(0.0, f64::max)
        );

        let mut pulled = moved;
        pulled[17] *= 1.5;
        let c = a.with_positions(pulled).unwrap();
        let scores = distortion_ranking_pair(&b, &c).unwrap();
        assert_eq!(top_n(&scores, 1), vec![17]);
    }

    #[test]
    fn pair_score_needs_one_topology() {
        let a = primitives::icosphere(1);
        let b = primitives::icosphere(2);
        assert!(distortion_ranking_pair(&a, &b).is_err());
    }

    #[test]
    fn top_n_handles_short_inputs_and_nan() {
        assert_eq!(top_n(&[1.0, f64::NAN, 2.0], 5), vec![2, 0, 1]);
        assert!(top_n(&[], 4).is_empty());
        assert!(top_n(&[1.0], 0).is_empty());
    }
}
