//! Closest points on a surface: any point of any face of a triangle mesh, or the nearest
//! point of a point set (a scan without faces), by an R*-tree (the `rstar` crate) over its
//! triangles or points.
//!
//! ```
//! use glam::Vec3;
//! use iep_geom::surface::Surface;
//! let square = iep_geom::primitives::grid(2, 2, 0.5); // the unit square in z = 0
//! let surface = Surface::of_mesh(&square);
//! let hit = surface.closest(Vec3::new(0.3, 0.6, 0.2), None).unwrap();
//! assert!(hit.point.distance(Vec3::new(0.3, 0.6, 0.0)) < 1e-6);
//! assert!(hit.normal.unwrap().z.abs() > 0.999);
//! ```

use glam::Vec3;
use rstar::primitives::GeomWithData;
use rstar::{AABB, PointDistance, RStarInsertionStrategy, RTree, RTreeObject, RTreeParams};

use crate::mesh::Mesh;

/// How many of the nearest faces [`Surface::closest`] looks through for one whose normal
/// agrees before it gives up.
const CANDIDATES: usize = 16;

/// A point of a surface nearest to a query, with the surface's normal there (a mesh's face
/// normal; none for a point set) and the face it lies on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The point.
    pub point: Vec3,
    /// The unit normal of the face it lies on.
    pub normal: Option<Vec3>,
    /// The index of the mesh's face it lies on (none for a point set).
    pub face: Option<u32>,
}

/// A triangle in the tree: its corners, unit normal and index among the mesh's faces.
#[derive(Debug, Clone, Copy)]
struct Triangle {
    corners: [Vec3; 3],
    normal: Vec3,
    face: u32,
}

impl RTreeObject for Triangle {
    type Envelope = AABB<[f32; 3]>;

    fn envelope(&self) -> Self::Envelope {
        let [a, b, c] = self.corners;
        AABB::from_corners(a.min(b).min(c).to_array(), a.max(b).max(c).to_array())
    }
}

impl PointDistance for Triangle {
    fn distance_2(&self, point: &[f32; 3]) -> f32 {
        let p = Vec3::from_array(*point);
        let [a, b, c] = self.corners;
        closest_point_on_triangle(p, a, b, c).distance_squared(p)
    }
}

/// Wider nodes than rstar's default (6): fewer heap steps a query, measured faster for
/// closest points on body meshes.
struct Wide;

impl RTreeParams for Wide {
    const MIN_SIZE: usize = 5;
    const MAX_SIZE: usize = 16;
    const REINSERTION_COUNT: usize = 4;
    type DefaultInsertionStrategy = RStarInsertionStrategy;
}

/// A surface that answers closest-point queries: a mesh's faces, or a point set.
pub struct Surface {
    triangles: Option<RTree<Triangle, Wide>>,
    points: RTree<GeomWithData<[f32; 3], u32>>,
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    area: Option<f64>,
}

impl Surface {
    /// The surface of `mesh`'s faces (degenerate faces, of no area, are left out).
    pub fn of_mesh(mesh: &Mesh) -> Surface {
        let p = mesh.positions();
        let triangles = mesh
            .faces()
            .iter()
            .zip(0..)
            .filter_map(|(f, face)| {
                let corners = f.map(|i| p[i as usize]);
                let normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
                normal.try_normalize().map(|normal| Triangle {
                    corners,
                    normal,
                    face,
                })
            })
            .collect();
        Surface {
            triangles: Some(RTree::bulk_load_with_params(triangles)),
            normals: Some(mesh.vertex_normals()),
            area: Some(mesh.area()),
            ..Surface::of_points(p)
        }
    }

    /// The surface a point set samples: its points, without normals.
    pub fn of_points(points: &[Vec3]) -> Surface {
        let tree = points
            .iter()
            .enumerate()
            .map(|(i, p)| GeomWithData::new(p.to_array(), i as u32))
            .collect();
        Surface {
            triangles: None,
            points: RTree::bulk_load(tree),
            positions: points.to_vec(),
            normals: None,
            area: None,
        }
    }

    /// The surface's vertices (or points).
    pub fn vertices(&self) -> &[Vec3] {
        &self.positions
    }

    /// The vertices' unit normals (none for a point set).
    pub fn vertex_normals(&self) -> Option<&[Vec3]> {
        self.normals.as_deref()
    }

    /// The mesh's surface area ([`Mesh::area`]; none for a point set).
    pub fn area(&self) -> Option<f64> {
        self.area
    }

    /// The factor that brings this surface to `area` about any centre: `√(area / own area)`,
    /// and 1 for a point set (it has no area) or where either area is not positive. The one
    /// rule by which a pose source is matched at the shape source's size (the registration,
    /// the model's pose-code fit).
    ///
    /// ```
    /// use iep_geom::surface::Surface;
    /// let sphere = iep_geom::primitives::icosphere(2);
    /// let area = sphere.area();
    /// assert!((Surface::of_mesh(&sphere).scale_to(4.0 * area) - 2.0).abs() < 1e-9);
    /// assert_eq!(Surface::of_points(sphere.positions()).scale_to(4.0 * area), 1.0);
    /// ```
    pub fn scale_to(&self, area: f64) -> f64 {
        self.area.map_or(1.0, |own| area_scale(own, area))
    }

