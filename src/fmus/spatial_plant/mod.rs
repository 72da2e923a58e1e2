//! `urvm_spatial_plant.fmu`: the spatial vehicle-arm plant
//! ([`crate::spatial::plant::SpatialPlant`]: the floating-base rigid-body
//! engine from URDF, Fossen's hydrodynamics on the vehicle and every link,
//! the thrusters) as a component: a thin adapter that sets the plant's
//! inputs, steps it and reads its state; the model does all the arithmetic.
//!
//! # Structure (`resources/structure.txt`)
//! - `urdf`, `urdf_fnv`, `tip`, `base`: the URDF in `resources/` with its
//!   FNV-1a hash and the arm, as for the spatial controller
//!   ([`super::spatial_controller`]);
//! - `hydro`, `hydro_fnv` (optional): the hydrodynamic parameter file
//!   (docs/hydrodynamics.md) in `resources/` and its hash; without them the
//!   plant is in vacuum (gravity 9.81 m/s^2, no fluid, no thrusters).
//!
//! # Time
//! Within a communication step the inputs are held (as set before
//! `fmi2DoStep`) and the plant takes RK4 sub-steps of `dt` on the grid of
//! [`super::sub_steps`] (a point off the grid is reached by a shortened
//! last sub-step). No output depends directly on an input, so a master may
//! step the plant and the spatial controller side by side.
//!
//! # Variables ([`SpatialPlantLayout`])
//! - parameters: `dt`; `joint_mode` (`torque`: the joints are driven by
//!   `arm.tau[i]`, clamped to the URDF effort limits; `velocity`: an ideal
//!   servo follows `arm.dq_ref[i]`, clamped to the URDF velocity limits,
//!   stopping at a position limit); `thrust_mode` (`thrusters`: the base is
//!   driven by the thrust commands `thrust[k]`; `wrench`: by the body wrench
//!   `tau.X` ... `tau.N`, the thrusters idle); `arm_hydrodynamics` (false
//!   keeps only the links' buoyancy); the initial state `init.*` (position
//!   NED, zyx Euler angles, body twist, joint positions and rates); the
//!   whole hydrodynamic parameter set ([`hydro_block`]);
//! - inputs: `thrust[1..n]` (N, commands; clamped to the limits, lagged by
//!   `thrusters.time_constant`), `tau.X/Y/Z` (N), `tau.K/M/N` (N.m) (body
//!   wrench about the body origin, `{b}`), `arm.tau[1..l]`, `arm.dq_ref[1..l]`
//!   (the spatial controller's joint-rate references, by the same name), the
//!   current `current.x/y/z` (m/s, NED; no effect in vacuum). The inputs of
//!   the mode not chosen are ignored;
//! - outputs: the pose `vehicle.x/y/z` (m, NED) and `vehicle.qw/qx/qy/qz`
//!   (body to NED) and `arm.q[1..l]`: by name the spatial controller's
//!   measured-state inputs; `vehicle.roll/pitch/yaw` (zyx Euler, rad), the
//!   body twist `nu.u` ... `nu.r`, the joint rates `arm.dq[1..l]`, the tool
//!   pose `tool.x` ... `tool.qz` (NED), the thrusts acting `thruster.force[k]`
//!   (N), and `energy.kinetic` (bodies and added fluid), `energy.potential`
//!   (gravity), `energy.fluid_work`, `energy.actuator_work` (J; their balance
//!   `T + V = T_0 + V_0 + W_fluid + W_act`, docs/spatial-plant.md).
//!
//! # Saved states
//! The plant's snapshot ([`crate::spatial::plant`]'s byte format, checked
//! against what the plant can reach) and the sub-step grid; a restored
//! plant time that is not the grid's (to half a sub-step) is refused.

use std::ffi::CStr;

use nalgebra::Vector3;

use crate::error::Result;
use crate::fmi::model::{ModelDefinition, ModelInfo};
use crate::fmi::structure::Structure;
use crate::fmi::variables::{Values, VariableTable};
use crate::spatial::hydrodynamics::{HydroParams, OceanCurrent};
use crate::spatial::joint_drive::JointDrive;
use crate::spatial::plant::{PlantConfig, SpatialPlant};
use crate::spatial::{ArmSpec, SpatialModel, VehiclePose};

