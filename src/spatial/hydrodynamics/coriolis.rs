//! The Coriolis-centripetal matrix of a 6x6 inertia matrix and the added-mass
//! term `C_A(nu_r)` (Fossen 2021, Eqs. 6.43-6.44; for the rigid body the
//! same parametrisation is Theorem 3.2).
//!
//! For an inertia matrix `M` about the origin of a body frame (added `M_A`,
//! rigid `M_RB` or their sum) and the twist `nu = [nu1; nu2]`,
//! `nu1 = [u v w]` (m/s), `nu2 = [p q r]` (rad/s), both in the body frame:
//!
//! `C(nu) = [[0, -S(M11 nu1 + M12 nu2)], [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]]`
//!
//! (`S(a) b = a x b`). `M` is symmetrised first (`(M + M^T) / 2`, the part
//! the kinetic energy `T = 1/2 nu^T M nu` sees). With the momenta
//! `p = [p1; p2] = M nu = dT/dnu`, `C(nu) nu` is Kirchhoff's
//! `[nu2 x p1; nu1 x p1 + nu2 x p2]`, and `C(nu) = -C(nu)^T`, so
//! `nu^T C(nu) nu = 0`: the term does no work. Units: those of `M` times
//! 1/s (N s/m, N s, N m s).

use nalgebra::{Matrix6, Vector3, Vector6};

/// Fossen's `C(nu)` of the inertia matrix `m` (module docs).
pub fn m2c(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Matrix6<f64> {
    let sym = (m + m.transpose()) * 0.5;
    let p = sym * nu;
    let s1 = p.fixed_rows::<3>(0).into_owned().cross_matrix();
    let s2 = p.fixed_rows::<3>(3).into_owned().cross_matrix();
    let mut c = Matrix6::zeros();
    c.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s1));
    c.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-s1));
    c.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-s2));
    c
}

/// `C_A(nu_r)` of the added mass `m_a` at the relative twist `nu_r`
/// (Fossen Eqs. 6.43-6.44): [`m2c`] of `M_A`.
pub fn added_mass_coriolis(m_a: &Matrix6<f64>, nu_r: &Vector6<f64>) -> Matrix6<f64> {
    m2c(m_a, nu_r)
}

/// `C(nu) nu` without forming `C`: Kirchhoff's `[nu2 x p1; nu1 x p1 + nu2 x p2]`
/// with `p = M nu` (`M` symmetrised), the force form of [`m2c`].
pub fn kirchhoff_force(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
    momentum_kirchhoff_force(&((m + m.transpose()) * 0.5 * nu), nu)
}

