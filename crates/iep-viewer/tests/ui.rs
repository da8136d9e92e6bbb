//! The viewer's interactive paths under egui_kittest (the egui project's own harness): the
//! real [`ViewerApp`] with the real worker and our wgpu views on a software adapter, driven by
//! pointer events and dropped files; each test checks the app's state and, where it matters,
//! the rendered window.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{assert_registered_alike, asset, changed_fraction, model, view, views_box};
use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use iep_geom::Mesh;
use iep_infer::Device;
use iep_infer::{Method, Route};
use iep_viewer::app::{Options, ViewerApp};
use iep_viewer::controls::Controls;
use iep_viewer::role::Role;
use iep_viewer::scene::ColourMap;

/// The label of the blend slider with the geometric method (the panel's words).
const BLEND: &str = "blend rotations b to a";
/// Longest wait for the worker (a debug build's transfer or model load on a loaded machine);
/// a guard against a hang, not a speed check.
const PATIENCE: Duration = Duration::from_secs(300);

/// The viewer on `pose` and `shape`, with `model` if given, in a 1400 × 720 window.
fn viewer(pose: &Path, shape: &Path, model: Option<PathBuf>) -> Harness<'static, ViewerApp> {
    let options = Options {
        pose: pose.to_path_buf(),
        motion: None,
        shape: shape.to_path_buf(),
        model,
        method: Method::Auto,
        refine: true,
        device: Device::Cpu,
        axes: Default::default(),
        window_screenshot: None,
        soak: None,
    };
    Harness::builder()
        .with_size(egui::vec2(1400.0, 720.0))
        .wgpu()
        .build_eframe(move |cc| ViewerApp::new(cc, options).expect("the viewer starts"))
}

/// Steps the harness until `done` holds of the app (the worker answers on its own thread).
fn wait_for(harness: &mut Harness<'_, ViewerApp>, what: &str, done: impl Fn(&ViewerApp) -> bool) {
    let start = Instant::now();
    while !done(harness.state()) {
        assert!(
            start.elapsed() < PATIENCE,
            "no {what} after {PATIENCE:?}; error: {:?}",
            harness.state().error()
        );
        std::thread::sleep(Duration::from_millis(20));
        harness.step();
    }
    harness.step();
}

/// Waits until every request is answered and a result is on screen.
fn settle(harness: &mut Harness<'_, ViewerApp>) {
    wait_for(harness, "answered result", |app| {
        app.scene().result.is_some() && app.requests().1 == 0
    });
}

/// The rendered result view.
fn result_view(harness: &mut Harness<'_, ViewerApp>) -> image::RgbaImage {
    view(
        &views_box(&harness.render().expect("the window renders")),
        2,
    )
}

/// The middle of the view of `role` (its image is named by the view's title).
fn inside_view(harness: &Harness<'_, ViewerApp>, role: Role) -> egui::Pos2 {
    harness
        .get_by_role_and_label(egui::Role::Image, role.title())
        .rect()
        .center()
}

/// Whether some text in the window contains `text`.
fn shows(harness: &Harness<'_, ViewerApp>, text: &str) -> bool {
    harness
        .query_all_by(|node| node.value().is_some_and(|v| v.contains(text)))
        .next()
        .is_some()
}

/// Runs a fixed number of frames (enough for a click or a drop to take effect and show).
/// Not `Harness::run`: it fails when repaints are still being asked for after its step limit,
/// and the worker and the colouring thread ask for them at their own times.
fn run_frames(harness: &mut Harness<'_, ViewerApp>) {
    harness.run_steps(4);
}

/// A file on disk, dropped as the window system hands it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// Drops `path` on the window with the pointer at `at`.
fn drop_file(harness: &mut Harness<'_, ViewerApp>, path: &Path, at: egui::Pos2) {
    harness.hover_at(at);
    harness
        .input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(path.to_path_buf())));
    run_frames(harness);
}

/// Drags the slider labelled `label` from its handle at `from` (a fraction of its width) to `to`.
fn drag_slider(harness: &mut Harness<'_, ViewerApp>, label: &str, from: f32, to: f32) {
    let rect = harness
        .get_by_role_and_label(egui::Role::Slider, label)
        .rect();
    let at = |t: f32| egui::pos2(rect.left() + t * rect.width(), rect.center().y);
    harness.drag_at(at(from));
    harness.step();
    for k in 1..=8 {
        harness.hover_at(at(from + (to - from) * k as f32 / 8.0));
        harness.step();
    }
    harness.drop_at(at(to));
    harness.step();
}

