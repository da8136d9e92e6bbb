//! A dense map from the vertices of one mesh onto the surface of another: for each vertex, a
//! face of the other mesh and barycentric weights in it. Made once (from a registered result
//! and the pose source it was registered onto), it carries any other pose of that pose source
//! (a motion's later frames, with the pose source's faces) to points for the first mesh's
//! vertices, which share the first mesh's vertex order: the pose source of a geometric
//! transfer onto the first mesh, with no model in between.
//!
//! ```
//! use glam::Vec3;
//! use iep_geom::SurfaceMap;
//! let square = iep_geom::primitives::grid(2, 2, 0.5); // the unit square in z = 0
//! let points = [Vec3::new(0.3, 0.6, 0.2), Vec3::new(0.9, 0.1, -0.1)];
//! let map = SurfaceMap::nearest(&points, None, &square).unwrap();
//! // The square itself: each point lands where it is nearest, in the plane.
//! let on = map.apply(square.positions()).unwrap();
//! assert!(on[0].distance(Vec3::new(0.3, 0.6, 0.0)) < 1e-6);
//! // The square lifted by 1: the points follow it.
//! let lifted: Vec<Vec3> = square.positions().iter().map(|&p| p + Vec3::Z).collect();
//! assert!(map.apply(&lifted).unwrap()[1].distance(Vec3::new(0.9, 0.1, 1.0)) < 1e-6);
//! ```

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{GeomError, Result};
use crate::mesh::Mesh;
use crate::surface::{Surface, barycentric};

/// How far, as a cosine, a point's normal may turn from the face it maps onto (as the
/// registration's default); a point with no such face among the nearest takes the nearest.
const MIN_NORMAL_COS: f32 = 0.3;

/// Points mapped onto a mesh's surface: each a face's three corners and their weights.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMap {
    corners: Vec<[u32; 3]>,
    weights: Vec<Vec3>,
    /// The vertex count of the mesh mapped onto.
    onto: usize,
}

impl SurfaceMap {
    /// Each of `points` mapped to the nearest point of `onto`'s faces; with `normals` (one a
    /// point), to the nearest on a face whose normal is within about 72° of the point's, where
    /// one of the nearest faces is.
    ///
    /// Errors: `normals` of another length, or a mesh with no face of any area.
    pub fn nearest(points: &[Vec3], normals: Option<&[Vec3]>, onto: &Mesh) -> Result<SurfaceMap> {
        if let Some(normals) = normals
            && normals.len() != points.len()
        {
            return Err(GeomError::InvalidArgument(format!(
                "{} normals for {} points",
                normals.len(),
                points.len()
            )));
        }
        let surface = Surface::of_mesh(onto);
        let (faces, p) = (onto.faces(), onto.positions());
        let hits: Vec<Option<([u32; 3], Vec3)>> = points
            .par_iter()
            .enumerate()
            .map(|(i, &q)| {
                let facing = normals.map(|n| (n[i], MIN_NORMAL_COS));
                let hit = surface
                    .closest(q, facing)
                    .or_else(|| surface.closest(q, None))?;
                let corners = faces[hit.face? as usize];
                let [a, b, c] = corners.map(|v| p[v as usize]);
                Some((corners, barycentric(hit.point, a, b, c)))
            })
            .collect();
        let mut map = SurfaceMap {
            corners: Vec::with_capacity(points.len()),
            weights: Vec::with_capacity(points.len()),
            onto: onto.vertex_count(),
        };
        for hit in hits {
            let (corners, weights) = hit.ok_or_else(|| {
                GeomError::InvalidArgument("the mesh to map onto has no face of any area".into())
            })?;
            map.corners.push(corners);
            map.weights.push(weights);
        }
        Ok(map)
    }

    /// How many points the map carries.
    pub fn len(&self) -> usize {
        self.corners.len()
    }

    /// Whether it carries none.
    pub fn is_empty(&self) -> bool {
        self.corners.is_empty()
    }

