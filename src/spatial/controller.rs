//! The controller half of the loop of Fig. 3 in 3-D
//! ([`crate::spatial::closed_loop`]): at each tick the measured state
//! `(p, R, q, [nu; q'])` in, thruster commands and joint commands out, with
//! the memory a deployed controller carries from tick to tick.
//!
//! # One tick at `t_k`, period `H`
//! At the torque level the tick is one of the core's torque-level loop
//! ([`SpatialControlLoop`], [`crate::control_loop::TorqueControlLoop`] on
//! the [`SpatialModel`] with the default settings but the case study's
//! integrator):
//! 1. the reference generator ("RR", the resolver integrated by the
//!    integrator) takes one step of `H` from its own state `x_d`
//!    (closed-loop inverse kinematics; started at the measured configuration
//!    on the first tick) with the task reference the caller samples at the
//!    integrator's stage times;
//! 2. the reference twist `v_d = [nu_d; q'_d]`: the commanded vehicle rows of
//!    `zeta_d(t_k)` ([`crate::spatial::VehicleDofs`]) in their `nu`
//!    components, the others zero, then the joint rates; its rate is the
//!    backward difference `v'_d(t_k) = (v_d(t_k) - v_d(t_k-1)) / H` (zero on
//!    the first tick);
//! 3. spatial computed torque ([`SpatialComputedTorque`], Eq. 22 on SE(3))
//!    at the measured state against `(x_d(t_k), v_d, v'_d)`, its body wrench
//!    allocated to the thrusters, the joint efforts clipped
//!    ([`SpatialController::joint_command`]: N m, N).
//!
//! The velocity level takes the reference from the measured configuration
//! at every tick and runs the [`VelocityController`] on `nu_d` (with the
//! same embedding and backward difference) and the joints' rate references
//! `q'_d` as the joint command (rad/s, m/s). It is not a
//! [`crate::control_loop::TorqueLaw`]: its command depends on the period
//! (the velocity controller integrates its error over `H`) and it keeps an
//! integral between ticks that the torque-level memory has no place for.
//!
//! # Memory
//! At the torque level, the core loop's memory
//! ([`crate::control_loop::torque_memory`]'s layout with the spatial
//! dimensions); the parameters (resolver, gains, estimate, allocation) are
//! not memory. The velocity level's memory is not saved
//! ([`SpatialController::save_memory`] refuses there).
//!
//! [`SpatialController::tick`] does not allocate.

use crate::control_loop::{ControlLoopConfig, ReferenceGenerator, StepInfo, TorqueLaw};
use crate::error::{check_len, Error, Result};
use crate::resolver::Resolver;
use crate::spatial::control::{ComputedTorqueConfig, SpatialCommand, SpatialComputedTorque};
use crate::spatial::control_loop::SpatialControlLoop;
use crate::spatial::hydrodynamics::HydroParams;
use crate::spatial::kinematics::SpatialKinematics;
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::VehiclePose;
use crate::spatial::task_model::{pose_of, SpatialTaskSample, POSE_COORDS};
use crate::spatial::velocity_control::{
    record_velocity_command, ControlLevel, VelocityControlConfig, VelocityController,
};
use crate::task_model::TaskModel;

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

/// The velocity level's reference, law and per-tick buffers (module docs).
#[derive(Debug, Clone)]
struct VelocityLevel {
    reference: ReferenceGenerator<SpatialModel>,
    /// The allocator of the command's record.
    law: SpatialComputedTorque,
    controller: VelocityController,
    record: SpatialCommand,
    ticked: bool,
    v_d: Vec<f64>,
    v_prev: Vec<f64>,
    a_d: Vec<f64>,
    info: StepInfo<SpatialTaskSample>,
}

impl VelocityLevel {
    /// One tick at the measured `x`, `pose` and `v` (module docs).
    fn tick<F: FnMut(f64) -> SpatialTaskSample>(
        &mut self,
        x: &[f64],
        (t, h): (f64, f64),
        pose: &VehiclePose,
        v: &[f64],
        reference: F,
    ) -> Result<&SpatialCommand> {
        self.info = self.reference.step(x, true, t, h, reference)?;
        let zeta = self.reference.rate();
        self.law.lift(zeta, &mut self.v_d);
        for i in 0..self.v_d.len() {
            self.a_d[i] = if self.ticked {
                (self.v_d[i] - self.v_prev[i]) / h
            } else {
                0.0
            };
        }
        self.v_prev.copy_from_slice(&self.v_d);
        self.ticked = true;
        let vcmd = self
            .controller
            .step(h, pose, &v[..6], &self.v_d[..6], &self.a_d[..6])?;
        record_velocity_command(&mut self.record, vcmd, v, &self.v_d, &self.a_d);
        Ok(&self.record)
    }
}

