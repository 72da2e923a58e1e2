//! The deployable controller for any model ([`crate::task_model::TaskModel`]):
//! the reference generator of Fig. 3 (the resolver integrated at a fixed step
//! into the configuration reference), the integrators, the kinematic-level
//! control loop, and the torque-level loop ([`TorqueControlLoop`]: the
//! reference tracked by the model's computed-torque law of Eq. 22, a
//! [`TorqueLaw`]), each with its saved memory. The planar instance of the
//! torque-level loop is [`crate::planar::ControlLoop`].

mod integrator;
mod interpolation;
mod kinematic;
pub mod kinematic_memory;
pub(crate) mod memory;
mod reference;
mod torque;
mod torque_law;
pub mod torque_memory;

pub(crate) use self::integrator::run_steps;
pub use self::integrator::{Integrator, StepInfo, Stepper, MAX_RUN_STEPS};
pub(crate) use self::interpolation::Interp;
pub use self::interpolation::{Interpolation, StepTimes};
pub use self::kinematic::KinematicControlLoop;
pub use self::kinematic_memory::StationMemory;
pub use self::reference::ReferenceGenerator;
pub use self::torque::{ControlLoopConfig, Tick, TorqueControlLoop};
pub use self::torque_law::{ChannelFlags, TorqueLaw};
pub use self::torque_memory::CommandRecord;

/// Where the resolver's state `q_d` comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReferenceSource {
    /// The loop integrates its own `q_d` (Fig. 3, the paper's scheme), from
    /// the measured `q` at the first tick.
    #[default]
    Integrated,
    /// `q_d` is the measured `q` at every tick (the loop tracks the resolver's
    /// velocity field).
    Measured,
}
