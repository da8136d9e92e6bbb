//! `iep`: pose transfer from the command line.
//!
//! ```text
//! iep info MODEL [--json]
//! iep transfer --pose A.obj --shape B.obj --out C.obj [--method geometric|model|auto] [--model M]
//! iep transfer --pose DIR --shape B.obj --out DIR
//! iep retarget --motion DIR|FILE.hdf5:KEY --shape B.obj --out DIR [--glb motion.glb]
//! iep interpolate --model M --from A --to B --shape S --steps N --out DIR
//! iep swap --model M A B --out DIR
//! ```
//!
//! Meshes are OBJ or PLY by extension; every output is written atomically. `transfer`'s
//! default method, `auto`, uses the geometric transfer through vertex correspondence
//! (iep-geom's ARAP, no model needed) where pose and shape source share their faces, and the
//! model where they do not. A pose source may be a point set (a PLY without faces, an OBJ of
//! `v` lines): the model reads its pose.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use iep_geom::glam::Vec3;
use iep_geom::{Mesh, ShapeTransfer, TransferOptions};
use iep_infer::{Device, Model, PoseCode};
use indicatif::{ProgressBar, ProgressStyle};

/// The bundled model.
const BUNDLED_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/model.pt");

#[derive(Parser)]
#[command(
    name = "iep",
    version,
    about = "Pose transfer between triangle meshes (IEP-GAN)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct ModelArgs {
    /// The TorchScript model (default: the bundled one in assets/).
    #[arg(long)]
    model: Option<PathBuf>,
    /// cpu, cuda, cuda:N or best.
    #[arg(long, default_value = "best")]
    device: Device,
}

/// How a pose is put on a body (`transfer` and `retarget`).
#[derive(clap::Args)]
struct HowArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// geometric: through vertex correspondence (the meshes must share faces; no model);
    /// model: the learned model (any two meshes); auto: geometric where the faces are
    /// shared, the model otherwise.
    #[arg(long, value_enum, default_value_t = Method::Auto)]
    method: Method,
    /// Keep the model's raw result: by default it is refined by the geometric transfer onto
    /// the shape source (its own edges, the result's pose).
    #[arg(long)]
    no_refine: bool,
}

/// How `transfer` puts a pose on a body.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Method {
    Geometric,
    Model,
    Auto,
}

