//! The primary task's weighted pseudoinverse `J_p^# = W^-1 J_p^T G_p^+`
//! (Eq. 20, `G_p = J_p W^-1 J_p^T`) and its projector `P = I - J_p^# J_p`,
//! for the schemes of [`crate::resolver::schemes`]: through `G_p^-1` where
//! `G_p` is proven to be within [`GRAM_MAX_COND`], otherwise by the
//! Householder QR of `(J_p W^-1/2)^T` (the orthogonal route), and where that
//! factor cannot be proven of full rank either, through the
//! eigen-decomposition of `G_p` with the rank tolerance (Eq. 11).
//!
//! Forming `G_p` squares the condition number of `J_p W^-1/2` (`2e8` for the
//! pose task near the wrist singularity with the vehicle-attitude weight
//! `1e-8`): a solution through `G_p^-1` satisfies `J_p q' = xp*` to about
//! `eps cond(G_p)` relative, the QR's to `eps cond(G_p)^1/2`
//! (`tests/task_equation.rs`). On the orthogonal route `P` is applied in the
//! QR's orthonormal basis; through `G_p^-1`, one step of iterative
//! refinement of `J_p q' = xp*` follows the projection for tasks of 3 or
//! more rows ([`PrimaryInverse::compose`]). The order of every sum is that
//! of the planar resolver before it became generic, so the planar case
//! study gives the same numbers (`tests/planar_golden.rs`). Buffers are
//! sized at construction; nothing here allocates afterwards.

use crate::linalg::{gram_inverse_conditioned, pinv_gram_dyn, MAX_GRAM};
use crate::resolver::limits::qr::RestrictedQr;

/// Largest condition number of the primary Gram matrix `G_p = J_p W^-1 J_p^T`
/// inverted as such (Eq. 20): a solution through `G_p^-1` satisfies
/// `J_p q' = xp*` to about `eps cond(G_p)` relative, `2e-12` here. Beyond it
/// (the pose task with the vehicle-attitude weight `1e-8` near the wrist
/// singularity reaches `2e8`) `J_p^#` comes from the Householder QR of
/// `(J_p W^-1/2)^T`, whose error is `eps cond(J_p W^-1/2) = eps cond(G_p)^1/2`.
pub const GRAM_MAX_COND: f64 = 1e4;

/// Relative residual `|J_p q' - xp*| / |xp*|` below which the Gram route's
/// result is kept as it is, without the refinement step.
pub const REFINE_BELOW: f64 = 1e-12;

/// `J_p^#` of the last [`PrimaryInverse::factor`] and the means to apply `P`.
#[derive(Debug, Clone)]
pub(crate) struct PrimaryInverse {
    /// `sqrt(diag(W^-1))` (`n`).
    sw: Vec<f64>,
    /// Every coordinate, for the QR of the whole primary task.
    all: Vec<bool>,
    /// The QR of `(J_p W^-1/2)^T` of the last factor, when `orthogonal`.
    qr: RestrictedQr,
    /// Whether the last factor took the QR route (`G_p` not proven to be
    /// within [`GRAM_MAX_COND`], the QR proven of full rank).
    orthogonal: bool,
    /// `G_p` of the last factor (`m x m`, column-major).
    g: [f64; MAX_GRAM * MAX_GRAM],
    /// `J_p^#` transposed: `b[c * m + r] = (J_p^#)(c, r)`.
    b: Vec<f64>,
}

impl PrimaryInverse {
    /// Buffers for `m` task rows and `n` velocity coordinates, unweighted.
    pub(crate) fn new(m: usize, n: usize) -> Self {
        PrimaryInverse {
            sw: vec![1.0; n],
            all: vec![true; n],
            qr: RestrictedQr::new(m, n),
            orthogonal: false,
            g: [0.0; MAX_GRAM * MAX_GRAM],
            b: vec![0.0; m * n],
        }
    }

    /// Take `W^-1 = diag(w)` (length `n`).
    pub(crate) fn set_weights(&mut self, w: &[f64]) {
        for (s, &wc) in self.sw.iter_mut().zip(w) {
            *s = wc.sqrt();
        }
    }

