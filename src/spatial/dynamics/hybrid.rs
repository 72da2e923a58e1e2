//! Hybrid dynamics of the floating-base tree with every arm joint prescribed
//! and the base free (Featherstone 2008, Sec. 9.3 "hybrid dynamics", here in
//! the partitioned form of the joint-space equation of motion).
//!
//! Partition `M v' + h = tau + J^T f_ext` into the base rows `b` (the six of
//! `nu`) and the joint rows `j`. With the joint accelerations `q''` given,
//! the base rows read `M_bb nu' + M_bj q'' + h_b = tau_b + (J^T f_ext)_b`,
//! so
//!
//! `nu' = M_bb^-1 (tau_b - r_b)`, `r_b = RNEA(x, v, [0; q''], f_ext)_b`,
//!
//! `r_b = M_bj q'' + h_b - (J^T f_ext)_b` being the base rows of inverse
//! dynamics with zero base acceleration (Table 5.1). `M_bb` is the
//! composite spatial inertia of the whole system in `{b}` (the first pass of
//! Table 6.2, rigid plus added inertia). The joint efforts that realise the
//! motion are the joint rows of `RNEA(x, v, [nu'; q''], f_ext)`.

use nalgebra::{Cholesky, Vector6, U6};

use crate::error::{check_len, Error, Result};

use super::external_wrenches::check_wrenches;
use super::forward_kinematics::check_generalized;
use super::rigid_body_model::RigidBodyModel;
use super::rnea::rnea_unchecked;
use super::spatial_algebra::Force;
use super::workspace::Workspace;

/// `nu'` (m/s^2, rad/s^2 in `{b}`) at the state of the last
/// [`super::body_motion::update_body_motion`] on `ws`, for the base wrench
/// `tau_b` (N, N m in `{b}` about its origin), the prescribed generalised
/// acceleration `vdot` (`6 + l`: its first six entries are ignored and set to
/// zero, its last `l` are `q''`) and the external wrenches (module docs).
pub fn hybrid_base_acceleration(
    model: &RigidBodyModel,
    ws: &mut Workspace,
    tau_b: &Vector6<f64>,
    vdot: &mut [f64],
    f_ext: Option<&[Force]>,
) -> Result<Vector6<f64>> {
    let m_bb = base_inertia_factor(model, ws)?;
    hybrid_base_acceleration_factored(model, ws, tau_b, vdot, f_ext, &m_bb)
}

/// The Cholesky factor of `M_bb`, the composite spatial inertia of the
/// whole system in `{b}` about its origin (rigid plus added; the first loop
/// of Featherstone 2008, Table 6.2), at the joint positions of the last
/// [`super::body_motion::update_body_motion`] on `ws`. `M_bb` depends on
/// the joint positions only (not on the vehicle's pose or any velocity), so
/// a caller may keep the factor for as long as the joints stay where they
/// are. Refuses an `M_bb` that is not positive definite.
pub fn base_inertia_factor(
    model: &RigidBodyModel,
    ws: &mut Workspace,
) -> Result<Cholesky<f64, U6>> {
    let nb = model.n_bodies();
    for i in 0..nb {
        ws.inertia[i] = *model.total_inertia(i);
    }
    for i in (1..nb).rev() {
        let ic = ws.xup[i].transpose_apply_inertia(&ws.inertia[i]);
        ws.inertia[model.parent_of(i)] += ic;
    }
    let m_bb = (ws.inertia[0] + ws.inertia[0].transpose()) * 0.5;
    m_bb.cholesky().ok_or_else(|| Error::Numerical {
        what: "the composite inertia of the system is not positive definite".to_string(),
    })
}

/// [`hybrid_base_acceleration`] with the factor `m_bb` of
/// [`base_inertia_factor`] at the joint positions of the last
/// [`super::body_motion::update_body_motion`] on `ws` (a factor of other
/// positions gives the dynamics of a wrong inertia).
pub fn hybrid_base_acceleration_factored(
    model: &RigidBodyModel,
    ws: &mut Workspace,
    tau_b: &Vector6<f64>,
    vdot: &mut [f64],
    f_ext: Option<&[Force]>,
    m_bb: &Cholesky<f64, U6>,
) -> Result<Vector6<f64>> {
    check_len("v'", model.nv(), vdot.len())?;
    vdot[..6].fill(0.0);
    check_generalized(model, "v'", vdot)?;
    check_wrenches(model, f_ext)?;
    if !tau_b.iter().all(|x| x.is_finite()) {
        return Err(Error::NonFinite {
            what: "base wrench",
        });
    }
    rnea_unchecked(model, ws, Some(vdot), f_ext, true);
    let rhs = tau_b - ws.tau.fixed_rows::<6>(0);
    Ok(m_bb.solve(&rhs))
}
