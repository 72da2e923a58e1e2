//! The spatial vehicle's deployable controller at the torque level: the
//! core's torque-level loop ([`TorqueControlLoop`]) on the [`SpatialModel`]
//! with spatial computed torque ([`SpatialComputedTorque`], Eq. 22 on SE(3))
//! as its law, the body wrench allocated to the thrusters.
//!
//! The law's coordinates: the configuration `x = [eta; q]` (`7 + l`: `{n}`
//! position in m, unit quaternion `[w, i, j, k]` of `{b}` into `{n}`, joints
//! in rad or m), the generalised velocity `v = [nu; q']` (`6 + l`: body
//! twist in `{b}`, Fossen's `nu`, then the joint rates), the command
//! `tau = [f; tau_q]` (`n_thr + l`: thrusts in N, then joint efforts in N m
//! or N) and the demand before allocation and clipping `[tau_b; tau_q]`
//! (`6 + l`, body wrench in `{b}`). The resolver's velocity `zeta` holds
//! only the commanded components of `nu` ([`crate::spatial::VehicleDofs`]),
//! which [`TorqueLaw::lift`] embeds into the full twist (the others zero).
//!
//! This file holds what the spatial model adds to the core: the law as a
//! [`TorqueLaw`], its saturation report as [`ChannelFlags`]
//! ([`ActuatorFlags`]) and the command's record ([`CommandRecord`] for
//! [`SpatialTaskSample`]).

use crate::control_loop::{ChannelFlags, CommandRecord, TorqueControlLoop, TorqueLaw};
use crate::error::{check_finite, check_len, Error, Result};
use crate::spatial::allocation::Saturation;
use crate::spatial::control::{SpatialComputedTorque, SpatialState};
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::VehiclePose;
use crate::spatial::task_model::{pose_of, SpatialTaskSample, POSE_COORDS};

/// The spatial vehicle's torque-level controller (Fig. 3: "RR" and "MC").
pub type SpatialControlLoop = TorqueControlLoop<SpatialModel, SpatialComputedTorque>;

/// The actuators at a limit after one step of the spatial law: bit `i` for
/// thruster `i` (allocated thrust at `f_min` or `f_max`), then bit
/// `n_thr + j` for joint `j` (effort clipped); the channels of `tau`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ActuatorFlags(u64);

impl ActuatorFlags {
    /// Number of channels at a limit.
    pub fn count(&self) -> u32 {
        self.0.count_ones()
    }
}

impl ChannelFlags for ActuatorFlags {
    fn bits(&self) -> u64 {
        self.0
    }
    fn from_bits(bits: u64) -> Self {
        ActuatorFlags(bits)
    }
}

impl CommandRecord for SpatialModel {
    /// Tool position (m, `{n}`) and attitude quaternion `[w, i, j, k]`.
    const END_EFFECTOR_LEN: usize = 7;
    /// Position (3), velocity (3), attitude quaternion (4), angular velocity
    /// (3) of [`SpatialTaskSample`].
    const REFERENCE_LEN: usize = 13;
    fn check_reference(r: &SpatialTaskSample) -> Result<()> {
        check_finite("command position", &r.position)?;
        check_finite("command velocity", &r.velocity)?;
        check_finite("command orientation", &r.orientation)?;
        check_finite("command angular velocity", &r.angular_velocity)
    }
    fn write_reference(r: &SpatialTaskSample, out: &mut [f64]) {
        out[..3].copy_from_slice(&r.position);
        out[3..6].copy_from_slice(&r.velocity);
        out[6..10].copy_from_slice(&r.orientation);
        out[10..].copy_from_slice(&r.angular_velocity);
    }
    fn read_reference(v: &[f64]) -> SpatialTaskSample {
        SpatialTaskSample {
            position: [v[0], v[1], v[2]],
            velocity: [v[3], v[4], v[5]],
            orientation: [v[6], v[7], v[8], v[9]],
            angular_velocity: [v[10], v[11], v[12]],
        }
    }
}

impl SpatialComputedTorque {
    fn n_joints(&self) -> usize {
        self.kp().len() - 6
    }

    fn n_thrusters(&self) -> usize {
        self.allocator().map_or(0, |a| a.len())
    }
}

impl TorqueLaw<SpatialModel> for SpatialComputedTorque {
    type Saturation = ActuatorFlags;

