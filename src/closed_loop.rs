//! The closed loop of Fig. 3: the kinematic loop (redundancy resolution, "RR")
//! produces the joint-space reference `(q_d, q'_d, q''_d)`, the computed-torque
//! controller ("MC", Eq. 22) turns it into thruster forces and joint torques,
//! and the URVM plant (Eq. 21) moves under them, with a water current and an
//! external wrench on the vehicle as disturbances.
//!
//! # Reference
//! * [`ReferenceSource::Integrated`] (the paper's scheme): the resolver
//!   integrates its own state `q_d` (closed-loop inverse kinematics); the plant
//!   tracks it.
//! * [`ReferenceSource::Measured`] (for use on a vehicle): before every step the
//!   resolver's state is reset to the measured plant state, so `q_d = q`
//!   at the step's start and the loop tracks the resolver's velocity field.
//!
//! # Desired accelerations
//! The kinematic loop runs one step ahead. Over `[t_k, t_k + dt]` the reference
//! is the cubic Hermite interpolant of `(q_d,k, q'_d,k)` and
//! `(q_d,k+1, q'_d,k+1)`, whose second derivative is the desired acceleration
//! `q''_d(t_k + s) = (6 (q_1 - q_0) - dt (4 v_0 + 2 v_1)) / dt^2
//!  + s (6 dt (v_0 + v_1) - 12 (q_1 - q_0)) / dt^3`.
//! To first order this is `(v_1 - v_0) / dt`, so
//! `|q''_d| <= c * max_k |q'_d,k+1 - q'_d,k| / dt` with a small constant (3 at
//! the knots): bounded by the largest step-to-step jump of the resolver's
//! output, which the CLI reports. For `dexterous-strict` that jump is ~2e-3 per
//! 1 ms step, i.e. accelerations of a few rad/s^2; for `dexterous` as printed,
//! whose switch chatters, it is of order 1 rad/s per step, i.e. ~1e3 rad/s^2,
//! which is what makes Eq. (19) as printed unusable for a torque controller.
//! In [`ReferenceSource::Measured`] mode the future is unknown and
//! `q''_d = (q'_d,k - q'_d,k-1) / dt` (backward difference).
//!
//! # Control timing
//! [`ControlTiming::Continuous`] (default) evaluates Eq. (22) at every RK4 stage
//! of the plant with the interpolated reference: the ideal continuous
//! controller the paper assumes, for which the error obeys Eq. (23) to
//! integration accuracy (joint tracking error ~1e-11 on the case study).
//! [`ControlTiming::ZeroOrderHold`] computes `tau` once per step from the state
//! at the step's start and holds it, as a digital controller does; holding it
//! over 1 ms costs ~7e-5 of joint tracking error on the case study.

use crate::control::{ComputedTorque, ComputedTorqueConfig};
use crate::dynamics::{Disturbances, DynamicsParams, Plant, SaturationReport, UrvmDynamics};
use crate::error::{check_finite, Error, Result};
use crate::model::VEHICLE_DOF;
use crate::resolver::Resolver;
use crate::simulation::{History, Integrator, KinematicLoop, StepInfo};
use crate::trajectory::Trajectory;

/// Where the resolver's state comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReferenceSource {
    /// The resolver integrates its own `q_d` (Fig. 3, the paper's scheme).
    #[default]
    Integrated,
    /// The resolver is fed the measured plant state before every step.
    Measured,
}

/// When Eq. (22) is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControlTiming {
    /// Once per step, held over it (a digital controller).
    ZeroOrderHold,
    /// At every RK4 stage of the plant (an ideal continuous controller, the
    /// paper's assumption; the default).
    #[default]
    Continuous,
}

/// Settings of the closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopConfig {
    /// Step of the loop (s), default 1 ms.
    pub dt: f64,
    /// Integrator of the kinematic loop (the plant always uses RK4).
    pub integrator: Integrator,
    /// Where the resolver's state comes from.
    pub reference: ReferenceSource,
    /// When the controller is evaluated.
    pub timing: ControlTiming,
    /// The plant's parameters (the truth).
    pub plant: DynamicsParams,
    /// The controller: gains, model estimate, saturation.
    pub controller: ComputedTorqueConfig,
    /// Current and external wrench acting on the plant.
    pub disturbances: Disturbances,
}

