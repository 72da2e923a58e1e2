//! The spatial plant: the floating-base rigid-body engine
//! ([`crate::spatial::dynamics`]) with Fossen's hydrodynamics on the vehicle
//! and the arm's links ([`crate::spatial::hydrodynamics`]), the thrusters
//! ([`Thrusters`]) and a [`JointDrive`], integrated by classical RK4 at a
//! fixed step.
//!
//! # Equations
//! `M(q) v' + C(q, v) v + g(eta, q) = tau + sum_b J_b^T f_b` (Featherstone
//! 2008, Ch. 9, floating base; [`crate::spatial::dynamics`]),
//! with `v = [nu; q']` (`nu` the body twist in `{b}`, linear first), `M`
//! containing every body's added inertia `M_A,b`, and
//!
//! * `tau = [T f; tau_arm]`: `T` the 6 x 8 thrust configuration matrix,
//!   `f` the thrusts (N; commands clamped to the limits, optional first-order
//!   lag stepped exactly at the end of each step, held over the step), and
//!   the joint efforts of the drive; with a body-wrench input
//!   ([`PlantConfig::body_wrench`]) `T f` is replaced by that wrench
//!   `tau_b` (N, N m, `{b}`, about the body origin; no saturation, no lag)
//!   and the thrusters stay idle;
//! * `f_b` the fluid wrench on body `b` (its frame, about its origin) of
//!   [`crate::spatial::hydrodynamics::HydroLoads::evaluate`] plus
//!   `C_A,b(nu_b) nu_b`
//!   ([`crate::spatial::hydrodynamics::coriolis::kirchhoff_force`]). The engine's velocity-product
//!   term `v_b x* (I_RB,b + M_A,b) v_b` already contains Fossen's
//!   `C_A(nu_b) nu_b` (Fossen 2021, Eqs. 6.43-6.44 are Kirchhoff's form),
//!   while the fluid wrench contains `-C_A(nu_r,b) nu_r,b`; adding
//!   `C_A(nu_b) nu_b` back leaves Fossen's
//!   `(M_RB + M_A) nu' + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta)
//!   = tau + M_A nu_c'` on the vehicle (Fossen 2021, the 6-DOF model of
//!   Ch. 6 in the relative velocity of Ch. 8), and the same on every link.
//! * Gravity exactly once: the engine applies the weight of every body
//!   (`g` = the parameter file's gravity, down in NED), the fluid wrenches
//!   carry buoyancy only
//!   ([`crate::spatial::hydrodynamics::Weight::LeftToEngine`]).
//!
//! # Integration
//! The plant is a [`SystemDynamics`] (the model with its added inertias,
//! the fluid loads and the thrusters, set up once) stepped by the shared
//! classical RK4 on `(p, e, q, v)` ([`crate::spatial::dynamics`]'s
//! integrator) under the plant's inputs, with the work of the fluid and of
//! the actuators as two augmented states of the same step. At every stage
//! the drive sets the stage's joint inputs, then the body velocities and
//! attitudes of the stage state give the fluid wrenches at the stage time,
//! then the accelerations: the articulated-body algorithm for torque-driven
//! joints, the hybrid dynamics for prescribed joints
//! ([`crate::spatial::dynamics::hybrid::hybrid_base_acceleration`]; the
//! joints then follow their prescription exactly, only the vehicle is
//! integrated). The quaternion is normalised at every stage and at the end
//! of each step. After [`SpatialPlant::new`] a step does not allocate.
//!
//! # Energy
//! `T` ([`SpatialPlant::kinetic_energy`], rigid plus added, J) and the
//! potential of gravity `V` ([`SpatialPlant::potential_energy`]) obey
//! `T + V = T_0 + V_0 + W_fluid + W_act`, with `W_fluid` the work of the
//! fluid wrenches (buoyancy included) and `W_act` that of the thrusters and
//! of torque-driven joints (the power `tau . v`), both integrated by the
//! same RK4 ([`SpatialPlant::fluid_work`], [`SpatialPlant::actuator_work`]).

use nalgebra::{UnitQuaternion, Vector3, Vector6};

