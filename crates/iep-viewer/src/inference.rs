//! Pose transfer off the UI thread: a worker owns the model and the geometric transfer of the
//! current pair and always answers the newest request, so that a slider drag never queues up
//! stale work.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iep_geom::glam::DMat3;
use iep_geom::{Mesh, ShapeTransfer, TransferOptions};
use iep_infer::{Device, Metadata, Model, PoseCode};

use crate::scene::{Controls, Method};

/// The geometric side of one pair, each part computed the first time it is needed: b's system
/// factored for the geometric method and a's rotations (a and b must share faces), and b's
/// system factored for refining the model's results (any pair: a result has b's faces). b's
/// factorisations are shared by every pose put on b ([`Geometric::with_pose`]: the frames of
/// a motion).
pub struct Geometric {
    pose: Arc<Mesh>,
    shape: Arc<Mesh>,
    factored: Arc<Factored>,
    rotations: OnceLock<Result<Vec<DMat3>, String>>,
}

/// b's factored systems: for the geometric method and for refining.
#[derive(Default)]
struct Factored {
    transfer: OnceLock<Result<ShapeTransfer, String>>,
    refiner: OnceLock<Result<ShapeTransfer, String>>,
}

impl Geometric {
    /// The pair (`pose`, `shape`); nothing is computed yet.
    pub fn new(pose: Arc<Mesh>, shape: Arc<Mesh>) -> Geometric {
        Geometric {
            pose,
            shape,
            factored: Arc::default(),
            rotations: OnceLock::new(),
        }
    }

    /// Another pose source on the same b, keeping b's factorisations.
    pub fn with_pose(&self, pose: Arc<Mesh>) -> Geometric {
        Geometric {
            pose,
            shape: self.shape.clone(),
            factored: self.factored.clone(),
            rotations: OnceLock::new(),
        }
    }

    /// The shape source with its rotations blended from none (0) to the pose source's (1);
    /// outside [0, 1] extrapolates. An error when a and b do not share faces.
    pub fn blend(&self, blend: f32) -> Result<Mesh, String> {
        let transfer = factored(
            &self.factored.transfer,
            &self.shape,
            TransferOptions::default(),
        )?;
        let rotations = self
            .rotations
            .get_or_init(|| transfer.rotations(&self.pose).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| format!("the geometric method: {e}"))?;
        transfer
            .solve_blend(&self.pose, rotations, f64::from(blend))
            .map_err(|e| e.to_string())
    }

    /// The result `request` asks for: the model's decode onto b (refined or raw) or the
    /// geometric transfer; `model` is needed for the former.
    pub fn result(&self, model: Option<&Transfer>, request: &Request) -> Result<Mesh, String> {
        match request {
            Request::Model { code, refine } => {
                let raw = model
                    .ok_or_else(|| "no model loaded".to_string())?
                    .decode(code, &self.shape)?;
                if *refine { self.refine(&raw) } else { Ok(raw) }
            }
            Request::Geometric { blend } => self.blend(*blend),
        }
    }

    /// The result of `method` with `controls` for this pair, computed here from the start: with
    /// the model, a's and b's codes are encoded first (`model` is needed for it). What the
    /// window asks the worker for in steps, `--screenshot` and the motion export do at once.
    ///
    /// ```
    /// use std::sync::Arc;
    /// use iep_viewer::inference::Geometric;
    /// use iep_viewer::scene::{Controls, Method};
    /// let sphere = Arc::new(iep_geom::primitives::icosphere(1));
    /// let pair = Geometric::new(sphere.clone(), sphere.clone());
    /// let same = pair.result_for(None, Method::Geometric, &Controls::reset(0), true).unwrap();
    /// assert!(same.positions().iter().zip(sphere.positions()).all(|(a, b)| a.distance(*b) < 1e-4));
    /// assert!(pair.result_for(None, Method::Model, &Controls::reset(0), true).is_err());
    /// ```
    pub fn result_for(
        &self,
        model: Option<&Transfer>,
        method: Method,
        controls: &Controls,
        refine: bool,
    ) -> Result<Mesh, String> {
        let request = match (method, model) {
            (Method::Geometric, _) => Request::Geometric {
                blend: controls.blend,
            },
            (Method::Model, None) => return Err("no model loaded".into()),
            (Method::Model, Some(t)) => {
                let codes = t.encode(&self.pose, &self.shape)?;
                Request::Model {
                    code: controls.code(&codes.pose, &codes.shape, &t.metadata().pose_pca),
                    refine,
                }
            }
        };
        self.result(model, &request)
    }

