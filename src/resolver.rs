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

use std::str::FromStr;

use nalgebra::{DVector, Matrix3, Matrix3xX, Vector2, Vector3};

use crate::error::{check_finite, check_len, Error, Result};
use crate::jacobian::Kinematics;
use crate::linalg::{invert_gram, pinv_gram2, Conditioning, GramInverse};
use crate::mobility::{
    mobility_fast, mobility_gradient_fast, shaping, smooth_gamma, switch_gamma, Mobility,
    MobilityWorkspace,
};
use crate::model::{UrvmModel, VEHICLE_DOF};
use crate::trajectory::TaskSample;

/// A redundancy-resolution scheme; the names are those of the CLI, the C API
/// and the FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Scheme {
    /// Weighted minimum-norm solution (Eq. 2).
    MinNorm = 0,
    /// Projected gradient ascending the mobility index (Eq. 4).
    ProjectedGradient = 1,
    /// Task priority (Eq. 10), closed loop.
    TaskPriority = 2,
    /// Singularity-robust task priority, closed loop (Eq. 16).
    RobustTaskPriority = 3,
    /// Dexterous task priority (Eq. 19) as printed.
    Dexterous = 4,
    /// Dexterous task priority with strict station keeping and a continuous,
    /// non-self-referential switch (see the module docs).
    DexterousStrict = 5,
}

impl Scheme {
    /// Every scheme, in enum order.
    pub const ALL: [Scheme; 6] = [
        Scheme::MinNorm,
        Scheme::ProjectedGradient,
        Scheme::TaskPriority,
        Scheme::RobustTaskPriority,
        Scheme::Dexterous,
        Scheme::DexterousStrict,
    ];

    /// The scheme's name (`min-norm`, `projected-gradient`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Scheme::MinNorm => "min-norm",
            Scheme::ProjectedGradient => "projected-gradient",
            Scheme::TaskPriority => "task-priority",
            Scheme::RobustTaskPriority => "robust-task-priority",
            Scheme::Dexterous => "dexterous",
            Scheme::DexterousStrict => "dexterous-strict",
        }
    }

    /// The scheme with enum value `v`.
    pub fn from_index(v: u32) -> Option<Scheme> {
        Scheme::ALL.get(v as usize).copied()
    }

    fn uses_gradient(self) -> bool {
        matches!(
            self,
            Scheme::ProjectedGradient | Scheme::Dexterous | Scheme::DexterousStrict
        )
    }
}

impl std::fmt::Display for Scheme {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Scheme {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Scheme::ALL
            .iter()
            .copied()
            .find(|x| x.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "scheme",
                name: s.to_string(),
            })
    }
}

/// Where the vehicle is asked to be (the secondary task's reference).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StationReference {
    /// Sec. 4: the vehicle pose of the previous step is the desired pose of the
    /// next, with zero desired velocity (the vehicle follows the end-effector).
    Previous,
    /// A fixed station pose `[x, y, psi]` (m, m, rad, world frame).
    Fixed([f64; 3]),
}

/// Parameters of a [`Resolver`]. [`ResolverParams::paper`] is the Sec. 4 setting.
#[derive(Debug, PartialEq)]
pub struct ResolverParams {
    /// The scheme.
    pub scheme: Scheme,
    /// Diagonal of the inverse weighting matrix `W^-1` (length `n_dof`); Sec. 4:
    /// `(0.1, 0.1, 1e-8, 1, 1, 1)`.
    pub winv: Vec<f64>,
    /// Use `W`; `false` gives the plain (unweighted) pseudoinverses.
    pub weighted: bool,
    /// Gradient gain `lambda` (Eqs. 4, 19); Sec. 4: 10.
    pub lambda: f64,
    /// Activation threshold `rho_bar` of the shaping function; Sec. 4: 1.3.
    pub rho_bar: f64,
    /// Primary-task gains `K_p` (1/s); Sec. 4: (10, 10).
    pub kp: [f64; 2],
    /// Secondary-task gains `K_s` (1/s); Sec. 4: (10, 10, 100).
    pub ks: [f64; 3],
    /// Secondary reference; Sec. 4: [`StationReference::Previous`].
    pub station: StationReference,
    /// Relative eigenvalue tolerance of the Moore-Penrose inverses.
    pub pinv_rtol: f64,
    /// `dexterous-strict`: width `eps` of the damped region of the normalised
    /// secondary task (dimensionless, in `(0, 1]`).
    pub damping_eps: f64,
    /// `dexterous-strict`: largest damping factor `mu_max` (dimensionless).
    pub damping_max: f64,
    /// `dexterous-strict`: width `delta` of the continuous switch (1/s).
    pub switch_width: f64,
}

