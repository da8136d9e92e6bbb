//! The triangle mesh: positions plus a shared [`Topology`].

use std::sync::Arc;

use glam::Vec3;

use crate::error::{GeomError, MeshProblem, Result};
use crate::topology::Topology;

/// A triangle mesh: `f32` vertex positions and a shared, immutable [`Topology`].
///
/// Meshes of one topology (a body in several poses, its smoothings) share one `Arc<Topology>`:
/// make them with [`Mesh::with_positions`].
///
/// ```
/// use glam::Vec3;
/// use iep_geom::Mesh;
/// let mesh = Mesh::new(
///     vec![Vec3::ZERO, Vec3::X, Vec3::Y],
///     vec![[0, 1, 2]],
/// ).unwrap();
/// assert_eq!(mesh.vertex_count(), 3);
/// let moved = mesh.with_positions(vec![Vec3::ZERO, Vec3::X * 2.0, Vec3::Y]).unwrap();
/// assert!(mesh.same_topology(&moved).is_ok());
/// ```
#[derive(Debug, Clone)]
pub struct Mesh {
    positions: Vec<Vec3>,
    topology: Arc<Topology>,
}

/// What [`Mesh::validate`] finds: problems that do not stop the mesh from being built, but that
/// a user should hear about.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Validation {
    /// Faces with a repeated corner or (numerically) collinear corners.
    pub degenerate_faces: Vec<usize>,
    /// Vertices that no face refers to.
    pub unreferenced_vertices: Vec<u32>,
    /// Edges shared by more than two faces.
    pub non_manifold_edges: Vec<[u32; 2]>,
    /// Number of edges with only one face (0 for a closed surface).
    pub boundary_edges: usize,
    /// Connected components of the edge graph, isolated vertices included.
    pub components: usize,
}

impl Validation {
    /// True for a closed, manifold, connected surface with no degenerate faces and no
    /// unreferenced vertices.
    pub fn is_clean_closed_manifold(&self) -> bool {
        self.degenerate_faces.is_empty()
            && self.unreferenced_vertices.is_empty()
            && self.non_manifold_edges.is_empty()
            && self.boundary_edges == 0
            && self.components == 1
    }
}

impl Mesh {
    /// Builds a mesh, checking that every coordinate is finite, that there are faces and that
    /// every face index is in range. Errors name the offending vertex or face.
    pub fn new(positions: Vec<Vec3>, faces: Vec<[u32; 3]>) -> Result<Self> {
        Self::from_parts(positions, faces, "mesh")
    }

    /// [`Mesh::new`], with errors saying that the mesh came from `origin` (a file name).
    pub(crate) fn from_parts(
        positions: Vec<Vec3>,
        faces: Vec<[u32; 3]>,
        origin: &str,
    ) -> Result<Self> {
        let invalid = |problem| GeomError::InvalidMesh {
            origin: origin.to_string(),
            problem,
        };
        check_finite(&positions).map_err(invalid)?;
        let topology = Topology::new(faces, positions.len()).map_err(invalid)?;
        Ok(Self {
            positions,
            topology: Arc::new(topology),
        })
    }

    /// A mesh of this one's topology with other positions (a re-posed or smoothed copy).
    pub fn with_positions(&self, positions: Vec<Vec3>) -> Result<Self> {
        if positions.len() != self.vertex_count() {
            return Err(GeomError::TopologyMismatch(format!(
                "{} positions given for a topology of {} vertices",
                positions.len(),
                self.vertex_count()
            )));
        }
        check_finite(&positions).map_err(|problem| GeomError::InvalidMesh {
            origin: "mesh".to_string(),
            problem,
        })?;
        Ok(Self {
            positions,
            topology: Arc::clone(&self.topology),
        })
    }

    /// Vertex positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Triangles (indices into [`Self::positions`]).
    pub fn faces(&self) -> &[[u32; 3]] {
        self.topology.faces()
    }

