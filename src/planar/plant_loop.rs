//! The loop of Fig. 3 on the planar plant, one step at a time: the vehicle's
//! controller ([`ControlLoop`]: the resolver's reference, computed torque,
//! Eq. 22) and the URVM plant (Eq. 21), the command of every step supplied by
//! the caller. [`crate::planar::closed_loop::ClosedLoop`] runs it along a
//! trajectory with its figures of merit; the whole-loop FMU runs it between
//! communication points.
//!
//! One step ([`PlantLoop::step`]) of `h` from the plant's state: the
//! controller's reference over the step ([`ControlLoop::advance`]), then the
//! plant's RK4 step under computed torque ([`PlantLoop::track`]): Eq. 22 at every RK4
//! stage with the interpolated reference ([`ControlTiming::Continuous`]), or
//! once at the step's start and held ([`ControlTiming::ZeroOrderHold`]).

use crate::control_loop::{ControlLoopConfig, Interp, StepInfo, StepTimes};
use crate::error::{check_finite, Result};
use crate::planar::control::{ComputedTorque, ComputedTorqueConfig};
use crate::planar::control_loop::ControlLoop;
use crate::planar::dynamics::{
    Disturbances, DynamicsParams, Plant, SaturationReport, UrvmDynamics,
};
use crate::planar::PlanarModel;
use crate::planar::TaskSample;
use crate::resolver::Resolver;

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

/// The vehicle's controller and the plant: see the module docs.
/// [`PlantLoop::step`] does not allocate.
#[derive(Debug, Clone)]
pub struct PlantLoop {
    pub(crate) control: ControlLoop,
    pub(crate) plant: Plant,
    timing: ControlTiming,
    /// Reference interpolated at a stage.
    qs: Vec<f64>,
    vs: Vec<f64>,
    acc: Vec<f64>,
    /// The command of the last step, as evaluated at its start.
    pub(crate) tau: Vec<f64>,
}

impl PlantLoop {
    /// The plant (parameters `plant`) at rest in `q0`, tracked by the
    /// controller of `resolver` and the computed-torque law `law` with
    /// `control`, evaluated as `timing` says.
    pub fn new(
        resolver: Resolver<PlanarModel>,
        q0: &[f64],
        plant: &DynamicsParams,
        law: ComputedTorqueConfig,
        control: ControlLoopConfig,
        timing: ControlTiming,
    ) -> Result<Self> {
        let model = resolver.model().clone();
        let n = model.n_dof();
        let dynamics = UrvmDynamics::new(&model, plant.clone())?;
        let law = ComputedTorque::new(&model, plant, law)?;
        let plant = Plant::new(dynamics, q0, &vec![0.0; n])?;
        let control = ControlLoop::new(resolver, law, control)?;
        let z = vec![0.0; n];
        Ok(PlantLoop {
            control,
            plant,
            timing,
            qs: z.clone(),
            vs: z.clone(),
            acc: z.clone(),
            tau: z,
        })
    }

    /// The controller.
    pub fn control_loop(&self) -> &ControlLoop {
        &self.control
    }

