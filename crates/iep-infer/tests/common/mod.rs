//! What the pipeline's tests share: the bundled meshes and model, rigid motions, and turns
//! that the frame detection does not snap.

use iep_geom::glam::{DMat3, DQuat, DVec3, Vec3};
use iep_geom::{Axes, Axis, Frame, Mesh, Method};
use iep_infer::{Device, ModelSource, Pipeline, Settings};

pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

pub fn mesh(name: &str) -> Mesh {
    iep_geom::load_mesh(format!("{ROOT}/assets/{name}")).unwrap()
}

/// The model's route, refined, fitted if `fit` and registered if `register`, on `shape`, with
/// `axes`.
pub fn pipeline(shape: Mesh, axes: Axes, fit: bool, register: bool) -> Pipeline {
    Pipeline::new(
        shape,
        Settings {
            method: Method::Model,
            refine: true,
            fit,
            register,
            model: ModelSource::File(format!("{ROOT}/assets/model.pt").into()),
            device: Device::Cpu,
            axes,
        },
    )
}

pub fn moved(mesh: &Mesh, m: DMat3, t: Vec3) -> Mesh {
    let p = mesh
        .positions()
        .iter()
        .map(|p| (m * p.as_dvec3()).as_vec3() + t)
        .collect();
    mesh.with_positions(p).unwrap()
}

pub fn max_distance(a: &Mesh, b: &Mesh) -> f32 {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

/// Two random turns whose turned bodies' frames both are far from every axis (so that
/// neither snaps to one): between such inputs the pipeline must be exactly equivariant.
pub fn turns(body: &Mesh) -> [DMat3; 2] {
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
