//! `iep-viewer [a.obj b.obj]`: the pose source, the shape source and the transferred mesh side
//! by side, with the method selector (geometric where a and b share faces, or the model) and
//! live pose sliders. `--screenshot out.png` renders one frame offscreen
//! instead (no window; any wgpu adapter, software included); with `--motion`,
//! `--screenshot out.gif` renders every frame of the motion into an animated GIF.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Parser;
use iep_geom::{Axes, Axis, Sequence};
use iep_infer::{Device, Method, Model, Route, bundled};
use iep_viewer::app::{Options, ViewerApp};
use iep_viewer::camera::OrbitCamera;
use iep_viewer::controls::Controls;
use iep_viewer::inference::{pipeline, result_for};
use iep_viewer::offscreen::Offscreen;
use iep_viewer::role::{PerRole, Role};
use iep_viewer::scene::{ColourMap, Loaded, Scene};

#[derive(Parser, Debug)]
#[command(version, about)]
struct Cli {
    /// The pose source (OBJ or PLY); default: the bundled a.obj (in assets/ beside the
    /// executable or above it, else in ./assets/).
    pose: Option<PathBuf>,
    /// The shape source (OBJ or PLY); default: the bundled b.obj.
    shape: Option<PathBuf>,
    /// Play a motion as the pose source: a folder of OBJ/PLY frames in name order, or
    /// FILE.hdf5:KEY (a DFAUST entry); `python -m iep_train.data motion` writes a sample.
    /// With --screenshot, every frame goes into an animated GIF.
    #[arg(long, value_name = "DIR|FILE.hdf5:KEY")]
    motion: Option<String>,
    /// The TorchScript model; default: the bundled model.pt when there is one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Show the meshes without any model (the geometric method still works where a and b
    /// share faces).
    #[arg(long, conflicts_with = "model")]
    no_model: bool,
    /// geometric (a and b must share faces), model, or auto: geometric where they share
    /// faces, the model otherwise.
    #[arg(long, default_value_t = Method::Auto)]
    method: Method,
    /// Show the model's raw results, not refined by the geometric transfer onto b.
    #[arg(long)]
    no_refine: bool,
    /// Where inference runs: cpu, cuda, cuda:N or best.
    #[arg(long, default_value = "best")]
    device: Device,
    /// The meshes' up (+x, -x, +y, -y, +z, -z), for the model and the camera; by default each
    /// mesh's is detected from its body.
    #[arg(long, allow_hyphen_values = true)]
    up: Option<Axis>,
    /// The way the meshes' bodies face, as --up; detected by default.
    #[arg(long, allow_hyphen_values = true)]
    front: Option<Axis>,
    /// Render one frame of the three views offscreen into this PNG and exit; with --motion,
    /// every frame of the motion into this GIF.
    #[arg(long, value_name = "PNG|GIF")]
    screenshot: Option<PathBuf>,
    /// With --screenshot and --motion: the GIF's frames a second.
    #[arg(long, default_value_t = 12.0, value_parser = parse_fps)]
    fps: f32,
    /// With --screenshot: each view's size in pixels.
    #[arg(long, default_value = "400x600", value_parser = parse_size)]
    view_size: (u32, u32),
    /// With --screenshot: the pose blend (0: b's own pose, 1: a's; the pose codes with the
    /// model, the rotations with the geometric method).
    #[arg(long, default_value_t = 1.0)]
    blend: f32,
    /// With --screenshot: a view's colour map, VIEW=MAP with VIEW one of pose, shape, result
    /// and MAP one of plain, displacement, ranking, patches, geodesic (repeatable).
    #[arg(long = "map", value_name = "VIEW=MAP", value_parser = parse_map)]
    maps: Vec<(Role, ColourMap)>,
    /// With --screenshot: draw the wireframe.
    #[arg(long)]
    wireframe: bool,
    /// Open the window, save a PNG of the whole window once the result is shown, and close.
    #[arg(long, value_name = "PNG", conflicts_with = "screenshot")]
    window_screenshot: Option<PathBuf>,
    /// Open the window, move the blend slider every frame for SECONDS once the result is
    /// shown, print the requests sent and answered and the memory at start and end, and close
    /// (scripts/soak.sh).
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds,
          conflicts_with_all = ["screenshot", "window_screenshot"])]
    soak: Option<Duration>,
}

