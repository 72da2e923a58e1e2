//! The dynamics of the whole spatial system at any given state: the
//! floating-base rigid-body engine ([`crate::spatial::dynamics`]) with the
//! fluid of a parameter file ([`crate::spatial::hydrodynamics`]) and its
//! thrusters ([`Thrusters`]), as functions of the state rather than of an
//! integrated one (that is [`crate::spatial::plant::SpatialPlant`]).
//!
//! # Equations
//! With the state `(eta, q, v)`, `v = [nu; q']` (`nu` the body twist in
//! `{b}`, linear first) and the generalised force `tau = [f_b; n_b; tau_arm]`:
//!
//! `M(q) v' + n(eta, q, v) = tau` (Featherstone 2008, Ch. 9, floating base)
//!
//! * `M = M_RB + M_A` ([`crate::spatial::dynamics::crba()`]): every body's
//!   added inertia `M_A,b` of the parameter file is in the mass matrix (none
//!   in vacuum);
//! * `n = C_RB(v) v + g(eta, q) - sum_b J_b^T f_b` by RNEA with `v' = 0`
//!   ([`crate::spatial::dynamics::rnea()`]): the Coriolis-centripetal terms,
//!   the weight of every body at the parameter file's gravity (9.81 m/s^2,
//!   down in NED, in vacuum), and the fluid wrench on each body
//!   `f_b = w_b + C_A,b(nu_b) nu_b` with `w_b` the wrench of
//!   [`crate::spatial::hydrodynamics::HydroLoads::evaluate`] (buoyancy,
//!   damping `D(nu_r) nu_r`, `-C_A(nu_r) nu_r` and `M_A nu_c'` in the
//!   current), both from
//!   [`crate::spatial::hydrodynamics::HydroLoads::evaluate_for_engine`].
//!   The engine's velocity product on `I_RB + M_A` already holds
//!   `C_A(nu_b) nu_b` (Kirchhoff's form, Fossen 2021, Eqs. 6.43-6.44), which
//!   `f_b` cancels, so the vehicle obeys Fossen's
//!   `(M_RB + M_A) nu' + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta)
//!   = tau + M_A nu_c'` (Fossen 2021, Ch. 6 with Ch. 8's relative velocity),
//!   and every link the same from its cylinders; the plant steps this same
//!   system.
//! * Inverse dynamics `tau = M v' + n` (RNEA with the fluid wrenches of the
//!   state), forward dynamics `v' = M^-1 (tau - n)` by the articulated-body
//!   algorithm, O(l) (Featherstone 2008, Table 7.1).
//! * One classical RK4 step of `dt` under `tau` and the thrusts `f` (N,
//!   clamped to the thrusters' limits, through the thrust configuration
//!   matrix `T`: `tau_b += T f`), both held over the step; the fluid wrenches
//!   are evaluated at every stage from the stage state, the quaternion is
//!   normalised at every stage and at the end, as
//!   [`crate::spatial::plant::SpatialPlant::step`] does with a torque drive
//!   and no thruster lag. The step takes the thrusts acting: a first-order
//!   lag of the parameter file is the caller's state and is not applied.
//!
//! # Units and frames
//! Position in `{n}` (NED, m), quaternion `{b} -> {n}` scalar first; `nu`
//! in `{b}` (m/s, rad/s); joints in rad or m; `tau` in N, N m (the vehicle
//! rows in `{b}` about its origin).
//!
//! # Errors and allocation
//! Inputs are checked (lengths, finite values) before any arithmetic; a
//! value the computation makes non-finite from finite inputs is
//! [`Error::Numerical`]. After [`SystemDynamics::new`] no call allocates.

use nalgebra::{Cholesky, DMatrix, Quaternion, Vector3, Vector6, U6};

use crate::error::{check_finite, check_len, Error, Result};
use crate::spatial::dynamics::body_motion::{aba_at_body_motion, update_body_motion};
use crate::spatial::dynamics::hybrid::{base_inertia_factor, hybrid_base_acceleration_factored};
use crate::spatial::dynamics::integrator::Rk4;
use crate::spatial::dynamics::{
    crba, kinetic_energy, potential_energy, rnea, Force, RigidBodyModel, Workspace,
};
use crate::spatial::hydrodynamics::{
    BodyState, HydroLoads, HydroParams, HydroWorkspace, OceanCurrent, Weight,
};
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::VehiclePose;
use crate::spatial::thrusters::Thrusters;