    /// A model's result (b's faces) refined with [`TransferOptions::REFINE`]: b's own edges,
    /// turned as the result's one-rings are turned from b's, so that b's body is restored and
    /// the result's pose kept.
    pub fn refine(&self, result: &Mesh) -> Result<Mesh, String> {
        factored(&self.factored.refiner, &self.shape, TransferOptions::REFINE)?
            .transfer(result)
            .map_err(|e| e.to_string())
    }
}

/// The transfer onto `shape` with `options`, factored into `cell` the first time.
fn factored<'a>(
    cell: &'a OnceLock<Result<ShapeTransfer, String>>,
    shape: &Mesh,
    options: TransferOptions,
) -> Result<&'a ShapeTransfer, String> {
    cell.get_or_init(|| ShapeTransfer::new(shape, options).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(Clone::clone)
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
    },
    /// The geometric transfer with this rotation blend.
    Geometric {
        /// 0: b as it is, 1: b in a's pose.
        blend: f32,
    },
}

/// The pose codes of the current pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Codes {
    /// a's pose code.
    pub pose: PoseCode,
    /// b's own pose code.
    pub shape: PoseCode,
}

/// A model with the pair it works on; what the worker runs, and what `--screenshot` and the
/// tests call directly.
pub struct Transfer {
    model: Model,
}

impl Transfer {
    /// Loads and checks a model (see [`iep_infer::Model::load`]).
    pub fn load(path: &std::path::Path, device: Device) -> Result<Transfer, String> {
        Model::load(path, device)
            .map(|model| Transfer { model })
            .map_err(|e| e.to_string())
    }

    /// The model's metadata (pose PCA included).
    pub fn metadata(&self) -> &Metadata {
        self.model.metadata()
    }

    /// The pose codes of a and b.
    pub fn encode(&self, pose: &Mesh, shape: &Mesh) -> Result<Codes, String> {
        // Batched where the vertex counts agree (iep-infer groups them).
        let mut codes = self
            .model
            .encode_poses(&[pose, shape])
            .map_err(|e| e.to_string())?;
        let shape_code = codes.pop().expect("two codes");
        let pose_code = codes.pop().expect("two codes");
        Ok(Codes {
            pose: pose_code,
            shape: shape_code,
        })
    }

    /// `shape` re-posed by `code`.
    pub fn decode(&self, code: &PoseCode, shape: &Mesh) -> Result<Mesh, String> {
        self.model.decode(code, shape).map_err(|e| e.to_string())
    }
}

/// A request to the worker.
pub enum Job {
    /// Load this model (replacing the current one only if it loads).
    Model(PathBuf),
    /// A new pair (generation `generation`): encode both.
    Pair {
        /// The pair's generation, echoed in the reply.
        generation: u64,
        /// a.
        pose: Arc<Mesh>,
        /// b.
        shape: Arc<Mesh>,
    },
    /// Another frame of a motion as a, on the same b (b's factorisations are kept): encode it.
    Frame {
        /// The pair's generation (a frame for an older pair is skipped).
        generation: u64,
        /// The frame's index, echoed in the replies.
        frame: usize,
        /// The frame.
        pose: Arc<Mesh>,
    },
    /// A result for the current pair.
    Result {
        /// The pair it was asked for (stale pairs are skipped).
        generation: u64,
        /// The frame of a it was asked for (0 without a motion; another frame's is skipped).
        frame: usize,
        /// Echoed in the reply.
        id: u64,
        /// How to compute it.
        request: Request,
    },
}

