//! urvm: dexterous task-priority redundancy resolution for underwater
//! vehicle-manipulator systems (URVM), after "Dexterous task-priority based
//! redundancy resolution for underwater manipulator systems" (CSME 2007);
//! equation numbers in doc comments are the paper's, Eqs. (1)-(24).
//!
//! The top-level interface is a [`Resolver`] over a model ([`PlanarModel`] or
//! [`spatial::SpatialModel`]) that turns the pilot's end-effector command into
//! vehicle and joint velocity references, driven at a fixed rate by the
//! deployable controllers of [`control_loop`] and [`planar::ControlLoop`].
//!
//! # Layers
//! * core, model-free: [`error`], [`linalg`], [`task_model`] (the contract a
//!   vehicle-arm model implements), [`trajectory`], [`resolver`],
//!   [`control_loop`], [`model_scale`] (a controller's model mismatch);
//! * models: [`planar`] (the paper's Sec. 4) and [`spatial`] (a 6-DOF vehicle
//!   with an arm read from URDF);
//! * adapters, not part of the Rust API: the C ABI (`ffi`, header
//!   `include/urvm.h`), the FMI 2.0 glue (`fmi`), the FMUs (`fmus`) and the
//!   command line (`cli`). docs/architecture.md says which layer may import which.

#![warn(missing_docs)]

pub mod control_loop;
pub(crate) mod csv;
pub mod error;
pub mod linalg;
pub mod model_scale;
pub mod planar;
pub mod resolver;
pub mod spatial;
pub mod task_model;
pub mod trajectory;

#[doc(hidden)]
pub mod cli;
#[doc(hidden)]
pub mod ffi;
#[doc(hidden)]
pub mod fmi;
#[doc(hidden)]
pub mod fmus;

pub use control_loop::{Integrator, KinematicControlLoop, ReferenceGenerator};
pub use csv::RunTable;
pub use error::{Error, Result};
pub use planar::{CaseStudy, ControlLoop, ControlLoopConfig, History, KinematicSimulation};
pub use planar::{PlanarModel, Summary, TaskSample, Trajectory};
pub use resolver::{
    Diagnostics, Resolver, ResolverMemory, ResolverParams, Scheme, StationLatch, StationReference,
    StepLatch,
};
pub use spatial::{ArmSpec, SpatialModel};
