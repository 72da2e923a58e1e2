//! The two spatial compositions that `urvm fmu --robot` writes beside the
//! FMUs, as SSP and OSP structure files ([`super::system_structure`]), wired
//! by name:
//!
//! | system | components | the plant's modes |
//! |---|---|---|
//! | [`TORQUE_LOOP`] | `controller` = `urvm_spatial_torque_controller`, `plant` = `urvm_spatial_plant` | `joint_mode = torque`, `thrust_mode = thrusters` (the start values): `thrust[k]`, `arm.tau[i]` from the controller |
//! | [`VELOCITY_LOOP`] | `controller` = `urvm_spatial_controller`, `plant` = `urvm_spatial_plant` | `joint_mode = velocity`: `arm.dq_ref[i]` from the controller; the vehicle's body-velocity references have no receiver (the plant takes thrust or a wrench) |
//!
//! Both at the spatial case study's communication step [`SPATIAL_STEP`] (one
//! controller tick per step) from 0 to [`SPATIAL_STOP`]; the pilot's command
//! `cmd.*` and the current are left at their start values (set them as
//! initial values in the master).

use crate::error::Result;
use crate::fmi::model::ModelDefinition;

use super::system_structure::{Component, Experiment};

/// The torque-level composition's name (`NAME.ssp`, `NAME_osp/`).
pub const TORQUE_LOOP: &str = "urvm_spatial_torque_loop";
/// The kinematic-level composition's name.
pub const VELOCITY_LOOP: &str = "urvm_spatial_velocity_loop";
/// Communication step of the spatial compositions (s): the spatial case
/// study's.
pub const SPATIAL_STEP: f64 = 0.01;
/// Stop time of the spatial compositions (s).
pub const SPATIAL_STOP: f64 = 10.0;
/// The outputs the SSPs declare besides the wired ones.
pub const SPATIAL_OBSERVED: &[&str] = &[
    "plant.tool.x",
    "plant.tool.y",
    "plant.tool.z",
    "plant.energy.kinetic",
    "plant.energy.actuator_work",
    "controller.tool_error",
    "controller.thrusters_saturated",
    "controller.rho",
];

/// The experiment of the spatial compositions.
pub fn spatial_experiment() -> Experiment {
    Experiment {
        start: 0.0,
        stop: SPATIAL_STOP,
        step: SPATIAL_STEP,
    }
}

/// The components of [`TORQUE_LOOP`]: the torque-level controller `c` in
/// the file `c_fmu`, the plant `p` in `p_fmu`.
pub fn torque_loop(
    c: &dyn ModelDefinition,
    c_fmu: &str,
    p: &dyn ModelDefinition,
    p_fmu: &str,
) -> Vec<Component> {
    vec![
        Component::of("controller", c_fmu, c),
        Component::of("plant", p_fmu, p),
    ]
}

/// The components of [`VELOCITY_LOOP`]: the kinematic controller `c` and
/// the plant `p` with `joint_mode = velocity`.
pub fn velocity_loop(
    c: &dyn ModelDefinition,
    c_fmu: &str,
    p: &dyn ModelDefinition,
    p_fmu: &str,
) -> Result<Vec<Component>> {
    Ok(vec![
        Component::of("controller", c_fmu, c),
        Component::of("plant", p_fmu, p).with_start("joint_mode", "velocity")?,
    ])
}
