//! `iep`: pose transfer from the command line.
//!
//! ```text
//! iep info MODEL [--json]
//! iep transfer --model M --pose A.obj --shape B.obj --out C.obj   # or --pose DIR --out DIR
//! iep interpolate --model M --from A --to B --shape S --steps N --out DIR
//! iep swap --model M A B --out DIR
//! ```
//!
//! Meshes are OBJ or PLY by extension; every output is written atomically.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use iep_geom::Mesh;
use iep_infer::{Device, Model};
use indicatif::{ProgressBar, ProgressStyle};

/// The bundled model, once one is trained (issue 5).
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
        model: ModelArgs,
        /// The pose source, or a folder of pose sources.
        #[arg(long)]
        pose: PathBuf,
        /// The shape source.
        #[arg(long)]
        shape: PathBuf,
        /// The result (a folder when --pose is one).
        #[arg(long)]
        out: PathBuf,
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
            model,
            pose,
            shape,
            out,
        } => transfer(&load_model(&model)?, &pose, &shape, &out),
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

fn transfer(model: &Model, pose: &Path, shape_path: &Path, out: &Path) -> Result<()> {
    let shape = read(shape_path, "shape source")?;
    if !pose.is_dir() {
        let result = model.transfer(&read(pose, "pose source")?, &shape)?;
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
    let bar = progress(poses.len());
    for path in &poses {
        bar.set_message(
            path.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
        );
        let result = model.transfer(&read(path, "pose source")?, &shape)?;
        let name = path.file_stem().unwrap_or_default().to_string_lossy();
        write(&out.join(format!("{name}.obj")), &result)?;
        bar.inc(1);
    }
    bar.finish_with_message(format!("{} meshes in {}", poses.len(), out.display()));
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
    let a = model.encode_pose(&read(from, "first pose source")?)?;
    let b = model.encode_pose(&read(to, "last pose source")?)?;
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
