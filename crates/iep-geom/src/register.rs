//! Test-time registration: a model's result fitted onto the pose source's own surface while
//! keeping the shape source's body.
//!
//! As-rigid-as-possible with the shape source as the rest shape and every vertex pulled
//! softly towards a target on the pose source's surface, alternated with finding the targets
//! (non-rigid ICP under an ARAP regulariser):
//! 1. the result is moved so that its bounding-box centre is the pose source's (bounding boxes
//!    are those of the coordinates given: the pipeline fits in the canonical body frame, so
//!    that the fit turns with its inputs), and the pose source's surface is matched scaled
//!    about that centre to the shape source's area ([`RegisterOptions::match_area`]: ARAP keeps
//!    b's size, so a taller or broader pose source would otherwise pull b's surface out of its
//!    body; a point set has no area and is matched at its own size);
//! 2. each round, every vertex's target is the nearest point of the pose source's surface on a
//!    face that faces the same way (within [`RegisterOptions::min_normal_cos`]); a vertex with
//!    none among the nearest faces, or whose match is far beyond the others (over
//!    [`RegisterOptions::outlier`] times their median distance), is held where it is; with
//!    [`RegisterOptions::reverse`], each pose-source vertex also pulls the result vertex
//!    nearest it, and a vertex pulled so takes the mean of its two targets (the reverse
//!    matches reach thin parts, hands and feet, that nearest points alone miss);
//! 3. a few local–global ARAP iterations towards the targets, from the current positions;
//! 4. the result is moved back by the offset of step 1.
//!
//! The ARAP system (the shape source's cotangent stiffness plus the soft weight on every
//! vertex) is factored once per weight in [`Registration::new`], for every pose put on that
//! shape source. Several weights are a schedule, each used for an equal share of the rounds
//! (firm first, so that the body moves onto the surface, looser last, so that it settles back
//! into its own edges); the default is one weight, chosen for a result that starts near its
//! pose (the model's, its code fitted).
//!
//! ```
//! use glam::Vec3;
//! use iep_geom::register::{RegisterOptions, Registration};
//! use iep_geom::surface::Surface;
//! // A flat strip (x from 0 to 2) fitted onto the same strip folded up by 45° at x = 1.
//! let strip = iep_geom::primitives::grid(8, 1, 0.25);
//! let (c, s) = (std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2);
//! let fold = |p: Vec3| if p.x <= 1.0 { p } else { Vec3::new(1.0 + (p.x - 1.0) * c, p.y, (p.x - 1.0) * s) };
//! let folded = strip.with_positions(strip.positions().iter().map(|&p| fold(p)).collect()).unwrap();
//! // A firmer pull than the default (made for a model's result, already near its pose).
//! let options = RegisterOptions { weights: vec![0.1], ..RegisterOptions::default() };
//! let fit = Registration::new(&strip, options).unwrap();
//! let fitted = fit.fit(strip.positions(), &Surface::of_mesh(&folded)).unwrap();
//! // Its far end rises as the fold does, and the strip keeps its length.
//! let end = strip.positions().iter().position(|p| p.x > 1.99 && p.y < 0.01).unwrap();
//! let start = strip.positions().iter().position(|p| p.x < 0.01 && p.y < 0.01).unwrap();
//! let rise = fitted[end].z - fitted[start].z;
//! assert!((rise - s).abs() < 0.1, "{rise}");
//! ```

use glam::Vec3;
use rayon::prelude::*;
use rstar::RTree;
use rstar::primitives::GeomWithData;

use crate::arap::{Arap, Constraints};
use crate::error::{GeomError, Result};
use crate::mesh::{Mesh, bounding_box_center};
use crate::surface::Surface;