#[derive(Subcommand)]
enum Command {
    /// Print a model's metadata.
    Info {
        /// The model file.
        model: PathBuf,
        /// The metadata as JSON.
        #[arg(long)]
        json: bool,
        #[arg(long, default_value = "cpu")]
        device: Device,
    },
    /// Put the pose of --pose on the body of --shape.
    Transfer {
        #[command(flatten)]
        how: HowArgs,
        /// The pose source, or a folder of pose sources.
        #[arg(long)]
        pose: PathBuf,
        /// The shape source.
        #[arg(long)]
        shape: PathBuf,
        /// The result (a folder when --pose is one).
        #[arg(long)]
        out: PathBuf,
        /// With a folder of pose sources: leave results that already exist as they are (each
        /// was written whole, atomically), so that an interrupted run finishes the rest.
        #[arg(long)]
        skip_existing: bool,
    },
    /// Put a whole motion on the body of --shape: one mesh a frame, and optionally a glTF
    /// file that plays it.
    Retarget {
        #[command(flatten)]
        how: HowArgs,
        /// The motion: a folder of meshes in name order, or FILE.hdf5:KEY (a DFAUST entry,
        /// e.g. registrations_m.hdf5:50002_running_on_spot).
        #[arg(long)]
        motion: String,
        /// The shape source.
        #[arg(long)]
        shape: PathBuf,
        /// The folder for the frames (`{frame}.obj`).
        #[arg(long)]
        out: PathBuf,
        /// Also write the motion as one glTF 2.0 binary file (the frames as morph targets, with
        /// an animation), e.g. out.glb.
        #[arg(long, value_name = "FILE.glb")]
        glb: Option<PathBuf>,
        /// The glTF animation's frame rate.
        #[arg(long, default_value_t = 30.0)]
        fps: f32,
        /// Leave frames that already exist as they are (each was written whole, atomically),
        /// so that an interrupted run finishes the rest.
        #[arg(long)]
        skip_existing: bool,
    },
    /// Walk the pose code from --from's to --to's on the body of --shape.
    Interpolate {
        #[command(flatten)]
        model: ModelArgs,
        #[arg(long)]
        from: PathBuf,
        #[arg(long)]
        to: PathBuf,
        #[arg(long)]
        shape: PathBuf,
        /// Number of meshes, both ends included.
        #[arg(long, default_value_t = 10)]
        steps: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// Both identity swaps: A's body in B's pose and B's body in A's pose.
    Swap {
        #[command(flatten)]
        model: ModelArgs,
        a: PathBuf,
        b: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> Result<()> {
    let command = Cli::parse().command;
    iep_infer::keep_freed_memory();
    match command {
        Command::Info {
            model,
            json,
            device,
        } => info(&Model::load(&model, device)?, json),
        Command::Transfer {
            how,
            pose,
            shape,
            out,
            skip_existing,
        } => transfer(&how, &pose, &shape, &out, skip_existing),
        Command::Retarget {
            how,
            motion,
            shape,
            out,
            glb,
            fps,
            skip_existing,
        } => retarget(
            &how,
            &motion,
            &shape,
            &out,
            glb.as_deref(),
            fps,
            skip_existing,
        ),
        Command::Interpolate {
            model,
            from,
            to,
            shape,
            steps,
            out,
        } => interpolate(&load_model(&model)?, &from, &to, &shape, steps, &out),
        Command::Swap { model, a, b, out } => swap(&load_model(&model)?, &a, &b, &out),
    }
}

fn load_model(args: &ModelArgs) -> Result<Model> {
    let path = match &args.model {
        Some(path) => path.clone(),
        None if Path::new(BUNDLED_MODEL).exists() => PathBuf::from(BUNDLED_MODEL),
        None => bail!("no --model given, and there is no bundled model at {BUNDLED_MODEL} yet"),
    };
    Ok(Model::load(&path, args.device)?)
}

fn read(path: &Path, role: &str) -> Result<Mesh> {
    iep_geom::load_mesh(path).with_context(|| format!("reading the {role}"))
}

/// A pose source: a mesh, or a point set (a file without faces), whose pose only the model
/// can read (its pose encoder takes points).
enum PoseSource {
    Mesh(Mesh),
    Points(Vec<Vec3>),
}

impl PoseSource {
    /// Reads a mesh, or a point set where the file has no faces.
    fn read(path: &Path, role: &str) -> Result<PoseSource> {
        match iep_geom::load_mesh(path) {
            Ok(mesh) => Ok(PoseSource::Mesh(mesh)),
            // Only a file without faces reads as points where it does not read as a mesh.
            Err(not_a_mesh) => match iep_geom::load_points(path) {
                Ok(points) => Ok(PoseSource::Points(points)),
                Err(_) => Err(anyhow::Error::new(not_a_mesh))
                    .with_context(|| format!("reading the {role}")),
            },
        }
    }

    /// The model's pose code of it.
    fn code(&self, model: &Model) -> Result<PoseCode> {
        Ok(match self {
            PoseSource::Mesh(mesh) => model.encode_pose(mesh)?,
            PoseSource::Points(points) => model.encode_points(points)?,
        })
    }
}

fn write(path: &Path, mesh: &Mesh) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    Ok(iep_geom::save_mesh(path, mesh)?)
}

fn info(model: &Model, json: bool) -> Result<()> {
    let meta = model.metadata();
    if json {
        println!("{}", serde_json::to_string_pretty(meta)?);
        return Ok(());
    }
    println!("{}", model.path().display());
    println!("  format          {}", meta.format);
    println!("  pose code       {} values", meta.pose_dim);
    println!("  training        {}", meta.training);
    println!(
        "  normalisation   centre on the {}, scale {}",
        meta.normalisation.centre.replace('_', " "),
        meta.normalisation.scale
    );
    println!("  pose PCA        {} directions", meta.pose_pca.std.len());
    println!("  evaluation      {}", meta.evaluation);
    Ok(())
}

fn progress(len: usize) -> ProgressBar {
    ProgressBar::new(len as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed} / ~{eta}]")
            .expect("a valid template"),
    )
}

