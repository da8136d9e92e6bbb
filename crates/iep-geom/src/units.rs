//! Units: a model reads bodies at the size it was trained at, and meshes come in metres,
//! decimetres (MakeHuman's default export), centimetres or millimetres. [`unit_factor`] reads
//! which from a mesh's size alone, in steps of ten, so that a body that is only taller,
//! shorter or otherwise posed than the model's training bodies is never rescaled.

use glam::Vec3;

use crate::mesh::bounding_box;

/// The power of ten by which `points` are multiplied to be in the units of a model trained
/// on bodies whose half largest bounding-box extent was at most `reference` (the model's
/// normalisation scale): the power that brings the points' own half largest extent nearest
/// to `reference` (in ratio), so 1 for a body in the model's units, 0.1 for the same body in
/// decimetres, 0.01 in centimetres, 10 the other way. A body keeps its units while its size is
/// within a factor of √10 either side of `reference`. 1 for an empty or degenerate set, or a
/// `reference` that is not positive and finite.
///
/// ```
/// use glam::Vec3;
/// use iep_geom::units::unit_factor;
/// // A body 1.7 units tall, for a model whose training bodies reached 2 m (scale 1).
/// let metres = [Vec3::ZERO, Vec3::new(0.4, 0.3, 1.7)];
/// assert_eq!(unit_factor(&metres, 1.0), 1.0);
/// let decimetres = metres.map(|p| p * 10.0);
/// assert_eq!(unit_factor(&decimetres, 1.0), 0.1);
/// let millimetres = metres.map(|p| p * 1000.0);
/// assert!((unit_factor(&millimetres, 1.0) - 1e-3).abs() < 1e-15);
/// assert_eq!(unit_factor(&metres.map(|p| p * 0.01), 1.0), 100.0);
/// ```
pub fn unit_factor(points: &[Vec3], reference: f64) -> f64 {
    let (lo, hi) = bounding_box(points);
    let half_extent = f64::from((hi - lo).max_element()) / 2.0;
    if !(half_extent.is_finite() && half_extent > 0.0 && reference.is_finite() && reference > 0.0) {
        return 1.0;
    }
    10f64.powi(-(half_extent / reference).log10().round() as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_within_root_ten_of_the_reference_keep_their_units() {
        let body = |height: f32| [Vec3::ZERO, Vec3::new(0.2, 0.1, 1.0) * height];
        // Half extents 0.35 and 2.9 of a reference 1.05: within √10 (3.16) either side.
        assert_eq!(unit_factor(&body(0.7), 1.05), 1.0);
        assert_eq!(unit_factor(&body(5.8), 1.05), 1.0);
        // Past it, a step of ten.
        assert_eq!(unit_factor(&body(7.0), 1.05), 0.1);
        assert_eq!(unit_factor(&body(0.6), 1.05), 10.0);
        // Centimetres and microns.
        assert!((unit_factor(&body(170.0), 1.05) - 0.01).abs() < 1e-12);
        assert!((unit_factor(&body(1.7e-6), 1.05) - 1e6).abs() < 1e-3);
    }

    #[test]
    fn nothing_to_measure_is_left_as_it_is() {
        assert_eq!(unit_factor(&[], 1.0), 1.0);
        assert_eq!(unit_factor(&[Vec3::ONE, Vec3::ONE], 1.0), 1.0);
        assert_eq!(unit_factor(&[Vec3::ZERO, Vec3::ONE], 0.0), 1.0);
        assert_eq!(unit_factor(&[Vec3::ZERO, Vec3::ONE], f64::NAN), 1.0);
        assert_eq!(
            unit_factor(&[Vec3::ZERO, Vec3::splat(f32::INFINITY)], 1.0),
            1.0
        );
    }
}
