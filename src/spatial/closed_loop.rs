//! The closed loop of Fig. 3 in 3-D: the resolver ("RR", the core's
//! [`ReferenceGenerator`] on the [`SpatialModel`]) gives the reference
//! `(x_d, zeta_d, zeta_d')`, spatial computed torque ("MC",
//! [`SpatialComputedTorque`]) turns it into a body wrench and joint torques,
//! the allocation into eight thrusts, and the [`SpatialPlant`] (engine,
//! fluid, thrusters) moves under them. The controller's half (reference,
//! law, allocation and their memory) is one [`SpatialController`], which
//! the torque-level spatial controller FMU serves too; this loop composes it
//! with the plant and keeps the record.
//!
//! # Timing
//! A digital controller at the period `H` (default 10 ms, the spatial case
//! study's step and communication step): at every tick `t_k = k H` it
//! samples the plant's state, takes one step of the reference generator
//! (the reference integrated from its own state `x_d`, closed-loop inverse
//! kinematics, started at the measured state on the first tick, by the case
//! study's integrator at `H`), evaluates the law at the sampled state and
//! hands the command to the plant, which holds it over `[t_k, t_k + H]` in
//! RK4 sub-steps of `dt` (default 1 ms): the controller's output is fed
//! through in the same period (no sample of delay).
//!
//! # The reference
//! `x_d(t_k)` and `zeta_d(t_k)` are the generator's state and rate at the
//! tick's start; the vehicle's rows of `zeta_d` are the commanded components
//! of `nu` ([`crate::spatial::VehicleDofs`]), the others zero. The desired
//! acceleration is the backward difference
//! `zeta_d'(t_k) = (zeta_d(t_k) - zeta_d(t_k-1)) / H` (zero on the first
//! tick), what a deployed controller that cannot preview the resolver
//! computes; it lags the true one by `H / 2`.
//!
//! # Record and figures
//! One row per tick ([`SpatialClosedLoopRun`]) and a [`DynamicSummary`]:
//! the tool's error against the path (largest, final), the vehicle's
//! displacement from its start while the target is in the arm's reach, the
//! time with at least one thruster at a limit, the peak thrust, the
//! actuators' energy `int (|tau_b . nu| + sum_i |tau_i q_i'|) dt` (J,
//! sampled at the ticks) and the plant's net actuator work.
//! [`SpatialClosedLoop::tick`] does not allocate.
//!
//! # The velocity level
//! With [`ControlLevel::Velocity`] the loop is the one a BlueROV2 + Alpha 5
//! runs under a kinematic controller: the resolver steps from the measured
//! state at every tick (closed-loop inverse kinematics on the measurement),
//! its body-twist reference `nu_ref = zeta_d[0..6]` goes to the
//! [`VelocityController`](crate::spatial::velocity_control::VelocityController)
//! (PI with the vehicle's model feed-forward, then allocation; `nu_ref'` the backward difference), its joint-rate reference
//! to the joints' PD velocity servos ([`JointDrive::VelocityPd`], gains
//! [`SpatialClosedLoopConfig::joint_servo`]). The record's `error` rows are
//! then the velocity errors `[nu_ref - nu; q'_ref - q']`, its joint torques
//! zero (the servos' efforts stay inside the plant), so the energy counts
//! the thrusters only.

use crate::control_loop::{ReferenceGenerator, StepInfo};
use crate::csv::RunTable;
use crate::error::{Error, Result};
use crate::spatial::case_study::SpatialCaseStudy;
use crate::spatial::control::{ComputedTorqueConfig, SpatialCommand, SpatialComputedTorque};
use crate::spatial::controller::{SpatialController, SpatialControllerConfig};
use crate::spatial::hydrodynamics::{HydroParams, OceanCurrent};
use crate::spatial::joint_drive::JointDrive;
use crate::spatial::model::SpatialModel;
use crate::spatial::plant::{PlantConfig, SpatialPlant, DEFAULT_DT};
use crate::spatial::pose::VehiclePose;
use crate::spatial::task_model::{SpatialTaskKinematics, SpatialTaskSample, POSE_COORDS};
use crate::spatial::trajectory::SpatialTrajectory;
use crate::spatial::velocity_control::VelocityControlConfig;
pub use crate::spatial::velocity_control::{ControlLevel, JointServo};
use crate::task_model::TaskModel;

/// Settings of a [`SpatialClosedLoop`].
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialClosedLoopConfig {
    /// Control period `H` (s); a whole multiple of `dt`. Default 10 ms.
    pub period: f64,
    /// The plant's RK4 step (s). Default [`DEFAULT_DT`].
    pub dt: f64,
    /// The ocean current acting on the plant.
    pub current: OceanCurrent,
    /// The controller (gains, model estimate, allocation).
    pub controller: ComputedTorqueConfig,
    /// Torque or velocity level.
    pub level: ControlLevel,
    /// The velocity controller at the velocity level (its model scale and
    /// allocation are taken from `controller`).
    pub velocity: VelocityControlConfig,
    /// The joints' servos at the velocity level.
    pub joint_servo: JointServo,
}

