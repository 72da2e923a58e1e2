//! `urvm_spatial_torque_controller.fmu`: the torque-level controller of a
//! vehicle-arm system read from URDF (the controller half of Fig. 3 in 3-D)
//! as a component: a thin adapter over
//! [`crate::spatial::controller::SpatialController`] (the resolver's
//! reference, spatial computed torque, thrust allocation), which does all
//! the arithmetic.
//!
//! # Structure (`resources/structure.txt`)
//! - `urdf`, `urdf_fnv`, `tip`, `base`, `dofs`, `task`: as for the kinematic
//!   spatial controller ([`super::spatial_controller`]);
//! - `hydro`, `hydro_fnv` (required): the hydrodynamic parameter file
//!   (docs/hydrodynamics.md) in `resources/` and its hash: the controller's
//!   model of the fluid and of the thrusters (their configuration and limits).
//!
//! # Sample time and delay
//! One tick per `fmi2DoStep(t_k, h)` on the inputs as set before the step
//! (the measured state at `t_k`, the pilot command held over the tick); the
//! outputs are that tick's from the end of the step on (zero before the
//! first). No output depends directly on an input, so a master that steps
//! the controller and the plant side by side (libcosim) applies the command
//! of the tick at `t_k` over `[t_k+1, t_k+2]`: one period of delay, zero
//! command over the first period.
//!
//! # Variables ([`SpatialTorqueControllerLayout`])
//! - inputs, by the names of the spatial plant's outputs
//!   ([`super::spatial_plant`]): `vehicle.x`, `.y`, `.z` (m, NED),
//!   `vehicle.qw` ... `.qz` (body to NED; normalised on entry, not zero),
//!   `arm.q[1..l]`, the body twist `nu.u` ... `nu.r` (m/s, rad/s, `{b}`),
//!   `arm.dq[1..l]`; the pilot command `cmd.x` ... `cmd.vz` (and for the pose
//!   task `cmd.qw` ... `cmd.wz`) as for the kinematic controller;
//! - outputs, by the names of the plant's inputs: `thrust[1..n]` (N) and
//!   `arm.tau[1..l]` (N m, N); diagnostics `thrusters_saturated` and
//!   `joints_clipped` (counts), `wrench_error` (`max |B f - tau_b|`, N, N m),
//!   `tracking_error` (`max |e|` of the configuration error, m, rad),
//!   `tool_error` (`|cmd - p_tool|` at the measured state, m), `rho` and
//!   `task_scale` (the resolver's at `x_d(t_k)`);
//! - parameters: `scheme` and the resolver block
//!   ([`super::resolver_block`]) as the other controllers; `allocation`
//!   (`box-optimal`, `common-scale`, `pseudoinverse`); the gains
//!   `control.Kp[1..6+l]` (1/s2), `control.Kv[1..6+l]` (1/s) per row of
//!   `v = [nu; q']` (rows 1-3 the NED position, 4-6 the attitude); the
//!   estimate's `model_scale.mass`, `.added_mass`, `.drag` (mismatch factors
//!   on the parameter file); `clip_joints` (clip the efforts to the URDF's).
//!
//! # Saved states
//! The time, the controller's memory
//! ([`crate::spatial::controller::SpatialController::save_memory`], the
//! core's torque-level layout of [`crate::control_loop::torque_memory`]) and
//! the last tick's outputs.

use std::ffi::CStr;

use crate::error::Result;
use crate::fmi::model::{ModelDefinition, ModelInfo};
use crate::fmi::structure::Structure;
use crate::fmi::variables::{Values, VariableTable};
use crate::spatial::allocation::AllocationMethod;
use crate::spatial::hydrodynamics::HydroParams;
use crate::spatial::{SpatialModel, SpatialTask, VehicleDofs};

use super::dynamic_parameters::COMPONENT_UNITS;
use super::resolver_block::ResolverBlock;
use super::spatial_controller::{model_of, read_resource, urdf_hash};
use super::spatial_plant::file_text;

mod model;
#[cfg(test)]
mod tests;
mod variables;

pub use model::SpatialTorqueControllerModel;

/// `modelIdentifier` of the torque-level spatial controller FMU.
pub const MODEL_IDENTIFIER: &str = "urvm_spatial_torque_controller";

/// Structure keys.
const KEYS: [&str; 8] = [
    "urdf",
    "urdf_fnv",
    "tip",
    "base",
    "dofs",
    "task",
    "hydro",
    "hydro_fnv",
];

