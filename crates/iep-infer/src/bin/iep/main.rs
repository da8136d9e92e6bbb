//! `iep`: pose transfer from the command line.
//!
//! ```text
//! iep info MODEL [--json]
//! iep transfer --pose A.obj --shape B.obj --out C.obj [--method geometric|model|auto] [--model M]
//! iep transfer --pose DIR --shape B.obj --out DIR
//! iep retarget --motion DIR|FILE.hdf5:KEY|FILE.glb[:CLIP] --shape B.obj --out DIR [--glb motion.glb]
//! iep interpolate [--model M] --from A --to B --shape S --steps N --out DIR
//! iep swap [--method …] A B --out DIR
//! ```
//!
//! Meshes are OBJ or PLY by extension (a glTF scene, `.glb`, is read at rest); every output is
//! written atomically. Every command puts
//! poses on bodies through iep-infer's [`iep_infer::Pipeline`]: the default method, `auto`, uses the
//! geometric transfer through vertex correspondence (iep-geom's ARAP, no model needed) where
//! pose and shape source share their faces, and the model where they do not, its result
//! refined onto the shape source. A pose source may be a point set (a PLY without faces, an
//! OBJ of `v` lines): the model reads its pose.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Parser;
use iep_geom::Mesh;
use iep_infer::{Batch, Job, Model, PoseSource, Retarget, Written};
use indicatif::{ProgressBar, ProgressStyle};

use args::{Cli, Command, HowArgs, ModelOnly};

mod args;

fn main() -> Result<()> {
    let command = Cli::parse().command;
    iep_geom::keep_freed_memory();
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
            per_frame,
        } => retarget(
            &how,
            &motion,
            &shape,
            &out,
            Output {
                glb: glb.as_deref(),
                fps,
                skip_existing,
            },
            per_frame,
        ),
        Command::Interpolate {
            how,
            from,
            to,
            shape,
            steps,
            out,
        } => interpolate(&how, &from, &to, &shape, steps, &out),
        Command::Swap { how, a, b, out } => swap(&how, &a, &b, &out),
    }
}

fn read(path: &Path, role: &str) -> Result<Mesh> {
    iep_geom::load_mesh(path).with_context(|| format!("reading the {role}"))
}

fn read_pose(path: &Path, role: &str) -> Result<PoseSource> {
    PoseSource::read(path).with_context(|| format!("reading the {role}"))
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

fn transfer(
    how: &HowArgs,
    pose: &Path,
    shape_path: &Path,
    out: &Path,
    skip_existing: bool,
) -> Result<()> {
    let mut pipeline = how.pipeline(read(shape_path, "shape source")?)?;
    if !pose.is_dir() {
        let source = read_pose(pose, "pose source")?;
        let result = pipeline
            .transfer(&source)
            .with_context(|| format!("{}", pose.display()))?;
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
            origin: path.display().to_string(),
        })
        .collect();
    let batch = Batch {
        out,
        skip_existing,
        glb: None,
    };
    transfer_each(&jobs, batch, |k| {
        Ok(pipeline.transfer(&read_pose(&poses[k], "pose source")?)?)
    })?;
    Ok(())
}

