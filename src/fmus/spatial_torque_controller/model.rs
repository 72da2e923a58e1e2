//! The running torque-level spatial controller of one instance: it hands the
//! measured state and the pilot command to the
//! [`SpatialController`] once per step and keeps the tick's outputs (module
//! docs of [`super`]).

use crate::control_loop::Integrator;
use crate::error::Result;
use crate::fmi::model::{put_f64, put_f64s, Model, StateReader};
use crate::fmi::variables::Values;
use crate::fmus::resolver_block::retune_resolver;
use crate::resolver::{Resolver, ResolverParams};
use crate::spatial::control::{ComputedTorqueConfig, Gains, ModelScale};
use crate::spatial::controller::{SpatialController, SpatialControllerConfig};
use crate::spatial::hydrodynamics::HydroParams;
use crate::spatial::params::spatial_defaults;
use crate::spatial::velocity_control::{ControlLevel, VelocityControlConfig};
use crate::spatial::{SpatialModel, SpatialTaskSample, VehiclePose, POSE_COORDS};

use super::super::scheme_of;
use super::super::spatial_variables::pilot_command;
use super::{SpatialTorqueControllerLayout, ALLOCATION_METHODS, N_DIAGNOSTICS};

/// The controller of the values `v` (parameters) for `model` in the fluid
/// and thrusters of `hydro`; its reference integrated by RK4, the spatial
/// case study's integrator.
pub(super) fn controller(
    model: &SpatialModel,
    hydro: &HydroParams,
    l: &SpatialTorqueControllerLayout,
    v: &Values,
) -> Result<SpatialController> {
    let mut p = spatial_defaults(model, scheme_of(v.get(l.scheme)));
    l.resolver.read(v, &mut p);
    let resolver = Resolver::new(model.clone(), p)?;
    let nv = 6 + l.n_joints;
    let [mass, added_mass, drag] = v.block::<3>(l.model_scale);
    let config = ComputedTorqueConfig {
        gains: Gains::PerRow {
            kp: v.slice(l.gains, nv).to_vec(),
            kv: v.slice(l.gains + nv as u32, nv).to_vec(),
        },
        model_scale: ModelScale {
            mass,
            added_mass,
            drag,
        },
        allocation: ALLOCATION_METHODS
            .get(v.get(l.allocation) as usize)
            .copied()
            .unwrap_or(ALLOCATION_METHODS[0]),
        clip_joints: v.flag(l.clip_joints),
        ..ComputedTorqueConfig::default()
    };
    SpatialController::new(
        resolver,
        Integrator::Rk4,
        hydro,
        SpatialControllerConfig {
            controller: config,
            level: ControlLevel::Torque,
            velocity: VelocityControlConfig::default(),
        },
    )
}

/// The running controller of one instance.
#[derive(Debug, Clone)]
pub struct SpatialTorqueControllerModel {
    layout: SpatialTorqueControllerLayout,
    controller: SpatialController,
    params: ResolverParams<VehiclePose>,
    retuned: ResolverParams<VehiclePose>,
    time: f64,
    /// The last tick's outputs: thrusts, joint efforts, diagnostics.
    outputs: Vec<f64>,
    memory: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
}

impl SpatialTorqueControllerModel {
    pub(super) fn new(
        layout: SpatialTorqueControllerLayout,
        controller: SpatialController,
    ) -> Self {
        let params = controller.reference().resolver().params().clone();
        let nv = 6 + layout.n_joints;
        SpatialTorqueControllerModel {
            outputs: vec![0.0; layout.n_thrusters + layout.n_joints + N_DIAGNOSTICS],
            memory: vec![0.0; controller.memory_len()],
            q: vec![0.0; layout.n_joints],
            v: vec![0.0; nv],
            retuned: params.clone(),
            params,
            layout,
            controller,
            time: 0.0,
        }
    }

    /// The controller.
    pub fn controller(&self) -> &SpatialController {
        &self.controller
    }

    fn command(&self, v: &Values) -> SpatialTaskSample {
        pilot_command(v, self.layout.cmd, self.controller.model().task_rows())
    }
}

impl Model for SpatialTorqueControllerModel {
    fn time(&self) -> f64 {
        self.time
    }

