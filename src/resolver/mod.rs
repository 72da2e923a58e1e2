//! Redundancy resolution: from the pilot's end-effector command to joint-space
//! velocity references (Eqs. 2, 4, 10, 16, 19 and the `dexterous-strict` scheme).
//!
//! All schemes use the closed-loop task velocities
//! `xp* = xp_d' + K_p e_p`, `e_p = x_p,d - x_p` and `xs* = xs_d' + K_s e_s`,
//! `e_s = x_s,d - x_s` (Eq. 16; the printed `x_s,d - x_p` is a typo). Setting the
//! gains to zero gives the open-loop forms. With `W^-1 = diag(w)` (Sec. 4) and
//! `J^#` the weighted pseudoinverse of Eq. (20), `P = I - J_p^# J_p`:
//!
//! | scheme | `q'` |
//! |---|---|
//! | `min-norm` (Eq. 2) | `J_p^# xp*` |
//! | `projected-gradient` (Eq. 4) | `J_p^# xp* + P lambda W^-1 grad rho` |
//! | `task-priority` (Eq. 10) | `J_p^# xp* + P Jh_s^# (xs* - J_s J_p^# xp*)`, `Jh_s = J_s P` |
//! | `robust-task-priority` (Eq. 16) | `J_p^# xp* + P J_s^# xs*` |
//! | `dexterous` (Eq. 19) | `J_p^# xp* + P ((1 - gamma k) J_s^# xs* + gamma k lambda W^-1 grad rho)` |
//! | `dexterous-strict` | `J_p^# xp* + P ((1 - gamma_s k) q_s + gamma_s k lambda W^-1 grad rho)` |
//!
//! The gradient is post-multiplied by `W^-1` as Sec. 3.3 requires for the
//! weighted projector (`P W^-1` is positive semidefinite). With
//! `weighted = false`, `W = I` and every `#` is the Moore-Penrose inverse.
//!
//! # `dexterous-strict`
//! Eq. (19) as printed has two defects on the Sec. 4 case study: (1) with the
//! station-keeping reference the secondary demand `xs*` is nearly zero, and `P`
//! applied to a zero demand cannot cancel the vehicle motion that the weighted
//! primary term `J_p^# xp*` already contains, so the vehicle drifts while the arm
//! could do the job alone; (2) `gamma` comes from the sign of a finite-difference
//! `d rho/dt` that the escape itself changes, so it flips nearly every step.
//! `dexterous-strict` fixes both:
//!
//! 1. The secondary term is the task-priority one of Eq. (10),
//!    `q_s = Jh_s^# (xs* - J_s J_p^# xp*)`, which enforces `J_s q' = xs*` exactly
//!    whenever the tasks do not conflict (`Jh_s` full rank). Its inverse is the
//!    variable damped one of [`crate::linalg::GramInverse::Damped`], taken on the
//!    Gram matrix normalised by the secondary task's own scale,
//!    `G' = D Jh_s W^-1 Jh_s^T D`, `D = diag(J_s W^-1 J_s^T)^-1/2`, whose
//!    eigenvalues lie in `[0, 1]`: 1 means that direction of the vehicle task is
//!    fully available in the null space of the end-effector task, 0 that it is in
//!    complete conflict (an algorithmic singularity). The damping threshold `eps`
//!    is therefore dimensionless and the near-zero yaw weight does not trigger it.
//! 2. The escape is switched by the rate of change of `rho` that the
//!    station-keeping solution alone would produce,
//!    `rho'_s = grad rho . (J_p^# xp* + P q_s)`, which the escape does not feed
//!    back into, through a continuous switch
//!    `gamma_s = smootherstep(1 - rho'_s / delta)` (1 when `rho'_s <= 0`, 0 when
//!    `rho'_s >= delta`), in the spirit of the paper's `sign(0) = -1`.
//!
//! # Any model
//! The resolver is generic over the model ([`TaskModel`]): task
//! rows `m`, vehicle rows `u` (`J_s = [I_u 0]`) and velocity coordinates `n`
//! come from the model, the algebra of the table above from
//! [`crate::resolver::schemes`] (one copy for every model), and the planar model of
//! Sec. 4 (`crate::planar::PlanarModel`) is one instance. The
//! configuration `x` (length [`TaskModel::n_coords`]) and the velocity `zeta`
//! (length `n`, the resolver's output) are the model's.

mod diagnostics;
pub mod limits;
mod memory;
mod params;
mod primary;
pub mod schemes;
pub mod shaping;

