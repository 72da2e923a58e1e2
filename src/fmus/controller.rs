//! `urvm_controller.fmu`: the vehicle's controller of Fig. 3 (the redundancy
//! resolution "RR" and the computed-torque law "MC", Eq. 22) as a component
//! in front of any plant: a thin adapter over
//! [`crate::planar::control_loop::ControlLoop`], which does all the arithmetic.
//!
//! # Sample time
//! One control tick per `fmi2DoStep(t_k, h)`, at the sample time `h`: the
//! tick reads the inputs as they were set before the step (the measured
//! state at `t_k` and the pilot's command), and its outputs (the actuator
//! command `tau`, the joint reference, the diagnostics) are those of that
//! tick from the end of the step on, held until the next step. A master that
//! steps this FMU beside a plant therefore applies the command computed from
//! the state at `t_k` over `[t_k+1, t_k+2]`: one sample of actuation delay.
//! Before the first step every output is zero. No output depends directly on
//! an input (they change in `fmi2DoStep` only).
//!
//! # Variables
//! - inputs: the measured state `vehicle.x`, `vehicle.y`, `vehicle.yaw`,
//!   `arm.q[1..n]` and rates `vehicle.dx` ... `arm.dq[1..n]` (the names of
//!   the plant FMU's outputs), the pilot's end-effector command `cmd.x`,
//!   `cmd.y`, `cmd.vx`, `cmd.vy` (used when `external_reference`; else the
//!   built-in trajectory `trajectory.*`, the paper's by default, is sampled
//!   at `t_k`);
//! - outputs: `tau_x`, `tau_y`, `tau_yaw`, `tau[1..n]` (the names of the
//!   plant FMU's inputs), the joint reference `q_d`, `q'_d`, `q''_d`
//!   (`vehicle.x_ref` ... , `vehicle.dx_ref` ..., `vehicle.ddx_ref` ...), the
//!   end-effector command `ee.x_ref`, `ee.y_ref`, the resolver's `rho`, `k`,
//!   `gamma`, `rho_dot`, `sigma_min`, and the saturation flags
//!   `saturated.surge`, `saturated.sway`, `saturated.yaw`,
//!   `saturated.joint[1..n]`;
//! - parameters: `scheme` (a String: one of the schemes' names), the
//!   resolver's weights and gains (`resolver.*`, the gains and thresholds
//!   tunable), the reference integrator `control.integrator`, the gains
//!   `control.Kc`, `control.Kv`, `control.saturate`, the actuator limits
//!   `limits.*`, the geometry and the controller's model of the vehicle
//!   `model.*` ([`super::dynamic_parameters`]), the trajectory.

use super::resolver_block::{retune_resolver, ResolverBlock, ResolverTexts};
use crate::control_loop::Integrator;
use crate::error::Result;
use crate::fmi::model::{put_f64, put_f64s, Model, ModelDefinition, ModelInfo, StateReader};
use crate::fmi::structure::Structure;
use crate::fmi::variables::{Values, Variable, VariableTable};
use crate::planar::control::{ComputedTorque, ComputedTorqueConfig, Gains, DEFAULT_KC, DEFAULT_KV};
use crate::planar::control_loop::{ControlLoop, ControlLoopConfig};
use crate::planar::dynamics::DynamicsParams;
use crate::planar::model::{PlanarModel, VEHICLE_DOF};
use crate::planar::{TaskSample, Trajectory};
use crate::resolver::{Resolver, ResolverParams, Scheme};

use super::dynamic_parameters::{DynamicsBlock, COMPONENT_UNITS};
use super::plant::{push_geometry, read_geometry, tau_meaning, tau_names};
use super::whole_loop::{Q_BOUND, V_BOUND};
use super::{
    coordinate_names, coordinate_units, coordinate_what, scheme_of, scheme_variable, ArmStructure,
};

/// `modelIdentifier` of the controller FMU.
pub const MODEL_IDENTIFIER: &str = "urvm_controller";

/// Largest number of trajectory waypoints.
pub const MAX_WAYPOINTS: usize = 8;

