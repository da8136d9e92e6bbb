//! Which frame of a motion is posed most like a body: where a motion is anchored when it is put
//! on a body of other faces (the whole path is surest where the two poses are nearest).

use glam::Vec3;

use crate::error::{GeomError, Result};
use crate::frame::Axes;
use crate::mesh::{Mesh, bounding_box_center};
use crate::surface::{Surface, area_scale};

/// Up to how many frames, evenly spaced, and how many vertices of each, [`nearest_pose()`]
/// compares with the body.
const CANDIDATES: usize = 32;
const POINTS: usize = 1000;

/// The index of the frame of `frames` (one motion: one topology, one frame and unit) whose
/// pose is nearest `shape`'s own: the frames (their frame read from the first) and the shape
/// turned into the canonical frame by `axes` ([`Axes::frame_of`]), each frame matched at the
/// shape's area ([`area_scale`]), both centred on their bounding boxes, and compared by
/// the mean two-way nearest distance of up to a thousand of their vertices; up to 32 frames,
/// evenly spaced, are compared. Errors: no frame, or a frame that cannot be read.
///
/// ```
/// use glam::Vec3;
/// use iep_geom::{Axes, Axis, nearest_pose, primitives};
/// let body = primitives::cylinder(12, 16, 0.2, 1.8);
/// // A motion of the body bent more and more, out of order; the shape is the body straight.
/// let bent = |k: f32| {
///     let p = body.positions().iter().map(|&p| p + Vec3::X * (p.z * p.z * 0.3 * k));
///     body.with_positions(p.collect()).unwrap()
/// };
/// let frames: Vec<_> = [3.0, 2.0, 0.0, 1.0].into_iter().map(bent).collect();
/// let axes = Axes { up: Some(Axis::PosZ), front: Some(Axis::NegY) };
/// assert_eq!(nearest_pose(&frames, &body, axes).unwrap(), 2);
/// ```
pub fn nearest_pose(frames: &[Mesh], shape: &Mesh, axes: Axes) -> Result<usize> {
    let Some(first) = frames.first() else {
        return Err(GeomError::InvalidArgument(
            "a motion needs a frame at least".into(),
        ));
    };
    let own = axes.frame_of(first)?;
    let theirs = axes.frame_of(shape)?;
    let target = sample(&theirs.to_canonical(shape.positions()), 1.0);
    let target_tree = Surface::of_points(&target);
    let step = frames.len().div_ceil(CANDIDATES).max(1);
    let mut best = (0, f32::INFINITY);
    for k in (0..frames.len()).step_by(step) {
        let scale = area_scale(frames[k].area(), shape.area()) as f32;
        let points = sample(&own.to_canonical(frames[k].positions()), scale);
        let distance = mean_nearest(&points, &target_tree)
            + mean_nearest(&target, &Surface::of_points(&points));
        if distance < best.1 {
            best = (k, distance);
        }
    }
    Ok(best.0)
}

/// Up to [`POINTS`] of `points`, evenly spaced in their order, centred on the bounding box of
/// all and scaled by `scale`.
fn sample(points: &[Vec3], scale: f32) -> Vec<Vec3> {
    let centre = bounding_box_center(points);
    let step = points.len().div_ceil(POINTS).max(1);
    points
        .iter()
        .step_by(step)
        .map(|&p| (p - centre) * scale)
        .collect()
}

/// The mean distance from each of `from` to the nearest point of `to`.
fn mean_nearest(from: &[Vec3], to: &Surface) -> f32 {
    let sum: f32 = from
        .iter()
        .filter_map(|&p| to.closest(p, None).map(|hit| hit.point.distance(p)))
        .sum();
    sum / from.len().max(1) as f32
}
