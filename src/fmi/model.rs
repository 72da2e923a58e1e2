//! The model the FMU simulates, kept apart from the FMI glue (as the Reference
//! FMUs keep `model.c` apart from `fmi2Functions.c`): it knows the variable
//! table's value references but nothing of C, of the state machine or of
//! logging.
//!
//! # What is simulated
//! The loop of Fig. 3. The kinematic loop (left): the redundancy resolution
//! ([`Resolver`]) integrated by [`KinematicLoop`] (RK4) at the internal step
//! `dt` gives the joint-space reference `(q_d, q'_d)`. With `dynamics = true`
//! (right) the computed-torque controller ([`ComputedTorque`], Eq. 22) drives
//! the URVM plant ([`crate::dynamics::Plant`], Eq. 21) along it, as
//! [`crate::closed_loop::ClosedLoop`] does with an integrated reference: over
//! each step the reference is the cubic Hermite between `(q_d, q'_d)` at its
//! ends, whose second derivative is `q''_d`, and Eq. 22 is evaluated at every
//! RK4 stage of the plant (or once per step with `control.zero_order_hold`).
//! The water current and the external wrench inputs act on the plant. With
//! `dynamics = false` the state is `q_d` itself.
//!
//! # Time
//! The model's time is relative to the FMU's start time. Within a
//! communication step it takes internal steps of `dt` on the grid
//! `anchor + k dt`; when the communication point is not on that grid (within
//! `1e-9 dt`) the last sub-step is shortened to land on it exactly and the grid
//! is re-anchored there. When every communication point is on the grid (the
//! default experiment: 0.01 s over `dt` = 1 ms) the sub-steps are exactly those
//! of `urvm simulate` (time `k dt`), so the FMU reproduces the CLI bit for bit
//! (`urvm simulate --dynamics` for `dynamics = true`).
//!
//! # The pilot's command
//! With `external_reference`, the end-effector reference is
//! `x_ref(t) = cmd.(x, y) + cmd.(vx, vy) (t - t_c)`, `x_ref'(t) = cmd.(vx, vy)`,
//! where `t_c` is the time the command was last read (the start of the step,
//! or the current time when the host sets a command input): the position
//! command is extrapolated with the velocity command over the step.
//!
//! # Outputs at a communication point
//! The state (the plant's, or `q_d`), the reference `q_d`, and the resolver's
//! rate `q'_d` and diagnostics evaluated at `q_d` now without committing
//! anything ([`Resolver::preview`]). The actuator command is that of the last
//! internal step, as evaluated at its start (Eq. 22 at the step's initial state
//! with the reference's initial value; the value held over the step with
//! `control.zero_order_hold`), which is also what `urvm simulate --dynamics`
//! records; zero before the first step.

use crate::closed_loop::{track, ControlTiming, Interp};
use crate::control::{ComputedTorque, ComputedTorqueConfig, Gains};
use crate::dynamics::{Disturbances, DynamicsParams, ModelScale, UrvmDynamics};
use crate::error::{check_finite, Error, Result};
use crate::model::UrvmModel;
use crate::resolver::{Resolver, ResolverMemory, ResolverParams, Scheme};
use crate::simulation::{Integrator, KinematicLoop};
use crate::trajectory::{TaskSample, Trajectory};

use super::variables::{vr, Values, N_DOF, N_LINKS};

/// Relative tolerance (in units of `dt`) within which a communication point is
/// taken to lie on the internal step grid.
pub const GRID_TOLERANCE: f64 = 1e-9;

/// Everything the parameters determine, read from the value store.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Geometry.
    pub model: UrvmModel,
    /// Resolver parameters.
    pub params: ResolverParams,
    /// End-effector trajectory (time relative to the start time).
    pub trajectory: Trajectory,
    /// Initial state.
    pub q0: [f64; N_DOF],
    /// Internal step (s).
    pub dt: f64,
    /// Whether the pilot's command drives the end-effector.
    pub external_reference: bool,
    /// The dynamic loop's settings (`dynamics = true`), or kinematics only.
    pub dynamics: Option<DynamicConfig>,
}

