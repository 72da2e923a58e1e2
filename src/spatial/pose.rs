//! The vehicle's 6-DOF pose and Fossen's kinematic map `eta' = J(eta) nu`.
//!
//! The pose is the position `p = [x y z]` of the body origin in `{n}` (NED, m)
//! and the unit quaternion `q = [eta e1 e2 e3]` (scalar first, Fossen 2011,
//! Sec. 2.2.2) that rotates `{b}` into `{n}`, `R = R(q)`. A quaternion has no
//! singular attitude, unlike the zyx Euler angles whose rate map `T(Theta)`
//! divides by `cos(theta)` and fails at pitch +-90 deg: the kinematics are
//! valid in the whole operating envelope, Euler angles are for display only
//! ([`VehiclePose::euler`]).
//!
//! With `nu = [u v w p q r]` the body-frame velocity (m/s, rad/s) and the
//! 7-vector `eta = [x y z eta e1 e2 e3]`:
//!
//! `eta' = J(eta) nu`, `J = [[R(q), 0], [0, T(q)]]` (7 x 6),
//! `T(q) = 1/2 [[-e^T], [eta E + S(e)]]` (Fossen 2011, Eqs. 2.40-2.41 and 2.83),
//!
//! i.e. `p' = R v` and `q' = 1/2 q (x) [0, w]`. `T(q)` keeps `|q| = 1`
//! (`q^T T(q) = 0`).
//!
//! Orientation derivatives elsewhere in [`crate::spatial`] are taken with
//! respect to a body-frame rotation vector `delta`: `R -> R exp(S(delta))`
//! ([`VehiclePose::rotated_body`]), the perturbation whose rate is the body
//! angular velocity `[p q r]`.

use nalgebra::{Matrix3, Quaternion, SMatrix, UnitQuaternion, Vector3};

use crate::control_loop::memory::invalid_memory;
use crate::control_loop::StationMemory;
use crate::error::{Error, Result};

/// Position and attitude of the vehicle in `{n}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehiclePose {
    /// Body origin in `{n}` (m).
    pub position: Vector3<f64>,
    /// Rotation `{b} -> {n}`.
    pub orientation: UnitQuaternion<f64>,
}

impl Default for VehiclePose {
    fn default() -> Self {
        VehiclePose {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
        }
    }
}

impl VehiclePose {
    /// A pose from its position and attitude.
    pub fn new(position: Vector3<f64>, orientation: UnitQuaternion<f64>) -> Self {
        VehiclePose {
            position,
            orientation,
        }
    }

    /// A pose from the position and zyx Euler angles `roll, pitch, yaw`
    /// (Fossen's `phi, theta, psi`, rad): `R = Rz(psi) Ry(theta) Rx(phi)`.
    pub fn from_euler(position: Vector3<f64>, roll: f64, pitch: f64, yaw: f64) -> Self {
        VehiclePose::new(
            position,
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        )
    }

