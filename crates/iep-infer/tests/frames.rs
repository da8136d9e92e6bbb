//! The pipeline's frames with the bundled model: a rigid motion of the pose source leaves the
//! result where it is, one of the shape source moves the result with it, and meshes in SMPL's
//! frame (y up, facing +z) get the result they get in ours.

use std::sync::Arc;

use iep_geom::glam::{DMat3, DQuat, DVec3, Vec3};
use iep_geom::{Axes, Axis, Frame, Mesh, Method};
use iep_infer::{Device, ModelSource, Pipeline, PoseSource, Settings};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn mesh(name: &str) -> Mesh {
    iep_geom::load_mesh(format!("{ROOT}/assets/{name}")).unwrap()
}

/// The model's route, refined, on `shape`, with `axes`.
fn pipeline(shape: Mesh, axes: Axes) -> Pipeline {
    Pipeline::new(
        shape,
        Settings {
            method: Method::Model,
            refine: true,
            model: ModelSource::File(format!("{ROOT}/assets/model.pt").into()),
            device: Device::Cpu,
            axes,
        },
    )
}

fn moved(mesh: &Mesh, m: DMat3, t: Vec3) -> Mesh {
    let p = mesh
        .positions()
        .iter()
        .map(|p| (m * p.as_dvec3()).as_vec3() + t)
        .collect();
    mesh.with_positions(p).unwrap()
}

fn max_distance(a: &Mesh, b: &Mesh) -> f32 {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

/// Two random turns whose turned bodies' frames both are far from every axis (so that
/// neither snaps to one): between such inputs the pipeline must be exactly equivariant.
fn turns(body: &Mesh) -> [DMat3; 2] {
    let far = |v: DVec3| {
        Axis::ALL
            .iter()
            .all(|a| a.vector().dot(v) < 35f64.to_radians().cos())
    };
    // A fixed scatter of turns (deterministic, so a failure repeats).
    let picked: Vec<DMat3> = (0..200)
        .map(|i| {
            let i = f64::from(i);
            let q = DQuat::from_xyzw(
                (1.1 * i).sin(),
                (2.3 * i).cos(),
                (0.7 * i + 1.0).sin(),
                (1.9 * i).cos(),
            );
            DMat3::from_quat(q.normalize())
        })
        .filter(|&r| {
            let frame = Frame::detect(&moved(body, r, Vec3::ZERO)).unwrap();
            far(frame.up()) && far(frame.front())
        })
        .take(2)
        .collect();
    [picked[0], picked[1]]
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
