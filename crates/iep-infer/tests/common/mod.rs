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
    distances(a, b).fold(0.0, f32::max)
}

fn distances<'m>(a: &'m Mesh, b: &'m Mesh) -> impl Iterator<Item = f32> + 'm {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
}

/// Asserts that two results of the default path (fitted and registered) for inputs that
/// differ by float rounding alone agree, in units of `metre` (1 for metres): within a
/// millimetre on average and 3 cm at every vertex. The fit carries the rounding on (a tenth
/// of a millimetre), and the registration's closest-point matches are discontinuous: a vertex
/// whose nearest face flips moves by up to a centimetre or so while the body stays put.
pub fn assert_registered_alike(a: &Mesh, b: &Mesh, metre: f32) {
    let mean = distances(a, b).sum::<f32>() / a.vertex_count() as f32;
    let max = max_distance(a, b);
    assert!(
        mean < 1e-3 * metre && max < 3e-2 * metre,
        "{mean} on average, {max} at most"
    );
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
