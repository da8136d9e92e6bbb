//! The ARAP solver and the pose transfer against closed-form cases.

use super::*;
use crate::primitives;
use glam::Quat;
use proptest::prelude::*;

const RINGS: usize = 21;
const SEGMENTS: usize = 16;
const LENGTH: f32 = 4.0;

fn body() -> Mesh {
    crate::load_mesh(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/body_6890.obj"
    ))
    .expect("the bundled body")
}

/// `mesh` bent about the y axis so that its z axis (the tube's centre line, `0..LENGTH`)
/// becomes a quarter circle of the same length: isometric along the centre line.
fn bend(mesh: &Mesh) -> Mesh {
    let radius = LENGTH / std::f32::consts::FRAC_PI_2;
    let bent = mesh
        .positions()
        .iter()
        .map(|p| {
            let theta = p.z / radius;
            let centre = Vec3::new(radius * (1.0 - theta.cos()), 0.0, radius * theta.sin());
            let outward = Vec3::new(theta.cos(), 0.0, -theta.sin());
            centre + outward * p.x + Vec3::Y * p.y
        })
        .collect();
    mesh.with_positions(bent).unwrap()
}

fn ring_centre(mesh: &Mesh, ring: usize) -> Vec3 {
    let ring = &mesh.positions()[ring * SEGMENTS..(ring + 1) * SEGMENTS];
    ring.iter().sum::<Vec3>() / SEGMENTS as f32
}

fn mean_ring_radius(mesh: &Mesh) -> f32 {
    let total: f32 = (0..RINGS)
        .map(|ring| {
            let centre = ring_centre(mesh, ring);
            mesh.positions()[ring * SEGMENTS..(ring + 1) * SEGMENTS]
                .iter()
                .map(|p| p.distance(centre))
                .sum::<f32>()
        })
        .sum();
    total / (RINGS * SEGMENTS) as f32
}

/// The direction of the tube's centre line at its far end.
fn end_direction(mesh: &Mesh) -> Vec3 {
    (ring_centre(mesh, RINGS - 1) - ring_centre(mesh, RINGS - 2)).normalize()
}

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

fn moved(mesh: &Mesh, turn: Quat, shift: Vec3) -> Mesh {
    mesh.with_positions(mesh.positions().iter().map(|&p| turn * p + shift).collect())
        .unwrap()
}

#[test]
fn the_shape_as_its_own_pose_comes_back_unchanged() {
    let shape = body();
    let result = correspondence_transfer(&shape, &shape, &TransferOptions::default()).unwrap();
    let error = max_distance(result.positions(), shape.positions());
    assert!(error < 1e-5, "moved by up to {error}");
}

#[test]
fn a_rigid_motion_of_the_pose_moves_the_result_rigidly() {
    let shape = primitives::cylinder(RINGS, SEGMENTS, 0.5, LENGTH);
    let pose = bend(&primitives::cylinder(RINGS, SEGMENTS, 0.2, LENGTH));
    let options = TransferOptions::default();
    let result = correspondence_transfer(&pose, &shape, &options).unwrap();
    let (turn, shift) = (
        Quat::from_euler(glam::EulerRot::YXZ, 0.4, -1.1, 2.0),
        Vec3::new(3.0, -1.0, 0.5),
    );
    let moved_result =
        correspondence_transfer(&moved(&pose, turn, shift), &shape, &options).unwrap();
    let error = max_distance(
        moved_result.positions(),
        moved(&result, turn, shift).positions(),
    );
    assert!(error < 1e-4, "off a rigid motion by {error}");
    // And the shape's own rigid motion comes back as that motion.
    let rigid = correspondence_transfer(&moved(&shape, turn, shift), &shape, &options).unwrap();
    let error = max_distance(rigid.positions(), moved(&shape, turn, shift).positions());
    assert!(error < 1e-4, "off the shape's rigid motion by {error}");
}

