//! Small meshes with known geometry, for examples, tests and benchmarks.

use std::collections::HashMap;

use glam::Vec3;

use crate::mesh::Mesh;

/// A planar grid of `cells_x × cells_y` squares of side `spacing` in the `z = 0` plane, each
/// square split into two triangles, with `(cells_x + 1) × (cells_y + 1)` vertices numbered row
/// by row from the origin.
///
/// ```
/// let grid = iep_geom::primitives::grid(2, 3, 0.5);
/// assert_eq!(grid.vertex_count(), 3 * 4);
/// assert_eq!(grid.face_count(), 2 * 2 * 3);
/// ```
pub fn grid(cells_x: usize, cells_y: usize, spacing: f32) -> Mesh {
    assert!(cells_x > 0 && cells_y > 0, "a grid needs at least one cell");
    let row = cells_x + 1;
    let positions = (0..=cells_y)
        .flat_map(|j| {
            (0..=cells_x).map(move |i| Vec3::new(i as f32 * spacing, j as f32 * spacing, 0.0))
        })
        .collect();
    let faces = (0..cells_y)
        .flat_map(|j| {
            (0..cells_x).flat_map(move |i| {
                let v = (j * row + i) as u32;
                let (right, up, diag) = (v + 1, v + row as u32, v + row as u32 + 1);
                [[v, right, diag], [v, diag, up]]
            })
        })
        .collect();
    Mesh::new(positions, faces).expect("a grid is a valid mesh")
}

/// An open tube along `z`: `rings` circles of `segments` vertices each, of radius `radius`,
/// evenly spaced from `z = 0` to `z = length`, neighbouring rings joined by triangle strips.
/// Vertex `ring · segments + k` sits at angle `2πk / segments` on ring `ring`.
///
/// ```
/// let tube = iep_geom::primitives::cylinder(5, 12, 0.5, 2.0);
/// assert_eq!(tube.vertex_count(), 60);
/// assert_eq!(tube.face_count(), 2 * 12 * 4);
/// assert!((tube.positions()[12].z - 0.5).abs() < 1e-6); // ring 1 at z = 2 / 4
/// ```
pub fn cylinder(rings: usize, segments: usize, radius: f32, length: f32) -> Mesh {
    assert!(
        rings >= 2 && segments >= 3,
        "a cylinder needs 2 rings of 3 vertices"
    );
    let positions = (0..rings)
        .flat_map(|r| {
            let z = length * r as f32 / (rings - 1) as f32;
            (0..segments).map(move |k| {
                let angle = std::f32::consts::TAU * k as f32 / segments as f32;
                Vec3::new(radius * angle.cos(), radius * angle.sin(), z)
            })
        })
        .collect();
    let faces = (0..rings - 1)
        .flat_map(|r| {
            (0..segments).flat_map(move |k| {
                let v = |ring: usize, k: usize| (ring * segments + k % segments) as u32;
                let (a, b, c, d) = (v(r, k), v(r, k + 1), v(r + 1, k + 1), v(r + 1, k));
                [[a, b, c], [a, c, d]]
            })
        })
        .collect();
    Mesh::new(positions, faces).expect("a cylinder is a valid mesh")
}

/// A unit sphere: the icosahedron with each face split into four `subdivisions` times, every
/// vertex projected onto the sphere. `10 · 4^s + 2` vertices.
///
/// ```
/// let sphere = iep_geom::primitives::icosphere(1);
/// assert_eq!(sphere.vertex_count(), 42);
/// assert!(sphere.positions().iter().all(|p| (p.length() - 1.0).abs() < 1e-6));
/// ```
pub fn icosphere(subdivisions: u32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| Vec3::from_array(p).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let p = (positions[a as usize] + positions[b as usize]).normalize();
                positions.push(p);
                positions.len() as u32 - 1
            })
        };
        faces = faces
            .iter()
            .flat_map(|&[a, b, c]| {
                let ab = midpoint(a, b, &mut positions);
                let bc = midpoint(b, c, &mut positions);
                let ca = midpoint(c, a, &mut positions);
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    Mesh::new(positions, faces).expect("an icosphere is a valid mesh")
}

/// Two separate triangles (vertices 0–2 and 3–5): a mesh of two connected components.
#[cfg(test)]
pub(crate) fn two_triangles() -> Mesh {
    Mesh::new(
        vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::Z + Vec3::X,
            Vec3::Z + Vec3::Y,
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    )
    .expect("two triangles are a valid mesh")
}