/// Settings of the dynamic loop (Fig. 3, right).
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicConfig {
    /// The plant's parameters.
    pub plant: DynamicsParams,
    /// The computed-torque controller.
    pub controller: ComputedTorqueConfig,
    /// When Eq. 22 is evaluated.
    pub timing: ControlTiming,
}

impl Config {
    /// Read and validate the parameters.
    pub fn from_values(v: &Values) -> Result<Config> {
        let scheme = Scheme::from_index(v.get(vr::SCHEME) as u32).unwrap_or(Scheme::Dexterous);
        let links: [f64; N_LINKS] = v.block(vr::LINK);
        let model = UrvmModel::new(v.get(vr::R), &links)?;
        let params = resolver_params(v, &model, scheme);
        params.validate(model.n_dof())?;
        let n = (v.get(vr::N_WAYPOINTS) as usize).max(1);
        let waypoints: Vec<[f64; 2]> = (0..n)
            .map(|i| v.block(vr::WAYPOINT + 2 * i as u32))
            .collect();
        let durations: Vec<f64> = (0..n - 1).map(|j| v.get(vr::DURATION + j as u32)).collect();
        let trajectory = Trajectory::new(&waypoints, &durations)?;
        let q0 = v.block(vr::Q0);
        model.check_state(&q0)?;
        let dynamics = if v.flag(vr::DYNAMICS) {
            let mut plant = DynamicsParams::for_model(&model);
            plant.vehicle.mass = v.get(vr::VEHICLE_MASS);
            plant.vehicle.yaw_inertia = v.get(vr::VEHICLE_YAW_INERTIA);
            plant.fluid_density = v.get(vr::FLUID_DENSITY);
            let controller = ComputedTorqueConfig {
                gains: Gains::Uniform {
                    kc: v.get(vr::KC),
                    kv: v.get(vr::KV),
                },
                model_scale: ModelScale::uniform(1.0 + v.get(vr::MODEL_ERROR)),
                saturate: v.flag(vr::SATURATE),
                ..ComputedTorqueConfig::default()
            };
            let timing = if v.flag(vr::ZERO_ORDER_HOLD) {
                ControlTiming::ZeroOrderHold
            } else {
                ControlTiming::Continuous
            };
            Some(DynamicConfig {
                plant,
                controller,
                timing,
            })
        } else {
            None
        };
        Ok(Config {
            model,
            params,
            trajectory,
            q0,
            dt: v.get(vr::DT),
            external_reference: v.flag(vr::EXTERNAL_REFERENCE),
            dynamics,
        })
    }
}

fn resolver_params(v: &Values, model: &UrvmModel, scheme: Scheme) -> ResolverParams {
    let mut p = ResolverParams::paper(model, scheme);
    read_resolver_params(v, &mut p);
    p
}

/// The resolver's parameters of the FMU's variables, written into `p` (in
/// place: no allocation).
fn read_resolver_params(v: &Values, p: &mut ResolverParams) {
    p.winv.copy_from_slice(&v.block::<N_DOF>(vr::WINV));
    p.kp = v.block(vr::KP);
    p.ks = v.block(vr::KS);
    p.lambda = v.get(vr::LAMBDA);
    p.rho_bar = v.get(vr::RHO_BAR);
}

fn disturbances(v: &Values) -> Disturbances {
    Disturbances {
        current: v.block(vr::CURRENT),
        vehicle_wrench: v.block(vr::F_EXT),
    }
}

/// The pilot's command as last read, extrapolated over time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Position command (m).
    pub position: [f64; 2],
    /// Velocity command (m/s).
    pub velocity: [f64; 2],
    /// Time it was read (s, relative).
    pub since: f64,
}

impl Command {
    fn read(v: &Values, now: f64) -> Command {
        let c: [f64; 4] = v.block(vr::CMD);
        Command {
            position: [c[0], c[1]],
            velocity: [c[2], c[3]],
            since: now,
        }
    }

    /// The reference at time `t`.
    pub fn sample(&self, t: f64) -> TaskSample {
        let dt = t - self.since;
        TaskSample {
            position: [
                self.position[0] + self.velocity[0] * dt,
                self.position[1] + self.velocity[1] * dt,
            ],
            velocity: self.velocity,
            acceleration: [0.0; 2],
        }
    }
}