impl Default for SpatialClosedLoopConfig {
    fn default() -> Self {
        SpatialClosedLoopConfig {
            period: 0.01,
            dt: DEFAULT_DT,
            current: OceanCurrent::default(),
            controller: ComputedTorqueConfig::default(),
            level: ControlLevel::Torque,
            velocity: VelocityControlConfig::default(),
            joint_servo: JointServo::Ideal,
        }
    }
}

/// Figures of merit of a closed-loop run (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DynamicSummary {
    /// Simulated time (s).
    pub duration: f64,
    /// Largest `|p_d - p_tool|` of the plant (m).
    pub max_tool_error: f64,
    /// `|p_d - p_tool|` at the end (m).
    pub final_tool_error: f64,
    /// Largest distance of the vehicle from its start while the target is in
    /// reach (m).
    pub vehicle_displacement_in_reach: f64,
    /// Distance of the vehicle from its start at the end (m).
    pub final_vehicle_displacement: f64,
    /// Largest attitude change of the vehicle from its start (rad).
    pub max_vehicle_rotation: f64,
    /// Largest configuration error `max |e|` against the reference (m, rad).
    pub max_tracking_error: f64,
    /// Time with at least one thruster at a limit (s).
    pub saturated_time: f64,
    /// Time with at least one joint effort clipped (s).
    pub clipped_time: f64,
    /// Peak `|f_k|` over thrusters and time (N).
    pub peak_thrust: f64,
    /// Largest `|B f - tau_b|` of the allocation (N, N m).
    pub max_wrench_error: f64,
    /// Peak joint effort (N m).
    pub peak_joint_torque: f64,
    /// `int (|tau_b . nu| + sum_i |tau_i q_i'|) dt` (J).
    pub energy: f64,
    /// The plant's net actuator work (J).
    pub actuator_work: f64,
}

impl DynamicSummary {
    /// Every figure with its field name.
    pub fn fields(&self) -> [(&'static str, f64); 14] {
        [
            ("duration", self.duration),
            ("max_tool_error", self.max_tool_error),
            ("final_tool_error", self.final_tool_error),
            (
                "vehicle_displacement_in_reach",
                self.vehicle_displacement_in_reach,
            ),
            (
                "final_vehicle_displacement",
                self.final_vehicle_displacement,
            ),
            ("max_vehicle_rotation", self.max_vehicle_rotation),
            ("max_tracking_error", self.max_tracking_error),
            ("saturated_time", self.saturated_time),
            ("clipped_time", self.clipped_time),
            ("peak_thrust", self.peak_thrust),
            ("max_wrench_error", self.max_wrench_error),
            ("peak_joint_torque", self.peak_joint_torque),
            ("energy", self.energy),
            ("actuator_work", self.actuator_work),
        ]
    }

    /// `name,value` lines of every figure.
    pub fn to_csv(&self) -> String {
        crate::csv::fields_csv(&self.fields())
    }
}

impl std::fmt::Display for DynamicSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, v) in self.fields() {
            writeln!(f, "{name:32} {v:.6e}")?;
        }
        Ok(())
    }
}

/// The closed loop of the module docs.
#[derive(Debug, Clone)]
pub struct SpatialClosedLoop {
    model: SpatialModel,
    controller: SpatialController,
    trajectory: SpatialTrajectory,
    attitude: [f64; 4],
    plant: SpatialPlant,
    period: f64,
    substeps: usize,
    in_reach_time: f64,
    start: VehiclePose,
    tick: u64,
    kin: SpatialTaskKinematics,
    x: Vec<f64>,
    summary: DynamicSummary,
}

