//! Pose transfer off the UI thread: a worker owns the model and always answers the newest
//! request, so that a slider drag never queues up stale work.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iep_geom::Mesh;
use iep_infer::{Device, Metadata, Model, PoseCode};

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
    /// Decode `code` onto the current pair's b.
    Decode {
        /// The pair it was computed for (stale pairs are skipped).
        generation: u64,
        /// Echoed in the reply.
        id: u64,
        /// The pose code.
        code: PoseCode,
    },
}

/// A reply from the worker.
pub enum Reply {
    /// A model loaded (its metadata and path) or why it did not.
    Model(Result<(Metadata, PathBuf), String>),
    /// The codes of pair `generation`.
    Codes {
        /// As in the request.
        generation: u64,
        /// The codes, or why not.
        codes: Result<Codes, String>,
    },
    /// The result of decode `id`.
    Decoded {
        /// As in the request.
        generation: u64,
        /// As in the request.
        id: u64,
        /// The re-posed b, or why not.
        result: Result<Arc<Mesh>, String>,
        /// Time in the model.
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
    decode: Option<(u64, u64, PoseCode)>,
}

impl Pending {
    fn add(&mut self, job: Job) {
        match job {
            Job::Model(path) => self.model = Some(path),
            Job::Pair {
                generation,
                pose,
                shape,
            } => self.pair = Some((generation, pose, shape)),
            Job::Decode {
                generation,
                id,
                code,
            } => self.decode = Some((generation, id, code)),
        }
    }
}

fn run(device: Device, inbox: Receiver<Job>, outbox: Sender<Reply>, notify: impl Fn()) {
    let mut transfer: Option<Transfer> = None;
    let mut pair: Option<(u64, Arc<Mesh>, Arc<Mesh>)> = None;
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
        let reencode = pending.model.is_some() || pending.pair.is_some();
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
        if let Some(new_pair) = pending.pair {
            pair = Some(new_pair);
        }
        let (Some(t), Some((generation, pose, shape))) = (&transfer, &pair) else {
            continue;
        };
        if reencode {
            send(Reply::Codes {
                generation: *generation,
                codes: t.encode(pose, shape),
            });
        }
        if let Some((g, id, code)) = pending.decode
            && g == *generation
        {
            let start = Instant::now();
            let result = t.decode(&code, shape).map(Arc::new);
            send(Reply::Decoded {
                generation: g,
                id,
                result,
                elapsed: start.elapsed(),
            });
        }
    }
}