/// What is integrated.
#[derive(Debug, Clone)]
pub enum Plant {
    /// Fig. 3, left only: `q = q_d`, integrated from the resolver's `q'`.
    Kinematic(Box<KinematicLoop>),
    /// Fig. 3: the kinematic loop, the controller and the plant.
    Dynamic(Box<DynamicLoop>),
}

impl Plant {
    fn kin(&self) -> &KinematicLoop {
        match self {
            Plant::Kinematic(lp) => lp,
            Plant::Dynamic(d) => &d.kin,
        }
    }

    fn kin_mut(&mut self) -> &mut KinematicLoop {
        match self {
            Plant::Kinematic(lp) => lp,
            Plant::Dynamic(d) => &mut d.kin,
        }
    }
}

/// The loop of Fig. 3 with the dynamics: the kinematic loop's reference over
/// each step is interpolated (cubic Hermite) and tracked by the computed-torque
/// controller on the plant. The arithmetic is that of
/// [`crate::closed_loop::ClosedLoop::step`] with an integrated reference, with
/// the kinematic loop advanced when the step is taken (rather than one step
/// ahead) and the rate at the step's end taken with [`Resolver::preview`], so
/// that a step may have any length.
#[derive(Debug, Clone)]
pub struct DynamicLoop {
    kin: KinematicLoop,
    controller: ComputedTorque,
    plant: crate::dynamics::Plant,
    timing: ControlTiming,
    q0: Vec<f64>,
    v0: Vec<f64>,
    q1: Vec<f64>,
    v1: Vec<f64>,
    qs: Vec<f64>,
    vs: Vec<f64>,
    acc: Vec<f64>,
    tau: Vec<f64>,
}

impl DynamicLoop {
    fn new(kin: KinematicLoop, cfg: &Config, d: &DynamicConfig) -> Result<Self> {
        let dynamics = UrvmDynamics::new(&cfg.model, d.plant.clone())?;
        let controller = ComputedTorque::new(&cfg.model, &d.plant, d.controller.clone())?;
        let plant = crate::dynamics::Plant::new(dynamics, &cfg.q0, &[0.0; N_DOF])?;
        let z = vec![0.0; N_DOF];
        Ok(DynamicLoop {
            kin,
            controller,
            plant,
            timing: d.timing,
            q0: z.clone(),
            v0: z.clone(),
            q1: z.clone(),
            v1: z.clone(),
            qs: z.clone(),
            vs: z.clone(),
            acc: z.clone(),
            tau: z,
        })
    }

    /// One step of `h` from `t` (the next step starts at `t_next`, `t + h` up to
    /// rounding): reference, control (Eq. 22), plant (Eq. 21).
    fn step<F: FnMut(f64) -> TaskSample>(
        &mut self,
        t: f64,
        t_next: f64,
        h: f64,
        dt: f64,
        mut reference: F,
        dist: &Disturbances,
    ) -> Result<()> {
        self.q0.copy_from_slice(self.kin.state());
        self.kin.step_from(t, h, &mut reference)?;
        self.v0.copy_from_slice(self.kin.qdot());
        self.q1.copy_from_slice(self.kin.state());
        let r1 = reference(t_next);
        self.kin
            .resolver_mut()
            .preview(&self.q1, &r1, dt, &mut self.v1)?;
        let DynamicLoop {
            plant,
            controller,
            timing,
            q0,
            v0,
            q1,
            v1,
            qs,
            vs,
            acc,
            tau,
            ..
        } = self;
        let interp = Interp {
            h,
            measured: false,
            q0,
            v0,
            q1,
            v1,
            v_prev: v0,
        };
        track(
            plant,
            controller,
            &interp,
            *timing,
            dist,
            tau,
            (qs, vs, acc),
        )?;
        check_finite("plant state", self.plant.q())
    }
}

/// The running model of one FMU instance.
#[derive(Debug, Clone)]
pub struct FmuModel {
    cfg: Config,
    plant: Plant,
    anchor: f64,
    k: u64,
    cmd: Command,
    dist: Disturbances,
    /// Scratch for [`FmuModel::retune`], so that a retune does not allocate.
    retuned: ResolverParams,
}

