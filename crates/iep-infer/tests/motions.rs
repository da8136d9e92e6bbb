//! Motions on a shape source of other faces: the anchor (the frame posed most like the shape
//! source) through the whole path, every other frame through its correspondence
//! ([`Retarget`]), against each frame through the whole path and against the geometric
//! transfer with the true correspondence; the whole motion turned and moved, its results where
//! they were; and a glTF motion in and out through `iep retarget`. Distances are in metres,
//! without centring.

mod common;

use std::process::Command;

use common::{ROOT, assert_registered_alike, mesh, moved, pipeline, turns};
use iep_geom::glam::Vec3;
use iep_geom::io::{GltfScene, write_motion_glb};
use iep_geom::{Axes, Mesh, ShapeTransfer, TransferOptions};
use iep_infer::Retarget;

/// `mesh` with its vertices in reverse order: no faces shared, so the model's route runs.
fn reversed(mesh: &Mesh) -> Mesh {
    let n = mesh.vertex_count() as u32;
    Mesh::new(
        mesh.positions().iter().rev().copied().collect(),
        mesh.faces().iter().map(|f| f.map(|v| n - 1 - v)).collect(),
    )
    .unwrap()
}

/// a's body from its own pose (a kick, t = 0) to b's (standing, t = 1), five frames, and the
/// true answers on b (the geometric transfer of each frame, b's vertices reversed).
fn motion() -> (Vec<Mesh>, Vec<Mesh>, Mesh) {
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let onto_a = ShapeTransfer::new(&a, TransferOptions::default()).unwrap();
    let onto_b = ShapeTransfer::new(&b, TransferOptions::default()).unwrap();
    let frames: Vec<Mesh> = (0..5)
        .map(|k| onto_a.transfer_blend(&b, f64::from(k) / 4.0).unwrap())
        .collect();
    let truths = frames
        .iter()
        .map(|f| reversed(&onto_b.transfer(f).unwrap()))
        .collect();
    (frames, truths, reversed(&b))
}

/// The mean vertex distance between two meshes of one topology.
fn distance(a: &Mesh, b: &Mesh) -> f32 {
    let sum: f32 = a
        .positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .sum();
    sum / a.vertex_count() as f32
}

/// The mean size of the second difference of vertex positions over the frames.
fn jitter(frames: &[Mesh]) -> f32 {
    let steps: Vec<f32> = frames
        .windows(3)
        .map(|w| {
            let sum: f32 = (0..w[0].vertex_count())
                .map(|i| {
                    let p = |k: usize| w[k].positions()[i];
                    (p(0) - 2.0 * p(1) + p(2)).length()
                })
                .sum();
            sum / w[0].vertex_count() as f32
        })
        .collect();
    steps.iter().sum::<f32>() / steps.len() as f32
}

#[test]
fn a_motion_follows_its_anchor_as_well_as_the_whole_path_and_more_smoothly() {
    let (frames, truths, shape) = motion();
    let mut pipeline = pipeline(shape.clone(), Axes::default(), true, true);
    // The last frame is b's own stance.
    let anchor = pipeline.anchor_frame(&frames).unwrap();
    assert_eq!(anchor, 4);
    let mut follow = Retarget::new(anchor, frames[anchor].clone());
    let mapped: Vec<Mesh> = (0..frames.len())
        .map(|k| follow.frame(&mut pipeline, k, &frames[k]).unwrap())
        .collect();
    let whole: Vec<Mesh> = frames
        .iter()
        .map(|f| pipeline.transfer(&f.clone().into()).unwrap())
        .collect();
    // The anchor's result is the whole path's.
    assert_registered_alike(&mapped[anchor], &whole[anchor], 1.0);
    let mean = |results: &[Mesh]| {
        results
            .iter()
            .zip(&truths)
            .map(|(r, t)| distance(r, t))
            .sum::<f32>()
            / truths.len() as f32
    };
    let unchanged = truths.iter().map(|t| distance(&shape, t)).sum::<f32>() / 5.0;
    let (m, w) = (mean(&mapped), mean(&whole));
    eprintln!("unchanged {unchanged}, mapped {m}, whole path {w}");
    // Nearer than the whole path a frame (0.25× against 0.42× "shape unchanged" when this was
    // written: the kick is hard for the bundled model, and the anchor, b's own stance, easy).
    assert!(m < 0.3 * unchanged, "{m} against {unchanged} unchanged");
    assert!(m < w, "mapped {m}, whole path {w}");
    // Frames follow the motion: no more jitter than the truth's own curvature allows.
    let (jm, jw, jt) = (jitter(&mapped), jitter(&whole), jitter(&truths));
    eprintln!("jitter: mapped {jm}, whole path {jw}, truth {jt}");
    assert!(jm < jw && jm < 1.5 * jt, "{jm} {jw} {jt}");
}

