//! The orientation error of a 6-D pose task.
//!
//! We use the rotation vector (logarithmic map) of the relative rotation from
//! the current to the desired tool attitude, in `{n}`:
//!
//! `e_o = log(R_d R^T)^v = theta k`, `R_d R^T = exp(S(theta k))`, `theta in [0, pi]`.
//!
//! Why this choice: `e_o` is in the same frame and units as the angular rows of
//! the geometric Jacobian (world-frame angular velocity, rad), so the closed
//! loop `w = w_d + K_o e_o` of Eq. (16) turns the tool about the shortest
//! axis at a rate proportional to the angle itself; it is exact for large
//! errors (its norm is the rotation angle), and its derivative at `e_o = 0` is
//! `e_o' = w_d - w`. The quaternion vector part (Siciliano's
//! `eta e_d - eta_d e - S(e_d) e`) equals `sin(theta/2) k` and so loses gain
//! and saturates as the error grows; the Euler-angle difference is singular.
//! `e_o` is computed from the error quaternion `q_e = q_d q^-1`, taken with
//! `eta_e >= 0` (the shorter of the two rotations): `e_o = 2 atan2(|e_e|, eta_e)
//! e_e / |e_e|`, with the limit `2 e_e` for small errors. At exactly `theta =
//! pi` both axes `+-k` are minimisers; the sign follows `e_e`.

use nalgebra::{UnitQuaternion, Vector3};

/// `e_o = log(R_d R^T)^v` in `{n}` (rad), see the module docs. `desired` and
/// `current` rotate the tool frame into `{n}`.
pub fn orientation_error(
    desired: &UnitQuaternion<f64>,
    current: &UnitQuaternion<f64>,
) -> Vector3<f64> {
    let qe = desired * current.inverse();
    let q = qe.quaternion();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    // theta / sin(theta/2) -> 2 + theta^2 / 12 as s -> 0.
    let gain = if s < 1e-8 { 2.0 } else { 2.0 * s.atan2(w) / s };
    v * gain
}
