//! The pipeline's steps around the network with the bundled model, both on by default: the
//! pose-code fit brings the decoded result nearer the pose source's surface than the encoder's
//! code does, for a mesh and for a point set, keeping the shape source's edges; the
//! registration brings the refined result onto that surface, keeping the edges too, and moves
//! with the shape source; switched off, each leaves the result as it was.

mod common;

use common::{assert_registered_alike, mesh, moved, turns};
use iep_geom::glam::Vec3;
use iep_geom::{Axes, Mesh, Surface, bounding_box_center, edge_length_error};
use iep_infer::{Pipeline, PoseSource};

/// Fitted and registered (the default path), or refined alone.
fn pipeline(shape: Mesh, full: bool) -> Pipeline {
    common::pipeline(shape, Axes::default(), full, full)
}

/// The mean distance from `result`'s vertices to `pose`'s surface, their bounding boxes'
/// centres put together.
fn off_surface(result: &Mesh, pose: &Mesh) -> f32 {
    let surface = Surface::of_mesh(pose);
    let offset = bounding_box_center(pose.positions()) - bounding_box_center(result.positions());
    let p = result.positions();
    p.iter()
        .map(|&v| {
            surface
                .closest(v + offset, None)
                .unwrap()
                .point
                .distance(v + offset)
        })
        .sum::<f32>()
        / p.len() as f32
}

/// The mean distance from `result`'s vertices to `pose`'s surface and back (vertices to the
/// nearest point of the other), their bounding boxes' centres put together.
fn chamfer(result: &Mesh, pose: &Mesh) -> f32 {
    (off_surface(result, pose) + off_surface(pose, result)) / 2.0
}

#[test]
fn the_fit_brings_the_result_nearer_the_pose_source_keeping_the_body() {
    // b's pose put on a: the model's route is forced, and a's body is what must be kept.
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let onto_a = |fit| common::pipeline(a.clone(), Axes::default(), fit, false);
    for pose in [
        PoseSource::from(b.clone()),
        PoseSource::Points(b.positions().to_vec()),
    ] {
        let encoded = onto_a(false).transfer(&pose).unwrap();
        let fitted = onto_a(true).transfer(&pose).unwrap();
        assert_nearer(chamfer(&encoded, &b), chamfer(&fitted, &b), 0.9);
        assert_edges_kept(&fitted, &encoded, &a);
    }
}

/// `after` is below `ratio` times `before`.
fn assert_nearer(before: f32, after: f32, ratio: f32) {
    assert!(after < ratio * before, "{before} → {after}");
}

/// `result`'s edges stay within 1.5× `start`'s error to `body`'s (or 1.5 %).
fn assert_edges_kept(result: &Mesh, start: &Mesh, body: &Mesh) {
    let edges = |m: &Mesh| edge_length_error(m, body).unwrap();
    assert!(edges(result) < 1.5 * edges(start).max(0.01));
}

#[test]
fn registration_brings_the_result_onto_the_pose_source_keeping_the_body() {
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let pose = PoseSource::from(a.clone());
    // The encoder's code, refined, and registered or not (after the fit, the bundled pair is
    // already as near a's surface as b's body lets it be).
    let onto_b = |register| common::pipeline(b.clone(), Axes::default(), false, register);
    let refined = onto_b(false).transfer(&pose).unwrap();
    let registered = onto_b(true).transfer(&pose).unwrap();
    assert_nearer(off_surface(&refined, &a), off_surface(&registered, &a), 0.8);
    assert_edges_kept(&registered, &refined, &b);

    // A rigid motion of the shape source moves the default path's result (fitted and
    // registered) with it (between two turns that the frame detection does not snap).
    let [r1, r2] = turns(&b);
    let t = Vec3::new(0.3, 1.0, -2.0);
    let first = pipeline(moved(&b, r1, Vec3::ZERO), true)
        .transfer(&pose)
        .unwrap();
    let second = pipeline(moved(&b, r2, t), true).transfer(&pose).unwrap();
    assert_registered_alike(&second, &moved(&first, r2 * r1.transpose(), t), 1.0);
}
