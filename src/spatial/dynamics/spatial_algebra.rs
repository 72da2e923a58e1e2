//! Spatial (6-D) vector algebra after Featherstone ("Rigid Body Dynamics
//! Algorithms", 2008, Ch. 2), in the linear-first order of Fossen's `nu`.
//!
//! # Conventions
//! * A motion vector (twist, spatial velocity or acceleration) is
//!   `m = [v; w]`: the linear velocity of the frame's origin (m/s) and the
//!   angular velocity (rad/s), both in the frame's axes.
//! * A force vector (wrench) is `f = [f; n]`: the force (N) and the moment
//!   about the frame's origin (N m), both in the frame's axes.
//! * A spatial inertia `I` (6 x 6, symmetric) maps a motion to the momentum
//!   `h = I m` about the frame's origin. For a rigid body of mass `m`, centre
//!   of mass `c` and inertia `I_c` about it (Featherstone Eq. 2.63, reordered):
//!   `I = [[m E, -m S(c)], [m S(c), I_c - m S(c) S(c)]]`. Added (fluid)
//!   inertia is any symmetric 6 x 6 matrix in the same coordinates.
//! * `S(a)` is the skew matrix of the cross product, `S(a) b = a x b`.
//!
//! Everything here works on stack-allocated `nalgebra` types.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::spatial::model::{RigidInertia, Transform};

/// A motion vector `[v; w]` (m/s, rad/s), see the module docs.
pub type Motion = Vector6<f64>;
/// A force vector `[f; n]` (N, N m), see the module docs.
pub type Force = Vector6<f64>;
/// A spatial inertia (kg, kg m, kg m^2), see the module docs.
pub type SpatialInertia = Matrix6<f64>;

/// `S(a)`: `S(a) b = a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `S(r) M`: column by column `r x m_j`.
fn skew_times(r: &Vector3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_columns(&[
        r.cross(&m.column(0).into_owned()),
        r.cross(&m.column(1).into_owned()),
        r.cross(&m.column(2).into_owned()),
    ])
}

/// `M S(r)`: row by row `m_i x r` (as `m_i^T S(r) = (S(r)^T m_i)^T`).
fn times_skew(m: &Matrix3<f64>, r: &Vector3<f64>) -> Matrix3<f64> {
    let row = |i: usize| {
        let mi = Vector3::new(m[(i, 0)], m[(i, 1)], m[(i, 2)]);
        mi.cross(r).transpose()
    };
    Matrix3::from_rows(&[row(0), row(1), row(2)])
}

/// The linear part of a spatial vector.
#[inline]
pub fn linear(m: &Vector6<f64>) -> Vector3<f64> {
    m.fixed_rows::<3>(0).into_owned()
}

/// The angular part of a spatial vector.
#[inline]
pub fn angular(m: &Vector6<f64>) -> Vector3<f64> {
    m.fixed_rows::<3>(3).into_owned()
}

/// A spatial vector from its linear and angular parts.
#[inline]
pub fn spatial(lin: &Vector3<f64>, ang: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}

/// `m x m2`, the motion cross product (Featherstone Eq. 2.31):
/// `[w x v2 + v x w2; w x w2]` for `m = [v; w]`, `m2 = [v2; w2]`.
#[inline]
pub fn cross_motion(m: &Motion, m2: &Motion) -> Motion {
    let (v, w) = (linear(m), angular(m));
    let (v2, w2) = (linear(m2), angular(m2));
    spatial(&(w.cross(&v2) + v.cross(&w2)), &w.cross(&w2))
}

/// `m x* f`, the force cross product (Featherstone Eq. 2.32):
/// `[w x f; w x n + v x f]` for `m = [v; w]`, `f = [f; n]`.
#[inline]
pub fn cross_force(m: &Motion, f: &Force) -> Force {
    let (v, w) = (linear(m), angular(m));
    let (fl, n) = (linear(f), angular(f));
    spatial(&w.cross(&fl), &(w.cross(&n) + v.cross(&fl)))
}

/// `crm(m)`, the 6 x 6 matrix of `m x`: `crm(m) m2 = m x m2`,
/// `[[S(w), S(v)], [0, S(w)]]`.
pub fn crm(m: &Motion) -> Matrix6<f64> {
    let (sv, sw) = (skew(&linear(m)), skew(&angular(m)));
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&sw);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&sv);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&sw);
    out
}

/// `crf(m) = -crm(m)^T`, the 6 x 6 matrix of `m x*`: `crf(m) f = m x* f`.
pub fn crf(m: &Motion) -> Matrix6<f64> {
    -crm(m).transpose()
}

/// The 6 x 6 matrix of `m -> m x* f` for a fixed force `f` (skew-symmetric):
/// `[[0, -S(f)], [-S(f), -S(n)]]` for `f = [f; n]`.
pub fn crf_bar(f: &Force) -> Matrix6<f64> {
    let (sf, sn) = (skew(&linear(f)), skew(&angular(f)));
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sf));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sf));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-sn));
    out
}