use crate::error::{check_finite, check_len, Error, Result};
use crate::spatial::dynamics::integrator::{Rk4, Stage};
use crate::spatial::dynamics::RigidBodyModel;
use crate::spatial::hydrodynamics::{HydroLoads, HydroParams, OceanCurrent};
use crate::spatial::joint_drive::{clamp_symmetric, servo_velocity, JointDrive};
use crate::spatial::model::{JointLimits, SpatialModel};
use crate::spatial::pose::VehiclePose;
use crate::spatial::replay::JointTrajectory;
use crate::spatial::system_dynamics::SystemDynamics;
use crate::spatial::thrusters::Thrusters;

mod inputs;
mod snapshot;

/// The default integration step (s).
pub const DEFAULT_DT: f64 = 1e-3;

/// Settings of a [`SpatialPlant`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfig {
    /// RK4 step (s, > 0).
    pub dt: f64,
    /// Time of the initial state (s).
    pub start_time: f64,
    /// The ocean current (`{n}`).
    pub current: OceanCurrent,
    /// Keep the links' added mass and drag; `false` keeps only their
    /// buoyancy (the hydrostatics), to isolate the arm's hydrodynamics.
    pub arm_hydrodynamics: bool,
    /// The arm's input.
    pub drive: JointDrive,
    /// Thrust commands (N), one per thruster of the parameter file; empty:
    /// thrusters off.
    pub thrust: Vec<f64>,
    /// Initial vehicle pose.
    pub pose: VehiclePose,
    /// Initial body twist `nu` (m/s, rad/s, `{b}`).
    pub nu: [f64; 6],
    /// Initial joint positions (rad, m); replaced by the trajectory's under
    /// [`JointDrive::Replay`].
    pub q: Vec<f64>,
    /// Initial joint velocities; replaced as `q` is.
    pub qd: Vec<f64>,
    /// `Some(tau_b)`: the base is driven by this body wrench (N, N m, `{b}`,
    /// about the body origin; [`SpatialPlant::set_body_wrench`] changes it)
    /// instead of the thrusters, which stay at zero thrust; `None`: by the
    /// thrusters.
    pub body_wrench: Option<[f64; 6]>,
}

impl PlantConfig {
    /// At rest, level, at the origin, joints at zero with zero torque, no
    /// thrust, still water, `dt` = [`DEFAULT_DT`], every hydrodynamic term.
    pub fn at_rest(model: &SpatialModel) -> Self {
        let l = model.n_joints();
        PlantConfig {
            dt: DEFAULT_DT,
            start_time: 0.0,
            current: OceanCurrent::default(),
            arm_hydrodynamics: true,
            drive: JointDrive::Torque(vec![0.0; l]),
            thrust: Vec::new(),
            pose: VehiclePose::new(Vector3::zeros(), UnitQuaternion::identity()),
            nu: [0.0; 6],
            q: vec![0.0; l],
            qd: vec![0.0; l],
            body_wrench: None,
        }
    }
}

/// The arm's drive and the generalised force it holds over a step, and
/// what it sets at every stage (module docs).
#[derive(Debug, Clone)]
struct StageInputs {
    drive: JointDrive,
    limits: Vec<JointLimits>,
    /// Servo velocities of a velocity drive (rad/s, m/s), held over the step.
    servo: Vec<f64>,
    /// The PD servo's reference positions at the start of the step.
    q_ref: Vec<f64>,
    /// `tau = [tau_b; tau_arm]` (N, N m).
    tau: Vec<f64>,
    /// Prescribed joint accelerations `q''` at the stage.
    qdd: Vec<f64>,
    memo: ReplayMemo,
}