/// The choices of `control.integrator` (the reference `q_d` over a tick).
pub const INTEGRATOR_CHOICES: &[&std::ffi::CStr] = &[c"euler", c"rk4"];

/// Value references of the controller's variables.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerLayout {
    /// `scheme` (String).
    pub scheme: u32,
    /// `external_reference` (Boolean).
    pub external_reference: u32,
    /// `control.integrator` (String).
    pub integrator: u32,
    /// `geometry.r`, `geometry.l[1..n]`.
    pub geometry: u32,
    /// `resolver.*`: W^-1, K_p, K_s, lambda, rho_bar.
    pub resolver: ResolverBlock,
    /// `trajectory.n_waypoints` (Integer).
    pub n_waypoints: u32,
    /// `trajectory.waypoint[1].x`; waypoint `i` at `+ 2 (i - 1)` (x, then y).
    pub waypoint: u32,
    /// `trajectory.duration[1..MAX_WAYPOINTS - 1]`.
    pub duration: u32,
    /// `control.Kc`.
    pub kc: u32,
    /// `control.Kv`.
    pub kv: u32,
    /// `control.saturate` (Boolean).
    pub saturate: u32,
    /// The controller's model `model.*` and the limits `limits.*`.
    pub model: DynamicsBlock,
    /// Measured `vehicle.x` ... `arm.q[n]`.
    pub q: u32,
    /// Measured `vehicle.dx` ... `arm.dq[n]`.
    pub qd: u32,
    /// `cmd.x`, `cmd.y`, `cmd.vx`, `cmd.vy`.
    pub cmd: u32,
    /// `tau_x` ... `tau[n]`.
    pub tau: u32,
    /// `vehicle.x_ref` ... `arm.q_ref[n]`.
    pub q_ref: u32,
    /// `vehicle.dx_ref` ... `arm.dq_ref[n]`.
    pub qd_ref: u32,
    /// `vehicle.ddx_ref` ... `arm.ddq_ref[n]`.
    pub qdd_ref: u32,
    /// `ee.x_ref`, `ee.y_ref`.
    pub ee_ref: u32,
    /// `rho`, `k`, `gamma`, `rho_dot`, `sigma_min`.
    pub diagnostics: u32,
    /// `saturated.surge`, `.sway`, `.yaw`, `.joint[1..n]` (Boolean).
    pub saturated: u32,
}

/// The controller FMU's model for one arm.
#[derive(Debug)]
pub struct ControllerDefinition {
    info: ModelInfo,
    structure: Structure,
    arm: ArmStructure,
    table: VariableTable,
    layout: ControllerLayout,
    defaults: DynamicsParams,
}

/// Everything the parameters determine.
struct Config {
    resolver: Resolver<PlanarModel>,
    law: ComputedTorque,
    loop_config: ControlLoopConfig,
    trajectory: Trajectory,
    external: bool,
}

/// Names `vehicle.ddx_ref` ... `arm.ddq_ref[n]` of `q''_d`.
fn acceleration_names(n_links: usize) -> Vec<String> {
    let mut v: Vec<String> = ["x", "y", "yaw"]
        .iter()
        .map(|c| format!("vehicle.dd{c}_ref"))
        .collect();
    v.extend((1..=n_links).map(|i| format!("arm.ddq_ref[{i}]")));
    v
}

