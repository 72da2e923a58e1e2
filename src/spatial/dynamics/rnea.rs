//! Inverse dynamics of the floating-base tree by the recursive Newton-Euler
//! algorithm (Featherstone 2008, Ch. 5, Table 5.1; the floating base of
//! Ch. 9 as a 6-DOF joint with `S = 1` whose acceleration is given).
//!
//! Given the configuration (vehicle pose, `q`), `v = [nu; q']` and
//! `v' = [nu'; q'']`, it returns the generalised force
//! `tau = M(q) v' + C(q, v) v + g(eta, q) - sum_i J_i^T f_ext,i` that produces
//! them ([`super::rigid_body_model`] for the layout):
//!
//! * outward: `a_0 = nu'` (the spatial acceleration of `{b}` in `{b}`
//!   coordinates is the derivative of the body twist: `v x v = 0`),
//!   `a_i = X_i a_p + S_i q_i'' + c_i` (constant `S_i`);
//! * per body: `f_i = I_i a_i + v_i x* I_i v_i - I_RB,i [g_i; 0] - f_ext,i`
//!   (gravity on the rigid part only, `g_i` gravity in body coordinates; with
//!   an added inertia the product term is Kirchhoff's, which gives Fossen's
//!   `C_A(nu) nu`);
//! * inward: `tau_i = S_i^T f_i`, `f_p += X_i^T f_i`; the
//!   vehicle's row is `tau[0..6] = f_0`, the wrench the vehicle must receive
//!   (N, N m in `{b}` about its origin).
//!
//! With `nu = 0` and `nu' = 0` the joint rows are the fixed-base inverse
//! dynamics of the arm on a vehicle held at that pose.

use crate::error::Result;
use crate::spatial::pose::VehiclePose;

use super::external_wrenches::{check_wrenches, wrench};
use super::forward_kinematics::{
    check_configuration, check_generalized, update_positions, update_velocities,
};
use super::rigid_body_model::RigidBodyModel;
use super::spatial_algebra::{cross_force, Force, Motion};
use super::workspace::Workspace;

/// `tau` for the given state and acceleration (module docs); `f_ext` one
/// wrench per body or `None`. The result is also in [`Workspace::tau`].
pub fn rnea<'w>(
    model: &RigidBodyModel,
    ws: &'w mut Workspace,
    pose: &VehiclePose,
    q: &[f64],
    v: &[f64],
    vdot: &[f64],
    f_ext: Option<&[Force]>,
) -> Result<&'w [f64]> {
    check_configuration(model, pose, q)?;
    check_generalized(model, "v", v)?;
    check_generalized(model, "v'", vdot)?;
    check_wrenches(model, f_ext)?;
    update_positions(model, ws, pose, q);
    update_velocities(model, ws, v);
    rnea_unchecked(model, ws, Some(vdot), f_ext, true);
    Ok(ws.tau.as_slice())
}

/// The passes after [`update_velocities`]; `vdot = None` is `v' = 0`,
/// `with_gravity = false` drops the gravity term.
pub(crate) fn rnea_unchecked(
    model: &RigidBodyModel,
    ws: &mut Workspace,
    vdot: Option<&[f64]>,
    f_ext: Option<&[Force]>,
    with_gravity: bool,
) {
    let nb = model.n_bodies();
    for i in 0..nb {
        let a = match (i, vdot) {
            (0, Some(vd)) => Motion::from_column_slice(&vd[..6]),
            (0, None) => Motion::zeros(),
            (_, vd) => {
                let qdd = vd.map_or(0.0, |vd| vd[RigidBodyModel::dof(i)]);
                ws.xup[i].apply_motion(&ws.acc[model.parent_of(i)])
                    + model.tree_joint(i).subspace * qdd
                    + ws.bias_acc[i]
            }
        };
        ws.acc[i] = a;
        let inertia = model.total_inertia(i);
        let v = ws.vel[i];
        let mut f = inertia * a + cross_force(&v, &(inertia * v)) - wrench(f_ext, i);
        if with_gravity {
            // The weight: the rigid inertia times the linear acceleration
            // `g` (the angular part of `[g; 0]` is zero).
            f -= model.rigid_spatial(i).fixed_columns::<3>(0) * ws.grav[i];
        }
        ws.force[i] = f;
    }
    for i in (1..nb).rev() {
        let f = ws.force[i];
        ws.tau[RigidBodyModel::dof(i)] = model.tree_joint(i).subspace.dot(&f);
        let p = model.parent_of(i);
        let fp = ws.xup[i].transpose_apply_force(&f);
        ws.force[p] += fp;
    }
    let f0 = ws.force[0];
    ws.tau.rows_mut(0, 6).copy_from(&f0);
}
