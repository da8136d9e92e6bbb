//! What frame detection reads off a body's surface: its extremities (head, hands, feet) by
//! geodesic farthest-point sampling, its length axis, and the way it faces (see the parent
//! module's documentation).

use glam::{DVec3, Vec3};

use crate::error::Result;
use crate::geodesic::{Connectivity, GeodesicGraph};
use crate::laplacian::mass_matrix;
use crate::mesh::Mesh;

/// What detection reads off a body's surface.
pub(super) struct Body<'m> {
    positions: &'m [Vec3],
    /// Each vertex's share of the surface area (zero off the largest component).
    area: Vec<f64>,
    /// The head and the two feet.
    head: usize,
    feet: [usize; 2],
    /// Geodesic distance from each foot to every vertex.
    from_feet: [Vec<f32>; 2],
    /// Geodesic distance from each vertex to the nearest of the five extremities.
    to_extremities: Vec<f32>,
    /// The mean geodesic distance from the head to the feet.
    length: f64,
}

/// How many extremities a body has: the head, two hands, two feet.
const EXTREMITIES: usize = 5;
/// The torso: vertices at least this fraction of the body's length from every extremity.
const TORSO: f32 = 0.45;
/// A foot: vertices within this fraction of the body's length of its tip.
const FOOT: f32 = 0.1;

impl<'m> Body<'m> {
    pub(super) fn read(mesh: &'m Mesh) -> Result<Body<'m>> {
        let labels = mesh.topology().component_labels();
        let mut sizes = vec![0usize; labels.iter().max().map_or(0, |&m| m as usize + 1)];
        labels.iter().for_each(|&l| sizes[l as usize] += 1);
        let largest = (0..sizes.len()).max_by_key(|&l| sizes[l]).unwrap_or(0) as u32;
        let mass = mass_matrix(mesh);
        let area: Vec<f64> = (0..mesh.vertex_count())
            .map(|v| {
                if labels[v] == largest {
                    *mass.get(v, v).unwrap_or(&0.0)
                } else {
                    0.0
                }
            })
            .collect();
        let start = labels.iter().position(|&l| l == largest).unwrap_or(0) as u32;

        // Farthest-point sampling along the surface: from any vertex the farthest is an
        // extremity; each next one is the farthest from those found.
        let graph = GeodesicGraph::new(mesh, Connectivity::Edges);
        // Unreachable vertices (off the largest component) are never the farthest.
        let farthest = |d: &[f32]| {
            d.iter()
                .map(|&x| if x.is_finite() { x } else { -1.0 })
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |(v, _)| v)
        };
        let mut extremities = vec![farthest(&graph.single_source(start)?)];
        let mut distances = vec![graph.single_source(extremities[0] as u32)?];
        let mut nearest = distances[0].clone();
        while extremities.len() < EXTREMITIES {
            let next = farthest(&nearest);
            let d = graph.single_source(next as u32)?;
            nearest.iter_mut().zip(&d).for_each(|(n, &x)| *n = n.min(x));
            extremities.push(next);
            distances.push(d);
        }
        // The head is nearest the others along the surface, the feet farthest.
        let spread = |i: usize| -> f64 {
            extremities
                .iter()
                .map(|&e| f64::from(distances[i][e]))
                .sum()
        };
        let mut order: Vec<usize> = (0..EXTREMITIES).collect();
        order.sort_by(|&a, &b| spread(a).total_cmp(&spread(b)));
        let head = extremities[order[0]];
        let feet = [order[3], order[4]];
        let length = feet
            .iter()
            .map(|&f| f64::from(distances[order[0]][extremities[f]]))
            .sum::<f64>()
            / 2.0;
        let [a, b] = feet;
        Ok(Body {
            positions: mesh.positions(),
            area,
            head,
            feet: [extremities[a], extremities[b]],
            from_feet: [distances[a].clone(), distances[b].clone()],
            to_extremities: nearest,
            length,
        })
    }

    fn position(&self, v: usize) -> DVec3 {
        self.positions[v].as_dvec3()
    }

