//! The pipeline's frames and units with the bundled model: a rigid motion of the pose source
//! leaves the result where it is, one of the shape source moves the result with it, meshes in
//! SMPL's frame (y up, facing +z) get the result they get in ours, and meshes in other units
//! the result they get in metres.

mod common;

use std::sync::Arc;

use common::{assert_registered_alike, max_distance, mesh, moved, turns};
use iep_geom::glam::{DMat3, DVec3, Vec3};
use iep_geom::{Axes, Axis, Frame};
use iep_infer::{Pipeline, PoseSource};

/// The model's route, refined, not registered (its frames alone), on `shape`, with `axes`.
fn pipeline(shape: iep_geom::Mesh, axes: Axes) -> Pipeline {
    common::pipeline(shape, axes, false, false)
}

/// Float noise of a model run and a refinement (the model is not bit-for-bit equivariant under
/// a turn of its input's float32 coordinates): a small fraction of a centimetre.
const TOLERANCE: f32 = 2e-3;

#[test]
fn a_rigid_motion_of_the_shape_source_moves_the_result_with_it() {
    let (a, b) = (Arc::new(mesh("a.obj")), mesh("b.obj"));
    let pose = PoseSource::from(a.clone());
    let [r1, r2] = turns(&b);
    let t = Vec3::new(0.4, -2.0, 1.5);
    let first = pipeline(moved(&b, r1, Vec3::ZERO), Axes::default())
        .transfer(&pose)
        .unwrap();
    let second = pipeline(moved(&b, r2, t), Axes::default())
        .transfer(&pose)
        .unwrap();
    let expected = moved(&first, r2 * r1.transpose(), t);
    let d = max_distance(&second, &expected);
    assert!(d < TOLERANCE, "{d}");
    // And the same for a turn the frame snaps to: b in SMPL's frame, moved.
    let smpl = Frame::from_axes(Axis::PosY, Axis::PosZ)
        .unwrap()
        .rotation()
        .transpose();
    let ours = pipeline(b.clone(), Axes::default())
        .transfer(&pose)
        .unwrap();
    let theirs = pipeline(moved(&b, smpl, t), Axes::default())
        .transfer(&pose)
        .unwrap();
    let d = max_distance(&theirs, &moved(&ours, smpl, t));
    assert!(d < TOLERANCE, "{d}");
}

#[test]
fn a_rigid_motion_of_the_pose_source_leaves_the_result_where_it_is() {
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let mut onto = pipeline(b, Axes::default());
    let [r1, r2] = turns(&a);
    let first = onto
        .transfer(&PoseSource::from(moved(&a, r1, Vec3::ZERO)))
        .unwrap();
    let second = onto
        .transfer(&PoseSource::from(moved(&a, r2, Vec3::new(-1.0, 0.5, 3.0))))
        .unwrap();
    let d = max_distance(&first, &second);
    assert!(d < TOLERANCE, "{d}");
}

#[test]
fn given_axes_are_used_as_they_are() {
    // Both meshes in SMPL's frame, the axes given: the result is ours, turned into it.
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let smpl = Frame::from_axes(Axis::PosY, Axis::PosZ)
        .unwrap()
        .rotation()
        .transpose();
    let ours = pipeline(b.clone(), Axes::default())
        .transfer(&PoseSource::from(a.clone()))
        .unwrap();
    let told = Axes {
        up: Some(Axis::PosY),
        front: Some(Axis::PosZ),
    };
    let theirs = pipeline(moved(&b, smpl, Vec3::ZERO), told)
        .transfer(&PoseSource::from(moved(&a, smpl, Vec3::ZERO)))
        .unwrap();
    let d = max_distance(&theirs, &moved(&ours, smpl, Vec3::ZERO));
    assert!(d < TOLERANCE, "{d}");
    // Axes that contradict the meshes are obeyed too, and give another result.
    let wrong = Axes {
        up: Some(Axis::PosZ),
        front: Some(Axis::NegY),
    };
    let obeyed = pipeline(moved(&b, smpl, Vec3::ZERO), wrong)
        .transfer(&PoseSource::from(moved(&a, smpl, Vec3::ZERO)))
        .unwrap();
    assert!(max_distance(&obeyed, &moved(&ours, smpl, Vec3::ZERO)) > 0.05);
}

#[test]
fn meshes_in_other_units_get_the_result_in_theirs() {
    // b in decimetres (MakeHuman's export) gets the result b gets in metres, in decimetres,
    // registration included (it runs in the model's units); a in millimetres gives a's pose.
    let (a, b) = (mesh("a.obj"), mesh("b.obj"));
    let scaled =
        |m: &iep_geom::Mesh, by: f64| moved(m, DMat3::from_diagonal(DVec3::splat(by)), Vec3::ZERO);
    let pose = PoseSource::from(a.clone());
    let ours = common::pipeline(b.clone(), Axes::default(), true, true)
        .transfer(&pose)
        .unwrap();
    let decimetres = common::pipeline(scaled(&b, 10.0), Axes::default(), true, true)
        .transfer(&pose)
        .unwrap();
    assert_registered_alike(&decimetres, &scaled(&ours, 10.0), 10.0);
    let from_millimetres = common::pipeline(b, Axes::default(), true, true)
        .transfer(&PoseSource::from(scaled(&a, 1000.0)))
        .unwrap();
    assert_registered_alike(&from_millimetres, &ours, 1.0);
}
