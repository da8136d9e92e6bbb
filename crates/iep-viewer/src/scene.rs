//! What the viewer shows, apart from any GPU: the pose source (a), the shape source (b), the
//! result (b in a's pose), the latent-code controls and the per-vertex colour maps.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use iep_geom::{Connectivity, GeodesicGraph, Mesh, Sequence};
use iep_geom::{GeomError, Method, Route};

use crate::camera::OrbitCamera;
use crate::colormap::{self, Legend};
use crate::role::Role;

/// A per-vertex colour map.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum ColourMap {
    /// One colour, shading only.
    #[default]
    Plain,
    /// ‖result − shape source‖ per vertex.
    Displacement,
    /// The distortion ranking, top-N seeds marked (on the result: the two-mesh form against
    /// the shape source, as training re-ranks).
    Ranking,
    /// The regional geodesic patches (k nearest vertices of each top-N seed).
    Patches,
    /// Per-vertex geodesic distortion of the result against the shape source.
    GeodesicDistortion,
}

impl ColourMap {
    /// Every map, in menu order.
    pub const ALL: [ColourMap; 5] = [
        ColourMap::Plain,
        ColourMap::Displacement,
        ColourMap::Ranking,
        ColourMap::Patches,
        ColourMap::GeodesicDistortion,
    ];

    /// The menu name.
    pub fn name(self) -> &'static str {
        match self {
            ColourMap::Plain => "plain",
            ColourMap::Displacement => "displacement from b",
            ColourMap::Ranking => "distortion ranking",
            ColourMap::Patches => "geodesic patches",
            ColourMap::GeodesicDistortion => "geodesic distortion",
        }
    }
}

/// Seeds and patch size of the ranking and patch maps (the paper's N = 4, k = 300).
pub const SEEDS: usize = iep_geom::DEFAULT_SEEDS;
/// Vertices per geodesic patch.
pub const PATCH_SIZE: usize = 300;
/// Sampled sources of the per-vertex geodesic distortion.
pub const DISTORTION_SAMPLES: usize = 48;

/// A colour map's result for one view.
#[derive(Debug, Clone, PartialEq)]
pub struct Colouring {
    /// One sRGB colour per vertex.
    pub colours: Vec<[f32; 3]>,
    /// What the colours mean (none for plain).
    pub legend: Option<Legend>,
    /// The value behind each vertex's colour, where the map has one (named by the legend's
    /// title): what picking a vertex shows.
    pub values: Option<Vec<f32>>,
    /// Why the map could not be shown here, if it could not.
    pub note: Option<String>,
}

impl Colouring {
    fn plain(n: usize, note: Option<String>) -> Self {
        Colouring {
            colours: vec![colormap::PLAIN; n],
            legend: None,
            values: None,
            note,
        }
    }
}

/// A mesh and the file it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The mesh.
    pub mesh: Arc<Mesh>,
    /// Its file (or a description).
    pub path: PathBuf,
}

impl Loaded {
    /// Reads a mesh (OBJ or PLY); the error names the file and what is wrong.
    pub fn read(path: &Path) -> Result<Loaded, GeomError> {
        // `Mesh` guarantees faces and finite positions, so whatever loads can be shown.
        let mesh = iep_geom::load_mesh(path)?;
        Ok(Loaded {
            mesh: Arc::new(mesh),
            path: path.to_path_buf(),
        })
    }

    /// Frame `frame` of a motion, named after the motion and the frame.
    ///
    /// ```
    /// let sphere = iep_geom::primitives::icosphere(1);
    /// let motion =
    ///     iep_geom::Sequence::new("kick".into(), vec![sphere.clone(), sphere], vec!["0".into(), "1".into()])
    ///         .unwrap();
    /// let second = iep_viewer::scene::Loaded::frame(&motion, 1);
    /// assert_eq!(second.path.to_str(), Some("kick [1]"));
    /// ```
    pub fn frame(sequence: &Sequence, frame: usize) -> Loaded {
        Loaded {
            mesh: Arc::new(sequence.frames()[frame].clone()),
            path: PathBuf::from(format!(
                "{} [{}]",
                sequence.source(),
                sequence.names()[frame]
            )),
        }
    }
}