    /// A pose from Fossen's 7-vector `[x y z eta e1 e2 e3]`; the quaternion is
    /// normalised. Refuses non-finite entries and a zero quaternion.
    pub fn from_eta(eta: &[f64; 7]) -> Result<Self> {
        if !eta.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite { what: "eta" });
        }
        let q = Quaternion::new(eta[3], eta[4], eta[5], eta[6]);
        if q.norm() < 1e-12 {
            return Err(Error::invalid("eta", "the quaternion is zero"));
        }
        Ok(VehiclePose::new(
            Vector3::new(eta[0], eta[1], eta[2]),
            UnitQuaternion::from_quaternion(q),
        ))
    }

    /// The pose of a measured configuration's `x[..7]` (position in `{n}`,
    /// m; quaternion `[w, i, j, k]`, not zero): the quaternion kept bit for
    /// bit when it is unit to rounding (`|1 - |q|| <= 1e-9`, as the `eta` of
    /// a pose is), normalised otherwise.
    pub fn of_measured(x: &[f64]) -> Self {
        let q = Quaternion::new(x[3], x[4], x[5], x[6]);
        let orientation = if (q.norm() - 1.0).abs() <= UNIT_TOL {
            UnitQuaternion::new_unchecked(q)
        } else {
            UnitQuaternion::from_quaternion(q)
        };
        VehiclePose::new(Vector3::new(x[0], x[1], x[2]), orientation)
    }

    /// Normalise the quaternion `[eta e1 e2 e3]` of a measured attitude (or
    /// of a configuration's `x[3..7]`) in place, refusing a zero one as the
    /// invalid `what`.
    pub fn normalize_quaternion(q: &mut [f64; 4], what: &'static str) -> Result<()> {
        let raw = Quaternion::new(q[0], q[1], q[2], q[3]);
        if raw.norm() < 1e-12 {
            return Err(Error::invalid(
                what,
                "the measured attitude quaternion is zero",
            ));
        }
        let u = UnitQuaternion::from_quaternion(raw);
        *q = [u.w, u.i, u.j, u.k];
        Ok(())
    }

    /// Fossen's 7-vector `[x y z eta e1 e2 e3]`.
    pub fn eta(&self) -> [f64; 7] {
        let q = self.orientation.quaternion();
        [
            self.position.x,
            self.position.y,
            self.position.z,
            q.w,
            q.i,
            q.j,
            q.k,
        ]
    }

    /// `R(q)`, `{b} -> {n}`.
    pub fn rotation(&self) -> Matrix3<f64> {
        self.orientation.to_rotation_matrix().into_inner()
    }

    /// zyx Euler angles `[roll, pitch, yaw]` (rad), for display; singular at
    /// pitch +-90 deg, where only `roll + yaw` or `roll - yaw` is defined.
    pub fn euler(&self) -> [f64; 3] {
        let (r, p, y) = self.orientation.euler_angles();
        [r, p, y]
    }

    /// The pose turned by the body-frame rotation vector `delta` (rad):
    /// `R exp(S(delta))`, position unchanged.
    pub fn rotated_body(&self, delta: &Vector3<f64>) -> Self {
        VehiclePose::new(
            self.position,
            self.orientation * UnitQuaternion::from_scaled_axis(*delta),
        )
    }

    /// `J(eta)` (7 x 6) of the module docs: `eta' = J(eta) nu`.
    pub fn kinematic_map(&self) -> SMatrix<f64, 7, 6> {
        let mut j = SMatrix::<f64, 7, 6>::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation());
        let q = self.orientation.quaternion();
        let (w, x, y, z) = (q.w, q.i, q.j, q.k);
        // T(q) = 1/2 [[-e^T], [eta I + S(e)]].
        let t = SMatrix::<f64, 4, 3>::new(
            -x, -y, -z, //
            w, -z, y, //
            z, w, -x, //
            -y, x, w,
        ) * 0.5;
        j.fixed_view_mut::<4, 3>(3, 3).copy_from(&t);
        j
    }

    /// `eta' = J(eta) nu` for the body velocity `nu = [u v w p q r]`.
    pub fn eta_dot(&self, nu: &[f64; 6]) -> [f64; 7] {
        let j = self.kinematic_map();
        let d = j * nalgebra::Vector6::from_column_slice(nu);
        let mut out = [0.0; 7];
        out.copy_from_slice(d.as_slice());
        out
    }
}

/// Largest |1 - |q|| of a restored quaternion (a saved pose is unit to
/// rounding).
const UNIT_TOL: f64 = 1e-9;

impl StationMemory for VehiclePose {
    /// Position and unit quaternion `[w, i, j, k]` (Fossen's `eta`).
    const LEN: usize = 7;
    fn write_values(&self, out: &mut [f64]) {
        let q = self.orientation.quaternion();
        let p = &self.position;
        out.copy_from_slice(&[p.x, p.y, p.z, q.w, q.i, q.j, q.k]);
    }
    fn read_values(v: &[f64]) -> Result<Self> {
        let q = Quaternion::new(v[3], v[4], v[5], v[6]);
        if (q.norm() - 1.0).abs() > UNIT_TOL {
            return Err(invalid_memory(
                "a station pose",
                "has a quaternion that is not unit",
            ));
        }
        // Unchecked: the saved quaternion is kept bit for bit.
        Ok(VehiclePose {
            position: Vector3::new(v[0], v[1], v[2]),
            orientation: UnitQuaternion::new_unchecked(q),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_quaternion_makes_unit_keeps_direction_and_refuses_zero() {
        let mut q = [2.0, 0.0, -2.0, 1.0];
        VehiclePose::normalize_quaternion(&mut q, "q").unwrap();
        let n: f64 = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((n - 1.0).abs() < 1e-15, "{n}");
        assert!((q[0] - 2.0 / 3.0).abs() < 1e-15 && (q[2] + 2.0 / 3.0).abs() < 1e-15);
        let mut z = [0.0, 1e-13, 0.0, 0.0];
        let e = VehiclePose::normalize_quaternion(&mut z, "vehicle.qw").unwrap_err();
        assert!(e.to_string().contains("vehicle.qw"), "{e}");
        assert_eq!(
            z,
            [0.0, 1e-13, 0.0, 0.0],
            "a refusal leaves the input as it was"
        );
    }
}