fn max_distance(a: &Mesh, b: &Mesh) -> f32 {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

#[test]
fn dragging_the_blend_slider_requests_and_shows_a_new_result() {
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    assert_eq!(h.state().method(), Route::Geometric, "a and b share faces");
    let before = h.state().scene().result.clone().unwrap();
    let pixels_before = result_view(&mut h);
    let (sent_before, _) = h.state().requests();
    let full = h.state().controls().blend;

    // The handle is where `full` sits in the slider's range; drag it to the range's first quarter.
    let range = Controls::BLEND_RANGE;
    let t = (full - range.start()) / (range.end() - range.start());
    drag_slider(&mut h, BLEND, t, 0.25);
    let blend = h.state().controls().blend;
    assert!(
        blend < full - 0.5,
        "the drag moved the blend from {full} to {blend}"
    );
    let (sent, _) = h.state().requests();
    assert!(
        sent > sent_before,
        "the drag sent requests ({sent_before} → {sent})"
    );

    settle(&mut h);
    let after = h.state().scene().result.clone().unwrap();
    let moved = max_distance(&before, &after);
    assert!(moved > 0.05, "the result moved {moved} m");
    let changed = changed_fraction(&pixels_before, &result_view(&mut h));
    assert!(
        changed > 0.01,
        "{changed} of the result view's pixels changed"
    );
}

#[test]
fn swap_exchanges_a_and_b_and_reset_restores_the_controls() {
    let (a, b) = (asset("a.obj"), asset("b.obj"));
    let mut h = viewer(&a, &b, None);
    settle(&mut h);
    let reset = Controls::reset(0).blend;
    drag_slider(&mut h, BLEND, 0.9, 0.4);
    assert_ne!(h.state().controls().blend, reset);

    h.get_by_label("reset").click();
    h.step();
    assert_eq!(h.state().controls().blend, reset);

    let result_before = h.state().scene().result.clone().unwrap();
    h.get_by_label("swap a and b").click();
    h.step();
    assert_eq!(h.state().scene().pose.path, b);
    assert_eq!(h.state().scene().shape.path, a);
    settle(&mut h);
    let result = h.state().scene().result.clone().unwrap();
    // Now a re-posed: a's own body (its edges), not the old result.
    let shape = h.state().scene().shape.mesh.clone();
    assert_eq!(result.vertex_count(), shape.vertex_count());
    assert!(max_distance(&result_before, &result) > 0.05);
}

#[test]
fn a_broken_obj_dropped_on_a_view_shows_its_error_and_keeps_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    let pose_before = h.state().scene().pose.mesh.clone();

    let at = inside_view(&h, Role::Pose);
    drop_file(&mut h, &broken, at);
    let error = h.state().error().expect("an error is shown").to_string();
    assert!(error.contains("broken.obj"), "{error}");
    assert!(error.contains("line 4"), "{error}");
    assert!(shows(&h, "broken.obj"), "the window shows the error");
    assert_eq!(h.state().scene().pose.path, asset("a.obj"));
    assert!(std::sync::Arc::ptr_eq(
        &pose_before,
        &h.state().scene().pose.mesh
    ));

    h.get_by_label("dismiss").click();
    run_frames(&mut h);
    assert!(h.state().error().is_none());
    assert!(!shows(&h, "broken.obj"));
}

#[test]
fn a_model_file_of_the_wrong_format_shows_its_error_and_keeps_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let wrong = dir.path().join("wrong.pt");
    std::fs::copy(asset("a.obj"), &wrong).unwrap();
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), Some(model()));
    wait_for(&mut h, "model", |app| app.model_path().is_some());

    let at = inside_view(&h, Role::Result);
    drop_file(&mut h, &wrong, at);
    wait_for(&mut h, "error", |app| app.error().is_some());
    let error = h.state().error().unwrap().to_string();
    assert!(error.contains("wrong.pt"), "{error}");
    assert!(shows(&h, "wrong.pt"), "the window shows the error");
    assert_eq!(h.state().model_path(), Some(model().as_path()));
}

#[test]
fn a_mesh_of_another_vertex_count_dropped_on_the_shape_view_is_transferred_by_the_model() {
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), Some(model()));
    wait_for(&mut h, "model", |app| app.model_path().is_some());
    settle(&mut h);
    let pixels_before = result_view(&mut h);

    let hand = asset("hands/b.obj");
    let at = inside_view(&h, Role::Shape);
    drop_file(&mut h, &hand, at);
    assert_eq!(h.state().scene().shape.path, hand);
    assert_eq!(
        h.state().method(),
        Route::Model,
        "a and the hand share no faces"
    );
    wait_for(&mut h, "result on the hand", |app| {
        app.scene()
            .result
            .as_ref()
            .is_some_and(|r| r.vertex_count() == app.scene().shape.mesh.vertex_count())
            && app.requests().1 == 0
    });
    let result = h.state().scene().result.clone().unwrap();
    assert_eq!(result.faces(), h.state().scene().shape.mesh.faces());
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    let changed = changed_fraction(&pixels_before, &result_view(&mut h));
    assert!(
        changed > 0.01,
        "{changed} of the result view's pixels changed"
    );
}