    /// The direction of largest area-weighted variance of the vertices where `keep` holds,
    /// perpendicular to `normal` if given, or of least variance if `least`; and how clearly
    /// it is that: one less the ratio of its variance to the next one's (0 where the two are
    /// equal, a round cross-section whose direction means nothing; 1 for a flat one).
    fn principal(
        &self,
        keep: impl Fn(usize) -> bool,
        normal: Option<DVec3>,
        least: bool,
    ) -> (DVec3, f64) {
        let project = |p: DVec3| normal.map_or(p, |n| p - n * n.dot(p));
        let (mut total, mut centre) = (0.0, DVec3::ZERO);
        for v in (0..self.positions.len()).filter(|&v| keep(v)) {
            total += self.area[v];
            centre += self.area[v] * project(self.position(v));
        }
        let centre = centre / total.max(f64::MIN_POSITIVE);
        let mut covariance = nalgebra::Matrix3::<f64>::zeros();
        for v in (0..self.positions.len()).filter(|&v| keep(v)) {
            let d = project(self.position(v)) - centre;
            let d = nalgebra::Vector3::new(d.x, d.y, d.z);
            covariance += self.area[v] * d * d.transpose();
        }
        let eigen = covariance.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        // With a normal, its own direction has zero variance: the least is the second.
        let (pick, next) = match (least, normal) {
            (false, _) => (order[0], order[1]),
            (true, None) => (order[2], order[1]),
            (true, Some(_)) => (order[1], order[0]),
        };
        let (a, b) = (eigen.eigenvalues[pick], eigen.eigenvalues[next]);
        let clarity = if least {
            1.0 - a / b.max(f64::MIN_POSITIVE)
        } else {
            1.0 - b / a.max(f64::MIN_POSITIVE)
        };
        let e = eigen.eigenvectors.column(pick);
        (DVec3::new(e[0], e[1], e[2]), clarity.clamp(0.0, 1.0))
    }

    /// The body's length axis (perpendicular to `front` if given), pointing from the feet to
    /// the head.
    pub(super) fn length_axis(&self, front: Option<DVec3>) -> DVec3 {
        let (axis, _) = self.principal(|_| true, front, false);
        let feet = (self.position(self.feet[0]) + self.position(self.feet[1])) / 2.0;
        let head = self.position(self.head) - feet;
        if axis.dot(head) < 0.0 { -axis } else { axis }
    }

    /// The way the body faces, perpendicular to `up` (not normalised): the mean of the torso's
    /// direction of least horizontal variance, signed by the toes and weighted by how clearly
    /// the torso is wider than deep, and the toes' mean direction, each toe weighted by how
    /// level it is.
    pub(super) fn facing(&self, up: DVec3) -> DVec3 {
        let torso_limit = TORSO * self.length as f32;
        let torso = |v: usize| self.area[v] > 0.0 && self.to_extremities[v] >= torso_limit;
        let has_torso = (0..self.positions.len()).any(torso);
        let (depth, clarity) = if has_torso {
            self.principal(torso, Some(up), true)
        } else {
            self.principal(|v| self.area[v] > 0.0, Some(up), true)
        };
        let foot_limit = FOOT * self.length as f32;
        let toes: DVec3 = (0..2)
            .map(|f| {
                let foot = |v: usize| self.from_feet[f][v] <= foot_limit;
                let (mut total, mut centre) = (0.0, DVec3::ZERO);
                for v in (0..self.positions.len()).filter(|&v| foot(v)) {
                    total += self.area[v];
                    centre += self.area[v] * self.position(v);
                }
                let toe = (self.position(self.feet[f]) - centre / total.max(f64::MIN_POSITIVE))
                    .normalize_or_zero();
                // Horizontal, and as long as the toe is level: a foot pointing down (the back
                // foot of a stride) says little of the way the body faces.
                toe - up * up.dot(toe)
            })
            .sum();
        let signed = if depth.dot(toes) < 0.0 { -depth } else { depth };
        // The torso alone is thrown by one-sided poses and by round waists, the toes alone by
        // turned feet; their mean read the synthetic bodies' named poses all right
        // (docs/EVALUATION.md).
        signed * clarity + toes / 2.0
    }
}