/// The last sample of a replayed trajectory. RK4's second and third stages
/// share their time and its last stage is the end of the step and the next
/// step's first, so a replay samples two new times per step, not five.
#[derive(Debug, Clone)]
struct ReplayMemo {
    /// The time of the sample (s; NaN: none yet).
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl ReplayMemo {
    fn new(l: usize) -> Self {
        ReplayMemo {
            t: f64::NAN,
            q: vec![0.0; l],
            qd: vec![0.0; l],
            qdd: vec![0.0; l],
        }
    }

    /// `tr`'s positions, rates and accelerations at `t` (s), sampled anew
    /// unless `t` is the time of the last sample (bit for bit).
    fn sample(
        &mut self,
        tr: &JointTrajectory,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        qdd: &mut [f64],
    ) {
        if self.t.to_bits() != t.to_bits() {
            tr.sample(t, &mut self.q, &mut self.qd, &mut self.qdd);
            self.t = t;
        }
        q.copy_from_slice(&self.q);
        qd.copy_from_slice(&self.qd);
        qdd.copy_from_slice(&self.qdd);
    }
}

impl StageInputs {
    /// Slope of the stage `st` of a step that starts at time `t0` from the
    /// joint positions `q0`: the drive prescribes the joints (replay, ideal
    /// servo) or sets the PD servo's torques from the stage state, then
    /// `v'` of `dynamics` with the fluid at the stage time, and the rates of
    /// the augmented states `[W_fluid, W_act]`: the fluid power and the
    /// actuator power `tau . v` (the base rows only under prescribed joints,
    /// whose efforts are not inputs).
    fn slope(
        &mut self,
        dynamics: &mut SystemDynamics,
        t0: f64,
        q0: &[f64],
        st: Stage<'_>,
    ) -> Result<()> {
        let ts = t0 + st.h;
        let elapsed = ts - t0;
        match &self.drive {
            JointDrive::Replay(tr) => {
                self.memo
                    .sample(tr, ts, st.q, &mut st.v[6..], &mut self.qdd);
            }
            JointDrive::VelocityIdeal(_) => {
                for (i, &w) in self.servo.iter().enumerate() {
                    st.q[i] = q0[i] + w * elapsed;
                    st.v[6 + i] = w;
                    self.qdd[i] = 0.0;
                }
            }
            JointDrive::VelocityPd { kp, kd, .. } => {
                for (i, &w) in self.servo.iter().enumerate() {
                    let q_ref = self.q_ref[i] + w * elapsed;
                    let tau = kp * (q_ref - st.q[i]) + kd * (w - st.v[6 + i]);
                    self.tau[6 + i] = clamp_symmetric(tau, self.limits[i].effort);
                }
            }
            JointDrive::Torque(_) => {}
        }
        let prescribed = self.drive.is_prescribed();
        let fluid = dynamics.stage_rates(
            ts,
            st.pose,
            st.q,
            st.v,
            &self.tau,
            prescribed.then_some(&self.qdd[..]),
            st.vdot,
        )?;
        let powered = if prescribed { 6 } else { self.tau.len() };
        st.aux_rate[0] = fluid;
        st.aux_rate[1] = self.tau[..powered]
            .iter()
            .zip(&st.v[..powered])
            .map(|(t, v)| t * v)
            .sum();
        Ok(())
    }
}

/// The spatial vehicle-arm plant (module docs).
#[derive(Debug, Clone)]
pub struct SpatialPlant {
    dynamics: SystemDynamics,
    rk4: Rk4,
    inputs: StageInputs,
    dt: f64,
    time: f64,
    pose: VehiclePose,
    q: Vec<f64>,
    v: Vec<f64>,
    thrust: Vec<f64>,
    thrust_command: Vec<f64>,
    body_wrench: Option<Vector6<f64>>,
    /// `[W_fluid, W_act]` (J), the augmented states of the RK4.
    work: [f64; 2],
}

fn no_arm_hydrodynamics(params: &HydroParams, model: &SpatialModel) -> HydroParams {
    let mut p = params.clone();
    for c in p
        .cylinders
        .iter_mut()
        .filter(|c| c.link != model.base_link())
    {
        c.coefficients.added_mass_coefficient = 0.0;
        c.coefficients.axial_added_mass = 0.0;
        c.coefficients.drag_coefficient = 0.0;
        c.coefficients.linear_drag = 0.0;
        c.coefficients.skin_friction_coefficient = 0.0;
    }
    p
}

impl SpatialPlant {
    /// The plant of `spatial` in the fluid of `hydro` (`None`: in vacuum,
    /// gravity 9.81 m/s^2, no thrusters) with `config`. Refuses thrust
    /// commands without thrusters or of the wrong count, a drive or initial
    /// state that does not fit the arm, a replay that does not start at
    /// `start_time`, and a step that is not positive.
    pub fn new(
        spatial: &SpatialModel,
        hydro: Option<&HydroParams>,
        config: PlantConfig,
    ) -> Result<Self> {
        let PlantConfig {
            dt,
            start_time,
            current,
            arm_hydrodynamics,
            drive,
            thrust,
            pose,
            nu,
            mut q,
            mut qd,
            body_wrench,
        } = config;
        check_finite("dt", &[dt, start_time])?;
        if dt <= 0.0 {
            return Err(Error::invalid("dt", "the step must be positive"));
        }
        let l = spatial.n_joints();
        drive.check(l)?;
        check_finite("initial twist", &nu)?;
        if let Some(w) = &body_wrench {
            check_finite("body wrench", w)?;
            if !thrust.is_empty() {
                return Err(Error::invalid(
                    "thrust",
                    "a body-wrench input replaces the thrusters: give no thrust commands",
                ));
            }
        }
        let hydro = match hydro {
            Some(p) if !arm_hydrodynamics => Some(no_arm_hydrodynamics(p, spatial)),
            Some(p) => Some(p.clone()),
            None => None,
        };
        let dynamics = SystemDynamics::new(spatial, hydro.as_ref(), current)?;
        let thrusters = dynamics.thrusters();
        let n_thr = thrusters.map_or(0, Thrusters::len);
        let thrust_command = if thrust.is_empty() {
            vec![0.0; n_thr]
        } else {
            let t = thrusters.ok_or_else(|| {
                Error::invalid(
                    "thrust",
                    "thrust commands need a parameter file with thrusters",
                )
            })?;
            check_len("thrust", t.len(), thrust.len())?;
            check_finite("thrust", &thrust)?;
            thrust
        };
        let thrust: Vec<f64> = match thrusters {
            Some(t) => thrust_command.iter().map(|&c| t.saturate(c)).collect(),
            None => Vec::new(),
        };
        let limits: Vec<JointLimits> = spatial.joints().iter().map(|j| j.limits).collect();
        let mut stage_qdd = vec![0.0; l];
        if let JointDrive::Replay(tr) = &drive {
            let (a, b) = tr.span();
            if (start_time - a).abs() > 1e-12 * a.abs().max(1.0) || start_time > b {
                return Err(Error::invalid(
                    "start time",
                    format!("the replay starts at {a} s, the plant at {start_time} s"),
                ));
            }
            q.resize(l, 0.0);
            qd.resize(l, 0.0);
            tr.sample(start_time, &mut q, &mut qd, &mut stage_qdd);
        }
        check_len("q", l, q.len())?;
        check_len("joint velocities", l, qd.len())?;
        check_finite("q", &q)?;
        check_finite("joint velocities", &qd)?;
        let mut v = Vec::with_capacity(6 + l);
        v.extend_from_slice(&nu);
        v.extend_from_slice(&qd);
        let nv = dynamics.nv();
        let inputs = StageInputs {
            drive,
            limits,
            servo: vec![0.0; l],
            q_ref: q.clone(),
            tau: vec![0.0; nv],
            qdd: stage_qdd,
            memo: ReplayMemo::new(l),
        };
        let mut plant = SpatialPlant {
            rk4: Rk4::new(l, nv, 2),
            dynamics,
            inputs,
            dt,
            time: start_time,
            pose,
            q,
            v,
            thrust,
            thrust_command,
            body_wrench: body_wrench.map(Vector6::from),
            work: [0.0; 2],
        };
        plant.kinetic_energy()?;
        Ok(plant)
    }