impl ControllerDefinition {
    /// The controller for the arm of `structure` (keys `links`, `r`).
    pub fn new(structure: &Structure) -> std::result::Result<Self, String> {
        let arm = ArmStructure::from_structure(structure, &[])?;
        let model = arm.model.clone();
        let (nl, n) = (arm.n_links(), arm.n_dof());
        let defaults = DynamicsParams::for_model(&model);
        let paper = ResolverParams::paper(&model, Scheme::DEFAULT);
        let mut t = VariableTable::new();
        let scheme = t.push(scheme_variable());
        let external_reference = t.push(
            Variable::boolean(
                "external_reference",
                "true: the pilot's command inputs cmd.* drive the end-effector; false: the trajectory.* (the paper's by default), sampled at each tick",
            )
            .param(0.0),
        );
        let integrator = t.push(
            Variable::choice(
                "control.integrator",
                INTEGRATOR_CHOICES,
                "Integrator of the joint reference q_d over a tick: euler (q_d += h q'_d, the deployable controller of urvm_control_loop_step) or rk4 (the resolver's rate at the four stages, the command sampled at the stage times)",
            )
            .param(0.0),
        );
        let geometry = push_geometry(&mut t, &model, "The controller's model");
        let names = coordinate_names(nl, false, "");
        let rates = coordinate_names(nl, true, "");
        let (qu, vu) = coordinate_units(n);
        let resolver = ResolverBlock::push(
            &mut t,
            &paper,
            &ResolverTexts {
                winv: &|i| format!("Diagonal entry {} of the inverse weighting matrix W^-1 (Eq. 20); larger values allow more motion of {}", i + 1, names[i]),
                kp: &|i| format!("Primary-task (end-effector {}) error gain K_p (Eq. 16)", ["x", "y"][i]),
                ks: &|i| format!("Secondary-task (station keeping, {}) error gain K_s (Eq. 16)", ["x_v", "y_v", "psi"][i]),
                rho_unit: "m2",
                rho_bar: "Activation threshold rho_bar of the shaping function k (Fig. 1): k = 0 above it, 1 below rho_bar/2",
                rho_bar_min: 1e-6,
            },
        );
        let q0 = model.paper_initial_state();
        let fk = model.forward_kinematics(&q0);
        let traj = Trajectory::paper([fk[0], fk[1]], 10.0).map_err(|e| e.to_string())?;
        let wp = traj.waypoints().to_vec();
        let n_waypoints = t.push(
            Variable::integer(
                "trajectory.n_waypoints",
                format!("Number of waypoints used (1 to {MAX_WAYPOINTS}); segment j joins waypoint j to j+1 by a cubic with zero end velocities"),
            )
            .param(wp.len() as f64)
            .range(1.0, MAX_WAYPOINTS as f64),
        );
        let waypoint = t.len() as u32;
        let goal = *wp.last().expect("two waypoints");
        for i in 0..MAX_WAYPOINTS {
            let p = wp.get(i).copied().unwrap_or(goal);
            for (a, axis) in ["x", "y"].iter().enumerate() {
                let what = if i == 0 {
                    " (the end-effector at the paper's initial state of the FMU's arm)"
                } else {
                    ""
                };
                t.push(
                    Variable::real(
                        format!("trajectory.waypoint[{}].{axis}", i + 1),
                        "m",
                        format!("End-effector waypoint {} {axis} (world frame){what}", i + 1),
                    )
                    .param(p[a])
                    .range(-Q_BOUND[0], Q_BOUND[0]),
                );
            }
        }
        let duration = t.len() as u32;
        for j in 0..MAX_WAYPOINTS - 1 {
            let d = traj.durations().get(j).copied().unwrap_or(1.0);
            t.push(
                Variable::real(
                    format!("trajectory.duration[{}]", j + 1),
                    "s",
                    format!(
                        "Duration of trajectory segment {} (waypoint {} to {})",
                        j + 1,
                        j + 1,
                        j + 2
                    ),
                )
                .param(d)
                .min(1e-6),
            );
        }
        let kc = t.push(
            Variable::real(
                "control.Kc",
                "1/s2",
                "Computed-torque position gain K_c (Eq. 22), every coordinate",
            )
            .param(DEFAULT_KC)
            .min(1e-12),
        );
        let kv = t.push(
            Variable::real(
                "control.Kv",
                "1/s",
                "Computed-torque velocity gain K_v (Eq. 22), every coordinate",
            )
            .param(DEFAULT_KV)
            .min(1e-12),
        );
        let saturate = t.push(
            Variable::boolean(
                "control.saturate",
                "Clip the actuator command to the limits.* (thrust in the body frame, joint torques)",
            )
            .param(1.0),
        );
        let model_block = DynamicsBlock::push(
            &mut t,
            "model",
            "The controller's model of the vehicle (M_hat, xi_hat of Eq. 22)",
            &defaults,
            true,
        );
        let q = t.len() as u32;
        for i in 0..n {
            t.push(
                Variable::real(
                    names[i].clone(),
                    qu[i],
                    format!(
                        "Measured {} (the plant's output of that name), read at each tick",
                        coordinate_what(i)
                    ),
                )
                .input(q0[i])
                .range(-Q_BOUND[usize::from(i >= 2)], Q_BOUND[usize::from(i >= 2)]),
            );
        }
        let qd = t.len() as u32;
        for i in 0..n {
            t.push(
                Variable::real(
                    rates[i].clone(),
                    vu[i],
                    format!(
                        "Measured rate of the {} (world frame for the vehicle), read at each tick",
                        coordinate_what(i)
                    ),
                )
                .input(0.0)
                .range(-V_BOUND, V_BOUND),
            );
        }
        let cmd = t.len() as u32;
        for (name, unit, start, bound, what) in [
            ("cmd.x", "m", wp[0][0], Q_BOUND[0], "Pilot's end-effector position command x (world frame); used when external_reference = true"),
            ("cmd.y", "m", wp[0][1], Q_BOUND[0], "Pilot's end-effector position command y (world frame); used when external_reference = true"),
            ("cmd.vx", "m/s", 0.0, V_BOUND, "Pilot's end-effector velocity command x (world frame); used when external_reference = true"),
            ("cmd.vy", "m/s", 0.0, V_BOUND, "Pilot's end-effector velocity command y (world frame); used when external_reference = true"),
        ] {
            t.push(
                Variable::real(name, unit, what)
                    .input(start)
                    .range(-bound, bound),
            );
        }
        let tau = t.len() as u32;
        for (i, name) in tau_names(nl).into_iter().enumerate() {
            let (unit, what) = tau_meaning(i);
            t.push(
                Variable::real(
                    name,
                    unit,
                    format!("{what}: the command of the last tick (Eq. 22 at the measured state), clipped to the limits when control.saturate; held until the next step"),
                )
                .output(&[]),
            );
        }
        let push_ref =
            |t: &mut VariableTable, names: Vec<String>, units: &[&'static str], what: &str| {
                let first = t.len() as u32;
                for (i, name) in names.into_iter().enumerate() {
                    t.push(
                        Variable::real(
                            name,
                            units[i],
                            format!("{what} of the {} at the last tick", coordinate_what(i)),
                        )
                        .output(&[]),
                    );
                }
                first
            };
        let q_ref = push_ref(
            &mut t,
            coordinate_names(nl, false, "_ref"),
            &qu,
            "Joint-space reference q_d (integrated from the redundancy resolution, Fig. 3)",
        );
        let qd_ref = push_ref(
            &mut t,
            coordinate_names(nl, true, "_ref"),
            &vu,
            "Rate reference q'_d (the resolver's rate at q_d)",
        );
        let au: Vec<&'static str> = (0..n)
            .map(|i| if i < 2 { "m/s2" } else { "rad/s2" })
            .collect();
        let qdd_ref = push_ref(
            &mut t,
            acceleration_names(nl),
            &au,
            "Acceleration reference q''_d (backward difference of q'_d over the tick)",
        );
        let ee_ref = t.len() as u32;
        for axis in ["x", "y"] {
            t.push(
                Variable::real(
                    format!("ee.{axis}_ref"),
                    "m",
                    format!("End-effector {axis} command of the last tick (trajectory or pilot)"),
                )
                .output(&[]),
            );
        }
        let diagnostics = t.len() as u32;
        for (name, unit, what) in [
            (
                "rho",
                "m2",
                "Mobility index rho (Eq. 17) at q_d of the last tick",
            ),
            (
                "k",
                "1",
                "Shaping function k(rho) (Fig. 1) of the last tick",
            ),
            (
                "gamma",
                "1",
                "Switch gamma of the last tick (Sec. 3.3; continuous for dexterous-strict)",
            ),
            (
                "rho_dot",
                "m2/s",
                "d rho/dt that decided gamma at the last tick",
            ),
            (
                "sigma_min",
                "1",
                "Smallest singular value of the collective Jacobian at the last tick",
            ),
        ] {
            t.push(Variable::real(name, unit, what).output(&[]));
        }
        let saturated = t.len() as u32;
        let mut sat_names: Vec<String> = ["surge", "sway", "yaw"]
            .iter()
            .map(|c| format!("saturated.{c}"))
            .collect();
        sat_names.extend((1..=nl).map(|i| format!("saturated.joint[{i}]")));
        for (i, name) in sat_names.into_iter().enumerate() {
            let what = match i {
                0 => "the surge thrust (body x)".to_string(),
                1 => "the sway thrust (body y)".to_string(),
                2 => "the yaw moment".to_string(),
                j => format!("the torque of joint {}", j - 2),
            };
            t.push(
                Variable::boolean(
                    name,
                    format!("Whether the last tick clipped {what} to its limit"),
                )
                .output(&[]),
            );
        }
        t.check(COMPONENT_UNITS)?;
        let info = ModelInfo {
            model_name: MODEL_IDENTIFIER.into(),
            model_identifier: MODEL_IDENTIFIER.into(),
            description: format!(
                "URVM controller ({nl}-link arm): dexterous task-priority redundancy resolution (CSME 2007, Eq. 19) and computed-torque control (Eq. 22). Sample time: one control tick per fmi2DoStep(t, h), at the sample time h, on the inputs as set before the step (the measured state vehicle.*, arm.*, the pilot command cmd.* or the built-in trajectory); the outputs (tau_*, the urvm_plant FMU's inputs, the reference, the diagnostics) are that tick's after the step and held until the next (zero before the first)"
            ),
            default_experiment: (0.0, 0.1, 1e-3),
            units: COMPONENT_UNITS,
            events_description: "Model events: the shaping function k switching on and off, actuator saturation starting and ending",
        };
        Ok(ControllerDefinition {
            info,
            structure: structure.clone(),
            arm,
            table: t,
            layout: ControllerLayout {
                scheme,
                external_reference,
                integrator,
                geometry,
                resolver,
                n_waypoints,
                waypoint,
                duration,
                kc,
                kv,
                saturate,
                model: model_block,
                q,
                qd,
                cmd,
                tau,
                q_ref,
                qd_ref,
                qdd_ref,
                ee_ref,
                diagnostics,
                saturated,
            },
            defaults,
        })
    }

