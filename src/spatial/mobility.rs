//! The mobility index of a spatial URVM in the arm-only form of Sec. 5 and its
//! analytic gradient (Eqs. 17, 18 corrected, 24).
//!
//! # Index
//! `rho = sqrt(det(J J^T))` with `J = J_m,p` (m x l) the arm columns of the task
//! Jacobian (Sec. 5: the arm's singularities are those of `J_m,p`, whose units
//! are homogeneous for a position task). It is the product of the singular
//! values `sigma_1..sigma_k`, `k = min(m, l)`; when the arm has fewer joints
//! than the task has rows (`l < m`, e.g. the 4-joint Alpha 5 and a 6-D pose
//! task) `det(J J^T)` vanishes identically and we use the same product of
//! singular values, `sqrt(det(J^T J))`, Yoshikawa's measure of the arm's
//! column space. `rho` does not depend on the vehicle's pose: `J_m,p` in `{n}`
//! is `blockdiag(R, R)` times its body-frame value.
//!
//! # Gradient
//! `d rho/d q_i = rho * trace(dJ/dq_i J^+)` (the printed Eq. 18 has `J^T` for
//! `J^+`, which is wrong unless `J J^T = I`), from
//! `d det(A) = det(A) tr(A^-1 dA)`; the same formula holds in the `l < m` form.
//! We evaluate it as `d rho/d q_i = <D, dJ/dq_i>` (Frobenius), with the
//! sensitivity `D = d rho/dJ = rho J^+T = sum_k (prod_{j != k} sigma_j) v_k u_k^T`
//! from the thin SVD `J = sum_k sigma_k v_k u_k^T`. The SVD is one-sided Jacobi
//! (Hestenes) on the `k` rows (or columns) of `J`, which keeps the small
//! singular values to high relative accuracy, so `rho` and `D` stay accurate
//! close to a singularity; `prod_{j != k}` is formed without division. At an
//! exact rank drop the terms of vanishing singular values are omitted (for a
//! redundant arm, `l > m`, `rho` is not differentiable there).
//!
//! `dJ/dq_j` is never formed. With the column rules of
//! [`crate::spatial::kinematics`] (`c` after `j`: `[z_j x Jv_c; z_j x Jw_c]`
//! for a revolute joint `j`; `c` at or before `j`: `[a_c x Jv_j; 0]` for a
//! rotational column `c`) and `x . (y x z) = y . (z x x)`,
//!
//! `d rho/d q_j = [j revolute] z_j . sum_{c > j} A_c + Jv_j . sum_{c <= j} B_c`,
//! `A_c = Jv_c x D_c^v + Jw_c x D_c^w`, `B_c = [c rotational] D_c^v x a_c`,
//!
//! with `D_c^v`, `D_c^w` the linear and angular rows of column `c` of `D`:
//! prefix and suffix sums give the whole gradient in `O(l)` after `D`
//! (`O(k^2 max(m, l))`). The vehicle components of the gradient are zero.
//! Nothing allocates after [`SpatialMobilityWorkspace::new`].

use nalgebra::Vector3;

use crate::spatial::kinematics::SpatialKinematics;

/// The mobility index and the extreme singular values of `J_m,p`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpatialMobility {
    /// `rho` (Eq. 17 on `J_m,p`), units m^k for a position task.
    pub rho: f64,
    /// Smallest singular value of `J_m,p`.
    pub sigma_min: f64,
    /// Largest singular value of `J_m,p`.
    pub sigma_max: f64,
    /// Number of singular values `k = min(m, l)`.
    pub k: usize,
}

impl SpatialMobility {
    /// The normalised index `rho / sigma_max^k` (Sec. 3.2), in `[0, 1]`.
    pub fn normalized(&self) -> f64 {
        if self.sigma_max > 0.0 {
            self.rho / self.sigma_max.powi(self.k as i32)
        } else {
            0.0
        }
    }
}

/// Scratch space of the spatial mobility index; sized for one model.
#[derive(Debug, Clone)]
pub struct SpatialMobilityWorkspace {
    m: usize,
    l: usize,
    k: usize,
    /// `k` vectors of length `max(m, l)`: the rows (m <= l) or columns of `J`,
    /// orthogonalised in place.
    w: Vec<f64>,
    /// The accumulated rotation `Q` (k x k, column-major).
    q: Vec<f64>,
    sigma: Vec<f64>,
    /// `D = d rho / dJ` (m x l, column-major).
    d: Vec<f64>,
}