/// The engine with the fluid and their buffers: what one evaluation of
/// the dynamics at a state needs.
#[derive(Debug, Clone)]
struct Engine {
    model: RigidBodyModel,
    hydro: Option<HydroLoads>,
    ws: Workspace,
    hws: Option<HydroWorkspace>,
    bodies: Vec<BodyState>,
    f_ext: Vec<Force>,
    /// The factor of the composite inertia `M_bb(q)` of the hybrid dynamics
    /// and the joint positions it was computed at (bit for bit; NaN: none).
    /// RK4's second and third stages share their time, and its last stage
    /// is the next step's first, so under prescribed joints every other
    /// stage finds the joints where the factor was computed.
    base_inertia: Option<Cholesky<f64, U6>>,
    base_inertia_q: Vec<f64>,
}

/// The spatial system's dynamics at any state (module docs).
#[derive(Debug, Clone)]
pub struct SystemDynamics {
    engine: Engine,
    thrusters: Option<Thrusters>,
    zero: Vec<f64>,
    tau: Vec<f64>,
    thrust: Vec<f64>,
    rk4: Rk4,
}

/// A non-finite value met inside a computation whose inputs were checked
/// finite: an overflow, reported as [`Error::Numerical`].
fn overflow(e: Error) -> Error {
    match e {
        Error::NonFinite { what } => Error::Numerical {
            what: format!("the computed {what} is not finite"),
        },
        other => other,
    }
}

/// The vehicle pose of a configuration `x = [p_n (3), e (4, scalar first),
/// q (l)]` (NED m, unit quaternion `{b} -> {n}` normalised on use).
/// Refuses a short or non-finite `x[..7]` and a zero quaternion; a finite
/// quaternion whose norm overflows is [`Error::Numerical`].
pub fn pose_of_configuration(x: &[f64]) -> Result<VehiclePose> {
    let Some(eta) = x.first_chunk::<7>() else {
        return Err(Error::DimensionMismatch {
            what: "x",
            expected: 7,
            got: x.len(),
        });
    };
    check_finite("x", eta)?;
    let norm = Quaternion::new(eta[3], eta[4], eta[5], eta[6]).norm();
    if !norm.is_finite() {
        return Err(Error::Numerical {
            what: "the norm of the quaternion x[3..7] is not finite".into(),
        });
    }
    if norm < 1e-12 {
        return Err(Error::invalid("x", "the quaternion x[3..7] is zero"));
    }
    VehiclePose::from_eta(eta)
}

impl Engine {
    /// The bodies' motion at `(pose, q, v)` left in the workspace and the
    /// fluid wrench `f_b` on every body (module docs) in `self.f_ext`, at
    /// time `t` of the current (s).
    fn fluid_wrenches_at(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
    ) -> Result<()> {
        update_body_motion(&self.model, &mut self.ws, pose, q, v)?;
        let (Some(h), Some(hws)) = (&self.hydro, &mut self.hws) else {
            self.f_ext.iter_mut().for_each(|f| f.fill(0.0));
            return Ok(());
        };
        for (b, st) in self.bodies.iter_mut().enumerate() {
            // Non-finite states are refused by the evaluation.
            if let (Some((r, _)), Some(tw)) = (self.ws.body_pose(b), self.ws.body_velocity(b)) {
                *st = BodyState {
                    rotation: r,
                    twist: tw,
                };
            }
        }
        let w = h.evaluate_for_engine(hws, t, &self.bodies)?;
        self.f_ext.copy_from_slice(w);
        Ok(())
    }

    /// The power of the fluid wrenches of the last
    /// [`Engine::fluid_wrenches_at`], `sum_b nu_b . f_b` (W; zero in vacuum).
    fn fluid_power(&self) -> f64 {
        if self.hydro.is_none() {
            return 0.0;
        }
        self.bodies
            .iter()
            .zip(&self.f_ext)
            .fold(0.0, |w, (st, f)| w + st.twist.dot(f))
    }

    /// `v'` at `(pose, q, v)` under `tau` and the fluid (ABA), in the
    /// workspace.
    fn forward(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
    ) -> Result<&[f64]> {
        self.fluid_wrenches_at(t, pose, q, v)?;
        let a = aba_at_body_motion(&self.model, &mut self.ws, tau, Some(&self.f_ext))?;
        Ok(a.as_slice())
    }

    /// `tau = M v' + n` at `(pose, q, v)` with the fluid (RNEA).
    fn inverse(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        vdot: &[f64],
    ) -> Result<&[f64]> {
        self.fluid_wrenches_at(t, pose, q, v)?;
        rnea(
            &self.model,
            &mut self.ws,
            pose,
            q,
            v,
            vdot,
            Some(&self.f_ext),
        )
    }
}

