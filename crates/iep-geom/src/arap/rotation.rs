//! Rotations: the nearest one to a matrix (the ARAP local step) and powers of one.

use glam::{DMat3, DQuat, DVec3};

/// The rotation nearest (in the Frobenius norm) to `m`: `U Vᵀ` from the SVD `m = U Σ Vᵀ`, with
/// the column of `U` of the smallest singular value negated where that is needed for
/// `det = +1` (a reflection is never returned).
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