impl SpatialMobilityWorkspace {
    /// A workspace for `kin`'s model.
    pub fn new(kin: &SpatialKinematics) -> Self {
        let (m, l) = (kin.task_rows(), kin.n_joints());
        let k = m.min(l);
        SpatialMobilityWorkspace {
            m,
            l,
            k,
            w: vec![0.0; k * m.max(l)],
            q: vec![0.0; k * k],
            sigma: vec![0.0; k],
            d: vec![0.0; m * l],
        }
    }

    /// `D = d rho / dJ_m,p` (m x l, column-major) of the last gradient
    /// evaluation.
    pub fn sensitivity(&self) -> &[f64] {
        &self.d
    }
}

/// Orthogonalise the `k` vectors of length `len` in `w` by plane rotations,
/// accumulating them into `q` (one-sided Jacobi); returns the number of
/// sweeps. A pair counts as orthogonal when `|w_a . w_b| <= len eps |w_a| |w_b|`,
/// the rounding level of the dot product itself (a tighter test can cycle
/// without end on rounding noise).
fn hestenes(w: &mut [f64], q: &mut [f64], k: usize, len: usize) -> usize {
    let tol = len as f64 * f64::EPSILON;
    q.fill(0.0);
    for i in 0..k {
        q[i * k + i] = 1.0;
    }
    // Squared norms, updated by each rotation (`alpha - t gamma`,
    // `beta + t gamma`) instead of recomputed.
    let mut norm2 = [0.0f64; 6];
    for (a, n2) in norm2.iter_mut().enumerate().take(k) {
        *n2 = w[a * len..(a + 1) * len].iter().map(|x| x * x).sum();
    }
    for sweep in 0..MAX_SWEEPS {
        let mut rotated = false;
        for a in 0..k {
            for b in (a + 1)..k {
                let (alpha, beta) = (norm2[a], norm2[b]);
                let gamma: f64 = w[a * len..(a + 1) * len]
                    .iter()
                    .zip(&w[b * len..(b + 1) * len])
                    .map(|(x, y)| x * y)
                    .sum();
                if gamma == 0.0 || gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                norm2[a] = alpha - t * gamma;
                norm2[b] = beta + t * gamma;
                for (vecs, n) in [(&mut *w, len), (&mut *q, k)] {
                    for t in 0..n {
                        let (x, y) = (vecs[a * n + t], vecs[b * n + t]);
                        vecs[a * n + t] = c * x - s * y;
                        vecs[b * n + t] = s * x + c * y;
                    }
                }
            }
        }
        if !rotated {
            return sweep + 1;
        }
    }
    MAX_SWEEPS
}

/// Sweeps after which [`hestenes`] gives up (never reached in the tests).
const MAX_SWEEPS: usize = 60;

fn index(kin: &SpatialKinematics, ws: &mut SpatialMobilityWorkspace) -> SpatialMobility {
    let (m, l, k) = (ws.m, ws.l, ws.k);
    let j = kin.arm_jacobian();
    let len = m.max(l);
    // Rows of J (m <= l) or its columns, as the k vectors.
    for a in 0..k {
        for t in 0..len {
            ws.w[a * len + t] = if m <= l { j[(a, t)] } else { j[(t, a)] };
        }
    }
    let _sweeps = hestenes(&mut ws.w, &mut ws.q, k, len);
    let (mut rho, mut smin, mut smax) = (1.0, f64::INFINITY, 0.0f64);
    for a in 0..k {
        let s = ws.w[a * len..(a + 1) * len]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        ws.sigma[a] = s;
        rho *= s;
        smin = smin.min(s);
        smax = smax.max(s);
    }
    if k == 0 {
        smin = 0.0;
    }
    SpatialMobility {
        rho,
        sigma_min: smin,
        sigma_max: smax,
        k,
    }
}

/// The mobility index at the configuration held by `kin`. Does not allocate.
pub fn spatial_mobility_index(
    kin: &SpatialKinematics,
    ws: &mut SpatialMobilityWorkspace,
) -> SpatialMobility {
    index(kin, ws)
}