pub use self::diagnostics::{Diagnostics, TASK_RESIDUAL_FLOOR};
pub use self::memory::{ResolverMemory, StationLatch, StepLatch};
pub use self::params::{ResolverParams, StationReference};
pub use self::schemes::Scheme;

use self::limits::SnsWorkspace;
use self::schemes::{SchemeInput, SchemeWorkspace};
use self::shaping::{shaping, switch_gamma};
use crate::error::{check_len, Error, Result};
use crate::task_model::{MobilityValue, TaskModel, MAX_TASK_ROWS, MAX_VEHICLE_DOF};

/// A stateful redundancy resolver (Fig. 3, "RR") for the model `M`: it keeps
/// the previous `rho` and the station reference between steps. Buffers are
/// sized at construction; [`Resolver::begin_step`] and [`Resolver::rates`] do
/// not allocate (except the planar model's SVD fallback of the gradient at an
/// exact singularity, see [`crate::planar::mobility`]).
#[derive(Debug, Clone)]
pub struct Resolver<M: TaskModel> {
    model: M,
    params: ResolverParams<M::Station>,
    schemes: SchemeWorkspace,
    kin: M::Kinematics,
    mob: M::MobilityWorkspace,
    grad: Vec<f64>,
    /// The configuration at which `kin` was last updated (valid if `kin_valid`).
    kin_q: Vec<f64>,
    kin_valid: bool,
    /// The mobility index at `kin_q`, once computed, and whether `grad` holds its
    /// gradient: `begin_step` and the `rates` call at the same state (the first
    /// stage of an RK4 step) share one evaluation.
    mob_at_q: Option<MobilityValue>,
    grad_valid: bool,
    /// The velocity box `lo <= zeta <= hi` of the limit stage, latched by
    /// [`Resolver::begin_step`] from [`TaskModel::velocity_bounds`] at the
    /// step's start (models with limits only; else `-inf` and `+inf`).
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The box before the last latch ([`Resolver::preview`] and a refused
    /// [`Resolver::step`] put it back).
    lo_saved: Vec<f64>,
    hi_saved: Vec<f64>,
    /// Scratch of the limit stage ([`crate::resolver::limits`]).
    sns: SnsWorkspace,
    prev_rho: Option<f64>,
    prev_pose: Option<M::Station>,
    latch: Option<StepLatch<M::Station>>,
}

/// The effective weights `diag(W^-1)` of `params` (ones when unweighted).
fn weights<S>(params: &ResolverParams<S>, out: &mut [f64]) {
    for (o, &w) in out.iter_mut().zip(&params.winv) {
        *o = if params.weighted { w } else { 1.0 };
    }
}

impl<M: TaskModel> Resolver<M> {
    /// A resolver for `model` with `params` (validated).
    pub fn new(model: M, params: ResolverParams<M::Station>) -> Result<Self> {
        params.validate_for(&model)?;
        let n = model.n_dof();
        let mut w = vec![1.0; n];
        weights(&params, &mut w);
        let schemes = SchemeWorkspace::new(
            model.task_rows(),
            model.n_vehicle(),
            n,
            &w,
            params.pinv_rtol,
        )?;
        Ok(Resolver {
            schemes,
            kin_q: vec![0.0; model.n_coords()],
            kin_valid: false,
            mob_at_q: None,
            grad_valid: false,
            kin: model.kinematics(),
            mob: model.mobility_workspace(),
            grad: vec![0.0; n],
            lo: vec![f64::NEG_INFINITY; n],
            hi: vec![f64::INFINITY; n],
            lo_saved: vec![f64::NEG_INFINITY; n],
            hi_saved: vec![f64::INFINITY; n],
            sns: SnsWorkspace::new(model.task_rows(), n),
            model,
            params,
            prev_rho: None,
            prev_pose: None,
            latch: None,
        })
    }