/// A reply from the worker.
pub enum Reply {
    /// A model loaded (its metadata and path) or why it did not.
    Model(Result<(Metadata, PathBuf), String>),
    /// The codes of pair `generation` at `frame`.
    Codes {
        /// As in the request.
        generation: u64,
        /// As in the request (0 without a motion).
        frame: usize,
        /// The codes, or why not.
        codes: Result<Codes, String>,
    },
    /// Result `id`.
    Result {
        /// As in the request.
        generation: u64,
        /// As in the request.
        frame: usize,
        /// As in the request.
        id: u64,
        /// The re-posed b, or why not.
        result: Result<Arc<Mesh>, String>,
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
    /// Starts the worker; `notify` is called after every reply (the window asks for a repaint).
    pub fn spawn(device: Device, notify: impl Fn() + Send + 'static) -> Worker {
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (outbox, replies) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("iep inference".into())
            .spawn(move || run(device, inbox, outbox, notify))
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
    pair: Option<(u64, Arc<Mesh>, Arc<Mesh>)>,
    frame: Option<(u64, usize, Arc<Mesh>)>,
    result: Option<(u64, usize, u64, Request)>,
}

impl Pending {
    fn add(&mut self, job: Job) {
        match job {
            Job::Model(path) => self.model = Some(path),
            Job::Pair {
                generation,
                pose,
                shape,
            } => {
                self.pair = Some((generation, pose, shape));
                self.frame = None; // the new pair starts at its own a
            }
            Job::Frame {
                generation,
                frame,
                pose,
            } => self.frame = Some((generation, frame, pose)),
            Job::Result {
                generation,
                frame,
                id,
                request,
            } => self.result = Some((generation, frame, id, request)),
        }
    }
}

/// The worker's pair: its generation, a, b, and its geometric side once asked for.
struct Pair {
    generation: u64,
    /// The frame of the motion a is (0 without one).
    frame: usize,
    pose: Arc<Mesh>,
    shape: Arc<Mesh>,
    geometric: Geometric,
}

fn run(device: Device, inbox: Receiver<Job>, outbox: Sender<Reply>, notify: impl Fn()) {
    let mut transfer: Option<Transfer> = None;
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
            match Transfer::load(&path, device) {
                Ok(t) => {
                    send(Reply::Model(Ok((t.metadata().clone(), path))));
                    transfer = Some(t);
                }
                Err(e) => send(Reply::Model(Err(e))),
            }
        }
        if let Some((generation, pose, shape)) = pending.pair {
            pair = Some(Pair {
                generation,
                frame: 0,
                geometric: Geometric::new(pose.clone(), shape.clone()),
                pose,
                shape,
            });
        }
        let Some(pair) = &mut pair else { continue };
        if let Some((generation, frame, pose)) = pending.frame
            && generation == pair.generation
        {
            pair.geometric = pair.geometric.with_pose(pose.clone());
            pair.pose = pose;
            pair.frame = frame;
            reencode = true;
        }
        if let (Some(t), true) = (&transfer, reencode) {
            send(Reply::Codes {
                generation: pair.generation,
                frame: pair.frame,
                codes: t.encode(&pair.pose, &pair.shape),
            });
        }
        if let Some((g, frame, id, request)) = pending.result
            && g == pair.generation
            && frame == pair.frame
        {
            let start = Instant::now();
            let result = pair
                .geometric
                .result(transfer.as_ref(), &request)
                .map(Arc::new);
            send(Reply::Result {
                generation: g,
                frame,
                id,
                result,
                elapsed: start.elapsed(),
            });
        }
    }
}
