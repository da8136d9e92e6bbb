//! The offscreen renderer on the pixels: each view holds a lit mesh, moving the pose slider
//! changes the result view (and only it), the geometric method shows b in a's pose, colour maps
//! colour, and `--screenshot` writes the same kind of picture.

mod common;

use std::process::Command;
use std::sync::Arc;

use common::{
    assert_lit_mesh, assert_registered_alike, asset, changed_fraction, coverage, furthest, model,
    view,
};
use iep_geom::{Axes, Mesh};
use iep_infer::{Device, Method, Model, ModelSource, Pipeline, PoseSource, Route, Settings};
use iep_viewer::camera::OrbitCamera;
use iep_viewer::controls::Controls;
use iep_viewer::inference::{pipeline, result_for};
use iep_viewer::offscreen::Offscreen;
use iep_viewer::render::BACKGROUND;
use iep_viewer::role::{PerRole, Role};
use iep_viewer::scene::{ColourMap, Loaded, Scene};
use image::codecs::gif::GifDecoder;
use image::{AnimationDecoder, RgbaImage};

const W: u32 = 200;
const H: u32 = 300;

fn scene() -> Scene {
    Scene {
        pose: Loaded::read(&asset("a.obj")).unwrap(),
        shape: Loaded::read(&asset("b.obj")).unwrap(),
        result: None,
    }
}

#[test]
fn three_lit_views_and_the_pose_slider_moves_only_the_result() {
    let mut scene = scene();
    let model = Arc::new(Model::load(model(), Device::Cpu).unwrap());
    let mut raw = pipeline(
        scene.shape.mesh.clone(),
        Some(model.clone()),
        false,
        Default::default(),
    );
    let codes = raw.codes(&scene.pose.mesh).unwrap();
    let pca = &model.metadata().pose_pca;
    let mut offscreen = Offscreen::new(W, H).unwrap();
    let (min, max) = scene.bounds(Default::default());
    let camera = OrbitCamera::fit(min, max, W as f32 / H as f32);

    let mut frames = Vec::new();
    for blend in [1.0, -0.5] {
        let controls = Controls {
            blend,
            ..Controls::reset(0)
        };
        let code = controls.code(&codes.pose, &codes.shape, pca);
        scene.result = Some(Arc::new(raw.decode(&code).unwrap()));
        offscreen.set_scene(&scene, PerRole::default(), Default::default());
        let image = offscreen.render(&camera, false).unwrap();
        assert_eq!(image.dimensions(), (3 * W, H));
        for (i, role) in Role::ALL.iter().enumerate() {
            assert_lit_mesh(
                &coverage(&image, i as u32 * W, (i as u32 + 1) * W, BACKGROUND),
                role.title(),
            );
        }
        frames.push(image);
    }
    let (first, second) = (&frames[0], &frames[1]);
    assert_eq!(changed_fraction(&view(first, 0), &view(second, 0)), 0.0);
    assert_eq!(changed_fraction(&view(first, 1), &view(second, 1)), 0.0);
    let moved = changed_fraction(&view(first, 2), &view(second, 2));
    assert!(moved > 0.01, "the result view barely changed: {moved}");
}

/// The pixels of a view that are mesh rather than background.
fn silhouette(view: &RgbaImage) -> Vec<bool> {
    view.pixels()
        .map(|p| {
            p.0[..3]
                .iter()
                .zip(BACKGROUND)
                .any(|(a, b)| a.abs_diff(b) > 3)
        })
        .collect()
}

/// Intersection over union of two silhouettes.
fn overlap(a: &[bool], b: &[bool]) -> f64 {
    let both = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let either = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    both as f64 / either.max(1) as f64
}