    /// The controller, mutably (a retune of its resolver).
    pub fn control_loop_mut(&mut self) -> &mut ControlLoop {
        &mut self.control
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// When Eq. 22 is evaluated.
    pub fn timing(&self) -> ControlTiming {
        self.timing
    }

    /// The actuator command of the last step `[F_x, F_y, N, tau_1..]` (WORLD
    /// thrust N, yaw moment N m, joint torques N m) as evaluated at its start
    /// (zero before the first step).
    pub fn tau(&self) -> &[f64] {
        &self.tau
    }

    /// The reference `q_d` now: the controller's integrated reference, or the
    /// plant's state before the first step.
    pub fn reference_now(&self) -> &[f64] {
        if self.control.has_reference() {
            self.control.integrated_reference()
        } else {
            self.plant.q()
        }
    }

    /// The joint-space tracking error now, `q_d - q` ([`PlantLoop::reference_now`]
    /// less the plant's state), into `out`.
    pub fn tracking_error(&self, out: &mut [f64]) {
        for ((e, a), b) in out.iter_mut().zip(self.reference_now()).zip(self.plant.q()) {
            *e = a - b;
        }
    }

    /// The plant's end-effector pose `FK(q)` (m, m, rad: WORLD) and its
    /// position error `|x_p,d - FK(q)|` (m) against `reference`.
    pub fn end_effector_error(&self, reference: &TaskSample) -> ([f64; 3], f64) {
        let fk = self
            .control
            .resolver()
            .model()
            .forward_kinematics(self.plant.q());
        let e = [reference.position[0] - fk[0], reference.position[1] - fk[1]];
        (fk, task_error_norm(&e))
    }

    /// The controller's reference over the step `times` from the plant's
    /// state, the end-effector reference sampled by `reference(t)`
    /// ([`ControlLoop::advance`]). On error nothing changes.
    pub fn advance<F: FnMut(f64) -> TaskSample>(
        &mut self,
        times: StepTimes,
        reference: F,
    ) -> Result<StepInfo<TaskSample>> {
        self.control.advance(self.plant.q(), times, reference)
    }

    /// The plant's step along the reference of the last
    /// [`PlantLoop::advance`] under `dist`: Eq. 22 at the step's start into
    /// [`PlantLoop::tau`], then at the RK4 stages or held, per the timing.
    pub fn track(&mut self, dist: &Disturbances) -> Result<Tracked> {
        let PlantLoop {
            plant,
            control,
            timing,
            qs,
            vs,
            acc,
            tau,
        } = self;
        let (interp, law) = control.stage_parts();
        track(plant, law, &interp, *timing, dist, tau, (qs, vs, acc))
    }

    /// One step: [`PlantLoop::advance`] then [`PlantLoop::track`]; refuses a
    /// plant state that is no longer finite.
    pub fn step<F: FnMut(f64) -> TaskSample>(
        &mut self,
        times: StepTimes,
        reference: F,
        dist: &Disturbances,
    ) -> Result<Tracked> {
        self.advance(times, reference)?;
        let tracked = self.track(dist)?;
        check_finite("plant state", self.plant.q())?;
        Ok(tracked)
    }

    /// Put the loop in a saved state: the controller's memory
    /// ([`ControlLoop::restore_memory`]), the plant's `q`, `q'` and time, and
    /// the last command. Checked in that order; on error the parts already
    /// checked may have changed (restore a state the loop saved, or reset).
    pub fn restore(
        &mut self,
        memory: &[f64],
        q: &[f64],
        qd: &[f64],
        time: f64,
        tau: &[f64],
    ) -> Result<()> {
        crate::error::check_len("tau", self.tau.len(), tau.len())?;
        check_finite("tau", tau)?;
        self.control.restore_memory(memory)?;
        self.plant.set_state(q, qd)?;
        self.plant.set_time(time)?;
        self.tau.copy_from_slice(tau);
        Ok(())
    }
}

/// `|e_p|` of the planar task error `e_p = (e_x, e_y)` (m), without
/// overflow.
pub fn task_error_norm(ep: &[f64; 2]) -> f64 {
    crate::linalg::norm2(ep[0], ep[1])
}

pub(crate) fn power_of(tau: &[f64], qd: &[f64]) -> f64 {
    tau.iter().zip(qd).map(|(t, v)| t * v).sum::<f64>().abs()
}

/// What [`PlantLoop::track`] reports of a step.
pub struct Tracked {
    /// Union of the saturation reports of the step's start and its stages.
    pub saturation: SaturationReport,
    /// Largest `|q''_d|` of the reference at the step's start.
    pub peak_acceleration: f64,
    /// Mechanical power `|tau . q'|` at the step's start (W).
    pub power: f64,
}

/// Advance `plant` by one step of `interp.h` under computed torque (Eq. 22)
/// tracking the reference `interp`, with `timing`: the command at the step's
/// start is computed into `tau` (it stays there: the command of the step);
/// with [`ControlTiming::Continuous`] Eq. (22) is then evaluated on the RK4
/// stage states (stage 1 is the step's start, whose command is `tau`), with
/// [`ControlTiming::ZeroOrderHold`] `tau` is held. `scratch` holds the
/// reference buffers `(q_d, q'_d, q''_d)`.
fn track(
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
    let power = power_of(tau, plant.qd());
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
