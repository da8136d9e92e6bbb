//! The pipeline's registration with the bundled model: on by default, it brings the refined
//! result onto the pose source's surface while keeping the shape source's edges; it moves with
//! the shape source; `register: false` leaves the refined result as it was.

mod common;

use common::{max_distance, mesh, moved, turns};
use iep_geom::glam::Vec3;
use iep_geom::{Axes, Mesh, Surface, bounding_box_center, edge_length_error};
use iep_infer::{Pipeline, PoseSource};

fn pipeline(shape: Mesh, register: bool) -> Pipeline {
    common::pipeline(shape, Axes::default(), register)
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

#[test]
fn registration_brings_the_result_onto_the_pose_source_keeping_the_body() {
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let pose = PoseSource::from(a.clone());
    let refined = pipeline(b.clone(), false).transfer(&pose).unwrap();
    let registered = pipeline(b.clone(), true).transfer(&pose).unwrap();
    let (before, after) = (off_surface(&refined, &a), off_surface(&registered, &a));
    assert!(after < 0.8 * before, "{before} → {after}");
    let edges = |m: &Mesh| edge_length_error(m, &b).unwrap();
    assert!(edges(&registered) < 1.5 * edges(&refined).max(0.01));

    // A rigid motion of the shape source moves the registered result with it (between two
    // turns that the frame detection does not snap).
    let [r1, r2] = turns(&b);
    let t = Vec3::new(0.3, 1.0, -2.0);
    let first = pipeline(moved(&b, r1, Vec3::ZERO), true)
        .transfer(&pose)
        .unwrap();
    let second = pipeline(moved(&b, r2, t), true).transfer(&pose).unwrap();
    let d = max_distance(&second, &moved(&first, r2 * r1.transpose(), t));
    assert!(d < 5e-3, "{d}");
}
