//! What one evaluation of the resolver saw and decided, and how well its
//! result meets the primary task equation.

use crate::task_model::{END_EFFECTOR_LEN, MAX_TASK_ROWS, MAX_VEHICLE_DOF};

/// Smallest task velocity `|s xp*|` that [`Diagnostics::task_residual`] is
/// taken relative to, in the task velocity's units (m/s for position rows,
/// rad/s for attitude rows): below it (a tool at rest, 1 um/s and 1 urad/s)
/// the residual is `|J_p zeta - s xp*|` in units of 1 um/s (urad/s). The
/// rounding of `J_p zeta` alone is `eps |J_p| |zeta|`, about `4e-17` m/s for
/// the reference system holding station at rest, so a met equation at rest
/// reads about `4e-11`, while the pose task's miss of `4.6e-8` m/s at
/// `|xp*| = 3.1e-9` near the wrist singularity reads `4.6e-2`.
pub const TASK_RESIDUAL_FLOOR: f64 = 1e-6;

/// What one evaluation of the resolver saw and decided. The arrays have room
/// for every model; the entries past the model's sizes are 0. The default is
/// all zeros but `task_scale = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostics {
    /// Mobility index `rho` (Eq. 17) at the evaluated configuration.
    pub rho: f64,
    /// Smallest singular value of the mobility Jacobian (planar: the
    /// collective `J_a` of Sec. 3.2, from its structure, see
    /// [`crate::planar::mobility`]; unitless like `J_a`).
    pub sigma_min: f64,
    /// Shaping function `k(rho)`.
    pub k: f64,
    /// Switch `gamma` (the paper's for `dexterous`, `gamma_s` for
    /// `dexterous-strict`, the paper's rule for the other schemes, unused there).
    pub gamma: f64,
    /// The `d rho/dt` that decided `gamma` (1/s).
    pub rho_dot: f64,
    /// End-effector record at the evaluated configuration
    /// ([`crate::task_model::TaskModel::end_effector`]; planar `[x_e, y_e, alpha_e, 0, ..]`).
    pub end_effector: [f64; END_EFFECTOR_LEN],
    /// Primary-task error `e_p = x_p,d - x_p` (first `m` entries; planar m).
    pub ep: [f64; MAX_TASK_ROWS],
    /// Secondary-task error `e_s = x_s,d - x_s` (first `u` entries; planar
    /// m, m, rad).
    pub es: [f64; MAX_VEHICLE_DOF],
    /// Smallest singular value of the normalised restricted secondary task
    /// `Jh_s` (in `[0, 1]`; `task-priority` and `dexterous-strict` only, else NaN).
    pub conflict: f64,
    /// Largest damping applied to the secondary task (`dexterous-strict`).
    pub damping: f64,
    /// The limit stage's task scale: 1 when the primary task is kept whole
    /// (always, for a model without limits).
    pub task_scale: f64,
    /// Velocity coordinates the limit stage saturated (0 without limits).
    pub saturated: u32,
    /// Relative residual of the primary task equation as solved (Eq. 16:
    /// `J_p zeta = s xp*`, `s` = [`Diagnostics::task_scale`]),
    /// `|J_p zeta - s xp*| / max(|s xp*|, TASK_RESIDUAL_FLOOR)`
    /// ([`TASK_RESIDUAL_FLOOR`]), 2-norms over the `m` task rows (the pose
    /// task mixes m/s and rad/s as `xp*` does), `zeta` the returned velocity:
    /// about `1e-16` to `1e-10` where the equation is met; large where the
    /// resolver could not meet it: a task rank deficient for the rank
    /// tolerance `pinv_rtol` gets the least-squares solution of Eq. (11), and
    /// a Gram matrix that is neither proven well conditioned nor proven of
    /// full rank by its QR leaves a residual of up to `eps cond(G_p)`. Where
    /// the limit stage scales the task (`s < 1`) the residual is that of the
    /// scaled equation, the part given up, `(1 - s) xp*`, is what
    /// `task_scale` reports. Unitless; saturates at `f64::MAX`.
    pub task_residual: f64,
}

