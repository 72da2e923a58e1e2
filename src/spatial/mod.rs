//! The spatial URVM (issue 13): a 6-DOF vehicle with a serial arm read from
//! URDF, its kinematics, Jacobians and mobility index. The planar model of
//! [`crate::model`] is the special case of a vehicle that commands surge, sway
//! and yaw carrying an arm of parallel vertical revolute axes (the tests hold
//! the two to 1e-12).
//!
//! # Pieces
//! * [`SpatialModel`] ([`model`]): immutable geometry, limits and mass
//!   properties, built from URDF by [`SpatialModel::from_urdf_str`] /
//!   [`SpatialModel::from_urdf_file`] with an [`ArmSpec`] ([`urdf`]); the
//!   commanded vehicle DOFs ([`VehicleDofs`]) and the task
//!   ([`SpatialTask`], position or pose) are parameters of it.
//! * [`VehiclePose`] ([`pose`]): position and unit quaternion, Fossen's
//!   body velocities and kinematic map `eta' = J(eta) nu`.
//! * [`SpatialKinematics`] ([`kinematics`]): the workspace of forward
//!   kinematics, the geometric Jacobian with respect to `zeta = [nu_sel; q']`
//!   and its derivatives with respect to every joint and the attitude.
//! * [`spatial_mobility_gradient`] ([`mobility`]): `rho` on `J_m,p` (Sec. 5)
//!   and its corrected gradient.
//! * [`orientation_error`] ([`orientation`]): the error of a pose task.
//!
//! # Frames
//! `{n}` is north-east-down and `{b}` forward-starboard-down (Fossen); URDF
//! frames are z-up and are turned by `F = diag(1, -1, -1)` on entry
//! ([`model`] gives the details). Positions, the Jacobian's rows and the
//! orientation error are in `{n}`; body velocities are in `{b}`.
//!
//! # Behind the resolver (the next step)
//! The resolver of [`crate::resolver`] needs from a model, per step, exactly
//! what this module provides, so that both models can implement one trait
//! (say `TaskModel`) and the schemes become generic over it:
//!
//! * dimensions: `n_dof()` (system velocity `n = u + l`), `n_vehicle()`
//!   (`u`, the secondary task's size), `task_rows()` (`m`);
//! * `update(state)` at a configuration (here vehicle pose and `q`; the
//!   planar `q` vector is one instance of it);
//! * the task value and its error (position; position and
//!   [`orientation_error`]) and the task Jacobian `J_p` (m x n,
//!   [`SpatialKinematics::task_jacobian`]);
//! * the secondary (station-keeping) Jacobian `J_s = [I_u 0]`: with body
//!   velocities as the vehicle coordinates it is constant here too, and the
//!   station-keeping error is the vehicle pose error expressed in `{b}`;
//! * the mobility index and its gradient over the `n` coordinates
//!   ([`spatial_mobility_gradient`]), computed from `J_m,p`
//!   ([`SpatialKinematics::arm_jacobian`]) and its derivatives;
//! * integration of `zeta` over a step (the vehicle through
//!   [`VehiclePose::kinematic_map`], or exactly on SE(3)), and the joint and
//!   velocity limits ([`ArmJoint::limits`]).
//!
//! The dynamics step (Fossen's vehicle model with the arm) starts from the
//! bodies' [`RigidInertia`], [`Buoyancy`] and the derivatives of `J`
//! (`J' = sum_j dJ/dq_j q_j' + sum_k dJ/d delta_k w_k`).

pub mod dofs;
pub mod kinematics;
pub mod mobility;
pub mod model;
pub mod orientation;
pub mod pose;
pub mod urdf;
mod xml_scan;

pub use dofs::{Dof, VehicleDofs};
pub use kinematics::SpatialKinematics;
pub use mobility::{
    spatial_mobility_gradient, spatial_mobility_index, SpatialMobility, SpatialMobilityWorkspace,
};
pub use model::{
    ArmJoint, Buoyancy, JointKind, JointLimits, RigidInertia, SpatialModel, SpatialTask, Transform,
};
pub use orientation::orientation_error;
pub use pose::VehiclePose;
pub use urdf::ArmSpec;
