//! A motion on the shape source at the geometric transfer's speed: one frame of it (the
//! anchor) through the whole path, then every other frame through the correspondence that
//! frame's result gives.
//!
//! Where the pose source shares the shape source's faces, every frame is the geometric
//! transfer. Otherwise the anchor's result (fitted, refined, registered onto the anchor's
//! surface) lies on that surface, so each of its vertices has a nearest point there: a face of
//! the pose source and barycentric weights. A motion's frames share the pose source's faces,
//! so each frame's deformation from the anchor (the pose source's own local rotations) is
//! carried through that map to the shape source and solved on its own edges
//! ([`MappedTransfer`], factored once), each vertex pulled to its mapped point: two local
//! steps and one solve a frame, no model. Every frame is placed as the anchor was (one frame,
//! one unit, one size for the whole motion).
//!
//! The anchor is the frame whose pose is nearest the shape source's own
//! ([`iep_geom::nearest_pose()`], [`Pipeline::anchor_frame`]): the whole path is surest there
//! (the registration has least to move), and every other frame inherits its correspondence.

use iep_geom::glam::Vec3;
use iep_geom::surface::area_scale;
use iep_geom::{MappedTransfer, Mesh, Route, TransferOptions, bounding_box_center};

use super::{Pipeline, Placement};
use crate::error::{InferError, Result};
use crate::source::PoseSource;

/// How hard each vertex of a mapped frame is pulled to its mapped point on the pose source
/// (relative to the stiffness's mean diagonal): chosen on held-out motions of another subject
/// seed than the evaluation's (docs/EVALUATION.md, "Motions"): 4.1 / 4.9 cm from the truth
/// at `1e-3`, against 4.5 / 5.7 at the geometric transfer's `1e-5` and 4.1 / 4.8 with more
/// edge error at `3e-3`.
pub const MAPPED_POSITION_WEIGHT: f64 = 1e-3;

/// How a pipeline puts the frames of one motion on its shape source, made from its anchor
/// frame by [`Pipeline::motion`]; [`Pipeline::frame`] answers each frame.
#[derive(Debug)]
pub struct Motion {
    /// The anchor's correspondence, for the model's route (none: each frame the whole path).
    mapped: Option<(MappedTransfer, Matching)>,
    /// The anchor's vertex count, which every frame must have.
    vertices: usize,
}

/// How a frame is put where the anchor's surface was matched by the registration: into the
/// model's frame and units, scaled by `scale` about `centre` (the anchor's bounding-box
/// centre there), moved to `at` (the anchor's result's), and back into the shape source's
/// frame and units.
#[derive(Debug, Clone, Copy)]
struct Matching {
    pose: Placement,
    scale: f32,
    centre: Vec3,
    at: Vec3,
    shape: Placement,
}

impl Matching {
    /// `frame`'s vertices (positions with the pose source's faces) so placed.
    fn place(&self, frame: &[Vec3]) -> Vec<Vec3> {
        let matched: Vec<Vec3> = self
            .pose
            .to_model(frame)
            .into_iter()
            .map(|p| (p - self.centre) * self.scale + self.at)
            .collect();
        self.shape.back_from_model(&matched)
    }
}

/// The frames of one motion put on a pipeline's shape source, in any order: the anchor's
/// correspondence ([`Pipeline::motion`]) is made the first time any frame is asked for (a
/// resumed export that kept the anchor's result still needs it), then kept for every other.
///
/// ```
/// use iep_infer::{ModelSource, Pipeline, Retarget, Settings};
/// let body = iep_geom::primitives::icosphere(2);
/// let settings = Settings { model: ModelSource::None, ..Settings::default() };
/// let mut pipeline = Pipeline::new(body.clone(), settings);
/// let mut motion = Retarget::new(0, body.clone());
/// let grown = body.with_positions(body.positions().iter().map(|p| *p * 1.5).collect()).unwrap();
/// let frame = motion.frame(&mut pipeline, 3, &grown).unwrap(); // the anchor made on the way
/// assert_eq!(frame.vertex_count(), body.vertex_count());
/// ```
#[derive(Debug)]
pub struct Retarget {
    anchor: usize,
    frame: Mesh,
    made: Option<(Mesh, Motion)>,
}

impl Retarget {
    /// A motion whose frame `anchor` ([`Pipeline::anchor_frame`]) is `frame`; nothing is
    /// computed yet.
    pub fn new(anchor: usize, frame: Mesh) -> Retarget {
        Retarget {
            anchor,
            frame,
            made: None,
        }
    }

    /// The same motion, its correspondence to be made again (the pipeline's model changed).
    pub fn restarted(&self) -> Retarget {
        Retarget::new(self.anchor, self.frame.clone())
    }