    /// The value references.
    pub fn layout(&self) -> &ControllerLayout {
        &self.layout
    }

    fn config(&self, v: &Values) -> Result<Config> {
        let l = &self.layout;
        let nl = self.arm.n_links();
        let model: PlanarModel = read_geometry(v, l.geometry, nl)?;
        let mut params = ResolverParams::paper(&model, scheme_of(v.get(l.scheme)));
        read_resolver_params(l, v, &mut params);
        params.validate(model.n_dof())?;
        let mut dynamics = self.defaults.clone();
        l.model.read(v, &mut dynamics);
        let law = ComputedTorque::new(
            &model,
            &dynamics,
            ComputedTorqueConfig {
                gains: Gains::Uniform {
                    kc: v.get(l.kc),
                    kv: v.get(l.kv),
                },
                saturate: v.flag(l.saturate),
                ..ComputedTorqueConfig::default()
            },
        )?;
        let n = (v.get(l.n_waypoints) as usize).clamp(1, MAX_WAYPOINTS);
        let waypoints: Vec<[f64; 2]> = (0..n).map(|i| v.block(l.waypoint + 2 * i as u32)).collect();
        let durations: Vec<f64> = (0..n - 1).map(|j| v.get(l.duration + j as u32)).collect();
        let trajectory = Trajectory::new(&waypoints, &durations)?;
        let loop_config = ControlLoopConfig {
            integrator: if v.get(l.integrator) == 0.0 {
                Integrator::Euler
            } else {
                Integrator::Rk4
            },
            ..ControlLoopConfig::default()
        };
        Ok(Config {
            resolver: Resolver::new(model, params)?,
            law,
            loop_config,
            trajectory,
            external: v.flag(l.external_reference),
        })
    }
}

