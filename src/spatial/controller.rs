//! The controller half of the loop of Fig. 3 in 3-D
//! ([`crate::spatial::closed_loop`]): at each tick the measured state
//! `(p, R, q, [nu; q'])` in, thruster commands and joint commands out, with
//! the memory a deployed controller carries from tick to tick.
//!
//! # One tick at `t_k`, period `H`
//! 1. The reference generator ("RR", [`ReferenceGenerator`] on the
//!    [`SpatialModel`], the case study's integrator) takes one step of `H`
//!    from its own state `x_d` (closed-loop inverse kinematics; started at
//!    the measured configuration on the first tick) with the task reference
//!    the caller samples at the integrator's stage times; at the velocity
//!    level from the measured configuration at every tick.
//! 2. The reference twist `v_d = [nu_d; q'_d]`: the commanded vehicle rows of
//!    `zeta_d(t_k)` ([`crate::spatial::VehicleDofs`]) in their `nu`
//!    components, the others zero, then the joint rates. Its rate is the
//!    backward difference `v'_d(t_k) = (v_d(t_k) - v_d(t_k-1)) / H` (zero on
//!    the first tick).
//! 3. The torque level: spatial computed torque ([`SpatialComputedTorque`],
//!    Eq. 22 on SE(3)) at the measured state against `(x_d(t_k), v_d, v'_d)`,
//!    its body wrench allocated to the thrusters, the joint efforts clipped
//!    ([`SpatialController::joint_command`]: N m, N). The velocity level: the
//!    [`VelocityController`] on `nu_d` and the joints' rate references `q'_d`
//!    as the joint command (rad/s, m/s).
//!
//! # Memory
//! What determines the next tick besides the measurement and the task
//! reference ([`SpatialController::save_memory`], `f64`s): a layout tag, the
//! generator's primed flag, `x_d(t_k+1)` (`n_coords`), `zeta_d(t_k)`
//! (`n_dof`), whether a tick was taken and `v_d(t_k)` (`6 + l`), and the
//! resolver's memory ([`crate::control_loop::kinematic_memory`]'s layout).
//! The computed-torque law and the allocation keep nothing between ticks.
//! Saved at the torque level only (the velocity controller's integral is not
//! part of it: [`SpatialController::save_memory`] refuses there).
//!
//! [`SpatialController::tick`] does not allocate.

use crate::control_loop::kinematic_memory::{
    read_resolver_memory, resolver_memory_len, write_resolver_memory,
};
use crate::control_loop::memory::{invalid_memory, Reader, Writer};
use crate::control_loop::{ReferenceGenerator, StepInfo};
use crate::error::{check_len, Error, Result};
use crate::spatial::control::{
    ComputedTorqueConfig, SpatialCommand, SpatialComputedTorque, SpatialState,
};
use crate::spatial::hydrodynamics::HydroParams;
use crate::spatial::kinematics::SpatialKinematics;
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::VehiclePose;
use crate::spatial::task_model::{pose_of, SpatialTaskSample, POSE_COORDS};
use crate::spatial::velocity_control::{
    record_velocity_command, ControlLevel, VelocityControlConfig, VelocityController,
};
use crate::task_model::TaskModel;

/// Layout tag of a spatial controller's memory (first entry).
const TAG: f64 = 20_261_222.01;

/// Settings of a [`SpatialController`].
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialControllerConfig {
    /// The computed-torque law (gains, model estimate, allocation).
    pub controller: ComputedTorqueConfig,
    /// Torque or velocity level.
    pub level: ControlLevel,
    /// The velocity controller at the velocity level (its model scale,
    /// allocation and wrench weights are taken from `controller`).
    pub velocity: VelocityControlConfig,
}

/// The spatial controller of the module docs.
#[derive(Debug, Clone)]
pub struct SpatialController {
    model: SpatialModel,
    reference: ReferenceGenerator<SpatialModel>,
    law: SpatialComputedTorque,
    velocity: Option<VelocityController>,
    record: SpatialCommand,
    ticked: bool,
    // Per-tick buffers.
    x: Vec<f64>,
    v_d: Vec<f64>,
    v_prev: Vec<f64>,
    a_d: Vec<f64>,
    q_d: Vec<f64>,
    pose_d: VehiclePose,
    info: StepInfo<SpatialTaskSample>,
    kin: SpatialKinematics,
}