/// The meshes of the three views.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The pose source a.
    pub pose: Loaded,
    /// The shape source b.
    pub shape: Loaded,
    /// b in a's pose, once a model gave it.
    pub result: Option<Arc<Mesh>>,
}

impl Scene {
    /// The mesh of a view, if it has one yet.
    pub fn mesh(&self, role: Role) -> Option<&Arc<Mesh>> {
        match role {
            Role::Pose => Some(&self.pose.mesh),
            Role::Shape => Some(&self.shape.mesh),
            Role::Result => self.result.as_ref(),
        }
    }

    /// A view's mesh as it is drawn: b and the result as they are; a as it is where it shares
    /// b's frame and units, else turned from its own frame into b's (each given by `axes` or
    /// detected, as the model reads them; not turned where either cannot be read), brought to
    /// b's units (the power of ten the model's pipeline would take, [`iep_geom::unit_factor`])
    /// and moved so that its bounding-box centre is b's. So a pose source in another frame or
    /// unit stands beside b at b's size, the way the model reads it.
    ///
    /// ```
    /// use std::sync::Arc;
    /// use iep_geom::frame::{Axes, Axis};
    /// use iep_viewer::role::Role;
    /// use iep_viewer::scene::{Loaded, Scene};
    /// let b = Arc::new(iep_geom::primitives::icosphere(2));
    /// // a: the same sphere in centimetres, 5 m away (a sphere has no frame of its own: given).
    /// let far = b.positions().iter().map(|&p| p * 100.0 + glam::Vec3::new(500.0, 0.0, 0.0));
    /// let a = Arc::new(b.with_positions(far.collect()).unwrap());
    /// let loaded = |mesh: &Arc<iep_geom::Mesh>| Loaded { mesh: mesh.clone(), path: "sphere".into() };
    /// let scene = Scene { pose: loaded(&a), shape: loaded(&b), result: None };
    /// let axes = Axes { up: Some(Axis::PosZ), front: Some(Axis::NegY) };
    /// let drawn = scene.drawn(Role::Pose, axes).unwrap();
    /// let off = drawn.positions().iter().zip(b.positions()).map(|(p, q)| p.distance(*q));
    /// assert!(off.fold(0.0f32, f32::max) < 1e-4);
    /// assert!(Arc::ptr_eq(&scene.drawn(Role::Shape, axes).unwrap(), &b));
    /// // In b's frame and units, a is drawn where it is.
    /// let near = Scene { pose: loaded(&b), ..scene };
    /// assert!(Arc::ptr_eq(&near.drawn(Role::Pose, axes).unwrap(), &b));
    /// ```
    pub fn drawn(&self, role: Role, axes: iep_geom::Axes) -> Option<Arc<Mesh>> {
        let mesh = self.mesh(role)?;
        if role != Role::Pose {
            return Some(mesh.clone());
        }
        let (a, b) = (mesh, &self.shape.mesh);
        let turned = match (axes.frame_of(a), axes.frame_of(b)) {
            (Ok(own), Ok(theirs)) if own != theirs => {
                theirs.from_canonical(&own.to_canonical(a.positions()))
            }
            _ => a.positions().to_vec(),
        };
        let (lo, hi) = iep_geom::bounding_box(b.positions());
        let half_extent = f64::from(0.5 * (hi - lo).max_element());
        let factor = iep_geom::unit_factor(&turned, half_extent) as f32;
        if factor == 1.0 && turned == a.positions() {
            return Some(mesh.clone());
        }
        let (alo, ahi) = iep_geom::bounding_box(&turned);
        let (from, to) = ((alo + ahi) / 2.0, (lo + hi) / 2.0);
        let placed = turned.iter().map(|&p| (p - from) * factor + to).collect();
        Some(Arc::new(
            a.with_positions(placed).expect("the same vertex count"),
        ))
    }

