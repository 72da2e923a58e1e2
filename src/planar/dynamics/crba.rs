//! The planar URVM's mass matrix `M(q)` of Eq. (21) by the
//! composite-rigid-body algorithm (Featherstone 2008, Ch. 6, Table 6.2, with
//! planar spatial vectors, Ch. 2), an independent second path to
//! [`UrvmDynamics::mass_matrix`] (`sum_b J_b^T M_b J_b`), which stays the
//! model's own.
//!
//! # Planar spatial vectors
//! A twist is `[u, v, omega]` (m/s, rad/s), the velocity of a frame's origin
//! in that frame's axes and the angular rate; a planar inertia is the
//! symmetric 3x3 `I = [[A, b], [b^T, d]]` at a frame's origin (`A` 2x2, kg;
//! `b` kg m; `d` kg m^2) with kinetic energy `nu^T I nu / 2`. Body `b`'s
//! inertia is [`UrvmDynamics::body_inertia`] (rigid plus added) in its own
//! frame. All of them are carried into one frame, the vehicle's body frame
//! `{0}` at its centre of mass (which keeps the numbers independent of where
//! the vehicle is): a body whose frame is turned by `phi` and placed at `o`
//! in `{0}` sees the twist `nu_b = X nu_0`, `X = [[R^T, R^T k], [0, 1]]`
//! with `R = R(phi)` and `k = (-o_y, o_x)` (Featherstone
//! 2008, Ch. 2, planar vectors), so its inertia in `{0}` is
//! `X^T I X = [[R A R^T, R b + A' k], [., d + k^T A' k + 2 k^T R b]]`,
//! `A' = R A R^T`.
//!
//! # Algorithm
//! Joint `j`'s motion subspace in `{0}` is the unit rotation about its axis
//! at `o_j`, `S_j = [o_jy, -o_jx, 1]`; the vehicle's, for `q_0' = [x', y',
//! psi']` in the WORLD frame, `S_0 = blockdiag(R(psi)^T, 1)`. The composite
//! inertia of the subtree at `b` is the sum `I^c_b = sum_{k >= b} X_k^T I_k
//! X_k`, and with `F_b = I^c_b S_b`: `M_jb = S_j^T F_b` for `j <= b` (the
//! vehicle's rows `S_0^T F_b`), `M_00 = S_0^T I^c_0 S_0` (Featherstone's
//! Table 6.2 with every quantity in `{0}`, as Pinocchio's `crba` in its WORLD
//! convention). O(n) for the poses and composite inertias, then O(n^2) for
//! the independent dot products `S_j^T F_b`, on the stack (no allocation).

use nalgebra::DMatrix;

use crate::error::{check_len, Result};
use crate::planar::model::{MAX_LINKS, VEHICLE_DOF};

use super::UrvmDynamics;

/// A symmetric planar inertia `[[a00, a01, b0], [a01, a11, b1], [b0, b1, d]]`
/// at a frame's origin (module docs).
#[derive(Debug, Clone, Copy, Default)]
struct PlanarInertia {
    a00: f64,
    a01: f64,
    a11: f64,
    b0: f64,
    b1: f64,
    d: f64,
}

impl PlanarInertia {
    /// The inertia of a body whose frame is turned by `(cos, sin)` of `phi` and
    /// placed at `o` in `{0}`, in `{0}` (`X^T I X` of the module docs).
    fn carried(&self, cos: f64, sin: f64, o: [f64; 2]) -> PlanarInertia {
        let (c, s) = (cos, sin);
        // R A, then (R A) R^T, R = [[c, -s], [s, c]].
        let (p00, p01) = (c * self.a00 - s * self.a01, c * self.a01 - s * self.a11);
        let (p10, p11) = (s * self.a00 + c * self.a01, s * self.a01 + c * self.a11);
        let a00 = p00 * c - p01 * s;
        let a01 = p00 * s + p01 * c;
        let a11 = p10 * s + p11 * c;
        let rb = [c * self.b0 - s * self.b1, s * self.b0 + c * self.b1];
        let k = [-o[1], o[0]];
        let ak = [a00 * k[0] + a01 * k[1], a01 * k[0] + a11 * k[1]];
        PlanarInertia {
            a00,
            a01,
            a11,
            b0: rb[0] + ak[0],
            b1: rb[1] + ak[1],
            d: self.d + k[0] * ak[0] + k[1] * ak[1] + 2.0 * (k[0] * rb[0] + k[1] * rb[1]),
        }
    }

    fn add(&mut self, o: &PlanarInertia) {
        self.a00 += o.a00;
        self.a01 += o.a01;
        self.a11 += o.a11;
        self.b0 += o.b0;
        self.b1 += o.b1;
        self.d += o.d;
    }

    /// `I [x, y, 1]`: the momentum of the unit rotation about `(-y, x)`.
    fn times_joint(&self, x: f64, y: f64) -> [f64; 3] {
        [
            self.a00 * x + self.a01 * y + self.b0,
            self.a01 * x + self.a11 * y + self.b1,
            self.b0 * x + self.b1 * y + self.d,
        ]
    }
}

