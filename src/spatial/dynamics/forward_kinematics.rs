//! The outward pass shared by the algorithms: joint transforms, body poses in
//! `{n}`, gravity in body coordinates, body velocities and velocity-product
//! accelerations (Featherstone 2008, the first loop of Table 5.1).
//!
//! * `X_i = X(T_i(q_i))`, `T_i` of [`super::rigid_body_model`];
//! * `R_i = R_{p} E_i^T`, `p_i = p_{p} + R_{p} r_i` (body `i` -> `{n}`; body 0 is
//!   the vehicle pose);
//! * `g_i = R_i^T g` (m/s^2);
//! * `v_0 = nu`, `v_i = X_i v_{p} + S_i q_i'`, `c_i = v_i x S_i q_i'`
//!   (constant `S_i` in body coordinates).

use crate::error::{check_finite, check_len, Result};
use crate::spatial::pose::VehiclePose;

use super::rigid_body_model::RigidBodyModel;
use super::spatial_algebra::{cross_motion, SpatialTransform};
use super::workspace::Workspace;

/// Check a configuration: `q` of length `l`, everything finite.
pub(crate) fn check_configuration(
    model: &RigidBodyModel,
    pose: &VehiclePose,
    q: &[f64],
) -> Result<()> {
    check_len("q", model.n_joints(), q.len())?;
    check_finite("q", q)?;
    check_finite("vehicle position", pose.position.as_slice())?;
    check_finite("vehicle orientation", pose.orientation.coords.as_slice())
}

/// Check a generalised vector (`v`, `v'` or `tau`) of length `6 + l`.
pub(crate) fn check_generalized(
    model: &RigidBodyModel,
    what: &'static str,
    x: &[f64],
) -> Result<()> {
    check_len(what, model.nv(), x.len())?;
    check_finite(what, x)
}

/// Transforms, poses and gravity (unchecked arguments). The joint
/// transforms are recomputed only when `q` differs from the last call's on
/// this workspace, which belongs to `model` (the model's joints do not
/// change after construction).
pub(crate) fn update_positions(
    model: &RigidBodyModel,
    ws: &mut Workspace,
    pose: &VehiclePose,
    q: &[f64],
) {
    let r0 = pose.rotation();
    ws.rot[0] = r0;
    ws.pos[0] = pose.position;
    ws.grav[0] = r0.tr_mul(model.gravity());
    let placed = ws
        .placed_q
        .iter()
        .zip(q)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    for i in 1..model.n_bodies() {
        let p = model.parent_of(i);
        if !placed {
            let t = model.tree_joint(i).placement(q[i - 1]);
            ws.placement[i] = t;
            ws.xup[i] = SpatialTransform::from_placement(&t);
        }
        let t = ws.placement[i];
        ws.pos[i] = ws.pos[p] + ws.rot[p] * t.translation;
        ws.rot[i] = ws.rot[p] * t.rotation;
        ws.grav[i] = t.rotation.tr_mul(&ws.grav[p]);
    }
    ws.placed_q.copy_from_slice(q);
}

/// Body velocities and `c_i` (unchecked; after [`update_positions`]).
pub(crate) fn update_velocities(model: &RigidBodyModel, ws: &mut Workspace, v: &[f64]) {
    ws.vel[0].copy_from_slice(&v[..6]);
    ws.bias_acc[0].fill(0.0);
    for i in 1..model.n_bodies() {
        let vj = model.tree_joint(i).subspace * v[RigidBodyModel::dof(i)];
        let vi = ws.xup[i].apply_motion(&ws.vel[model.parent_of(i)]) + vj;
        ws.vel[i] = vi;
        ws.bias_acc[i] = cross_motion(&vi, &vj);
    }
}