/// One shape source and the means to put poses on it: the geometric transfer and the
/// refinement of the model's results, each factored once for the shape, and the model, loaded
/// the first time a pose needs it.
struct Transferer<'a> {
    method: Method,
    refine: bool,
    shape: Mesh,
    geometric: Option<ShapeTransfer>,
    refiner: Option<ShapeTransfer>,
    model_args: &'a ModelArgs,
    model: Option<Model>,
}

impl<'a> Transferer<'a> {
    fn new(how: &'a HowArgs, shape: Mesh) -> Self {
        Self {
            method: how.method,
            refine: !how.no_refine,
            shape,
            geometric: None,
            refiner: None,
            model_args: &how.model,
            model: None,
        }
    }

    fn transfer(&mut self, pose: &PoseSource, pose_path: &Path) -> Result<Mesh> {
        let shared = match pose {
            PoseSource::Mesh(mesh) => self.shape.same_topology(mesh).map(|()| mesh),
            PoseSource::Points(points) => Err(iep_geom::GeomError::TopologyMismatch(format!(
                "it is a point set of {} points, without faces",
                points.len()
            ))),
        };
        match (self.method, shared) {
            (Method::Geometric | Method::Auto, Ok(pose)) => {
                let geometric =
                    factored(&mut self.geometric, &self.shape, TransferOptions::default())?;
                Ok(geometric.transfer(pose)?)
            }
            (Method::Geometric, Err(why)) => bail!(
                "{}: the geometric method needs a pose source with the shape source's faces \
                 ({why}); use --method model or auto",
                pose_path.display()
            ),
            (method, _) => {
                if self.model.is_none() {
                    let model = load_model(self.model_args).with_context(|| match method {
                        Method::Auto => format!(
                            "{} does not share the shape source's faces, so it needs the model",
                            pose_path.display()
                        ),
                        _ => "--method model needs the model".to_string(),
                    });
                    self.model = Some(model?);
                }
                let model = self.model.as_ref().expect("just loaded");
                let raw = match pose {
                    PoseSource::Mesh(mesh) => model.transfer(mesh, &self.shape)?,
                    PoseSource::Points(_) => model.decode(&pose.code(model)?, &self.shape)?,
                };
                if !self.refine {
                    return Ok(raw);
                }
                let refiner = factored(&mut self.refiner, &self.shape, TransferOptions::REFINE)?;
                Ok(refiner.transfer(&raw)?)
            }
        }
    }
}

/// The transfer onto `shape` with `options`, factored into `cell` the first time.
fn factored<'c>(
    cell: &'c mut Option<ShapeTransfer>,
    shape: &Mesh,
    options: TransferOptions,
) -> Result<&'c ShapeTransfer> {
    if cell.is_none() {
        *cell = Some(ShapeTransfer::new(shape, options)?);
    }
    Ok(cell.as_ref().expect("just built"))
}

fn transfer(
    how: &HowArgs,
    pose: &Path,
    shape_path: &Path,
    out: &Path,
    skip_existing: bool,
) -> Result<()> {
    let mut transferer = Transferer::new(how, read(shape_path, "shape source")?);
    if !pose.is_dir() {
        let result = transferer.transfer(&PoseSource::read(pose, "pose source")?, pose)?;
        return write(out, &result);
    }
    let mut poses: Vec<PathBuf> = std::fs::read_dir(pose)
        .with_context(|| format!("listing {}", pose.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let ext = p
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase);
            matches!(ext.as_deref(), Some("obj" | "ply"))
        })
        .collect();
    poses.sort();
    if poses.is_empty() {
        bail!("{}: no OBJ or PLY pose sources", pose.display());
    }
    let jobs: Vec<Job> = poses
        .iter()
        .map(|path| Job {
            name: path
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            origin: path.clone(),
        })
        .collect();
    transfer_each(&mut transferer, &jobs, out, skip_existing, |k| {
        PoseSource::read(&poses[k], "pose source")
    })?;
    Ok(())
}

/// One result to make: its name (the output is `{name}.obj`) and the pose source's origin,
/// for messages.
struct Job {
    name: String,
    origin: PathBuf,
}