/// `M(q)` by the composite-rigid-body algorithm (module docs), written into
/// `m` (`n_dof x n_dof`). Refuses a `q` of the wrong length or not finite
/// and an `m` of the wrong shape.
pub fn composite_mass_matrix(
    dynamics: &UrvmDynamics,
    q: &[f64],
    m: &mut DMatrix<f64>,
) -> Result<()> {
    let model = dynamics.model();
    model.check_state(q)?;
    let n = model.n_dof();
    check_len("M", n, m.nrows())?;
    check_len("M", n, m.ncols())?;
    let nl = model.n_links();
    // Joint b's subspace in {0}: S_b = [sx_b, sy_b, 1] = [o_by, -o_bx, 1].
    let mut sx = [0.0; MAX_LINKS + 1];
    let mut sy = [0.0; MAX_LINKS + 1];
    let mut ic = [PlanarInertia::default(); MAX_LINKS + 1];
    let mut o = [model.r(), 0.0];
    let mut phi = 0.0;
    for b in 0..=nl {
        let i = dynamics.body_inertia(b);
        let own = PlanarInertia {
            a00: i[(0, 0)],
            a01: i[(0, 1)],
            a11: i[(1, 1)],
            b0: i[(0, 2)],
            b1: i[(1, 2)],
            d: i[(2, 2)],
        };
        if b == 0 {
            ic[0] = own;
            continue;
        }
        phi += q[VEHICLE_DOF + b - 1];
        let (s, c) = phi.sin_cos();
        ic[b] = own.carried(c, s, o);
        sx[b] = o[1];
        sy[b] = -o[0];
        let lever = model.links()[b - 1];
        o = [o[0] + lever * c, o[1] + lever * s];
    }
    for b in (1..=nl).rev() {
        let child = ic[b];
        ic[b - 1].add(&child);
    }
    let (sp, cp) = q[2].sin_cos();
    let ms = m.as_mut_slice();
    for b in 1..=nl {
        let db = VEHICLE_DOF + b - 1;
        let f = ic[b].times_joint(sx[b], sy[b]);
        // Column db, rows 0..=db: the vehicle's S_0^T F, then S_j^T F.
        let col = &mut ms[db * n..db * n + db + 1];
        col[0] = cp * f[0] - sp * f[1];
        col[1] = sp * f[0] + cp * f[1];
        col[2] = f[2];
        for (j, x) in col[VEHICLE_DOF..].iter_mut().enumerate() {
            *x = sx[j + 1] * f[0] + sy[j + 1] * f[1] + f[2];
        }
    }
    // M_00 = S_0^T I^c_0 S_0: R A R^T, R b, d with R = R(psi).
    let top = ic[0].carried(cp, sp, [0.0, 0.0]);
    let block = [
        [top.a00, top.a01, top.b0],
        [top.a01, top.a11, top.b1],
        [top.b0, top.b1, top.d],
    ];
    for (c, column) in block.iter().enumerate() {
        ms[c * n..c * n + VEHICLE_DOF].copy_from_slice(column);
    }
    // The lower triangle from the upper.
    for c in 0..n {
        for r in c + 1..n {
            ms[c * n + r] = ms[r * n + c];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::dynamics::DynamicsParams;
    use crate::planar::PlanarModel;

    /// A 5-link arm with unequal links and a coupled vehicle added mass.
    fn general() -> UrvmDynamics {
        let model = PlanarModel::new(0.8, &[1.2, 0.7, 0.5, 0.9, 0.4]).unwrap();
        let mut p = DynamicsParams::for_model(&model);
        p.vehicle.added_mass[1][2] = 150.0;
        p.vehicle.added_mass[2][1] = 150.0;
        p.links[1].center_of_mass = 0.25;
        p.links[2].axial_added_mass = 3.0;
        UrvmDynamics::new(&model, p).unwrap()
    }

    fn splitmix(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn composite_mass_matrix_equals_the_jacobian_mass_matrix() {
        let mut rng = 3u64;
        let mut systems = vec![UrvmDynamics::case_study(), general()];
        for n in (1..=6).chain([12, 18, 24, MAX_LINKS]) {
            let links: Vec<f64> = (0..n).map(|_| 0.3 + splitmix(&mut rng)).collect();
            let model = PlanarModel::new(0.2 + splitmix(&mut rng), &links).unwrap();
            systems.push(UrvmDynamics::new(&model, DynamicsParams::for_model(&model)).unwrap());
        }
        for (k, d) in systems.iter().enumerate() {
            let n = d.n_dof();
            let (mut m1, mut m2) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            for _ in 0..20 {
                let q: Vec<f64> = (0..n).map(|_| 10.0 * splitmix(&mut rng) - 5.0).collect();
                d.mass_matrix(&q, &mut m1).unwrap();
                composite_mass_matrix(d, &q, &mut m2).unwrap();
                let err = (&m1 - &m2).amax();
                assert!(
                    err <= 1e-12 * m1.amax(),
                    "system {k}: |M_crba - M| = {err:e}"
                );
                assert_eq!((&m2 - m2.transpose()).amax(), 0.0);
            }
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let d = UrvmDynamics::case_study();
        let n = d.n_dof();
        let mut m = DMatrix::zeros(n, n);
        assert!(composite_mass_matrix(&d, &vec![0.0; n - 1], &mut m).is_err());
        let mut q = vec![0.0; n];
        q[4] = f64::NAN;
        assert!(composite_mass_matrix(&d, &q, &mut m).is_err());
        let mut small = DMatrix::zeros(n - 1, n);
        assert!(composite_mass_matrix(&d, &vec![0.0; n], &mut small).is_err());
    }
}