    /// The bounding box of every mesh as drawn ([`Scene::drawn`], frames read by `axes`).
    pub fn bounds(&self, axes: iep_geom::Axes) -> (glam::Vec3, glam::Vec3) {
        self.bounds_in(glam::Mat3::IDENTITY, axes)
    }

    /// The camera that frames every mesh as drawn, standing in the shape source's frame (given
    /// by `axes`, detected where not; the world's own axes where it cannot be read).
    pub fn camera(&self, axes: iep_geom::Axes, aspect: f32) -> OrbitCamera {
        let turn = axes
            .frame_of(&self.shape.mesh)
            .map_or(glam::Mat3::IDENTITY, |f| f.rotation().as_mat3());
        let (min, max) = self.bounds_in(turn, axes);
        OrbitCamera::fit_turned(turn, min, max, aspect)
    }

    /// The bounding box of every mesh as drawn, turned by `turn` (the camera's frame).
    pub fn bounds_in(&self, turn: glam::Mat3, axes: iep_geom::Axes) -> (glam::Vec3, glam::Vec3) {
        Role::ALL
            .iter()
            .filter_map(|r| self.drawn(*r, axes))
            .map(|m| {
                let turned: Vec<glam::Vec3> = m.positions().iter().map(|p| turn * *p).collect();
                iep_geom::bounding_box(&turned)
            })
            .fold(
                (
                    glam::Vec3::splat(f32::INFINITY),
                    glam::Vec3::splat(f32::NEG_INFINITY),
                ),
                |(lo, hi), (a, b)| (lo.min(a), hi.max(b)),
            )
    }

    /// The route `method` takes for this pair (the one policy, [`Method::route`]):
    /// geometric where a and b share faces, the model otherwise; the geometric method on a
    /// pair that does not share faces is an error saying how they differ.
    ///
    /// ```
    /// use iep_infer::{Method, Route};
    /// use iep_viewer::scene::{Loaded, Scene};
    /// let sphere = std::sync::Arc::new(iep_geom::primitives::icosphere(1));
    /// let loaded = Loaded { mesh: sphere, path: "sphere".into() };
    /// let scene = Scene { pose: loaded.clone(), shape: loaded, result: None };
    /// assert_eq!(scene.route(Method::Auto).unwrap(), Route::Geometric);
    /// assert_eq!(scene.route(Method::Model).unwrap(), Route::Model);
    /// ```
    pub fn route(&self, method: Method) -> Result<Route, GeomError> {
        method.route(Some(&self.pose.mesh), &self.shape.mesh)
    }

    /// Exchanges a and b (identity swap); the old result no longer applies.
    pub fn swap(&mut self) {
        std::mem::swap(&mut self.pose, &mut self.shape);
        self.result = None;
    }