    /// `J_p^#` transposed (see [`PrimaryInverse`]'s `b`).
    pub(crate) fn pinv_transposed(&self) -> &[f64] {
        &self.b
    }

    /// `G_p` (`m x m`) when the last factor went through it: the primary
    /// Gram matrix of a well-conditioned task, `None` on the orthogonal route.
    pub(crate) fn gram(&self, m: usize) -> Option<&[f64]> {
        (!self.orthogonal).then_some(&self.g[..m * m])
    }

    /// `J_p^#` of `jp` (`m x n`, column-major) with `W^-1 = diag(w)` and the
    /// rank tolerance `rtol`, and `v1 = J_p^# xp*` (`n`).
    #[inline(always)]
    pub(crate) fn factor(
        &mut self,
        m: usize,
        jp: &[f64],
        w: &[f64],
        rtol: f64,
        xp: &[f64],
        v1: &mut [f64],
    ) {
        let n = w.len();
        // B = J_p^# = W^-1 J_p^T G_p^+ (Eq. 20), v1 = B xp*. J_p is read
        // column by column, every n-long buffer is a slice of length n: the
        // loops carry no bounds checks.
        let g = &mut self.g;
        g.fill(0.0);
        for (col, &wc) in jp.chunks_exact(m).zip(w) {
            for r in 0..m {
                for s in r..m {
                    g[r + s * m] += wc * col[r] * col[s];
                }
            }
        }
        for r in 0..m {
            for s in r + 1..m {
                g[s + r * m] = g[r + s * m];
            }
        }
        let mut gi = [0.0; MAX_GRAM * MAX_GRAM];
        self.orthogonal = !gram_inverse_conditioned(m, g, rtol, GRAM_MAX_COND, &mut gi);
        if self.orthogonal {
            self.orthogonal =
                primary_by_qr(&mut self.qr, &self.sw, &self.all, &mut self.b, m, jp, rtol);
            if !self.orthogonal {
                // Rank deficient or nearly so: the eigen-decomposition of
                // G_p decides the rank (Eq. 11 with the tolerance).
                pinv_gram_dyn(m, g, rtol, &mut gi);
            }
        }
        let b = &mut self.b[..m * n];
        let v1 = &mut v1[..n];
        if self.orthogonal {
            for (bc, v) in b.chunks_exact(m).zip(v1.iter_mut()) {
                let mut acc = bc[0] * xp[0];
                for r in 1..m {
                    acc += bc[r] * xp[r];
                }
                *v = acc;
            }
            return;
        }
        for (((bc, col), &wc), v) in b
            .chunks_exact_mut(m)
            .zip(jp.chunks_exact(m))
            .zip(w)
            .zip(v1.iter_mut())
        {
            for r in 0..m {
                let gr = &gi[r * m..r * m + m];
                let mut acc = col[0] * gr[0];
                for s in 1..m {
                    acc += col[s] * gr[s];
                }
                bc[r] = wc * acc;
            }
            let mut acc = bc[0] * xp[0];
            for r in 1..m {
                acc += bc[r] * xp[r];
            }
            *v = acc;
        }
    }

    /// `z = P y` (`n` each) for the `jp` of the last factor.
    #[inline(always)]
    pub(crate) fn project(&mut self, m: usize, jp: &[f64], y: &[f64], z: &mut [f64]) {
        let n = self.sw.len();
        if self.orthogonal {
            self.qr.project(y, &self.sw, z);
            return;
        }
        let (y, b) = (&y[..n], &self.b[..m * n]);
        let mut jy = [0.0; MAX_GRAM];
        for (col, &yc) in jp.chunks_exact(m).zip(y) {
            for r in 0..m {
                jy[r] += col[r] * yc;
            }
        }
        for ((zc, &yc), bc) in z[..n].iter_mut().zip(y).zip(b.chunks_exact(m)) {
            let mut acc = bc[0] * jy[0];
            for r in 1..m {
                acc += bc[r] * jy[r];
            }
            *zc = yc - acc;
        }
    }