/// Torque or velocity level.
#[derive(Debug, Clone)]
enum Level {
    Torque(Box<SpatialControlLoop>),
    Velocity(Box<VelocityLevel>),
}

/// The spatial controller of the module docs.
#[derive(Debug, Clone)]
pub struct SpatialController {
    model: SpatialModel,
    level: Level,
    /// The last tick's measured configuration `[eta; q]`.
    x: Vec<f64>,
    kin: SpatialKinematics,
}

impl SpatialController {
    /// The controller of `resolver` with the reference integrated by
    /// `integrator` and the controller's estimate of the fluid and thrusters
    /// `hydro` (which must have thrusters).
    pub fn new(
        resolver: Resolver<SpatialModel>,
        integrator: crate::control_loop::Integrator,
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
        let model = resolver.model().clone();
        let (scale, allocation, weights) = (
            controller.model_scale,
            controller.allocation,
            controller.wrench_weights,
        );
        let law = SpatialComputedTorque::new(&model, Some(hydro), controller)?;
        let level = match level {
            ControlLevel::Torque => {
                let config = ControlLoopConfig {
                    integrator,
                    ..ControlLoopConfig::default()
                };
                Level::Torque(Box::new(SpatialControlLoop::new(resolver, law, config)?))
            }
            ControlLevel::Velocity => {
                let vc = VelocityController::new(
                    &model,
                    hydro,
                    VelocityControlConfig {
                        model_scale: scale,
                        allocation,
                        wrench_weights: weights,
                        ..velocity
                    },
                )?;
                let nv = 6 + model.n_joints();
                Level::Velocity(Box::new(VelocityLevel {
                    reference: ReferenceGenerator::new(resolver, integrator),
                    record: law.command().clone(),
                    law,
                    controller: vc,
                    ticked: false,
                    v_d: vec![0.0; nv],
                    v_prev: vec![0.0; nv],
                    a_d: vec![0.0; nv],
                    info: StepInfo::default(),
                }))
            }
        };
        Ok(SpatialController {
            x: vec![0.0; TaskModel::n_coords(&model)],
            kin: SpatialKinematics::new(&model),
            model,
            level,
        })
    }

    /// The model.
    pub fn model(&self) -> &SpatialModel {
        &self.model
    }

    /// The reference generator.
    pub fn reference(&self) -> &ReferenceGenerator<SpatialModel> {
        match &self.level {
            Level::Torque(c) => c.generator(),
            Level::Velocity(v) => &v.reference,
        }
    }

    /// The resolver, mutably (a retune with [`Resolver::set_params`]).
    pub fn resolver_mut(&mut self) -> &mut Resolver<SpatialModel> {
        match &mut self.level {
            Level::Torque(c) => c.resolver_mut(),
            Level::Velocity(v) => v.reference.resolver_mut(),
        }
    }

    /// The torque-level loop (`None` at the velocity level).
    pub fn torque_loop(&self) -> Option<&SpatialControlLoop> {
        match &self.level {
            Level::Torque(c) => Some(c),
            Level::Velocity(_) => None,
        }
    }

    /// The computed-torque law (also at the velocity level: its allocator).
    pub fn law(&self) -> &SpatialComputedTorque {
        match &self.level {
            Level::Torque(c) => c.controller(),
            Level::Velocity(v) => &v.law,
        }
    }

    /// Torque or velocity level.
    pub fn level(&self) -> ControlLevel {
        match self.level {
            Level::Torque(_) => ControlLevel::Torque,
            Level::Velocity(_) => ControlLevel::Velocity,
        }
    }

    /// The last tick's command: the law's at the torque level, the velocity
    /// level's in the same form (module docs of
    /// [`crate::spatial::closed_loop`]).
    pub fn command(&self) -> &SpatialCommand {
        match &self.level {
            Level::Torque(c) => c.controller().command(),
            Level::Velocity(v) => &v.record,
        }
    }