    /// The mapped points on the mesh mapped onto with its vertices at `positions` (that mesh
    /// in another pose: its vertex order). Errors: another vertex count.
    pub fn apply(&self, positions: &[Vec3]) -> Result<Vec<Vec3>> {
        if positions.len() != self.onto {
            return Err(GeomError::TopologyMismatch(format!(
                "the map was made onto a mesh of {} vertices, not {}",
                self.onto,
                positions.len()
            )));
        }
        Ok(self.blend(|c, w| {
            positions[c[0] as usize] * w.x
                + positions[c[1] as usize] * w.y
                + positions[c[2] as usize] * w.z
        }))
    }

    /// `blend(corners, weights)` for each mapped point, in parallel: any quantity of the mesh
    /// mapped onto (a rotation a vertex, say) interpolated at the points.
    pub fn blend<T: Send>(&self, blend: impl Fn([u32; 3], Vec3) -> T + Sync) -> Vec<T> {
        self.corners
            .par_iter()
            .zip(&self.weights)
            .map(|(&c, &w)| blend(c, w))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::icosphere;
    use glam::Quat;

    #[test]
    fn points_on_a_sphere_follow_it_through_any_rigid_motion() {
        let sphere = icosphere(3);
        // Points of a finer sphere, slightly inside: each maps to the surface just outside it.
        let fine: Vec<Vec3> = icosphere(4).positions().iter().map(|&p| p * 0.98).collect();
        let map = SurfaceMap::nearest(&fine, None, &sphere).unwrap();
        assert_eq!(map.len(), fine.len());
        let on = map.apply(sphere.positions()).unwrap();
        for (q, p) in on.iter().zip(&fine) {
            assert!(q.distance(*p / 0.98) < 0.01, "{q} {p}"); // on the coarse faces
        }
        let turn = Quat::from_rotation_y(1.1);
        let moved: Vec<Vec3> = sphere
            .positions()
            .iter()
            .map(|&p| turn * p + Vec3::new(2.0, 0.0, -1.0))
            .collect();
        for (after, before) in map.apply(&moved).unwrap().iter().zip(&on) {
            let want = turn * *before + Vec3::new(2.0, 0.0, -1.0);
            assert!(after.distance(want) < 1e-5);
        }
        // Weights are convex: each mapped point lies within its face.
        assert!(map.weights.iter().all(|w| w.min_element() > -1e-4));
        assert!(
            map.weights
                .iter()
                .all(|w| (w.x + w.y + w.z - 1.0).abs() < 1e-5)
        );
    }

    #[test]
    fn normals_keep_a_point_off_the_nearer_face_that_faces_away() {
        // Two parallel squares 0.1 apart, facing up (z = 0) and down (z = 0.1): a point just
        // under the upper one, whose normal points down, maps onto it, not onto the nearer
        // side of the lower.
        let lower = crate::primitives::grid(2, 2, 0.5);
        let n = lower.vertex_count() as u32;
        let mut positions = lower.positions().to_vec();
        positions.extend(lower.positions().iter().map(|&p| p + Vec3::Z * 0.1));
        let mut faces = lower.faces().to_vec();
        faces.extend(lower.faces().iter().map(|f| [f[0] + n, f[2] + n, f[1] + n]));
        let two = Mesh::new(positions, faces).unwrap();
        let q = [Vec3::new(0.5, 0.5, 0.04)];
        let near = SurfaceMap::nearest(&q, None, &two).unwrap();
        assert!(near.apply(two.positions()).unwrap()[0].z.abs() < 1e-6);
        let facing = SurfaceMap::nearest(&q, Some(&[-Vec3::Z]), &two).unwrap();
        assert!((facing.apply(two.positions()).unwrap()[0].z - 0.1).abs() < 1e-6);
    }

    #[test]
    fn mismatches_are_errors() {
        let sphere = icosphere(1);
        let q = [Vec3::ONE];
        let error = SurfaceMap::nearest(&q, Some(&[Vec3::Z, Vec3::Z]), &sphere).unwrap_err();
        assert!(
            error.to_string().contains("2 normals for 1 points"),
            "{error}"
        );
        let map = SurfaceMap::nearest(&q, None, &sphere).unwrap();
        let error = map.apply(icosphere(2).positions()).unwrap_err();
        assert!(
            error.to_string().contains("onto a mesh of 42 vertices"),
            "{error}"
        );
    }
}