/// [`kirchhoff_force`] from the momentum `p = M nu` (N s, N m s) of a
/// symmetric `M`, for a caller that holds `M` symmetrised already.
pub fn momentum_kirchhoff_force(p: &Vector6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
    let p1: Vector3<f64> = p.fixed_rows::<3>(0).into_owned();
    let p2: Vector3<f64> = p.fixed_rows::<3>(3).into_owned();
    let nu1: Vector3<f64> = nu.fixed_rows::<3>(0).into_owned();
    let nu2: Vector3<f64> = nu.fixed_rows::<3>(3).into_owned();
    let f = nu2.cross(&p1);
    let n = nu1.cross(&p1) + nu2.cross(&p2);
    Vector6::new(f.x, f.y, f.z, n.x, n.y, n.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::hydrodynamics::test_support::Rng;

    /// Fossen's `C_A(nu_r)` for a diagonal `M_A = diag(a)`, `a` the positive
    /// magnitudes `-X_u', -Y_v', -Z_w', -K_p', -M_q', -N_r'`, written element by
    /// element from the scalar form of Eqs. 6.43-6.44.
    fn diagonal_c_a(a: &[f64; 6], nu: &Vector6<f64>) -> Matrix6<f64> {
        let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
        let (xu, yv, zw, kp, mq, nr) = (a[0] * u, a[1] * v, a[2] * w, a[3] * p, a[4] * q, a[5] * r);
        #[rustfmt::skip]
        let c = Matrix6::new(
            0.0, 0.0, 0.0, 0.0, zw, -yv,
            0.0, 0.0, 0.0, -zw, 0.0, xu,
            0.0, 0.0, 0.0, yv, -xu, 0.0,
            0.0, zw, -yv, 0.0, nr, -mq,
            -zw, 0.0, xu, -nr, 0.0, kp,
            yv, -xu, 0.0, mq, -kp, 0.0,
        );
        c
    }

    #[test]
    fn matrix_form_matches_the_element_by_element_diagonal_form() {
        let a = [5.5, 12.7, 14.57, 0.12, 0.12, 0.12];
        let m = Matrix6::from_diagonal(&a.into());
        let mut rng = Rng::new(1);
        for _ in 0..200 {
            let nu = rng.vec6(2.0);
            let d = (added_mass_coriolis(&m, &nu) - diagonal_c_a(&a, &nu)).amax();
            assert!(d <= 1e-12, "{d}");
        }
    }

    #[test]
    fn skew_symmetric_no_power_and_kirchhoff_agree_for_coupled_matrices() {
        let mut rng = Rng::new(2);
        for _ in 0..200 {
            let m = rng.spd6();
            let nu = rng.vec6(2.0);
            let c = m2c(&m, &nu);
            assert!((c + c.transpose()).amax() == 0.0);
            let scale = (m * nu).norm() * nu.norm();
            assert!(nu.dot(&(c * nu)).abs() <= 1e-14 * scale);
            let d = (c * nu - kirchhoff_force(&m, &nu)).amax();
            assert!(d <= 1e-12 * scale, "{d}");
        }
    }

    #[test]
    fn the_momenta_are_the_finite_difference_gradient_of_the_kinetic_energy() {
        // C(nu) nu is built from p = M nu = dT/dnu; rebuild Kirchhoff's
        // equations from a central-difference gradient of T instead.
        let mut rng = Rng::new(3);
        let h = 1e-6;
        for _ in 0..50 {
            let m = rng.spd6();
            let nu = rng.vec6(1.0);
            let t = |x: &Vector6<f64>| 0.5 * x.dot(&(m * x));
            let p = Vector6::from_fn(|i, _| {
                let mut e = Vector6::zeros();
                e[i] = h;
                (t(&(nu + e)) - t(&(nu - e))) / (2.0 * h)
            });
            let p1: Vector3<f64> = p.fixed_rows::<3>(0).into_owned();
            let p2: Vector3<f64> = p.fixed_rows::<3>(3).into_owned();
            let nu1: Vector3<f64> = nu.fixed_rows::<3>(0).into_owned();
            let nu2: Vector3<f64> = nu.fixed_rows::<3>(3).into_owned();
            let f = nu2.cross(&p1);
            let n = nu1.cross(&p1) + nu2.cross(&p2);
            let fd = Vector6::new(f.x, f.y, f.z, n.x, n.y, n.z);
            // Central differences of a quadratic are exact up to rounding of
            // T (~1e-16 * |T| / h).
            let d = (m2c(&m, &nu) * nu - fd).amax();
            assert!(d <= 1e-8, "{d}");
        }
    }

    #[test]
    fn the_term_moves_between_frames_as_a_wrench() {
        // Second path for a body frame other than the inertia's own: with
        // the twist transform X = [[Q^T, -Q^T S(c)], [0, Q^T]] from frame o
        // to a frame at c turned by Q, M_o = X^T M X and
        // C(M_o, nu) nu = X^T C(M, X nu) X nu (Kirchhoff's term is v x* (M v),
        // covariant under rigid transforms).
        let mut rng = Rng::new(5);
        for _ in 0..200 {
            let m = rng.spd6();
            let c = rng.vec3(0.5);
            let q = nalgebra::UnitQuaternion::from_scaled_axis(rng.vec3(1.5))
                .to_rotation_matrix()
                .into_inner();
            let mut x = Matrix6::zeros();
            x.fixed_view_mut::<3, 3>(0, 0).copy_from(&q.transpose());
            x.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(-q.transpose() * c.cross_matrix()));
            x.fixed_view_mut::<3, 3>(3, 3).copy_from(&q.transpose());
            let m_o = x.transpose() * m * x;
            let nu = rng.vec6(1.0);
            let xn = x * nu;
            let lhs = m2c(&m_o, &nu) * nu;
            let rhs = x.transpose() * (m2c(&m, &xn) * xn);
            let d = (lhs - rhs).amax();
            assert!(d <= 1e-12 * (1.0 + rhs.amax()), "{d}");
        }
    }

    #[test]
    fn only_the_symmetric_part_of_the_matrix_counts() {
        let mut rng = Rng::new(4);
        let m = rng.spd6();
        let skew = {
            let a = Matrix6::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            a - a.transpose()
        };
        let nu = rng.vec6(1.0);
        assert!((m2c(&(m + skew), &nu) - m2c(&m, &nu)).amax() <= 1e-14);
    }
}