impl SpatialController {
    /// The controller of `reference`'s model (its resolver and integrator)
    /// with the controller's estimate of the fluid and thrusters `hydro`
    /// (which must have thrusters).
    pub fn new(
        reference: ReferenceGenerator<SpatialModel>,
        hydro: &HydroParams,
        config: SpatialControllerConfig,
    ) -> Result<Self> {
        let SpatialControllerConfig {
            controller,
            level,
            velocity,
        } = config;
        if hydro.thrusters.is_none() {
            return Err(Error::invalid(
                "hydrodynamics",
                "the spatial controller needs a parameter file with thrusters",
            ));
        }
        let model = reference.resolver().model().clone();
        let velocity = match level {
            ControlLevel::Torque => None,
            ControlLevel::Velocity => Some(VelocityController::new(
                &model,
                hydro,
                VelocityControlConfig {
                    model_scale: controller.model_scale,
                    allocation: controller.allocation,
                    wrench_weights: controller.wrench_weights,
                    ..velocity
                },
            )?),
        };
        let law = SpatialComputedTorque::new(&model, Some(hydro), controller)?;
        let record = law.command().clone();
        let nv = 6 + model.n_joints();
        Ok(SpatialController {
            x: vec![0.0; TaskModel::n_coords(&model)],
            v_d: vec![0.0; nv],
            v_prev: vec![0.0; nv],
            a_d: vec![0.0; nv],
            q_d: vec![0.0; model.n_joints()],
            pose_d: VehiclePose::default(),
            info: StepInfo::default(),
            kin: SpatialKinematics::new(&model),
            ticked: false,
            model,
            reference,
            law,
            velocity,
            record,
        })
    }

    /// The model.
    pub fn model(&self) -> &SpatialModel {
        &self.model
    }

    /// The reference generator.
    pub fn reference(&self) -> &ReferenceGenerator<SpatialModel> {
        &self.reference
    }

    /// The reference generator, mutably (a retune of the resolver).
    pub fn reference_mut(&mut self) -> &mut ReferenceGenerator<SpatialModel> {
        &mut self.reference
    }

    /// The computed-torque law (also at the velocity level: its allocator).
    pub fn law(&self) -> &SpatialComputedTorque {
        &self.law
    }

    /// Torque or velocity level.
    pub fn level(&self) -> ControlLevel {
        match self.velocity {
            None => ControlLevel::Torque,
            Some(_) => ControlLevel::Velocity,
        }
    }

    /// The last tick's command: the law's at the torque level, the velocity
    /// level's in the same form (module docs of
    /// [`crate::spatial::closed_loop`]).
    pub fn command(&self) -> &SpatialCommand {
        match self.velocity {
            None => self.law.command(),
            Some(_) => &self.record,
        }
    }

    /// The last tick's joint command: efforts (N m, N) at the torque level,
    /// rate references `q'_d` (rad/s, m/s) at the velocity level.
    pub fn joint_command(&self) -> &[f64] {
        match self.velocity {
            None => &self.law.command().joint_torque,
            Some(_) => &self.v_d[6..],
        }
    }

    /// The resolver's step information of the last tick.
    pub fn last_step(&self) -> &StepInfo<SpatialTaskSample> {
        &self.info
    }

    /// The reference configuration `x_d(t_k)` of the last tick: the vehicle's
    /// pose (`{n}`) and the joints.
    pub fn reference_pose(&self) -> (&VehiclePose, &[f64]) {
        (&self.pose_d, &self.q_d)
    }

    /// `v_d(t_k) = [nu_d; q'_d]` of the last tick (module docs).
    pub fn reference_twist(&self) -> &[f64] {
        &self.v_d
    }