impl Clone for ResolverParams {
    fn clone(&self) -> Self {
        ResolverParams {
            winv: self.winv.clone(),
            ..*self
        }
    }

    /// Reuses `self.winv`'s storage: copying parameters of the same model
    /// (a retune) does not allocate.
    fn clone_from(&mut self, source: &Self) {
        let mut winv = std::mem::take(&mut self.winv);
        winv.clone_from(&source.winv);
        *self = ResolverParams { winv, ..*source };
    }
}

impl ResolverParams {
    /// The paper's Sec. 4 parameters for `model`, with `scheme`. For longer arms
    /// every arm joint gets weight 1.
    pub fn paper(model: &UrvmModel, scheme: Scheme) -> Self {
        let mut winv = vec![1.0; model.n_dof()];
        winv[0] = 0.1;
        winv[1] = 0.1;
        winv[2] = 1e-8;
        ResolverParams {
            scheme,
            winv,
            weighted: true,
            lambda: 10.0,
            rho_bar: 1.3,
            kp: [10.0, 10.0],
            ks: [10.0, 10.0, 100.0],
            station: StationReference::Previous,
            pinv_rtol: 1e-14,
            damping_eps: 0.1,
            damping_max: 0.1,
            switch_width: 0.05,
        }
    }

    /// Check every field against its documented range for `n_dof` coordinates.
    pub fn validate(&self, n_dof: usize) -> Result<()> {
        check_len("winv", n_dof, self.winv.len())?;
        for &w in &self.winv {
            if !w.is_finite() || w <= 0.0 {
                return Err(Error::invalid(
                    "winv",
                    format!(
                        "weights must be finite and > 0 (W positive definite), got {}",
                        crate::error::Num(w)
                    ),
                ));
            }
        }
        let nonneg = |name: &'static str, v: f64| -> Result<()> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(
                    name,
                    format!("must be finite and >= 0, got {}", crate::error::Num(v)),
                ))
            }
        };
        let pos = |name: &'static str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(
                    name,
                    format!("must be finite and > 0, got {}", crate::error::Num(v)),
                ))
            }
        };
        nonneg("lambda", self.lambda)?;
        pos("rho_bar", self.rho_bar)?;
        for &k in &self.kp {
            nonneg("kp", k)?;
        }
        for &k in &self.ks {
            nonneg("ks", k)?;
        }
        if let StationReference::Fixed(p) = self.station {
            check_finite("station", &p)?;
        }
        if !(self.pinv_rtol.is_finite() && self.pinv_rtol > 0.0 && self.pinv_rtol < 1.0) {
            return Err(Error::invalid("pinv_rtol", "must be in (0, 1)"));
        }
        if !(self.damping_eps.is_finite() && self.damping_eps > 0.0 && self.damping_eps <= 1.0) {
            return Err(Error::invalid(
                "damping_eps",
                format!(
                    "must be in (0, 1], got {}",
                    crate::error::Num(self.damping_eps)
                ),
            ));
        }
        nonneg("damping_max", self.damping_max)?;
        pos("switch_width", self.switch_width)?;
        Ok(())
    }
}