impl Default for ClosedLoopConfig {
    fn default() -> Self {
        ClosedLoopConfig {
            dt: 1e-3,
            integrator: Integrator::Rk4,
            reference: ReferenceSource::Integrated,
            timing: ControlTiming::Continuous,
            plant: DynamicsParams::default(),
            controller: ComputedTorqueConfig::default(),
            disturbances: Disturbances::NONE,
        }
    }
}

/// What one closed-loop step did, at the step's start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClosedLoopStep {
    /// The kinematic loop's step (reference, resolver diagnostics).
    pub kinematic: StepInfo,
    /// Channels clipped by the actuator limits.
    pub saturation: SaturationReport,
    /// End-effector position of the plant at the step's start, `FK(q)`
    /// (m, m, rad: WORLD frame).
    pub end_effector: [f64; 3],
    /// End-effector position error of the plant, `|x_p,d - FK(q)|` (m).
    pub ee_error: f64,
    /// Largest joint-space tracking error `max_i |q_d,i - q_i|`.
    pub joint_error: f64,
    /// Mechanical power of the actuators `|tau . q'|` (W).
    pub power: f64,
}

/// Running figures of merit of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DynamicSummary {
    /// Simulated time (s).
    pub duration: f64,
    /// Largest end-effector error of the plant (m).
    pub max_ee_error: f64,
    /// Largest joint-space tracking error (m or rad).
    pub max_joint_error: f64,
    /// Peak horizontal thrust `|(tau_x, tau_y)|` (N).
    pub peak_thrust: f64,
    /// RMS horizontal thrust (N).
    pub rms_thrust: f64,
    /// Peak `|yaw moment|` (N m).
    pub peak_yaw_moment: f64,
    /// Peak joint torque `max |tau_i|` (N m).
    pub peak_joint_torque: f64,
    /// RMS joint torque over joints and time (N m).
    pub rms_joint_torque: f64,
    /// Energy used `int |tau . q'| dt` (J).
    pub energy: f64,
    /// Time with at least one channel saturated (s).
    pub saturated_time: f64,
    /// Largest desired acceleration `max |q''_d,i|` fed to the controller.
    pub peak_desired_acceleration: f64,
}

impl DynamicSummary {
    /// Every figure with its field name, in declaration order (printed with a
    /// `dynamic.` prefix by `urvm simulate --dynamics --summary-csv`).
    pub fn fields(&self) -> [(&'static str, f64); 11] {
        [
            ("duration", self.duration),
            ("max_ee_error", self.max_ee_error),
            ("max_joint_error", self.max_joint_error),
            ("peak_thrust", self.peak_thrust),
            ("rms_thrust", self.rms_thrust),
            ("peak_yaw_moment", self.peak_yaw_moment),
            ("peak_joint_torque", self.peak_joint_torque),
            ("rms_joint_torque", self.rms_joint_torque),
            ("energy", self.energy),
            ("saturated_time", self.saturated_time),
            ("peak_desired_acceleration", self.peak_desired_acceleration),
        ]
    }
}

/// The closed loop of Fig. 3. [`ClosedLoop::step`] does not allocate.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    kin: KinematicLoop,
    controller: ComputedTorque,
    plant: Plant,
    config: ClosedLoopConfig,
    q_init: Vec<f64>,
    /// Reference at the start (`*0`) and end (`*1`) of the current step.
    q0: Vec<f64>,
    v0: Vec<f64>,
    q1: Vec<f64>,
    v1: Vec<f64>,
    v_prev: Vec<f64>,
    /// Reference interpolated at a stage.
    qs: Vec<f64>,
    vs: Vec<f64>,
    acc: Vec<f64>,
    tau: Vec<f64>,
    rec_q: Vec<f64>,
    rec_v: Vec<f64>,
    info: StepInfo,
    next_info: StepInfo,
    primed: bool,
    step_index: u64,
    sum_thrust2: f64,
    sum_torque2: f64,
    summary: DynamicSummary,
}