    /// Computes a colour map for a view.
    pub fn colouring(&self, map: ColourMap, role: Role) -> Colouring {
        let Some(mesh) = self.mesh(role) else {
            return Colouring::plain(0, None);
        };
        let n = mesh.vertex_count();
        let shape = &self.shape.mesh;
        // The maps that compare the result with b.
        let against_shape = || -> Result<&Arc<Mesh>, String> {
            let result = self.result.as_ref().ok_or("no result yet")?;
            if role == Role::Pose {
                return Err(format!(
                    "{} compares the result with b: see b or the result",
                    map.name()
                ));
            }
            Ok(result)
        };
        let outcome = match map {
            ColourMap::Plain => return Colouring::plain(n, None),
            ColourMap::Displacement => against_shape().map(|result| {
                let d: Vec<f32> = result
                    .positions()
                    .iter()
                    .zip(shape.positions())
                    .map(|(r, s)| r.distance(*s))
                    .collect();
                let (colours, legend) = colormap::scale(&d, "displacement from b (mesh units)");
                (colours, legend, Some(d))
            }),
            ColourMap::GeodesicDistortion => against_shape().and_then(|result| {
                let d =
                    iep_geom::geodesic_distortion_per_vertex(result, shape, DISTORTION_SAMPLES, 0)
                        .map_err(|e| e.to_string())?;
                let (colours, legend) = colormap::scale(&d, "geodesic distortion vs b (relative)");
                Ok((colours, legend, Some(d)))
            }),
            ColourMap::Ranking | ColourMap::Patches => self.ranking(role, mesh).map(|scores| {
                let seeds = iep_geom::top_n(&scores, SEEDS);
                if map == ColourMap::Ranking {
                    let (colours, legend) = ranking_colours(mesh, &scores, &seeds);
                    (
                        colours,
                        legend,
                        Some(scores.iter().map(|&s| s as f32).collect()),
                    )
                } else {
                    let (colours, legend) = patch_colours(mesh, &seeds);
                    (colours, legend, None)
                }
            }),
        };
        match outcome {
            Ok((colours, legend, values)) => Colouring {
                colours,
                legend: Some(legend),
                values,
                note: None,
            },
            Err(note) => Colouring::plain(n, Some(note)),
        }
    }

    /// The distortion ranking of a view: on the result, the two-mesh form against b.
    fn ranking(&self, role: Role, mesh: &Mesh) -> Result<Vec<f64>, String> {
        if role == Role::Result {
            iep_geom::distortion_ranking_pair(mesh, &self.shape.mesh).map_err(|e| e.to_string())
        } else {
            Ok(iep_geom::distortion_ranking(mesh))
        }
    }
}

/// Rank percentiles on viridis, the seeds and their one-rings in red.
fn ranking_colours(mesh: &Mesh, scores: &[f64], seeds: &[u32]) -> (Vec<[f32; 3]>, Legend) {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    let mut colours = vec![[0.0; 3]; scores.len()];
    let last = (scores.len().max(2) - 1) as f32;
    for (rank, &v) in order.iter().enumerate() {
        colours[v] = colormap::viridis(rank as f32 / last);
    }
    for &s in seeds {
        colours[s as usize] = colormap::MARK;
        for &u in mesh.topology().neighbors(s as usize) {
            colours[u as usize] = colormap::MARK;
        }
    }
    let legend = Legend::Categories {
        title: "distortion ranking (percentile)".into(),
        entries: vec![
            ("lowest".into(), colormap::viridis(0.0)),
            ("highest".into(), colormap::viridis(1.0)),
            (format!("top-{} seeds", seeds.len()), colormap::MARK),
        ],
    };
    (colours, legend)
}

/// Each seed's patch of the k nearest vertices in its own colour.
fn patch_colours(mesh: &Mesh, seeds: &[u32]) -> (Vec<[f32; 3]>, Legend) {
    let graph = GeodesicGraph::new(mesh, Connectivity::Edges);
    let mut colours = vec![colormap::BACKGROUND; mesh.vertex_count()];
    let mut entries = Vec::new();
    for (i, &s) in seeds.iter().enumerate() {
        // A seed whose component is smaller than a patch gets its whole component, and says so.
        let (patch, label) = match graph.nearest(s, PATCH_SIZE) {
            Ok(patch) => {
                let label = format!("patch {} (seed {s}, {} vertices)", i + 1, patch.len());
                (patch, label)
            }
            Err(GeomError::PatchTooLarge { reachable, .. }) => (
                graph.nearest(s, reachable).unwrap_or_default(),
                format!(
                    "patch {} (seed {s}): only {reachable} vertices reachable, fewer than k",
                    i + 1
                ),
            ),
            Err(e) => (Vec::new(), format!("patch {} (seed {s}): {e}", i + 1)),
        };
        for &v in &patch {
            colours[v as usize] = colormap::category(i);
        }
        entries.push((label, colormap::category(i)));
    }
    let legend = Legend::Categories {
        title: format!("regional geodesic patches (k = {PATCH_SIZE})"),
        entries,
    };
    (colours, legend)
}

