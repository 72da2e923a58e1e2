//! The buffers of the rigid-body algorithms, sized once per model so that the
//! per-step calls ([`super::rnea()`], [`super::crba()`], [`super::aba()`], ...) do
//! not touch the heap. One workspace serves every algorithm; each call
//! overwrites what it uses and leaves its result in its output field.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3};

use super::rigid_body_model::RigidBodyModel;
use super::spatial_algebra::{Force, Motion, SpatialInertia, SpatialTransform};
use crate::spatial::model::Transform;

/// Per-body and per-DOF scratch (module docs). Body `0` is the vehicle.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// `X_i`: Plucker transform from body `parent(i)` to body `i` (entry 0
    /// unused).
    pub(crate) xup: Vec<SpatialTransform>,
    /// Each joint's placement `parent -> child` at `placed_q`, of which
    /// `xup` holds the spatial transform.
    pub(crate) placement: Vec<Transform>,
    /// The joint positions of `placement` and `xup` (bit for bit; NaN:
    /// none): the joint transforms depend on `q` alone, and an integrator's
    /// stages often revisit the same `q` (prescribed joints).
    pub(crate) placed_q: Vec<f64>,
    /// Rotation body `i` -> `{n}`.
    pub(crate) rot: Vec<Matrix3<f64>>,
    /// Origin of body `i` in `{n}` (m).
    pub(crate) pos: Vec<Vector3<f64>>,
    /// Gravity in body-`i` coordinates (m/s^2).
    pub(crate) grav: Vec<Vector3<f64>>,
    /// Spatial velocity of body `i` (body coordinates).
    pub(crate) vel: Vec<Motion>,
    /// Spatial acceleration of body `i` (body coordinates).
    pub(crate) acc: Vec<Motion>,
    /// Velocity-product acceleration `c_i = v_i x S_i q_i'`.
    pub(crate) bias_acc: Vec<Motion>,
    /// Force transmitted across joint `i` (RNEA) or bias force `p^A_i` (ABA).
    pub(crate) force: Vec<Force>,
    /// Composite (CRBA) or articulated (ABA) inertia of body `i`.
    pub(crate) inertia: Vec<SpatialInertia>,
    /// ABA: `U_i = I^A_i S_i`.
    pub(crate) u_force: Vec<Force>,
    /// ABA: `D_i = S_i^T U_i`.
    pub(crate) d: Vec<f64>,
    /// ABA: `u_i = tau_i - S_i^T p^A_i`.
    pub(crate) u: Vec<f64>,
    /// Coriolis matrix: world-frame columns of the motion subspaces per DOF.
    pub(crate) s_world: Vec<Motion>,
    /// Coriolis matrix: their time derivatives.
    pub(crate) sdot_world: Vec<Motion>,
    /// Coriolis matrix: per body, `X^T I X` and `B(I, v)` in world
    /// coordinates.
    pub(crate) i_world: Vec<SpatialInertia>,
    pub(crate) b_world: Vec<Matrix6<f64>>,
    /// Body owning each DOF (the vehicle's six are body 0).
    pub(crate) dof_body: Vec<usize>,
    /// Output of [`super::rnea()`] / [`super::nonlinear_effects`] /
    /// [`super::generalized_gravity`]: `tau` (`6 + l`).
    pub(crate) tau: DVector<f64>,
    /// Output of [`super::aba()`]: `v'` (`6 + l`).
    pub(crate) vdot: DVector<f64>,
    /// Output of [`super::crba()`]: `M` (`(6 + l)^2`).
    pub(crate) mass: DMatrix<f64>,
    /// Output of [`super::coriolis_matrix`]: `C` (`(6 + l)^2`).
    pub(crate) coriolis: DMatrix<f64>,
}

impl Workspace {
    /// Buffers for `model`.
    pub fn new(model: &RigidBodyModel) -> Self {
        let nb = model.n_bodies();
        let nv = model.nv();
        let mut dof_body = vec![0; nv];
        for (i, b) in dof_body.iter_mut().enumerate().skip(6) {
            *b = i - 5;
        }
        Workspace {
            xup: vec![SpatialTransform::identity(); nb],
            placement: vec![Transform::identity(); nb],
            placed_q: vec![f64::NAN; model.n_joints()],
            rot: vec![Matrix3::identity(); nb],
            pos: vec![Vector3::zeros(); nb],
            grav: vec![Vector3::zeros(); nb],
            vel: vec![Motion::zeros(); nb],
            acc: vec![Motion::zeros(); nb],
            bias_acc: vec![Motion::zeros(); nb],
            force: vec![Force::zeros(); nb],
            inertia: vec![SpatialInertia::zeros(); nb],
            u_force: vec![Force::zeros(); nb],
            d: vec![0.0; nb],
            u: vec![0.0; nb],
            s_world: vec![Motion::zeros(); nv],
            sdot_world: vec![Motion::zeros(); nv],
            i_world: vec![SpatialInertia::zeros(); nb],
            b_world: vec![Matrix6::zeros(); nb],
            dof_body,
            tau: DVector::zeros(nv),
            vdot: DVector::zeros(nv),
            mass: DMatrix::zeros(nv, nv),
            coriolis: DMatrix::zeros(nv, nv),
        }
    }

    /// The last `tau` computed.
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }

    /// The last `v'` computed by [`super::aba()`].
    pub fn vdot(&self) -> &DVector<f64> {
        &self.vdot
    }

    /// The last `M` computed by [`super::crba()`].
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass
    }

    /// The last `C` computed by [`super::coriolis_matrix`].
    pub fn coriolis(&self) -> &DMatrix<f64> {
        &self.coriolis
    }

    /// Rotation body `i` -> `{n}` and origin of body `i` in `{n}` at the last
    /// configuration an algorithm was called at (`None` past the last body).
    pub fn body_pose(&self, i: usize) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        Some((*self.rot.get(i)?, *self.pos.get(i)?))
    }

    /// Spatial velocity of body `i` in its own coordinates at the last state a
    /// velocity-dependent algorithm was called at (`None` past the last body).
    pub fn body_velocity(&self, i: usize) -> Option<Motion> {
        self.vel.get(i).copied()
    }
}