/// The choices of `allocation`, in index order ([`ALLOCATION_METHODS`]).
pub const ALLOCATIONS: &[&CStr] = &[c"box-optimal", c"common-scale", c"pseudoinverse"];
/// The methods of [`ALLOCATIONS`], in the same order.
pub const ALLOCATION_METHODS: [AllocationMethod; 3] = [
    AllocationMethod::BoxOptimal,
    AllocationMethod::CommonScale,
    AllocationMethod::Pseudoinverse,
];

/// Value references of the controller's variables (the first of each block).
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialTorqueControllerLayout {
    /// Joints `l`.
    pub n_joints: usize,
    /// Thrusters `n`.
    pub n_thrusters: usize,
    /// `scheme` (String).
    pub scheme: u32,
    /// `resolver.*`.
    pub resolver: ResolverBlock,
    /// `allocation` (String).
    pub allocation: u32,
    /// `control.Kp[1..6+l]`, then `control.Kv[1..6+l]`.
    pub gains: u32,
    /// `model_scale.mass`, `.added_mass`, `.drag`.
    pub model_scale: u32,
    /// `clip_joints` (Boolean).
    pub clip_joints: u32,
    /// `vehicle.x` ... `vehicle.qz`, `arm.q[1..l]`.
    pub x: u32,
    /// `nu.u` ... `nu.r`, `arm.dq[1..l]`.
    pub v: u32,
    /// `cmd.*`.
    pub cmd: u32,
    /// `thrust[1..n]`, `arm.tau[1..l]`, then the diagnostics.
    pub outputs: u32,
}

/// The number of diagnostics outputs after the thrusts and joint torques.
pub const N_DIAGNOSTICS: usize = 7;

/// The torque-level spatial controller FMU's model for one URDF and
/// parameter file.
#[derive(Debug)]
pub struct SpatialTorqueControllerDefinition {
    info: ModelInfo,
    structure: Structure,
    urdf: (String, String),
    hydro: (String, String, HydroParams),
    model: SpatialModel,
    table: VariableTable,
    layout: SpatialTorqueControllerLayout,
}

/// The structure of a torque-level spatial controller for the URDF `urdf`
/// and the parameter file `hydro` (each a file name and its text), the arm
/// to `tip` (from `base`), the commanded `dofs` and the `task`.
pub fn structure_for(
    urdf: (&str, &str),
    hydro: (&str, &str),
    tip: &str,
    base: Option<&str>,
    dofs: VehicleDofs,
    task: SpatialTask,
) -> Structure {
    let kinematic = super::spatial_controller::structure_for(
        urdf.0,
        urdf.1,
        tip,
        base,
        dofs,
        task,
        std::path::Path::new("."),
    );
    let mut e: Vec<(&str, String)> = KEYS[..6]
        .iter()
        .filter_map(|k| kinematic.get(k).map(|v| (*k, v.to_string())))
        .collect();
    e.push(("hydro", hydro.0.to_string()));
    e.push(("hydro_fnv", urdf_hash(hydro.1)));
    Structure::new(MODEL_IDENTIFIER, &e)
}

impl SpatialTorqueControllerDefinition {
    /// The controller of the files `structure` names in its resources folder.
    pub fn new(structure: &Structure) -> std::result::Result<Self, String> {
        let urdf =
            read_resource(structure, "urdf")?.ok_or("the structure has no `urdf = FILE` entry")?;
        let hydro = read_resource(structure, "hydro")?.ok_or(
            "the structure has no `hydro = FILE` entry (the controller needs the thrusters)",
        )?;
        Self::from_files(structure, urdf, hydro)
    }