/// Transfers the pose `pose(k)` of each job onto the transferer's shape into
/// `out/{name}.obj`, written atomically; with `skip_existing`, results already there are kept
/// (and partial files a killed run left are removed first). Returns each job's output path.
fn transfer_each(
    transferer: &mut Transferer,
    jobs: &[Job],
    out: &Path,
    skip_existing: bool,
    pose: impl Fn(usize) -> Result<PoseSource>,
) -> Result<Vec<PathBuf>> {
    let removed = iep_geom::fs::remove_partial_files(out)?;
    if removed > 0 {
        eprintln!(
            "{}: removed {removed} partial files a killed run left",
            out.display()
        );
    }
    let paths: Vec<PathBuf> = jobs
        .iter()
        .map(|j| out.join(format!("{}.obj", j.name)))
        .collect();
    let todo: Vec<usize> = (0..jobs.len())
        .filter(|&k| !(skip_existing && paths[k].exists()))
        .collect();
    if todo.len() < jobs.len() {
        eprintln!(
            "{} results exist already, {} to go",
            jobs.len() - todo.len(),
            todo.len()
        );
    }
    let bar = progress(todo.len());
    for k in todo {
        bar.set_message(jobs[k].name.clone());
        let result = transferer.transfer(&pose(k)?, &jobs[k].origin)?;
        write(&paths[k], &result)?;
        bar.inc(1);
    }
    bar.finish_with_message(format!("{} meshes in {}", jobs.len(), out.display()));
    Ok(paths)
}

fn retarget(
    how: &HowArgs,
    motion: &str,
    shape_path: &Path,
    out: &Path,
    glb: Option<&Path>,
    fps: f32,
    skip_existing: bool,
) -> Result<()> {
    let motion = iep_geom::Sequence::open(motion).context("reading the motion")?;
    let mut transferer = Transferer::new(how, read(shape_path, "shape source")?);
    let jobs: Vec<Job> = motion
        .names()
        .iter()
        .map(|name| Job {
            name: name.clone(),
            origin: PathBuf::from(format!("{}, frame {name}", motion.source())),
        })
        .collect();
    let paths = transfer_each(&mut transferer, &jobs, out, skip_existing, |k| {
        Ok(PoseSource::Mesh(motion.frames()[k].clone()))
    })?;
    if let Some(glb) = glb {
        let frames = paths
            .iter()
            .map(|p| read(p, "retargeted frame"))
            .collect::<Result<Vec<_>>>()?;
        iep_geom::io::write_motion_glb(glb, &frames, motion.names(), fps)?;
        eprintln!(
            "{}: {} frames at {fps} a second",
            glb.display(),
            frames.len()
        );
    }
    Ok(())
}

fn interpolate(
    model: &Model,
    from: &Path,
    to: &Path,
    shape: &Path,
    steps: usize,
    out: &Path,
) -> Result<()> {
    if steps < 2 {
        bail!("--steps must be at least 2 (both ends), got {steps}");
    }
    let a = PoseSource::read(from, "first pose source")?.code(model)?;
    let b = PoseSource::read(to, "last pose source")?.code(model)?;
    let shape = read(shape, "shape source")?;
    let bar = progress(steps);
    for i in 0..steps {
        let t = i as f32 / (steps - 1) as f32;
        let mesh = model.decode(&a.lerp(&b, t), &shape)?;
        write(&out.join(format!("step_{i:03}.obj")), &mesh)?;
        bar.inc(1);
    }
    bar.finish_with_message(format!("{steps} meshes in {}", out.display()));
    Ok(())
}

fn swap(model: &Model, a_path: &Path, b_path: &Path, out: &Path) -> Result<()> {
    let (a, b) = (read(a_path, "first mesh")?, read(b_path, "second mesh")?);
    let stem = |p: &Path| {
        p.file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned()
    };
    let (sa, sb) = (stem(a_path), stem(b_path));
    let results = model.transfer_batch(&[&b, &a], &[&a, &b])?;
    write(&out.join(format!("{sa}_in_pose_of_{sb}.obj")), &results[0])?;
    write(&out.join(format!("{sb}_in_pose_of_{sa}.obj")), &results[1])?;
    Ok(())
}