/// [`Diagnostics::task_residual`] of `zeta` (`n`) for `J_p` (`m x n`,
/// column-major), `xp*` (`m`) and the task scale `s`: one `m x n`
/// product and two overflow-safe norms on the stack.
pub(crate) fn task_residual(jp: &[f64], zeta: &[f64], xp: &[f64], scale: f64) -> f64 {
    let m = xp.len();
    let mut r = [0.0; MAX_TASK_ROWS];
    let mut t = [0.0; MAX_TASK_ROWS];
    for (col, &zc) in jp.chunks_exact(m).zip(zeta) {
        for (ri, &ji) in r[..m].iter_mut().zip(col) {
            *ri += ji * zc;
        }
    }
    for ((ri, ti), &x) in r[..m].iter_mut().zip(&mut t[..m]).zip(xp) {
        *ti = scale * x;
        *ri -= *ti;
    }
    let rel = norm(&r[..m]) / norm(&t[..m]).max(TASK_RESIDUAL_FLOOR);
    // A NaN (an infinite J_p zeta less an infinite target) saturates too.
    rel.min(f64::MAX)
}

/// `|v|_2`: the sum of squares where it neither overflows nor leaves the
/// normal range, else scaled by `max |v_i|`.
fn norm(v: &[f64]) -> f64 {
    let ss: f64 = v.iter().map(|&x| x * x).sum();
    if ss.is_finite() && ss >= f64::MIN_POSITIVE {
        return ss.sqrt();
    }
    let a = v.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
    if a == 0.0 || !a.is_finite() {
        return a;
    }
    a * v.iter().map(|&x| (x / a) * (x / a)).sum::<f64>().sqrt()
}

impl Default for Diagnostics {
    fn default() -> Self {
        Diagnostics {
            rho: 0.0,
            sigma_min: 0.0,
            k: 0.0,
            gamma: 0.0,
            rho_dot: 0.0,
            end_effector: [0.0; END_EFFECTOR_LEN],
            ep: [0.0; MAX_TASK_ROWS],
            es: [0.0; MAX_VEHICLE_DOF],
            conflict: 0.0,
            damping: 0.0,
            task_scale: 1.0,
            saturated: 0,
            task_residual: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_residual_norms_neither_overflow_nor_underflow() {
        for scale in [1e-300, 1e-160, 1.0, 1e160, 1e300] {
            let v = [3.0 * scale, -4.0 * scale];
            let want = 5.0 * scale;
            assert!(
                (norm(&v) - want).abs() <= 4.0 * f64::EPSILON * want,
                "{scale:e}"
            );
        }
        assert_eq!(norm(&[0.0, 0.0]), 0.0);
        // J = [1 0; 0 2], zeta = [1, 1], xp* = [1, 1]: r = [0, 1].
        let jp = [1.0, 0.0, 0.0, 2.0];
        let r = task_residual(&jp, &[1.0, 1.0], &[1.0, 1.0], 1.0);
        assert!((r - 1.0 / 2f64.sqrt()).abs() <= 1e-15, "{r}");
        // Scaled by s = 0.5: r = [0.5, 1.5] against |[0.5, 0.5]|.
        let r = task_residual(&jp, &[1.0, 1.0], &[1.0, 1.0], 0.5);
        assert!((r - (2.5f64 / 0.5).sqrt()).abs() <= 1e-14, "{r}");
        // At rest the floor: |[1e-12, 0]| / 1e-6.
        let r = task_residual(&jp, &[1e-12, 0.0], &[0.0, 0.0], 1.0);
        assert!((r - 1e-6).abs() <= 1e-21, "{r}");
        // An overflowing product saturates.
        let r = task_residual(&jp, &[f64::MAX, f64::MAX], &[1.0, 1.0], 1.0);
        assert_eq!(r, f64::MAX);
    }
}
