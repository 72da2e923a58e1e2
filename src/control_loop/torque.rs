//! The vehicle's controller of Fig. 3 as one type, for any model: the
//! redundancy resolution ("RR", [`Resolver`]) turns the pilot's end-effector
//! command into the reference `(x_d, zeta_d, zeta_d')`, and the model's
//! computed-torque law ("MC", Eq. 22, a [`TorqueLaw`]) turns the reference
//! and the measured state into the actuator command `tau`, clipped to the
//! actuator limits and flagged. The planar instance is
//! [`crate::planar::ControlLoop`].
//!
//! # One tick ([`TorqueControlLoop::tick`])
//! At the sample time `t_k`, with the sample time `h` the caller runs at, the
//! measured state `(x, v)` (configuration and generalised velocity) and the
//! pilot's command:
//! 1. the reference state: with [`ReferenceSource::Integrated`] (default) the
//!    loop's own `x_d(t_k)`, set to the measured `x` on the first tick after
//!    construction or [`TorqueControlLoop::reset`] (or when the caller asks
//!    for it); with [`ReferenceSource::Measured`] the measured `x` at every
//!    tick;
//! 2. [`Resolver::begin_step`] at `x_d(t_k)` (switch and station reference
//!    latched), `zeta_d(t_k)` = the resolver's rate there (Eqs. 16, 19, ...);
//! 3. `zeta_d'(t_k) = (zeta_d(t_k) - zeta_d(t_k-1)) / h`, the backward
//!    difference (0 at the first tick) with
//!    [`Interpolation::BackwardDifference`] (default), or the second
//!    derivative of the cubic Hermite between the ends of the step with
//!    [`Interpolation::Hermite`] (a simulation that knows the command one step
//!    ahead);
//! 4. the law's Eq. 22 at the measured state with the reference lifted to the
//!    generalised velocity ([`TorqueLaw::lift`]), clipped;
//! 5. `x_d(t_k+1)` by the integrator over `h` ([`Integrator::Euler`] by
//!    default: `x_d(t_k+1) = x_d(t_k) + h T(x_d) zeta_d(t_k)`, normalised).
//!
//! A tick does not allocate.
//!
//! # Transactional
//! A tick that returns `Err` (a bad `h`, a non-finite input, a numerical
//! failure of the resolver or a non-finite command) leaves the loop bitwise as
//! it was: the resolver's memory and the reference state are rolled back and
//! the outputs are those of the last successful tick.
//!
//! # Memory
//! [`TorqueControlLoop::save_memory`] writes everything a tick reads or a
//! getter returns (the resolver's [`crate::resolver::ResolverMemory`], the
//! reference state, the last tick's outputs) into
//! [`TorqueControlLoop::memory_len`] `f64`s (layout in
//! [`super::torque_memory`]); [`TorqueControlLoop::restore_memory`] checks
//! such a buffer (layout tag, flags, finiteness) and refuses anything a loop
//! could not have written, without changing the loop. The parameters
//! (resolver, gains, model estimate) are not memory: restore into a loop
//! built with the same ones.
//!
//! # In a simulation
//! A simulated loop (the planar [`crate::planar::closed_loop::ClosedLoop`])
//! drives the same type: with [`TorqueControlLoop::advance`] it asks for the
//! reference over a step (the resolver integrated over the stages of the
//! step, the command sampled at the stage times) and evaluates Eq. 22 at
//! every stage of the plant's RK4 step, or it ticks the loop once per sample
//! period on the sampled plant state.

use super::interpolation::{start_acceleration, Interp, Interpolation, StepTimes};
use super::kinematic_memory::StationMemory;
use super::torque_law::TorqueLaw;
use super::torque_memory::{self, CommandRecord, Dims, Scalars};
use super::{Integrator, ReferenceGenerator, ReferenceSource, StepInfo};
use crate::error::{check_finite, check_len, Error, Result};
use crate::resolver::{Diagnostics, Resolver};

/// Settings of a [`TorqueControlLoop`]; the default is the deployable
/// controller: integrated reference, backward-difference acceleration,
/// explicit Euler.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlLoopConfig {
    /// Where `x_d` comes from.
    pub reference: ReferenceSource,
    /// The reference within a step.
    pub interpolation: Interpolation,
    /// Integrator of `x_d` over a step (the resolver's rate is evaluated at
    /// its stages, with the command sampled at the stage times).
    pub integrator: Integrator,
}

