//! Pose transfer off the UI thread: a worker owns the model and the current pair's
//! [`Pipeline`] (iep-infer's, the one every front end uses) and always answers the newest
//! request, so that a slider drag never queues up stale work.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iep_geom::glam::DMat3;
use iep_geom::{Axes, Mesh};
use iep_infer::{
    Codes, Device, InferError, Metadata, Method, Model, ModelSource, Pipeline, PoseCode, PosePca,
    PoseSource, Retarget, Route, Settings,
};

use crate::scene::Controls;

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
/// use iep_viewer::scene::Controls;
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
    /// use iep_viewer::scene::Controls;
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
    fn answer(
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

/// What a result is for: the pair, the controls and method it was asked with, and the
/// motion's frame. The window caches a motion frame's result only while its epoch is current.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Key {
    /// The pair (bumped for every new a or b); the worker skips an older pair's requests.
    pub generation: u64,
    /// The controls and method (bumped whenever either changes).
    pub epoch: u64,
    /// The frame of a (0 without a motion); the worker skips another frame's requests.
    pub frame: usize,
}

/// A request to the worker.
pub enum Job {
    /// Load this model (replacing the current one only if it loads).
    Model(PathBuf),
    /// A new pair (generation `generation`): encode both and fit a's code.
    Pair {
        /// The pair's generation, echoed in the reply.
        generation: u64,
        /// The frame `pose` is of a's motion (0 without one).
        anchor: usize,
        /// a, or the frame of a's motion it is anchored at (a [`Job::Frame`] follows for any
        /// other): the pose whose result gives the motion's correspondence
        /// ([`Request::Mapped`]).
        pose: Arc<Mesh>,
        /// b.
        shape: Arc<Mesh>,
    },
    /// Another frame of a motion as a, on the same b (b's factorisations are kept), and, with
    /// `encode`, its codes encoded and fitted (what the model's controls need; a frame whose
    /// result is [`Request::Mapped`] needs none).
    Frame {
        /// The pair's generation (a frame for an older pair is skipped).
        generation: u64,
        /// The frame's index, echoed in the replies.
        frame: usize,
        /// The frame.
        pose: Arc<Mesh>,
        /// Whether to encode it.
        encode: bool,
    },
    /// A result for the current pair.
    Result {
        /// What it is for, echoed in the reply.
        key: Key,
        /// Echoed in the reply.
        id: u64,
        /// How to compute it.
        request: Request,
    },
}

/// A reply from the worker.
pub enum Reply {
    /// A model loaded (its metadata and path) or why it did not.
    Model(Result<(Metadata, PathBuf), InferError>),
    /// The codes of pair `generation` at `frame`.
    Codes {
        /// As in the request.
        generation: u64,
        /// As in the request (0 without a motion).
        frame: usize,
        /// The codes, or why not.
        codes: Result<Encoded, InferError>,
    },
    /// Result `id`.
    Result {
        /// As in the request.
        key: Key,
        /// As in the request.
        id: u64,
        /// The re-posed b, or why not.
        result: Result<Arc<Mesh>, InferError>,
        /// Time in the model or the solver.
        elapsed: Duration,
    },
}

/// The background thread.
pub struct Worker {
    jobs: Option<Sender<Job>>,
    replies: Receiver<Reply>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts the worker, its pipelines reading the meshes' frames by `axes`; `notify` is
    /// called after every reply (the window asks for a repaint).
    pub fn spawn(device: Device, axes: Axes, notify: impl Fn() + Send + 'static) -> Worker {
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (outbox, replies) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("iep inference".into())
            .spawn(move || run(device, axes, inbox, outbox, notify))
            .expect("spawning the inference thread");
        Worker {
            jobs: Some(jobs),
            replies,
            thread: Some(thread),
        }
    }

    /// Queues a job.
    pub fn send(&self, job: Job) {
        if let Some(jobs) = &self.jobs {
            let _ = jobs.send(job);
        }
    }

