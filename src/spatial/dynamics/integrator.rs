//! The state of the floating-base tree and its classical Runge-Kutta step.
//!
//! The state is `x = (p, e, q, v)`: the vehicle's position `p` in `{n}` (m),
//! its unit quaternion `e` (`{b} -> {n}`, scalar first), the joint positions
//! `q` and `v = [nu; q']`. Its derivative (Fossen 2011, Eqs. 2.40-2.41 and
//! 2.83 for the pose, as in [`crate::spatial::pose`]; [`super::aba()`] for `v`):
//!
//! `p' = R(e) nu_1`, `e' = 1/2 e (x) [0; nu_2]`, `q'` = the joint rows of
//! `v`, `v' = ABA(x, tau, f_ext)`.
//!
//! [`FloatingBaseState::step_rk4`] takes one RK4 step of length `dt` with
//! `tau` and the external wrenches held over the step (zero-order hold); the
//! stages see the quaternion normalised, and the step's quaternion is
//! normalised at its end (the drift is `O(dt^5)` per step). The stage buffers
//! are allocated in [`FloatingBaseState::new`]: a step does not allocate.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::error::{check_finite, check_len, Error, Result};
use crate::spatial::pose::VehiclePose;

use super::aba::aba_unchecked;
use super::external_wrenches::check_wrenches;
use super::forward_kinematics::{
    check_configuration, check_generalized, update_positions, update_velocities,
};
use super::rigid_body_model::RigidBodyModel;
use super::spatial_algebra::Force;
use super::workspace::Workspace;

/// One evaluation of the state derivative.
#[derive(Debug, Clone)]
struct Slope {
    p: Vector3<f64>,
    e: Quaternion<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    aux: Vec<f64>,
}

impl Slope {
    fn new(l: usize, nv: usize, n_aux: usize) -> Self {
        Slope {
            p: Vector3::zeros(),
            e: Quaternion::new(0.0, 0.0, 0.0, 0.0),
            q: vec![0.0; l],
            v: vec![0.0; nv],
            aux: vec![0.0; n_aux],
        }
    }
}

/// The state of one RK4 stage as the acceleration callback of [`Rk4::step`]
/// sees it.
pub(crate) struct Stage<'a> {
    /// Offset of the stage from the start of the step (s).
    pub(crate) h: f64,
    /// Vehicle pose at the stage (quaternion normalised).
    pub(crate) pose: &'a VehiclePose,
    /// Joint positions at the stage. A callback that prescribes joints
    /// overwrites their entries (and those of `v`) with the prescription at
    /// the stage time: the slopes of prescribed coordinates are then the
    /// prescribed rates, whatever the stage combination gave.
    pub(crate) q: &'a mut [f64],
    /// `v = [nu; q']` at the stage (prescribed rows as for `q`).
    pub(crate) v: &'a mut [f64],
    /// Output: `v'` at the stage.
    pub(crate) vdot: &'a mut [f64],
    /// Output: the rates of the augmented scalar states (quadratures such
    /// as the work of a force: they are integrated with the same weights and
    /// do not feed back into the dynamics).
    pub(crate) aux_rate: &'a mut [f64],
}

/// The buffers of the classical RK4 step on `(p, e, q, v)` (module docs)
/// with the acceleration `v'` supplied per stage, for any model of the
/// forces, and on `n_aux` augmented scalar states integrated alongside:
/// [`FloatingBaseState::step_rk4`] (forces held over the step), the
/// stage-wise fluid loads of
/// [`crate::spatial::system_dynamics::SystemDynamics::step`] and the plant
/// with its drives and work integrals
/// ([`crate::spatial::plant::SpatialPlant::step`]).
#[derive(Debug, Clone)]
pub(crate) struct Rk4 {
    k: [Slope; 4],
    stage_q: Vec<f64>,
    stage_v: Vec<f64>,
    aux: Vec<f64>,
}

impl Rk4 {
    /// Buffers for `l` joints, `nv = 6 + l` velocities and `n_aux`
    /// augmented scalar states.
    pub(crate) fn new(l: usize, nv: usize, n_aux: usize) -> Self {
        Rk4 {
            k: std::array::from_fn(|_| Slope::new(l, nv, n_aux)),
            stage_q: vec![0.0; l],
            stage_v: vec![0.0; nv],
            aux: vec![0.0; n_aux],
        }
    }