impl SystemDynamics {
    /// The dynamics of `spatial` in the fluid of `hydro` (`None`: in vacuum,
    /// gravity 9.81 m/s^2, no thrusters) in the `current` (`{n}`), built as
    /// [`crate::spatial::plant::SpatialPlant::new`] builds its model: the
    /// engine applies the weights, the fluid wrenches carry buoyancy
    /// ([`Weight::LeftToEngine`]), the added inertias are in `M`.
    pub fn new(
        spatial: &SpatialModel,
        hydro: Option<&HydroParams>,
        current: OceanCurrent,
    ) -> Result<Self> {
        let mut model = RigidBodyModel::from_spatial(spatial)?;
        let (loads, thrusters) = match hydro {
            Some(p) => {
                let loads = p.bind(spatial, current, Weight::LeftToEngine)?;
                model = model.with_gravity(Vector3::new(0.0, 0.0, p.gravity))?;
                for (b, m) in loads.added_inertias().iter().enumerate() {
                    model.set_added_inertia(b, m)?;
                }
                (Some(loads), p.thrusters.clone())
            }
            None => (None, None),
        };
        let (l, nv, nb) = (model.n_joints(), model.nv(), model.n_bodies());
        let engine = Engine {
            ws: Workspace::new(&model),
            hws: loads.as_ref().map(HydroLoads::workspace),
            bodies: vec![
                BodyState {
                    rotation: nalgebra::Matrix3::identity(),
                    twist: Vector6::zeros(),
                };
                nb
            ],
            f_ext: vec![Force::zeros(); nb],
            base_inertia: None,
            base_inertia_q: vec![f64::NAN; l],
            model,
            hydro: loads,
        };
        Ok(SystemDynamics {
            engine,
            zero: vec![0.0; nv],
            tau: vec![0.0; nv],
            thrust: vec![0.0; thrusters.as_ref().map_or(0, Thrusters::len)],
            rk4: Rk4::new(l, nv, 0),
            thrusters,
        })
    }

    /// The rigid-body model, with the added inertias.
    pub fn model(&self) -> &RigidBodyModel {
        &self.engine.model
    }

    /// The fluid loads (`None` in vacuum).
    pub fn hydro(&self) -> Option<&HydroLoads> {
        self.engine.hydro.as_ref()
    }

    /// The thrusters of the parameter file, if any.
    pub fn thrusters(&self) -> Option<&Thrusters> {
        self.thrusters.as_ref()
    }

    /// Number of joints `l`.
    pub fn n_joints(&self) -> usize {
        self.engine.model.n_joints()
    }

    /// Length of `v` and `tau`, `6 + l`.
    pub fn nv(&self) -> usize {
        self.engine.model.nv()
    }

    /// Number of thrusters (0 without a parameter file or without
    /// thrusters in it).
    pub fn n_thrusters(&self) -> usize {
        self.thrust.len()
    }

    /// The thrust configuration matrix `T` (6 x n_thrusters, `{b}`; column
    /// `k` is `[d_k; r_k x d_k]`), or `None` without thrusters. Allocates.
    pub fn thrust_configuration_matrix(&self) -> Option<DMatrix<f64>> {
        self.thrusters.as_ref().map(Thrusters::configuration_matrix)
    }

    fn check_configuration(&self, pose: &VehiclePose, q: &[f64]) -> Result<()> {
        check_len("q", self.n_joints(), q.len())?;
        check_finite("vehicle position", pose.position.as_slice())?;
        check_finite("vehicle orientation", pose.orientation.coords.as_slice())?;
        check_finite("q", q)
    }

    fn check_state(&self, pose: &VehiclePose, q: &[f64], v: &[f64]) -> Result<()> {
        self.check_configuration(pose, q)?;
        self.check_generalized("v", v)
    }

    fn check_generalized(&self, what: &'static str, x: &[f64]) -> Result<()> {
        check_len(what, self.nv(), x.len())?;
        check_finite(what, x)
    }

    /// `M(q)` (`6 + l` square, kg, kg m, kg m^2): rigid plus added.
    pub fn mass_matrix(&mut self, pose: &VehiclePose, q: &[f64]) -> Result<&DMatrix<f64>> {
        self.check_configuration(pose, q)?;
        let e = &mut self.engine;
        crba(&e.model, &mut e.ws, pose, q).map_err(overflow)
    }