/// The resolver's parameters of the values, into `p` (no allocation).
fn read_resolver_params(l: &ControllerLayout, v: &Values, p: &mut ResolverParams<[f64; 3]>) {
    l.resolver.read(v, p);
}

impl ModelDefinition for ControllerDefinition {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn variables(&self) -> &VariableTable {
        &self.table
    }

    fn structure(&self) -> &Structure {
        &self.structure
    }

    fn validate(&self, values: &Values) -> std::result::Result<(), String> {
        self.config(values).map(|_| ()).map_err(|e| e.to_string())
    }

    fn initialize(&self, values: &Values) -> Result<Box<dyn Model>> {
        let c = self.config(values)?;
        let params = c.resolver.params().clone();
        let control = ControlLoop::new(c.resolver, c.law, c.loop_config)?;
        let n = control.n_dof();
        Ok(Box::new(ControllerModel {
            layout: self.layout.clone(),
            memory: vec![0.0; control.memory_len()],
            control,
            trajectory: c.trajectory,
            external: c.external,
            params: params.clone(),
            retuned: params,
            time: 0.0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
        }))
    }

    fn documentation(&self) -> String {
        "<p>The URVM controller: at each <code>fmi2DoStep</code> one tick of the control loop of Fig. 3 on the measured state (the inputs as set before the step): the redundancy resolution (Eq. 19 and its baselines) gives the joint reference, the computed-torque law (Eq. 22) with the controller's model of the vehicle gives the actuator command <code>tau_*</code>, output after the step and held until the next. A master stepping it beside a plant applies the command one communication step later (one sample of actuation delay). Its inputs and outputs carry the names of the <code>urvm_plant</code> FMU's outputs and inputs.</p>".into()
    }
}

