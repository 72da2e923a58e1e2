//! The algebra of the six redundancy-resolution schemes (Eqs. 2, 4, 10, 16,
//! 19 and `dexterous-strict`; see [`crate::resolver`] for the table and the
//! reasons), once, for any task rows `m`, vehicle rows `u` and system size
//! `n`: the planar model of Sec. 4 is `m = 2, u = 3`, the spatial
//! one `m = 3` or `6`, `u` = the commanded vehicle DOFs.
//!
//! The inputs are the primary Jacobian `J_p` (`m x n`, column-major), the
//! secondary Jacobian `J_s = [I_u 0]` (implicit), `W^-1 = diag(w)`, the
//! closed-loop task velocities `xp*` (`m`) and `xs*` (`u`) of Eq. (16), the
//! mobility gradient (`n`), `k(rho)` and the switch `gamma`. The result is
//! written as `q' = v1 + P z` with `v1 = J_p^# xp*` and
//! `P = I - J_p^# J_p`; [`SchemeWorkspace::v1`] and [`SchemeWorkspace::z`]
//! hand both parts out (the limit stage of [`crate::resolver`] takes them).
//!
//! Every inverse is taken on an `m x m` or `u x u` Gram matrix (at most
//! [`crate::linalg::MAX_GRAM`] = 6) on the stack, with the inverses of
//! [`crate::linalg`], but the primary one where its Gram matrix
//! `G_p = J_p W^-1 J_p^T` is not proven to be within [`GRAM_MAX_COND`]:
//! there `J_p^#` comes from the Householder QR of `(J_p W^-1/2)^T` and `P`
//! is applied in its orthonormal basis (the primary task's inverse and
//! projector, `src/resolver/primary.rs`; `tests/task_equation.rs`). The
//! order of every sum is that of the planar resolver before it became
//! generic, so the planar case study gives the same numbers
//! (`tests/planar_golden.rs`). Buffers are sized at construction;
//! [`SchemeWorkspace::solve`] does not allocate.

use std::ffi::CStr;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::linalg::{
    cholesky_inverse, invert_gram_dyn, pencil_extreme_eigenvalues, Conditioning, GramInverse,
    MAX_GRAM,
};
use crate::resolver::primary::PrimaryInverse;
use crate::resolver::shaping::smooth_gamma;

pub use super::primary::{GRAM_MAX_COND, REFINE_BELOW};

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
    /// non-self-referential switch (see [`crate::resolver`]).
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

    /// The scheme of the case studies, the CLI, the C API's defaults and the
    /// FMUs' `scheme` parameter when none is chosen: `dexterous-strict`, the
    /// one whose reference a torque-controlled vehicle can track (Eq. 19 as
    /// printed, [`Scheme::Dexterous`], saturates the actuators through the
    /// dynamics).
    pub const DEFAULT: Scheme = Scheme::DexterousStrict;

    /// The names of [`Scheme::ALL`], in order: the one table of the schemes'
    /// names (CLI, C API, FMUs).
    pub const NAMES: [&'static str; 6] = [
        "min-norm",
        "projected-gradient",
        "task-priority",
        "robust-task-priority",
        "dexterous",
        "dexterous-strict",
    ];

    /// [`Scheme::NAMES`] as C strings, for the C API and the FMUs.
    pub const C_NAMES: [&'static CStr; 6] = [
        c"min-norm",
        c"projected-gradient",
        c"task-priority",
        c"robust-task-priority",
        c"dexterous",
        c"dexterous-strict",
    ];

    /// The scheme's name (`min-norm`, `projected-gradient`, ...).
    pub fn name(self) -> &'static str {
        Scheme::NAMES[self as usize]
    }

    /// The scheme's name as a C string.
    pub fn c_name(self) -> &'static CStr {
        Scheme::C_NAMES[self as usize]
    }

    /// A one-line description: the equation and what it does.
    pub fn description(self) -> &'static str {
        match self {
            Scheme::MinNorm => "Eq. 2: weighted minimum norm",
            Scheme::ProjectedGradient => "Eq. 4: projected gradient ascending the mobility index",
            Scheme::TaskPriority => "Eq. 10: task priority, closed loop",
            Scheme::RobustTaskPriority => "Eq. 16: singularity-robust task priority, closed loop",
            Scheme::Dexterous => "Eq. 19 as printed: dexterous task priority",
            Scheme::DexterousStrict => {
                "Eq. 19 with strict station keeping and a continuous, non-self-referential switch"
            }
        }
    }

    /// The scheme with enum value `v`.
    pub fn from_index(v: u32) -> Option<Scheme> {
        Scheme::ALL.get(v as usize).copied()
    }

    /// Whether the scheme reads the mobility gradient (Eqs. 4, 19).
    pub fn uses_gradient(self) -> bool {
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
                known: &Scheme::NAMES,
            })
    }
}

