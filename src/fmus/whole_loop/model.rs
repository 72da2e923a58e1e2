//! The running whole-loop model of one `urvm.fmu` instance ([`LoopModel`]):
//! it knows its variable table's value references ([`Layout`]) but nothing of
//! C, of the state machine or of logging.
//!
//! # What is simulated
//! The loop of Fig. 3. The kinematic loop (left): the redundancy resolution
//! ([`Resolver`]) integrated by [`KinematicSimulation`] (RK4) at the internal step
//! `dt` gives the joint-space reference `(q_d, q'_d)`. With `dynamics = true`
//! (right) the library's [`PlantLoop`] runs: the vehicle's controller
//! ([`crate::planar::ControlLoop`]: the resolver's reference and computed
//! torque, Eq. 22) drives the URVM plant (Eq. 21) along it, as
//! [`crate::planar::closed_loop::ClosedLoop`] does with an integrated reference: over
//! each step the reference is the cubic Hermite between `(q_d, q'_d)` at its
//! ends, whose second derivative is `q''_d`, and Eq. 22 is evaluated at every
//! RK4 stage of the plant (or once per step with `control.zero_order_hold`).
//! The saved state holds the controller's memory in the library's layout
//! ([`crate::control_loop::torque_memory`]) or, without dynamics, the
//! resolver's memory in its section's layout
//! ([`crate::control_loop::kinematic_memory::save_resolver_memory`]).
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
//! (`urvm simulate --dynamics` for `dynamics = true`). A communication step of
//! more than [`MAX_SUBSTEPS`] internal steps is refused (bounded work per
//! `fmi2DoStep`; split it).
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
//! records; zero before the first step. The end-effector error is
//! `|e|` computed without overflow.

use crate::control_loop::kinematic_memory::{
    parse_resolver_memory, resolver_memory_len, save_resolver_memory,
};
use crate::control_loop::{
    ControlLoopConfig, Integrator, Interpolation, ReferenceSource, StepTimes,
};
use crate::error::{Error, Result};
use crate::fmi::model::{put_f64, put_f64s, Model, StateReader};
use crate::fmi::variables::Values;
use crate::fmus::resolver_block::retune_resolver;
use crate::planar::closed_loop::ControlTiming;
use crate::planar::control::{ComputedTorqueConfig, Gains};
use crate::planar::dynamics::{Disturbances, DynamicsParams, ModelScale};
use crate::planar::plant_loop::{task_error_norm, PlantLoop};
use crate::planar::simulation::KinematicSimulation;
use crate::planar::PlanarModel;
use crate::planar::{TaskSample, Trajectory};
use crate::resolver::{Resolver, ResolverParams};

use super::super::scheme_of;
use super::Layout;

/// Relative tolerance (in units of `dt`) within which a communication point is
/// taken to lie on the internal step grid.
pub const GRID_TOLERANCE: f64 = 1e-9;

/// Largest number of internal steps of one communication step.
pub const MAX_SUBSTEPS: f64 = 1e6;

/// Largest time (s) in a restored model state: the anchor of the
/// communication grid, the plant's time and the step count times `dt`. No run
/// reaches it (at `MAX_SUBSTEPS` internal steps per communication step of at
/// most 1 ms, 1e9 s is 1e12 steps); a forged time beyond it is refused. The
/// other numbers of a state (configurations, rates, torques, the controller's
/// memory) are refused only when they are not finite: the model reaches any
/// finite value (a blow-up in the Error state included), and a state it saved
/// must restore bit for bit.
pub const TIME_BOUND: f64 = 1e9;

/// Everything the parameters determine, read from the value store.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Geometry.
    pub model: PlanarModel,
    /// Resolver parameters.
    pub params: ResolverParams<[f64; 3]>,
    /// End-effector trajectory (time relative to the start time).
    pub trajectory: Trajectory,
    /// Initial state.
    pub q0: Vec<f64>,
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
    /// Read and validate the parameters (every value has passed the table's
    /// checks: `n_waypoints` is in range).
    pub fn from_values(l: &Layout, v: &Values) -> Result<Config> {
        let model = PlanarModel::new(v.get(l.r), v.slice(l.link, l.n_links))?;
        let params = resolver_params(l, v, &model);
        params.validate(model.n_dof())?;
        let n = (v.get(l.n_waypoints).clamp(1.0, super::MAX_WAYPOINTS as f64)) as usize;
        let waypoints: Vec<[f64; 2]> = (0..n).map(|i| v.block(l.waypoint + 2 * i as u32)).collect();
        let durations = v.slice(l.duration, n - 1);
        let trajectory = Trajectory::new(&waypoints, durations)?;
        if !trajectory.duration().is_finite() {
            return Err(Error::invalid(
                "trajectory.duration",
                "the total duration is not finite",
            ));
        }
        let q0 = v.slice(l.q0, l.n_dof).to_vec();
        model.check_state(&q0)?;
        let dynamics = if v.flag(l.dynamics) {
            let mut plant = DynamicsParams::for_model(&model);
            plant.vehicle.mass = v.get(l.vehicle_mass);
            plant.vehicle.yaw_inertia = v.get(l.vehicle_yaw_inertia);
            plant.fluid_density = v.get(l.fluid_density);
            let controller = ComputedTorqueConfig {
                gains: Gains::Uniform {
                    kc: v.get(l.kc),
                    kv: v.get(l.kv),
                },
                model_scale: ModelScale::uniform(1.0 + v.get(l.model_error)),
                saturate: v.flag(l.saturate),
                ..ComputedTorqueConfig::default()
            };
            let timing = if v.flag(l.zero_order_hold) {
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
            dt: v.get(l.dt),
            external_reference: v.flag(l.external_reference),
            dynamics,
        })
    }
}