/// The running controller of one instance.
#[derive(Debug, Clone)]
pub struct ControllerModel {
    layout: ControllerLayout,
    control: ControlLoop,
    trajectory: Trajectory,
    external: bool,
    params: ResolverParams<[f64; 3]>,
    retuned: ResolverParams<[f64; 3]>,
    time: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    memory: Vec<f64>,
}

impl ControllerModel {
    /// The control loop.
    pub fn control_loop(&self) -> &ControlLoop {
        &self.control
    }

    fn command(&self, v: &Values) -> TaskSample {
        if self.external {
            let c: [f64; 4] = v.block(self.layout.cmd);
            TaskSample {
                position: [c[0], c[1]],
                velocity: [c[2], c[3]],
                acceleration: [0.0; 2],
            }
        } else {
            self.trajectory.sample(self.time)
        }
    }
}

impl Model for ControllerModel {
    fn time(&self) -> f64 {
        self.time
    }

    fn check_step(&self, target: f64) -> std::result::Result<(), String> {
        super::check_advance(self.time, target, super::COMM_STEP_MAX)
    }

    fn do_step(&mut self, values: &Values, target: f64) -> Result<()> {
        let n = self.q.len();
        self.q.copy_from_slice(values.slice(self.layout.q, n));
        self.qd.copy_from_slice(values.slice(self.layout.qd, n));
        let cmd = self.command(values);
        let h = target - self.time;
        self.control.tick(&self.q, &self.qd, &cmd, h, false)?;
        self.time = target;
        Ok(())
    }

    fn set_inputs(&mut self, _values: &Values) {
        // The inputs are read at each tick.
    }

    fn retune(&mut self, values: &Values) -> Result<()> {
        let (layout, control) = (&self.layout, &mut self.control);
        retune_resolver(
            &mut self.params,
            &mut self.retuned,
            |p| read_resolver_params(layout, values, p),
            |p| control.resolver_mut().set_params(p),
        )
    }