/// The mobility index and its gradient with respect to the system coordinates
/// (length `n = u + l`; the `u` vehicle entries are 0), module docs. Does not
/// allocate.
pub fn spatial_mobility_gradient(
    kin: &SpatialKinematics,
    ws: &mut SpatialMobilityWorkspace,
    grad: &mut [f64],
) -> SpatialMobility {
    debug_assert_eq!(grad.len(), kin.n_dof());
    let mob = index(kin, ws);
    let (m, l, k) = (ws.m, ws.l, ws.k);
    let len = m.max(l);
    // D = sum_a pi_a v_a u_a^T, pi_a = prod_{b != a} sigma_b.
    ws.d.fill(0.0);
    for a in 0..k {
        let s = ws.sigma[a];
        if s == 0.0 {
            continue;
        }
        let pi: f64 = (0..k).filter(|&b| b != a).map(|b| ws.sigma[b]).product();
        let wa = &ws.w[a * len..(a + 1) * len];
        let qa = &ws.q[a * k..(a + 1) * k];
        let scale = pi / s;
        // m <= l: v_a = Q e_a (length m), u_a = w_a / s (length l);
        // m > l: v_a = w_a / s (length m), u_a = Q e_a (length l).
        let (v, u, sv, su) = if m <= l {
            (qa, wa, 1.0, scale)
        } else {
            (wa, qa, scale, 1.0)
        };
        for (c, dc) in ws.d.chunks_exact_mut(m).enumerate() {
            let uc = u[c] * su;
            for (dr, vr) in dc.iter_mut().zip(v) {
                *dr += vr * sv * uc;
            }
        }
    }
    // The gradient from prefix and suffix sums (module docs).
    let u0 = kin.n_vehicle();
    grad[..u0].fill(0.0);
    let arm = &mut grad[u0..];
    let dcol = |c: usize| {
        let d = &ws.d[c * m..(c + 1) * m];
        let dv = Vector3::new(d[0], d[1], d[2]);
        let dw = if m == 6 {
            Vector3::new(d[3], d[4], d[5])
        } else {
            Vector3::zeros()
        };
        (dv, dw)
    };
    // Suffix: arm[j] = z_j . sum_{c > j} A_c for revolute j.
    let mut suffix = Vector3::zeros();
    for j in (0..l).rev() {
        let (z, rot) = kin.column_axis(u0 + j);
        arm[j] = if rot { z.dot(&suffix) } else { 0.0 };
        let (jv, jw) = kin.column_parts(u0 + j);
        let (dv, dw) = dcol(j);
        suffix += jv.cross(&dv) + jw.cross(&dw);
    }
    // Prefix: arm[j] += Jv_j . sum_{c <= j} B_c.
    let mut prefix = Vector3::zeros();
    for (j, g) in arm.iter_mut().enumerate() {
        let (a, rot) = kin.column_axis(u0 + j);
        if rot {
            prefix += dcol(j).0.cross(&a);
        }
        *g += kin.column_parts(u0 + j).0.dot(&prefix);
    }
    mob
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hestenes_converges_in_a_few_sweeps_and_orthogonalises() {
        let mut seed = 1u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for k in 1..=6 {
            for len in k..=13 {
                let a: Vec<f64> = (0..k * len).map(|_| next()).collect();
                let mut w = a.clone();
                let mut q = vec![0.0; k * k];
                let sweeps = hestenes(&mut w, &mut q, k, len);
                assert!(sweeps <= 10, "k={k} len={len}: {sweeps} sweeps");
                for x in 0..k {
                    for y in (x + 1)..k {
                        let d: f64 = (0..len).map(|t| w[x * len + t] * w[y * len + t]).sum();
                        let nx: f64 = (0..len).map(|t| w[x * len + t].powi(2)).sum();
                        let ny: f64 = (0..len).map(|t| w[y * len + t].powi(2)).sum();
                        assert!(d.abs() <= 1e-14 * (nx * ny).sqrt());
                    }
                }
                // A = Q W (the rows of A are the vectors).
                for x in 0..k {
                    for t in 0..len {
                        let r: f64 = (0..k).map(|b| q[b * k + x] * w[b * len + t]).sum();
                        assert!((r - a[x * len + t]).abs() < 1e-14);
                    }
                }
            }
        }
    }
}
