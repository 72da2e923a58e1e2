//! Added mass, drag and buoyancy of a slender circular cylinder (an arm
//! link's collision shape) by strip theory (Fossen 2021, Ch. 6.3-6.4;
//! Morison's equation for the drag per unit length).
//!
//! # Geometry
//! In the frame of the body that carries it: centre `c` (m), unit axis `a`,
//! length `L` and radius `r` (m), diameter `D = 2 r`. The strip at
//! `s in [-L/2, L/2]` sits at `p(s) = c + s a`. For the body's twist relative
//! to the water `nu_r = [v; w]` (body frame) the strip moves with
//! `v_p(s) = v + w x p(s)`, of which the part normal to the axis is
//! `v_n(s) = P (v + w x c) + s (w x a)`, `P = E - a a^T`, and the axial part
//! `u_a = a^T (v + w x c)` is the same along the cylinder.
//!
//! # Added mass
//! Normal to the axis each strip carries `mu = C_a rho pi r^2` per unit
//! length (2-D added mass of a circle, `C_a = 1` in potential flow); along the
//! axis the whole cylinder carries `m_ax` (kg, zero for a slender body; end
//! effects are left out). The kinetic energy of the entrained water,
//! `T = 1/2 int mu |v_n(s)|^2 ds + 1/2 m_ax u_a^2`, gives about the centre
//! and in body axes
//!
//! `M_c = [[mu L P + m_ax a a^T, 0], [0, mu L^3 / 12 P]]`,
//!
//! carried to the body origin by the twist transform
//! `X = [[E, -S(c)], [0, E]]`: `M_A = X^T M_c X` (symmetric positive
//! semi-definite, rank 5: no added inertia for a roll about the axis).
//!
//! # Drag (left-hand-side form `D(nu_r) nu_r`)
//! Per unit length normal to the axis `f_n = (d_l + d_q |v_n|) v_n` with
//! `d_q = 1/2 rho C_d D` (Morison) and `d_l` a linear term (N s/m^2);
//! along the axis `F_a = d_a |u_a| u_a a`, `d_a = 1/2 rho C_f pi D L` (skin
//! friction). Force and moment about the body origin:
//! `[int f_n ds + F_a; int p(s) x f_n ds + c x F_a]`. The integral is split
//! where `|v_n|` is smallest (at a zero of `v_n` the integrand has a kink)
//! and each piece is integrated by 8-point Gauss-Legendre (the moment as
//! `c x int f_n ds + a x int s f_n ds`, two force integrals): exact when `v_n`
//! vanishes on the cylinder or is parallel to a fixed direction (the
//! integrands are then polynomials of degree <= 4), and converging
//! exponentially otherwise (`|v_n|` is then analytic on each piece). The
//! power `nu_r^T D nu_r = int (d_l + d_q |v_n|) |v_n|^2 ds + d_a |u_a|^3` is
//! never negative: the weights are positive.
//!
//! # Buoyancy (left-hand-side form, like Fossen's `g(eta)`)
//! `rho g V` (V = `pi r^2 L` unless given) acting up at the centre `c`:
//! `[-f_b; -c x f_b]` with `f_b = -R^T [0 0 rho g V]^T`, `R` the body's
//! attitude in `{n}`.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::error::{Error, Num, Result};

/// 8-point Gauss-Legendre nodes on `[-1, 1]` (positive half).
const GL_X: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
/// Their weights.
const GL_W: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// `(int f ds, int s f ds)` over `[lo, hi]` by the 8-point rule, for the
/// strip force per unit length `f(s) = (d_l + d_q |v_n(s)|) v_n(s)`,
/// `v_n(s) = n0 + s n1` (module docs): the moment about the body origin is
/// `int p(s) x f ds = c x int f ds + a x int s f ds`.
fn strip_integrals(
    n0: &Vector3<f64>,
    n1: &Vector3<f64>,
    (d_l, d_q): (f64, f64),
    lo: f64,
    hi: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let h = 0.5 * (hi - lo);
    let m = 0.5 * (hi + lo);
    let (mut f0, mut f1) = (Vector3::zeros(), Vector3::zeros());
    for (x, w) in GL_X.iter().zip(&GL_W) {
        for s in [m - h * x, m + h * x] {
            let vn = n0 + n1 * s;
            let f = vn * ((w * h) * (d_l + d_q * vn.norm()));
            f0 += f;
            f1 += f * s;
        }
    }
    (f0, f1)
}