use super::dynamic_parameters::COMPONENT_UNITS;
use super::spatial_controller::{read_resource, urdf_hash};

pub mod hydro_block;
mod model;
#[cfg(test)]
pub(super) mod tests;
mod variables;

use hydro_block::HydroBlock;
pub use model::SpatialPlantModel;
use variables::table;

/// `modelIdentifier` of the spatial plant FMU.
pub const MODEL_IDENTIFIER: &str = "urvm_spatial_plant";

/// Structure keys of the spatial plant.
const KEYS: [&str; 6] = ["urdf", "urdf_fnv", "tip", "base", "hydro", "hydro_fnv"];

/// The choices of `joint_mode`, in index order.
pub const JOINT_MODES: &[&CStr] = &[c"torque", c"velocity"];
/// The choices of `thrust_mode`, in index order.
pub const THRUST_MODES: &[&CStr] = &[c"thrusters", c"wrench"];

/// Value references of the spatial plant's variables.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialPlantLayout {
    /// Joints `l`.
    pub n_joints: usize,
    /// Thrusters `n` (0 without a parameter file or without thrusters).
    pub n_thrusters: usize,
    /// `dt`.
    pub dt: u32,
    /// `joint_mode` (String).
    pub joint_mode: u32,
    /// `thrust_mode` (String).
    pub thrust_mode: u32,
    /// `arm_hydrodynamics` (Boolean).
    pub arm_hydrodynamics: u32,
    /// `init.x/y/z`, `init.roll/pitch/yaw`, `init.u` ... `init.r`,
    /// `init.q[1..l]`, `init.dq[1..l]`.
    pub init: u32,
    /// The hydrodynamic parameters, with a parameter file.
    pub hydro: Option<HydroBlock>,
    /// `thrust[1..n]`.
    pub thrust: u32,
    /// `tau.X` ... `tau.N`.
    pub wrench: u32,
    /// `arm.tau[1..l]`.
    pub tau: u32,
    /// `arm.dq_ref[1..l]`.
    pub dq_ref: u32,
    /// `current.x/y/z`.
    pub current: u32,
    /// `vehicle.x` ... `vehicle.qz`, then `vehicle.roll/pitch/yaw`.
    pub pose: u32,
    /// `nu.u` ... `nu.r`.
    pub nu: u32,
    /// `arm.q[1..l]`, then `arm.dq[1..l]`.
    pub q: u32,
    /// `tool.x` ... `tool.qz`.
    pub tool: u32,
    /// `thruster.force[1..n]`.
    pub force: u32,
    /// `energy.kinetic`, `.potential`, `.fluid_work`, `.actuator_work`.
    pub energy: u32,
}

/// The spatial plant FMU's model for one URDF and parameter file.
#[derive(Debug)]
pub struct SpatialPlantDefinition {
    info: ModelInfo,
    structure: Structure,
    urdf: (String, String),
    hydro: Option<(String, String, HydroParams)>,
    model: SpatialModel,
    table: VariableTable,
    layout: SpatialPlantLayout,
}

/// The structure of a spatial plant for the URDF `urdf` and the parameter
/// file `hydro` (each a file name and its text), the arm to `tip` (from
/// `base`).
pub fn structure_for(
    urdf: (&str, &str),
    tip: &str,
    base: Option<&str>,
    hydro: Option<(&str, &str)>,
) -> Structure {
    let mut e = vec![
        ("urdf", urdf.0.to_string()),
        ("urdf_fnv", urdf_hash(urdf.1)),
        ("tip", tip.to_string()),
    ];
    if let Some(b) = base {
        e.push(("base", b.to_string()));
    }
    if let Some((name, text)) = hydro {
        e.push(("hydro", name.to_string()));
        e.push(("hydro_fnv", urdf_hash(text)));
    }
    Structure::new(MODEL_IDENTIFIER, &e)
}