#[test]
fn the_geometric_method_shows_b_in_the_pose_of_a_without_a_model() {
    let mut scene = scene();
    assert_eq!(scene.route(Method::Auto).unwrap(), Route::Geometric);
    let mut onto_b = pipeline(scene.shape.mesh.clone(), None, true, Default::default());
    let pose = scene.pose.mesh.clone();
    let mut blend = move |blend: f32| {
        let controls = Controls {
            blend,
            ..Controls::reset(0)
        };
        result_for(&mut onto_b, &pose, Route::Geometric, &controls).unwrap()
    };
    // At 1 it is the correspondence transfer itself.
    let full = blend(1.0);
    let direct = iep_geom::correspondence_transfer(
        &scene.pose.mesh,
        &scene.shape.mesh,
        &iep_geom::TransferOptions::default(),
    )
    .unwrap();
    let gap = full
        .positions()
        .iter()
        .zip(direct.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0f32, f32::max);
    assert!(gap < 1e-5, "{gap}");

    let mut offscreen = Offscreen::new(W, H).unwrap();
    let mut render = |scene: &mut Scene, t: f32| {
        scene.result = Some(Arc::new(blend(t)));
        let (min, max) = scene.bounds(Default::default());
        let camera = OrbitCamera::fit(min, max, W as f32 / H as f32);
        offscreen.set_scene(scene, PerRole::default(), Default::default());
        offscreen.render(&camera, false).unwrap()
    };
    let image = render(&mut scene, 1.0);
    let [pose, shape, result] = [0, 1, 2].map(|i| silhouette(&view(&image, i)));
    let (like_pose, like_shape) = (overlap(&result, &pose), overlap(&result, &shape));
    // a kicks sideways, b stands: the result's outline is a's far more than b's.
    assert!(
        like_pose > 0.8 && like_pose > like_shape + 0.1,
        "overlap with a {like_pose:.2}, with b {like_shape:.2}"
    );
    // At blend 0 the result is b as it is.
    let image = render(&mut scene, 0.0);
    assert!(changed_fraction(&view(&image, 1), &view(&image, 2)) < 0.002);
}

#[test]
fn refining_the_models_result_restores_the_body_of_b() {
    let scene = scene();
    let model = Arc::new(Model::load(model(), Device::Cpu).unwrap());
    let onto_b = |refine| {
        pipeline(
            scene.shape.mesh.clone(),
            Some(model.clone()),
            refine,
            Default::default(),
        )
    };
    let codes = onto_b(false).codes(&scene.pose.mesh).unwrap();
    let raw = onto_b(false).decode(&codes.pose).unwrap();
    let refined = onto_b(true).decode(&codes.pose).unwrap();
    let edges = |m: &Mesh| iep_geom::edge_length_error(m, &scene.shape.mesh).unwrap();
    assert!(
        edges(&refined) < 0.5 * edges(&raw),
        "edge-length error {} raw, {} refined",
        edges(&raw),
        edges(&refined)
    );
}

#[test]
fn the_models_result_at_rest_is_the_command_lines_and_moving_a_control_leaves_the_registration() {
    let scene = scene();
    let (a, b) = (&scene.pose.mesh, &scene.shape.mesh);
    let model = Arc::new(Model::load(model(), Device::Cpu).unwrap());
    let mut viewer = pipeline(b.clone(), Some(model.clone()), true, Default::default());
    let at_rest = result_for(&mut viewer, a, Route::Model, &Controls::reset(0)).unwrap();
    // What `iep transfer --method model` gives: encoded, fitted, refined and registered.
    let settings = Settings {
        method: Method::Model,
        model: ModelSource::Loaded(model.clone()),
        device: Device::Cpu,
        ..Settings::default()
    };
    let cli = Pipeline::new(b.clone(), settings)
        .transfer(&PoseSource::from(a.clone()))
        .unwrap();
    assert_registered_alike(&at_rest, &cli, "the command line's");
    // Not the network's code decoded and refined, which is what the viewer showed before.
    let codes = viewer.codes(a).unwrap();
    let unfitted = viewer.decode(&codes.pose).unwrap();
    let fit_moved = furthest(&at_rest, &unfitted);
    assert!(fit_moved > 2e-2, "the fit moved it by {fit_moved} m");
    // A control moved off rest decodes the moved code without the registration: the blend
    // at 0.999 lands within millimetres of the fitted code's unregistered decode, which the
    // registration moves by centimetres.
    let fitted = viewer
        .fit(&codes.pose, &PoseSource::from(a.clone()))
        .unwrap();
    let decoded = viewer.decode(&fitted).unwrap();
    let nearly = Controls {
        blend: 0.999,
        ..Controls::reset(0)
    };
    let moved = result_for(&mut viewer, a, Route::Model, &nearly).unwrap();
    let off_decoded = furthest(&moved, &decoded);
    assert!(
        off_decoded < 5e-3,
        "{off_decoded} m off the unregistered decode"
    );
    let registered = furthest(&at_rest, &decoded);
    assert!(
        registered > 1e-2,
        "the registration moved it by {registered} m"
    );
}