/// How the registration runs (see the module's documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct RegisterOptions {
    /// Rounds of matching and fitting.
    pub rounds: usize,
    /// Local–global ARAP iterations a round.
    pub iterations: usize,
    /// The soft weights, relative to the stiffness's mean diagonal ([`Constraints`]), each
    /// used for an equal share of the rounds, in order.
    pub weights: Vec<f64>,
    /// A match must lie on a face whose normal is within `acos` of this of the vertex's.
    pub min_normal_cos: f32,
    /// A match farther than this many times the round's median match distance is dropped.
    pub outlier: f32,
    /// Whether the pose source's vertices also pull their nearest result vertices.
    pub reverse: bool,
    /// Whether a pose source with faces is matched at the shape source's surface area.
    pub match_area: bool,
}

impl Default for RegisterOptions {
    /// 8 rounds of 3 iterations at weight 3e-3, normals within 72°, outliers past 5× the
    /// median, with reverse matches, at the shape source's area (docs/EVALUATION.md has the
    /// measurements behind them).
    fn default() -> Self {
        RegisterOptions {
            rounds: 8,
            iterations: 3,
            weights: vec![3e-3],
            min_normal_cos: 0.3,
            outlier: 5.0,
            reverse: true,
            match_area: true,
        }
    }
}

/// The registration onto one shape source: its ARAP systems, factored once, for any number of
/// results and pose sources.
pub struct Registration {
    stages: Vec<Arap>,
    options: RegisterOptions,
    /// The shape source's surface area.
    area: f64,
}

impl Registration {
    /// Factors `shape`'s systems for these options. Errors: no rounds, iterations or weights,
    /// a weight that is not positive, or a shape source ARAP cannot take.
    pub fn new(shape: &Mesh, options: RegisterOptions) -> Result<Registration> {
        if options.rounds == 0 || options.iterations == 0 || options.weights.is_empty() {
            return Err(GeomError::InvalidArgument(format!(
                "a registration needs rounds, iterations and weights (got {} rounds, {} \
                 iterations, {} weights)",
                options.rounds,
                options.iterations,
                options.weights.len()
            )));
        }
        let n = shape.vertex_count();
        let stages = options
            .weights
            .iter()
            .map(|&w| Arap::with_linked_parts(shape, &Constraints::soft_everywhere(n, w)))
            .collect::<Result<Vec<Arap>>>()?;
        Ok(Registration {
            stages,
            options,
            area: shape.area(),
        })
    }

    /// The options.
    pub fn options(&self) -> &RegisterOptions {
        &self.options
    }

    /// `start` (positions with the shape source's faces, a model's result) fitted onto
    /// `onto`, in `start`'s place (see the module's documentation).
    pub fn fit(&self, start: &[Vec3], onto: &Surface) -> Result<Vec<Vec3>> {
        let shape = self.stages[0].rest();
        if start.len() != shape.vertex_count() {
            return Err(GeomError::TopologyMismatch(format!(
                "the result to register has {} vertices, the shape source {}",
                start.len(),
                shape.vertex_count()
            )));
        }
        if onto.vertices().is_empty() {
            return Err(GeomError::InvalidArgument(
                "the surface to register onto is empty".into(),
            ));
        }
        let centre = bounding_box_center(onto.vertices());
        let offset = centre - bounding_box_center(start);
        let scale = if self.options.match_area {
            onto.scale_to(self.area)
        } else {
            1.0
        };
        let onto = Scaled {
            surface: onto,
            centre,
            scale: scale as f32,
        };
        let mut x: Vec<Vec3> = start.iter().map(|p| *p + offset).collect();
        let rounds = self.options.rounds;
        for round in 0..rounds {
            let stage = &self.stages[round * self.stages.len() / rounds];
            let normals = shape.with_positions(x.clone())?.vertex_normals();
            let targets = self.targets(&x, &normals, &onto);
            x = stage.deform(&x, &targets, self.options.iterations)?;
        }
        Ok(x.into_iter().map(|p| p - offset).collect())
    }

