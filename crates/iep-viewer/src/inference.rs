//! What the viewer asks of iep-infer's [`Pipeline`] (the one every front end uses): the
//! pipeline for a pair, a pair's codes, and the requests the window sends (a result at rest,
//! a blend, the model's sliders, a motion frame) with how each is answered. The worker thread
//! that answers them off the UI thread is [`crate::worker`].

use std::sync::Arc;

use iep_geom::glam::DMat3;
use iep_geom::{Axes, Mesh};
use iep_infer::{
    Codes, Device, InferError, Method, Model, ModelSource, Pipeline, PoseCode, PosePca, PoseSource,
    Retarget, Route, Settings,
};

use crate::controls::Controls;

/// A pipeline onto `shape` for the viewer: the window chooses the route of each request
/// (with [`Method::route`]), and the model is the one loaded, if any (the pipeline never
/// loads one itself, so its device setting is unused); `axes` are the meshes' up and front
/// where the user gave them (`--up`, `--front`), detected where not. A refined result at
/// rest is fitted and registered as `iep transfer`'s is ([`Encoded`], [`Request::model`]).
pub fn pipeline(shape: Arc<Mesh>, model: Option<Arc<Model>>, refine: bool, axes: Axes) -> Pipeline {
    Pipeline::new(
        shape,
        Settings {
            method: Method::Auto,
            refine,
            fit: true,
            register: true,
            model: model.map_or(ModelSource::None, ModelSource::Loaded),
            device: Device::Cpu,
            axes,
        },
    )
}

/// The result of `route` with `controls` for `pose` on the pipeline's shape source, computed
/// at once: with the model, a's and b's codes are encoded and a's fitted ([`Encoded`]), then
/// moved by the controls and decoded as [`Request::model`] says; with the geometric method,
/// the rotations are blended. What the window asks the worker for in steps, `--screenshot`
/// and the motion export do at once.
///
/// ```
/// use std::sync::Arc;
/// use iep_infer::Route;
/// use iep_viewer::inference::{pipeline, result_for};
/// use iep_viewer::controls::Controls;
/// let sphere = Arc::new(iep_geom::primitives::icosphere(1));
/// let mut onto = pipeline(sphere.clone(), None, true, Default::default());
/// let same = result_for(&mut onto, &sphere, Route::Geometric, &Controls::reset(0)).unwrap();
/// assert!(same.positions().iter().zip(sphere.positions()).all(|(a, b)| a.distance(*b) < 1e-4));
/// assert!(result_for(&mut onto, &sphere, Route::Model, &Controls::reset(0)).is_err());
/// ```
pub fn result_for(
    pipeline: &mut Pipeline,
    pose: &Mesh,
    route: Route,
    controls: &Controls,
) -> Result<Mesh, InferError> {
    let request = match route {
        Route::Geometric => Request::Geometric {
            blend: controls.blend,
        },
        Route::Model => {
            let codes = Encoded::new(pipeline, pose)?;
            let model = pipeline.model()?;
            let refine = pipeline.settings().refine;
            Request::model(&codes, controls, &model.metadata().pose_pca, refine)
        }
    };
    request.answer(
        pipeline,
        (pose, 0),
        &mut None,
        &mut Retarget::new(0, pose.clone()),
    )
}

/// A pair's pose codes as the model's controls read them: a's and b's (the network's), and
/// a's fitted to a's surface ([`Pipeline::fit`]), which a refined result starts from.
#[derive(Debug, Clone, PartialEq)]
pub struct Encoded {
    /// The network's codes of a and b.
    pub codes: Codes,
    /// a's code fitted to a's surface.
    pub fitted: PoseCode,
}

impl Encoded {
    /// The codes of `pose` and of the pipeline's shape source: what the worker does for every
    /// new pair or frame (the fit is most of it, about a second for 6,890 vertices).
    pub fn new(pipeline: &mut Pipeline, pose: &Mesh) -> Result<Encoded, InferError> {
        let codes = pipeline.codes(pose)?;
        let fitted = pipeline.fit(&codes.pose, &PoseSource::from(pose.clone()))?;
        Ok(Encoded { codes, fitted })
    }
}