/// The scalar settings of the schemes (see
/// [`crate::resolver::ResolverParams`] for their meaning and ranges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SchemeSettings {
    /// The scheme.
    pub scheme: Scheme,
    /// Gradient gain `lambda` (Eqs. 4, 19).
    pub lambda: f64,
    /// Relative eigenvalue tolerance of the Moore-Penrose inverses.
    pub pinv_rtol: f64,
    /// `dexterous-strict`: width `eps` of the damped region.
    pub damping_eps: f64,
    /// `dexterous-strict`: largest damping factor `mu_max`.
    pub damping_max: f64,
    /// `dexterous-strict`: width `delta` of the continuous switch (1/s).
    pub switch_width: f64,
}

/// The per-evaluation inputs of [`SchemeWorkspace::solve`].
#[derive(Debug, Clone, Copy)]
pub struct SchemeInput<'a> {
    /// `J_p`, `m x n` column-major (entry `(r, c)` at `c * m + r`).
    pub jp: &'a [f64],
    /// `xp* = xp_d' + K_p e_p` (`m`).
    pub xp: &'a [f64],
    /// `xs* = K_s e_s` (`u`).
    pub xs: &'a [f64],
    /// `grad rho` over the velocity coordinates (`n`; read by the gradient
    /// schemes only).
    pub grad: &'a [f64],
    /// Shaping function `k(rho)`.
    pub k: f64,
    /// The paper's switch `gamma` latched for the step.
    pub gamma: f64,
}

/// What the scheme decided besides `q'`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SchemeOutcome {
    /// Smallest singular value of the normalised restricted secondary task
    /// (`task-priority`, `dexterous-strict`; NaN for the others).
    pub conflict: f64,
    /// Largest damping applied to the secondary task (`dexterous-strict`).
    pub damping: f64,
    /// The switch used: `gamma` as given, `gamma_s` for `dexterous-strict`.
    pub gamma: f64,
    /// `dexterous-strict`: the predicted `rho'_s` that decided `gamma_s`.
    pub rho_dot: Option<f64>,
}

/// Buffers of the schemes for one `(m, u, n)`, and the weights: see the
/// module docs.
#[derive(Debug, Clone)]
pub struct SchemeWorkspace {
    m: usize,
    u: usize,
    n: usize,
    /// `diag(W^-1)` (`n`; ones when unweighted).
    w: Vec<f64>,
    /// `(J_s W^-1 J_s^T)^+` (`u x u`, column-major), constant (Eq. 20 for
    /// `J_s = [I 0]`).
    gsi: [f64; MAX_GRAM * MAX_GRAM],
    /// `J_p^#` and the projector `P` of the last solve.
    primary: PrimaryInverse,
    v1: Vec<f64>,
    z: Vec<f64>,
    y: Vec<f64>,
    /// `Jh_s = J_s P` (`u x n`, column-major).
    jh: Vec<f64>,
}

impl SchemeWorkspace {
    /// A workspace for `m` task rows, `u` vehicle rows and `n` velocity
    /// coordinates (`1 <= m, u <= 6`, `u <= n`), with `W^-1 = diag(w)`
    /// (length `n`, entries > 0).
    pub fn new(m: usize, u: usize, n: usize, w: &[f64], pinv_rtol: f64) -> Result<Self> {
        if !(1..=MAX_GRAM).contains(&m) || !(1..=MAX_GRAM).contains(&u) || u > n {
            return Err(Error::invalid(
                "model",
                format!(
                    "the schemes take 1 to {MAX_GRAM} task rows and vehicle rows and at least \
                     as many coordinates as vehicle rows, got m = {m}, u = {u}, n = {n}"
                ),
            ));
        }
        let mut ws = SchemeWorkspace {
            m,
            u,
            n,
            w: vec![1.0; n],
            gsi: [0.0; MAX_GRAM * MAX_GRAM],
            primary: PrimaryInverse::new(m, n),
            v1: vec![0.0; n],
            z: vec![0.0; n],
            y: vec![0.0; n],
            jh: vec![0.0; u * n],
        };
        ws.set_weights(w, pinv_rtol)?;
        Ok(ws)
    }

