//! Laplacian smoothing and the Laplacian smoothing group `L_group` of IEP-GAN.

use std::ops::RangeInclusive;

use glam::{DVec3, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::mesh::Mesh;

/// The paper's step size λ.
pub const DEFAULT_LAMBDA: f64 = 0.5;

/// The paper's range of smoothing iteration counts for `L_group`.
pub const GROUP_ITERATIONS: RangeInclusive<u32> = 1..=100;

/// One member of a smoothing group: the positions after `iterations` smoothing steps.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedCopy {
    /// How many steps were applied.
    pub iterations: u32,
    /// The smoothed positions (same topology as the input).
    pub positions: Vec<Vec3>,
}

/// `iterations` steps of `x ← x + λ (mean of one-ring − x)`, all vertices updated at once
/// (Jacobi), accumulated in `f64`. Vertices without neighbours stay put.
///
/// ```
/// let grid = iep_geom::primitives::grid(4, 4, 1.0);
/// // A plane stays a plane.
/// let smoothed = iep_geom::smooth(&grid, 10, 0.5);
/// assert!(smoothed.iter().all(|p| p.z == 0.0));
/// ```
pub fn smooth(mesh: &Mesh, iterations: u32, lambda: f64) -> Vec<Vec3> {
    smooth_many(mesh, &[iterations], lambda).remove(0)
}

/// Smoothings for several iteration counts at the cost of the largest one: steps are applied
/// once, and a copy is taken as each count is reached. Results follow `iterations`' order.
///
/// ```
/// let sphere = iep_geom::primitives::icosphere(2);
/// let copies = iep_geom::smooth_many(&sphere, &[5, 1], 0.5);
/// assert_eq!(copies[0], iep_geom::smooth(&sphere, 5, 0.5));
/// assert_eq!(copies[1], iep_geom::smooth(&sphere, 1, 0.5));
/// ```
pub fn smooth_many(mesh: &Mesh, iterations: &[u32], lambda: f64) -> Vec<Vec<Vec3>> {
    let topology = mesh.topology();
    let mut order: Vec<usize> = (0..iterations.len()).collect();
    order.sort_by_key(|&i| iterations[i]);

    let mut current: Vec<DVec3> = mesh.positions().iter().map(|p| p.as_dvec3()).collect();
    let mut next = current.clone();
    let mut results = vec![Vec::new(); iterations.len()];
    let mut done = 0u32;
    for &slot in &order {
        while done < iterations[slot] {
            for (v, out) in next.iter_mut().enumerate() {
                let ring = topology.neighbors(v);
                *out = if ring.is_empty() {
                    current[v]
                } else {
                    let mean = ring.iter().map(|&u| current[u as usize]).sum::<DVec3>()
                        / ring.len() as f64;
                    current[v] + lambda * (mean - current[v])
                };
            }
            std::mem::swap(&mut current, &mut next);
            done += 1;
        }
        results[slot] = current.iter().map(|p| p.as_vec3()).collect();
    }
    results
}

/// The Laplacian smoothing group `L_group`: `count` smoothed copies of `mesh` with λ = 0.5 and
/// iteration counts drawn uniformly from [`GROUP_ITERATIONS`] by a generator seeded with `seed`
/// (the same seed gives the same group).
///
/// ```
/// let sphere = iep_geom::primitives::icosphere(1);
/// let group = iep_geom::laplacian_group(&sphere, 3, 42);
/// assert_eq!(group.len(), 3);
/// assert!(group.iter().all(|c| (1..=100).contains(&c.iterations)));
/// assert_eq!(group, iep_geom::laplacian_group(&sphere, 3, 42));
/// ```
pub fn laplacian_group(mesh: &Mesh, count: usize, seed: u64) -> Vec<SmoothedCopy> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let iterations: Vec<u32> = (0..count)
        .map(|_| rng.random_range(GROUP_ITERATIONS))
        .collect();
    smooth_many(mesh, &iterations, DEFAULT_LAMBDA)
        .into_iter()
        .zip(iterations)
        .map(|(positions, iterations)| SmoothedCopy {
            iterations,
            positions,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;

    #[test]
    fn one_step_moves_a_vertex_halfway_to_its_ring_mean() {
        // Vertex 4 is the centre of a 2×2 grid; lift it and smooth once.
        let grid = primitives::grid(2, 2, 1.0);
        let mut p = grid.positions().to_vec();
        p[4].z = 1.0;
        let lifted = grid.with_positions(p).unwrap();
        let ring = lifted.topology().neighbors(4);
        let ring_mean_z = 0.0; // the neighbours are all on the plane
        let smoothed = smooth(&lifted, 1, 0.5);
        assert_eq!(smoothed[4].z, 1.0 + 0.5 * (ring_mean_z - 1.0));
        // A neighbour moves towards the lifted centre by λ · (1 / its degree).
        let n = ring[0] as usize;
        let degree = lifted.topology().neighbors(n).len() as f32;
        assert!((smoothed[n].z - 0.5 / degree).abs() < 1e-7);
    }

    #[test]
    fn smoothing_shrinks_a_sphere() {
        let sphere = primitives::icosphere(2);
        let radius = |p: &[Vec3]| p.iter().map(|v| v.length()).sum::<f32>() / p.len() as f32;
        let r10 = radius(&smooth(&sphere, 10, 0.5));
        let r50 = radius(&smooth(&sphere, 50, 0.5));
        assert!(r10 < 1.0 && r50 < r10, "{r10} {r50}");
    }

    #[test]
    fn zero_iterations_is_the_identity_and_isolated_vertices_stay() {
        let mesh = Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(5.0)],
            vec![[0, 1, 2]],
        )
        .unwrap();
        assert_eq!(smooth(&mesh, 0, 0.5), mesh.positions());
        assert_eq!(smooth(&mesh, 7, 0.5)[3], Vec3::splat(5.0));
    }

    #[test]
    fn different_seeds_draw_different_groups() {
        let sphere = primitives::icosphere(1);
        let a: Vec<u32> = laplacian_group(&sphere, 8, 1)
            .iter()
            .map(|c| c.iterations)
            .collect();
        let b: Vec<u32> = laplacian_group(&sphere, 8, 2)
            .iter()
            .map(|c| c.iterations)
            .collect();
        assert_ne!(a, b);
    }
}