    /// Slope `s` at the stage state in the stage buffers and `pose`:
    /// `accel` writes `v'` and the augmented rates, then the pose and joint
    /// rates follow from the (possibly prescribed) stage velocities.
    fn slope(
        &mut self,
        s: usize,
        h: f64,
        pose: &VehiclePose,
        accel: &mut impl FnMut(Stage<'_>) -> Result<()>,
    ) -> Result<()> {
        let k = &mut self.k[s];
        accel(Stage {
            h,
            pose,
            q: &mut self.stage_q,
            v: &mut self.stage_v,
            vdot: &mut k.v,
            aux_rate: &mut k.aux,
        })?;
        let sv = &self.stage_v;
        let nu_lin = Vector3::new(sv[0], sv[1], sv[2]);
        let w = Quaternion::new(0.0, sv[3], sv[4], sv[5]);
        k.p = pose.rotation() * nu_lin;
        k.e = pose.orientation.quaternion() * w * 0.5;
        k.q.copy_from_slice(&sv[6..]);
        Ok(())
    }

    /// `v'` at `(pose, q, v)` by `accel` with `h = 0`: the first slope of a
    /// step from that state.
    pub(crate) fn first_slope(
        &mut self,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        mut accel: impl FnMut(Stage<'_>) -> Result<()>,
    ) -> Result<&[f64]> {
        self.stage_q.copy_from_slice(q);
        self.stage_v.copy_from_slice(v);
        self.slope(0, 0.0, pose, &mut accel)?;
        Ok(&self.k[0].v)
    }

    /// One step of `dt` from `(pose, q, v)` and the augmented states `aux`
    /// (`n_aux`): at the stage offsets `h = 0, dt/2, dt/2, dt` the stage
    /// state (quaternion normalised) goes to `accel` ([`Stage`]), which
    /// writes `v'` and the augmented rates; the weighted sum gives the new
    /// pose (returned, quaternion normalised), the new `q`, `v` and
    /// augmented states ([`Rk4::q`], [`Rk4::v`], [`Rk4::aux`]). The
    /// arguments are not changed.
    pub(crate) fn step(
        &mut self,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        aux: &[f64],
        dt: f64,
        mut accel: impl FnMut(Stage<'_>) -> Result<()>,
    ) -> Result<VehiclePose> {
        check_len("augmented states", self.aux.len(), aux.len())?;
        let (p0, e0) = (pose.position, *pose.orientation.quaternion());
        let weights = [0.0, 0.5 * dt, 0.5 * dt, dt];
        for (s, &h) in weights.iter().enumerate() {
            let (mut p, mut e) = (p0, e0);
            self.stage_q.copy_from_slice(q);
            self.stage_v.copy_from_slice(v);
            if s > 0 {
                let prev = &self.k[s - 1];
                p += prev.p * h;
                e += prev.e * h;
                for (x, d) in self.stage_q.iter_mut().zip(&prev.q) {
                    *x += h * d;
                }
                for (x, d) in self.stage_v.iter_mut().zip(&prev.v) {
                    *x += h * d;
                }
            }
            let pose = VehiclePose::new(p, UnitQuaternion::new_normalize(e));
            self.slope(s, h, &pose, &mut accel)?;
        }
        let c = dt / 6.0;
        let [k1, k2, k3, k4] = &self.k;
        let p = p0 + (k1.p + k2.p * 2.0 + k3.p * 2.0 + k4.p) * c;
        let e = e0 + (k1.e + k2.e * 2.0 + k3.e * 2.0 + k4.e) * c;
        let comb = |x: f64, a: &[f64], b: &[f64], cc: &[f64], d: &[f64], i: usize| {
            x + c * (a[i] + 2.0 * b[i] + 2.0 * cc[i] + d[i])
        };
        for (i, x) in self.stage_q.iter_mut().enumerate() {
            *x = comb(q[i], &k1.q, &k2.q, &k3.q, &k4.q, i);
        }
        for (i, x) in self.stage_v.iter_mut().enumerate() {
            *x = comb(v[i], &k1.v, &k2.v, &k3.v, &k4.v, i);
        }
        for (i, x) in self.aux.iter_mut().enumerate() {
            *x = comb(aux[i], &k1.aux, &k2.aux, &k3.aux, &k4.aux, i);
        }
        Ok(VehiclePose::new(p, UnitQuaternion::new_normalize(e)))
    }

    /// The joint positions after the last [`Rk4::step`].
    pub(crate) fn q(&self) -> &[f64] {
        &self.stage_q
    }

    /// `v` after the last [`Rk4::step`].
    pub(crate) fn v(&self) -> &[f64] {
        &self.stage_v
    }

    /// The augmented states after the last [`Rk4::step`].
    pub(crate) fn aux(&self) -> &[f64] {
        &self.aux
    }
}

/// Position and velocity of the floating-base tree (module docs), with the
/// buffers of its integrator.
#[derive(Debug, Clone)]
pub struct FloatingBaseState {
    /// Vehicle pose.
    pub pose: VehiclePose,
    /// Joint positions (`l`; rad or m).
    pub q: Vec<f64>,
    /// `v = [nu; q']` (`6 + l`).
    pub v: Vec<f64>,
    rk4: Rk4,
}

impl FloatingBaseState {
    /// A state of `model`; refuses wrong lengths and non-finite values.
    pub fn new(model: &RigidBodyModel, pose: VehiclePose, q: &[f64], v: &[f64]) -> Result<Self> {
        check_configuration(model, &pose, q)?;
        check_generalized(model, "v", v)?;
        Ok(FloatingBaseState {
            pose,
            q: q.to_vec(),
            v: v.to_vec(),
            rk4: Rk4::new(model.n_joints(), model.nv(), 0),
        })
    }

    /// One RK4 step of `dt` seconds under the generalised force `tau`
    /// (`6 + l`) and the external wrenches `f_ext` (one per body, body
    /// coordinates, or `None`), both held over the step. On an error the state
    /// is unchanged.
    pub fn step_rk4(
        &mut self,
        model: &RigidBodyModel,
        ws: &mut Workspace,
        tau: &[f64],
        f_ext: Option<&[Force]>,
        dt: f64,
    ) -> Result<()> {
        check_generalized(model, "tau", tau)?;
        check_wrenches(model, f_ext)?;
        check_finite("dt", &[dt])?;
        if dt <= 0.0 {
            return Err(Error::invalid("dt", "the step must be positive"));
        }
        check_configuration(model, &self.pose, &self.q)?;
        check_generalized(model, "v", &self.v)?;
        let pose = self.rk4.step(&self.pose, &self.q, &self.v, &[], dt, |st| {
            update_positions(model, ws, st.pose, st.q);
            update_velocities(model, ws, st.v);
            aba_unchecked(model, ws, tau, f_ext)?;
            st.vdot.copy_from_slice(ws.vdot.as_slice());
            Ok(())
        })?;
        self.q.copy_from_slice(self.rk4.q());
        self.v.copy_from_slice(self.rk4.v());
        self.pose = pose;
        Ok(())
    }
}