fn resolver_params(l: &Layout, v: &Values, model: &PlanarModel) -> ResolverParams<[f64; 3]> {
    let mut p = ResolverParams::paper(model, scheme_of(v.get(l.scheme)));
    read_resolver_params(l, v, &mut p);
    p
}

/// The resolver's parameters of the FMU's variables, written into `p` (in
/// place: no allocation).
fn read_resolver_params(l: &Layout, v: &Values, p: &mut ResolverParams<[f64; 3]>) {
    l.resolver.read(v, p);
}

fn disturbances(l: &Layout, v: &Values) -> Disturbances {
    Disturbances {
        current: v.block(l.current),
        vehicle_wrench: v.block(l.f_ext),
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
    fn read(l: &Layout, v: &Values, now: f64) -> Command {
        let c: [f64; 4] = v.block(l.cmd);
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
enum Plant {
    /// Fig. 3, left only: `q = q_d`, integrated from the resolver's `q'`.
    Kinematic(Box<KinematicSimulation>),
    /// Fig. 3: the vehicle's controller (an integrated, Hermite-interpolated
    /// reference, whose rate at a step's end is previewed with the internal
    /// step `dt`, so that a step may have any length) and the plant.
    Dynamic(Box<PlantLoop>),
}

impl Plant {
    fn resolver_mut(&mut self) -> &mut Resolver<PlanarModel> {
        match self {
            Plant::Kinematic(lp) => lp.resolver_mut(),
            Plant::Dynamic(d) => d.control_loop_mut().resolver_mut(),
        }
    }

    /// The reference `q_d` now (the initial state before the first step).
    fn reference_state(&self) -> &[f64] {
        match self {
            Plant::Kinematic(lp) => lp.state(),
            Plant::Dynamic(d) => d.reference_now(),
        }
    }
}

/// The dynamic loop of the FMU's settings.
fn plant_loop(
    resolver: Resolver<PlanarModel>,
    cfg: &Config,
    d: &DynamicConfig,
) -> Result<PlantLoop> {
    let control = ControlLoopConfig {
        reference: ReferenceSource::Integrated,
        interpolation: Interpolation::Hermite,
        integrator: Integrator::Rk4,
    };
    PlantLoop::new(
        resolver,
        &cfg.q0,
        &d.plant,
        d.controller.clone(),
        control,
        d.timing,
    )
}

/// The running model of one `urvm.fmu` instance.
#[derive(Debug, Clone)]
pub struct LoopModel {
    layout: Layout,
    cfg: Config,
    plant: Plant,
    anchor: f64,
    k: u64,
    cmd: Command,
    dist: Disturbances,
    /// Scratch for [`Model::retune`], so that a retune does not allocate.
    retuned: ResolverParams<[f64; 3]>,
    /// Scratch for the outputs, so that writing them does not allocate.
    out: [Vec<f64>; 5],
}

impl LoopModel {
    /// The model at its initial state for the parameters and inputs in `v`.
    pub fn new(layout: Layout, v: &Values) -> Result<LoopModel> {
        let cfg = Config::from_values(&layout, v)?;
        let resolver = Resolver::new(cfg.model.clone(), cfg.params.clone())?;
        let plant = match &cfg.dynamics {
            Some(d) => Plant::Dynamic(Box::new(plant_loop(resolver, &cfg, d)?)),
            None => Plant::Kinematic(Box::new(KinematicSimulation::new(
                resolver,
                cfg.trajectory.clone(),
                &cfg.q0,
                cfg.dt,
                Integrator::Rk4,
            )?)),
        };
        let z = vec![0.0; layout.n_dof];
        Ok(LoopModel {
            retuned: cfg.params.clone(),
            cfg,
            plant,
            anchor: 0.0,
            k: 0,
            cmd: Command::read(&layout, v, 0.0),
            dist: disturbances(&layout, v),
            out: [z.clone(), z.clone(), z.clone(), z.clone(), z],
            layout,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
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
            Plant::Dynamic(d) => {
                let times = StepTimes {
                    t,
                    h,
                    t_next,
                    h_next: self.cfg.dt,
                };
                d.step(times, reference, &self.dist).map(|_| ())
            }
        }
    }

    /// State `q`: the plant's, or `q_d` without dynamics.
    pub fn state(&self) -> &[f64] {
        match &self.plant {
            Plant::Kinematic(lp) => lp.state(),
            Plant::Dynamic(d) => d.plant().q(),
        }
    }
}

impl Model for LoopModel {
    fn time(&self) -> f64 {
        self.anchor + self.k as f64 * self.cfg.dt
    }

    fn check_step(&self, target: f64) -> std::result::Result<(), String> {
        let steps = (target - self.time()) / self.cfg.dt;
        if steps.is_finite() && steps <= MAX_SUBSTEPS {
            Ok(())
        } else {
            Err(format!(
                "it takes {steps:e} internal steps of dt = {} s, more than {MAX_SUBSTEPS:e} per communication step (split it)",
                self.cfg.dt
            ))
        }
    }

    fn set_inputs(&mut self, v: &Values) {
        self.cmd = Command::read(&self.layout, v, self.time());
        self.dist = disturbances(&self.layout, v);
    }

    fn retune(&mut self, v: &Values) -> Result<()> {
        self.dist = disturbances(&self.layout, v);
        let (layout, plant) = (&self.layout, &mut self.plant);
        retune_resolver(
            &mut self.cfg.params,
            &mut self.retuned,
            |p| read_resolver_params(layout, v, p),
            |p| plant.resolver_mut().set_params(p),
        )
    }

    fn do_step(&mut self, v: &Values, target: f64) -> Result<()> {
        self.set_inputs(v);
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

    fn write_outputs(&mut self, v: &mut Values) -> Result<()> {
        let l = self.layout;
        let t = self.time();
        let r = self.reference(t);
        let [q_ref, qdot_ref, qd, tau, error] = &mut self.out;
        q_ref.copy_from_slice(self.plant.reference_state());
        let dt = self.cfg.dt;
        let d = self.plant.resolver_mut().preview(q_ref, &r, dt, qdot_ref)?;
        let (q, ee, ee_error) = match &self.plant {
            Plant::Kinematic(lp) => {
                qd.copy_from_slice(qdot_ref);
                tau.fill(0.0);
                // The state is the reference itself.
                error.fill(0.0);
                let ee = [d.end_effector[0], d.end_effector[1], d.end_effector[2]];
                (lp.state(), ee, task_error_norm(&[d.ep[0], d.ep[1]]))
            }
            Plant::Dynamic(dl) => {
                qd.copy_from_slice(dl.plant().qd());
                tau.copy_from_slice(dl.tau());
                dl.tracking_error(error);
                let (ee, ee_error) = dl.end_effector_error(&r);
                (dl.plant().q(), ee, ee_error)
            }
        };
        for i in 0..l.n_dof {
            let o = i as u32;
            v.set(l.q + o, q[i]);
            v.set(l.qdot + o, qd[i]);
            v.set(l.q_ref + o, q_ref[i]);
            v.set(l.qdot_ref + o, qdot_ref[i]);
            v.set(l.tau + o, tau[i]);
            v.set(l.error + o, error[i]);
        }
        for (i, &x) in ee.iter().enumerate() {
            v.set(l.ee + i as u32, x);
        }
        v.set(l.ee_ref, r.position[0]);
        v.set(l.ee_ref + 1, r.position[1]);
        v.set(l.ee_error, ee_error);
        v.set(l.rho, d.rho);
        v.set(l.k, d.k);
        v.set(l.gamma, d.gamma);
        v.set(l.rho_dot, d.rho_dot);
        v.set(l.sigma_min, d.sigma_min);
        Ok(())
    }

    fn save_state(&self, b: &mut Vec<u8>) {
        put_f64(b, self.anchor);
        b.extend_from_slice(&self.k.to_le_bytes());
        let c = &self.cmd;
        put_f64s(
            b,
            &[
                c.position[0],
                c.position[1],
                c.velocity[0],
                c.velocity[1],
                c.since,
            ],
        );
        match &self.plant {
            Plant::Kinematic(lp) => {
                put_f64s(b, lp.state());
                put_f64s(b, lp.qdot());
                let mut m = [0.0; resolver_memory_len::<[f64; 3]>()];
                save_resolver_memory(&lp.resolver().memory(), &mut m)
                    .expect("a buffer of resolver_memory_len");
                put_f64s(b, &m);
            }
            Plant::Dynamic(d) => {
                let control = d.control_loop();
                let mut m = vec![0.0; control.memory_len()];
                control.save_memory(&mut m).expect("a buffer of memory_len");
                put_f64s(b, &m);
                put_f64s(b, d.plant().q());
                put_f64s(b, d.plant().qd());
                put_f64(b, d.plant().time());
                put_f64s(b, d.tau());
            }
        }
    }

    fn restore_state(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let n = self.layout.n_dof;
        let mut r = StateReader::new(bytes);
        let anchor = time(&mut r, "anchor")?;
        let k = r.u64()?;
        if k as f64 * self.cfg.dt > TIME_BOUND {
            return Err(format!("step count {k} in the model state is out of range"));
        }
        let mut c = [0.0; 5];
        many(&mut r, "command", &mut c)?;
        match &mut self.plant {
            Plant::Kinematic(lp) => {
                let (mut q, mut qdot) = (vec![0.0; n], vec![0.0; n]);
                many(&mut r, "q_d", &mut q)?;
                many(&mut r, "q'_d", &mut qdot)?;
                let mut m = [0.0; resolver_memory_len::<[f64; 3]>()];
                many(&mut r, "resolver memory", &mut m)?;
                r.finish()?;
                let memory = parse_resolver_memory(&m).map_err(|e| e.to_string())?;
                lp.restore_state(&q, &qdot, 0).map_err(|e| e.to_string())?;
                lp.resolver_mut().set_memory(memory);
            }
            Plant::Dynamic(d) => {
                let mut m = vec![0.0; d.control_loop().memory_len()];
                many(&mut r, "controller memory", &mut m)?;
                let (mut q, mut qd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                many(&mut r, "plant q", &mut q)?;
                many(&mut r, "plant q'", &mut qd)?;
                let time = time(&mut r, "plant time")?;
                many(&mut r, "tau", &mut tau)?;
                r.finish()?;
                d.restore(&m, &q, &qd, time, &tau)
                    .map_err(|e| e.to_string())?;
            }
        }
        self.anchor = anchor;
        self.k = k;
        self.cmd = Command {
            position: [c[0], c[1]],
            velocity: [c[2], c[3]],
            since: c[4],
        };
        Ok(())
    }

    fn initialized_message(&self) -> String {
        let c = &self.cfg;
        let src = if c.external_reference {
            "the pilot's command inputs cmd.*".to_string()
        } else {
            format!(
                "the trajectory ({} waypoints, {} s)",
                c.trajectory.waypoints().len(),
                c.trajectory.duration()
            )
        };
        format!(
            "initialized: scheme {}, reference from {src}, internal step {} s",
            c.params.scheme, c.dt
        )
    }

    fn events(&self, before: &Values, after: &Values, t: f64, log: &mut dyn FnMut(&str)) {
        let l = &self.layout;
        let (k0, k) = (before.get(l.k), after.get(l.k));
        if (k > 0.0) != (k0 > 0.0) {
            let (rho, bar) = (after.get(l.rho), after.get(l.resolver.rho_bar));
            let msg = if k > 0.0 {
                format!(
                    "t = {t:.6} s: rho = {rho:.6} fell below rho_bar = {bar}: the singularity avoidance is active (k > 0)"
                )
            } else {
                format!("t = {t:.6} s: rho = {rho:.6} is back above rho_bar = {bar} (k = 0)")
            };
            log(&msg);
        }
    }
}

/// The next number of a saved state, a time: finite and within
/// [`TIME_BOUND`].
fn time(r: &mut StateReader, what: &str) -> std::result::Result<f64, String> {
    let x = r.finite(what)?;
    if x.abs() <= TIME_BOUND {
        Ok(x)
    } else {
        Err(format!(
            "{what} = {x:e} s in the model state is beyond {TIME_BOUND:e} s"
        ))
    }
}

/// Fill `out` with the next numbers of a saved state, each finite.
fn many(r: &mut StateReader, what: &str, out: &mut [f64]) -> std::result::Result<(), String> {
    for x in out.iter_mut() {
        *x = r.finite(what)?;
    }
    Ok(())
}

/// The model's part of `documentation/index.html`.
pub fn documentation(n_links: usize) -> String {
    let schemes: String = crate::resolver::Scheme::ALL
        .iter()
        .map(|s| {
            format!(
                "<li><code>{}</code>: {}</li>\n",
                s.name(),
                s.description().replace('&', "&amp;").replace('<', "&lt;")
            )
        })
        .collect();
    format!(
        r#"<p>A planar underwater remote vehicle (surge, sway, yaw) carrying a {n_links}-link arm, whose end-effector follows a
reference while the vehicle holds station and the arm keeps away from its singular (stretched-out) configurations:
the dexterous task-priority redundancy resolution of <em>Dexterous task-priority based redundancy resolution for
underwater manipulator systems</em> (CSME 2007) and its baselines.</p>
{body}"#,
        body = include_str!("documentation.html").replace("{schemes}", &schemes)
    )
}