    fn check_model(&self, model: &SpatialModel) -> Result<()> {
        check_len(
            "the controller's gains (6 + joints)",
            6 + model.n_joints(),
            self.kp().len(),
        )?;
        if self.dofs() != model.dofs() {
            return Err(Error::invalid(
                "controller",
                "its commanded vehicle components differ from the resolver's",
            ));
        }
        if self.n_thrusters() + self.n_joints() > 64 {
            return Err(Error::invalid(
                "controller",
                "more than 64 actuator channels cannot be flagged",
            ));
        }
        Ok(())
    }
    fn n_velocity(&self) -> usize {
        self.kp().len()
    }
    fn n_outputs(&self) -> usize {
        self.n_thrusters() + self.n_joints()
    }
    fn n_demand(&self) -> usize {
        self.kp().len()
    }
    /// `v[d] = zeta[k]` for the `k`-th commanded component `d` of `nu`, the
    /// other components of `nu` zero, `v[6..] = zeta[u..]` (the joints).
    fn lift<'a>(&self, zeta: &'a [f64], scratch: &'a mut [f64]) -> &'a [f64] {
        scratch.fill(0.0);
        let mut u = 0;
        for (k, d) in self.dofs().iter().enumerate() {
            scratch[d.index()] = zeta[k];
            u = k + 1;
        }
        scratch[6..].copy_from_slice(&zeta[u..]);
        scratch
    }
    /// Eq. 22 on SE(3) ([`SpatialComputedTorque::step`]) at the measured
    /// `(x, v)` against `(x_d, v_d, a_d)`, the current estimate at `t`;
    /// `tau = [thrusts; joint efforts]`.
    fn step(
        &mut self,
        t: f64,
        x: &[f64],
        v: &[f64],
        x_d: &[f64],
        v_d: &[f64],
        a_d: &[f64],
        tau: &mut [f64],
    ) -> Result<ActuatorFlags> {
        let l = self.n_joints();
        check_len("configuration", POSE_COORDS + l, x.len())?;
        check_len("reference configuration", POSE_COORDS + l, x_d.len())?;
        check_len("actuator command", self.n_outputs(), tau.len())?;
        // The measured quaternion as it was measured (a pose's `eta`); the
        // reference's normalised as the integrator's state is after a step.
        let (pose, pose_d) = (VehiclePose::of_measured(x), pose_of(x_d));
        let state = SpatialState {
            pose: &pose,
            q: &x[POSE_COORDS..],
            v,
        };
        let reference = SpatialState {
            pose: &pose_d,
            q: &x_d[POSE_COORDS..],
            v: v_d,
        };
        let c = SpatialComputedTorque::step(self, t, &state, &reference, a_d)?;
        let n = c.thrust().len();
        tau[..n].copy_from_slice(c.thrust());
        tau[n..].copy_from_slice(&c.joint_torque);
        let mut bits = 0u64;
        if let Some(a) = &c.allocation {
            for (i, s) in a.saturation.iter().enumerate() {
                if *s != Saturation::Free {
                    bits |= 1 << i;
                }
            }
        }
        for (j, clipped) in c.joint_clipped.iter().enumerate() {
            if *clipped {
                bits |= 1 << (n + j);
            }
        }
        Ok(ActuatorFlags(bits))
    }
    fn demand(&self) -> &[f64] {
        &self.command().demand
    }
    fn commanded_acceleration(&self) -> &[f64] {
        &self.command().acceleration
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control_loop::ControlLoopConfig;
    use crate::spatial::case_study::SpatialCaseStudy;
    use crate::spatial::control::ComputedTorqueConfig;
    use crate::spatial::hydrodynamics::HydroParams;
    use crate::spatial::VehicleDofs;
    use crate::task_model::TaskModel;

    fn hydro() -> HydroParams {
        HydroParams::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/robots/bluerov2_heavy_alpha5.hydro.xml"
        ))
        .unwrap()
    }

    /// Surge, sway, heave and yaw commanded: the lifted twist has the
    /// resolver's four vehicle rates in components 0, 1, 2, 5, zero roll and
    /// pitch rates, then the joint rates.
    #[test]
    fn lift_embeds_the_commanded_components_into_the_twist() {
        let case = SpatialCaseStudy::reference().unwrap();
        let model = case.model.clone().with_dofs(VehicleDofs::xyz_yaw());
        let law =
            SpatialComputedTorque::new(&model, Some(&hydro()), ComputedTorqueConfig::default())
                .unwrap();
        let l = model.n_joints();
        let zeta: Vec<f64> = (0..TaskModel::n_dof(&model))
            .map(|i| 1.0 + i as f64)
            .collect();
        let mut scratch = vec![f64::NAN; 6 + l];
        let v = law.lift(&zeta, &mut scratch).to_vec();
        let mut want = vec![1.0, 2.0, 3.0, 0.0, 0.0, 4.0];
        want.extend((0..l).map(|j| 5.0 + j as f64));
        assert_eq!(v, want);
    }

    #[test]
    fn the_command_record_round_trips_and_refuses_non_finite_entries() {
        let r = SpatialTaskSample {
            position: [1.0, 2.0, 3.0],
            velocity: [4.0, 5.0, 6.0],
            orientation: [0.5, -0.5, 0.5, -0.5],
            angular_velocity: [7.0, 8.0, 9.0],
        };
        let mut out = [0.0; <SpatialModel as CommandRecord>::REFERENCE_LEN];
        SpatialModel::write_reference(&r, &mut out);
        assert_eq!(SpatialModel::read_reference(&out), r);
        assert!(SpatialModel::check_reference(&r).is_ok());
        let mut bad = r;
        bad.angular_velocity[2] = f64::INFINITY;
        assert!(SpatialModel::check_reference(&bad).is_err());
    }

    /// Two ticks of the loop against the law evaluated by hand: the
    /// reference is the generator's, lifted, and the acceleration the
    /// backward difference of the lifted rates; `tau` is the thrusts then
    /// the joint efforts and the flags are the command's saturations.
    #[test]
    fn a_tick_is_the_law_at_the_lifted_reference() {
        let case = SpatialCaseStudy::reference().unwrap();
        let model = case.model.clone();
        let law =
            SpatialComputedTorque::new(&model, Some(&hydro()), ComputedTorqueConfig::default())
                .unwrap();
        let mut by_hand = law.clone();
        let config = ControlLoopConfig {
            integrator: case.integrator,
            ..ControlLoopConfig::default()
        };
        let mut c = SpatialControlLoop::new(case.resolver().unwrap(), law, config).unwrap();
        assert_eq!(c.n_velocity(), 6 + model.n_joints());
        let traj = case.trajectory().unwrap();
        let att = case.start_attitude();
        let mut x = case.start.eta().to_vec();
        x.extend_from_slice(&case.q0);
        let mut v = vec![0.0; 6 + case.q0.len()];
        let h = 0.05;
        let mut v_prev: Option<Vec<f64>> = None;
        for k in 0..2 {
            v[0] = 0.1 * (k + 1) as f64;
            v[7] = -0.05;
            let t = k as f64 * h;
            let tick = c
                .tick_sampled(t, &x, &v, h, false, |s| traj.sample_pose(s, att))
                .unwrap();
            let mut v_d = vec![0.0; v.len()];
            by_hand.lift(c.qd_d(), &mut v_d);
            let a_d: Vec<f64> = match &v_prev {
                Some(p) => v_d.iter().zip(p).map(|(a, b)| (a - b) / h).collect(),
                None => vec![0.0; v.len()],
            };
            let (pose, pose_d) = (VehiclePose::of_measured(&x), pose_of(c.q_d()));
            let cmd = SpatialComputedTorque::step(
                &mut by_hand,
                t,
                &SpatialState {
                    pose: &pose,
                    q: &x[POSE_COORDS..],
                    v: &v,
                },
                &SpatialState {
                    pose: &pose_d,
                    q: &c.q_d()[POSE_COORDS..],
                    v: &v_d,
                },
                &a_d,
            )
            .unwrap();
            let mut tau = cmd.thrust().to_vec();
            tau.extend_from_slice(&cmd.joint_torque);
            assert_eq!(c.tau(), &tau[..], "tick {k}");
            assert_eq!(c.demand(), &cmd.demand[..], "tick {k}");
            assert_eq!(c.commanded_acceleration(), &cmd.acceleration[..]);
            let flagged = cmd.saturated_thrusters() + cmd.clipped_joints();
            assert_eq!(tick.saturation.count() as usize, flagged, "tick {k}");
            v_prev = Some(v_d);
        }
    }

    /// A law of another vehicle selection than the resolver's is refused.
    #[test]
    fn a_law_of_another_selection_is_refused() {
        let case = SpatialCaseStudy::reference().unwrap();
        let other = case.model.clone().with_dofs(VehicleDofs::xyz_yaw());
        let law =
            SpatialComputedTorque::new(&other, Some(&hydro()), ComputedTorqueConfig::default())
                .unwrap();
        let r = case.resolver().unwrap();
        assert!(SpatialControlLoop::new(r, law, ControlLoopConfig::default()).is_err());
    }
}