impl ClosedLoop {
    /// A closed loop starting at rest in `q0`, the resolver following `trajectory`.
    pub fn new(
        resolver: Resolver,
        trajectory: Trajectory,
        q0: &[f64],
        config: ClosedLoopConfig,
    ) -> Result<Self> {
        let model = resolver.model().clone();
        model.check_state(q0)?;
        config.disturbances.check()?;
        let n = model.n_dof();
        let dynamics = UrvmDynamics::new(&model, config.plant.clone())?;
        let controller = ComputedTorque::new(&model, &config.plant, config.controller.clone())?;
        let plant = Plant::new(dynamics, q0, &vec![0.0; n])?;
        let kin = KinematicLoop::new(resolver, trajectory, q0, config.dt, config.integrator)?;
        let z = vec![0.0; n];
        Ok(ClosedLoop {
            kin,
            controller,
            plant,
            q_init: q0.to_vec(),
            q0: z.clone(),
            v0: z.clone(),
            q1: z.clone(),
            v1: z.clone(),
            v_prev: z.clone(),
            qs: z.clone(),
            vs: z.clone(),
            acc: z.clone(),
            tau: z.clone(),
            rec_q: z.clone(),
            rec_v: z,
            info: StepInfo::default(),
            next_info: StepInfo::default(),
            primed: false,
            step_index: 0,
            sum_thrust2: 0.0,
            sum_torque2: 0.0,
            summary: DynamicSummary::default(),
            config,
        })
    }

    /// Back to the start: plant at rest in `q0`, resolver memory cleared.
    pub fn reset(&mut self) -> Result<()> {
        let n = self.q_init.len();
        self.kin.reset();
        // A new plant, so that its clock restarts at 0 too.
        self.plant = Plant::new(self.plant.dynamics().clone(), &self.q_init, &vec![0.0; n])?;
        self.primed = false;
        self.step_index = 0;
        self.sum_thrust2 = 0.0;
        self.sum_torque2 = 0.0;
        self.summary = DynamicSummary::default();
        self.v_prev.fill(0.0);
        Ok(())
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.step_index as f64 * self.config.dt
    }

    /// The plant (actual state `q`, `q'`).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The kinematic loop (the resolver and its reference state).
    pub fn kinematic_loop(&self) -> &KinematicLoop {
        &self.kin
    }

    /// The controller.
    pub fn controller(&self) -> &ComputedTorque {
        &self.controller
    }

    /// The configuration.
    pub fn config(&self) -> &ClosedLoopConfig {
        &self.config
    }

    /// The actuator command of the last step `[F_x, F_y, N, tau_1..]`.
    pub fn tau(&self) -> &[f64] {
        &self.tau
    }

