//! Evaluation metrics of pose transfer.

use glam::Vec3;
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::{GeomError, Result};
use crate::geodesic::{Connectivity, GeodesicGraph};
use crate::mesh::{Mesh, bounding_box_center};

/// Default number of sampled vertices for [`geodesic_distortion`].
pub const DEFAULT_DISTORTION_SAMPLES: usize = 256;

/// Geodesic distortion between two meshes of one topology: over all pairs of a fixed sample of
/// `samples` vertices (drawn by a generator seeded with `seed`; every vertex when `samples` is
/// at least the vertex count), `mean |d_a − d_b| / mean d_a`, with edge-graph geodesics. Pairs
/// that are unreachable are left out; an error if none is reachable.
///
/// ```
/// let a = iep_geom::primitives::icosphere(2);
/// let b = a.with_positions(a.positions().iter().map(|p| *p * 1.1).collect()).unwrap();
/// let d = iep_geom::geodesic_distortion(&a, &b, 64, 0).unwrap();
/// assert!((d - 0.1).abs() < 1e-5); // a uniform 10 % stretch
/// ```
pub fn geodesic_distortion(a: &Mesh, b: &Mesh, samples: usize, seed: u64) -> Result<f64> {
    a.same_topology(b)?;
    let n = a.vertex_count();
    let chosen: Vec<u32> = if samples >= n {
        (0..n as u32).collect()
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut s: Vec<u32> = sample(&mut rng, n, samples)
            .into_iter()
            .map(|v| v as u32)
            .collect();
        s.sort_unstable();
        s
    };
    let (ga, gb) = (
        GeodesicGraph::new(a, Connectivity::Edges),
        GeodesicGraph::new(b, Connectivity::Edges),
    );
    let (abs_diff, total_a, pairs) = chosen
        .par_iter()
        .enumerate()
        .map(|(i, &s)| {
            let (da, db) = (ga.single_source(s)?, gb.single_source(s)?);
            let mut acc = (0.0f64, 0.0f64, 0usize);
            for &t in &chosen[i + 1..] {
                let (x, y) = (da[t as usize], db[t as usize]);
                if x.is_finite() && y.is_finite() {
                    acc.0 += f64::from((x - y).abs());
                    acc.1 += f64::from(x);
                    acc.2 += 1;
                }
            }
            Ok(acc)
        })
        .try_reduce(
            || (0.0, 0.0, 0),
            |x, y| Ok((x.0 + y.0, x.1 + y.1, x.2 + y.2)),
        )?;
    if pairs == 0 || total_a == 0.0 {
        return Err(GeomError::InvalidArgument(
            "no pair of sampled vertices is connected: geodesic distortion is undefined".into(),
        ));
    }
    Ok(abs_diff / total_a)
}

/// Point-wise mesh distance (PMD, as in NPT): each mesh centred on its bounding-box centre,
/// then the mean over vertices of the squared distance `‖a_i − b_i‖²`.
///
/// ```
/// use glam::Vec3;
/// let a = [Vec3::ZERO, Vec3::X];
/// let b = [Vec3::new(0.0, 3.0, 0.0), Vec3::new(1.0, 5.0, 0.0)];
/// // After centring, the second mesh is a's points moved by ±1 in y.
/// assert_eq!(iep_geom::pmd(&a, &b).unwrap(), 1.0);
/// ```
pub fn pmd(a: &[Vec3], b: &[Vec3]) -> Result<f64> {
    centred_distances(a, b).map(|d| d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64)
}

/// Disentanglement error: after the same bounding-box centring as [`pmd`], the mean vertex
/// L2 distance `‖a_i − b_i‖`, in the meshes' own units.
///
/// ```
/// use glam::Vec3;
/// let a = [Vec3::ZERO, Vec3::X];
/// let b = [Vec3::new(0.0, 3.0, 0.0), Vec3::new(1.0, 5.0, 0.0)];
/// assert_eq!(iep_geom::disentanglement_error(&a, &b).unwrap(), 1.0);
/// ```
pub fn disentanglement_error(a: &[Vec3], b: &[Vec3]) -> Result<f64> {
    centred_distances(a, b).map(|d| d.iter().sum::<f64>() / d.len() as f64)
}

fn centred_distances(a: &[Vec3], b: &[Vec3]) -> Result<Vec<f64>> {
    if a.len() != b.len() || a.is_empty() {
        return Err(GeomError::TopologyMismatch(format!(
            "{} vertices against {}: the metric compares vertex i with vertex i",
            a.len(),
            b.len()
        )));
    }
    let (ca, cb) = (
        bounding_box_center(a).as_dvec3(),
        bounding_box_center(b).as_dvec3(),
    );
    Ok(a.iter()
        .zip(b)
        .map(|(p, q)| ((p.as_dvec3() - ca) - (q.as_dvec3() - cb)).length())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;

    #[test]
    fn translation_does_not_count() {
        let a = primitives::icosphere(2);
        let moved: Vec<Vec3> = a
            .positions()
            .iter()
            .map(|&p| p + Vec3::new(3.0, -2.0, 1.0))
            .collect();
        assert!(pmd(a.positions(), &moved).unwrap() < 1e-12);
        assert!(disentanglement_error(a.positions(), &moved).unwrap() < 1e-6);
    }

    #[test]
    fn mismatched_counts_are_an_error() {
        assert!(pmd(&[Vec3::ZERO], &[Vec3::ZERO, Vec3::X]).is_err());
        assert!(disentanglement_error(&[], &[]).is_err());
    }

    #[test]
    fn isometry_has_zero_distortion_and_a_stretch_does_not() {
        let a = primitives::icosphere(2);
        let rotation = glam::Quat::from_rotation_z(1.1);
        let rotated = a
            .with_positions(a.positions().iter().map(|&p| rotation * p).collect())
            .unwrap();
        assert!(geodesic_distortion(&a, &rotated, 50, 1).unwrap() < 1e-5);
        let squashed = a
            .with_positions(
                a.positions()
                    .iter()
                    .map(|&p| p * Vec3::new(1.0, 1.0, 0.5))
                    .collect(),
            )
            .unwrap();
        assert!(geodesic_distortion(&a, &squashed, 50, 1).unwrap() > 0.05);
    }

    #[test]
    fn distortion_needs_one_topology() {
        assert!(
            geodesic_distortion(&primitives::icosphere(1), &primitives::icosphere(2), 10, 0)
                .is_err()
        );
    }
}
