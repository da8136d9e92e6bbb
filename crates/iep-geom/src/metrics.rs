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
    let chosen = sample_vertices(a.vertex_count(), samples, seed);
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

/// `samples` sorted vertex indices of `0..n` drawn by a generator seeded with `seed` (all of
/// them when `samples >= n`): the fixed vertex sample of the geodesic-distortion metrics.
fn sample_vertices(n: usize, samples: usize, seed: u64) -> Vec<u32> {
    if samples >= n {
        return (0..n as u32).collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s: Vec<u32> = sample(&mut rng, n, samples)
        .into_iter()
        .map(|v| v as u32)
        .collect();
    s.sort_unstable();
    s
}

/// Geodesic distortion per vertex, for colour maps: for each vertex `v`, over the sources of
/// the same fixed sample as [`geodesic_distortion`], `Σ_s |d_a(s, v) − d_b(s, v)| / Σ_s
/// d_a(s, v)` (0 where no sampled source reaches `v`).
///
/// ```
/// let a = iep_geom::primitives::icosphere(2);
/// let b = a.with_positions(a.positions().iter().map(|p| *p * 1.25).collect()).unwrap();
/// let d = iep_geom::geodesic_distortion_per_vertex(&a, &b, 16, 0).unwrap();
/// assert_eq!(d.len(), a.vertex_count());
/// assert!(d.iter().all(|x| (x - 0.25).abs() < 1e-5)); // a uniform 25 % stretch
/// ```
pub fn geodesic_distortion_per_vertex(
    a: &Mesh,
    b: &Mesh,
    samples: usize,
    seed: u64,
) -> Result<Vec<f32>> {
    a.same_topology(b)?;
    let n = a.vertex_count();
    let (ga, gb) = (
        GeodesicGraph::new(a, Connectivity::Edges),
        GeodesicGraph::new(b, Connectivity::Edges),
    );
    let (diff, total) = sample_vertices(n, samples, seed)
        .par_iter()
        .map(|&s| {
            let (da, db) = (ga.single_source(s)?, gb.single_source(s)?);
            let mut acc = (vec![0.0f64; n], vec![0.0f64; n]);
            for (v, (x, y)) in da.iter().zip(&db).enumerate() {
                if x.is_finite() && y.is_finite() {
                    acc.0[v] += f64::from((x - y).abs());
                    acc.1[v] += f64::from(*x);
                }
            }
            Ok(acc)
        })
        .try_reduce(
            || (vec![0.0; n], vec![0.0; n]),
            |mut x, y| {
                x.0.iter_mut().zip(&y.0).for_each(|(p, q)| *p += q);
                x.1.iter_mut().zip(&y.1).for_each(|(p, q)| *p += q);
                Ok(x)
            },
        )?;
    Ok(diff
        .iter()
        .zip(&total)
        .map(|(d, t)| if *t > 0.0 { (d / t) as f32 } else { 0.0 })
        .collect())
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

/// Mean relative edge-length error of `a` against `b` (the reference, the ground truth in an
/// evaluation): the mean over edges of `|ℓ_a − ℓ_b| / ℓ_b`. Scale-free and blind to rigid
/// motions, it measures identity (the intrinsic shape) where vertex errors measure pose.
/// Edges of zero length in `b` are skipped.
///
/// ```
/// use glam::Vec3;
/// let b = iep_geom::Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap();
/// // Twice as large: every edge is 100 % longer.
/// let a = b.with_positions(b.positions().iter().map(|p| *p * 2.0).collect()).unwrap();
/// assert!((iep_geom::edge_length_error(&a, &b).unwrap() - 1.0).abs() < 1e-6);
/// ```
pub fn edge_length_error(a: &Mesh, b: &Mesh) -> Result<f64> {
    a.same_topology(b)?;
    let (la, lb) = (a.edge_lengths(), b.edge_lengths());
    let (sum, count) = la
        .iter()
        .zip(&lb)
        .filter(|&(_, &reference)| reference > 0.0)
        .fold((0.0f64, 0usize), |(sum, count), (&x, &reference)| {
            (
                sum + f64::from((x - reference).abs() / reference),
                count + 1,
            )
        });
    if count == 0 {
        return Err(GeomError::InvalidArgument(
            "the reference mesh has no edge of positive length".into(),
        ));
    }
    Ok(sum / count as f64)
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
    fn edge_length_error_ignores_rigid_motions_and_sees_a_stretch() {
        let sphere = primitives::icosphere(2);
        let turn = glam::Quat::from_rotation_x(0.9);
        let moved = sphere
            .with_positions(
                sphere
                    .positions()
                    .iter()
                    .map(|&p| turn * p + Vec3::ONE)
                    .collect(),
            )
            .unwrap();
        assert!(edge_length_error(&moved, &sphere).unwrap() < 1e-6);
        // Stretched 10 % along x: edges gain between 0 and 10 %, some of them a lot.
        let stretched = sphere
            .with_positions(
                sphere
                    .positions()
                    .iter()
                    .map(|&p| p * Vec3::new(1.1, 1.0, 1.0))
                    .collect(),
            )
            .unwrap();
        let error = edge_length_error(&stretched, &sphere).unwrap();
        assert!(error > 0.02 && error < 0.1, "{error}");
        let other = primitives::icosphere(1);
        assert!(matches!(
            edge_length_error(&other, &sphere),
            Err(GeomError::TopologyMismatch(_))
        ));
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

    #[test]
    fn per_vertex_distortion_is_local_and_agrees_with_the_scalar_on_a_stretch() {
        let a = primitives::grid(20, 20, 0.1);
        // Stretch only the right half (x > 1) by 50 % in x: its vertices distort, the left
        // edge's far less.
        let b = a
            .with_positions(
                a.positions()
                    .iter()
                    .map(|&p| {
                        let x = if p.x > 1.0 {
                            1.0 + (p.x - 1.0) * 1.5
                        } else {
                            p.x
                        };
                        Vec3::new(x, p.y, p.z)
                    })
                    .collect(),
            )
            .unwrap();
        let d = geodesic_distortion_per_vertex(&a, &b, 64, 3).unwrap();
        let right: f32 = (0..21).map(|r| d[r * 21 + 20]).sum::<f32>() / 21.0;
        let left: f32 = (0..21).map(|r| d[r * 21]).sum::<f32>() / 21.0;
        assert!(
            right > 2.0 * left && right > 0.05,
            "left {left}, right {right}"
        );
        let same = geodesic_distortion_per_vertex(&a, &a, 64, 3).unwrap();
        assert!(same.iter().all(|&x| x == 0.0));
        assert!(geodesic_distortion_per_vertex(&a, &primitives::icosphere(1), 4, 0).is_err());
    }
}