/// A motion of a's body from b's pose to a's in `frames` frames, written as `000.obj`, … to a
/// new folder.
fn motion_folder(frames: usize) -> (tempfile::TempDir, Vec<Mesh>) {
    let a = iep_geom::load_mesh(asset("a.obj")).unwrap();
    let b = iep_geom::load_mesh(asset("b.obj")).unwrap();
    let onto_a = iep_geom::ShapeTransfer::new(&a, iep_geom::TransferOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let meshes: Vec<Mesh> = (0..frames)
        .map(|k| {
            onto_a
                .transfer_blend(&b, k as f64 / (frames - 1) as f64)
                .unwrap()
        })
        .collect();
    for (k, mesh) in meshes.iter().enumerate() {
        iep_geom::save_mesh(dir.path().join(format!("{k:03}.obj")), mesh).unwrap();
    }
    (dir, meshes)
}

#[test]
fn a_dropped_folder_plays_as_a_motion_and_pause_stops_it() {
    let (dir, frames) = motion_folder(4);
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    let at = inside_view(&h, Role::Pose);
    drop_file(&mut h, dir.path(), at);
    let state = h.state().motion().expect("the folder opened as a motion");
    assert_eq!((state.frame, state.frames, state.playing), (0, 4, false));
    assert!(
        h.state()
            .scene()
            .pose
            .path
            .to_string_lossy()
            .ends_with("[000]")
    );
    settle(&mut h);

    h.get_by_label("play").click();
    h.run_steps(2);
    assert!(h.state().motion().unwrap().playing);
    wait_for(&mut h, "a later frame", |app| {
        app.motion().unwrap().frame >= 2
    });
    h.get_by_label("pause").click();
    h.run_steps(2);
    let paused = h.state().motion().unwrap();
    assert!(!paused.playing);
    for _ in 0..20 {
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    assert_eq!(
        h.state().motion().unwrap().frame,
        paused.frame,
        "paused frames stay"
    );

    // The result on screen is the frame's transfer onto b.
    settle(&mut h);
    wait_for(&mut h, "the paused frame's result", |app| {
        app.motion().unwrap().cached > 0 && app.requests().1 == 0
    });
    let b = iep_geom::load_mesh(asset("b.obj")).unwrap();
    let expected = iep_geom::correspondence_transfer(
        &frames[paused.frame],
        &b,
        &iep_geom::TransferOptions::default(),
    )
    .unwrap();
    let shown = h.state().scene().result.clone().unwrap();
    assert!(max_distance(&shown, &expected) < 1e-4);
}

#[test]
fn the_frame_slider_shows_a_frame_and_cached_frames_come_back_at_once() {
    let (dir, _) = motion_folder(3);
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    let at = inside_view(&h, Role::Pose);
    drop_file(&mut h, dir.path(), at);
    settle(&mut h);
    let first = h.state().scene().result.clone().unwrap();

    drag_slider(&mut h, "frame", 0.0, 1.0);
    assert_eq!(h.state().motion().unwrap().frame, 2);
    settle(&mut h);
    wait_for(&mut h, "frame 2's result", |app| {
        app.motion().unwrap().cached >= 2
    });
    let last = h.state().scene().result.clone().unwrap();
    assert!(
        max_distance(&first, &last) > 0.05,
        "another frame, another result"
    );

    // Back to frame 0: its result is cached, so it shows in the same frame, unasked.
    let (sent, _) = h.state().requests();
    drag_slider(&mut h, "frame", 1.0, 0.0);
    assert_eq!(h.state().motion().unwrap().frame, 0);
    let shown = h.state().scene().result.clone().unwrap();
    assert!(std::sync::Arc::ptr_eq(&shown, &first));
    assert_eq!(
        h.state().requests().0,
        sent,
        "no request for a cached frame"
    );
}

/// A motion on b with its vertices reversed (no faces shared, so the model's route) plays
/// through its anchor's correspondence as `iep retarget` puts it: each frame shown is the one
/// `iep_infer::Retarget` gives, anchored where `Pipeline::anchor_frame` anchors it.
#[test]
fn a_motion_on_a_body_of_other_faces_plays_as_iep_retarget_puts_it() {
    let (dir, frames) = motion_folder(3);
    let b = iep_geom::load_mesh(asset("b.obj")).unwrap();
    let n = b.vertex_count() as u32;
    let reversed = Mesh::new(
        b.positions().iter().rev().copied().collect(),
        b.faces().iter().map(|f| f.map(|v| n - 1 - v)).collect(),
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("reversed")).unwrap();
    let shape = dir.path().join("reversed").join("b.obj");
    iep_geom::save_mesh(&shape, &reversed).unwrap();
    let mut h = viewer(&asset("a.obj"), &shape, Some(model()));
    wait_for(&mut h, "model", |app| app.model_path().is_some());
    settle(&mut h);
    let at = inside_view(&h, Role::Pose);
    drop_file(&mut h, dir.path(), at);
    assert_eq!(h.state().method(), Route::Model);
    settle(&mut h);
    drag_slider(&mut h, "frame", 0.0, 0.5);
    let frame = h.state().motion().unwrap().frame;
    settle(&mut h);
    wait_for(&mut h, "the frame's result", |app| {
        app.motion().unwrap().cached >= 2
    });
    let settings = iep_infer::Settings {
        model: iep_infer::ModelSource::File(model()),
        device: Device::Cpu,
        ..iep_infer::Settings::default()
    };
    let mut pipeline = iep_infer::Pipeline::new(reversed, settings);
    let anchor = pipeline.anchor_frame(&frames).unwrap();
    let expected = iep_infer::Retarget::new(anchor, frames[anchor].clone())
        .frame(&mut pipeline, frame, &frames[frame])
        .unwrap();
    let shown = h.state().scene().result.clone().unwrap();
    assert_registered_alike(&shown, &expected, "iep_infer::Retarget's frame");
}

#[test]
fn clicking_a_view_picks_a_vertex_and_shows_its_index_and_value() {
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    assert!(h.state().picked(Role::Result).is_none());
    let at = inside_view(&h, Role::Result);
    h.hover_at(at);
    h.event(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.event(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    run_frames(&mut h);
    let text = h
        .state()
        .picked(Role::Result)
        .expect("the body is under the view's middle");
    let index: usize = text["vertex ".len()..].parse().unwrap();
    assert!(index < h.state().scene().shape.mesh.vertex_count());
    assert!(shows(&h, &text), "the window shows {text:?}");

    // With a colour map, the pick shows the vertex's value.
    h.get_by_role_and_label(egui::Role::ComboBox, Role::Result.title())
        .click();
    run_frames(&mut h);
    h.get_by_label(ColourMap::Displacement.name()).click();
    run_frames(&mut h);
    // The map's colours are computed off the UI thread, and come a few frames later.
    wait_for(&mut h, "displacement colours", |app| {
        app.picked(Role::Result)
            .is_some_and(|t| t.contains("displacement"))
    });
    let text = h.state().picked(Role::Result).unwrap();
    assert!(
        text.starts_with(&format!("vertex {index} · displacement")),
        "{text}"
    );
}

#[test]
fn camera_presets_turn_the_views() {
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    let front = result_view(&mut h);
    h.get_by_label("side").click();
    run_frames(&mut h);
    let side = result_view(&mut h);
    assert!(
        changed_fraction(&front, &side) > 0.02,
        "the side view differs"
    );
    h.get_by_label("front").click();
    run_frames(&mut h);
    let again = result_view(&mut h);
    assert!(
        changed_fraction(&front, &again) < 0.001,
        "front again is the front view"
    );
}

#[test]
fn the_motion_exports_from_its_button_as_frames_and_a_gltf_file() {
    let (dir, frames) = motion_folder(3);
    let out = tempfile::tempdir().unwrap();
    let folder = out.path().join("on_b");
    let mut h = viewer(&asset("a.obj"), &asset("b.obj"), None);
    settle(&mut h);
    let at = inside_view(&h, Role::Pose);
    drop_file(&mut h, dir.path(), at);
    settle(&mut h);

    let field = h.get_by_role_and_label(egui::Role::TextInput, "motion export folder");
    field.focus();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_by_role_and_label(egui::Role::TextInput, "motion export folder")
        .type_text(folder.to_str().unwrap());
    run_frames(&mut h);
    h.get_by_label("export motion").click();
    h.run_steps(2);
    wait_for(&mut h, "the export to finish", |app| !app.exporting());
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    assert!(
        shows(&h, "wrote 3 frames"),
        "the window says what was written"
    );

    let b = iep_geom::load_mesh(asset("b.obj")).unwrap();
    for (k, frame) in frames.iter().enumerate() {
        let written = iep_geom::load_mesh(folder.join(format!("{k:03}.obj"))).unwrap();
        let expected =
            iep_geom::correspondence_transfer(frame, &b, &iep_geom::TransferOptions::default())
                .unwrap();
        assert_eq!(written.faces(), b.faces());
        assert!(max_distance(&written, &expected) < 1e-4, "frame {k}");
    }
    let glb = std::fs::read(folder.join("motion.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
}