#[cfg(test)]
mod tests {
    use super::*;
    use iep_geom::primitives;

    #[test]
    fn a_patch_larger_than_its_component_says_so_and_covers_the_component() {
        let small = primitives::icosphere(1); // 42 vertices, fewer than PATCH_SIZE
        let (colours, legend) = patch_colours(&small, &[0]);
        assert!(colours.iter().all(|&c| c == colormap::category(0)));
        let Legend::Categories { entries, .. } = legend else {
            panic!("a categorical legend")
        };
        assert!(
            entries[0].0.contains("only 42 vertices reachable"),
            "{}",
            entries[0].0
        );
    }

    fn scene() -> Scene {
        let sphere = Arc::new(primitives::icosphere(3));
        let stretched = Arc::new(
            sphere
                .with_positions(
                    sphere
                        .positions()
                        .iter()
                        .map(|p| *p * glam::Vec3::new(1.0, 1.0, 1.5))
                        .collect(),
                )
                .unwrap(),
        );
        Scene {
            pose: Loaded {
                mesh: sphere.clone(),
                path: "a".into(),
            },
            shape: Loaded {
                mesh: sphere,
                path: "b".into(),
            },
            result: Some(stretched),
        }
    }

    #[test]
    fn every_map_colours_every_vertex_of_every_view() {
        let scene = scene();
        for map in ColourMap::ALL {
            for role in Role::ALL {
                let c = scene.colouring(map, role);
                assert_eq!(c.colours.len(), scene.mesh(role).unwrap().vertex_count());
            }
        }
    }

    #[test]
    fn comparisons_with_b_say_why_on_the_pose_view_and_without_a_result() {
        let mut scene = scene();
        let c = scene.colouring(ColourMap::Displacement, Role::Pose);
        assert!(c.note.unwrap().contains("compares the result with b"));
        scene.result = None;
        let c = scene.colouring(ColourMap::GeodesicDistortion, Role::Shape);
        assert_eq!(c.note.as_deref(), Some("no result yet"));
        assert!(
            scene
                .colouring(ColourMap::Patches, Role::Result)
                .colours
                .is_empty()
        );
    }

    #[test]
    fn displacement_peaks_at_the_stretched_poles() {
        let scene = scene();
        let c = scene.colouring(ColourMap::Displacement, Role::Result);
        let mesh = scene.result.as_ref().unwrap();
        let top = mesh
            .positions()
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.z.total_cmp(&b.1.z))
            .unwrap()
            .0;
        assert_eq!(c.colours[top], colormap::viridis(1.0));
        let Some(Legend::Scale { min, max, .. }) = c.legend else {
            panic!("no scale")
        };
        assert!(min.abs() < 1e-6 && (max - 0.5).abs() < 1e-3, "{min} {max}");
    }

    #[test]
    fn ranking_marks_seeds_and_patches_have_k_vertices() {
        let scene = scene();
        let c = scene.colouring(ColourMap::Ranking, Role::Result);
        assert!(c.colours.iter().filter(|c| **c == colormap::MARK).count() >= SEEDS);
        let p = scene.colouring(ColourMap::Patches, Role::Shape);
        let coloured = p
            .colours
            .iter()
            .filter(|c| **c != colormap::BACKGROUND)
            .count();
        assert!((PATCH_SIZE..=SEEDS * PATCH_SIZE).contains(&coloured));
    }

    #[test]
    fn swap_exchanges_a_and_b_and_drops_the_result() {
        let mut scene = scene();
        scene.pose.path = "first".into();
        scene.swap();
        assert_eq!(scene.shape.path, PathBuf::from("first"));
        assert!(scene.result.is_none());
    }
}