#[test]
fn a_motion_turned_and_moved_as_a_whole_is_put_on_the_body_where_it_was() {
    let (frames, _, shape) = motion();
    // Two turns whose turned bodies' frames snap to no axis (as in frames.rs: the frame
    // detection snaps bodies near an axis onto it, so only such turns are exactly undone).
    let [one, other] = turns(&frames[0]);
    let turned =
        |turn, by: Vec3| -> Vec<Mesh> { frames.iter().map(|f| moved(f, turn, by)).collect() };
    let (here, away) = (
        turned(one, Vec3::ZERO),
        turned(other, Vec3::new(3.0, -2.0, 1.0)),
    );
    let results = |frames: &[Mesh]| -> Vec<Mesh> {
        let mut pipeline = pipeline(shape.clone(), Axes::default(), true, true);
        let anchor = pipeline.anchor_frame(frames).unwrap();
        let mut follow = Retarget::new(anchor, frames[anchor].clone());
        [1, 2]
            .iter()
            .map(|&k| follow.frame(&mut pipeline, k, &frames[k]).unwrap())
            .collect()
    };
    for (here, there) in results(&here).iter().zip(&results(&away)) {
        assert_registered_alike(here, there, 1.0);
    }
}

#[test]
fn a_gltf_motion_goes_in_and_out_of_iep_retarget() {
    let (frames, truths, shape) = motion();
    let dir = tempfile::tempdir().unwrap();
    let names: Vec<String> = (0..frames.len()).map(|k| format!("k{k}")).collect();
    let input = dir.path().join("motion.glb");
    write_motion_glb(&input, &frames, &names, 10.0).unwrap();
    let shape_path = dir.path().join("b.obj");
    iep_geom::save_mesh(&shape_path, &shape).unwrap();
    let (out, glb) = (dir.path().join("out"), dir.path().join("out.glb"));
    let status = Command::new(env!("CARGO_BIN_EXE_iep"))
        .args(["retarget", "--device", "cpu", "--motion"])
        .arg(&input)
        .arg("--shape")
        .arg(&shape_path)
        .arg("--out")
        .arg(&out)
        .arg("--glb")
        .arg(&glb)
        .arg("--model")
        .arg(format!("{ROOT}/assets/model.pt"))
        .status()
        .unwrap();
    assert!(status.success());
    // Read at its own rate (10 a second): five frames, each one the file written beside it.
    let written = GltfScene::read(&glb).unwrap().motion(None, None).unwrap();
    assert_eq!((written.len(), written.fps()), (5, Some(10.0)));
    let (mut off, mut unchanged) = (0.0, 0.0);
    for (k, (frame, truth)) in written.frames().iter().zip(&truths).enumerate() {
        let obj = iep_geom::load_mesh(out.join(format!("{k:04}.obj"))).unwrap();
        assert!(distance(frame, &obj) < 1e-5);
        off += distance(frame, truth);
        unchanged += distance(&shape, truth);
    }
    assert!(off < 0.3 * unchanged, "{off} against {unchanged} unchanged"); // as above
}