#[test]
fn a_mesh_of_the_same_vertex_count_and_other_faces_is_drawn_with_its_own_faces() {
    // Two meshes on one set of vertices: the sphere, and its upper half's faces only (another
    // body model of 6,890 vertices, dropped on a view, is the case met in use).
    let sphere = iep_geom::primitives::icosphere(3);
    let upper: Vec<[u32; 3]> = sphere
        .faces()
        .iter()
        .copied()
        .filter(|f| f.iter().all(|&v| sphere.positions()[v as usize].z > -0.2))
        .collect();
    let half = Mesh::new(sphere.positions().to_vec(), upper).unwrap();
    assert_eq!(half.vertex_count(), sphere.vertex_count());
    let loaded = |mesh: &Mesh| Loaded {
        mesh: Arc::new(mesh.clone()),
        path: "test".into(),
    };
    let scene = |mesh| Scene {
        pose: loaded(mesh),
        shape: loaded(mesh),
        result: None,
    };
    let (min, max) = scene(&sphere).bounds(Default::default());
    let camera = OrbitCamera::fit(min, max, W as f32 / H as f32);
    let mut reused = Offscreen::new(W, H).unwrap();
    reused.set_scene(&scene(&sphere), PerRole::default(), Default::default());
    reused.set_scene(&scene(&half), PerRole::default(), Default::default());
    let mut fresh = Offscreen::new(W, H).unwrap();
    fresh.set_scene(&scene(&half), PerRole::default(), Default::default());
    let [a, b] = [&reused, &fresh].map(|o| o.render(&camera, false).unwrap());
    let differ = changed_fraction(&view(&a, 0), &view(&b, 0));
    assert!(
        differ < 0.001,
        "{differ:.3} of the pixels differ from a fresh upload"
    );
    fresh.set_scene(&scene(&sphere), PerRole::default(), Default::default());
    let sphere_image = fresh.render(&camera, false).unwrap();
    assert!(
        changed_fraction(&view(&sphere_image, 0), &view(&b, 0)) > 0.05,
        "the two meshes must look different for this test to mean anything"
    );
}

