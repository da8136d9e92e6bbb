//! Pose transfer off the UI thread: a worker owns the model and the current pair's
//! [`Pipeline`] and always answers the newest request ([`crate::inference::Request`]), so
//! that a slider drag never queues up stale work.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iep_geom::glam::DMat3;
use iep_geom::{Axes, Mesh};
use iep_infer::{Device, InferError, Metadata, Model, ModelSource, Pipeline, Retarget};

use crate::inference::{Encoded, Request, pipeline};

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