    fn check_step(&self, target: f64) -> std::result::Result<(), String> {
        super::super::check_advance(self.time, target, super::super::COMM_STEP_MAX)
    }

    fn do_step(&mut self, values: &Values, target: f64) -> Result<()> {
        let l = &self.layout;
        let eta: [f64; POSE_COORDS] = values.block(l.x);
        let mut att = [eta[3], eta[4], eta[5], eta[6]];
        VehiclePose::normalize_quaternion(&mut att, "vehicle.qw")?;
        let pose =
            VehiclePose::from_eta(&[eta[0], eta[1], eta[2], att[0], att[1], att[2], att[3]])?;
        self.q
            .copy_from_slice(values.slice(l.x + POSE_COORDS as u32, l.n_joints));
        let nv = self.v.len();
        self.v.copy_from_slice(values.slice(l.v, nv));
        let cmd = self.command(values);
        let h = target - self.time;
        let c = self
            .controller
            .tick(self.time, h, &pose, &self.q, &self.v, |_| cmd)?;
        let (n, nj) = (l.n_thrusters, l.n_joints);
        self.outputs[..n].copy_from_slice(c.thrust());
        self.outputs[n..n + nj].copy_from_slice(&c.joint_torque);
        let werr = c.allocation.as_ref().map_or(0.0, |a| a.error.amax());
        let track = c.largest_error();
        let (sat, clip) = (c.saturated_thrusters() as f64, c.clipped_joints() as f64);
        let d = self.controller.last_step().diagnostics;
        let tool = self.controller.tool_error(&cmd.position);
        self.outputs[n + nj..].copy_from_slice(&[
            sat,
            clip,
            werr,
            track,
            tool,
            d.rho,
            d.task_scale,
        ]);
        self.time = target;
        Ok(())
    }

    fn set_inputs(&mut self, _values: &Values) {
        // The inputs are read at each tick.
    }

    fn retune(&mut self, values: &Values) -> Result<()> {
        let (layout, controller) = (&self.layout, &mut self.controller);
        retune_resolver(
            &mut self.params,
            &mut self.retuned,
            |p| layout.resolver.read_gains(values, p),
            |p| controller.resolver_mut().set_params(p),
        )
    }

    fn write_outputs(&mut self, v: &mut Values) -> Result<()> {
        for (i, &x) in self.outputs.iter().enumerate() {
            v.set(self.layout.outputs + i as u32, x);
        }
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        put_f64(out, self.time);
        let mut m = vec![0.0; self.controller.memory_len()];
        // The buffer has the controller's length and the level is torque:
        // this cannot fail.
        let _ = self.controller.save_memory(&mut m);
        put_f64s(out, &m);
        put_f64s(out, &self.outputs);
    }

    fn restore_state(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let mut r = StateReader::new(bytes);
        let time = r.finite("the controller's time")?;
        r.finite_into("the controller's memory", &mut self.memory)?;
        let mut outputs = self.outputs.clone();
        r.finite_into("the controller's outputs", &mut outputs)?;
        r.finish()?;
        if time < 0.0 {
            return Err(format!("the controller's time {time:e} is negative"));
        }
        self.controller
            .restore_memory(&self.memory)
            .map_err(|e| e.to_string())?;
        self.outputs = outputs;
        self.time = time;
        Ok(())
    }

    fn initialized_message(&self) -> String {
        let m = self.controller.model();
        format!(
            "initialized: URVM spatial torque-level controller, {} joints, {} vehicle DOFs, {} thrusters, scheme {}",
            m.n_joints(),
            m.n_vehicle(),
            self.layout.n_thrusters,
            self.params.scheme.name()
        )
    }

    fn events(&self, before: &Values, after: &Values, t: f64, log: &mut dyn FnMut(&str)) {
        let s = self.layout.outputs + (self.layout.n_thrusters + self.layout.n_joints) as u32;
        let (a, b) = (before.get(s), after.get(s));
        if a == 0.0 && b > 0.0 {
            log(&format!("t = {t}: {b} thrusters at a limit"));
        } else if a > 0.0 && b == 0.0 {
            log(&format!("t = {t}: every thruster within its limits again"));
        }
    }
}