/// Where a cylinder sits in its body's frame (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderGeometry {
    /// Centre `c` (m, body frame).
    pub center: Vector3<f64>,
    /// Axis `a` (normalised on construction, body frame).
    pub axis: Vector3<f64>,
    /// Length `L` (m).
    pub length: f64,
    /// Radius `r` (m).
    pub radius: f64,
}

/// The coefficients of a cylinder's terms (module docs); each may be set
/// per link in the parameter file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderCoefficients {
    /// Normal added-mass coefficient `C_a` (-).
    pub added_mass_coefficient: f64,
    /// Axial added mass `m_ax` (kg).
    pub axial_added_mass: f64,
    /// Normal drag coefficient `C_d` (-).
    pub drag_coefficient: f64,
    /// Linear normal drag `d_l` (N s/m^2, per unit length).
    pub linear_drag: f64,
    /// Axial skin-friction coefficient `C_f` (-).
    pub skin_friction_coefficient: f64,
    /// Displaced volume `V` (m^3); `None` takes `pi r^2 L`.
    pub displaced_volume: Option<f64>,
}

impl Default for CylinderCoefficients {
    /// `C_a = 1` (potential flow about a circle, Newman, *Marine
    /// Hydrodynamics*, 1977, Sec. 4.13), `C_d = 1.1` (circular cylinder in
    /// sub-critical cross-flow, Hoerner, *Fluid-Dynamic Drag*, 1965, Ch. 3),
    /// `C_f = 0.0047` (ITTC-1957 line `0.075 / (log10 Re - 2)^2` at `Re = 1e6`), no axial added mass and
    /// no linear drag, the geometric volume.
    fn default() -> Self {
        CylinderCoefficients {
            added_mass_coefficient: 1.0,
            axial_added_mass: 0.0,
            drag_coefficient: 1.1,
            linear_drag: 0.0,
            skin_friction_coefficient: 0.0047,
            displaced_volume: None,
        }
    }
}

/// A cylinder's hydrodynamic terms, precomputed (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Cylinder {
    geometry: CylinderGeometry,
    added: Matrix6<f64>,
    normal_linear: f64,
    normal_quadratic: f64,
    axial_quadratic: f64,
    buoyancy: f64,
}

fn nonneg(what: &'static str, label: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            what,
            format!("{label} must be finite and >= 0, got {}", Num(v)),
        ))
    }
}

