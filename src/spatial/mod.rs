//! The spatial URVM: a 6-DOF vehicle with a serial arm read from
//! URDF, its kinematics, Jacobians and mobility index. The planar model of
//! [`crate::planar::model`] is the special case of a vehicle that commands surge, sway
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
//! * `impl TaskModel for SpatialModel` ([`task_model`]): the model behind the
//!   generic resolver, with its reference [`SpatialTaskSample`], and the
//!   vehicle's speed limits ([`vehicle_limits`]).
//!
//! # Frames
//! `{n}` is north-east-down and `{b}` forward-starboard-down (Fossen); URDF
//! frames are z-up and are turned by `F = diag(1, -1, -1)` on entry
//! ([`model`] gives the details). Positions, the Jacobian's rows and the
//! orientation error are in `{n}`; body velocities are in `{b}`.
//!
//! # Behind the resolver
//! [`task_model`] implements [`crate::task_model::TaskModel`] for
//! [`SpatialModel`]: configuration `x = [eta; q]` (`7 + l`), velocity
//! `zeta = [nu_sel; q']` (`n = u + l`), `J_p` the first `m` rows of the
//! geometric Jacobian, `J_s = [I_u 0]` (constant: body velocities are the
//! vehicle coordinates), the station error the vehicle pose error in `{b}`,
//! `rho` and its gradient from [`spatial_mobility_gradient`], `x' = T(x) zeta`
//! through Fossen's [`VehiclePose::kinematic_map`], and the joint
//! ([`ArmJoint::limits`]) and vehicle speed limits as a velocity box.
//!
//! The dynamics step (Fossen's vehicle model with the arm) starts from the
//! bodies' [`RigidInertia`], [`Buoyancy`] and the derivatives of `J`
//! (`J' = sum_j dJ/dq_j q_j' + sum_k dJ/d delta_k w_k`).
//!
//! # Through the dynamics
//! [`dynamics`], [`hydrodynamics`], [`thrusters`] and [`allocation`] make the
//! [`plant::SpatialPlant`]; [`control`] is computed torque on the floating
//! base (Eq. 22 with the attitude error on SO(3)) and [`closed_loop`] the
//! loop of Fig. 3 in 3-D: the resolver's reference, computed torque, the
//! allocation, the plant, or at the velocity level the resolver's rates into
//! the body-velocity controller [`velocity_control`] and the joints' servos
//! (docs/spatial-control.md).

pub mod allocation;
pub mod case_study;
pub mod closed_loop;
pub mod control;
pub mod control_loop;
pub mod controller;
pub mod cubic_spline;
pub mod dofs;
pub mod dynamics;
pub mod hydrodynamics;
pub mod joint_drive;
pub mod kinematics;
pub mod mobility;
pub mod model;
pub mod orientation;
pub mod params;
pub mod plant;
pub mod pose;
pub mod replay;
pub mod system_dynamics;
pub mod task_model;
pub mod thrusters;
pub mod trajectory;
pub mod urdf;
pub mod urdf_limits;
pub mod vehicle_limits;
pub mod velocity_control;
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
pub use task_model::{SpatialTaskKinematics, SpatialTaskSample, POSE_COORDS};
pub use trajectory::SpatialTrajectory;
pub use urdf::ArmSpec;