/// What the result view asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// The model's decode of this pose code onto b, refined by the geometric transfer or raw.
    Model {
        /// The pose code.
        code: PoseCode,
        /// Whether to refine the decoded mesh (b's edges, the result's pose).
        refine: bool,
        /// Whether to register the refined mesh onto a's surface.
        register: bool,
    },
    /// The geometric transfer with this rotation blend.
    Geometric {
        /// 0: b as it is, 1: b in a's pose.
        blend: f32,
    },
    /// The model's refined result for a motion's frame at rest, as `iep retarget` gives it:
    /// the anchor (the frame posed most like b) through the whole path, any other through the
    /// correspondence the anchor's result gives ([`Retarget`]), at the geometric transfer's
    /// speed.
    Mapped,
}

impl Request {
    /// What `controls` ask of the model for a pair encoded as `codes`: a refined result moves
    /// a's fitted code and, at rest ([`Controls::at_rest`]), is registered onto a's surface,
    /// so that it is what `iep transfer` gives; a raw result moves the network's own code, as
    /// `iep transfer --no-refine` does. Moved away from rest, the result follows the code
    /// alone: a registration would pull it back to a's pose.
    ///
    /// ```
    /// use iep_infer::{Codes, PoseCode, PosePca};
    /// use iep_viewer::inference::{Encoded, Request};
    /// use iep_viewer::controls::Controls;
    /// let pca = PosePca { mean: vec![0.0], components: vec![vec![1.0]], std: vec![1.0] };
    /// let codes = Encoded {
    ///     codes: Codes { pose: PoseCode(vec![1.0]), shape: PoseCode(vec![0.0]) },
    ///     fitted: PoseCode(vec![2.0]),
    /// };
    /// let rest = Controls::reset(1);
    /// let refined = Request::model(&codes, &rest, &pca, true);
    /// assert_eq!(refined, Request::Model { code: PoseCode(vec![2.0]), refine: true, register: true });
    /// let raw = Request::model(&codes, &rest, &pca, false);
    /// assert_eq!(raw, Request::Model { code: PoseCode(vec![1.0]), refine: false, register: false });
    /// let half = Controls { blend: 0.5, ..rest };
    /// let moved = Request::model(&codes, &half, &pca, true);
    /// assert_eq!(moved, Request::Model { code: PoseCode(vec![1.0]), refine: true, register: false });
    /// ```
    pub fn model(codes: &Encoded, controls: &Controls, pca: &PosePca, refine: bool) -> Request {
        let pose = if refine {
            &codes.fitted
        } else {
            &codes.codes.pose
        };
        Request::Model {
            code: controls.code(pose, &codes.codes.shape, pca),
            refine,
            register: refine && controls.at_rest(),
        }
    }

    /// The result for a, frame `frame` of `motion` (for a pair, a motion of one frame: a): b
    /// re-posed through `pipeline`; `rotations` caches a's rotations for the geometric method.
    pub(crate) fn answer(
        &self,
        pipeline: &mut Pipeline,
        (pose, frame): (&Mesh, usize),
        rotations: &mut Option<Vec<DMat3>>,
        motion: &mut Retarget,
    ) -> Result<Mesh, InferError> {
        match self {
            Request::Mapped => {
                pipeline.set_refine(true);
                motion.frame(pipeline, frame, pose)
            }
            Request::Model {
                code,
                refine,
                register,
            } => {
                pipeline.set_refine(*refine);
                if *register {
                    pipeline.decode_onto(code, &PoseSource::from(pose.clone()))
                } else {
                    pipeline.decode(code)
                }
            }
            Request::Geometric { blend } => {
                if rotations.is_none() {
                    *rotations = Some(pipeline.rotations(pose)?);
                }
                let rotations = rotations.as_deref().expect("just computed");
                pipeline.blend(pose, rotations, f64::from(*blend))
            }
        }
    }
}