    /// Replace the parameters (checked as by [`Resolver::new`]), keeping the
    /// memory ([`Resolver::memory`]): a retune during a run, e.g. of the gains
    /// or `rho_bar`. Equivalent to a new resolver with the old memory, without
    /// allocating. On error nothing changes.
    pub fn set_params(&mut self, params: &ResolverParams<M::Station>) -> Result<()> {
        params.validate_for(&self.model)?;
        // Cached evaluations may depend on the parameters.
        self.kin_valid = false;
        self.mob_at_q = None;
        self.grad_valid = false;
        // The gradient buffer is free now: the weights go through it.
        weights(params, &mut self.grad);
        self.schemes.set_weights(&self.grad, params.pinv_rtol)?;
        self.params.clone_from(params);
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The parameters.
    pub fn params(&self) -> &ResolverParams<M::Station> {
        &self.params
    }

    /// Forget the previous step (previous `rho`, station reference).
    pub fn reset(&mut self) {
        self.prev_rho = None;
        self.prev_pose = None;
        self.latch = None;
    }

    /// The memory carried from one step to the next.
    pub fn memory(&self) -> ResolverMemory<M::Station> {
        ResolverMemory {
            prev_rho: self.prev_rho,
            prev_pose: self.prev_pose,
            latch: self.latch,
        }
    }

    /// Replace the memory carried from one step to the next (restoring a saved
    /// state, or carrying it over to a resolver with retuned parameters).
    pub fn set_memory(&mut self, memory: ResolverMemory<M::Station>) {
        self.prev_rho = memory.prev_rho;
        self.prev_pose = memory.prev_pose;
        self.latch = memory.latch;
    }

    /// What [`Resolver::step`] would return at `x` now, without committing
    /// anything: the memory is left as it was, so the next step is the same
    /// whether or not `preview` was called. This is how a host reads the outputs
    /// at a communication point (the rates and diagnostics at the current state)
    /// without changing the simulation.
    pub fn preview(
        &mut self,
        x: &[f64],
        reference: &M::Reference,
        dt: f64,
        out: &mut [f64],
    ) -> Result<Diagnostics> {
        let saved = self.memory();
        let result = self.step(x, reference, dt, out);
        self.set_memory(saved);
        self.restore_bounds();
        result
    }

    /// Start a control step at the configuration `x`: latch the paper's switch
    /// `gamma` from the finite difference `(rho(x) - rho_prev) / dt` (0 at the
    /// first step, so `gamma = 1`), the station reference and (for a model
    /// with limits) the velocity box of [`TaskModel::velocity_bounds`] for a
    /// step of `dt`. Every [`Resolver::rates`] call until the next
    /// `begin_step` uses these (the stages of one RK4 step, for example).
    ///
    /// With [`StationReference::Previous`] (Sec. 4: the previous step's vehicle
    /// pose is the desired pose of this one) the secondary error
    /// `e_s = x_s,k-1 - x_s,k` is latched for the whole step rather than the
    /// target: evaluated at the step's start both are the same, but latching
    /// the target would make `e_s` grow inside the step (a spring to the pose of
    /// one step ago), so that the rate field jumps at every step boundary and
    /// the joint-space reference fed to the dynamic loop becomes a sawtooth
    /// whose within-step acceleration is about `-K_s x_s'`. With the error
    /// latched, the field changes between steps by `O(dt^2)` only.
    pub fn begin_step(&mut self, x: &[f64], dt: f64) -> Result<()> {
        self.model.check_state(x)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::invalid(
                "dt",
                format!("must be finite and > 0, got {}", crate::error::Num(dt)),
            ));
        }
        let rho = self.evaluate_at(x, self.params.scheme.uses_gradient()).rho;
        if !rho.is_finite() {
            return Err(Error::Numerical {
                what: "the kinematics at q are not finite (an angle sum overflows)".into(),
            });
        }
        let rho_dot = match self.prev_rho {
            Some(p) => (rho - p) / dt,
            None => 0.0,
        };
        if !rho_dot.is_finite() {
            return Err(Error::Numerical {
                what: format!(
                    "d rho/dt = (rho - rho_prev) / dt is not finite (dt = {})",
                    crate::error::Num(dt)
                ),
            });
        }
        // Nothing of the memory changes before this point: a refused
        // begin_step leaves the resolver as it was.
        let pose = self.model.station(x);
        let station = match self.params.station {
            StationReference::Previous => {
                let prev = self.prev_pose.unwrap_or(pose);
                let mut e = [0.0; MAX_VEHICLE_DOF];
                let u = self.model.n_vehicle();
                self.model.station_error(&prev, x, &mut e[..u]);
                StationLatch::Error(e)
            }
            StationReference::Fixed(p) => StationLatch::Target(p),
        };
        self.latch_bounds(x, dt);
        self.latch = Some(StepLatch {
            gamma: switch_gamma(rho_dot),
            rho_dot,
            station,
        });
        self.prev_rho = Some(rho);
        self.prev_pose = Some(pose);
        Ok(())
    }