/// A file's name and text.
pub(super) fn file_text(path: &std::path::Path) -> std::result::Result<(String, String), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: not a file name", path.display()))?;
    Ok((name.to_string(), text))
}

impl SpatialPlantDefinition {
    /// The plant of the files `structure` names in its resources folder.
    pub fn new(structure: &Structure) -> std::result::Result<Self, String> {
        let urdf =
            read_resource(structure, "urdf")?.ok_or("the structure has no `urdf = FILE` entry")?;
        let hydro = read_resource(structure, "hydro")?;
        Self::from_files(structure, urdf, hydro)
    }

    /// The plant of `structure` with the files' (name, text) given: the URDF
    /// and, if any, the parameter file (their hashes are checked against the
    /// structure's).
    pub fn from_files(
        structure: &Structure,
        urdf: (String, String),
        hydro: Option<(String, String)>,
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
        for (key, file) in [("urdf", Some(&urdf)), ("hydro", hydro.as_ref())] {
            let want = structure.get(&format!("{key}_fnv"));
            if want != file.map(|f| urdf_hash(&f.1)).as_deref()
                || structure.get(key) != file.map(|f| f.0.as_str())
            {
                return Err(format!(
                    "the `{key}` file is not the one the structure names (name or hash)"
                ));
            }
        }
        if hydro.as_ref().is_some_and(|h| h.0 == urdf.0) {
            return Err("the URDF and the parameter file need different names".into());
        }
        let tip = structure
            .get("tip")
            .ok_or("the structure has no `tip = LINK`")?;
        let mut spec = ArmSpec::new(tip);
        if let Some(b) = structure.get("base") {
            spec = spec.with_base(b);
        }
        let model = SpatialModel::from_urdf_str(&urdf.1, &spec).map_err(|e| e.to_string())?;
        let hydro = match hydro {
            Some((name, text)) => {
                let p = HydroParams::from_xml_str(&text).map_err(|e| format!("{name}: {e}"))?;
                Some((name, text, p))
            }
            None => None,
        };
        let (table, layout) = table(&model, hydro.as_ref().map(|h| &h.2))?;
        let info = ModelInfo {
            model_name: MODEL_IDENTIFIER.into(),
            model_identifier: MODEL_IDENTIFIER.into(),
            description: format!(
                "URVM spatial plant ({}, {} joints, {}): floating-base rigid-body dynamics from URDF with Fossen's hydrodynamics on the vehicle and the links and {} thrusters, RK4 at dt; inputs thrust commands or a body wrench, joint torques or joint-rate commands (arm.dq_ref, the urvm_spatial_controller's outputs), the current; outputs the pose (the controller's inputs), twist, joints, tool pose, thrusts, energy",
                model.name(),
                model.n_joints(),
                hydro.as_ref().map_or("in vacuum".to_string(), |h| format!("parameters {}", h.0)),
                layout.n_thrusters
            ),
            default_experiment: (0.0, 1.0, 1e-2),
            units: COMPONENT_UNITS,
            events_description: "Model events: none besides the end of initialization",
        };
        Ok(SpatialPlantDefinition {
            info,
            structure: structure.clone(),
            urdf,
            hydro,
            model,
            table,
            layout,
        })
    }

    /// The plant of the URDF file `robot` with the arm to `tip` (from
    /// `base`) in the fluid of the parameter file `hydro` (none: in vacuum),
    /// read from disk (what `urvm fmu --robot` packs).
    pub fn from_paths(
        robot: &std::path::Path,
        tip: &str,
        base: Option<&str>,
        hydro: Option<&std::path::Path>,
    ) -> std::result::Result<Self, String> {
        let urdf = file_text(robot)?;
        let hydro = hydro.map(file_text).transpose()?;
        let s = structure_for(
            (&urdf.0, &urdf.1),
            tip,
            base,
            hydro.as_ref().map(|(n, t)| (n.as_str(), t.as_str())),
        );
        Self::from_files(&s, urdf, hydro)
    }