    /// The rigid-body model (with the added inertias).
    pub fn model(&self) -> &RigidBodyModel {
        self.dynamics.model()
    }

    /// The fluid loads, if any.
    pub fn hydro(&self) -> Option<&HydroLoads> {
        self.dynamics.hydro()
    }

    /// The thrusters, if any.
    pub fn thrusters(&self) -> Option<&Thrusters> {
        self.dynamics.thrusters()
    }

    /// The step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Vehicle pose.
    pub fn pose(&self) -> &VehiclePose {
        &self.pose
    }

    /// Joint positions (rad, m).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// `v = [nu; q']`.
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// The thrusts acting (N; empty without thrusters).
    pub fn thrust(&self) -> &[f64] {
        &self.thrust
    }

    /// Work of the fluid wrenches since the start (J).
    pub fn fluid_work(&self) -> f64 {
        self.work[0]
    }

    /// Work of the thrusters and torque-driven joints since the start (J).
    pub fn actuator_work(&self) -> f64 {
        self.work[1]
    }

    /// Kinetic energy `T` of bodies and added fluid (J) at the state.
    pub fn kinetic_energy(&mut self) -> Result<f64> {
        self.dynamics.kinetic_energy(&self.pose, &self.q, &self.v)
    }

    /// Potential energy of gravity `V` (J) at the state.
    pub fn potential_energy(&mut self) -> Result<f64> {
        self.dynamics.potential_energy(&self.pose, &self.q)
    }