    fn write_outputs(&mut self, v: &mut Values) -> Result<()> {
        let l = &self.layout;
        let c = &self.control;
        for (i, &x) in c.tau().iter().enumerate() {
            v.set(l.tau + i as u32, x);
        }
        for (first, xs) in [
            (l.q_ref, c.q_d()),
            (l.qd_ref, c.qd_d()),
            (l.qdd_ref, c.qdd_d()),
        ] {
            for (i, &x) in xs.iter().enumerate() {
                v.set(first + i as u32, x);
            }
        }
        let primed = c.has_reference();
        let p = c.command().position;
        v.set(l.ee_ref, if primed { p[0] } else { 0.0 });
        v.set(l.ee_ref + 1, if primed { p[1] } else { 0.0 });
        let d = c.diagnostics();
        for (i, x) in [d.rho, d.k, d.gamma, d.rho_dot, d.sigma_min]
            .into_iter()
            .enumerate()
        {
            v.set(l.diagnostics + i as u32, if primed { x } else { 0.0 });
        }
        let sat = c.saturation();
        for i in 0..c.n_dof() {
            v.set(
                l.saturated + i as u32,
                f64::from(u8::from(sat.is_saturated(i))),
            );
        }
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        put_f64(out, self.time);
        let mut m = vec![0.0; self.control.memory_len()];
        // The buffer has the loop's length: this cannot fail.
        let _ = self.control.save_memory(&mut m);
        put_f64s(out, &m);
    }

    fn restore_state(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let mut r = StateReader::new(bytes);
        let time = r.finite("the controller's time")?;
        r.finite_into("the control loop's memory", &mut self.memory)?;
        r.finish()?;
        self.control
            .restore_memory(&self.memory)
            .map_err(|e| e.to_string())?;
        self.time = time;
        Ok(())
    }

    fn initialized_message(&self) -> String {
        format!(
            "initialized: URVM controller, {} links, scheme {}, {}",
            self.control.n_dof() - VEHICLE_DOF,
            self.params.scheme.name(),
            if self.external {
                "pilot command from cmd.*"
            } else {
                "built-in trajectory"
            }
        )
    }