impl Cylinder {
    /// The terms of a cylinder in water of density `rho` (kg/m^3) under
    /// gravity `g` (m/s^2). Refuses non-finite values, a zero axis, a
    /// length or radius that is not positive and negative coefficients,
    /// naming `what`.
    pub fn new(
        what: &'static str,
        geometry: CylinderGeometry,
        coefficients: &CylinderCoefficients,
        rho: f64,
        g: f64,
    ) -> Result<Self> {
        let CylinderGeometry {
            center,
            axis,
            length,
            radius,
        } = geometry;
        if !center.iter().chain(axis.iter()).all(|v| v.is_finite()) {
            return Err(Error::NonFinite { what });
        }
        let n = axis.norm();
        if n < 1e-12 {
            return Err(Error::invalid(what, "the axis is zero"));
        }
        for (label, v) in [("length", length), ("radius", radius)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    what,
                    format!("{label} must be finite and > 0, got {}", Num(v)),
                ));
            }
        }
        let c = coefficients;
        nonneg(what, "added_mass_coefficient", c.added_mass_coefficient)?;
        nonneg(what, "axial_added_mass", c.axial_added_mass)?;
        nonneg(what, "drag_coefficient", c.drag_coefficient)?;
        nonneg(what, "linear_drag", c.linear_drag)?;
        nonneg(
            what,
            "skin_friction_coefficient",
            c.skin_friction_coefficient,
        )?;
        nonneg(what, "density", rho)?;
        nonneg(what, "gravity", g)?;
        let area = std::f64::consts::PI * radius * radius;
        let volume = c.displaced_volume.unwrap_or(area * length);
        nonneg(what, "displaced_volume", volume)?;
        let a = axis / n;
        let geometry = CylinderGeometry {
            center,
            axis: a,
            length,
            radius,
        };
        let mu = c.added_mass_coefficient * rho * area;
        let p = Matrix3::identity() - a * a.transpose();
        let mut mc = Matrix6::zeros();
        mc.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(p * (mu * length) + a * a.transpose() * c.axial_added_mass));
        mc.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(p * (mu * length.powi(3) / 12.0)));
        let mut x = Matrix6::identity();
        x.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-center.cross_matrix()));
        let added = x.transpose() * mc * x;
        let d = 2.0 * radius;
        Ok(Cylinder {
            geometry,
            added: (added + added.transpose()) * 0.5,
            normal_linear: c.linear_drag,
            normal_quadratic: 0.5 * rho * c.drag_coefficient * d,
            axial_quadratic: 0.5
                * rho
                * c.skin_friction_coefficient
                * std::f64::consts::PI
                * d
                * length,
            buoyancy: rho * g * volume,
        })
    }

    /// The geometry (axis normalised).
    pub fn geometry(&self) -> &CylinderGeometry {
        &self.geometry
    }

    /// `M_A` about the body origin, body axes (module docs).
    pub fn added_inertia(&self) -> &Matrix6<f64> {
        &self.added
    }

    /// The buoyancy force `rho g V` (N).
    pub fn buoyancy_force(&self) -> f64 {
        self.buoyancy
    }

    /// `D(nu_r) nu_r` of the module docs (N, N m, body frame, about the body
    /// origin), for the body's twist relative to the water.
    pub fn drag(&self, nu_r: &Vector6<f64>) -> Vector6<f64> {
        let CylinderGeometry {
            center: c,
            axis: a,
            length,
            ..
        } = self.geometry;
        let v: Vector3<f64> = nu_r.fixed_rows::<3>(0).into_owned();
        let w: Vector3<f64> = nu_r.fixed_rows::<3>(3).into_owned();
        let vc = v + w.cross(&c);
        let ua = a.dot(&vc);
        let n0 = vc - a * ua;
        let n1 = w.cross(&a);
        let half = 0.5 * length;
        let n1n = n1.norm_squared();
        let split = if n1n > 0.0 {
            (-n0.dot(&n1) / n1n).clamp(-half, half)
        } else {
            -half
        };
        let coef = (self.normal_linear, self.normal_quadratic);
        let (mut f0, mut f1) = (Vector3::zeros(), Vector3::zeros());
        for (lo, hi) in [(-half, split), (split, half)] {
            if lo < hi {
                let (g0, g1) = strip_integrals(&n0, &n1, coef, lo, hi);
                f0 += g0;
                f1 += g1;
            }
        }
        let f = f0 + a * (self.axial_quadratic * ua.abs() * ua);
        let m = c.cross(&f) + a.cross(&f1);
        Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
    }

    /// The buoyancy in the left-hand-side form of Fossen's `g(eta)` (module
    /// docs) for the body's attitude `rotation` (`body -> {n}`).
    pub fn buoyancy(&self, rotation: &Matrix3<f64>) -> Vector6<f64> {
        let f_b = -rotation.transpose().column(2) * self.buoyancy;
        let m = self.geometry.center.cross(&f_b);
        -Vector6::new(f_b.x, f_b.y, f_b.z, m.x, m.y, m.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::hydrodynamics::test_support::Rng;

    const RHO: f64 = 1000.0;

    fn cylinder(rng: &mut Rng) -> Cylinder {
        let geometry = CylinderGeometry {
            center: rng.vec3(0.2),
            axis: rng.vec3(1.0),
            length: rng.uniform(0.03, 0.2),
            radius: 0.02,
        };
        let coefficients = CylinderCoefficients {
            axial_added_mass: 0.01,
            linear_drag: 0.3,
            ..CylinderCoefficients::default()
        };
        Cylinder::new("cylinder", geometry, &coefficients, RHO, 9.81).unwrap()
    }

    #[test]
    fn added_inertia_matches_strips_integrated_one_by_one() {
        // Second path: M = int mu J(s)^T J(s) ds + m_ax J_a^T J_a with
        // J(s) = P [E, -S(p(s))] (normal velocity of the strip) and
        // J_a = a^T [E, -S(c)], by 8-point Gauss (exact for quadratics).
        let mut rng = Rng::new(40);
        for _ in 0..50 {
            let cyl = cylinder(&mut rng);
            let g = cyl.geometry;
            let (a, c) = (g.axis, g.center);
            let mu = RHO * std::f64::consts::PI * g.radius * g.radius;
            let p = Matrix3::identity() - a * a.transpose();
            let mut m = Matrix6::zeros();
            let half = 0.5 * g.length;
            for (x, w) in GL_X.iter().zip(&GL_W) {
                for s in [-x * half, x * half] {
                    let mut j = nalgebra::Matrix3x6::zeros();
                    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&p);
                    j.fixed_view_mut::<3, 3>(0, 3)
                        .copy_from(&(-p * (c + a * s).cross_matrix()));
                    m += j.transpose() * j * (mu * w * half);
                }
            }
            let mut ja = nalgebra::RowVector6::zeros();
            ja.fixed_view_mut::<1, 3>(0, 0).copy_from(&a.transpose());
            ja.fixed_view_mut::<1, 3>(0, 3)
                .copy_from(&(-a.transpose() * c.cross_matrix()));
            m += ja.transpose() * ja * 0.01;
            let d = (m - cyl.added_inertia()).amax();
            assert!(d <= 1e-12, "{d}");
            let added = cyl.added_inertia();
            assert_eq!(added, &added.transpose());
            let eig = added.symmetric_eigenvalues();
            assert!(eig.min() >= -1e-12, "{eig}");
        }
    }

    /// The strip rule as one 6-vector per strip, the moment `p(s) x f(s)`
    /// taken strip by strip (the same 8-point rule on the same pieces).
    fn drag_strip_by_strip(cyl: &Cylinder, nu: &Vector6<f64>) -> Vector6<f64> {
        let g = cyl.geometry;
        let (c, a) = (g.center, g.axis);
        let v: Vector3<f64> = nu.fixed_rows::<3>(0).into_owned();
        let w: Vector3<f64> = nu.fixed_rows::<3>(3).into_owned();
        let vc = v + w.cross(&c);
        let ua = a.dot(&vc);
        let (n0, n1) = (vc - a * ua, w.cross(&a));
        let half = 0.5 * g.length;
        let split = if n1.norm_squared() > 0.0 {
            (-n0.dot(&n1) / n1.norm_squared()).clamp(-half, half)
        } else {
            -half
        };
        let mut out = Vector6::zeros();
        for (lo, hi) in [(-half, split), (split, half)] {
            let (h, m) = (0.5 * (hi - lo), 0.5 * (hi + lo));
            for (x, wt) in GL_X.iter().zip(&GL_W) {
                for s in [m - h * x, m + h * x] {
                    let vn = n0 + n1 * s;
                    let f = vn * (cyl.normal_linear + cyl.normal_quadratic * vn.norm());
                    let mo = (c + a * s).cross(&f);
                    out += Vector6::new(f.x, f.y, f.z, mo.x, mo.y, mo.z) * (wt * h);
                }
            }
        }
        let fa = a * (cyl.axial_quadratic * ua.abs() * ua);
        let ma = c.cross(&fa);
        out + Vector6::new(fa.x, fa.y, fa.z, ma.x, ma.y, ma.z)
    }

    #[test]
    fn moment_from_two_force_integrals_is_the_strip_by_strip_rule() {
        // c x int f + a x int s f regroups the strips' moments exactly; the
        // two agree to rounding (measured: 5.1e-16 of the largest entry).
        let mut rng = Rng::new(44);
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            let cyl = cylinder(&mut rng);
            let nu = rng.vec6(2.0);
            let want = drag_strip_by_strip(&cyl, &nu);
            let d = (cyl.drag(&nu) - want).amax() / want.amax().max(1e-300);
            worst = worst.max(d);
        }
        assert!(worst <= 1e-14, "{worst}");
    }

    #[test]
    fn drag_power_is_never_positive() {
        let mut rng = Rng::new(41);
        for _ in 0..1000 {
            let cyl = cylinder(&mut rng);
            let nu = rng.vec6(2.0);
            assert!(nu.dot(&cyl.drag(&nu)) >= 0.0);
        }
    }

    #[test]
    fn translation_drag_is_morison_in_closed_form() {
        // w = 0: v_n is constant, F_n = (d_l + d_q |v_n|) v_n L exactly.
        let mut rng = Rng::new(42);
        for _ in 0..100 {
            let cyl = cylinder(&mut rng);
            let g = cyl.geometry;
            let v = rng.vec3(1.5);
            let nu = Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
            let ua = g.axis.dot(&v);
            let vn = v - g.axis * ua;
            let dq = 0.5 * RHO * 1.1 * 2.0 * g.radius;
            let da = 0.5 * RHO * 0.0047 * std::f64::consts::PI * 2.0 * g.radius * g.length;
            let f = vn * (0.3 + dq * vn.norm()) * g.length + g.axis * (da * ua.abs() * ua);
            let m = g.center.cross(&f);
            let d = (cyl.drag(&nu) - Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)).amax();
            assert!(d <= 1e-12 * (1.0 + f.norm()), "{d}");
        }
    }

    #[test]
    fn spinning_about_the_centre_has_the_closed_form_moment() {
        // Axis z, centre at the origin, w = (0, W, 0): v_n(s) = s W e_x,
        // M_y = int s (d_l + d_q |s W|) s W ds = d_l W L^3/12 + d_q W|W| L^4/32.
        let g = CylinderGeometry {
            center: Vector3::zeros(),
            axis: Vector3::z(),
            length: 0.145,
            radius: 0.02,
        };
        let co = CylinderCoefficients {
            linear_drag: 0.3,
            ..CylinderCoefficients::default()
        };
        let cyl = Cylinder::new("c", g, &co, RHO, 9.81).unwrap();
        let dq = 0.5 * RHO * 1.1 * 0.04;
        for w in [-2.0, -0.3, 0.7, 1.9] {
            let out = cyl.drag(&Vector6::new(0.0, 0.0, 0.0, 0.0, w, 0.0));
            let l: f64 = 0.145;
            let my = 0.3 * w * l.powi(3) / 12.0 + dq * w * w.abs() * l.powi(4) / 32.0;
            assert!((out[4] - my).abs() <= 1e-15, "{} vs {my}", out[4]);
            assert!(out.fixed_rows::<3>(0).amax() <= 1e-15);
        }
    }

    #[test]
    fn off_centre_flow_converges_to_a_fine_reference() {
        // v_n never vanishes and turns: compare with 4000 midpoint strips;
        // the midpoint rule's error is O(h^2) ~ (L/4000)^2 |f''| ~ 1e-8.
        let mut rng = Rng::new(43);
        for _ in 0..20 {
            let cyl = cylinder(&mut rng);
            let nu = rng.vec6(1.0);
            let g = cyl.geometry;
            let v: Vector3<f64> = nu.fixed_rows::<3>(0).into_owned();
            let w: Vector3<f64> = nu.fixed_rows::<3>(3).into_owned();
            let n = 4000;
            let ds = g.length / n as f64;
            let mut r = Vector6::zeros();
            for k in 0..n {
                let s = -0.5 * g.length + (k as f64 + 0.5) * ds;
                let pt = g.center + g.axis * s;
                let vp = v + w.cross(&pt);
                let vn = vp - g.axis * g.axis.dot(&vp);
                let f = vn * (0.3 + cyl.normal_quadratic * vn.norm()) * ds;
                let m = pt.cross(&f);
                r += Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z);
            }
            let ua = g.axis.dot(&(v + w.cross(&g.center)));
            let fa = g.axis * (cyl.axial_quadratic * ua.abs() * ua);
            let ma = g.center.cross(&fa);
            r += Vector6::new(fa.x, fa.y, fa.z, ma.x, ma.y, ma.z);
            let d = (cyl.drag(&nu) - r).amax();
            assert!(d <= 1e-7 * (1.0 + r.amax()), "{d}");
        }
    }

    #[test]
    fn buoyancy_lifts_at_the_centre() {
        let g = CylinderGeometry {
            center: Vector3::new(0.1, 0.0, 0.0),
            axis: Vector3::x(),
            length: 0.15,
            radius: 0.02,
        };
        let cyl = Cylinder::new("c", g, &CylinderCoefficients::default(), RHO, 9.81).unwrap();
        let b = RHO * 9.81 * std::f64::consts::PI * 0.0004 * 0.15;
        assert!((cyl.buoyancy_force() - b).abs() < 1e-12);
        // Level body, {b} z down: force -B along z, moment c x f = (0, 0.1 B, 0)
        // on the body (nose up); the left-hand-side form is its negative.
        let out = cyl.buoyancy(&Matrix3::identity());
        let want = Vector6::new(0.0, 0.0, b, 0.0, -0.1 * b, 0.0);
        assert!((out - want).amax() < 1e-15);
    }

    #[test]
    fn bad_geometry_and_coefficients_are_refused() {
        let g = CylinderGeometry {
            center: Vector3::zeros(),
            axis: Vector3::z(),
            length: 0.1,
            radius: 0.02,
        };
        let co = CylinderCoefficients::default();
        assert!(Cylinder::new("c", g, &co, RHO, 9.81).is_ok());
        let bad = [
            CylinderGeometry {
                axis: Vector3::zeros(),
                ..g
            },
            CylinderGeometry { length: 0.0, ..g },
            CylinderGeometry { radius: -0.02, ..g },
            CylinderGeometry {
                center: Vector3::new(f64::NAN, 0.0, 0.0),
                ..g
            },
        ];
        for b in bad {
            assert!(Cylinder::new("c", b, &co, RHO, 9.81).is_err(), "{b:?}");
        }
        let bad = [
            CylinderCoefficients {
                drag_coefficient: -1.0,
                ..co
            },
            CylinderCoefficients {
                added_mass_coefficient: f64::NAN,
                ..co
            },
            CylinderCoefficients {
                displaced_volume: Some(-1e-5),
                ..co
            },
            CylinderCoefficients {
                skin_friction_coefficient: f64::INFINITY,
                ..co
            },
        ];
        for b in bad {
            let e = Cylinder::new("c", g, &b, RHO, 9.81).unwrap_err();
            assert!(
                matches!(e, Error::InvalidParameter { name: "c", .. }),
                "{e}"
            );
        }
    }
}
