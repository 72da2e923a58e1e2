//! The closed loop of Fig. 3: the vehicle's controller
//! ([`crate::planar::control_loop::ControlLoop`]: the redundancy resolution, "RR",
//! gives the joint-space reference `(q_d, q'_d, q''_d)`, the computed-torque
//! law, "MC", Eq. 22, turns it into thruster forces and joint torques) and
//! the URVM plant (Eq. 21), which moves under them with a water current and
//! an external wrench on the vehicle as disturbances.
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
//! The controller integrates the reference over each step and previews the
//! resolver's rate at its end ([`crate::planar::control_loop::Interpolation::Hermite`]):
//! over `[t_k, t_k + dt]` the reference is the cubic Hermite interpolant of
//! `(q_d,k, q'_d,k)` and `(q_d,k+1, q'_d,k+1)`, whose second derivative is the
//! desired acceleration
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
//!
//! # Sampled: a controller FMU and a plant FMU in a co-simulation
//! With [`Sampling`] (`urvm simulate --dynamics --sampled H --delay 1`) the
//! loop is the monolithic equivalent of a co-simulation master that connects
//! the controller and the plant at the communication step `H` (a whole
//! multiple of `dt`):
//! * at every communication point `t_k = k H` the controller takes one
//!   deployable tick ([`crate::planar::control_loop::ControlLoop::tick`], what
//!   `urvm_control_loop_step` and the controller FMU's `fmi2DoStep` do) on
//!   the plant state sampled there, with the trajectory's command at `t_k`
//!   and the sample time `H`: the reference integrated by explicit Euler,
//!   `q''_d` by backward difference, Eq. 22 at the sampled state;
//! * with the one-sample delay (`one_sample_delay`, `--delay 1`, the default)
//!   its command `tau_k` is applied by the plant over `[t_k+1, t_k+2]`, and
//!   `tau = 0` over the first step: a master that exchanges values between
//!   steps and steps both components side by side delivers the controller's
//!   output one step later; without (`--delay 0`) over `[t_k, t_k+1]`, as a
//!   master that steps the controller first and feeds its output through;
//! * the plant integrates RK4 at `dt` sub-steps within each `H` with the
//!   command held.
//!
//! The recorded history keeps one row per `dt`: the plant's state, the
//! command applied over the sub-step, the end-effector error against the
//! trajectory at the row's time; the reference columns and diagnostics are
//! those of the last tick (held between ticks, as a controller FMU's outputs
//! are). On the case study (`dexterous-strict`) the loop is stable at
//! `H` = 1 ms and 10 ms; the largest end-effector error is 2.6e-5 m and
//! 2.8e-4 m with the delay, 1.9e-5 m and 2.0e-4 m without.

pub use crate::control_loop::ReferenceSource;
use crate::control_loop::{Integrator, StepInfo};
use crate::error::{check_finite, Error, Result};
use crate::planar::control::{ComputedTorque, ComputedTorqueConfig};
use crate::planar::control_loop::{ControlLoop, ControlLoopConfig, Interpolation, StepTimes};
use crate::planar::dynamics::{Disturbances, DynamicsParams, Plant, SaturationReport};
use crate::planar::model::VEHICLE_DOF;
pub use crate::planar::plant_loop::ControlTiming;
use crate::planar::plant_loop::{power_of, PlantLoop, Tracked};
use crate::planar::simulation::History;
use crate::planar::{PlanarModel, TaskSample, Trajectory};
use crate::resolver::Resolver;

/// The controller sampled as a co-simulation master runs a controller FMU
/// and a plant FMU at the communication step `period` (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// The controller's sample time, the communication step `h` (s): a whole
    /// multiple of the loop's `dt`.
    pub period: f64,
    /// The controller's command is applied over the next period (one-sample
    /// actuation delay, `tau = 0` over the first), as when both components
    /// are stepped side by side; `false`: over the period it was computed
    /// for (a master that steps the controller first, feeding its output
    /// through).
    pub one_sample_delay: bool,
}