/// The dynamic loop's part of a saved state (besides the kinematic loop's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Plant configuration `q`.
    pub q: [f64; N_DOF],
    /// Plant velocity `q'`.
    pub qd: [f64; N_DOF],
    /// The plant's clock (s).
    pub time: f64,
    /// The actuator command of the last step.
    pub tau: [f64; N_DOF],
}

/// The model's part of a saved FMU state: with the parameters (in the value
/// store) it determines the continuation exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelState {
    /// Origin of the sub-step grid (s, relative).
    pub anchor: f64,
    /// Sub-steps since the anchor.
    pub k: u64,
    /// The pilot's command as last read.
    pub cmd: Command,
    /// The kinematic loop's state `q_d`.
    pub q: [f64; N_DOF],
    /// The kinematic loop's last commanded `q'_d`.
    pub qdot: [f64; N_DOF],
    /// The resolver's memory.
    pub memory: ResolverMemory,
    /// The plant, with `dynamics = true`.
    pub plant: Option<PlantState>,
}

impl FmuModel {
    /// The model at its initial state for the parameters and inputs in `v`.
    pub fn new(v: &Values) -> Result<FmuModel> {
        let cfg = Config::from_values(v)?;
        let resolver = Resolver::new(cfg.model.clone(), cfg.params.clone())?;
        let lp = KinematicLoop::new(
            resolver,
            cfg.trajectory.clone(),
            &cfg.q0,
            cfg.dt,
            Integrator::Rk4,
        )?;
        let plant = match &cfg.dynamics {
            Some(d) => Plant::Dynamic(Box::new(DynamicLoop::new(lp, &cfg, d)?)),
            None => Plant::Kinematic(Box::new(lp)),
        };
        Ok(FmuModel {
            retuned: cfg.params.clone(),
            cfg,
            plant,
            anchor: 0.0,
            k: 0,
            cmd: Command::read(v, 0.0),
            dist: disturbances(v),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Time since the start (s).
    pub fn time(&self) -> f64 {
        self.anchor + self.k as f64 * self.cfg.dt
    }

    /// Read the inputs from `v` now: the pilot's command and the external
    /// wrench.
    pub fn set_command(&mut self, v: &Values) {
        self.cmd = Command::read(v, self.time());
        self.dist = disturbances(v);
    }

    /// Apply the tunable parameters of `v` (gains, `lambda`, `rho_bar`, the
    /// current), keeping the resolver's memory.
    pub fn retune(&mut self, v: &Values) -> Result<()> {
        self.dist = disturbances(v);
        self.retuned.clone_from(&self.cfg.params);
        read_resolver_params(v, &mut self.retuned);
        if self.retuned == self.cfg.params {
            return Ok(());
        }
        self.plant
            .kin_mut()
            .resolver_mut()
            .set_params(&self.retuned)?;
        self.cfg.params.clone_from(&self.retuned);
        Ok(())
    }

    /// The end-effector reference at time `t`.
    pub fn reference(&self, t: f64) -> TaskSample {
        if self.cfg.external_reference {
            self.cmd.sample(t)
        } else {
            self.cfg.trajectory.sample(t)
        }
    }

    fn substep(&mut self, t: f64, t_next: f64, h: f64) -> Result<()> {
        let (traj, cmd, external) = (&self.cfg.trajectory, &self.cmd, self.cfg.external_reference);
        let reference = |s: f64| {
            if external {
                cmd.sample(s)
            } else {
                traj.sample(s)
            }
        };
        match &mut self.plant {
            Plant::Kinematic(lp) => lp.step_from(t, h, reference).map(|_| ()),
            Plant::Dynamic(d) => d.step(t, t_next, h, self.cfg.dt, reference, &self.dist),
        }
    }

    /// Advance by the communication step `h` (s), reading the inputs from `v`
    /// at its start. On error the state is that of the last completed
    /// sub-step.
    pub fn do_step(&mut self, v: &Values, h: f64) -> Result<()> {
        self.do_step_until(v, self.time() + h)
    }

    /// Advance to the time `target` (s, relative to the start; the host's
    /// communication point, so that the model lands on it exactly).
    pub fn do_step_until(&mut self, v: &Values, target: f64) -> Result<()> {
        self.set_command(v);
        let dt = self.cfg.dt;
        let eps = GRID_TOLERANCE * dt;
        loop {
            let next = self.anchor + (self.k + 1) as f64 * dt;
            if next > target + eps {
                break;
            }
            let t = self.time();
            self.substep(t, next, dt)?;
            self.k += 1;
        }
        let t = self.time();
        let rest = target - t;
        if rest > eps {
            self.substep(t, target, rest)?;
            self.anchor = target;
            self.k = 0;
        }
        Ok(())
    }

    /// State `q`: the plant's, or `q_d` without dynamics.
    pub fn state(&self) -> [f64; N_DOF] {
        match &self.plant {
            Plant::Kinematic(lp) => std::array::from_fn(|i| lp.state()[i]),
            Plant::Dynamic(d) => std::array::from_fn(|i| d.plant.q()[i]),
        }
    }

    /// The reference `q_d`.
    pub fn reference_state(&self) -> [f64; N_DOF] {
        std::array::from_fn(|i| self.plant.kin().state()[i])
    }

    /// Write the outputs at the current time into `v` (see the module docs).
    pub fn write_outputs(&mut self, v: &mut Values) -> Result<()> {
        let t = self.time();
        let r = self.reference(t);
        let q_ref = self.reference_state();
        let mut qdot_ref = [0.0; N_DOF];
        let dt = self.cfg.dt;
        let d = self
            .plant
            .kin_mut()
            .resolver_mut()
            .preview(&q_ref, &r, dt, &mut qdot_ref)?;
        let q = self.state();
        let mut qd = qdot_ref;
        let mut tau = [0.0; N_DOF];
        let (ee, ep) = match &mut self.plant {
            Plant::Kinematic(_) => (d.end_effector, d.ep),
            Plant::Dynamic(dl) => {
                qd = std::array::from_fn(|i| dl.plant.qd()[i]);
                tau.copy_from_slice(&dl.tau);
                let fk = self.cfg.model.forward_kinematics(&q);
                (fk, [r.position[0] - fk[0], r.position[1] - fk[1]])
            }
        };
        for i in 0..N_DOF {
            v.set(vr::Q + i as u32, q[i]);
            v.set(vr::QDOT + i as u32, qd[i]);
            v.set(vr::Q_REF + i as u32, q_ref[i]);
            v.set(vr::QDOT_REF + i as u32, qdot_ref[i]);
            v.set(vr::TAU + i as u32, tau[i]);
            v.set(vr::ERROR + i as u32, q_ref[i] - q[i]);
        }
        for (i, &x) in ee.iter().enumerate() {
            v.set(vr::EE + i as u32, x);
        }
        v.set(vr::EE_REF, r.position[0]);
        v.set(vr::EE_REF + 1, r.position[1]);
        v.set(vr::EE_ERROR, (ep[0] * ep[0] + ep[1] * ep[1]).sqrt());
        v.set(vr::RHO, d.rho);
        v.set(vr::K, d.k);
        v.set(vr::GAMMA, d.gamma);
        v.set(vr::RHO_DOT, d.rho_dot);
        v.set(vr::SIGMA_MIN, d.sigma_min);
        Ok(())
    }

    /// The dynamic state, for a saved FMU state.
    pub fn snapshot(&self) -> ModelState {
        let lp = self.plant.kin();
        ModelState {
            anchor: self.anchor,
            k: self.k,
            cmd: self.cmd,
            q: std::array::from_fn(|i| lp.state()[i]),
            qdot: std::array::from_fn(|i| lp.qdot()[i]),
            memory: lp.resolver().memory(),
            plant: match &self.plant {
                Plant::Kinematic(_) => None,
                Plant::Dynamic(d) => Some(PlantState {
                    q: std::array::from_fn(|i| d.plant.q()[i]),
                    qd: std::array::from_fn(|i| d.plant.qd()[i]),
                    time: d.plant.time(),
                    tau: std::array::from_fn(|i| d.tau[i]),
                }),
            },
        }
    }

    /// Continue from a saved dynamic state (the model must have been built from
    /// the same parameters).
    pub fn restore(&mut self, s: &ModelState) -> Result<()> {
        let lp = self.plant.kin_mut();
        lp.restore_state(&s.q, &s.qdot, 0)?;
        lp.resolver_mut().set_memory(s.memory);
        match (&mut self.plant, &s.plant) {
            (Plant::Kinematic(_), None) => {}
            (Plant::Dynamic(d), Some(p)) => {
                d.plant.set_state(&p.q, &p.qd)?;
                d.plant.set_time(p.time)?;
                d.tau.copy_from_slice(&p.tau);
            }
            _ => {
                return Err(Error::invalid(
                    "FMU state",
                    "it was saved with another setting of `dynamics`",
                ))
            }
        }
        self.anchor = s.anchor;
        self.k = s.k;
        self.cmd = s.cmd;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case_study::CaseStudy;
    use crate::fmi::variables::table;

    fn outputs_at_steps(scheme: Scheme, dynamics: bool, h: f64, steps: usize) -> Vec<Values> {
        let mut v = table().start_values();
        v.set(vr::SCHEME, scheme as u32 as f64);
        v.set(vr::DYNAMICS, f64::from(u8::from(dynamics)));
        let mut m = FmuModel::new(&v).unwrap();
        let mut out = Vec::new();
        m.write_outputs(&mut v).unwrap();
        out.push(v.clone());
        for _ in 0..steps {
            m.do_step(&v.clone(), h).unwrap();
            m.write_outputs(&mut v).unwrap();
            out.push(v.clone());
        }
        out
    }

    #[test]
    fn model_reproduces_the_cli_case_study_bit_for_bit() {
        for scheme in [Scheme::Dexterous, Scheme::DexterousStrict] {
            let h = CaseStudy {
                scheme,
                ..CaseStudy::default()
            }
            .run()
            .unwrap();
            // 0.01 s communication steps over the 1 ms grid, to 12 s.
            let out = outputs_at_steps(scheme, false, 0.01, 1200);
            let cols = [
                ("xv", vr::Q),
                ("q3", vr::Q + 5),
                ("dxv", vr::QDOT_REF),
                ("dq2", vr::QDOT_REF + 4),
                ("xe", vr::EE),
                ("xe_ref", vr::EE_REF),
                ("ee_err", vr::EE_ERROR),
                ("rho", vr::RHO),
                ("k", vr::K),
                ("gamma", vr::GAMMA),
                ("rho_dot", vr::RHO_DOT),
                ("sigma_min", vr::SIGMA_MIN),
            ];
            for (i, vals) in out.iter().enumerate() {
                let row = h.row(10 * i);
                for (name, r) in cols {
                    let j = h.index(name).unwrap();
                    assert_eq!(
                        row[j].to_bits(),
                        vals.get(r).to_bits(),
                        "{scheme}: {name} at row {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn dynamic_model_reproduces_the_cli_closed_loop_bit_for_bit() {
        for scheme in [Scheme::RobustTaskPriority, Scheme::DexterousStrict] {
            let cs = CaseStudy {
                scheme,
                ..CaseStudy::default()
            };
            let (h, _) = cs.run_dynamic().unwrap();
            let out = outputs_at_steps(scheme, true, 0.01, 1199);
            let cols = [
                ("xv_act", vr::Q),
                ("q2_act", vr::Q + 4),
                ("dyv_act", vr::QDOT + 1),
                ("dq3_act", vr::QDOT + 5),
                ("xv", vr::Q_REF),
                ("q3", vr::Q_REF + 5),
                ("dxv", vr::QDOT_REF),
                ("dq1", vr::QDOT_REF + 3),
                ("xe_act", vr::EE),
                ("ee_err_act", vr::EE_ERROR),
                ("rho", vr::RHO),
                ("gamma", vr::GAMMA),
            ];
            for (i, vals) in out.iter().enumerate() {
                let row = h.row(10 * i);
                for (name, r) in cols {
                    let j = h.index(name).unwrap();
                    assert_eq!(
                        row[j].to_bits(),
                        vals.get(r).to_bits(),
                        "{scheme}: {name} at row {i}: {} vs {}",
                        row[j],
                        vals.get(r)
                    );
                }
                for k in 0..N_DOF {
                    let e = vals.get(vr::Q_REF + k as u32) - vals.get(vr::Q + k as u32);
                    assert_eq!(vals.get(vr::ERROR + k as u32), e);
                }
            }
            // The actuator command now vs the CLI's at the start of the next
            // step: the same Eq. 22 up to the reference acceleration.
            // The actuator command of the last internal step (started 1 ms
            // before the communication point) is the CLI's of that step.
            for (i, vals) in out.iter().enumerate().skip(1) {
                let row = h.row(10 * i - 1);
                for (k, name) in ["tau_x", "tau_y", "tau_yaw", "tau1", "tau2", "tau3"]
                    .iter()
                    .enumerate()
                {
                    let j = h.index(name).unwrap();
                    assert_eq!(
                        row[j].to_bits(),
                        vals.get(vr::TAU + k as u32).to_bits(),
                        "{scheme}: {name} at {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn an_off_grid_communication_point_is_reached_exactly() {
        let v = table().start_values();
        let mut m = FmuModel::new(&v).unwrap();
        m.do_step(&v, 0.0125).unwrap();
        assert_eq!(m.time(), 0.0125);
        m.do_step(&v, 0.0005).unwrap();
        assert!((m.time() - 0.013).abs() < 1e-15);
        // On-grid from the new anchor on.
        m.do_step(&v, 0.002).unwrap();
        assert!((m.time() - 0.015).abs() < 1e-15);
    }

    #[test]
    fn snapshot_and_restore_continue_identically() {
        let mut v = table().start_values();
        let mut a = FmuModel::new(&v).unwrap();
        for _ in 0..300 {
            a.do_step(&v, 0.01).unwrap();
        }
        let s = a.snapshot();
        let mut b = FmuModel::new(&v).unwrap();
        b.restore(&s).unwrap();
        for _ in 0..100 {
            a.do_step(&v, 0.01).unwrap();
            b.do_step(&v, 0.01).unwrap();
        }
        assert_eq!(a.snapshot(), b.snapshot());
        let mut w = v.clone();
        a.write_outputs(&mut v).unwrap();
        b.write_outputs(&mut w).unwrap();
        assert_eq!(v, w);
    }

    #[test]
    fn pilot_command_is_tracked_with_and_without_dynamics() {
        for dynamics in [false, true] {
            let mut v = table().start_values();
            v.set(vr::EXTERNAL_REFERENCE, 1.0);
            v.set(vr::DYNAMICS, f64::from(u8::from(dynamics)));
            // The scheme whose reference is smooth enough for the torque loop
            // (the switch of `dexterous` as printed chatters, and its rate
            // steps saturate the actuators).
            v.set(vr::SCHEME, Scheme::DexterousStrict as u32 as f64);
            let mut m = FmuModel::new(&v).unwrap();
            let start: [f64; 2] = v.block(vr::CMD);
            // Move 0.5 m in x over 2 s (smooth: zero velocity at both ends), hold.
            let mut worst: f64 = 0.0;
            for i in 0..400 {
                let tau = (i as f64 * 0.01 / 2.0).min(1.0);
                let x = start[0] + 0.5 * tau * tau * (3.0 - 2.0 * tau);
                let vx = 0.5 * 6.0 * tau * (1.0 - tau) / 2.0;
                v.set(vr::CMD, x);
                v.set(vr::CMD + 2, vx);
                m.do_step(&v, 0.01).unwrap();
                let mut w = v.clone();
                m.write_outputs(&mut w).unwrap();
                worst = worst.max(w.get(vr::EE_ERROR));
            }
            m.write_outputs(&mut v).unwrap();
            // The command is sampled every 10 ms: its velocity steps at the
            // communication points, which the kinematic loop follows at once
            // and the plant (2.6 t, limited thrust) within millimetres.
            let bound = if dynamics { 1e-2 } else { 1e-3 };
            assert!(worst < bound, "dynamics {dynamics}: error {worst}");
            assert!(
                (v.get(vr::EE) - (start[0] + 0.5)).abs() < 1e-6,
                "dynamics {dynamics}"
            );
            assert!(
                (v.get(vr::EE + 1) - start[1]).abs() < 1e-6,
                "dynamics {dynamics}"
            );
        }
    }
}