    /// Replace `W^-1 = diag(w)` (length `n`); does not allocate.
    pub fn set_weights(&mut self, w: &[f64], pinv_rtol: f64) -> Result<()> {
        crate::error::check_len("winv", self.n, w.len())?;
        self.w.copy_from_slice(w);
        self.primary.set_weights(w);
        let u = self.u;
        let mut gs = [0.0; MAX_GRAM * MAX_GRAM];
        for i in 0..u {
            gs[i * u + i] = w[i];
        }
        invert_gram_dyn(
            u,
            &gs,
            GramInverse::Pseudo { rtol: pinv_rtol },
            &mut self.gsi,
        );
        Ok(())
    }

    /// `diag(W^-1)`.
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// `v1 = J_p^# xp*` of the last [`SchemeWorkspace::solve`] (`n`).
    pub fn v1(&self) -> &[f64] {
        &self.v1
    }

    /// The null-space demand `z` of the last [`SchemeWorkspace::solve`]
    /// (`n`): `q' = v1 + P z`.
    pub fn z(&self) -> &[f64] {
        &self.z
    }

    /// `J_p^#` of the last [`SchemeWorkspace::solve`], transposed: entry
    /// `(c, r)` of the `n x m` `J_p^#` at `c * m + r`.
    pub fn primary_pinv_transposed(&self) -> &[f64] {
        self.primary.pinv_transposed()
    }

    /// `q' = v1 + P z` of `scheme` for `input` (see the module docs), into
    /// `qdot` (length `n`). Does not allocate.
    pub fn solve(
        &mut self,
        settings: &SchemeSettings,
        input: &SchemeInput<'_>,
        qdot: &mut [f64],
    ) -> SchemeOutcome {
        // The sizes of the models we have, as constants: the loops over the
        // task and vehicle rows unroll (one copy of the source).
        match (self.m, self.u) {
            (2, 3) => self.solve_sized(2, 3, settings, input, qdot),
            (3, 4) => self.solve_sized(3, 4, settings, input, qdot),
            (3, 6) => self.solve_sized(3, 6, settings, input, qdot),
            (6, 4) => self.solve_sized(6, 4, settings, input, qdot),
            (6, 6) => self.solve_sized(6, 6, settings, input, qdot),
            (m, u) => self.solve_sized(m, u, settings, input, qdot),
        }
    }