impl Default for ControlLoopConfig {
    fn default() -> Self {
        ControlLoopConfig {
            reference: ReferenceSource::Integrated,
            interpolation: Interpolation::BackwardDifference,
            integrator: Integrator::Euler,
        }
    }
}

impl ControlLoopConfig {
    /// Refuse the combinations that do not exist (a Hermite reference needs
    /// the integrated state at the step's end).
    pub fn validate(&self) -> Result<()> {
        if self.interpolation == Interpolation::Hermite
            && self.reference == ReferenceSource::Measured
        {
            return Err(Error::invalid(
                "interpolation",
                "a Hermite reference needs an integrated reference source",
            ));
        }
        Ok(())
    }
}

/// What one tick decided (the vectors are read from the loop's getters);
/// `F` is the law's [`TorqueLaw::Saturation`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tick<F> {
    /// The resolver's diagnostics at `x_d(t_k)`.
    pub diagnostics: Diagnostics,
    /// Channels of `tau` clipped by the actuator limits.
    pub saturation: F,
}

/// One step's reference and outputs (double-buffered, so that a failed tick
/// changes nothing).
#[derive(Debug, Clone)]
struct Frame<R, F> {
    /// `x_d(t_k)`.
    q0: Vec<f64>,
    /// `zeta_d(t_k)`.
    v0: Vec<f64>,
    /// `zeta_d(t_k-1)` (`= v0` at the first tick).
    v_prev: Vec<f64>,
    /// `x_d(t_k + h)` and the previewed `zeta_d(t_k + h)` (Hermite only).
    q1: Vec<f64>,
    v1: Vec<f64>,
    /// `zeta_d'(t_k)`.
    acc: Vec<f64>,
    /// The command, its value before saturation, and the commanded
    /// acceleration of Eq. 22.
    tau: Vec<f64>,
    demand: Vec<f64>,
    accel: Vec<f64>,
    h: f64,
    saturation: F,
    info: StepInfo<R>,
}

impl<R: Default, F: Default> Frame<R, F> {
    fn new(lens: [usize; 9]) -> Self {
        let z = |i: usize| vec![0.0; lens[i]];
        Frame {
            q0: z(0),
            v0: z(1),
            v_prev: z(2),
            q1: z(3),
            v1: z(4),
            acc: z(5),
            tau: z(6),
            demand: z(7),
            accel: z(8),
            h: 0.0,
            saturation: F::default(),
            info: StepInfo::default(),
        }
    }

    fn clear(&mut self) {
        for v in self.vectors_mut() {
            v.fill(0.0);
        }
        self.h = 0.0;
        self.saturation = F::default();
        self.info = StepInfo::default();
    }

    /// The reference over this frame's step.
    fn interp(&self, interpolation: Interpolation) -> Interp<'_> {
        Interp {
            h: self.h,
            measured: interpolation == Interpolation::BackwardDifference,
            q0: &self.q0,
            v0: &self.v0,
            q1: &self.q1,
            v1: &self.v1,
            v_prev: &self.v_prev,
        }
    }

    fn vectors(&self) -> [&[f64]; 9] {
        [
            &self.q0,
            &self.v0,
            &self.v_prev,
            &self.q1,
            &self.v1,
            &self.acc,
            &self.tau,
            &self.demand,
            &self.accel,
        ]
    }

    fn vectors_mut(&mut self) -> [&mut Vec<f64>; 9] {
        [
            &mut self.q0,
            &mut self.v0,
            &mut self.v_prev,
            &mut self.q1,
            &mut self.v1,
            &mut self.acc,
            &mut self.tau,
            &mut self.demand,
            &mut self.accel,
        ]
    }
}

/// The vehicle's controller (Fig. 3: "RR" and "MC") of the model `M` with the
/// law `L`: see the module docs. [`TorqueControlLoop::tick`] and
/// [`TorqueControlLoop::advance`] do not allocate.
#[derive(Debug, Clone)]
pub struct TorqueControlLoop<M: CommandRecord, L: TorqueLaw<M>> {
    /// The resolver and its integrated reference `x_d`.
    reference: ReferenceGenerator<M>,
    law: L,
    config: ControlLoopConfig,
    dims: Dims,
    cur: Frame<M::Reference, L::Saturation>,
    next: Frame<M::Reference, L::Saturation>,
    /// The reference's velocity and acceleration lifted to the generalised
    /// velocity (unused where [`TorqueLaw::lift`] is the identity).
    lifted_v: Vec<f64>,
    lifted_a: Vec<f64>,
}