    /// The next reply, if one is ready.
    pub fn try_recv(&self) -> Option<Reply> {
        self.replies.try_recv().ok()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.jobs = None; // closes the channel: the thread ends after its current job
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The newest job of each kind, in the order they must run.
#[derive(Default)]
struct Pending {
    model: Option<PathBuf>,
    pair: Option<(u64, usize, Arc<Mesh>, Arc<Mesh>)>,
    frame: Option<(u64, usize, Arc<Mesh>, bool)>,
    result: Option<(Key, u64, Request)>,
}

impl Pending {
    fn add(&mut self, job: Job) {
        match job {
            Job::Model(path) => self.model = Some(path),
            Job::Pair {
                generation,
                anchor,
                pose,
                shape,
            } => {
                self.pair = Some((generation, anchor, pose, shape));
                self.frame = None; // the new pair starts at its own a
            }
            Job::Frame {
                generation,
                frame,
                pose,
                encode,
            } => {
                // A frame coalesced with an earlier one still encodes if that one was to.
                let before = self
                    .frame
                    .as_ref()
                    .is_some_and(|f| f.0 == generation && f.3);
                self.frame = Some((generation, frame, pose, encode || before));
            }
            Job::Result { key, id, request } => self.result = Some((key, id, request)),
        }
    }
}

/// The worker's pair: its generation, a, the pipeline onto b, a's rotations once asked for,
/// and the motion whose first frame is the pair's own a.
struct Pair {
    generation: u64,
    /// The frame of the motion a is (0 without one).
    frame: usize,
    pose: Arc<Mesh>,
    pipeline: Pipeline,
    rotations: Option<Vec<DMat3>>,
    motion: Retarget,
}

fn run(device: Device, axes: Axes, inbox: Receiver<Job>, outbox: Sender<Reply>, notify: impl Fn()) {
    let mut model: Option<Arc<Model>> = None;
    let mut pair: Option<Pair> = None;
    while let Ok(first) = inbox.recv() {
        let mut pending = Pending::default();
        pending.add(first);
        loop {
            match inbox.try_recv() {
                Ok(job) => pending.add(job),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let mut reencode = pending.model.is_some() || pending.pair.is_some();
        let send = |reply| {
            let _ = outbox.send(reply);
            notify();
        };
        if let Some(path) = pending.model {
            match Model::load(&path, device) {
                Ok(loaded) => {
                    send(Reply::Model(Ok((loaded.metadata().clone(), path))));
                    let loaded = Arc::new(loaded);
                    // The pair keeps b's factorisations and takes the new model.
                    if let Some(pair) = &mut pair {
                        pair.pipeline.set_model(ModelSource::Loaded(loaded.clone()));
                        pair.motion = pair.motion.restarted();
                    }
                    model = Some(loaded);
                }
                Err(e) => send(Reply::Model(Err(e))),
            }
        }
        if let Some((generation, anchor, pose, shape)) = pending.pair {
            pair = Some(Pair {
                generation,
                frame: anchor,
                motion: Retarget::new(anchor, pose.as_ref().clone()),
                pose,
                pipeline: pipeline(shape, model.clone(), true, axes),
                rotations: None,
            });
        }
        let Some(pair) = &mut pair else { continue };
        if let Some((generation, frame, pose, encode)) = pending.frame
            && generation == pair.generation
        {
            pair.pose = pose;
            pair.frame = frame;
            pair.rotations = None;
            reencode |= encode;
        }
        if let (Some(_), true) = (&model, reencode) {
            send(Reply::Codes {
                generation: pair.generation,
                frame: pair.frame,
                codes: Encoded::new(&mut pair.pipeline, &pair.pose),
            });
        }
        if let Some((key, id, request)) = pending.result
            && key.generation == pair.generation
            && key.frame == pair.frame
        {
            let start = Instant::now();
            let result = request
                .answer(
                    &mut pair.pipeline,
                    (&pair.pose, pair.frame),
                    &mut pair.rotations,
                    &mut pair.motion,
                )
                .map(Arc::new);
            send(Reply::Result {
                key,
                id,
                result,
                elapsed: start.elapsed(),
            });
        }
    }
}