#[test]
fn a_bend_of_a_thin_tube_bends_a_fat_tube_and_keeps_its_radius() {
    let shape = primitives::cylinder(RINGS, SEGMENTS, 0.5, LENGTH);
    let pose = bend(&primitives::cylinder(RINGS, SEGMENTS, 0.2, LENGTH));
    let result = correspondence_transfer(&pose, &shape, &TransferOptions::default()).unwrap();
    let radius = mean_ring_radius(&result);
    assert!(
        (radius - 0.5).abs() < 0.01,
        "radius {radius}, the shape's is 0.5"
    );
    // The far end points where the pose's does (a quarter turn), not where the shape's does.
    let angle = end_direction(&result)
        .angle_between(end_direction(&pose))
        .to_degrees();
    assert!(angle < 3.0, "end direction {angle}° off the pose's");
    assert!(
        end_direction(&shape)
            .angle_between(end_direction(&pose))
            .to_degrees()
            > 80.0
    );
    // The tube keeps its length along the centre line.
    let arc: f32 = (1..RINGS)
        .map(|r| ring_centre(&result, r).distance(ring_centre(&result, r - 1)))
        .sum();
    assert!(
        (arc - LENGTH).abs() < 0.02 * LENGTH,
        "centre line {arc} long"
    );
}

#[test]
fn meshes_of_other_topologies_are_refused_with_a_typed_error() {
    let shape = primitives::icosphere(2);
    let fewer = primitives::icosphere(1);
    let err = correspondence_transfer(&fewer, &shape, &TransferOptions::default()).unwrap_err();
    assert!(matches!(err, GeomError::TopologyMismatch(_)), "{err}");
    // The same vertex count with other faces.
    let mut faces = shape.faces().to_vec();
    faces[3].swap(0, 1);
    let flipped = Mesh::new(shape.positions().to_vec(), faces).unwrap();
    let err = correspondence_transfer(&flipped, &shape, &TransferOptions::default()).unwrap_err();
    assert!(err.to_string().contains("face 3"), "{err}");
}

#[test]
fn bad_options_and_constraints_are_named() {
    let mesh = primitives::icosphere(1);
    let no_iterations = TransferOptions {
        iterations: 0,
        ..Default::default()
    };
    assert!(matches!(
        ShapeTransfer::new(&mesh, no_iterations),
        Err(GeomError::InvalidArgument(_))
    ));
    let zero_weight = TransferOptions {
        position_weight: 0.0,
        ..Default::default()
    };
    assert!(matches!(
        ShapeTransfer::new(&mesh, zero_weight),
        Err(GeomError::InvalidArgument(_))
    ));
    let none = Arap::new(&mesh, &Constraints::default()).unwrap_err();
    assert!(
        none.to_string().contains("at least one constrained vertex"),
        "{none}"
    );
    let out = Arap::new(
        &mesh,
        &Constraints {
            hard: vec![42],
            soft: vec![],
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            out,
            GeomError::VertexOutOfRange {
                vertex: 42,
                vertex_count: 42
            }
        ),
        "{out}"
    );
    let twice = Arap::new(
        &mesh,
        &Constraints {
            hard: vec![3],
            soft: vec![(3, 1.0)],
        },
    )
    .unwrap_err();
    assert!(twice.to_string().contains("vertex 3"), "{twice}");
    let negative = Arap::new(
        &mesh,
        &Constraints {
            hard: vec![],
            soft: vec![(1, -1.0)],
        },
    )
    .unwrap_err();
    assert!(negative.to_string().contains("vertex 1"), "{negative}");
    let arap = Arap::new(
        &mesh,
        &Constraints {
            hard: vec![0],
            soft: vec![],
        },
    )
    .unwrap();
    let short = arap.rotations(&mesh.positions()[1..]).unwrap_err();
    assert!(matches!(short, GeomError::TopologyMismatch(_)), "{short}");
}

/// Meshes of several parts side by side: each part a grid of 4 × 4 cells of 0.25, the next
/// one `gap` further along x.
fn parts(count: usize, gap: f32) -> Mesh {
    let one = primitives::grid(4, 4, 0.25);
    let (mut positions, mut faces) = (Vec::new(), Vec::new());
    for k in 0..count {
        let offset = positions.len() as u32;
        let shift = Vec3::X * k as f32 * (1.0 + gap);
        positions.extend(one.positions().iter().map(|&p| p + shift));
        faces.extend(one.faces().iter().map(|f| f.map(|i| i + offset)));
    }
    Mesh::new(positions, faces).unwrap()
}