    /// The shared connectivity.
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.topology.faces().len()
    }

    /// Ok when `other` has this mesh's topology (the same `Arc`, or equal vertex count and
    /// faces); otherwise an error saying how they differ.
    pub fn same_topology(&self, other: &Mesh) -> Result<()> {
        if Arc::ptr_eq(&self.topology, &other.topology) {
            return Ok(());
        }
        if self.vertex_count() != other.vertex_count() {
            return Err(GeomError::TopologyMismatch(format!(
                "{} vertices against {}",
                self.vertex_count(),
                other.vertex_count()
            )));
        }
        if let Some(face) = (0..self.face_count().max(other.face_count()))
            .find(|&f| self.faces().get(f) != other.faces().get(f))
        {
            return Err(GeomError::TopologyMismatch(format!(
                "face {face} differs ({:?} against {:?})",
                self.faces().get(face),
                other.faces().get(face)
            )));
        }
        Ok(())
    }

    /// Length of every edge, in the order of [`Topology::edges`].
    pub fn edge_lengths(&self) -> Vec<f32> {
        link_lengths(&self.positions, self.topology.edges())
    }

    /// Area-weighted vertex normals: each vertex's sum of its faces' cross products (twice
    /// their areas along their normals), normalised; +Z where that sum vanishes.
    ///
    /// ```
    /// let grid = iep_geom::primitives::grid(2, 2, 1.0);
    /// assert!(grid.vertex_normals().iter().all(|n| (n.z - 1.0).abs() < 1e-6));
    /// ```
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let p = &self.positions;
        let mut normals = vec![Vec3::ZERO; p.len()];
        for f in self.faces() {
            let [a, b, c] = f.map(|i| p[i as usize]);
            let n = (b - a).cross(c - a);
            for &i in f {
                normals[i as usize] += n;
            }
        }
        normals.iter().map(|n| n.normalize_or(Vec3::Z)).collect()
    }

    /// The surface area: the sum of the faces' areas.
    ///
    /// ```
    /// // The unit square, in 2 × 2 cells.
    /// let square = iep_geom::primitives::grid(2, 2, 0.5);
    /// assert!((square.area() - 1.0).abs() < 1e-9);
    /// ```
    pub fn area(&self) -> f64 {
        let p = &self.positions;
        self.faces()
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| p[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// The axis-aligned bounding box `(min, max)`.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        bounding_box(&self.positions)
    }

    /// Finds degenerate faces, unreferenced vertices, non-manifold and boundary edges and the
    /// number of components. Nothing is dropped or changed.
    ///
    /// ```
    /// use glam::Vec3;
    /// use iep_geom::Mesh;
    /// // Vertex 3 is unreferenced; face 1 repeats a corner.
    /// let mesh = Mesh::new(
    ///     vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
    ///     vec![[0, 1, 2], [0, 0, 1]],
    /// ).unwrap();
    /// let report = mesh.validate();
    /// assert_eq!(report.degenerate_faces, vec![1]);
    /// assert_eq!(report.unreferenced_vertices, vec![3]);
    /// ```
    pub fn validate(&self) -> Validation {
        let p = &self.positions;
        let degenerate_faces = self
            .faces()
            .iter()
            .enumerate()
            .filter(|&(_, &[a, b, c])| {
                if a == b || b == c || c == a {
                    return true;
                }
                let (u, v) = (p[b as usize] - p[a as usize], p[c as usize] - p[a as usize]);
                // Collinear within f32 precision: |u × v| tiny against |u| |v|.
                u.cross(v).length() <= 4.0 * f32::EPSILON * u.length() * v.length()
            })
            .map(|(f, _)| f)
            .collect();

        let mut referenced = vec![false; self.vertex_count()];
        for corner in self.faces().iter().flatten() {
            referenced[*corner as usize] = true;
        }
        let unreferenced_vertices = (0..self.vertex_count() as u32)
            .filter(|&v| !referenced[v as usize])
            .collect();

        let mut faces_per_edge = vec![0u32; self.topology.edges().len()];
        for &[a, b, c] in self.faces() {
            for [u, v] in [[a, b], [b, c], [c, a]] {
                if u == v {
                    continue;
                }
                let edge = self.topology.edge_index(u, v);
                faces_per_edge[edge.expect("face edges are in the topology")] += 1;
            }
        }
        let non_manifold_edges = faces_per_edge
            .iter()
            .enumerate()
            .filter(|&(_, &n)| n > 2)
            .map(|(e, _)| self.topology.edges()[e])
            .collect();
        let boundary_edges = faces_per_edge.iter().filter(|&&n| n == 1).count();

        Validation {
            degenerate_faces,
            unreferenced_vertices,
            non_manifold_edges,
            boundary_edges,
            components: self.topology.component_count(),
        }
    }
}

/// The Euclidean length of each link `[a, b]` between `points`.
///
/// ```
/// use iep_geom::glam::Vec3;
/// let p = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 0.0)];
/// assert_eq!(iep_geom::mesh::link_lengths(&p, &[[0, 1], [1, 2]]), [1.0, 5f32.sqrt()]);
/// ```
pub fn link_lengths(points: &[Vec3], links: &[[u32; 2]]) -> Vec<f32> {
    links
        .iter()
        .map(|&[a, b]| points[a as usize].distance(points[b as usize]))
        .collect()
}