    /// The last tick's joint command: efforts (N m, N) at the torque level,
    /// rate references `q'_d` (rad/s, m/s) at the velocity level.
    pub fn joint_command(&self) -> &[f64] {
        match &self.level {
            Level::Torque(c) => &c.controller().command().joint_torque,
            Level::Velocity(v) => &v.v_d[6..],
        }
    }

    /// The resolver's step information of the last tick.
    pub fn last_step(&self) -> &StepInfo<SpatialTaskSample> {
        match &self.level {
            Level::Torque(c) => c.last_step(),
            Level::Velocity(v) => &v.info,
        }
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
        match &self.level {
            Level::Torque(c) => c.has_reference(),
            Level::Velocity(v) => v.ticked,
        }
    }

    /// One tick at time `t` (s) of period `h` (s) on the measured vehicle
    /// `pose` (`{n}`), joints `q` and twist `v = [nu; q']` (`6 + l`), with the
    /// task reference `reference(s)` at the integrator's stage times `s`
    /// (module docs). Returns the command. At the torque level a failed tick
    /// changes nothing but the law's command; at the velocity level the
    /// controller should not be stepped again (restore a saved memory).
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
        match &mut self.level {
            Level::Torque(c) => {
                c.tick_sampled(t, &self.x, v, h, false, reference)?;
                Ok(c.controller().command())
            }
            Level::Velocity(vl) => vl.tick(&self.x, (t, h), pose, v, reference),
        }
    }

    /// Entries of a saved memory (module docs; 0 at the velocity level).
    pub fn memory_len(&self) -> usize {
        match &self.level {
            Level::Torque(c) => c.memory_len(),
            Level::Velocity(_) => 0,
        }
    }

    /// Write the memory (module docs) into `buf`, [`Self::memory_len`] long.
    /// Refused at the velocity level. Does not allocate.
    pub fn save_memory(&self, buf: &mut [f64]) -> Result<()> {
        match &self.level {
            Level::Torque(c) => c.save_memory(buf),
            Level::Velocity(_) => Err(velocity_memory()),
        }
    }

    /// Continue from a memory written by [`Self::save_memory`] of a
    /// controller of the same model and settings. A buffer of the wrong
    /// length or layout, with a flag not 0 or 1, a non-finite value or a
    /// configuration the model refuses changes nothing. Refused at the
    /// velocity level. Does not allocate.
    pub fn restore_memory(&mut self, buf: &[f64]) -> Result<()> {
        match &mut self.level {
            Level::Torque(c) => c.restore_memory(buf),
            Level::Velocity(_) => Err(velocity_memory()),
        }
    }
}

fn velocity_memory() -> Error {
    Error::invalid(
        "memory",
        "the velocity level's memory (the velocity controller's integral) is not saved",
    )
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
        let c = SpatialController::new(
            case.resolver().unwrap(),
            case.integrator,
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
                a.reference().state(),
                b.reference().state(),
                "tick {k} reference"
            );
            assert_eq!(
                a.reference().resolver().memory(),
                b.reference().resolver().memory(),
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
        // A zero vehicle quaternion in the integrated reference (entries
        // 2 + 3..2 + 7), a saturation mask with a bit past the channels.
        let mut bad = buf.clone();
        bad[5..9].fill(0.0);
        assert!(b.restore_memory(&bad).is_err());
        let (nc, n) = (TaskModel::n_coords(&b.model), TaskModel::n_dof(&b.model));
        let nv = 6 + b.model.n_joints();
        let n_out = b.law().allocator().unwrap().len() + b.model.n_joints();
        let mask = 2 + nc + (2 * nc + 4 * n + n_out + 2 * nv) + 1;
        let mut bad = buf.clone();
        bad[mask] = (1u64 << n_out) as f64;
        assert!(b.restore_memory(&bad).is_err());
        let mut bad = buf.clone();
        bad[mask] = 0.5;
        assert!(b.restore_memory(&bad).is_err());
        // Nothing a refused buffer held was applied.
        let mut after = vec![0.0; buf.len()];
        b.save_memory(&mut after).unwrap();
        a.save_memory(&mut again).unwrap();
        assert_eq!(
            after.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            again.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
}