    /// `v' = [nu'; q'']` at the state under the present inputs (the first
    /// stage of the next step).
    pub fn acceleration(&mut self) -> Result<&[f64]> {
        self.prepare_step()?;
        let (inputs, dynamics, t0, q0) = (&mut self.inputs, &mut self.dynamics, self.time, &self.q);
        self.rk4.first_slope(&self.pose, &self.q, &self.v, |st| {
            inputs.slope(dynamics, t0, q0, st)
        })
    }

    /// Inputs held over the step: the base wrench of the thrusts, the
    /// clamped torques or servo velocities.
    fn prepare_step(&mut self) -> Result<()> {
        let base = match (&self.body_wrench, self.dynamics.thrusters()) {
            (Some(w), _) => *w,
            (None, Some(t)) => t.wrench(&self.thrust)?,
            (None, None) => Vector6::zeros(),
        };
        let inp = &mut self.inputs;
        inp.tau[..6].copy_from_slice(base.as_slice());
        for (i, lim) in inp.limits.iter().enumerate() {
            match &inp.drive {
                JointDrive::Torque(c) => inp.tau[6 + i] = clamp_symmetric(c[i], lim.effort),
                JointDrive::VelocityIdeal(c) => {
                    inp.servo[i] = servo_velocity(c[i], self.q[i], lim);
                }
                JointDrive::VelocityPd { command, .. } => {
                    inp.servo[i] = clamp_symmetric(command[i], lim.velocity);
                }
                JointDrive::Replay(_) => {}
            }
        }
        Ok(())
    }

    /// One RK4 step of [`SpatialPlant::dt`] (module docs). On an error the
    /// state is unchanged.
    pub fn step(&mut self) -> Result<()> {
        self.step_by(self.dt)
    }

    /// One RK4 step of `dt` (s, finite and > 0) instead of
    /// [`SpatialPlant::dt`], e.g. a shortened last sub-step that lands on a
    /// communication point. On an error the state is unchanged.
    pub fn step_by(&mut self, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::invalid(
                "dt",
                format!("the step must be finite and > 0, got {dt}"),
            ));
        }
        let t0 = self.time;
        self.prepare_step()?;
        let (inputs, dynamics, q0) = (&mut self.inputs, &mut self.dynamics, &self.q);
        let pose = self
            .rk4
            .step(&self.pose, &self.q, &self.v, &self.work, dt, |st| {
                inputs.slope(dynamics, t0, q0, st)
            })?;
        self.pose = pose;
        self.q.copy_from_slice(self.rk4.q());
        self.v.copy_from_slice(self.rk4.v());
        self.work.copy_from_slice(self.rk4.aux());
        let t1 = t0 + dt;
        let inp = &mut self.inputs;
        match &inp.drive {
            JointDrive::Replay(tr) => {
                inp.memo
                    .sample(tr, t1, &mut self.q, &mut self.v[6..], &mut inp.qdd);
            }
            JointDrive::VelocityIdeal(_) => {
                // q advanced by dt * servo through the slopes.
                self.v[6..].copy_from_slice(&inp.servo);
            }
            JointDrive::VelocityPd { .. } => {
                for (r, c) in inp.q_ref.iter_mut().zip(&inp.servo) {
                    *r += c * dt;
                }
            }
            JointDrive::Torque(_) => {}
        }
        if let Some(t) = self.dynamics.thrusters() {
            t.step(&mut self.thrust, &self.thrust_command, dt)?;
        }
        self.time = t1;
        Ok(())
    }
}