    #[inline(always)]
    fn solve_sized(
        &mut self,
        m: usize,
        u: usize,
        p: &SchemeSettings,
        input: &SchemeInput<'_>,
        qdot: &mut [f64],
    ) -> SchemeOutcome {
        let n = self.n;
        let jp = &input.jp[..m * n];
        let xp = &input.xp[..m];
        let xs = &input.xs[..u];
        let w = &self.w[..n];
        let mut out = SchemeOutcome {
            conflict: f64::NAN,
            damping: 0.0,
            gamma: input.gamma,
            rho_dot: None,
        };

        // Primary task: J_p^# (Eq. 20) and v1 = J_p^# xp*.
        self.primary.factor(m, jp, w, p.pinv_rtol, xp, &mut self.v1);

        // z = (1 - g) y + g lambda W^-1 grad rho.
        fn blend(z: &mut [f64], y: &[f64], w: &[f64], grad: &[f64], g: f64, lambda: f64) {
            for (((zc, &yc), &wc), &gc) in z.iter_mut().zip(y).zip(w).zip(grad) {
                *zc = (1.0 - g) * yc + g * lambda * wc * gc;
            }
        }
        match p.scheme {
            Scheme::MinNorm => self.z.fill(0.0),
            Scheme::ProjectedGradient => {
                for ((zc, &wc), &gc) in self.z.iter_mut().zip(w).zip(input.grad) {
                    *zc = p.lambda * wc * gc;
                }
            }
            Scheme::RobustTaskPriority | Scheme::Dexterous => {
                self.secondary_pinv(u, xs);
                if p.scheme == Scheme::Dexterous {
                    let gk = input.gamma * input.k;
                    blend(&mut self.z, &self.y, &self.w, input.grad, gk, p.lambda);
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
                // The primary Gram matrix, for the conflict of a
                // well-conditioned primary task (`damped_secondary_inverse`).
                let cond = self.restricted_secondary(m, u, jp, xs, mode, u >= 4);
                out.conflict = cond.sigma_min;
                out.damping = cond.damping;
                if p.scheme == Scheme::TaskPriority {
                    self.z.copy_from_slice(&self.y);
                } else {
                    // Predicted d rho/dt of the station-keeping solution alone.
                    self.project_y_into_z(m, jp);
                    let mut rho_dot = 0.0;
                    for ((&gc, &vc), &zc) in input.grad.iter().zip(&self.v1).zip(&self.z) {
                        rho_dot += gc * (vc + zc);
                    }
                    out.rho_dot = Some(rho_dot);
                    out.gamma = smooth_gamma(rho_dot, p.switch_width);
                    let gk = out.gamma * input.k;
                    blend(&mut self.z, &self.y, &self.w, input.grad, gk, p.lambda);
                }
            }
        }
        // q' = v1 + P z.
        self.primary
            .compose(m, jp, xp, &self.v1, &self.z, &mut qdot[..n]);
        out
    }

    /// `y = J_s^# xs*` with `J_s = [I_u 0]` and the weighted pseudoinverse
    /// (Eq. 20).
    #[inline(always)]
    fn secondary_pinv(&mut self, u: usize, xs: &[f64]) {
        let (head, tail) = self.y.split_at_mut(u);
        for (i, (yi, &wi)) in head.iter_mut().zip(&self.w).enumerate() {
            // Row i of the column-major u x u inverse, times xs*.
            let mut terms = self.gsi[i..].iter().step_by(u).zip(xs).map(|(g, x)| g * x);
            let mut s = terms.next().unwrap_or(0.0);
            for t in terms {
                s += t;
            }
            *yi = wi * s;
        }
        tail.fill(0.0);
    }

    /// `y = Jh_s^# (xs* - J_s v1)`, `Jh_s = J_s P` (Eq. 10), inverted in
    /// `mode` on the Gram matrix normalised by `diag(J_s W^-1 J_s^T)`.
    #[inline(always)]
    fn restricted_secondary(
        &mut self,
        m: usize,
        u: usize,
        jp: &[f64],
        xs: &[f64],
        mode: GramInverse,
        use_primary: bool,
    ) -> Conditioning {
        let n = self.n;
        let w = &self.w[..n];
        let b = &self.primary.pinv_transposed()[..m * n];
        let primary = if use_primary {
            self.primary.gram(m)
        } else {
            None
        };
        // Jh_s = J_s - J_s B^T J_p: row i = e_i^T - b[:, i]^T J_p. Column c of
        // Jh_s is jh[u c..u c + u].
        let jh = &mut self.jh[..u * n];
        for (hc, col) in jh.chunks_exact_mut(u).zip(jp.chunks_exact(m)) {
            for i in 0..u {
                let bi = &b[m * i..m * i + m];
                let mut acc = bi[0] * col[0];
                for r in 1..m {
                    acc += bi[r] * col[r];
                }
                hc[i] = -acc;
            }
        }
        for i in 0..u {
            jh[u * i + i] += 1.0;
        }
        let mut g = [0.0; MAX_GRAM * MAX_GRAM];
        for r in 0..u {
            for s in r..u {
                let mut acc = 0.0;
                for (hc, &wc) in jh.chunks_exact(u).zip(w) {
                    acc += hc[r] * wc * hc[s];
                }
                g[r + s * u] = acc;
                g[s + r * u] = acc;
            }
        }
        // G' = D G D, D = diag(J_s W^-1 J_s^T)^-1/2: the Gram matrix of the
        // secondary task normalised by its own scale, eigenvalues in [0, 1].
        let mut dsc = [0.0; MAX_GRAM];
        for (d, &wi) in dsc[..u].iter_mut().zip(w) {
            *d = 1.0 / wi.sqrt();
        }
        let mut gs = [0.0; MAX_GRAM * MAX_GRAM];
        for c in 0..u {
            for r in 0..u {
                gs[r + c * u] = dsc[r] * g[r + c * u] * dsc[c];
            }
        }
        let mut ginv = [0.0; MAX_GRAM * MAX_GRAM];
        let cond = match mode {
            GramInverse::Pseudo { .. } => {
                // Eq. (10) inverts G itself; the conflict it reports is that
                // of G', as for dexterous-strict (in [0, 1]).
                let cond = invert_gram_dyn(u, &g, mode, &mut ginv);
                let mut scratch = [0.0; MAX_GRAM * MAX_GRAM];
                let normalised = invert_gram_dyn(u, &gs, mode, &mut scratch);
                Conditioning {
                    sigma_min: normalised.sigma_min,
                    ..cond
                }
            }
            GramInverse::Damped { .. } => {
                // G^-1 = D G'^-1 D.
                let cond = damped_secondary_inverse(m, u, jp, w, primary, &gs, mode, &mut ginv);
                for c in 0..u {
                    for r in 0..u {
                        ginv[r + c * u] = dsc[r] * ginv[r + c * u] * dsc[c];
                    }
                }
                cond
            }
        };
        let mut res = [0.0; MAX_GRAM];
        for i in 0..u {
            res[i] = xs[i] - self.v1[i];
        }
        let mut s = [0.0; MAX_GRAM];
        for (i, si) in s[..u].iter_mut().enumerate() {
            let mut acc = ginv[i] * res[0];
            for j in 1..u {
                acc += ginv[i + j * u] * res[j];
            }
            *si = acc;
        }
        for ((yc, hc), &wc) in self.y[..n].iter_mut().zip(jh.chunks_exact(u)).zip(w) {
            let mut acc = hc[0] * s[0];
            for i in 1..u {
                acc += hc[i] * s[i];
            }
            *yc = wc * acc;
        }
        cond
    }

    /// `z = P y`.
    #[inline(always)]
    fn project_y_into_z(&mut self, m: usize, jp: &[f64]) {
        self.primary.project(m, jp, &self.y, &mut self.z);
    }
}

/// `G'^-1` (or its damped counterpart) of the normalised restricted
/// secondary Gram matrix `gs` (`u x u`) into `ginv`, as
/// `invert_gram_dyn(u, gs, mode, ginv)` gives it. Outside the damped
/// region, with the primary Gram matrix `G_p = primary` of a
/// well-conditioned primary task (`u >= 4`: the Cholesky bound of
/// `invert_gram_dyn`'s fast path, taken here with the same numbers), the
/// conflict `sqrt(lambda_min(G'))` is that of the `m x m` pencil
/// `(G_arm, G_p)`: with `Jh_s = J_s P`, `G' = I - C^T G_p^-1 C`,
/// `C = J_v W_v^1/2` (the vehicle columns of `J_p`), whose eigenvalues
/// other than 1 are those of `I - L^-1 C C^T L^-T = L^-1 G_arm L^-T`
/// (`G_p = L L^T = C C^T + G_arm`, `G_arm` over the other columns), formed
/// without cancellation: an `m x m` eigenproblem instead of the `u x u` one.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn damped_secondary_inverse(
    m: usize,
    u: usize,
    jp: &[f64],
    w: &[f64],
    primary: Option<&[f64]>,
    gs: &[f64],
    mode: GramInverse,
    ginv: &mut [f64],
) -> Conditioning {
    if let (Some(gp), GramInverse::Damped { eps, .. }) = (primary, mode) {
        if cholesky_inverse(u, gs, ginv).is_some_and(|(l, _)| l >= eps * eps) {
            let mut g_arm = [0.0; MAX_GRAM * MAX_GRAM];
            for (col, &wc) in jp.chunks_exact(m).zip(w).skip(u) {
                for r in 0..m {
                    for s in 0..m {
                        g_arm[r + s * m] += wc * col[r] * col[s];
                    }
                }
            }
            if let Some((lo, hi)) = pencil_extreme_eigenvalues(m, &g_arm[..m * m], gp) {
                return Conditioning {
                    sigma_min: lo.max(0.0).sqrt(),
                    sigma_max: hi.max(0.0).sqrt(),
                    rank: u,
                    damping: 0.0,
                };
            }
        }
    }
    invert_gram_dyn(u, gs, mode, ginv)
}

#[cfg(test)]
mod tests;