    /// `n(eta, q, v)` (`6 + l`; module docs) at time `t` of the current.
    pub fn nonlinear_effects(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
    ) -> Result<&[f64]> {
        self.check_state(pose, q, v)?;
        self.engine
            .inverse(t, pose, q, v, &self.zero)
            .map_err(overflow)
    }

    /// Inverse dynamics `tau = M(q) v' + n(eta, q, v)` (`6 + l`).
    pub fn inverse_dynamics(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        vdot: &[f64],
    ) -> Result<&[f64]> {
        self.check_state(pose, q, v)?;
        self.check_generalized("v'", vdot)?;
        self.engine.inverse(t, pose, q, v, vdot).map_err(overflow)
    }

    /// Forward dynamics `v' = M^-1 (tau - n)` (`6 + l`) by ABA.
    pub fn forward_dynamics(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
    ) -> Result<&[f64]> {
        self.check_state(pose, q, v)?;
        self.check_generalized("tau", tau)?;
        self.engine.forward(t, pose, q, v, tau).map_err(overflow)
    }

    /// Kinetic energy `T = v^T M v / 2` of bodies and added fluid (J).
    pub fn kinetic_energy(&mut self, pose: &VehiclePose, q: &[f64], v: &[f64]) -> Result<f64> {
        self.check_state(pose, q, v)?;
        let e = &mut self.engine;
        kinetic_energy(&e.model, &mut e.ws, pose, q, v).map_err(overflow)
    }

    /// Potential energy of gravity `V` (J) at `(pose, q)`
    /// ([`crate::spatial::dynamics::potential_energy()`]).
    pub fn potential_energy(&mut self, pose: &VehiclePose, q: &[f64]) -> Result<f64> {
        self.check_configuration(pose, q)?;
        let e = &mut self.engine;
        potential_energy(&e.model, &mut e.ws, pose, q).map_err(overflow)
    }

    /// `T f` of the thrusts `thrust` clamped to the limits, added to
    /// `self.tau[..6]`.
    fn add_thrust(&mut self, thrust: &[f64]) -> Result<()> {
        let Some(t) = &self.thrusters else {
            return Err(Error::invalid(
                "thrust",
                "thrusts need a parameter file with thrusters",
            ));
        };
        check_len("thrust", t.len(), thrust.len())?;
        check_finite("thrust", thrust)?;
        for (f, &c) in self.thrust.iter_mut().zip(thrust) {
            *f = t.saturate(c);
        }
        let w = t.wrench(&self.thrust)?;
        for (x, d) in self.tau[..6].iter_mut().zip(w.iter()) {
            *x += d;
        }
        Ok(())
    }