#[test]
fn a_body_without_a_constraint_is_refused() {
    // Two clusters of two parts each, far apart: parts link within a cluster, not across.
    let near = parts(2, 0.1);
    let n = near.vertex_count();
    let far: Vec<Vec3> = near
        .positions()
        .iter()
        .map(|&p| p + Vec3::Y * 50.0)
        .collect();
    let faces: Vec<[u32; 3]> = near
        .faces()
        .iter()
        .copied()
        .chain(near.faces().iter().map(|f| f.map(|i| i + n as u32)))
        .collect();
    let four = Mesh::new([near.positions(), &far[..]].concat(), faces).unwrap();
    let err = Arap::with_linked_parts(
        &four,
        &Constraints {
            hard: vec![0],
            soft: vec![],
        },
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains(&format!("component of vertex {n}")),
        "{err}"
    );
    // Held in each cluster, every part is held.
    let held = Constraints {
        hard: vec![0, n as u32],
        soft: vec![],
    };
    assert!(Arap::with_linked_parts(&four, &held).is_ok());
    // Unlinked, each part is its own body.
    assert!(Arap::new(&four, &held).is_err());
}

#[test]
fn parts_near_each_other_are_linked_and_move_as_one() {
    let two = parts(2, 0.1);
    let all = Constraints::soft_everywhere(two.vertex_count(), 1.0);
    let arap = Arap::with_linked_parts(&two, &all).unwrap();
    assert!(arap.springs.link_count() >= 5, "{arap:?}"); // along the facing rows
    assert_eq!(Arap::new(&two, &all).unwrap().springs.link_count(), 0);
    // Hold the first part turned a quarter about z: the second, unconstrained, turns with it.
    let first: Vec<u32> = (0..25).collect();
    let turn = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let targets: Vec<Vec3> = two.positions().iter().map(|&p| turn * p).collect();
    let held = Arap::with_linked_parts(
        &two,
        &Constraints {
            hard: first,
            soft: vec![],
        },
    )
    .unwrap();
    let moved = held.deform(two.positions(), &targets, 200).unwrap();
    assert!(
        max_distance(&moved, &targets) < 0.02,
        "{}",
        max_distance(&moved, &targets)
    );
}

#[test]
fn a_pose_that_pulls_one_part_away_leaves_it_attached() {
    // The pose source moves the second part 1 away: no rotation anywhere, so the transfer with
    // linked parts rebuilds the rest shape's layout, gap included; without links the part
    // follows the pose source.
    let two = parts(2, 0.1);
    let pulled = two
        .with_positions(
            two.positions()
                .iter()
                .enumerate()
                .map(|(i, &p)| if i >= 25 { p + Vec3::X } else { p })
                .collect(),
        )
        .unwrap();
    let linked = TransferOptions {
        link_parts: true,
        ..TransferOptions::default()
    };
    let result = correspondence_transfer(&pulled, &two, &linked).unwrap();
    let gap = |m: &[Vec3]| m[25].x - m[4].x; // first column of part two, last of part one
    assert!((gap(result.positions()) - gap(two.positions())).abs() < 0.01);
    let apart = correspondence_transfer(&pulled, &two, &TransferOptions::default()).unwrap();
    assert!((gap(apart.positions()) - gap(pulled.positions())).abs() < 0.01);
    assert!((gap(pulled.positions()) - gap(two.positions()) - 1.0).abs() < 1e-6);
}

#[test]
fn handles_move_a_strip_and_the_energy_falls_with_iterations() {
    let strip = primitives::grid(16, 2, 0.125);
    let (left, right): (Vec<u32>, Vec<u32>) = (0..strip.vertex_count() as u32)
        .filter(|&v| {
            strip.positions()[v as usize].x < 0.01 || strip.positions()[v as usize].x > 1.99
        })
        .partition(|&v| strip.positions()[v as usize].x < 1.0);
    let constraints = Constraints {
        hard: left.clone(),
        soft: right.iter().map(|&v| (v, 1e3)).collect(),
    };
    let arap = Arap::new(&strip, &constraints).unwrap();
    // Swing the right end up by a quarter turn about the left end (an isometric target).
    let turn = Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2);
    let mut targets = strip.positions().to_vec();
    for &v in &right {
        targets[v as usize] = turn * targets[v as usize];
    }
    let energy = |x: &[Vec3]| -> f64 {
        let r = arap.rotations(x).unwrap();
        (0..x.len())
            .flat_map(|a| {
                arap.springs
                    .ring(strip.topology(), a)
                    .map(move |(b, w)| (a, b, w))
            })
            .map(|(a, b, w)| {
                let s = (strip.positions()[a] - strip.positions()[b]).as_dvec3();
                let d = (x[a] - x[b]).as_dvec3();
                w * (d - r[a] * s).length_squared()
            })
            .sum()
    };
    let one = arap.deform(strip.positions(), &targets, 1).unwrap();
    let many = arap.deform(strip.positions(), &targets, 30).unwrap();
    assert!(
        energy(&many) < 0.5 * energy(&one),
        "{} then {}",
        energy(&one),
        energy(&many)
    );
    for &v in &left {
        assert_eq!(many[v as usize], strip.positions()[v as usize]);
    }
    for &v in &right {
        assert!(many[v as usize].distance(targets[v as usize]) < 0.02);
    }
    // After many iterations the strip is nearly rigid: edge lengths kept within 5 %.
    for (&[a, b], rest) in strip.topology().edges().iter().zip(strip.edge_lengths()) {
        let length = many[a as usize].distance(many[b as usize]);
        assert!(
            (length / rest - 1.0).abs() < 0.05,
            "edge {a}-{b}: {length} against {rest}"
        );
    }
}