/// What one evaluation of the resolver saw and decided.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Mobility index `rho` (Eq. 17) at the evaluated configuration.
    pub rho: f64,
    /// Smallest singular value of the collective Jacobian `J_a` (Sec. 3.2), from
    /// the structure of `J_a` (see [`crate::mobility`]); unitless like `J_a`.
    pub sigma_min: f64,
    /// Shaping function `k(rho)`.
    pub k: f64,
    /// Switch `gamma` (the paper's for `dexterous`, `gamma_s` for
    /// `dexterous-strict`, the paper's rule for the other schemes, unused there).
    pub gamma: f64,
    /// The `d rho/dt` that decided `gamma` (1/s).
    pub rho_dot: f64,
    /// End-effector pose `[x_e, y_e, alpha_e]` at the evaluated configuration.
    pub end_effector: [f64; 3],
    /// Primary-task error `e_p = x_p,d - x_p` (m).
    pub ep: [f64; 2],
    /// Secondary-task error `e_s = x_s,d - x_s` (m, m, rad).
    pub es: [f64; 3],
    /// Smallest singular value of the normalised restricted secondary task
    /// `Jh_s` (in `[0, 1]`; `task-priority` and `dexterous-strict` only, else NaN).
    pub conflict: f64,
    /// Largest damping applied to the secondary task (`dexterous-strict`).
    pub damping: f64,
}

/// The scalar parameters, copied out so the step can borrow `self` mutably.
#[derive(Debug, Clone, Copy)]
struct Scalars {
    scheme: Scheme,
    lambda: f64,
    rho_bar: f64,
    kp: [f64; 2],
    ks: [f64; 3],
    pinv_rtol: f64,
    damping_eps: f64,
    damping_max: f64,
    switch_width: f64,
}

impl Scalars {
    fn of(p: &ResolverParams) -> Self {
        Scalars {
            scheme: p.scheme,
            lambda: p.lambda,
            rho_bar: p.rho_bar,
            kp: p.kp,
            ks: p.ks,
            pinv_rtol: p.pinv_rtol,
            damping_eps: p.damping_eps,
            damping_max: p.damping_max,
            switch_width: p.switch_width,
        }
    }
}

/// What [`Resolver::begin_step`] latched for the stages of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLatch {
    /// The paper's switch `gamma` (Sec. 3.3).
    pub gamma: f64,
    /// The finite-difference `d rho/dt` that decided it (1/s).
    pub rho_dot: f64,
    /// The station reference as latched for this step.
    pub station: StationLatch,
}

/// How the secondary error `e_s` is formed during one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StationLatch {
    /// [`StationReference::Previous`]: `e_s = x_s,k-1 - x_s,k`, fixed over the
    /// step (see [`Resolver::begin_step`]).
    Error([f64; 3]),
    /// [`StationReference::Fixed`]: `e_s = x_s,d - x_s(q)` at every evaluation.
    Target([f64; 3]),
}

/// Everything a [`Resolver`] remembers between steps: what
/// [`Resolver::reset`] clears and what a saved simulation state (an FMU state,
/// for example) must carry to continue bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ResolverMemory {
    /// `rho` at the last [`Resolver::begin_step`].
    pub prev_rho: Option<f64>,
    /// The vehicle pose `[x, y, psi]` at the last [`Resolver::begin_step`].
    pub prev_pose: Option<[f64; 3]>,
    /// The latch of the last [`Resolver::begin_step`].
    pub latch: Option<StepLatch>,
}

/// A stateful redundancy resolver (Fig. 3, "RR"): it keeps the previous `rho`
/// and the station reference between steps. Buffers are sized at construction;
/// [`Resolver::begin_step`] and [`Resolver::rates`] do not allocate (except the
/// SVD fallback of the gradient at an exact singularity, see
/// [`crate::mobility`]).
#[derive(Debug, Clone)]
pub struct Resolver {
    model: UrvmModel,
    params: ResolverParams,
    w: DVector<f64>,
    kin: Kinematics,
    mob: MobilityWorkspace,
    grad: Vec<f64>,
    v1: Vec<f64>,
    z: Vec<f64>,
    y: Vec<f64>,
    /// `B = W^-1 J_p^T G_p^+` (n x 2): `J_p^# = B`.
    b: nalgebra::Matrix2xX<f64>,
    jh: Matrix3xX<f64>,
    /// `(J_s W^-1 J_s^T)^+`, constant (Eq. 20 for `J_s = [I 0]`).
    gsi: Matrix3<f64>,
    /// The configuration at which `kin` was last updated (valid if `kin_valid`).
    kin_q: Vec<f64>,
    kin_valid: bool,
    /// The mobility index at `kin_q`, once computed, and whether `grad` holds its
    /// gradient: `begin_step` and the `rates` call at the same state (the first
    /// stage of an RK4 step) share one evaluation.
    mob_at_q: Option<Mobility>,
    grad_valid: bool,
    prev_rho: Option<f64>,
    prev_pose: Option<[f64; 3]>,
    latch: Option<StepLatch>,
}

