//! Rotations: the nearest one to a matrix (the ARAP local step) and powers of one.

use glam::{DMat3, DQuat, DVec3};

/// The rotation nearest (in the Frobenius norm) to `m`: `U Vᵀ` from the SVD `m = U Σ Vᵀ`, with
/// the column of `U` of the smallest singular value negated where that is needed for
/// `det = +1` (a reflection is never returned).
///
/// Where `det m > 0` (nearly every one-ring covariance of the ARAP local step) `U Vᵀ` is the
/// orthogonal polar factor of `m`, found by Higham's scaled Newton iteration
/// `X ← (γ X + X⁻ᵀ / γ) / 2`, about five times faster than a 3 × 3 SVD; a matrix that is
/// singular, a reflection or too ill-conditioned for the iteration goes through the SVD.
///
/// ```
/// use glam::{DMat3, DVec3};
/// let turn = DMat3::from_rotation_x(0.7);
/// let stretched = turn * DMat3::from_diagonal(DVec3::new(2.0, 0.5, 1.0));
/// let r = iep_geom::arap::nearest_rotation(stretched);
/// assert!((r - turn).to_cols_array().iter().all(|d| d.abs() < 1e-12));
/// // A reflection's nearest rotation has det +1.
/// let mirror = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -0.1));
/// assert!((iep_geom::arap::nearest_rotation(mirror).determinant() - 1.0).abs() < 1e-12);
/// ```
pub fn nearest_rotation(m: DMat3) -> DMat3 {
    polar_rotation(m).unwrap_or_else(|| svd_rotation(m))
}

/// The orthogonal polar factor of `m` by scaled Newton iteration, or `None` where `det m` is
/// not clearly positive (relative to `‖m‖³`) or the iteration has not converged in 20 steps.
fn polar_rotation(m: DMat3) -> Option<DMat3> {
    const SINGULAR: f64 = 1e-9;
    let norm = frobenius(m);
    if !(norm.is_finite() && m.determinant() > SINGULAR * norm * norm * norm) {
        return None;
    }
    let mut x = m * (1.0 / norm);
    // Quadratic convergence: after a step under 1e-7 one more lands at rounding level.
    let mut converging = false;
    for _ in 0..20 {
        // X⁻ᵀ is the cofactor matrix over the determinant.
        let cofactor = DMat3::from_cols(
            x.y_axis.cross(x.z_axis),
            x.z_axis.cross(x.x_axis),
            x.x_axis.cross(x.y_axis),
        );
        let det = x.x_axis.dot(cofactor.x_axis);
        let inverse_transpose = cofactor * (1.0 / det);
        let gamma = (frobenius(inverse_transpose) / frobenius(x)).sqrt();
        let next = (x * gamma + inverse_transpose * (1.0 / gamma)) * 0.5;
        let step = frobenius(next - x);
        x = next;
        if converging {
            return Some(x);
        }
        converging = step < 1e-7;
    }
    None
}

/// [`nearest_rotation`] through nalgebra's SVD: any matrix, reflections and singular ones
/// included.
fn svd_rotation(m: DMat3) -> DMat3 {
    let m = nalgebra::Matrix3::from_column_slice(&m.to_cols_array());
    let svd = m.svd_unordered(true, true);
    let (mut u, v_t) = (
        svd.u.expect("u was asked for"),
        svd.v_t.expect("v was asked for"),
    );
    if (u * v_t).determinant() < 0.0 {
        let smallest = svd.singular_values.imin();
        u.column_mut(smallest).neg_mut();
    }
    DMat3::from_cols_slice((u * v_t).as_slice())
}

fn frobenius(m: DMat3) -> f64 {
    m.to_cols_array().iter().map(|d| d * d).sum::<f64>().sqrt()
}

/// `r` raised to the power `t`: the rotation about the same axis by `t` times the angle
/// (identity at 0, `r` at 1; any real `t`). The angle is the short way round, at most 180°.
///
/// ```
/// use glam::DMat3;
/// let half = iep_geom::arap::rotation_power(DMat3::from_rotation_z(0.8), 0.5);
/// assert!((half - DMat3::from_rotation_z(0.4)).to_cols_array().iter().all(|d| d.abs() < 1e-12));
/// ```
pub fn rotation_power(r: DMat3, t: f64) -> DMat3 {
    let q = DQuat::from_mat3(&r).normalize();
    // q and −q are the same rotation; with w ≥ 0 the angle is in [0, π].
    let q = if q.w < 0.0 { -q } else { q };
    let (axis, angle) = q.to_axis_angle();
    DMat3::from_axis_angle(axis, angle * t)
}

/// The outer product `a bᵀ`.
pub(super) fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Where `det m > 0` the Newton path answers, and it answers what the SVD does, down to
        /// a one-ring that is nearly flat (the smallest singular value 1e-5 of the largest).
        #[test]
        fn the_polar_iteration_agrees_with_the_svd(
            angles in prop::array::uniform3(-3.0f64..3.0),
            other in prop::array::uniform3(-3.0f64..3.0),
            stretch in prop::array::uniform2(0.1f64..10.0),
            flatness in -4.0f64..0.0,
        ) {
            let turn = |a: [f64; 3]| DMat3::from_euler(glam::EulerRot::XYZ, a[0], a[1], a[2]);
            let singular = DVec3::new(1.0, stretch[0], stretch[1]) * DVec3::new(1.0, 1.0, 10f64.powf(flatness));
            let m = turn(angles) * DMat3::from_diagonal(singular) * turn(other).transpose();
            let fast = polar_rotation(m);
            prop_assert!(fast.is_some(), "the iteration gave up on {m:?}");
            let gap = (fast.unwrap() - svd_rotation(m)).to_cols_array().iter().fold(0.0f64, |g, d| g.max(d.abs()));
            prop_assert!(gap < 1e-9, "{gap}");
        }
    }

    #[test]
    fn reflections_and_singular_matrices_go_through_the_svd() {
        let mirror = DMat3::from_diagonal(DVec3::new(1.0, 2.0, -0.5));
        assert!(polar_rotation(mirror).is_none());
        let flat = DMat3::from_diagonal(DVec3::new(1.0, 2.0, 0.0));
        assert!(polar_rotation(flat).is_none());
        assert!(polar_rotation(DMat3::from_diagonal(DVec3::splat(f64::NAN))).is_none());
        // Both still get a rotation.
        for m in [mirror, flat] {
            assert!((nearest_rotation(m).determinant() - 1.0).abs() < 1e-12);
        }
    }
}