    /// One RK4 step of `dt` seconds (module docs) from `(pose, q, v)`
    /// (updated in place; unchanged on an error) at time `t` under the
    /// generalised force `tau` (`6 + l`) and, with thrusters, the thrusts
    /// `thrust` (N, one per thruster, clamped to the limits; `None`: none).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        pose: &mut VehiclePose,
        q: &mut [f64],
        v: &mut [f64],
        tau: &[f64],
        thrust: Option<&[f64]>,
        dt: f64,
    ) -> Result<()> {
        self.check_state(pose, q, v)?;
        self.check_generalized("tau", tau)?;
        check_finite("time", &[t, dt])?;
        if dt <= 0.0 {
            return Err(Error::invalid("dt", "the step must be positive"));
        }
        self.tau.copy_from_slice(tau);
        if let Some(f) = thrust {
            self.add_thrust(f)?;
        }
        let (engine, tau) = (&mut self.engine, &self.tau);
        let next = self
            .rk4
            .step(pose, q, v, &[], dt, |st| {
                st.vdot
                    .copy_from_slice(engine.forward(t + st.h, st.pose, st.q, st.v, tau)?);
                Ok(())
            })
            .map_err(overflow)?;
        let state = [
            self.rk4.q(),
            self.rk4.v(),
            next.position.as_slice(),
            next.orientation.coords.as_slice(),
        ];
        if !state.iter().all(|x| x.iter().all(|y| y.is_finite())) {
            return Err(overflow(Error::NonFinite { what: "state" }));
        }
        q.copy_from_slice(self.rk4.q());
        v.copy_from_slice(self.rk4.v());
        *pose = next;
        Ok(())
    }

    /// The slope of one integrator stage of a driven plant at time `t`
    /// (s): the fluid wrenches at `(pose, q, v)`, then `v'` into `vdot`,
    /// by the articulated-body algorithm under `tau` (`6 + l`) when
    /// `prescribed` is `None`, or with the joint accelerations `q''` of
    /// `prescribed` imposed by the hybrid dynamics
    /// ([`crate::spatial::dynamics::hybrid::hybrid_base_acceleration`]:
    /// only the base rows `tau[..6]` act,
    /// `vdot[6..] = q''`). Returns the power of the fluid wrenches
    /// `sum_b nu_b . f_b` (W). The factor of `M_bb(q)` is kept while the
    /// prescribed `q` repeats. Lengths are the caller's (the plant's
    /// buffers, sized at construction); values are checked by the passes.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn stage_rates(
        &mut self,
        t: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
        prescribed: Option<&[f64]>,
        vdot: &mut [f64],
    ) -> Result<f64> {
        let e = &mut self.engine;
        match prescribed {
            Some(qdd) => {
                e.fluid_wrenches_at(t, pose, q, v)?;
                let same_q = e
                    .base_inertia_q
                    .iter()
                    .zip(q)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                let m_bb = match (&e.base_inertia, same_q) {
                    (Some(m), true) => m,
                    _ => {
                        let m = base_inertia_factor(&e.model, &mut e.ws)?;
                        e.base_inertia_q.copy_from_slice(q);
                        e.base_inertia.insert(m)
                    }
                };
                let tau_b = Vector6::from_column_slice(&tau[..6]);
                vdot[6..].copy_from_slice(qdd);
                let a = hybrid_base_acceleration_factored(
                    &e.model,
                    &mut e.ws,
                    &tau_b,
                    vdot,
                    Some(&e.f_ext),
                    m_bb,
                )?;
                vdot[..6].copy_from_slice(a.as_slice());
            }
            None => vdot.copy_from_slice(e.forward(t, pose, q, v, tau)?),
        }
        Ok(e.fluid_power())
    }

    /// Replace the ocean current of the fluid loads (no effect in vacuum).
    pub(crate) fn set_current(&mut self, current: OceanCurrent) {
        if let Some(h) = &mut self.engine.hydro {
            h.set_current(current);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::ArmSpec;
    use nalgebra::UnitQuaternion;

    fn reference() -> SystemDynamics {
        let root = env!("CARGO_MANIFEST_DIR");
        let model = SpatialModel::from_urdf_file(
            format!("{root}/robots/bluerov2_heavy_alpha5.urdf"),
            &ArmSpec::new("tool"),
        )
        .unwrap();
        let hydro =
            HydroParams::from_file(format!("{root}/robots/bluerov2_heavy_alpha5.hydro.xml"))
                .unwrap();
        SystemDynamics::new(&model, Some(&hydro), OceanCurrent::default()).unwrap()
    }

    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn kept_factor_and_joint_transforms_give_the_fresh_slope_bit_for_bit() {
        // The hybrid slope at (pose, q, v) from a system that met q before
        // (kept M_bb factor and joint transforms) or another q just before
        // (recomputed) is the slope of a system that never ran.
        let mut kept = reference();
        let tau = [3.0, -1.0, 2.0, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0, 0.0];
        let qdd = [0.4, -0.3, 0.2, 0.5];
        let q1 = [3.0, 1.4, 1.6, 2.9];
        let q2 = [2.8, 1.1, 1.9, 3.1];
        let pose = |k: f64| {
            VehiclePose::new(
                Vector3::new(0.1 * k, -0.2, 0.3),
                UnitQuaternion::from_euler_angles(0.1 * k, -0.2, 0.3 * k),
            )
        };
        let v = |k: f64| {
            [
                0.1 * k,
                -0.05,
                0.02,
                0.03 * k,
                -0.01,
                0.02,
                0.3,
                -0.2,
                k,
                0.1,
            ]
        };
        let mut out = [0.0; 10];
        let mut want = [0.0; 10];
        for (k, q) in [(1.0, q1), (2.0, q1), (3.0, q2), (4.0, q2), (5.0, q1)] {
            let p = kept
                .stage_rates(0.0, &pose(k), &q, &v(k), &tau, Some(&qdd), &mut out)
                .unwrap();
            let fresh = reference()
                .stage_rates(0.0, &pose(k), &q, &v(k), &tau, Some(&qdd), &mut want)
                .unwrap();
            assert_eq!(bits(&out), bits(&want), "stage {k}");
            assert_eq!(p.to_bits(), fresh.to_bits(), "fluid power at stage {k}");
        }
    }
}