impl Resolver {
    /// A resolver for `model` with `params` (validated).
    pub fn new(model: UrvmModel, params: ResolverParams) -> Result<Self> {
        let n = model.n_dof();
        params.validate(n)?;
        let w = if params.weighted {
            DVector::from_column_slice(&params.winv)
        } else {
            DVector::from_element(n, 1.0)
        };
        let gs = Matrix3::from_diagonal(&Vector3::new(w[0], w[1], w[2]));
        let (gsi, _) = invert_gram(
            &gs,
            GramInverse::Pseudo {
                rtol: params.pinv_rtol,
            },
        );
        Ok(Resolver {
            gsi,
            kin_q: vec![0.0; n],
            kin_valid: false,
            mob_at_q: None,
            grad_valid: false,
            kin: Kinematics::new(&model),
            mob: MobilityWorkspace::new(n),
            grad: vec![0.0; n],
            v1: vec![0.0; n],
            z: vec![0.0; n],
            y: vec![0.0; n],
            b: nalgebra::Matrix2xX::zeros(n),
            jh: Matrix3xX::zeros(n),
            w,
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
    pub fn set_params(&mut self, params: &ResolverParams) -> Result<()> {
        let n = self.model.n_dof();
        params.validate(n)?;
        for i in 0..n {
            self.w[i] = if params.weighted { params.winv[i] } else { 1.0 };
        }
        let gs = Matrix3::from_diagonal(&Vector3::new(self.w[0], self.w[1], self.w[2]));
        self.gsi = invert_gram(
            &gs,
            GramInverse::Pseudo {
                rtol: params.pinv_rtol,
            },
        )
        .0;
        self.params.clone_from(params);
        // Cached evaluations may depend on the parameters.
        self.kin_valid = false;
        self.mob_at_q = None;
        self.grad_valid = false;
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &UrvmModel {
        &self.model
    }

    /// The parameters.
    pub fn params(&self) -> &ResolverParams {
        &self.params
    }

    /// Forget the previous step (previous `rho`, station reference).
    pub fn reset(&mut self) {
        self.prev_rho = None;
        self.prev_pose = None;
        self.latch = None;
    }

    /// The memory carried from one step to the next.
    pub fn memory(&self) -> ResolverMemory {
        ResolverMemory {
            prev_rho: self.prev_rho,
            prev_pose: self.prev_pose,
            latch: self.latch,
        }
    }

    /// Replace the memory carried from one step to the next (restoring a saved
    /// state, or carrying it over to a resolver with retuned parameters).
    pub fn set_memory(&mut self, memory: ResolverMemory) {
        self.prev_rho = memory.prev_rho;
        self.prev_pose = memory.prev_pose;
        self.latch = memory.latch;
    }

    /// What [`Resolver::step`] would return at `q` now, without committing
    /// anything: the memory is left as it was, so the next step is the same
    /// whether or not `preview` was called. This is how a host reads the outputs
    /// at a communication point (the rates and diagnostics at the current state)
    /// without changing the simulation.
    pub fn preview(
        &mut self,
        q: &[f64],
        reference: &TaskSample,
        dt: f64,
        qdot: &mut [f64],
    ) -> Result<Diagnostics> {
        let saved = self.memory();
        let out = self.step(q, reference, dt, qdot);
        self.set_memory(saved);
        out
    }

    /// Start a control step at the state `q`: latch the paper's switch `gamma`
    /// from the finite difference `(rho(q) - rho_prev) / dt` (0 at the first step,
    /// so `gamma = 1`), and the station reference. Every [`Resolver::rates`] call
    /// until the next `begin_step` uses these (the stages of one RK4 step, for
    /// example).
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
    pub fn begin_step(&mut self, q: &[f64], dt: f64) -> Result<()> {
        self.model.check_state(q)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::invalid(
                "dt",
                format!("must be finite and > 0, got {}", crate::error::Num(dt)),
            ));
        }
        let rho = self.evaluate_at(q, self.params.scheme.uses_gradient()).rho;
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
        let pose = [q[0], q[1], q[2]];
        let station = match self.params.station {
            StationReference::Previous => {
                let prev = self.prev_pose.unwrap_or(pose);
                StationLatch::Error([prev[0] - pose[0], prev[1] - pose[1], prev[2] - pose[2]])
            }
            StationReference::Fixed(p) => StationLatch::Target(p),
        };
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
        q: &[f64],
        reference: &TaskSample,
        dt: f64,
        qdot: &mut [f64],
    ) -> Result<Diagnostics> {
        let saved = self.memory();
        let out = self
            .begin_step(q, dt)
            .and_then(|()| self.rates(q, reference, qdot));
        if out.is_err() {
            self.set_memory(saved);
        }
        out
    }

    /// Joint-space velocity reference `q'` at the state `q` for the end-effector
    /// reference `reference` (position and velocity), using the latch of the last
    /// [`Resolver::begin_step`].
    pub fn rates(
        &mut self,
        q: &[f64],
        reference: &TaskSample,
        qdot: &mut [f64],
    ) -> Result<Diagnostics> {
        let n = self.model.n_dof();
        self.model.check_state(q)?;
        check_len("qdot", n, qdot.len())?;
        check_finite("reference position", &reference.position)?;
        check_finite("reference velocity", &reference.velocity)?;
        let latch = self
            .latch
            .ok_or_else(|| Error::invalid("call sequence", "rates() called before begin_step()"))?;
        let p = Scalars::of(&self.params);
        let mob = self.evaluate_at(q, p.scheme.uses_gradient());
        if !mob.rho.is_finite() {
            return Err(Error::Numerical {
                what: "the kinematics at q are not finite (an angle sum overflows)".into(),
            });
        }
        let ee = self.kin.end_effector();
        let mut d = Diagnostics {
            end_effector: ee,
            conflict: f64::NAN,
            ..Default::default()
        };
        d.rho = mob.rho;
        d.sigma_min = mob.sigma_min;
        d.k = shaping(mob.rho, p.rho_bar);
        d.gamma = latch.gamma;
        d.rho_dot = latch.rho_dot;

        // Primary task: xp* and B = J_p^# = W^-1 J_p^T G_p^+ (Eq. 20). Every
        // n-long buffer below is a slice of length n and J_p is read column by
        // column ([J_p(0, c), J_p(1, c)] are adjacent), so the loops carry no
        // bounds checks.
        let jp = self.kin.jp().as_slice();
        let w = &self.w.as_slice()[..n];
        let mut xp = Vector2::zeros();
        for i in 0..2 {
            d.ep[i] = reference.position[i] - ee[i];
            xp[i] = reference.velocity[i] + p.kp[i] * d.ep[i];
        }
        let (mut g00, mut g01, mut g11) = (0.0, 0.0, 0.0);
        for (col, &wc) in jp.chunks_exact(2).zip(w) {
            g00 += wc * col[0] * col[0];
            g01 += wc * col[0] * col[1];
            g11 += wc * col[1] * col[1];
        }
        let [i00, i01, i11] = pinv_gram2(g00, g01, g11, p.pinv_rtol);
        // b is stored transposed: J_p^# = b^T (n x 2).
        let b = &mut self.b.as_mut_slice()[..2 * n];
        let v1 = &mut self.v1[..n];
        for (((bc, col), &wc), v) in b
            .chunks_exact_mut(2)
            .zip(jp.chunks_exact(2))
            .zip(w)
            .zip(v1.iter_mut())
        {
            let (a0, a1) = (col[0], col[1]);
            bc[0] = wc * (a0 * i00 + a1 * i01);
            bc[1] = wc * (a0 * i01 + a1 * i11);
            *v = bc[0] * xp[0] + bc[1] * xp[1];
        }

        // Secondary task: xs* = K_s e_s (zero desired velocity).
        let mut xs = Vector3::zeros();
        for i in 0..3 {
            d.es[i] = match latch.station {
                StationLatch::Error(e) => e[i],
                StationLatch::Target(x) => x[i] - q[i],
            };
            xs[i] = p.ks[i] * d.es[i];
        }

        // z = (1 - g) y + g lambda W^-1 grad rho.
        fn blend(z: &mut [f64], y: &[f64], w: &[f64], grad: &[f64], g: f64, lambda: f64) {
            for (((zc, &yc), &wc), &gc) in z.iter_mut().zip(y).zip(w).zip(grad) {
                *zc = (1.0 - g) * yc + g * lambda * wc * gc;
            }
        }
        match p.scheme {
            Scheme::MinNorm => self.z.fill(0.0),
            Scheme::ProjectedGradient => {
                for ((zc, &wc), &gc) in self.z.iter_mut().zip(w).zip(&self.grad) {
                    *zc = p.lambda * wc * gc;
                }
            }
            Scheme::RobustTaskPriority | Scheme::Dexterous => {
                self.secondary_pinv(&xs);
                if p.scheme == Scheme::Dexterous {
                    let gk = d.gamma * d.k;
                    blend(
                        &mut self.z,
                        &self.y,
                        self.w.as_slice(),
                        &self.grad,
                        gk,
                        p.lambda,
                    );
                } else {
                    self.z.copy_from_slice(&self.y);
                }
            }
            Scheme::TaskPriority | Scheme::DexterousStrict => {
                let mode = if p.scheme == Scheme::TaskPriority {
                    GramInverse::Pseudo { rtol: p.pinv_rtol }
                } else {
                    GramInverse::Damped {
                        eps: p.damping_eps,
                        mu_max: p.damping_max,
                    }
                };
                let cond = self.restricted_secondary(&xs, mode);
                d.conflict = cond.sigma_min;
                d.damping = cond.damping;
                if p.scheme == Scheme::TaskPriority {
                    self.z.copy_from_slice(&self.y);
                } else {
                    // Predicted d rho/dt of the station-keeping solution alone.
                    self.project_y_into_z();
                    let mut rho_dot = 0.0;
                    for ((&gc, &vc), &zc) in self.grad.iter().zip(&self.v1).zip(&self.z) {
                        rho_dot += gc * (vc + zc);
                    }
                    d.rho_dot = rho_dot;
                    d.gamma = smooth_gamma(rho_dot, p.switch_width);
                    let gk = d.gamma * d.k;
                    blend(
                        &mut self.z,
                        &self.y,
                        self.w.as_slice(),
                        &self.grad,
                        gk,
                        p.lambda,
                    );
                }
            }
        }
        // q' = v1 + P z, P z = z - J_p^# (J_p z).
        let jp = self.kin.jp().as_slice();
        let (z, v1, b) = (&self.z[..n], &self.v1[..n], &self.b.as_slice()[..2 * n]);
        let mut jz = [0.0; 2];
        for (col, &zc) in jp.chunks_exact(2).zip(z) {
            jz[0] += col[0] * zc;
            jz[1] += col[1] * zc;
        }
        let mut finite = true;
        for (((out, &vc), &zc), bc) in qdot.iter_mut().zip(v1).zip(z).zip(b.chunks_exact(2)) {
            *out = vc + zc - (bc[0] * jz[0] + bc[1] * jz[1]);
            finite &= out.is_finite();
        }
        if !finite {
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

    /// Kinematics and mobility index (and its gradient if `need_grad`) at `q`,
    /// reusing the last evaluation when `q` is bit-for-bit the same state.
    fn evaluate_at(&mut self, q: &[f64], need_grad: bool) -> Mobility {
        let same = self.kin_valid
            && self
                .kin_q
                .iter()
                .zip(q)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if !same {
            self.kin.update(&self.model, q);
            self.kin_q.copy_from_slice(q);
            self.kin_valid = true;
            self.mob_at_q = None;
            self.grad_valid = false;
        }
        if need_grad && !self.grad_valid {
            let m = mobility_gradient_fast(&self.kin, &mut self.mob, &mut self.grad, false);
            self.mob_at_q = Some(m);
            self.grad_valid = true;
        }
        match self.mob_at_q {
            Some(m) => m,
            None => {
                let m = mobility_fast(&self.kin, &mut self.mob, false);
                self.mob_at_q = Some(m);
                m
            }
        }
    }

    /// `y = J_s^# xs*` with `J_s = [I 0]` and the weighted pseudoinverse (Eq. 20).
    fn secondary_pinv(&mut self, xs: &Vector3<f64>) {
        let s = self.gsi * xs;
        let (head, tail) = self.y.split_at_mut(VEHICLE_DOF);
        for ((yi, &wi), &si) in head.iter_mut().zip(self.w.as_slice()).zip(s.iter()) {
            *yi = wi * si;
        }
        for yi in tail {
            *yi = 0.0;
        }
    }

    /// `y = Jh_s^# (xs* - J_s v1)`, `Jh_s = J_s P` (Eq. 10), inverted in `mode`
    /// on the Gram matrix normalised by `diag(J_s W^-1 J_s^T)`.
    fn restricted_secondary(&mut self, xs: &Vector3<f64>, mode: GramInverse) -> Conditioning {
        let n = self.model.n_dof();
        let jp = self.kin.jp().as_slice();
        let w = &self.w.as_slice()[..n];
        let b = &self.b.as_slice()[..2 * n];
        // Jh_s = J_s - J_s B^T J_p: row i = e_i^T - b[:, i]^T J_p. Column c of
        // Jh_s is jh[3c..3c + 3].
        let jh = &mut self.jh.as_mut_slice()[..3 * n];
        for (hc, col) in jh.chunks_exact_mut(3).zip(jp.chunks_exact(2)) {
            for i in 0..3 {
                hc[i] = -(b[2 * i] * col[0] + b[2 * i + 1] * col[1]);
            }
        }
        for i in 0..3 {
            jh[3 * i + i] += 1.0;
        }
        let mut g = Matrix3::zeros();
        for r in 0..3 {
            for s in r..3 {
                let mut acc = 0.0;
                for (hc, &wc) in jh.chunks_exact(3).zip(w) {
                    acc += hc[r] * wc * hc[s];
                }
                g[(r, s)] = acc;
                g[(s, r)] = acc;
            }
        }
        let (ginv, cond) = match mode {
            GramInverse::Pseudo { .. } => invert_gram(&g, mode),
            GramInverse::Damped { .. } => {
                let dsc = Vector3::new(
                    1.0 / self.w[0].sqrt(),
                    1.0 / self.w[1].sqrt(),
                    1.0 / self.w[2].sqrt(),
                );
                let dm = Matrix3::from_diagonal(&dsc);
                let (gi, cond) = invert_gram(&(dm * g * dm), mode);
                (dm * gi * dm, cond)
            }
        };
        let mut u = *xs;
        for i in 0..3 {
            u[i] -= self.v1[i];
        }
        let s = ginv * u;
        for ((yc, hc), &wc) in self.y[..n].iter_mut().zip(jh.chunks_exact(3)).zip(w) {
            *yc = wc * (hc[0] * s[0] + hc[1] * s[1] + hc[2] * s[2]);
        }
        cond
    }

    /// `z = P y`.
    fn project_y_into_z(&mut self) {
        let n = self.model.n_dof();
        let jp = self.kin.jp().as_slice();
        let (y, b) = (&self.y[..n], &self.b.as_slice()[..2 * n]);
        let mut jy = [0.0; 2];
        for (col, &yc) in jp.chunks_exact(2).zip(y) {
            jy[0] += col[0] * yc;
            jy[1] += col[1] * yc;
        }
        for ((zc, &yc), bc) in self.z[..n].iter_mut().zip(y).zip(b.chunks_exact(2)) {
            *zc = yc - (bc[0] * jy[0] + bc[1] * jy[1]);
        }
    }

    /// The gradient of `rho` from the last evaluation of a gradient scheme.
    pub fn last_gradient(&self) -> &[f64] {
        &self.grad
    }
}