    /// One round's targets for positions `x` with vertex normals `normals`.
    fn targets(&self, x: &[Vec3], normals: &[Vec3], onto: &Scaled) -> Vec<Vec3> {
        let min_cos = self.options.min_normal_cos;
        let forward: Vec<Option<Vec3>> = x
            .par_iter()
            .zip(normals)
            .map(|(&p, &n)| onto.closest(p, n, min_cos))
            .collect();
        let mut distances: Vec<f32> = forward
            .iter()
            .zip(x)
            .filter_map(|(t, p)| t.map(|t| t.distance(*p)))
            .collect();
        let limit = if distances.is_empty() {
            0.0
        } else {
            let middle = distances.len() / 2;
            *distances.select_nth_unstable_by(middle, f32::total_cmp).1 * self.options.outlier
        };
        let mut targets: Vec<Vec3> = forward
            .iter()
            .zip(x)
            .map(|(t, &p)| match t {
                Some(t) if t.distance(p) <= limit => *t,
                _ => p,
            })
            .collect();
        if self.options.reverse {
            let tree = RTree::bulk_load(
                x.iter()
                    .enumerate()
                    .map(|(i, p)| GeomWithData::new(p.to_array(), i as u32))
                    .collect(),
            );
            let mut pulls = vec![(Vec3::ZERO, 0u32); x.len()];
            for (j, &q) in onto.surface.vertices().iter().enumerate() {
                let q = onto.place(q);
                let Some(nearest) = tree.nearest_neighbor(q.to_array()) else {
                    continue;
                };
                let i = nearest.data as usize;
                let agrees = onto
                    .surface
                    .vertex_normals()
                    .is_none_or(|m| m[j].dot(normals[i]) >= min_cos);
                if agrees && q.distance(x[i]) <= limit.max(f32::MIN_POSITIVE) {
                    pulls[i].0 += q;
                    pulls[i].1 += 1;
                }
            }
            for (t, (sum, count)) in targets.iter_mut().zip(pulls) {
                if count > 0 {
                    *t = (*t + sum / count as f32) / 2.0;
                }
            }
        }
        targets
    }
}

/// The pose source's surface as it is matched: scaled by `scale` about `centre` (a uniform
/// scaling keeps normals, so a match on the scaled surface is the scaled match of the query
/// brought to the surface's own size).
struct Scaled<'a> {
    surface: &'a Surface,
    centre: Vec3,
    scale: f32,
}

