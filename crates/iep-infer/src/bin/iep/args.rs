//! `iep`'s arguments: the commands and the options every command shares.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use iep_geom::{Axes, Axis, Mesh};
use iep_infer::{Device, Method, ModelSource, Pipeline, Settings};

#[derive(Parser)]
#[command(
    name = "iep",
    version,
    about = "Pose transfer between triangle meshes (IEP-GAN)"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

/// Which model, on which device.
#[derive(clap::Args)]
pub(crate) struct ModelArgs {
    /// The TorchScript model (default: the bundled model.pt, in assets/ beside the executable
    /// or above it, else in ./assets/).
    #[arg(long)]
    model: Option<PathBuf>,
    /// cpu, cuda, cuda:N or best.
    #[arg(long, default_value = "best")]
    device: Device,
    /// The meshes' up (+x, -x, +y, -y, +z, -z) for the model; by default each mesh's is
    /// detected from its body (docs/USAGE.md, "Frames").
    #[arg(long, allow_hyphen_values = true)]
    up: Option<Axis>,
    /// The way the meshes' bodies face, as --up; detected by default.
    #[arg(long, allow_hyphen_values = true)]
    front: Option<Axis>,
}

impl ModelArgs {
    /// The pipeline onto `shape` with these and the other options.
    pub(crate) fn pipeline(
        &self,
        shape: Mesh,
        method: Method,
        refine: bool,
        fit: bool,
        register: bool,
    ) -> anyhow::Result<Pipeline> {
        let model = self
            .model
            .clone()
            .map_or(ModelSource::Bundled, ModelSource::File);
        let axes = Axes {
            up: self.up,
            front: self.front,
        };
        axes.check().context("--up and --front")?;
        Ok(Pipeline::new(
            shape,
            Settings {
                method,
                refine,
                fit,
                register,
                model,
                device: self.device,
                axes,
            },
        ))
    }
}

/// How a pose is put on a body (`transfer`, `retarget`, `swap`).
#[derive(clap::Args)]
pub(crate) struct HowArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// geometric: through vertex correspondence (the meshes must share faces; no model);
    /// model: the learned model (any two meshes); auto: geometric where the faces are
    /// shared, the model otherwise.
    #[arg(long, default_value_t = Method::Auto)]
    method: Method,
    /// Keep the model's raw result: by default it is refined by the geometric transfer onto
    /// the shape source (its own edges, the result's pose).
    #[arg(long)]
    no_refine: bool,
    /// Decode the pose source's code as the encoder reads it: by default the code is first
    /// fitted to the pose source's surface, a few dozen gradient steps through the generator
    /// (docs/USAGE.md, "The pose-code fit").
    #[arg(long)]
    no_fit: bool,
    /// Keep the refined result: by default it is then registered onto the pose source's
    /// surface (b as the rest shape) and refined again (docs/USAGE.md, "Registration").
    #[arg(long)]
    no_register: bool,
}

impl HowArgs {
    /// The pipeline onto `shape` these options ask for.
    pub(crate) fn pipeline(&self, shape: Mesh) -> anyhow::Result<Pipeline> {
        self.model.pipeline(
            shape,
            self.method,
            !self.no_refine,
            !self.no_fit,
            !self.no_register,
        )
    }
}

#[derive(Subcommand)]
pub(crate) enum Command {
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
        /// The motion: a folder of meshes in name order, FILE.hdf5:KEY (a DFAUST entry, e.g.
        /// registrations_m.hdf5:50002_running_on_spot), or FILE.glb, FILE.glb:CLIP (a glTF
        /// animation, the first where none is named).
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
        /// Frames a second: a glTF motion is sampled at this rate (by default its own), and
        /// the glTF file written plays at it (by default the motion's own, else 30).
        #[arg(long)]
        fps: Option<f32>,
        /// Leave frames that already exist as they are (each was written whole, atomically),
        /// so that an interrupted run finishes the rest.
        #[arg(long)]
        skip_existing: bool,
        /// Put every frame through the whole path: by default, where the model runs, only the
        /// first does, and the others follow it through the correspondence its result gives,
        /// at the geometric transfer's speed (docs/USAGE.md, "Motion retargeting").
        #[arg(long)]
        per_frame: bool,
    },
    /// Walk the pose code from --from's to --to's on the body of --shape (the model; refined
    /// as `transfer` refines).
    Interpolate {
        #[command(flatten)]
        how: ModelOnly,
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
        how: HowArgs,
        a: PathBuf,
        b: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

/// `interpolate`'s options: those of [`HowArgs`] but the method, which is the model's.
#[derive(clap::Args)]
pub(crate) struct ModelOnly {
    #[command(flatten)]
    model: ModelArgs,
    /// Keep the model's raw results instead of refining them onto the shape source.
    #[arg(long)]
    no_refine: bool,
}

impl ModelOnly {
    /// The pipeline onto `shape` with the model (decoding in-between codes: no pose source
    /// to register onto).
    pub(crate) fn pipeline(&self, shape: Mesh) -> anyhow::Result<Pipeline> {
        self.model
            .pipeline(shape, Method::Model, !self.no_refine, false, false)
    }
}