/// The axis-aligned bounding box `(min, max)` of a point set (`(+inf, -inf)` when empty).
pub fn bounding_box(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// The centre of the axis-aligned bounding box of a point set.
///
/// ```
/// use glam::Vec3;
/// let c = iep_geom::bounding_box_center(&[Vec3::ZERO, Vec3::new(2.0, 4.0, -6.0)]);
/// assert_eq!(c, Vec3::new(1.0, 2.0, -3.0));
/// ```
pub fn bounding_box_center(points: &[Vec3]) -> Vec3 {
    let (lo, hi) = bounding_box(points);
    (lo + hi) * 0.5
}

pub(crate) fn check_finite(positions: &[Vec3]) -> std::result::Result<(), MeshProblem> {
    match positions.iter().position(|p| !p.is_finite()) {
        Some(vertex) => Err(MeshProblem::NonFiniteCoordinate {
            vertex,
            position: positions[vertex].to_array(),
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;

    #[test]
    fn the_area_of_a_fine_unit_sphere_is_near_4_pi_and_scales_with_the_square() {
        // An inscribed polyhedron's area is below the sphere's 4π and comes closer as it
        // gets finer; scaled by 3, the area grows 9 times.
        let coarse = primitives::icosphere(2).area();
        let fine = primitives::icosphere(4).area();
        let sphere = 4.0 * std::f64::consts::PI;
        assert!(
            coarse < fine && fine < sphere && fine > 0.995 * sphere,
            "{coarse} {fine}"
        );
        let mesh = primitives::icosphere(2);
        let big = mesh
            .with_positions(mesh.positions().iter().map(|p| *p * 3.0).collect())
            .unwrap();
        assert!((big.area() / coarse - 9.0).abs() < 1e-5);
    }

    #[test]
    fn vertex_normals_are_the_sphere_radii_and_weigh_faces_by_area() {
        // On a sphere the normal is the unit radius, to the mesh's resolution.
        let sphere = primitives::icosphere(3);
        for (p, n) in sphere.positions().iter().zip(sphere.vertex_normals()) {
            assert!(n.angle_between(p.normalize()) < 0.02, "{p} {n}");
        }
        // Two faces meet at vertex 0 at a right angle: a large one in z = 0 and a small one
        // in x = 0; the normal leans towards the large face's normal by the ratio of areas.
        let mesh = Mesh::new(
            vec![
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2], [0, 3, 4]],
        )
        .unwrap();
        let n = mesh.vertex_normals()[0];
        // Areas 2 and 1/2: cross products (0, 0, 4) and (−1, 0, 0), twice each area.
        assert!(
            n.distance(Vec3::new(-1.0, 0.0, 4.0).normalize()) < 1e-6,
            "{n}"
        );
    }

    #[test]
    fn nan_coordinate_is_named() {
        let err = Mesh::new(
            vec![Vec3::ZERO, Vec3::new(1.0, f32::NAN, 0.0), Vec3::Y],
            vec![[0, 1, 2]],
        )
        .unwrap_err();
        assert!(matches!(
            err,
            GeomError::InvalidMesh {
                problem: MeshProblem::NonFiniteCoordinate { vertex: 1, .. },
                ..
            }
        ));
        assert!(err.to_string().contains("vertex 1"), "{err}");
    }

    #[test]
    fn with_positions_rejects_wrong_count_and_infinity() {
        let mesh = primitives::grid(2, 2, 1.0);
        assert!(matches!(
            mesh.with_positions(vec![Vec3::ZERO; 3]),
            Err(GeomError::TopologyMismatch(_))
        ));
        let mut p = mesh.positions().to_vec();
        p[4].z = f32::INFINITY;
        assert!(mesh.with_positions(p).is_err());
    }

    #[test]
    fn icosphere_is_a_clean_closed_manifold() {
        let report = primitives::icosphere(2).validate();
        assert!(report.is_clean_closed_manifold(), "{report:?}");
    }

    #[test]
    fn grid_has_a_boundary_and_collinear_face_is_degenerate() {
        let grid = primitives::grid(3, 3, 1.0);
        let report = grid.validate();
        assert_eq!(report.boundary_edges, 4 * 3);
        assert!(report.degenerate_faces.is_empty());

        let flat = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0], vec![[0, 1, 2]]).unwrap();
        assert_eq!(flat.validate().degenerate_faces, vec![0]);
    }

    #[test]
    fn non_manifold_edge_is_reported() {
        // Three triangles on the edge 0–1.
        let mesh = Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, -Vec3::Y],
            vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
        )
        .unwrap();
        assert_eq!(mesh.validate().non_manifold_edges, vec![[0, 1]]);
    }

    #[test]
    fn same_topology_names_the_first_differing_face() {
        let a = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap();
        let b = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 2, 1]]).unwrap();
        let err = a.same_topology(&b).unwrap_err().to_string();
        assert!(err.contains("face 0"), "{err}");
    }

    #[test]
    fn edge_lengths_follow_edge_order() {
        let mesh = Mesh::new(
            vec![Vec3::ZERO, Vec3::X * 3.0, Vec3::Y * 4.0],
            vec![[0, 1, 2]],
        )
        .unwrap();
        // Edges [0,1], [0,2], [1,2].
        assert_eq!(mesh.edge_lengths(), vec![3.0, 4.0, 5.0]);
    }
}