/// The spatial inertia of a rigid body about the origin of its frame
/// (module docs).
pub fn rigid_spatial_inertia(body: &RigidInertia) -> SpatialInertia {
    let m = body.mass;
    let sc = skew(&body.com);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * m));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sc * m));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(sc * m));
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(body.inertia - sc * sc * m));
    out
}

/// A Plucker transform `X` from frame `A` to frame `B` (Featherstone
/// Eq. 2.24): `B`'s axes are `A`'s turned by `rotation^T`, so that
/// `p_B = rotation (p_A - translation)`, and `translation` is `B`'s origin in
/// `A` (m). It maps motion vectors in `A` coordinates to `B` coordinates,
/// `X = [[E, -E S(r)], [0, E]]` (`E` = `rotation`, `r` = `translation`), and
/// force vectors by `X* = X^-T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialTransform {
    /// `E`: coordinates in `A` to coordinates in `B`.
    pub rotation: Matrix3<f64>,
    /// `r`: the origin of `B` in `A` coordinates (m).
    pub translation: Vector3<f64>,
}

impl Default for SpatialTransform {
    fn default() -> Self {
        SpatialTransform::identity()
    }
}

impl SpatialTransform {
    /// The identity.
    pub fn identity() -> Self {
        SpatialTransform {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The Plucker transform from a parent frame to a child frame placed by
    /// the rigid transform `t` (`p_parent = R p_child + t`): `E = R^T`,
    /// `r = t`.
    pub fn from_placement(t: &Transform) -> Self {
        SpatialTransform {
            rotation: t.rotation.transpose(),
            translation: t.translation,
        }
    }

    /// `X m`: a motion vector in `A` coordinates to `B` coordinates,
    /// `[E (v - r x w); E w]`.
    #[inline]
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        let (v, w) = (linear(m), angular(m));
        spatial(
            &(self.rotation * (v - self.translation.cross(&w))),
            &(self.rotation * w),
        )
    }

    /// `X^-1 m`: a motion vector in `B` coordinates to `A` coordinates,
    /// `[E^T v + r x E^T w; E^T w]`.
    #[inline]
    pub fn inverse_apply_motion(&self, m: &Motion) -> Motion {
        let w = self.rotation.tr_mul(&angular(m));
        let v = self.rotation.tr_mul(&linear(m)) + self.translation.cross(&w);
        spatial(&v, &w)
    }

    /// `X* f`: a force vector in `A` coordinates to `B` coordinates,
    /// `[E f; E (n - r x f)]`.
    #[inline]
    pub fn apply_force(&self, f: &Force) -> Force {
        let (fl, n) = (linear(f), angular(f));
        spatial(
            &(self.rotation * fl),
            &(self.rotation * (n - self.translation.cross(&fl))),
        )
    }

    /// `X^T f`: a force vector in `B` coordinates to `A` coordinates,
    /// `[E^T f; E^T n + r x E^T f]`.
    #[inline]
    pub fn transpose_apply_force(&self, f: &Force) -> Force {
        let fl = self.rotation.tr_mul(&linear(f));
        let n = self.rotation.tr_mul(&angular(f)) + self.translation.cross(&fl);
        spatial(&fl, &n)
    }

    /// `X` as a 6 x 6 matrix.
    pub fn motion_matrix(&self) -> Matrix6<f64> {
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        out.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-self.rotation * skew(&self.translation)));
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        out
    }

    /// `X^T I X`: a spatial inertia in `B` coordinates seen in `A`
    /// coordinates (Featherstone Eq. 2.66), for any 6 x 6 `I` (rigid plus
    /// added inertia), by 3 x 3 blocks. With `X = diag(E, E) T`,
    /// `T = [[1, -S], [0, 1]]`, `S = S(r)` and `E^T I E` blockwise
    /// `J = [[A, B], [C, D]]`:
    /// `X^T I X = [[A, B - A S], [C + S A, D - C S + S (B - A S)]]`,
    /// the products with `S` taken as cross products.
    pub fn transpose_apply_inertia(&self, inertia: &SpatialInertia) -> SpatialInertia {
        let (e, r) = (&self.rotation, &self.translation);
        let et = e.transpose();
        let block = |i: usize, j: usize| -> Matrix3<f64> {
            Matrix3::new(
                inertia[(i, j)],
                inertia[(i, j + 1)],
                inertia[(i, j + 2)],
                inertia[(i + 1, j)],
                inertia[(i + 1, j + 1)],
                inertia[(i + 1, j + 2)],
                inertia[(i + 2, j)],
                inertia[(i + 2, j + 1)],
                inertia[(i + 2, j + 2)],
            )
        };
        let a = et * (block(0, 0) * e);
        let b = et * (block(0, 3) * e);
        let c = et * (block(3, 0) * e);
        let d = et * (block(3, 3) * e);
        let y12 = b - times_skew(&a, r);
        let y21 = c + skew_times(r, &a);
        let y22 = d - times_skew(&c, r) + skew_times(r, &y12);
        Matrix6::from_fn(|i, j| {
            let blk = match (i < 3, j < 3) {
                (true, true) => &a,
                (true, false) => &y12,
                (false, true) => &y21,
                (false, false) => &y22,
            };
            blk[(i % 3, j % 3)]
        })
    }

    /// `self * first`: the transform from `first`'s `A` to `self`'s `B`,
    /// when `first` ends in the frame `self` starts from.
    pub fn after(&self, first: &SpatialTransform) -> SpatialTransform {
        SpatialTransform {
            rotation: self.rotation * first.rotation,
            translation: first.translation + first.rotation.tr_mul(&self.translation),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_transform() -> SpatialTransform {
        SpatialTransform::from_placement(&Transform::from_xyz_rpy(
            [0.3, -0.2, 0.5],
            [0.4, -0.7, 1.1],
        ))
    }

    fn sample_motion() -> Motion {
        Motion::new(0.1, -0.4, 0.7, 0.3, 0.2, -0.5)
    }

    #[test]
    fn blockwise_congruence_is_the_dense_product() {
        // A general (non-symmetric) 6 x 6 matrix: every block of the
        // blockwise X^T I X against the dense product of the matrices.
        let x = sample_transform();
        let i =
            Matrix6::from_fn(|r, c| ((r * 7 + c * 3) as f64 * 0.37).sin() + (r == c) as u8 as f64);
        let xm = x.motion_matrix();
        let dense = xm.transpose() * i * xm;
        let d = (x.transpose_apply_inertia(&i) - dense).amax();
        assert!(d <= 1e-14 * dense.amax(), "{d}");
    }

    #[test]
    fn transforms_agree_with_their_matrices() {
        let x = sample_transform();
        let xm = x.motion_matrix();
        let m = sample_motion();
        let f = Force::new(1.0, -2.0, 0.5, 0.3, 0.8, -0.1);
        let xf = xm.try_inverse().unwrap().transpose();
        assert!((x.apply_motion(&m) - xm * m).norm() < 1e-14);
        assert!((x.inverse_apply_motion(&(xm * m)) - m).norm() < 1e-14);
        assert!((x.apply_force(&f) - xf * f).norm() < 1e-14);
        assert!((x.transpose_apply_force(&f) - xm.transpose() * f).norm() < 1e-14);
    }

    #[test]
    fn power_is_invariant_under_a_change_of_frame() {
        let x = sample_transform();
        let m = sample_motion();
        let f = Force::new(1.0, -2.0, 0.5, 0.3, 0.8, -0.1);
        assert!((x.apply_motion(&m).dot(&x.apply_force(&f)) - m.dot(&f)).abs() < 1e-14);
    }

    #[test]
    fn composed_transform_is_the_product_of_the_matrices() {
        let a = sample_transform();
        let b = SpatialTransform::from_placement(&Transform::from_xyz_rpy(
            [-0.1, 0.6, 0.2],
            [-1.2, 0.3, 0.4],
        ));
        let ab = b.after(&a);
        assert!((ab.motion_matrix() - b.motion_matrix() * a.motion_matrix()).norm() < 1e-14);
    }

    #[test]
    fn cross_products_match_their_matrices_and_crf_bar_is_skew() {
        let m = sample_motion();
        let m2 = Motion::new(-0.3, 0.5, 0.2, 0.9, -0.6, 0.1);
        let f = Force::new(1.0, -2.0, 0.5, 0.3, 0.8, -0.1);
        assert!((crm(&m) * m2 - cross_motion(&m, &m2)).norm() < 1e-15);
        assert!((crf(&m) * f - cross_force(&m, &f)).norm() < 1e-15);
        assert!((crf_bar(&f) * m - cross_force(&m, &f)).norm() < 1e-15);
        let b = crf_bar(&f);
        assert!((b + b.transpose()).norm() == 0.0);
    }

    #[test]
    fn rigid_inertia_gives_the_momentum_of_the_body() {
        let body = RigidInertia {
            mass: 2.5,
            com: Vector3::new(0.1, -0.3, 0.2),
            inertia: Matrix3::new(0.2, 0.01, -0.02, 0.01, 0.3, 0.03, -0.02, 0.03, 0.25),
        };
        let i = rigid_spatial_inertia(&body);
        let m = sample_motion();
        let (v, w) = (linear(&m), angular(&m));
        let vc = v + w.cross(&body.com);
        let p = vc * body.mass;
        let l = body.inertia * w + body.com.cross(&p);
        let h = i * m;
        assert!((linear(&h) - p).norm() < 1e-14);
        assert!((angular(&h) - l).norm() < 1e-14);
        assert!((i - i.transpose()).norm() == 0.0);
    }
}