impl Scaled<'_> {
    /// A point of the surface where it is matched.
    fn place(&self, q: Vec3) -> Vec3 {
        self.centre + (q - self.centre) * self.scale
    }

    /// The nearest point to `p` on a face that faces within `acos(min_cos)` of `n`.
    fn closest(&self, p: Vec3, n: Vec3, min_cos: f32) -> Option<Vec3> {
        let query = self.centre + (p - self.centre) / self.scale;
        let hit = self.surface.closest(query, Some((n, min_cos)))?;
        Some(self.place(hit.point))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ShapeTransfer, TransferOptions, edge_length_error};

    fn asset(name: &str) -> Mesh {
        crate::load_mesh(format!(
            "{}/../../assets/{name}",
            env!("CARGO_MANIFEST_DIR")
        ))
        .expect("a bundled body")
    }

    fn mean_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
        let (ca, cb) = (bounding_box_center(a), bounding_box_center(b));
        a.iter()
            .zip(b)
            .map(|(p, q)| (*p - ca).distance(*q - cb))
            .sum::<f32>()
            / a.len() as f32
    }

    /// The bundled b, b half-way to a's pose (the rotations of the geometric transfer blended)
    /// and b in a's pose (the geometric answer).
    fn half_way() -> (Mesh, Mesh, Mesh) {
        let (a, b) = (asset("a.obj"), asset("b.obj"));
        let transfer = ShapeTransfer::new(&b, TransferOptions::default()).unwrap();
        let rotations = transfer.rotations(&a).unwrap();
        let answer = transfer.solve_blend(&a, &rotations, 1.0).unwrap();
        let half = transfer.solve_blend(&a, &rotations, 0.5).unwrap();
        (b, half, answer)
    }

    #[test]
    fn a_half_way_pose_is_carried_onto_the_pose_source_keeping_the_body() {
        // The pose source is b's own body in a's pose (the geometric answer), so the fit has
        // one right answer: b half-way to that pose (the rotations blended), moved away,
        // fitted onto its surface, comes closer, with b's edges. (Closer, not there: ARAP with
        // soft pulls this weak also relaxes towards b's own pose; the figures on a model's
        // results are in docs/EVALUATION.md.)
        let (b, half, answer) = half_way();
        let start: Vec<Vec3> = half.positions().iter().map(|p| *p + Vec3::X).collect();
        let fit = Registration::new(&b, RegisterOptions::default()).unwrap();
        let fitted = fit.fit(&start, &Surface::of_mesh(&answer)).unwrap();
        let before = mean_distance(&start, answer.positions());
        let after = mean_distance(&fitted, answer.positions());
        assert!(after < 0.95 * before, "{before} → {after}");
        // In start's place (a metre from the answer's): the offset to the surface is taken back.
        let moved = bounding_box_center(&fitted).distance(bounding_box_center(&start));
        assert!(moved < 0.05, "{moved}");
        let edges = edge_length_error(&b.with_positions(fitted).unwrap(), &b).unwrap();
        assert!(edges < 0.05, "{edges}");
        // Onto its vertices alone (a point set, no normals) it comes closer too.
        let points = fit
            .fit(&start, &Surface::of_points(answer.positions()))
            .unwrap();
        assert!(mean_distance(&points, answer.positions()) < 0.95 * before);
    }

    #[test]
    fn a_pose_source_of_another_size_is_matched_at_the_shape_sources_area() {
        // The pose source is b in a's pose (the geometric answer) made a quarter larger about
        // its centre: b cannot grow under ARAP, so matched at its own size the fit pulls b's
        // surface outwards; matched at b's area, it lands on the answer's shape.
        let (b, half, answer) = half_way();
        let centre = bounding_box_center(answer.positions());
        let larger = answer
            .with_positions(
                answer
                    .positions()
                    .iter()
                    .map(|p| centre + (*p - centre) * 1.25)
                    .collect(),
            )
            .unwrap();
        let onto = Surface::of_mesh(&larger);
        let fitted = |match_area| {
            let options = RegisterOptions {
                match_area,
                ..RegisterOptions::default()
            };
            let fitted = Registration::new(&b, options)
                .unwrap()
                .fit(half.positions(), &onto)
                .unwrap();
            let edges = edge_length_error(&b.with_positions(fitted.clone()).unwrap(), &b).unwrap();
            (mean_distance(&fitted, answer.positions()), edges)
        };
        let (matched, matched_edges) = fitted(true);
        let (own_size, own_size_edges) = fitted(false);
        let before = mean_distance(half.positions(), answer.positions());
        assert!(matched < 0.95 * before, "{before} → {matched}");
        assert!(matched < 0.8 * own_size, "{matched} against {own_size}");
        assert!(
            matched_edges < own_size_edges,
            "{matched_edges} {own_size_edges}"
        );
    }

    #[test]
    fn bad_options_and_inputs_are_errors() {
        let sphere = crate::primitives::icosphere(1);
        for options in [
            RegisterOptions {
                rounds: 0,
                ..RegisterOptions::default()
            },
            RegisterOptions {
                weights: vec![],
                ..RegisterOptions::default()
            },
            RegisterOptions {
                weights: vec![-1.0],
                ..RegisterOptions::default()
            },
        ] {
            assert!(Registration::new(&sphere, options).is_err());
        }
        let fit = Registration::new(&sphere, RegisterOptions::default()).unwrap();
        let onto = Surface::of_mesh(&sphere);
        let err = fit.fit(&sphere.positions()[1..], &onto).unwrap_err();
        assert!(err.to_string().contains("vertices"), "{err}");
        assert!(
            fit.fit(sphere.positions(), &Surface::of_points(&[]))
                .is_err()
        );
    }
}