    /// `q' = v1 + P z` into `qdot` (`n` each) for the `jp` and `xp*` of the
    /// last factor; through `G_p^-1`, for 3 or more task rows, followed by one
    /// step of iterative refinement of `J_p q' = xp*`.
    #[inline(always)]
    pub(crate) fn compose(
        &mut self,
        m: usize,
        jp: &[f64],
        xp: &[f64],
        v1: &[f64],
        z: &[f64],
        qdot: &mut [f64],
    ) {
        let n = self.sw.len();
        // q' = v1 + P z, P z = z - J_p^# (J_p z).
        if self.orthogonal {
            self.qr.project(z, &self.sw, &mut qdot[..n]);
            for (o, &vc) in qdot[..n].iter_mut().zip(v1) {
                *o += vc;
            }
            return;
        }
        let (z, v1, b) = (&z[..n], &v1[..n], &self.b[..m * n]);
        let mut jz = [0.0; MAX_GRAM];
        for (col, &zc) in jp.chunks_exact(m).zip(z) {
            for r in 0..m {
                jz[r] += col[r] * zc;
            }
        }
        for (((o, &vc), &zc), bc) in qdot[..n].iter_mut().zip(v1).zip(z).zip(b.chunks_exact(m)) {
            let mut acc = bc[0] * jz[0];
            for r in 1..m {
                acc += bc[r] * jz[r];
            }
            *o = vc + zc - acc;
        }
        // One step of iterative refinement of J_p q' = xp* (Higham, Accuracy
        // and Stability of Numerical Algorithms, Sec. 12.1): through G_p^-1,
        // P z keeps a part eps cond(G_p) |J_p z| in the task space, which a
        // large null-space demand (the gradient) makes large beside a small
        // |xp*|; q' - J_p^# r, r = J_p q' - xp*, moves q' along the range of
        // W^-1 J_p^T only and leaves (I - J_p J_p^#) r, of order
        // eps cond(G_p) |r|. A 2-row task (the planar model of Sec. 4) keeps
        // Eq. (20) as printed: its task-priority case study amplifies any
        // rounding change to 1e2 (tests/planar_golden.rs holds it bit for bit).
        if m == 2 {
            return;
        }
        let mut r = [0.0; MAX_GRAM];
        for (col, &qc) in jp.chunks_exact(m).zip(&qdot[..n]) {
            for i in 0..m {
                r[i] += col[i] * qc;
            }
        }
        let (mut rr, mut xx) = (0.0, 0.0);
        for i in 0..m {
            r[i] -= xp[i];
            rr += r[i] * r[i];
            xx += xp[i] * xp[i];
        }
        if rr > REFINE_BELOW * REFINE_BELOW * xx {
            for (o, bc) in qdot[..n].iter_mut().zip(b.chunks_exact(m)) {
                let mut acc = bc[0] * r[0];
                for i in 1..m {
                    acc += bc[i] * r[i];
                }
                *o -= acc;
            }
        }
    }
}

/// `J_p^# = W^1/2 (J_p W^-1/2)^+` into `b` (transposed, as
/// [`PrimaryInverse::pinv_transposed`]) by the Householder QR
/// `(J_p W^-1/2)^T = Q R` (`sw = sqrt(diag(W^-1))`): `(J_p W^-1/2)^+ = Q R^-T`
/// (Eq. 20 without forming `G_p`), column `r` of `J_p^#` is
/// `W^-1/2 Q R^-T e_r`. `false` (`b` untouched) unless the factor is proven of
/// full rank for `rtol`.
#[inline(always)]
fn primary_by_qr(
    qr: &mut RestrictedQr,
    sw: &[f64],
    all: &[bool],
    b: &mut [f64],
    m: usize,
    jp: &[f64],
    rtol: f64,
) -> bool {
    qr.factor(m, jp, sw, all);
    if !qr.proven_full_rank(rtol) {
        return false;
    }
    for r in 0..m {
        let mut e = [0.0; MAX_GRAM];
        e[r] = 1.0;
        qr.apply(&e[..m], sw, |c, v| b[c * m + r] = v);
    }
    true
}