    /// The controller of `structure` with the files' (name, text) given (their
    /// names and hashes are checked against the structure's).
    pub fn from_files(
        structure: &Structure,
        urdf: (String, String),
        hydro: (String, String),
    ) -> std::result::Result<Self, String> {
        if structure.model() != MODEL_IDENTIFIER {
            return Err(format!("the structure is of model `{}`", structure.model()));
        }
        if let Some(k) = structure.keys().find(|k| !KEYS.contains(k)) {
            return Err(format!(
                "unknown structure key `{k}` (known: {})",
                KEYS.join(", ")
            ));
        }
        for (key, file) in [("urdf", &urdf), ("hydro", &hydro)] {
            if structure.get(&format!("{key}_fnv")) != Some(urdf_hash(&file.1).as_str())
                || structure.get(key) != Some(file.0.as_str())
            {
                return Err(format!(
                    "the `{key}` file is not the one the structure names (name or hash)"
                ));
            }
        }
        if hydro.0 == urdf.0 {
            return Err("the URDF and the parameter file need different names".into());
        }
        let model = model_of(structure, &urdf.1)?;
        let params =
            HydroParams::from_xml_str(&hydro.1).map_err(|e| format!("{}: {e}", hydro.0))?;
        let n_thrusters = params.thrusters.as_ref().map_or(0, |t| t.len());
        if n_thrusters == 0 {
            return Err(format!(
                "{}: the torque-level controller needs a parameter file with thrusters",
                hydro.0
            ));
        }
        let (table, layout) = variables::table(&model, n_thrusters)?;
        let info = ModelInfo {
            model_name: MODEL_IDENTIFIER.into(),
            model_identifier: MODEL_IDENTIFIER.into(),
            description: format!(
                "URVM spatial torque-level controller ({}, {} joints, {} vehicle DOFs, {} thrusters of {}): task-priority redundancy resolution, spatial computed torque (Eq. 22 on SE(3)) and thrust allocation; one tick per fmi2DoStep on the measured pose, twist and joints (the urvm_spatial_plant's outputs) and the pilot command; outputs thrust[k] and arm.tau[i] (the plant's inputs; zero before the first step)",
                model.name(),
                model.n_joints(),
                model.n_vehicle(),
                n_thrusters,
                hydro.0
            ),
            default_experiment: (0.0, 1.0, 1e-2),
            units: COMPONENT_UNITS,
            events_description: "Model events: thrusters reaching and leaving their limits",
        };
        Ok(SpatialTorqueControllerDefinition {
            info,
            structure: structure.clone(),
            urdf,
            hydro: (hydro.0, hydro.1, params),
            model,
            table,
            layout,
        })
    }

    /// The controller of the URDF file `robot` (arm to `tip` from `base`, the
    /// commanded `dofs`, the `task`) with the parameter file `hydro`, read
    /// from disk (what `urvm fmu --robot` packs).
    pub fn from_paths(
        robot: &std::path::Path,
        hydro: &std::path::Path,
        tip: &str,
        base: Option<&str>,
        dofs: VehicleDofs,
        task: SpatialTask,
    ) -> std::result::Result<Self, String> {
        let urdf = file_text(robot)?;
        let hydro = file_text(hydro)?;
        let s = structure_for(
            (&urdf.0, &urdf.1),
            (&hydro.0, &hydro.1),
            tip,
            base,
            dofs,
            task,
        );
        Self::from_files(&s, urdf, hydro)
    }

    /// The model.
    pub fn model(&self) -> &SpatialModel {
        &self.model
    }

    /// The parameter file as read.
    pub fn hydro(&self) -> &HydroParams {
        &self.hydro.2
    }

    /// The value references.
    pub fn layout(&self) -> &SpatialTorqueControllerLayout {
        &self.layout
    }
}

impl ModelDefinition for SpatialTorqueControllerDefinition {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn variables(&self) -> &VariableTable {
        &self.table
    }

    fn structure(&self) -> &Structure {
        &self.structure
    }

    fn validate(&self, values: &Values) -> std::result::Result<(), String> {
        model::controller(&self.model, &self.hydro.2, &self.layout, values)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    fn initialize(&self, values: &Values) -> Result<Box<dyn crate::fmi::model::Model>> {
        let c = model::controller(&self.model, &self.hydro.2, &self.layout, values)?;
        Ok(Box::new(SpatialTorqueControllerModel::new(
            self.layout.clone(),
            c,
        )))
    }

    fn documentation(&self) -> String {
        format!(
            "<p>The URVM torque-level spatial controller for <code>{}</code> (tip <code>{}</code>) with the thrusters and fluid of <code>{}</code> (both carried in <code>resources/</code>): at each <code>fmi2DoStep</code> one tick on the measured vehicle pose, twist and joints (the inputs as set before the step): the resolver's reference integrated by RK4 over the step from its own state (closed-loop inverse kinematics toward the held pilot command), its twist and the backward difference of the twist as the desired acceleration, spatial computed torque (Eq. 22 with the attitude error on SO(3)) on the controller's own model (scaled by <code>model_scale.*</code>), the body wrench allocated to the thrusters within their limits, the joint efforts clipped to the URDF's. Its inputs and outputs carry the names of the <code>urvm_spatial_plant</code> FMU's outputs and inputs (<code>joint_mode = torque</code>, <code>thrust_mode = thrusters</code>), so a master that connects by name wires the two; it then sees each other's values one communication step late.</p>",
            self.urdf.0,
            self.model.tip_link(),
            self.hydro.0
        )
    }

    fn resources(&self) -> Vec<(String, Vec<u8>)> {
        vec![
            (self.urdf.0.clone(), self.urdf.1.clone().into_bytes()),
            (self.hydro.0.clone(), self.hydro.1.clone().into_bytes()),
        ]
    }
}