#[test]
fn a_y_up_pair_is_seen_standing_as_a_z_up_one_is() {
    // The bundled pair turned into SMPL's frame (y up, facing +z): the camera reads b's
    // frame, so the views show what they show for the pair in ours.
    let ours = scene();
    let to_smpl = |loaded: &Loaded| {
        let p = loaded
            .mesh
            .positions()
            .iter()
            .map(|p| glam::Vec3::new(p.x, p.z, -p.y))
            .collect();
        Loaded {
            mesh: Arc::new(loaded.mesh.with_positions(p).unwrap()),
            path: loaded.path.clone(),
        }
    };
    let smpl = Scene {
        pose: to_smpl(&ours.pose),
        shape: to_smpl(&ours.shape),
        result: None,
    };
    let aspect = W as f32 / H as f32;
    let mut offscreen = Offscreen::new(W, H).unwrap();
    let mut render = |scene: &Scene, camera: &OrbitCamera| {
        offscreen.set_scene(scene, PerRole::default(), Default::default());
        offscreen.render(camera, false).unwrap()
    };
    let standing = render(&ours, &ours.camera(Axes::default(), aspect));
    let read = render(&smpl, &smpl.camera(Axes::default(), aspect));
    for v in 0..2 {
        let differ = changed_fraction(&view(&standing, v), &view(&read, v));
        assert!(differ < 0.002, "view {v}: {differ:.4} of the pixels differ");
    }
    // Seen in the file's own axes instead (as before frames were read), it lies on its back.
    let (min, max) = smpl.bounds(Default::default());
    let lying = render(&smpl, &OrbitCamera::fit(min, max, aspect));
    assert!(changed_fraction(&view(&standing, 1), &view(&lying, 1)) > 0.05);
    // a alone in SMPL's frame, in centimetres and 5 m away, beside b in ours: a is drawn in
    // b's frame and units, at b's bounding-box centre, so the views are those of the pair in
    // ours with a moved there.
    let moved = |loaded: &Loaded, by: glam::Vec3| Loaded {
        mesh: Arc::new(
            loaded
                .mesh
                .with_positions(loaded.mesh.positions().iter().map(|&p| p + by).collect())
                .unwrap(),
        ),
        path: loaded.path.clone(),
    };
    let centre = |m: &Mesh| {
        let (lo, hi) = iep_geom::bounding_box(m.positions());
        (lo + hi) / 2.0
    };
    let to_b = centre(&ours.shape.mesh) - centre(&ours.pose.mesh);
    let reference = Scene {
        pose: moved(&ours.pose, to_b),
        ..ours.clone()
    };
    let far = to_smpl(&ours.pose);
    let centimetres = far
        .mesh
        .positions()
        .iter()
        .map(|&p| p * 100.0 + glam::Vec3::new(500.0, 0.0, 0.0))
        .collect();
    let mixed = Scene {
        pose: Loaded {
            mesh: Arc::new(far.mesh.with_positions(centimetres).unwrap()),
            path: far.path,
        },
        ..ours.clone()
    };
    let drawn = mixed.drawn(Role::Pose, Axes::default()).unwrap();
    let off = drawn
        .positions()
        .iter()
        .zip(reference.pose.mesh.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0f32, f32::max);
    assert!(off < 1e-4, "a drawn {off} m from where it should be");
    let expected = render(&reference, &reference.camera(Axes::default(), aspect));
    let beside = render(&mixed, &mixed.camera(Axes::default(), aspect));
    for v in 0..2 {
        let differ = changed_fraction(&view(&expected, v), &view(&beside, v));
        assert!(differ < 0.002, "view {v}: {differ:.4} of the pixels differ");
    }
}

#[test]
fn colour_maps_change_the_colours_not_the_coverage() {
    let scene = scene();
    let mut offscreen = Offscreen::new(W, H).unwrap();
    let (min, max) = scene.bounds(Default::default());
    let camera = OrbitCamera::fit(min, max, W as f32 / H as f32);
    offscreen.set_scene(&scene, PerRole::default(), Default::default());
    let plain = offscreen.render(&camera, false).unwrap();
    offscreen.set_scene(
        &scene,
        PerRole::from([ColourMap::Patches, ColourMap::Ranking, ColourMap::Plain]),
        Default::default(),
    );
    let mapped = offscreen.render(&camera, false).unwrap();
    for i in 0..2 {
        let (a, b) = (view(&plain, i), view(&mapped, i));
        assert!(changed_fraction(&a, &b) > 0.02, "view {i} kept its colours");
        let (ca, cb) = (
            coverage(&a, 0, W, BACKGROUND),
            coverage(&b, 0, W, BACKGROUND),
        );
        assert!(
            (ca.foreground - cb.foreground).abs() < 0.01,
            "{ca:?} {cb:?}"
        );
    }
    // The empty result view is background only.
    assert!(coverage(&plain, 2 * W, 3 * W, BACKGROUND).foreground < 1e-3);
    offscreen.set_scene(&scene, PerRole::default(), Default::default());
    let wire = offscreen.render(&camera, true).unwrap();
    assert!(changed_fraction(&view(&plain, 0), &view(&wire, 0)) > 0.02);
}

/// `iep-viewer --screenshot PNG --view-size 200x300 ARGS a.obj b.obj --map result=displacement`.
fn screenshot(png: &std::path::Path, args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_iep-viewer"))
        .arg("--screenshot")
        .arg(png)
        .args(["--view-size", "200x300"])
        .args(args)
        .args([asset("a.obj"), asset("b.obj")])
        .args(["--map", "result=displacement"])
        .output()
        .unwrap()
}