    /// Desired state at the start of the last step: `(q_d, q'_d, q''_d)`.
    pub fn desired(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.q0, &self.v0, &self.acc)
    }

    /// Figures of merit so far.
    pub fn summary(&self) -> DynamicSummary {
        let mut s = self.summary;
        let steps = self.step_index.max(1) as f64;
        s.duration = self.time();
        s.rms_thrust = (self.sum_thrust2 / steps).sqrt();
        let joints = (self.q_init.len() - VEHICLE_DOF).max(1) as f64;
        s.rms_joint_torque = (self.sum_torque2 / (steps * joints)).sqrt();
        s
    }

    /// Replace the disturbances (current, external wrench) from now on.
    pub fn set_disturbances(&mut self, d: Disturbances) -> Result<()> {
        d.check()?;
        self.config.disturbances = d;
        Ok(())
    }

    /// Advance the kinematic loop one step from its current state: `q0`, `v0`
    /// become that state and the rate the resolver commands there.
    fn advance_reference(&mut self) -> Result<StepInfo> {
        self.q0.copy_from_slice(self.kin.state());
        let info = self.kin.step()?;
        self.v0.copy_from_slice(self.kin.qdot());
        Ok(info)
    }

    /// Desired state `(q_d, q'_d)` at the start of the last step taken.
    pub fn desired_at_start(&self) -> (&[f64], &[f64]) {
        (&self.rec_q, &self.rec_v)
    }

    /// One step of the loop: reference, control (Eq. 22), plant (Eq. 21).
    pub fn step(&mut self) -> Result<ClosedLoopStep> {
        let dt = self.config.dt;
        let measured = self.config.reference == ReferenceSource::Measured;
        if measured {
            self.v_prev.copy_from_slice(&self.v0);
            self.kin.set_state(self.plant.q())?;
            self.info = self.advance_reference()?;
            if !self.primed {
                self.v_prev.copy_from_slice(&self.v0);
                self.primed = true;
            }
        } else {
            if !self.primed {
                self.info = self.advance_reference()?;
                self.primed = true;
            }
            // One step ahead: the end point of this step and its rate.
            self.q1.copy_from_slice(self.kin.state());
            self.next_info = self.kin.step()?;
            self.v1.copy_from_slice(self.kin.qdot());
        }
        self.rec_q.copy_from_slice(&self.q0);
        self.rec_v.copy_from_slice(&self.v0);
        // Figures at the step's start, on the plant's state before the move.
        let q = self.plant.q();
        let fk = self.kin.resolver().model().forward_kinematics(q);
        let r = self.info.reference.position;
        let ee_error = ((r[0] - fk[0]).powi(2) + (r[1] - fk[1]).powi(2)).sqrt();
        let joint_error = self
            .q0
            .iter()
            .zip(q)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let info = self.info;
        let dist = self.config.disturbances;
        let timing = self.config.timing;
        let ClosedLoop {
            plant,
            controller,
            q0,
            v0,
            q1,
            v1,
            v_prev,
            qs,
            vs,
            acc,
            tau,
            ..
        } = self;
        let interp = Interp {
            h: dt,
            measured,
            q0,
            v0,
            q1,
            v1,
            v_prev,
        };
        let Tracked {
            saturation: sat,
            peak_acceleration: acc_peak,
            power,
        } = track(
            plant,
            controller,
            &interp,
            timing,
            &dist,
            tau,
            (qs, vs, acc),
        )?;
        check_finite("plant state", self.plant.q())?;
        // Book-keeping.
        let s = &mut self.summary;
        s.max_ee_error = s.max_ee_error.max(ee_error);
        s.max_joint_error = s.max_joint_error.max(joint_error);
        let thrust = (self.tau[0] * self.tau[0] + self.tau[1] * self.tau[1]).sqrt();
        s.peak_thrust = s.peak_thrust.max(thrust);
        s.peak_yaw_moment = s.peak_yaw_moment.max(self.tau[2].abs());
        self.sum_thrust2 += thrust * thrust;
        for t in &self.tau[VEHICLE_DOF..] {
            s.peak_joint_torque = s.peak_joint_torque.max(t.abs());
            self.sum_torque2 += t * t;
        }
        s.energy += power * dt;
        if sat.any() {
            s.saturated_time += dt;
        }
        s.peak_desired_acceleration = s.peak_desired_acceleration.max(acc_peak);
        if !measured {
            // Slide the window: this step's end is the next one's start.
            self.q0.copy_from_slice(&self.q1);
            self.v0.copy_from_slice(&self.v1);
            self.info = self.next_info;
        }
        self.step_index += 1;
        Ok(ClosedLoopStep {
            kinematic: info,
            saturation: sat,
            end_effector: fk,
            ee_error,
            joint_error,
            power,
        })
    }

    /// Column names of the dynamic part of a recorded history.
    pub fn extra_columns(n_links: usize) -> Vec<String> {
        let mut c: Vec<String> = ["xv_act", "yv_act", "qv_act"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        c.extend((1..=n_links).map(|i| format!("q{i}_act")));
        c.extend(
            ["dxv_act", "dyv_act", "dqv_act"]
                .iter()
                .map(|s| s.to_string()),
        );
        c.extend((1..=n_links).map(|i| format!("dq{i}_act")));
        c.extend(["tau_x", "tau_y", "tau_yaw"].iter().map(|s| s.to_string()));
        c.extend((1..=n_links).map(|i| format!("tau{i}")));
        c.extend(
            [
                "xe_act",
                "ye_act",
                "ee_err_act",
                "joint_err",
                "power",
                "saturated",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        c
    }

    /// Run until `t_end`, recording every step.
    pub fn run(&mut self, t_end: f64) -> Result<History> {
        if !(t_end.is_finite() && t_end >= 0.0) {
            return Err(Error::invalid("t_end", "must be finite and >= 0"));
        }
        let n_links = self.q_init.len() - VEHICLE_DOF;
        let mut h = History::with_extra(n_links, &Self::extra_columns(n_links));
        let steps = crate::simulation::run_steps(t_end, self.config.dt)? as usize;
        h.reserve(steps);
        // Row buffers, reused: recording does not allocate per step.
        let n = self.q_init.len();
        let (mut qa, mut va) = (vec![0.0; n], vec![0.0; n]);
        let mut extra = Vec::with_capacity(3 * n + 6);
        for _ in 0..steps {
            qa.copy_from_slice(self.plant.q());
            va.copy_from_slice(self.plant.qd());
            let st = self.step()?;
            extra.clear();
            extra.extend_from_slice(&qa);
            extra.extend_from_slice(&va);
            extra.extend_from_slice(&self.tau);
            extra.extend_from_slice(&[
                st.end_effector[0],
                st.end_effector[1],
                st.ee_error,
                st.joint_error,
                st.power,
                st.saturation.count() as f64,
            ]);
            h.push_with(&st.kinematic, &self.rec_q, &self.rec_v, &extra);
        }
        Ok(h)
    }
}

/// What [`track`] reports of a step.
pub(crate) struct Tracked {
    /// Union of the saturation reports of the step's start and its stages.
    pub(crate) saturation: SaturationReport,
    /// Largest `|q''_d|` of the reference at the step's start.
    pub(crate) peak_acceleration: f64,
    /// Mechanical power `|tau . q'|` at the step's start (W).
    pub(crate) power: f64,
}

/// Advance `plant` by one step of `interp.h` under computed torque (Eq. 22)
/// tracking the reference `interp`, with `timing`: the command at the step's
/// start is computed into `tau` (it stays there: the command of the step);
/// with [`ControlTiming::Continuous`] Eq. (22) is then evaluated on the RK4
/// stage states (stage 1 is the step's start, whose command is `tau`), with
/// [`ControlTiming::ZeroOrderHold`] `tau` is held. `scratch` holds the
/// reference buffers `(q_d, q'_d, q''_d)`. Shared by [`ClosedLoop::step`] and
/// the FMU's dynamic loop, so that both integrate the same arithmetic.
pub(crate) fn track(
    plant: &mut Plant,
    controller: &mut ComputedTorque,
    interp: &Interp,
    timing: ControlTiming,
    dist: &Disturbances,
    tau: &mut [f64],
    scratch: (&mut [f64], &mut [f64], &mut [f64]),
) -> Result<Tracked> {
    let (qs, vs, acc) = scratch;
    interp.at(0.0, qs, vs, acc);
    let peak_acceleration = acc.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let mut sat = controller.step(plant.q(), plant.qd(), qs, vs, acc, tau)?;
    let power = tau
        .iter()
        .zip(plant.qd())
        .map(|(t, v)| t * v)
        .sum::<f64>()
        .abs();
    let tau: &[f64] = tau;
    match timing {
        ControlTiming::ZeroOrderHold => plant.rk4_step(interp.h, tau, dist)?,
        ControlTiming::Continuous => {
            let t0 = plant.time();
            let mut first_stage = true;
            // The body poses depend on the geometry alone: shared when the
            // estimate has the plant's (as it does when built for this plant).
            let shared = controller.estimate().model() == plant.dynamics().model();
            plant.rk4_step_posed(interp.h, dist, |t, q, qd, pose, out| {
                if first_stage {
                    // The step's start: the state and reference of `tau`
                    // (bit for bit what a new evaluation would give).
                    first_stage = false;
                    out.copy_from_slice(tau);
                    return Ok(());
                }
                interp.at(t - t0, qs, vs, acc);
                let pose = shared.then_some(pose);
                sat = sat.union(controller.step_with(pose, q, qd, qs, vs, acc, out)?);
                Ok(())
            })?;
        }
    }
    Ok(Tracked {
        saturation: sat,
        peak_acceleration,
        power,
    })
}

/// The reference over one step: cubic Hermite between `(q0, v0)` and
/// `(q1, v1)`, or in measured mode the linear extrapolation of `(q0, v0)` with
/// the backward-difference acceleration.
pub(crate) struct Interp<'a> {
    pub(crate) h: f64,
    pub(crate) measured: bool,
    pub(crate) q0: &'a [f64],
    pub(crate) v0: &'a [f64],
    pub(crate) q1: &'a [f64],
    pub(crate) v1: &'a [f64],
    pub(crate) v_prev: &'a [f64],
}

impl Interp<'_> {
    pub(crate) fn at(&self, s: f64, qs: &mut [f64], vs: &mut [f64], acc: &mut [f64]) {
        let h = self.h;
        for i in 0..qs.len() {
            if self.measured {
                qs[i] = self.q0[i] + s * self.v0[i];
                vs[i] = self.v0[i];
                acc[i] = (self.v0[i] - self.v_prev[i]) / h;
                continue;
            }
            let (p0, m0, m1) = (self.q0[i], self.v0[i], self.v1[i]);
            let dp = self.q1[i] - p0;
            let a0 = (6.0 * dp - h * (4.0 * m0 + 2.0 * m1)) / (h * h);
            let j = (6.0 * h * (m0 + m1) - 12.0 * dp) / (h * h * h);
            qs[i] = p0 + s * (m0 + s * (0.5 * a0 + s * j / 6.0));
            vs[i] = m0 + s * (a0 + 0.5 * j * s);
            acc[i] = a0 + j * s;
        }
    }
}