    /// Frame `index` of the motion, `frame`, on the pipeline's shape source: the anchor's
    /// result for the anchor, [`Pipeline::frame`] for any other.
    pub fn frame(&mut self, pipeline: &mut Pipeline, index: usize, frame: &Mesh) -> Result<Mesh> {
        if self.made.is_none() {
            self.made = Some(pipeline.motion(&self.frame)?);
        }
        let (anchored, motion) = self.made.as_ref().expect("just made");
        if index == self.anchor {
            return Ok(anchored.clone());
        }
        pipeline.frame(motion, frame)
    }
}

impl Pipeline {
    /// The frame of `frames` (one motion) to anchor it at: the one whose pose is nearest the
    /// shape source's ([`iep_geom::nearest_pose()`], frames read by the settings' axes) where
    /// the model's route runs; the first where the faces are shared (every frame is then the
    /// geometric transfer, and no frame needs comparing).
    pub fn anchor_frame(&self, frames: &[Mesh]) -> Result<usize> {
        let Some(first) = frames.first() else {
            return Err(InferError::Geom(iep_geom::GeomError::InvalidArgument(
                "a motion needs a frame at least".into(),
            )));
        };
        let route = self.settings.method.route(Some(first), &self.shape);
        if route.map_err(InferError::Geom)? == Route::Geometric {
            return Ok(0);
        }
        iep_geom::nearest_pose(frames, &self.shape, self.settings.axes).map_err(InferError::Geom)
    }

    /// `anchor`, one frame of a motion, put on the shape source as [`Pipeline::transfer`]
    /// puts it, and how the motion's other frames are put there ([`Pipeline::frame`]): the
    /// geometric transfer where `anchor` shares the shape source's faces; where it does not
    /// and the settings refine the model's results, through the correspondence the anchor's
    /// result gives; otherwise (raw results) each frame by the whole path. (A front end that
    /// wants every frame through the whole path calls [`Pipeline::transfer`] on each.)
    ///
    /// ```
    /// use iep_infer::{ModelSource, Pipeline, Settings};
    /// let body = iep_geom::primitives::icosphere(2);
    /// let settings = Settings { model: ModelSource::None, ..Settings::default() };
    /// let mut pipeline = Pipeline::new(body.clone(), settings);
    /// let (anchored, motion) = pipeline.motion(&body).unwrap(); // same faces: geometric
    /// assert_eq!(anchored.vertex_count(), body.vertex_count());
    /// let error = pipeline.frame(&motion, &iep_geom::primitives::icosphere(1)).unwrap_err();
    /// assert!(error.to_string().contains("42 vertices, not the anchor's 162"), "{error}");
    /// ```
    pub fn motion(&mut self, anchor: &Mesh) -> Result<(Mesh, Motion)> {
        let source = PoseSource::from(anchor.clone());
        let result = self.transfer(&source)?;
        let mapped = if self.route(&source)? == Route::Model && self.settings.refine {
            Some(self.mapped(anchor, &result)?)
        } else {
            None
        };
        let motion = Motion {
            mapped,
            vertices: anchor.vertex_count(),
        };
        Ok((result, motion))
    }

    /// A frame of `motion` (a mesh with its anchor's faces) put on the shape source: its
    /// deformation from the anchor carried through the anchor's correspondence, or, for a
    /// motion made without one, the whole path.
    pub fn frame(&mut self, motion: &Motion, frame: &Mesh) -> Result<Mesh> {
        if frame.vertex_count() != motion.vertices {
            return Err(InferError::Geom(iep_geom::GeomError::TopologyMismatch(
                format!(
                    "a frame of the motion has {} vertices, not the anchor's {}",
                    frame.vertex_count(),
                    motion.vertices
                ),
            )));
        }
        let Some((transfer, matching)) = &motion.mapped else {
            return self.transfer(&PoseSource::from(frame.clone()));
        };
        transfer
            .transfer(&matching.place(frame.positions()))
            .map_err(InferError::Transfer)
    }

    /// The correspondence of `result` (the anchor's, in the shape source's frame) to `anchor`,
    /// matched as the registration matched it where the model reads the shape source: at the
    /// shape source's area about its bounding-box centre, moved to the result's.
    fn mapped(&mut self, anchor: &Mesh, result: &Mesh) -> Result<(MappedTransfer, Matching)> {
        let model = self.needed_model()?;
        let (shape, placed_shape) = self.canonical(&model)?;
        let pose = self.pose_placement(anchor, &model)?;
        let placed = anchor.with_positions(pose.to_model(anchor.positions()))?;
        let matching = Matching {
            pose,
            scale: area_scale(placed.area(), placed_shape.area()) as f32,
            centre: bounding_box_center(placed.positions()),
            at: bounding_box_center(&shape.to_model(result.positions())),
            shape,
        };
        let matched = anchor.with_positions(matching.place(anchor.positions()))?;
        let options = TransferOptions {
            position_weight: MAPPED_POSITION_WEIGHT,
            ..TransferOptions::default()
        };
        let transfer = MappedTransfer::new(&matched, &self.shape, result.positions(), options)
            .map_err(InferError::Transfer)?;
        Ok((transfer, matching))
    }
}