impl Cli {
    /// The meshes' axes as the options give them.
    fn axes(&self) -> Axes {
        Axes {
            up: self.up,
            front: self.front,
        }
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or("expected WIDTHxHEIGHT, e.g. 400x600")?;
    let parse = |v: &str| {
        v.parse::<u32>()
            .ok()
            .filter(|n| (16..=8192).contains(n))
            .ok_or(format!("{v:?}: expected a size from 16 to 8192 pixels"))
    };
    Ok((parse(w)?, parse(h)?))
}

fn parse_seconds(s: &str) -> Result<Duration, String> {
    s.parse::<f64>()
        .ok()
        .filter(|t| (0.0..=86400.0).contains(t))
        .map(Duration::from_secs_f64)
        .ok_or(format!("{s:?}: expected seconds from 0 to 86400"))
}

fn parse_fps(s: &str) -> Result<f32, String> {
    s.parse::<f32>()
        .ok()
        .filter(|f| (1.0..=100.0).contains(f))
        .ok_or(format!("{s:?}: expected frames a second from 1 to 100"))
}

fn parse_map(s: &str) -> Result<(Role, ColourMap), String> {
    let (view, map) = s
        .split_once('=')
        .ok_or("expected VIEW=MAP, e.g. result=displacement")?;
    let role = match view {
        "pose" | "a" => Role::Pose,
        "shape" | "b" => Role::Shape,
        "result" => Role::Result,
        other => return Err(format!("{other:?}: views are pose, shape, result")),
    };
    let map = match map {
        "plain" => ColourMap::Plain,
        "displacement" => ColourMap::Displacement,
        "ranking" => ColourMap::Ranking,
        "patches" => ColourMap::Patches,
        "geodesic" => ColourMap::GeodesicDistortion,
        other => {
            return Err(format!(
                "{other:?}: maps are plain, displacement, ranking, patches, geodesic"
            ));
        }
    };
    Ok((role, map))
}

fn main() -> Result<()> {
    iep_geom::keep_freed_memory();
    let cli = Cli::parse();
    cli.axes().check().context("--up and --front")?;
    // With --motion the one mesh named is the shape source.
    let (pose, shape) = match (&cli.motion, &cli.pose, &cli.shape) {
        (Some(_), Some(_), Some(_)) => {
            bail!("with --motion, name only the shape source (the motion is the pose source)")
        }
        (Some(_), one, None) => (bundled("a.obj")?, one.clone()),
        (_, Some(pose), shape) => (pose.clone(), shape.clone()),
        (_, None, shape) => (bundled("a.obj")?, shape.clone()),
    };
    let shape = match shape {
        Some(shape) => shape,
        None => bundled("b.obj")?,
    };
    let model = match (&cli.model, cli.no_model) {
        (Some(m), _) => Some(m.clone()),
        (None, true) => None,
        (None, false) => bundled("model.pt").ok(),
    };
    if let Some(out) = &cli.screenshot {
        return screenshot(&cli, &pose, &shape, model.as_deref(), out);
    }
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        bail!(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): run the window under \
             `xvfb-run -a`, or render the three views offscreen with `--screenshot out.png`"
        );
    }
    let options = Options {
        pose,
        motion: cli.motion.clone(),
        shape,
        model,
        method: cli.method,
        refine: !cli.no_refine,
        device: cli.device,
        axes: cli.axes(),
        window_screenshot: cli.window_screenshot,
        soak: cli.soak,
    };
    let native = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_title("iep viewer")
            .with_inner_size([1400.0, 720.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let mut failure = None;
    eframe::run_native(
        "iep viewer",
        native,
        Box::new(|cc| match ViewerApp::new(cc, options) {
            Ok(app) => Ok(Box::new(app)),
            Err(e) => {
                failure = Some(e.to_string());
                Err(e.into())
            }
        }),
    )
    .map_err(|e| anyhow::anyhow!("{}", failure.unwrap_or_else(|| e.to_string())))
}

/// `--screenshot`: the same scene, transfer and renderer as the window, no window: one frame
/// into a PNG, or with `--motion` every frame of the motion into a GIF, seen by one camera.
fn screenshot(
    cli: &Cli,
    pose: &Path,
    shape: &Path,
    model: Option<&Path>,
    out: &Path,
) -> Result<()> {
    let gif = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gif"));
    let poses = match &cli.motion {
        Some(_) if !gif => bail!(
            "{}: with --motion, --screenshot writes an animated GIF: name a .gif file",
            out.display()
        ),
        Some(spec) => {
            let sequence = Sequence::open(spec)?;
            (0..sequence.len())
                .map(|k| Loaded::frame(&sequence, k))
                .collect()
        }
        None => vec![Loaded::read(pose)?],
    };
    let shape = Loaded::read(shape)?;
    let scene = |pose: &Loaded| Scene {
        pose: pose.clone(),
        shape: shape.clone(),
        result: None,
    };
    let route = scene(&poses[0]).route(cli.method)?;
    // A model named on the command line is checked even where the geometric method makes the
    // picture: a broken file is an error, not silently ignored.
    let model = match (model, route == Route::Model || cli.model.is_some()) {
        (Some(path), true) => Some(Arc::new(Model::load(path, cli.device)?)),
        _ => None,
    };
    if route == Route::Model && model.is_none() {
        eprintln!("no model (no bundled model.pt): the result view stays empty");
    }
    let has_model = model.is_some();
    // b's factorisations are shared by every frame.
    let mut pipeline = pipeline(shape.mesh.clone(), model, !cli.no_refine, cli.axes());
    let controls = Controls {
        blend: cli.blend,
        ..Controls::reset(0)
    };
    let scenes = poses
        .iter()
        .map(|pose| {
            // With the model asked for and none there, the result view stays empty.
            let result = match (route, has_model) {
                (Route::Model, false) => None,
                _ => Some(result_for(&mut pipeline, &pose.mesh, route, &controls)?),
            };
            Ok(Scene {
                result: result.map(Arc::new),
                ..scene(pose)
            })
        })
        .collect::<Result<Vec<Scene>>>()?;
    let mut maps = PerRole::<ColourMap>::default();
    for (role, map) in &cli.maps {
        maps[*role] = *map;
    }
    for (role, &map) in maps.iter() {
        if let Some(note) = scenes[0].colouring(map, role).note {
            eprintln!("{}: {note}", role.title());
        }
    }
    let (w, h) = cli.view_size;
    let mut offscreen = Offscreen::new(w, h).context("setting up offscreen rendering")?;
    // One camera for every frame, standing in b's frame, framing all of them.
    let aspect = w as f32 / h as f32;
    let turn = scenes[0].camera(cli.axes(), aspect).turn;
    let (min, max) = scenes
        .iter()
        .map(|s| s.bounds_in(turn, cli.axes()))
        .reduce(|(lo, hi), (a, b)| (lo.min(a), hi.max(b)))
        .expect("a motion has at least one frame");
    let camera = OrbitCamera::fit_turned(turn, min, max, aspect);
    let images = scenes
        .iter()
        .map(|scene| {
            offscreen.set_scene(scene, maps, cli.axes());
            let image = offscreen.render(&camera, cli.wireframe)?;
            if image.width() != 3 * w {
                bail!(
                    "rendered {}×{} instead of {}×{h}",
                    image.width(),
                    image.height(),
                    3 * w
                );
            }
            Ok(image)
        })
        .collect::<Result<Vec<_>>>()?;
    if cli.motion.is_some() {
        iep_viewer::save_gif(out, &images, cli.fps)?;
    } else {
        iep_viewer::save_png(out, &images[0])?;
    }
    eprintln!(
        "{}: {} frame(s) of {}×{} ({})",
        out.display(),
        images.len(),
        3 * w,
        h,
        offscreen.adapter.name
    );
    Ok(())
}