#[test]
fn blending_the_rotations_walks_from_the_shape_to_the_transfer() {
    let shape = primitives::cylinder(RINGS, SEGMENTS, 0.5, LENGTH);
    let pose = bend(&primitives::cylinder(RINGS, SEGMENTS, 0.2, LENGTH));
    let transfer = ShapeTransfer::new(&shape, TransferOptions::default()).unwrap();
    let rotations = transfer.rotations(&pose).unwrap();
    let at = |t| transfer.solve_blend(&pose, &rotations, t).unwrap();
    assert!(max_distance(at(0.0).positions(), shape.positions()) < 1e-4);
    assert!(
        max_distance(
            at(1.0).positions(),
            transfer.transfer(&pose).unwrap().positions()
        ) < 1e-5
    );
    // Half way, the far end has turned about half the quarter turn.
    let half = end_direction(&at(0.5)).angle_between(Vec3::Z).to_degrees();
    assert!((half - 45.0).abs() < 4.0, "{half}°");
    let beyond = end_direction(&at(1.5)).angle_between(Vec3::Z).to_degrees();
    assert!((beyond - 135.0).abs() < 6.0, "{beyond}°");
}

#[test]
fn rotation_powers_compose() {
    let r = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.1);
    let close = |a: DMat3, b: DMat3| (a - b).to_cols_array().iter().all(|d| d.abs() < 1e-10);
    assert!(close(rotation_power(r, 0.0), DMat3::IDENTITY));
    assert!(close(rotation_power(r, 1.0), r));
    assert!(close(rotation_power(r, 2.0), r * r));
    assert!(close(rotation_power(r, -1.0), r.transpose()));
}

#[test]
fn a_rotation_power_takes_the_short_way_round() {
    // glam's quaternion of a 100° turn about −x has w < 0: read as it comes, its half is a
    // 130° turn about +x.
    let close = |a: DMat3, b: DMat3| (a - b).to_cols_array().iter().all(|d| d.abs() < 1e-10);
    let r = DMat3::from_axis_angle(-DVec3::X, 100f64.to_radians());
    let half = DMat3::from_axis_angle(-DVec3::X, 50f64.to_radians());
    assert!(close(rotation_power(r, 0.5), half));
    // Every turn under 180°, about axes all round: the half is half the angle, twice is r.
    for i in 0..200 {
        let (a, b) = (f64::from(i) * 0.7, f64::from(i) * 1.3);
        let axis = DVec3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos());
        let angle = 0.05 + 3.0 * f64::from(i) / 200.0;
        let r = DMat3::from_axis_angle(axis, angle);
        let half = rotation_power(r, 0.5);
        assert!(close(half * half, r), "turn {i}");
        assert!(
            close(half, DMat3::from_axis_angle(axis, angle / 2.0)),
            "turn {i}"
        );
    }
}

proptest! {
    #[test]
    fn nearest_rotation_is_a_rotation_that_no_other_beats(
        entries in prop::array::uniform9(-1.0f64..1.0),
        angles in prop::array::uniform3(-3.0f64..3.0),
    ) {
        let m = DMat3::from_cols_array(&entries);
        let r = nearest_rotation(m);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-9);
        prop_assert!((r.transpose() * r - DMat3::IDENTITY).to_cols_array().iter().all(|d| d.abs() < 1e-9));
        // It maximises tr(Rᵀ M) over rotations: try another one.
        let other = DMat3::from_euler(glam::EulerRot::XYZ, angles[0], angles[1], angles[2]);
        let score = |q: DMat3| (q.transpose() * m).to_cols_array().iter().step_by(4).sum::<f64>();
        prop_assert!(score(r) >= score(other) - 1e-9);
    }
}