/// Settings of the closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopConfig {
    /// Step of the loop (s), default 1 ms; with [`Sampling`], the plant's RK4
    /// sub-step.
    pub dt: f64,
    /// Integrator of the kinematic loop (the plant always uses RK4; not used
    /// with [`Sampling`], whose controller integrates `q_d` as deployed).
    pub integrator: Integrator,
    /// Where the resolver's state comes from.
    pub reference: ReferenceSource,
    /// When the controller is evaluated (not used with [`Sampling`]).
    pub timing: ControlTiming,
    /// The controller ticked once per period on the sampled plant state
    /// (`None`: the reference of every step is tracked as `timing` says).
    pub sampling: Option<Sampling>,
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
            sampling: None,
            plant: DynamicsParams::default(),
            controller: ComputedTorqueConfig::default(),
            disturbances: Disturbances::NONE,
        }
    }
}

impl ClosedLoopConfig {
    /// The controller's settings in this loop: with [`Sampling`] the
    /// deployable tick (explicit Euler, backward-difference `q''_d`), else the
    /// kinematic loop's integrator with the Hermite reference (integrated) or
    /// the backward difference (measured).
    pub fn control_loop(&self) -> ControlLoopConfig {
        if self.sampling.is_some() {
            return ControlLoopConfig {
                reference: self.reference,
                ..ControlLoopConfig::default()
            };
        }
        ControlLoopConfig {
            reference: self.reference,
            interpolation: match self.reference {
                ReferenceSource::Integrated => Interpolation::Hermite,
                ReferenceSource::Measured => Interpolation::BackwardDifference,
            },
            integrator: self.integrator,
        }
    }

    /// Sub-steps of `dt` per controller tick (1 without [`Sampling`]);
    /// refused unless the period is a whole multiple of `dt` (to `1e-9`).
    pub fn substeps(&self) -> Result<u64> {
        let Some(s) = self.sampling else {
            return Ok(1);
        };
        if !(s.period.is_finite() && s.period > 0.0) {
            return Err(Error::invalid(
                "sampling.period",
                format!("must be finite and > 0, got {:e}", s.period),
            ));
        }
        let m = (s.period / self.dt).round();
        if !((1.0..=1e9).contains(&m) && (m * self.dt - s.period).abs() <= 1e-9 * s.period) {
            return Err(Error::invalid(
                "sampling.period",
                format!(
                    "{:e} s is not a whole multiple of the step dt = {:e} s",
                    s.period, self.dt
                ),
            ));
        }
        Ok(m as u64)
    }
}

/// What one closed-loop step did, at the step's start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClosedLoopStep {
    /// The kinematic loop's step (reference, resolver diagnostics).
    pub kinematic: StepInfo<TaskSample>,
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

impl std::fmt::Display for DynamicSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "max end-effector error (plant) {:.3e} m",
            self.max_ee_error
        )?;
        writeln!(
            f,
            "max joint tracking error       {:.3e}",
            self.max_joint_error
        )?;
        writeln!(
            f,
            "thrust peak / RMS              {:.1} / {:.1} N",
            self.peak_thrust, self.rms_thrust
        )?;
        writeln!(
            f,
            "yaw moment peak                {:.3e} N m",
            self.peak_yaw_moment
        )?;
        writeln!(
            f,
            "joint torque peak / RMS        {:.1} / {:.1} N m",
            self.peak_joint_torque, self.rms_joint_torque
        )?;
        writeln!(f, "energy used                    {:.1} J", self.energy)?;
        writeln!(
            f,
            "time in saturation             {:.3} s",
            self.saturated_time
        )?;
        write!(
            f,
            "peak desired acceleration      {:.3e}",
            self.peak_desired_acceleration
        )
    }
}

/// The actuator command of a sampled loop: the one applied over the current
/// period and (with the one-sample delay) the one waiting for the next.
#[derive(Debug, Clone)]
struct Actuation {
    pending: Vec<f64>,
    pending_saturation: SaturationReport,
    saturation: SaturationReport,
}

/// The closed loop of Fig. 3: a [`ControlLoop`] and the plant.
/// [`ClosedLoop::step`] does not allocate.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    /// The controller and the plant.
    inner: PlantLoop,
    trajectory: Trajectory,
    config: ClosedLoopConfig,
    substeps: u64,
    q_init: Vec<f64>,
    actuation: Actuation,
    info: StepInfo<TaskSample>,
    step_index: u64,
    sum_thrust2: f64,
    sum_torque2: f64,
    summary: DynamicSummary,
}