impl SpatialClosedLoop {
    /// The loop of the case study `case` (its system, path, scheme,
    /// resolver parameters at the step `config.period`, start state and
    /// integrator) on the plant of `hydro`, which must have thrusters.
    pub fn new(
        case: &SpatialCaseStudy,
        hydro: &HydroParams,
        config: SpatialClosedLoopConfig,
    ) -> Result<Self> {
        let SpatialClosedLoopConfig {
            period,
            dt,
            current,
            controller,
            level,
            velocity,
            joint_servo,
        } = config;
        let ratio = period / dt;
        let substeps = ratio.round();
        if !(period.is_finite() && dt.is_finite() && period > 0.0 && dt > 0.0)
            || substeps < 1.0
            || (substeps - ratio).abs() > 1e-9 * ratio
        {
            return Err(Error::invalid(
                "period",
                format!(
                    "the control period {period} s must be a whole multiple of the step {dt} s"
                ),
            ));
        }
        if hydro.thrusters.is_none() {
            return Err(Error::invalid(
                "hydrodynamics",
                "the closed loop needs a parameter file with thrusters",
            ));
        }
        let case = SpatialCaseStudy {
            dt: period,
            ..case.clone()
        };
        case.validate()?;
        let model = case.model.clone();
        let controller = SpatialController::new(
            case.resolver()?,
            case.integrator,
            hydro,
            SpatialControllerConfig {
                controller,
                level,
                velocity,
            },
        )?;
        let l = model.n_joints();
        let drive = match level {
            ControlLevel::Torque => JointDrive::Torque(vec![0.0; l]),
            ControlLevel::Velocity => match joint_servo {
                JointServo::Ideal => JointDrive::VelocityIdeal(vec![0.0; l]),
                JointServo::Pd(kp, kd) => JointDrive::VelocityPd {
                    command: vec![0.0; l],
                    kp,
                    kd,
                },
            },
        };
        let plant = SpatialPlant::new(
            &model,
            Some(hydro),
            PlantConfig {
                dt,
                current,
                pose: case.start,
                q: case.q0.clone(),
                qd: vec![0.0; l],
                drive,
                ..PlantConfig::at_rest(&model)
            },
        )?;
        Ok(SpatialClosedLoop {
            trajectory: case.trajectory()?,
            attitude: case.start_attitude(),
            kin: model.kinematics(),
            x: vec![0.0; TaskModel::n_coords(&model)],
            summary: DynamicSummary::default(),
            model,
            controller,
            plant,
            period,
            substeps: substeps as usize,
            in_reach_time: case.in_reach_time(),
            start: case.start,
            tick: 0,
        })
    }

    /// Time of the next tick (s).
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.period
    }

    /// The plant.
    pub fn plant(&self) -> &SpatialPlant {
        &self.plant
    }

    /// The computed-torque law (its last command in
    /// [`SpatialComputedTorque::command`] at the torque level).
    pub fn controller(&self) -> &SpatialComputedTorque {
        self.controller.law()
    }

    /// The controller: reference generator, law and their memory.
    pub fn spatial_controller(&self) -> &SpatialController {
        &self.controller
    }

    /// The reference generator.
    pub fn reference(&self) -> &ReferenceGenerator<SpatialModel> {
        self.controller.reference()
    }

    /// The running figures.
    pub fn summary(&self) -> &DynamicSummary {
        &self.summary
    }

    /// The tool's position of the plant now and its reference on the path
    /// at the time of the last tick (m, `{n}`).
    pub fn tool_and_target(&mut self) -> ([f64; 3], [f64; 3]) {
        let pose = *self.plant.pose();
        self.x[..POSE_COORDS].copy_from_slice(&pose.eta());
        self.x[POSE_COORDS..].copy_from_slice(self.plant.q());
        self.model.update(&mut self.kin, &self.x);
        let p = self.kin.kinematics().tool_position();
        (
            [p.x, p.y, p.z],
            self.trajectory.sample(self.time()).position,
        )
    }

    /// One control period: sample, reference, law, allocation, then the
    /// plant's sub-steps (module docs). Returns the command. On an error the
    /// loop should not be stepped again.
    pub fn tick(&mut self) -> Result<&SpatialCommand> {
        let t = self.time();
        let (tool, target) = self.tool_and_target();
        let (traj, att) = (&self.trajectory, self.attitude);
        let pose = *self.plant.pose();
        let cmd =
            self.controller
                .tick(t, self.period, &pose, self.plant.q(), self.plant.v(), |s| {
                    traj.sample_pose(s, att)
                })?;
        self.plant.set_thrust_command(cmd.thrust())?;
        self.plant
            .set_joint_command(self.controller.joint_command())?;
        update_figures(
            &mut self.summary,
            self.controller.command(),
            self.plant.v(),
            (t, self.period, self.in_reach_time),
            (&tool, &target),
            (&pose, &self.start),
        );
        for _ in 0..self.substeps {
            self.plant.step()?;
        }
        self.tick += 1;
        let f = &mut self.summary;
        f.duration = self.tick as f64 * self.period;
        f.actuator_work = self.plant.actuator_work();
        Ok(self.controller.command())
    }

    /// The resolver's step information of the last tick.
    pub fn last_step(&self) -> &StepInfo<SpatialTaskSample> {
        self.controller.last_step()
    }

    /// Run `duration` (s) of ticks and record one row per tick.
    pub fn run(&mut self, duration: f64) -> Result<SpatialClosedLoopRun> {
        let ticks = crate::control_loop::run_steps(duration, self.period)? as usize;
        let mut rec = SpatialClosedLoopRun::new(&self.model, self.plant_thrusters(), ticks);
        for _ in 0..ticks {
            let t = self.time();
            let (tool, target) = self.tool_and_target();
            let pose = *self.plant.pose();
            let q = self.plant.q().to_vec();
            let cmd = self.tick()?;
            rec.push(t, &pose, &q, &tool, &target, cmd);
        }
        rec.summary = self.summary;
        Ok(rec)
    }

    fn plant_thrusters(&self) -> usize {
        self.plant.thrusters().map_or(0, |t| t.len())
    }
}

