//! The planar URVM of the paper's Sec. 4: a vehicle in the horizontal plane
//! (surge, sway, yaw) carrying an n-link planar revolute arm, with its
//! kinematics and mobility index (Eqs. 17-18), its dynamics (Eq. 21), the
//! computed-torque controller (Eq. 22), the loop of Fig. 3 and the case study.
//!
//! # Pieces
//! * [`PlanarModel`] ([`model`]): the immutable geometry, `q = [x_v, y_v, psi, q_1..q_n]`.
//! * [`kinematics::Kinematics`]: forward kinematics, the stacked Jacobian
//!   `J_a = [J_p; J_s]` and its derivatives.
//! * [`mobility`]: `rho = sqrt(det(J_a J_a^T))` (Eq. 17) and its gradient
//!   (Eq. 18, with the pseudoinverse).
//! * `impl TaskModel for PlanarModel` (`task_model.rs`): the model behind the
//!   generic [`crate::resolver::Resolver`]; [`PlanarResolver`] names that instance.
//! * [`trajectory`]: the pilot's command ([`TaskSample`]) and the paper's cubic path.
//! * [`simulation`]: the kinematic simulation (resolver + integrator, Sec. 4).
//! * [`dynamics`]: `M qdd + C qd + D qd + G = tau` with added mass and drag (Eq. 21).
//! * [`control`]: computed torque (Eq. 22); [`control_loop`]: the deployable
//!   torque-level controller; [`plant_loop`]: that controller and the plant,
//!   one step at a time; [`closed_loop`]: the simulated loop of Fig. 3.
//! * [`case_study`]: the paper's Sec. 4 set-up, run kinematically or through the dynamics.

pub mod case_study;
pub mod closed_loop;
pub mod control;
pub mod control_loop;
pub mod dynamics;
pub mod kinematics;
pub mod mobility;
pub mod model;
mod params;
pub mod plant_loop;
pub mod simulation;
mod task_model;
pub mod trajectory;

pub use self::case_study::CaseStudy;
pub use self::closed_loop::{ClosedLoop, ClosedLoopConfig};
pub use self::control_loop::{ControlLoop, ControlLoopConfig};
pub use self::model::{PlanarModel, MAX_LINKS, VEHICLE_DOF};
pub use self::plant_loop::PlantLoop;
pub use self::simulation::{History, KinematicSimulation, Summary};
pub use self::trajectory::{TaskSample, Trajectory};

/// The resolver on the planar model.
pub type PlanarResolver = crate::resolver::Resolver<PlanarModel>;

/// The resolver's parameters for the planar model (its station is the vehicle
/// pose `[x, y, psi]`).
pub type PlanarParams = crate::resolver::ResolverParams<[f64; 3]>;

/// One step's record of the planar simulations.
pub type PlanarStepInfo = crate::control_loop::StepInfo<TaskSample>;