    /// `begin_step` followed by `rates` at the same state: one control step.
    /// Transactional: on error the memory ([`Resolver::memory`]) is as it was
    /// before the call, so the next step is the one that would have followed
    /// without the refused one.
    pub fn step(
        &mut self,
        x: &[f64],
        reference: &M::Reference,
        dt: f64,
        out: &mut [f64],
    ) -> Result<Diagnostics> {
        let saved = self.memory();
        let result = self
            .begin_step(x, dt)
            .and_then(|()| self.rates(x, reference, out));
        if result.is_err() {
            self.set_memory(saved);
            self.restore_bounds();
        }
        result
    }

    /// The velocity `zeta` (the joint-space velocity reference `q'` for the
    /// planar model) at the configuration `x` for the end-effector reference
    /// `reference` (position and velocity), using the latch of the last
    /// [`Resolver::begin_step`].
    pub fn rates(
        &mut self,
        x: &[f64],
        reference: &M::Reference,
        out: &mut [f64],
    ) -> Result<Diagnostics> {
        let (n, m, u) = (
            self.model.n_dof(),
            self.model.task_rows(),
            self.model.n_vehicle(),
        );
        self.model.check_state(x)?;
        check_len("qdot", n, out.len())?;
        // The task error (which checks the reference) needs the kinematics
        // at x; the mobility index waits until the call sequence is checked.
        self.update_kinematics(x);
        let mut d = Diagnostics {
            conflict: f64::NAN,
            ..Default::default()
        };
        let mut xp = [0.0; MAX_TASK_ROWS];
        self.model
            .task_error(&self.kin, reference, &mut d.ep[..m], &mut xp[..m])?;
        let latch = self
            .latch
            .ok_or_else(|| Error::invalid("call sequence", "rates() called before begin_step()"))?;
        let mob = self.evaluate_at(x, self.params.scheme.uses_gradient());
        let p = &self.params;
        if !mob.rho.is_finite() {
            return Err(Error::Numerical {
                what: "the kinematics at q are not finite (an angle sum overflows)".into(),
            });
        }
        self.model.end_effector(&self.kin, &mut d.end_effector);
        d.rho = mob.rho;
        d.sigma_min = mob.sigma_min;
        d.k = shaping(mob.rho, p.rho_bar);
        d.gamma = latch.gamma;
        d.rho_dot = latch.rho_dot;

        // Closed-loop task velocities (Eq. 16): xp* = xp_d' + K_p e_p (xp
        // holds xp_d'), xs* = K_s e_s (zero desired velocity).
        for ((xi, &k), &e) in xp[..m].iter_mut().zip(&p.kp).zip(&d.ep) {
            *xi += k * e;
        }
        match latch.station {
            StationLatch::Error(e) => d.es[..u].copy_from_slice(&e[..u]),
            StationLatch::Target(t) => self.model.station_error(&t, x, &mut d.es[..u]),
        }
        let mut xs = [0.0; MAX_VEHICLE_DOF];
        for ((xi, &k), &e) in xs[..u].iter_mut().zip(&p.ks).zip(&d.es) {
            *xi = k * e;
        }
        // The inputs were finite (checked above): a non-finite task velocity
        // is a computed value that overflowed (a command 1e308 m away).
        if !xp[..m].iter().chain(&xs[..u]).all(|v| v.is_finite()) {
            return Err(Error::Numerical {
                what: "the closed-loop task velocity (Eq. 16) overflows".into(),
            });
        }

        let outcome = self.schemes.solve(
            &p.settings(),
            &SchemeInput {
                jp: self.model.task_jacobian(&self.kin),
                xp: &xp[..m],
                xs: &xs[..u],
                grad: &self.grad,
                k: d.k,
                gamma: d.gamma,
            },
            out,
        );
        d.conflict = outcome.conflict;
        d.damping = outcome.damping;
        d.gamma = outcome.gamma;
        if let Some(r) = outcome.rho_dot {
            d.rho_dot = r;
        }
        self.limit_stage(&mut d, &xp[..m], out)?;
        d.task_residual = diagnostics::task_residual(
            self.model.task_jacobian(&self.kin),
            out,
            &xp[..m],
            d.task_scale,
        );

        if !out.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical {
                what: "the joint-rate solution is not finite".into(),
            });
        }
        let diag_finite = [d.rho, d.sigma_min, d.k, d.gamma, d.rho_dot, d.damping]
            .iter()
            .chain(&d.end_effector)
            .chain(&d.ep)
            .chain(&d.es)
            .all(|x| x.is_finite());
        if !diag_finite {
            return Err(Error::Numerical {
                what: "a diagnostic (task error, d rho/dt) is not finite".into(),
            });
        }
        Ok(d)
    }

    /// The limit stage: for a model with limits
    /// ([`TaskModel::has_limits`]), the scheme's `out = v1 + P z`
    /// ([`SchemeWorkspace::v1`], [`SchemeWorkspace::z`]) is kept in the box
    /// `self.lo <= out <= self.hi` latched by [`Resolver::begin_step`]. A
    /// result already in the box is returned as it is; otherwise
    /// [`SnsWorkspace::solve`] (saturation in the null space) replaces it by
    /// `qN + (J_p W_s)^# (s xp* - J_p qN)`, the coordinates that would leave
    /// the box held at their bound, `z` kept on the others, and the primary
    /// task scaled by the largest feasible `s` where it does not fit, with
    /// `d.task_scale = s` and `d.saturated` reporting it. A model without
    /// limits never enters it (its results stay bit-identical).
    fn limit_stage(&mut self, d: &mut Diagnostics, xp: &[f64], out: &mut [f64]) -> Result<()> {
        if !self.model.has_limits() {
            return Ok(());
        }
        let inside = out
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .all(|(&q, (&l, &h))| q >= l && q <= h);
        if inside {
            return Ok(());
        }
        let report = self
            .sns
            .solve(
                self.model.task_jacobian(&self.kin),
                self.schemes.weights(),
                xp,
                self.schemes.z(),
                &self.lo,
                &self.hi,
                self.params.pinv_rtol,
                out,
            )
            // Every input of the stage is computed from finite inputs (checked
            // before): a non-finite one is an overflow, not a bad input.
            .map_err(|e| match e {
                Error::NonFinite { what } => Error::Numerical {
                    what: format!("the limit stage's {what} overflows"),
                },
                e => e,
            })?;
        d.task_scale = report.scale;
        d.saturated = report.saturated as u32;
        Ok(())
    }

    /// Latch the velocity box of a step of `dt` from `x` (models with limits
    /// only), keeping the previous one for [`Resolver::restore_bounds`].
    fn latch_bounds(&mut self, x: &[f64], dt: f64) {
        if !self.model.has_limits() {
            return;
        }
        self.lo_saved.copy_from_slice(&self.lo);
        self.hi_saved.copy_from_slice(&self.hi);
        self.model
            .velocity_bounds(x, dt, &mut self.lo, &mut self.hi);
    }

    /// Put back the box from before the last [`Resolver::latch_bounds`].
    fn restore_bounds(&mut self) {
        if !self.model.has_limits() {
            return;
        }
        self.lo.copy_from_slice(&self.lo_saved);
        self.hi.copy_from_slice(&self.hi_saved);
    }

    /// The velocity box latched by the last [`Resolver::begin_step`]
    /// (`(lo, hi)`, length `n`; infinite for a model without limits).
    pub fn velocity_box(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }

    /// The two parts of the last [`Resolver::rates`]' scheme result,
    /// `v1 = J_p^# xp*` and the null-space demand `z` (`q' = v1 + P z` before
    /// the limit stage).
    pub fn scheme_parts(&self) -> (&[f64], &[f64]) {
        (self.schemes.v1(), self.schemes.z())
    }

    /// Update the kinematics at `x` unless they are at `x` bit for bit.
    fn update_kinematics(&mut self, x: &[f64]) {
        let same = self.kin_valid
            && self
                .kin_q
                .iter()
                .zip(x)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if !same {
            self.model.update(&mut self.kin, x);
            self.kin_q.copy_from_slice(x);
            self.kin_valid = true;
            self.mob_at_q = None;
            self.grad_valid = false;
        }
    }

    /// Kinematics and mobility index (and its gradient if `need_grad`) at `x`,
    /// reusing the last evaluation when `x` is bit-for-bit the same state.
    fn evaluate_at(&mut self, x: &[f64], need_grad: bool) -> MobilityValue {
        self.update_kinematics(x);
        if need_grad && !self.grad_valid {
            let m = self
                .model
                .mobility(&self.kin, &mut self.mob, Some(&mut self.grad));
            self.mob_at_q = Some(m);
            self.grad_valid = true;
        }
        match self.mob_at_q {
            Some(m) => m,
            None => {
                let m = self.model.mobility(&self.kin, &mut self.mob, None);
                self.mob_at_q = Some(m);
                m
            }
        }
    }

    /// The gradient of `rho` from the last evaluation of a gradient scheme.
    pub fn last_gradient(&self) -> &[f64] {
        &self.grad
    }
}