/// The running figures of the module docs after the tick at `t` (period
/// `h`, target in reach until `in_reach`) with the command `cmd`, the
/// plant's `v_plant = [nu; q']`, the tool and its target, the vehicle's pose
/// and its start.
fn update_figures(
    f: &mut DynamicSummary,
    cmd: &SpatialCommand,
    v_plant: &[f64],
    (t, h, in_reach): (f64, f64, f64),
    (tool, target): (&[f64; 3], &[f64; 3]),
    (pose, start): (&VehiclePose, &VehiclePose),
) {
    let err = (0..3)
        .map(|k| (target[k] - tool[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    f.max_tool_error = f.max_tool_error.max(err);
    f.final_tool_error = err;
    let disp = (pose.position - start.position).norm();
    if t <= in_reach + 1e-9 {
        f.vehicle_displacement_in_reach = f.vehicle_displacement_in_reach.max(disp);
    }
    f.final_vehicle_displacement = disp;
    f.max_vehicle_rotation = f
        .max_vehicle_rotation
        .max(pose.orientation.angle_to(&start.orientation));
    f.max_tracking_error = cmd
        .error
        .iter()
        .fold(f.max_tracking_error, |m, e| m.max(e.abs()));
    if cmd.saturated_thrusters() > 0 {
        f.saturated_time += h;
    }
    if cmd.clipped_joints() > 0 {
        f.clipped_time += h;
    }
    f.peak_thrust = cmd
        .thrust()
        .iter()
        .fold(f.peak_thrust, |m, x| m.max(x.abs()));
    if let Some(a) = &cmd.allocation {
        f.max_wrench_error = f.max_wrench_error.max(a.error.amax());
        let v = v_plant;
        let p_b: f64 = (0..6).map(|k| a.wrench[k] * v[k]).sum();
        let p_j: f64 = cmd
            .joint_torque
            .iter()
            .zip(&v[6..])
            .map(|(t, w)| (t * w).abs())
            .sum();
        f.energy += (p_b.abs() + p_j) * h;
    }
    f.peak_joint_torque = cmd
        .joint_torque
        .iter()
        .fold(f.peak_joint_torque, |m, x| m.max(x.abs()));
}

/// The record of a closed-loop run, one row per tick at its start.
#[derive(Debug, Clone)]
pub struct SpatialClosedLoopRun {
    table: RunTable,
    /// Figures of merit.
    pub summary: DynamicSummary,
}

impl SpatialClosedLoopRun {
    fn new(model: &SpatialModel, n_thrusters: usize, rows: usize) -> Self {
        let mut columns: Vec<String> = ["time", "x", "y", "z", "qw", "qx", "qy", "qz"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for j in model.joints() {
            columns.push(format!("q_{}", j.name));
        }
        for c in ["xd", "yd", "zd", "xe", "ye", "ze", "tool_error"] {
            columns.push(c.to_string());
        }
        for k in 1..=n_thrusters {
            columns.push(format!("thrust_{k}"));
        }
        for j in model.joints() {
            columns.push(format!("tau_{}", j.name));
        }
        for c in [
            "wrench_error",
            "saturated_thrusters",
            "clipped_joints",
            "tracking_error",
        ] {
            columns.push(c.to_string());
        }
        SpatialClosedLoopRun {
            table: RunTable::new(columns, rows),
            summary: DynamicSummary::default(),
        }
    }

    fn push(
        &mut self,
        time: f64,
        pose: &VehiclePose,
        q: &[f64],
        tool: &[f64; 3],
        target: &[f64; 3],
        cmd: &SpatialCommand,
    ) {
        let t = &mut self.table;
        t.extend(&[time]);
        t.extend(&pose.eta());
        t.extend(q);
        t.extend(target);
        t.extend(tool);
        let err = (0..3)
            .map(|k| (target[k] - tool[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        t.extend(&[err]);
        t.extend(cmd.thrust());
        t.extend(&cmd.joint_torque);
        let werr = cmd.allocation.as_ref().map_or(0.0, |a| a.error.amax());
        let track = cmd.largest_error();
        t.extend(&[
            werr,
            cmd.saturated_thrusters() as f64,
            cmd.clipped_joints() as f64,
            track,
        ]);
    }
}

impl std::ops::Deref for SpatialClosedLoopRun {
    type Target = RunTable;

    /// The recorded rows.
    fn deref(&self) -> &RunTable {
        &self.table
    }
}