#[test]
fn the_screenshot_command_writes_three_lit_views() {
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("views.png");
    let run = screenshot(&png, &["--model".as_ref(), model().as_os_str()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let image = image::open(&png).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (3 * W, H));
    for i in 0..3 {
        assert_lit_mesh(
            &coverage(&image, i * W, (i + 1) * W, BACKGROUND),
            &format!("view {i}"),
        );
    }
}

#[test]
fn the_screenshot_command_needs_no_model_for_meshes_that_share_faces() {
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("views.png");
    let run = screenshot(&png, &["--no-model".as_ref()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let image = image::open(&png).unwrap().to_rgba8();
    assert_lit_mesh(
        &coverage(&image, 2 * W, 3 * W, BACKGROUND),
        "geometric result",
    );
    // Asked for the geometric method on meshes of two topologies, it says why not.
    let other = out.path().join("sphere.obj");
    iep_geom::save_mesh(&other, &iep_geom::primitives::icosphere(2)).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_iep-viewer"))
        .args([
            "--screenshot",
            png.to_str().unwrap(),
            "--method",
            "geometric",
        ])
        .arg(&other)
        .arg(asset("b.obj"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("geometric") && err.contains("do not share"),
        "{err}"
    );
}

#[test]
fn bad_input_is_a_clear_error_and_leaves_files_alone() {
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("keep.png");
    std::fs::write(&png, b"precious").unwrap();
    let broken = out.path().join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let run = |args: &[&std::ffi::OsStr]| {
        Command::new(env!("CARGO_BIN_EXE_iep-viewer"))
            .arg("--screenshot")
            .arg(&png)
            .args(args)
            .output()
            .unwrap()
    };
    let bad_mesh = run(&[
        broken.as_os_str(),
        asset("b.obj").as_os_str(),
        "--no-model".as_ref(),
    ]);
    assert!(!bad_mesh.status.success());
    let err = String::from_utf8_lossy(&bad_mesh.stderr);
    assert!(
        err.contains("broken.obj") && err.contains("line 3"),
        "{err}"
    );
    let not_a_model = run(&["--model".as_ref(), broken.as_os_str()]);
    assert!(!not_a_model.status.success());
    assert!(String::from_utf8_lossy(&not_a_model.stderr).contains("broken.obj"));
    assert_eq!(std::fs::read(&png).unwrap(), b"precious");
}

#[test]
fn a_motion_screenshot_is_a_gif_with_one_frame_a_pose_seen_by_one_camera() {
    // A two-frame motion: b's own pose, then a's.
    let out = tempfile::tempdir().unwrap();
    let motion = out.path().join("motion");
    std::fs::create_dir(&motion).unwrap();
    std::fs::copy(asset("b.obj"), motion.join("0.obj")).unwrap();
    std::fs::copy(asset("a.obj"), motion.join("1.obj")).unwrap();
    let run = |target: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_iep-viewer"))
            .arg("--motion")
            .arg(&motion)
            .arg(asset("b.obj"))
            .arg("--screenshot")
            .arg(target)
            .args(["--view-size", "200x300", "--no-model", "--fps", "5"])
            .output()
            .unwrap()
    };
    let gif = out.path().join("motion.gif");
    let done = run(&gif);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let decoder =
        GifDecoder::new(std::io::BufReader::new(std::fs::File::open(&gif).unwrap())).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[0].delay().numer_denom_ms(), (200, 1));
    let [first, second] = [0, 1].map(|k| frames[k].buffer().clone());
    assert_eq!(first.dimensions(), (3 * W, H));
    // Frame 0 is b's own pose: the pose and result views are the shape view.
    assert!(changed_fraction(&view(&first, 0), &view(&first, 1)) < 1e-3);
    assert!(changed_fraction(&view(&first, 2), &view(&first, 1)) < 1e-3);
    // One camera for the whole motion: b stays put; the result moves with the pose.
    assert!(changed_fraction(&view(&first, 1), &view(&second, 1)) < 1e-3);
    assert!(changed_fraction(&view(&first, 2), &view(&second, 2)) > 0.02);
    assert!(changed_fraction(&view(&first, 0), &view(&second, 0)) > 0.02);

    // A motion into a PNG is refused, naming the file.
    let png = out.path().join("motion.png");
    let refused = run(&png);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("motion.png") && err.contains("GIF"), "{err}");
    assert!(!png.exists());
}