    /// `|p - p_tool|` (m): the distance of the tool at the last tick's
    /// measured configuration from `target` (`{n}`, m). Does not allocate.
    pub fn tool_error(&mut self, target: &[f64; 3]) -> f64 {
        let pose = pose_of(&self.x);
        self.kin.update(&self.model, &pose, &self.x[POSE_COORDS..]);
        let p = self.kin.tool_position();
        (0..3)
            .map(|k| (target[k] - p[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Whether a tick was taken since construction.
    pub fn has_ticked(&self) -> bool {
        self.ticked
    }

    /// One tick at time `t` (s) of period `h` (s) on the measured vehicle
    /// `pose` (`{n}`), joints `q` and twist `v = [nu; q']` (`6 + l`), with the
    /// task reference `reference(s)` at the integrator's stage times `s`
    /// (module docs). Returns the command. On an error the controller should
    /// not be stepped again (restore a saved memory).
    pub fn tick<F: FnMut(f64) -> SpatialTaskSample>(
        &mut self,
        t: f64,
        h: f64,
        pose: &VehiclePose,
        q: &[f64],
        v: &[f64],
        reference: F,
    ) -> Result<&SpatialCommand> {
        let l = self.model.n_joints();
        check_len("joint positions", l, q.len())?;
        check_len("velocities", 6 + l, v.len())?;
        self.x[..POSE_COORDS].copy_from_slice(&pose.eta());
        self.x[POSE_COORDS..].copy_from_slice(q);
        let measured = self.velocity.is_some();
        self.info = self.reference.step(&self.x, measured, t, h, reference)?;
        let x_d = self.reference.state_at_start();
        let zeta = self.reference.rate();
        self.pose_d = pose_of(x_d);
        self.q_d.copy_from_slice(&x_d[POSE_COORDS..]);
        self.v_d.fill(0.0);
        let u = self.model.n_vehicle();
        for (k, d) in self.model.dofs().iter().enumerate() {
            self.v_d[d.index()] = zeta[k];
        }
        self.v_d[6..].copy_from_slice(&zeta[u..]);
        for i in 0..self.v_d.len() {
            self.a_d[i] = if self.ticked {
                (self.v_d[i] - self.v_prev[i]) / h
            } else {
                0.0
            };
        }
        self.v_prev.copy_from_slice(&self.v_d);
        self.ticked = true;
        let state = SpatialState { pose, q, v };
        let reference = SpatialState {
            pose: &self.pose_d,
            q: &self.q_d,
            v: &self.v_d,
        };
        match &mut self.velocity {
            None => self.law.step(t, &state, &reference, &self.a_d),
            Some(vc) => {
                let vcmd = vc.step(h, pose, &v[..6], &self.v_d[..6], &self.a_d[..6])?;
                record_velocity_command(&mut self.record, vcmd, v, &self.v_d, &self.a_d);
                Ok(&self.record)
            }
        }
    }

    /// Entries of a saved memory (module docs).
    pub fn memory_len(&self) -> usize {
        let n = self.model.n_dof();
        2 + TaskModel::n_coords(&self.model)
            + n
            + 1
            + self.v_prev.len()
            + resolver_memory_len::<VehiclePose>()
    }

    /// Write the memory (module docs) into `buf`, [`Self::memory_len`] long.
    /// Refused at the velocity level. Does not allocate.
    pub fn save_memory(&self, buf: &mut [f64]) -> Result<()> {
        check_len("memory buffer", self.memory_len(), buf.len())?;
        if self.velocity.is_some() {
            return Err(Error::invalid(
                "memory",
                "the velocity level's memory (the velocity controller's integral) is not saved",
            ));
        }
        let mut w = Writer { buf, pos: 0 };
        w.put(TAG);
        w.put(f64::from(u8::from(self.reference.is_primed())));
        w.slice(self.reference.state());
        w.slice(self.reference.rate());
        w.put(f64::from(u8::from(self.ticked)));
        w.slice(&self.v_prev);
        write_resolver_memory(&mut w, &self.reference.resolver().memory());
        debug_assert_eq!(w.pos, w.buf.len());
        Ok(())
    }

    /// Continue from a memory written by [`Self::save_memory`] of a
    /// controller of the same model and settings. A buffer of the wrong
    /// length or layout, with a flag not 0 or 1, a non-finite value or a
    /// configuration the model refuses changes nothing. Does not allocate.
    pub fn restore_memory(&mut self, buf: &[f64]) -> Result<()> {
        check_len("memory buffer", self.memory_len(), buf.len())?;
        if self.velocity.is_some() {
            return Err(Error::invalid(
                "memory",
                "the velocity level's memory is not saved",
            ));
        }
        let (nc, n, nv) = (self.x.len(), self.model.n_dof(), self.v_prev.len());
        let mut r = Reader { buf, pos: 0 };
        if r.get().to_bits() != TAG.to_bits() {
            return Err(invalid_memory(
                "the layout tag",
                "is not a spatial controller's (not a saved memory, or another version)",
            ));
        }
        let primed = r.flag("the primed flag")?;
        let state = r.take(nc);
        let rate = r.take(n);
        let ticked = r.flag("the ticked flag")?;
        let v_prev = r.take(nv);
        if !state
            .iter()
            .chain(rate)
            .chain(v_prev)
            .all(|v| v.is_finite())
        {
            return Err(invalid_memory("a reference vector", "is not finite"));
        }
        let memory = read_resolver_memory::<VehiclePose>(&mut r)?;
        if primed {
            self.model.check_state(state)?;
        }
        if let Some(s) = memory.prev_pose.as_ref() {
            self.model.check_station(s)?;
        }
        self.reference.restore(state, rate, primed);
        self.reference.resolver_mut().set_memory(memory);
        self.ticked = ticked;
        self.v_prev.copy_from_slice(v_prev);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::case_study::SpatialCaseStudy;

    fn controller() -> (SpatialController, SpatialCaseStudy, HydroParams) {
        let case = SpatialCaseStudy::reference().unwrap();
        let hydro = HydroParams::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/robots/bluerov2_heavy_alpha5.hydro.xml"
        ))
        .unwrap();
        let reference = ReferenceGenerator::new(case.resolver().unwrap(), case.integrator);
        let c = SpatialController::new(
            reference,
            &hydro,
            SpatialControllerConfig {
                controller: ComputedTorqueConfig::default(),
                level: ControlLevel::Torque,
                velocity: VelocityControlConfig::default(),
            },
        )
        .unwrap();
        (c, case, hydro)
    }

    #[test]
    fn a_restored_memory_continues_bit_for_bit_and_bad_ones_are_refused() {
        let (mut a, case, _) = controller();
        let traj = case.trajectory().unwrap();
        let att = case.start_attitude();
        let pose = case.start;
        let q = case.q0.clone();
        let mut v = vec![0.0; 6 + q.len()];
        let mut buf = vec![0.0; a.memory_len()];
        for k in 0..5 {
            v[0] = 0.01 * k as f64;
            a.tick(0.01 * k as f64, 0.01, &pose, &q, &v, |s| {
                traj.sample_pose(s, att)
            })
            .unwrap();
        }
        a.save_memory(&mut buf).unwrap();
        let mut b = controller().0;
        b.restore_memory(&buf).unwrap();
        let mut again = vec![0.0; buf.len()];
        b.save_memory(&mut again).unwrap();
        assert_eq!(
            buf.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            again.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        for k in 5..30 {
            let t = 0.01 * k as f64;
            v[0] = 0.01 * k as f64;
            v[5] = 0.02 * (k as f64).sin();
            let ca = a
                .tick(t, 0.01, &pose, &q, &v, |s| traj.sample_pose(s, att))
                .unwrap()
                .clone();
            let cb = b
                .tick(t, 0.01, &pose, &q, &v, |s| traj.sample_pose(s, att))
                .unwrap()
                .clone();
            assert_eq!(
                a.reference.state(),
                b.reference.state(),
                "tick {k} reference"
            );
            assert_eq!(
                a.reference.resolver().memory(),
                b.reference.resolver().memory(),
                "tick {k} memory"
            );
            assert_eq!(ca.demand, cb.demand, "tick {k} demand");
            assert_eq!(ca, cb, "tick {k}");
        }
        let mut bad = buf.clone();
        bad[0] = 1.0;
        assert!(b.restore_memory(&bad).is_err());
        let mut bad = buf.clone();
        bad[1] = 0.5;
        assert!(b.restore_memory(&bad).is_err());
        let mut bad = buf.clone();
        bad[3] = f64::NAN;
        assert!(b.restore_memory(&bad).is_err());
        assert!(b.restore_memory(&buf[1..]).is_err());
    }
}