/// The batch of `jobs`, each result made by `make(k)`, behind a progress bar.
fn transfer_each(
    jobs: &[Job],
    batch: Batch,
    mut make: impl FnMut(usize) -> Result<Mesh>,
) -> Result<Written> {
    let bar = progress(jobs.len());
    let written = batch.write(
        jobs,
        |k| -> Result<Mesh> {
            bar.set_message(jobs[k].name.clone());
            make(k).context(jobs[k].origin.clone())
        },
        |done, todo| {
            bar.set_length(todo as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_with_message(format!("{} meshes in {}", jobs.len(), batch.out.display()));
    if written.removed > 0 {
        eprintln!(
            "{}: removed {} partial files a killed run left",
            batch.out.display(),
            written.removed
        );
    }
    if written.kept > 0 {
        eprintln!(
            "{} results existed already and were kept, {} made",
            written.kept,
            jobs.len() - written.kept
        );
    }
    Ok(written)
}

/// Where and how `retarget` writes the motion.
struct Output<'a> {
    glb: Option<&'a Path>,
    /// The motion's sampling and the glTF file's rate, where given.
    fps: Option<f32>,
    skip_existing: bool,
}

/// Every frame of `motion` on the shape source: the frame posed most like it (the anchor)
/// through the pipeline's whole path, the others through the correspondence it gives
/// ([`Retarget`]), or each through the whole path with `per_frame`.
fn retarget(
    how: &HowArgs,
    motion: &str,
    shape_path: &Path,
    out: &Path,
    output: Output,
    per_frame: bool,
) -> Result<()> {
    let motion = iep_geom::Sequence::open_at(motion, output.fps).context("reading the motion")?;
    let fps = output.fps.or(motion.fps()).unwrap_or(30.0);
    let mut pipeline = how.pipeline(read(shape_path, "shape source")?)?;
    let jobs: Vec<Job> = motion
        .names()
        .iter()
        .map(|name| Job {
            name: name.clone(),
            origin: format!("{}, frame {name}", motion.source()),
        })
        .collect();
    let batch = Batch {
        out,
        skip_existing: output.skip_existing,
        glb: output.glb.map(|g| (g, fps)),
    };
    let frames = motion.frames();
    let anchor = if per_frame {
        0
    } else {
        pipeline.anchor_frame(frames)?
    };
    let mut follow = Retarget::new(anchor, frames[anchor].clone());
    transfer_each(&jobs, batch, |k| {
        Ok(if per_frame {
            pipeline.transfer(&PoseSource::from(frames[k].clone()))?
        } else {
            follow.frame(&mut pipeline, k, &frames[k])?
        })
    })?;
    if let Some(glb) = output.glb {
        eprintln!("{}: {} frames at {fps} a second", glb.display(), jobs.len());
    }
    Ok(())
}

fn interpolate(
    how: &ModelOnly,
    from: &Path,
    to: &Path,
    shape: &Path,
    steps: usize,
    out: &Path,
) -> Result<()> {
    if steps < 2 {
        bail!("--steps must be at least 2 (both ends), got {steps}");
    }
    let shape = read(shape, "shape source")?;
    let mut pipeline = how.pipeline(shape)?;
    let a = pipeline.encode(&read_pose(from, "first pose source")?)?;
    let b = pipeline.encode(&read_pose(to, "last pose source")?)?;
    let bar = progress(steps);
    for i in 0..steps {
        let t = i as f32 / (steps - 1) as f32;
        let mesh = pipeline.decode(&a.lerp(&b, t))?;
        write(&out.join(format!("step_{i:03}.obj")), &mesh)?;
        bar.inc(1);
    }
    bar.finish_with_message(format!("{steps} meshes in {}", out.display()));
    Ok(())
}

/// Both identity swaps, each through the pipeline onto its body.
fn swap(how: &HowArgs, a_path: &Path, b_path: &Path, out: &Path) -> Result<()> {
    let (a, b) = (read(a_path, "first mesh")?, read(b_path, "second mesh")?);
    let stem = |p: &Path| {
        p.file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned()
    };
    let (sa, sb) = (stem(a_path), stem(b_path));
    let mut onto_a = how.pipeline(a.clone())?;
    let a_in_b = onto_a.transfer(&PoseSource::from(b.clone()))?;
    let b_in_a = onto_a.onto(b).transfer(&PoseSource::from(a))?;
    write(&out.join(format!("{sa}_in_pose_of_{sb}.obj")), &a_in_b)?;
    write(&out.join(format!("{sb}_in_pose_of_{sa}.obj")), &b_in_a)?;
    Ok(())
}