impl<M: CommandRecord, L: TorqueLaw<M>> TorqueControlLoop<M, L>
where
    M::Station: StationMemory,
{
    /// A loop of `resolver` and the law `law` (for the same model) with
    /// `config`.
    pub fn new(resolver: Resolver<M>, law: L, config: ControlLoopConfig) -> Result<Self> {
        config.validate()?;
        let model = resolver.model();
        law.check_model(model)?;
        let dims = Dims {
            n_coords: model.n_coords(),
            n_dof: model.n_dof(),
            n_velocity: law.n_velocity(),
            n_outputs: law.n_outputs(),
            n_demand: law.n_demand(),
            task_rows: model.task_rows(),
            n_vehicle: model.n_vehicle(),
            limits: model.has_limits(),
        };
        if config.interpolation == Interpolation::Hermite && dims.n_coords != dims.n_dof {
            return Err(Error::invalid(
                "interpolation",
                "a Hermite reference needs a configuration whose rate is its velocity",
            ));
        }
        Ok(TorqueControlLoop {
            reference: ReferenceGenerator::new(resolver, config.integrator),
            law,
            config,
            cur: Frame::new(dims.frame()),
            next: Frame::new(dims.frame()),
            lifted_v: vec![0.0; dims.n_velocity],
            lifted_a: vec![0.0; dims.n_velocity],
            dims,
        })
    }

    /// The settings.
    pub fn config(&self) -> &ControlLoopConfig {
        &self.config
    }

    /// Number of velocity coordinates `n_dof` (the resolver's `zeta`).
    pub fn n_dof(&self) -> usize {
        self.dims.n_dof
    }

    /// Length of a configuration (`x`, `x_d`).
    pub fn n_coords(&self) -> usize {
        self.dims.n_coords
    }

    /// Length of the measured generalised velocity `v`.
    pub fn n_velocity(&self) -> usize {
        self.dims.n_velocity
    }

    /// The resolver.
    pub fn resolver(&self) -> &Resolver<M> {
        self.reference.resolver()
    }

    /// The resolver, mutably (a retune with [`Resolver::set_params`], or a
    /// [`Resolver::preview`]).
    pub fn resolver_mut(&mut self) -> &mut Resolver<M> {
        self.reference.resolver_mut()
    }

    /// The reference generator (the resolver and the integrated `x_d`).
    pub fn generator(&self) -> &ReferenceGenerator<M> {
        &self.reference
    }

    /// The control law.
    pub fn controller(&self) -> &L {
        &self.law
    }

    /// The control law, mutably (e.g. a new disturbance estimate).
    pub fn controller_mut(&mut self) -> &mut L {
        &mut self.law
    }

    /// Forget everything: the next tick starts again from its measurement,
    /// with `zeta_d' = 0`, and the resolver's memory is cleared; the outputs
    /// are zero.
    pub fn reset(&mut self) {
        self.reference.reset();
        self.cur.clear();
        self.next.clear();
    }

    /// Whether the loop has a reference state (a tick since construction or
    /// [`TorqueControlLoop::reset`]).
    pub fn has_reference(&self) -> bool {
        self.reference.is_primed()
    }

    /// `x_d(t_k)` of the last tick: the reference that
    /// [`TorqueControlLoop::tau`] tracks.
    pub fn q_d(&self) -> &[f64] {
        &self.cur.q0
    }

    /// `zeta_d(t_k)` of the last tick.
    pub fn qd_d(&self) -> &[f64] {
        &self.cur.v0
    }

    /// `zeta_d'(t_k)` of the last tick.
    pub fn qdd_d(&self) -> &[f64] {
        &self.cur.acc
    }

    /// The reference state the next tick starts from (`x_d(t_k+1)`,
    /// integrated).
    pub fn integrated_reference(&self) -> &[f64] {
        self.reference.state()
    }

    /// The actuator command of the last tick (the law's channels), clipped
    /// if configured.
    pub fn tau(&self) -> &[f64] {
        &self.cur.tau
    }

    /// The command of the last tick before saturation.
    pub fn demand(&self) -> &[f64] {
        &self.cur.demand
    }

    /// The commanded acceleration of the last tick,
    /// `v_d' + K_v (v_d - v) + K_p e`.
    pub fn commanded_acceleration(&self) -> &[f64] {
        &self.cur.accel
    }

    /// The channels the last tick clipped.
    pub fn saturation(&self) -> L::Saturation {
        self.cur.saturation
    }

    /// The resolver's diagnostics of the last tick (or step).
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.cur.info.diagnostics
    }

    /// The resolver's step information of the last tick (or step).
    pub fn last_step(&self) -> &StepInfo<M::Reference> {
        &self.cur.info
    }

    /// The command of the last tick (or the end-effector reference at the
    /// start of the last step).
    pub fn command(&self) -> &M::Reference {
        &self.cur.info.reference
    }

    /// One control tick at the measured state `(q, qd)` (configuration and
    /// generalised velocity) with the pilot's `command` (held over the tick),
    /// for a sample time `h` (s): see the module docs. `reset_reference` sets
    /// `x_d` to the measured `q` first (as the first tick does). The tick's
    /// time is 0 ([`TorqueControlLoop::tick_at`] with `t = 0`). On error
    /// nothing changes.
    pub fn tick(
        &mut self,
        q: &[f64],
        qd: &[f64],
        command: &M::Reference,
        h: f64,
        reset_reference: bool,
    ) -> Result<Tick<L::Saturation>> {
        self.tick_at(0.0, q, qd, command, h, reset_reference)
    }

    /// [`TorqueControlLoop::tick`] at the time `t` (s): the time of the
    /// step's record and the one the law evaluates its environment at.
    pub fn tick_at(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        command: &M::Reference,
        h: f64,
        reset_reference: bool,
    ) -> Result<Tick<L::Saturation>> {
        M::check_reference(command)?;
        let cmd = *command;
        self.tick_sampled(t, q, qd, h, reset_reference, |_| cmd)
    }

    /// [`TorqueControlLoop::tick_at`] with the pilot's command sampled by
    /// `reference(s)` at the integrator's stage times `s` in `[t, t + h]`
    /// (a command known over the tick, e.g. a planned trajectory), instead
    /// of held.
    pub fn tick_sampled<F: FnMut(f64) -> M::Reference>(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        h: f64,
        reset_reference: bool,
        reference: F,
    ) -> Result<Tick<L::Saturation>> {
        check_len("qd", self.dims.n_velocity, qd.len())?;
        check_finite("qd", qd)?;
        self.prepare(q, StepTimes::single(t, h), reset_reference, reference)?;
        if let Err(e) = self.control_at_tick(t, q, qd) {
            self.reference.rollback();
            return Err(e);
        }
        self.commit();
        Ok(Tick {
            diagnostics: self.cur.info.diagnostics,
            saturation: self.cur.saturation,
        })
    }

    /// Eq. 22 at the measured state with the prepared reference at `t_k`.
    fn control_at_tick(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<()> {
        let f = &mut self.next;
        let v_d = self.law.lift(&f.v0, &mut self.lifted_v);
        let a_d = self.law.lift(&f.acc, &mut self.lifted_a);
        let sat = self.law.step(t, q, qd, &f.q0, v_d, a_d, &mut f.tau)?;
        if !f.tau.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical {
                what: "the actuator command is not finite".into(),
            });
        }
        f.demand.copy_from_slice(self.law.demand());
        f.accel.copy_from_slice(self.law.commanded_acceleration());
        f.saturation = sat;
        Ok(())
    }

    /// The reference over one step at the measured `q` (the step's start):
    /// `x_d`, `zeta_d` and the reference within the step per the
    /// configuration, the end-effector reference sampled by `reference(t)` at
    /// the integrator's stage times. Read it with
    /// [`TorqueControlLoop::reference_at`]; the actuator command is the
    /// caller's. On error nothing changes.
    pub fn advance<F: FnMut(f64) -> M::Reference>(
        &mut self,
        q: &[f64],
        times: StepTimes,
        reference: F,
    ) -> Result<StepInfo<M::Reference>> {
        self.prepare(q, times, false, reference)?;
        self.commit();
        Ok(self.cur.info)
    }

    /// The reference of the last step at `s` seconds into it:
    /// `(x_d, zeta_d, zeta_d')` into `qs`, `vs`, `acc` (each `n_dof` long).
    /// Refused for a model whose configuration is not its velocity's
    /// integral (`n_coords != n_dof`).
    pub fn reference_at(
        &self,
        s: f64,
        qs: &mut [f64],
        vs: &mut [f64],
        acc: &mut [f64],
    ) -> Result<()> {
        let n = self.dims.n_dof;
        if self.dims.n_coords != n {
            return Err(Error::invalid(
                "reference_at",
                "the reference within a step needs a configuration whose rate is its velocity",
            ));
        }
        check_len("qs", n, qs.len())?;
        check_len("vs", n, vs.len())?;
        check_len("acc", n, acc.len())?;
        self.interp().at(s, qs, vs, acc);
        Ok(())
    }

    /// The reference of the last step and the law, for the stages of a step.
    pub(crate) fn stage_parts(&mut self) -> (Interp<'_>, &mut L) {
        (self.cur.interp(self.config.interpolation), &mut self.law)
    }

    fn interp(&self) -> Interp<'_> {
        self.cur.interp(self.config.interpolation)
    }

    /// Compute the step into `self.next`; on error the reference is rolled
    /// back (see [`ReferenceGenerator::prepare`]).
    fn prepare<F: FnMut(f64) -> M::Reference>(
        &mut self,
        q: &[f64],
        times: StepTimes,
        reset_reference: bool,
        mut reference: F,
    ) -> Result<()> {
        times.check()?;
        let from_measurement =
            reset_reference || self.config.reference == ReferenceSource::Measured;
        let primed = self.reference.is_primed();
        let info = self
            .reference
            .prepare(q, from_measurement, times.t, times.h, &mut reference)?;
        let out = self.frame_after(primed, times, info, &mut reference);
        if out.is_err() {
            self.reference.rollback();
        }
        out
    }

    /// The rest of `self.next` after the reference step.
    fn frame_after<F: FnMut(f64) -> M::Reference>(
        &mut self,
        primed: bool,
        times: StepTimes,
        info: StepInfo<M::Reference>,
        reference: &mut F,
    ) -> Result<()> {
        let f = &mut self.next;
        f.q0.copy_from_slice(self.reference.state_at_start());
        f.v0.copy_from_slice(self.reference.rate());
        if primed {
            f.v_prev.copy_from_slice(&self.cur.v0);
        } else {
            f.v_prev.copy_from_slice(&f.v0);
        }
        f.q1.copy_from_slice(self.reference.state());
        if self.config.interpolation == Interpolation::Hermite {
            let r1 = reference(times.t_next);
            self.reference
                .resolver_mut()
                .preview(&f.q1, &r1, times.h_next, &mut f.v1)?;
        } else {
            f.v1.copy_from_slice(&f.v0);
        }
        f.h = times.h;
        f.info = info;
        start_acceleration(
            self.config.interpolation,
            times.h,
            &f.q0,
            &f.q1,
            &f.v0,
            &f.v1,
            &f.v_prev,
            &mut f.acc,
        );
        if f.acc.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(Error::Numerical {
                what: "the reference acceleration is not finite".into(),
            })
        }
    }

    fn commit(&mut self) {
        std::mem::swap(&mut self.cur, &mut self.next);
        self.reference.commit();
    }

    /// Number of `f64` of a saved memory (see [`super::torque_memory`]).
    pub fn memory_len(&self) -> usize {
        self.dims.memory_len::<M>()
    }

    /// Write the loop's memory into `buf` (exactly
    /// [`TorqueControlLoop::memory_len`] long). Does not allocate.
    pub fn save_memory(&self, buf: &mut [f64]) -> Result<()> {
        check_len("memory buffer", self.memory_len(), buf.len())?;
        let scalars = Scalars {
            primed: self.reference.is_primed(),
            h: self.cur.h,
            saturation: self.cur.saturation,
            info: self.cur.info,
            memory: self.resolver().memory(),
        };
        torque_memory::save::<M, L::Saturation>(
            buf,
            &self.dims,
            self.reference.state(),
            self.cur.vectors(),
            &scalars,
        );
        Ok(())
    }

    /// Continue from a memory written by [`TorqueControlLoop::save_memory`]
    /// of a loop with the same parameters. A buffer of the wrong length,
    /// layout or flags, or with a non-finite value, is refused and nothing
    /// changes. Does not allocate.
    pub fn restore_memory(&mut self, buf: &[f64]) -> Result<()> {
        check_len("memory buffer", self.memory_len(), buf.len())?;
        // Pass 1: check everything.
        let parsed = torque_memory::parse::<M, L::Saturation>(buf, &self.dims)?;
        let model = self.resolver().model();
        if parsed.scalars.primed {
            model.check_state(parsed.state)?;
        }
        if let Some(s) = parsed.scalars.memory.prev_pose.as_ref() {
            model.check_station(s)?;
        }
        // Pass 2: apply.
        for (v, saved) in self.cur.vectors_mut().into_iter().zip(parsed.frame) {
            v.copy_from_slice(saved);
        }
        let s = parsed.scalars;
        self.reference.restore(parsed.state, &self.cur.v0, s.primed);
        self.cur.h = s.h;
        self.cur.saturation = s.saturation;
        self.cur.info = s.info;
        self.resolver_mut().set_memory(s.memory);
        Ok(())
    }
}