    /// The model.
    pub fn model(&self) -> &SpatialModel {
        &self.model
    }

    /// The parameter file as read, if any.
    pub fn hydro(&self) -> Option<&HydroParams> {
        self.hydro.as_ref().map(|h| &h.2)
    }

    /// The value references.
    pub fn layout(&self) -> &SpatialPlantLayout {
        &self.layout
    }

    /// The plant of the values `v` (parameters and the inputs' values at
    /// that moment, as the first step's held inputs).
    pub fn plant(&self, v: &Values) -> Result<SpatialPlant> {
        let l = &self.layout;
        let nj = l.n_joints;
        let hydro = match (&self.hydro, &l.hydro) {
            (Some((_, _, file)), Some(b)) => Some(b.read(v, file)?),
            _ => None,
        };
        let mut cfg = PlantConfig::at_rest(&self.model);
        cfg.dt = v.get(l.dt);
        cfg.arm_hydrodynamics = v.flag(l.arm_hydrodynamics);
        cfg.drive = if v.get(l.joint_mode) == 0.0 {
            JointDrive::Torque(v.slice(l.tau, nj).to_vec())
        } else {
            JointDrive::VelocityIdeal(v.slice(l.dq_ref, nj).to_vec())
        };
        if v.get(l.thrust_mode) == 0.0 {
            cfg.thrust = v.slice(l.thrust, l.n_thrusters).to_vec();
        } else {
            cfg.body_wrench = Some(v.block(l.wrench));
        }
        cfg.current = OceanCurrent::constant(Vector3::from(v.block::<3>(l.current)))?;
        let [x, y, z, roll, pitch, yaw] = v.block::<6>(l.init);
        cfg.pose = VehiclePose::from_euler(Vector3::new(x, y, z), roll, pitch, yaw);
        cfg.nu = v.block(l.init + 6);
        cfg.q = v.slice(l.init + 12, nj).to_vec();
        cfg.qd = v.slice(l.init + 12 + nj as u32, nj).to_vec();
        SpatialPlant::new(&self.model, hydro.as_ref(), cfg)
    }
}

impl ModelDefinition for SpatialPlantDefinition {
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
        self.plant(values).map(|_| ()).map_err(|e| e.to_string())
    }

    fn initialize(&self, values: &Values) -> Result<Box<dyn crate::fmi::model::Model>> {
        let joint_input = if values.get(self.layout.joint_mode) == 0.0 {
            self.layout.tau
        } else {
            self.layout.dq_ref
        };
        Ok(Box::new(SpatialPlantModel::new(
            self.layout.clone(),
            self.model.clone(),
            self.plant(values)?,
            joint_input,
        )))
    }

    fn documentation(&self) -> String {
        format!(
            "<p>The URVM spatial plant for <code>{}</code> (tip <code>{}</code>){}: the floating-base rigid-body dynamics of the vehicle and the URDF arm (Featherstone's algorithms) with Fossen's hydrodynamics on the vehicle (added mass in the mass matrix, its Coriolis term, linear and quadratic damping, restoring forces, relative to the current) and on every link (strip theory on the links' cylinders), and the thrusters' configuration matrix, limits and lag, integrated by classical RK4 at <code>dt</code> with the fluid loads at every stage. Its outputs <code>vehicle.*</code>, <code>arm.q[i]</code> and its inputs <code>arm.dq_ref[i]</code> carry the names of the <code>urvm_spatial_controller</code> FMU's inputs and outputs, so that a master that connects by name wires the two (<code>joint_mode = velocity</code>).</p>",
            self.urdf.0,
            self.model.tip_link(),
            self.hydro.as_ref().map_or(", in vacuum".to_string(), |h| format!(" in the fluid of <code>{}</code>", h.0))
        )
    }

    fn resources(&self) -> Vec<(String, Vec<u8>)> {
        let mut r = vec![(self.urdf.0.clone(), self.urdf.1.clone().into_bytes())];
        if let Some((name, text, _)) = &self.hydro {
            r.push((name.clone(), text.clone().into_bytes()));
        }
        r
    }
}