impl ClosedLoop {
    /// A closed loop starting at rest in `q0`, the resolver following `trajectory`.
    pub fn new(
        resolver: Resolver<PlanarModel>,
        trajectory: Trajectory,
        q0: &[f64],
        config: ClosedLoopConfig,
    ) -> Result<Self> {
        let model = resolver.model().clone();
        model.check_state(q0)?;
        config.disturbances.check()?;
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(Error::invalid(
                "dt",
                format!("must be finite and > 0, got {}", config.dt),
            ));
        }
        let substeps = config.substeps()?;
        let n = model.n_dof();
        let inner = PlantLoop::new(
            resolver,
            q0,
            &config.plant,
            config.controller.clone(),
            config.control_loop(),
            config.timing,
        )?;
        let z = vec![0.0; n];
        Ok(ClosedLoop {
            inner,
            trajectory,
            substeps,
            q_init: q0.to_vec(),
            actuation: Actuation {
                pending: z,
                pending_saturation: SaturationReport::NONE,
                saturation: SaturationReport::NONE,
            },
            info: StepInfo::default(),
            step_index: 0,
            sum_thrust2: 0.0,
            sum_torque2: 0.0,
            summary: DynamicSummary::default(),
            config,
        })
    }

    /// Back to the start: plant at rest in `q0`, controller memory cleared.
    pub fn reset(&mut self) -> Result<()> {
        let n = self.q_init.len();
        let inner = &mut self.inner;
        inner.control.reset();
        // A new plant, so that its clock restarts at 0 too.
        inner.plant = Plant::new(inner.plant.dynamics().clone(), &self.q_init, &vec![0.0; n])?;
        self.step_index = 0;
        self.sum_thrust2 = 0.0;
        self.sum_torque2 = 0.0;
        self.summary = DynamicSummary::default();
        self.inner.tau.fill(0.0);
        self.actuation.pending.fill(0.0);
        self.actuation.pending_saturation = SaturationReport::NONE;
        self.actuation.saturation = SaturationReport::NONE;
        Ok(())
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.step_index as f64 * self.config.dt
    }

    /// The plant (actual state `q`, `q'`).
    pub fn plant(&self) -> &Plant {
        &self.inner.plant
    }

    /// The controller (resolver, computed torque and their memory).
    pub fn control_loop(&self) -> &ControlLoop {
        &self.inner.control
    }

    /// The computed-torque law.
    pub fn controller(&self) -> &ComputedTorque {
        self.inner.control.controller()
    }

    /// The trajectory the end-effector follows.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The configuration.
    pub fn config(&self) -> &ClosedLoopConfig {
        &self.config
    }

    /// The actuator command applied over the last step `[F_x, F_y, N, tau_1..]`.
    pub fn tau(&self) -> &[f64] {
        &self.inner.tau
    }

    /// Desired state at the start of the last step (of the last tick, with
    /// [`Sampling`]): `(q_d, q'_d, q''_d)`.
    pub fn desired(&self) -> (&[f64], &[f64], &[f64]) {
        (
            self.inner.control.q_d(),
            self.inner.control.qd_d(),
            self.inner.control.qdd_d(),
        )
    }

    /// Desired state `(q_d, q'_d)` at the start of the last step taken.
    pub fn desired_at_start(&self) -> (&[f64], &[f64]) {
        (self.inner.control.q_d(), self.inner.control.qd_d())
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

    /// One step of the loop: reference, control (Eq. 22), plant (Eq. 21).
    pub fn step(&mut self) -> Result<ClosedLoopStep> {
        let dt = self.config.dt;
        // The controller's part at the step's start.
        let tick = match self.config.sampling {
            None => {
                let times = StepTimes::uniform(self.step_index, dt);
                let traj = &self.trajectory;
                self.info = self.inner.advance(times, |t| traj.sample(t))?;
                None
            }
            Some(s) => Some(self.sampled_tick(s)?),
        };
        // Figures at the step's start, on the plant's state before the move.
        let q = self.inner.plant.q();
        let fk = self.inner.control.resolver().model().forward_kinematics(q);
        let r = self.info.reference.position;
        let ee_error = ((r[0] - fk[0]).powi(2) + (r[1] - fk[1]).powi(2)).sqrt();
        let joint_error = self
            .inner
            .control
            .q_d()
            .iter()
            .zip(q)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let dist = self.config.disturbances;
        let Tracked {
            saturation: sat,
            peak_acceleration: acc_peak,
            power,
        } = match tick {
            None => self.inner.track(&dist)?,
            Some(peak_acceleration) => {
                let power = power_of(&self.inner.tau, self.inner.plant.qd());
                self.inner.plant.rk4_step(dt, &self.inner.tau, &dist)?;
                Tracked {
                    saturation: self.actuation.saturation,
                    peak_acceleration,
                    power,
                }
            }
        };
        check_finite("plant state", self.inner.plant.q())?;
        // Book-keeping.
        let s = &mut self.summary;
        s.max_ee_error = s.max_ee_error.max(ee_error);
        s.max_joint_error = s.max_joint_error.max(joint_error);
        let thrust =
            (self.inner.tau[0] * self.inner.tau[0] + self.inner.tau[1] * self.inner.tau[1]).sqrt();
        s.peak_thrust = s.peak_thrust.max(thrust);
        s.peak_yaw_moment = s.peak_yaw_moment.max(self.inner.tau[2].abs());
        self.sum_thrust2 += thrust * thrust;
        for t in &self.inner.tau[VEHICLE_DOF..] {
            s.peak_joint_torque = s.peak_joint_torque.max(t.abs());
            self.sum_torque2 += t * t;
        }
        s.energy += power * dt;
        if sat.any() {
            s.saturated_time += dt;
        }
        s.peak_desired_acceleration = s.peak_desired_acceleration.max(acc_peak);
        self.step_index += 1;
        Ok(ClosedLoopStep {
            kinematic: self.info,
            saturation: sat,
            end_effector: fk,
            ee_error,
            joint_error,
            power,
        })
    }

    /// The sampled controller at the start of a step: on a tick (every
    /// `substeps` steps) the deployable [`ControlLoop::tick`] on the plant's
    /// state with the trajectory's command there, and the command to apply
    /// (this tick's, or the last one's with the one-sample delay) into
    /// `self.tau`. Returns `max |q''_d|` of the tick (0 between ticks).
    fn sampled_tick(&mut self, s: Sampling) -> Result<f64> {
        let t = self.time();
        let reference = self.trajectory.sample(t);
        let mut peak = 0.0;
        if self.step_index.is_multiple_of(self.substeps) {
            let tick = self.inner.control.tick(
                self.inner.plant.q(),
                self.inner.plant.qd(),
                &reference,
                s.period,
                false,
            )?;
            peak = self
                .inner
                .control
                .qdd_d()
                .iter()
                .fold(0.0f64, |m, a| m.max(a.abs()));
            let a = &mut self.actuation;
            if s.one_sample_delay {
                self.inner.tau.copy_from_slice(&a.pending);
                a.saturation = a.pending_saturation;
                a.pending.copy_from_slice(self.inner.control.tau());
                a.pending_saturation = tick.saturation;
            } else {
                self.inner.tau.copy_from_slice(self.inner.control.tau());
                a.saturation = tick.saturation;
            }
            self.info.diagnostics = tick.diagnostics;
        }
        // The row's reference is the trajectory now; its diagnostics the last
        // tick's.
        self.info.time = t;
        self.info.reference = reference;
        Ok(peak)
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
        let steps = crate::control_loop::run_steps(t_end, self.config.dt)? as usize;
        h.reserve(steps);
        // Row buffers, reused: recording does not allocate per step.
        let n = self.q_init.len();
        let (mut qa, mut va) = (vec![0.0; n], vec![0.0; n]);
        let mut extra = Vec::with_capacity(3 * n + 6);
        for _ in 0..steps {
            qa.copy_from_slice(self.inner.plant.q());
            va.copy_from_slice(self.inner.plant.qd());
            let st = self.step()?;
            extra.clear();
            extra.extend_from_slice(&qa);
            extra.extend_from_slice(&va);
            extra.extend_from_slice(&self.inner.tau);
            extra.extend_from_slice(&[
                st.end_effector[0],
                st.end_effector[1],
                st.ee_error,
                st.joint_error,
                st.power,
                st.saturation.count() as f64,
            ]);
            let (q_d, v_d) = self.desired_at_start();
            h.push_with(&st.kinematic, q_d, v_d, &extra);
        }
        Ok(h)
    }
}
