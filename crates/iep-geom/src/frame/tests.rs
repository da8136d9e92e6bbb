//! Frame detection on the bundled bodies (z up, facing −y), turned into every axis-aligned
//! frame and by random rotations and mirrors, and on the real bodies of the shared data
//! folder's `real/` (made elsewhere, so never in the repository: `../shared/data` beside it, or
//! `$IEP_SHARED_DATA`; the test says so and checks nothing more where it is absent).

use super::*;
use glam::{DQuat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn asset(name: &str) -> Mesh {
    crate::load_mesh(format!(
        "{}/../../assets/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("a bundled body")
}

/// The bundled bodies: two posed subjects and the rest body.
fn bodies() -> Vec<Mesh> {
    ["a.obj", "b.obj", "body_6890.obj"]
        .iter()
        .map(|n| asset(n))
        .collect()
}

/// `mesh` with `m` applied to its positions (a rotation, or a mirror), then moved by `t`.
fn moved(mesh: &Mesh, m: DMat3, t: Vec3) -> Mesh {
    let p = mesh
        .positions()
        .iter()
        .map(|p| (m * p.as_dvec3()).as_vec3() + t)
        .collect();
    mesh.with_positions(p).unwrap()
}

fn close(a: DVec3, b: DVec3) -> bool {
    a.distance(b) < 1e-4
}

#[test]
fn the_bundled_bodies_read_as_the_canonical_frame() {
    for body in bodies() {
        assert_eq!(Frame::detect(&body).unwrap(), Frame::CANONICAL);
    }
}

/// Bodies no one here made, each in its own file's frame: y up, facing +z (two SMPL bodies,
/// CesiumMan's bind pose with its round waist and its walk, whose back foot points down,
/// MakeHuman's base mesh in decimetres).
#[test]
fn the_real_bodies_read_as_their_files_frame() {
    let file = Frame::from_axes(Axis::PosY, Axis::PosZ).unwrap();
    for name in [
        "13_643",
        "14_664",
        "cesiumman_bind",
        "cesiumman_walk",
        "makehuman",
    ] {
        let Some(path) = crate::shared_data::shared_file(&format!("real/{name}.obj")) else {
            return;
        };
        let body = crate::load_mesh(path).unwrap();
        assert_eq!(Frame::detect(&body).unwrap(), file, "{name}");
    }
}

#[test]
fn every_axis_aligned_frame_is_read_exactly() {
    let body = asset("a.obj");
    for up in Axis::ALL {
        for front in Axis::ALL {
            let Ok(file) = Frame::from_axes(up, front) else {
                continue; // parallel
            };
            // The body in a file of that frame: canonical coordinates turned into it.
            let turned = moved(
                &body,
                file.rotation().transpose(),
                Vec3::new(3.0, -1.0, 2.0),
            );
            let frame = Frame::detect(&turned).unwrap();
            assert_eq!((frame.up(), frame.front()), (up.vector(), front.vector()));
            let back = frame.to_canonical(turned.positions());
            let centre = crate::bounding_box_center(&back);
            let expected = crate::bounding_box_center(body.positions());
            let shape_back: Vec<Vec3> = back.iter().map(|p| *p - centre).collect();
            for (p, q) in shape_back.iter().zip(body.positions()) {
                assert!(p.distance(*q - expected) < 1e-4);
            }
        }
    }
}

/// Random rotations of `body` whose detected up and front are both at least 35° from every
/// axis (so that neither snapped), with those frames.
fn unsnapped_turns(body: &Mesh, count: usize, seed: u64) -> Vec<(DMat3, Frame)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let far = |v: DVec3| {
        Axis::ALL
            .iter()
            .all(|a| a.vector().dot(v) < 35f64.to_radians().cos())
    };
    let mut turns = Vec::new();
    while turns.len() < count {
        let q = DQuat::from_xyzw(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if q.length() < 1e-3 {
            continue;
        }
        let r = DMat3::from_quat(q.normalize());
        let frame = Frame::detect(&moved(body, r, Vec3::ZERO)).unwrap();
        if far(frame.up()) && far(frame.front()) {
            turns.push((r, frame));
        }
    }
    turns
}

#[test]
fn a_random_rotation_moves_the_detected_frame_with_the_body() {
    // Between two turns that neither snaps, the frames differ by the turn between them.
    for body in bodies() {
        let turns = unsnapped_turns(&body, 5, 11);
        let (r0, f0) = turns[0];
        for (r, frame) in &turns[1..] {
            let between = *r * r0.transpose();
            assert!(close(frame.up(), between * f0.up()), "{r} {frame:?}");
            assert!(close(frame.front(), between * f0.front()), "{r} {frame:?}");
        }
    }
}

#[test]
fn a_mirror_moves_the_detected_axes_with_the_body() {
    // Mirrors across random planes of random turns: up and front are read where the mirrored
    // body has them (the frame itself stays a rotation: a mirrored body stays mirrored).
    let body = asset("b.obj");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (r, frame) in unsnapped_turns(&body, 3, 17) {
        let n = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let mirror = DMat3::IDENTITY - 2.0 * DMat3::from_cols(n * n.x, n * n.y, n * n.z);
        let mirrored = Frame::detect(&moved(&body, mirror * r, Vec3::X)).unwrap();
        let near_axis = |v: DVec3| {
            Axis::ALL
                .iter()
                .any(|a| a.vector().dot(v) > 35f64.to_radians().cos())
        };
        if near_axis(mirror * frame.up()) || near_axis(mirror * frame.front()) {
            continue; // the mirror brought it near an axis: it snaps
        }
        assert!(close(mirrored.up(), mirror * frame.up()));
        assert!(close(mirrored.front(), mirror * frame.front()));
        assert!((frame.rotation().determinant() - 1.0).abs() < 1e-9);
        assert!((mirrored.rotation().determinant() - 1.0).abs() < 1e-9);
    }
}

#[test]
fn what_is_given_is_kept_and_the_rest_detected() {
    let body = asset("a.obj");
    let smpl = Frame::from_axes(Axis::PosY, Axis::PosZ).unwrap();
    let file = moved(&body, smpl.rotation().transpose(), Vec3::ZERO);
    let up_given = Frame::detect_with(&file, Some(Axis::PosY), None).unwrap();
    assert_eq!(up_given, smpl);
    let front_given = Frame::detect_with(&file, None, Some(Axis::PosZ)).unwrap();
    assert_eq!(front_given, smpl);
    // Both given: taken as they are, even where the body says otherwise.
    let told = Frame::detect_with(&file, Some(Axis::PosX), Some(Axis::NegY)).unwrap();
    assert_eq!((told.up(), told.front()), (DVec3::X, DVec3::NEG_Y));
    let parallel = Frame::detect_with(&file, Some(Axis::PosX), Some(Axis::NegX));
    assert!(parallel.unwrap_err().to_string().contains("parallel"));
}

#[test]
fn the_rotation_takes_up_to_z_and_front_to_minus_y() {
    let frame = Frame::new(DVec3::new(1.0, 2.0, 0.5), DVec3::new(0.3, -0.1, 0.2)).unwrap();
    let r = frame.rotation();
    assert!(close(r * frame.up(), DVec3::Z));
    assert!(close(r * frame.front(), DVec3::NEG_Y));
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    let p = [Vec3::new(0.2, -0.7, 1.3)];
    assert!(frame.from_canonical(&frame.to_canonical(&p))[0].distance(p[0]) < 1e-6);
}