    /// The point of the surface nearest to `p`; with `facing = Some((n, min_cos))`, the
    /// nearest on a face whose normal is within `acos(min_cos)` of `n`, among the few nearest
    /// faces (none if none of them is). A point set's points have no normals and always match.
    pub fn closest(&self, p: Vec3, facing: Option<(Vec3, f32)>) -> Option<Hit> {
        let Some(triangles) = &self.triangles else {
            return self.points.nearest_neighbor(p.to_array()).map(|q| Hit {
                point: Vec3::from_array(*q.geom()),
                normal: None,
                face: None,
            });
        };
        let agrees = |t: &Triangle| facing.is_none_or(|(n, min_cos)| t.normal.dot(n) >= min_cos);
        // The nearest face first (the common case, and a cheaper search than the ordered walk).
        let nearest = triangles.nearest_neighbor(p.to_array())?;
        let found = if agrees(nearest) {
            Some(nearest)
        } else {
            triangles
                .nearest_neighbor_iter(p.to_array())
                .take(CANDIDATES)
                .find(|t| agrees(t))
        };
        found.map(|t| {
            let [a, b, c] = t.corners;
            Hit {
                point: closest_point_on_triangle(p, a, b, c),
                normal: Some(t.normal),
                face: Some(t.face),
            }
        })
    }
}

/// The factor that brings a surface of area `own` to `area` about any centre: `√(area / own)`,
/// and 1 where either area is not positive ([`Surface::scale_to`]'s rule, for a mesh whose
/// area is known without building its surface).
///
/// ```
/// assert_eq!(iep_geom::surface::area_scale(2.0, 8.0), 2.0);
/// assert_eq!(iep_geom::surface::area_scale(0.0, 8.0), 1.0);
/// ```
pub fn area_scale(own: f64, area: f64) -> f64 {
    if own > 0.0 && area > 0.0 {
        (area / own).sqrt()
    } else {
        1.0
    }
}

/// The point of the triangle `a b c` nearest to `p` (Ericson, *Real-Time Collision Detection*,
/// 5.1.5: by the Voronoi region of `p` among the corners, the edges and the face).
///
/// ```
/// use glam::Vec3;
/// use iep_geom::surface::closest_point_on_triangle;
/// let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
/// let inside = closest_point_on_triangle(Vec3::new(0.2, 0.2, 1.0), a, b, c);
/// assert!(inside.distance(Vec3::new(0.2, 0.2, 0.0)) < 1e-6);
/// assert_eq!(closest_point_on_triangle(Vec3::new(-1.0, -1.0, 0.0), a, b, c), a);
/// assert_eq!(closest_point_on_triangle(Vec3::new(0.5, -2.0, 0.0), a, b, c), Vec3::new(0.5, 0.0, 0.0));
/// ```
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denominator = 1.0 / (va + vb + vc);
    a + ab * (vb * denominator) + ac * (vc * denominator)
}

/// The barycentric weights of `p` (a point of the triangle's plane) in the triangle `a b c`:
/// `p = w.x a + w.y b + w.z c` with `w.x + w.y + w.z = 1`; a degenerate triangle gives `a`'s
/// corner all the weight.
///
/// ```
/// use glam::Vec3;
/// use iep_geom::surface::barycentric;
/// let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
/// let w = barycentric(Vec3::new(0.25, 0.5, 0.0), a, b, c);
/// assert!(w.distance(Vec3::new(0.25, 0.25, 0.5)) < 1e-6);
/// ```
pub fn barycentric(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (ab.dot(ab), ab.dot(ac), ac.dot(ac));
    let (d20, d21) = (ap.dot(ab), ap.dot(ac));
    let denominator = d00 * d11 - d01 * d01;
    if denominator.abs() <= f32::EPSILON * d00 * d11 {
        return Vec3::X;
    }
    let v = (d11 * d20 - d01 * d21) / denominator;
    let w = (d00 * d21 - d01 * d20) / denominator;
    Vec3::new(1.0 - v - w, v, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The nearest of many points spread over the triangle: a brute-force reference.
    fn sampled_nearest(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f32 {
        let n = 200;
        let mut best = f32::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                best = best.min((a + (b - a) * u + (c - a) * v).distance(p));
            }
        }
        best
    }

    #[test]
    fn the_closest_point_matches_a_dense_sampling_of_the_triangle() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut random = || {
            Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
        };
        for _ in 0..200 {
            let (a, b, c, p) = (random(), random(), random(), random() * 2.0);
            let q = closest_point_on_triangle(p, a, b, c);
            let reference = sampled_nearest(p, a, b, c);
            // Never farther than the sampling's best, and never much nearer (it is on the face).
            assert!(q.distance(p) <= reference + 1e-5, "{q} {p}");
            assert!(q.distance(p) >= reference - 0.02 * (b - a).length().max((c - a).length()));
        }
    }

    #[test]
    fn the_tree_finds_the_brute_force_nearest_face_and_respects_normals() {
        let sphere = crate::primitives::icosphere(3);
        let surface = Surface::of_mesh(&sphere);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let p = sphere.positions();
        for _ in 0..100 {
            let q = Vec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            if q.length() < 0.5 {
                continue; // near the centre, the nearest faces face every way
            }
            let brute = sphere
                .faces()
                .iter()
                .map(|f| {
                    closest_point_on_triangle(
                        q,
                        p[f[0] as usize],
                        p[f[1] as usize],
                        p[f[2] as usize],
                    )
                    .distance(q)
                })
                .fold(f32::INFINITY, f32::min);
            let hit = surface.closest(q, None).unwrap();
            assert!((hit.point.distance(q) - brute).abs() < 1e-5);
            // Asked for a face facing the other way: none of the few nearest faces does.
            let outward = hit.normal.unwrap();
            assert!(surface.closest(q, Some((-outward, 0.9))).is_none());
        }
        // A point set answers with its nearest point.
        let points = Surface::of_points(p);
        let q = p[7] * 1.3;
        assert_eq!(points.closest(q, None).unwrap().point, p[7]);
    }
}