    fn events(&self, before: &Values, after: &Values, t: f64, log: &mut dyn FnMut(&str)) {
        let l = &self.layout;
        let (k0, k1) = (before.get(l.diagnostics + 1), after.get(l.diagnostics + 1));
        if k0 == 0.0 && k1 > 0.0 {
            log(&format!(
                "t = {t}: k switched on (rho = {:.6} < rho_bar)",
                after.get(l.diagnostics)
            ));
        } else if k0 > 0.0 && k1 == 0.0 {
            log(&format!(
                "t = {t}: k switched off (rho = {:.6})",
                after.get(l.diagnostics)
            ));
        }
        let n = self.control.n_dof() as u32;
        let changed = (0..n).any(|i| before.get(l.saturated + i) != after.get(l.saturated + i));
        if changed {
            let on = (0..n).filter(|&i| after.flag(l.saturated + i)).count();
            log(&format!("t = {t}: {on} actuator channel(s) saturated"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn definition(links: &str) -> ControllerDefinition {
        let s = Structure::parse(&format!("model = urvm_controller\nlinks = {links}")).unwrap();
        ControllerDefinition::new(&s).unwrap()
    }

    #[test]
    fn a_tick_per_step_is_the_control_loops_tick_on_the_inputs() {
        let def = definition("1, 1, 1");
        let l = def.layout().clone();
        let mut v = def.variables().start_values();
        let mut m = def.initialize(&v).unwrap();
        // The same loop, built by hand from the case study's settings.
        let model = PlanarModel::default();
        let dynamics = DynamicsParams::for_model(&model);
        let law = ComputedTorque::new(&model, &dynamics, ComputedTorqueConfig::default()).unwrap();
        let resolver = Resolver::new(
            model.clone(),
            ResolverParams::paper(&model, Scheme::DexterousStrict),
        )
        .unwrap();
        let mut reference = ControlLoop::new(resolver, law, ControlLoopConfig::default()).unwrap();
        let fk = model.forward_kinematics(&model.paper_initial_state());
        let traj = Trajectory::paper([fk[0], fk[1]], 10.0).unwrap();
        let mut out = v.clone();
        m.write_outputs(&mut out).unwrap();
        assert!(out.slice(l.tau, 6).iter().all(|&x| x == 0.0));
        let h = 2e-3;
        for k in 0..200 {
            // A measured state that wanders off the reference.
            let q: Vec<f64> = (0..6)
                .map(|i| v.get(l.q + i) + 1e-4 * ((k * 7 + i as usize) as f64).sin())
                .collect();
            let qd: Vec<f64> = (0..6)
                .map(|i| 0.01 * (k as f64 * 0.1 + i as f64).cos())
                .collect();
            for i in 0..6 {
                v.set(l.q + i as u32, q[i]);
                v.set(l.qd + i as u32, qd[i]);
            }
            // The model's sample time is the difference of its communication
            // points.
            let (t, t1) = (k as f64 * h, (k + 1) as f64 * h);
            m.do_step(&v, t1).unwrap();
            reference
                .tick(&q, &qd, &traj.sample(t), t1 - t, false)
                .unwrap();
            m.write_outputs(&mut out).unwrap();
            for i in 0..6 {
                assert_eq!(out.get(l.tau + i as u32), reference.tau()[i]);
                assert_eq!(out.get(l.q_ref + i as u32), reference.q_d()[i]);
                assert_eq!(out.get(l.qd_ref + i as u32), reference.qd_d()[i]);
                assert_eq!(out.get(l.qdd_ref + i as u32), reference.qdd_d()[i]);
                let sat = reference.saturation().is_saturated(i);
                assert_eq!(out.flag(l.saturated + i as u32), sat);
            }
            assert_eq!(out.get(l.diagnostics), reference.diagnostics().rho);
            assert_eq!(out.get(l.ee_ref), traj.sample(t).position[0]);
        }
    }

    #[test]
    fn the_pilot_command_drives_the_reference_when_external() {
        let def = definition("1, 1");
        let l = def.layout().clone();
        let mut v = def.variables().start_values();
        v.set(l.external_reference, 1.0);
        let start: [f64; 2] = v.block(l.cmd);
        v.set(l.cmd, start[0] + 0.01);
        v.set(l.cmd + 2, 0.5);
        let mut m = def.initialize(&v).unwrap();
        m.do_step(&v, 1e-3).unwrap();
        let mut out = v.clone();
        m.write_outputs(&mut out).unwrap();
        assert_eq!(out.get(l.ee_ref), start[0] + 0.01);
        // The primary task pulls the end-effector along +x.
        assert!(out.get(l.qd_ref + 3).abs() > 0.0);
    }

    #[test]
    fn a_saved_state_continues_identically_and_a_retune_takes_effect() {
        let def = definition("1, 1, 1");
        let l = def.layout().clone();
        let v = def.variables().start_values();
        let mut a = def.initialize(&v).unwrap();
        for k in 1..=300 {
            a.do_step(&v, k as f64 * 1e-3).unwrap();
        }
        let mut blob = Vec::new();
        a.save_state(&mut blob);
        let mut b = def.initialize(&v).unwrap();
        b.restore_state(&blob).unwrap();
        let (mut oa, mut ob) = (v.clone(), v.clone());
        for k in 301..=400 {
            a.do_step(&v, k as f64 * 1e-3).unwrap();
            b.do_step(&v, k as f64 * 1e-3).unwrap();
        }
        a.write_outputs(&mut oa).unwrap();
        b.write_outputs(&mut ob).unwrap();
        assert_eq!(oa, ob);
        assert!(b.restore_state(&blob[..blob.len() - 8]).is_err());
        let mut w = v.clone();
        w.set(l.resolver.kp, 20.0);
        b.retune(&w).unwrap();
        a.do_step(&v, 0.401).unwrap();
        b.do_step(&w, 0.401).unwrap();
        a.write_outputs(&mut oa).unwrap();
        b.write_outputs(&mut ob).unwrap();
        assert_ne!(oa.get(l.qd_ref + 3), ob.get(l.qd_ref + 3));
    }
}
