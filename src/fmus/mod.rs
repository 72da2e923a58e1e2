//! The models served as FMUs by the generic FMI glue ([`crate::fmi`]), each
//! implementing [`crate::fmi::model::ModelDefinition`] and
//! [`crate::fmi::model::Model`] (how a model is added: see
//! [`crate::fmi::model`]), and the registry [`definition`] that
//! `fmi2Instantiate` asks for the model named in the FMU's structure file.
//!
//! | model (`modelIdentifier`) | module | what |
//! |---|---|---|
//! | `urvm` | [`whole_loop`] | the loop of Fig. 3: resolver, computed torque and URVM plant, in one FMU |
//! | `urvm_controller` | [`controller`] | the vehicle's controller alone (resolver and Eq. 22, one tick per step), driving any plant |
//! | `urvm_plant` | [`plant`] | the URVM dynamics of Eq. 21 alone, driven by `tau_*` inputs |
//! | `urvm_spatial_controller` | [`spatial_controller`] | the kinematic-level controller of a vehicle-arm system from URDF (velocity references out) |
//! | `urvm_spatial_plant` | [`spatial_plant`] | the spatial vehicle-arm dynamics from URDF with hydrodynamics and thrusters, driven by thrust or a body wrench and joint torques or rates |
//! | `urvm_spatial_torque_controller` | [`spatial_torque_controller`] | the torque-level controller of a vehicle-arm system from URDF (resolver, spatial computed torque, allocation; thrusts and joint efforts out) |
//!
//! [`bundle`] builds the three FMUs of one arm and the system structure files
//! ([`system_structure`]) that wire the controller to the plant (`urvm fmu`).
//!
//! # Structure keys of the URVM models ([`ArmStructure`])
//! - `links`: the arm's link lengths (m), comma separated, 1 to
//!   [`MAX_FMU_LINKS`] of them; the arm has as many joints and the variables
//!   are `arm.q[1..n]` etc.; the lengths are the start values of the
//!   `geometry.l[i]` parameters;
//! - `r`: distance from the vehicle's centre of mass to the first joint (m),
//!   the start value of `geometry.r`.
//!
//! Both default to the paper's Sec. 4 arm (`r = 1`, three links of 1 m).

use crate::fmi::model::ModelDefinition;
use crate::fmi::structure::Structure;
use crate::fmi::types::{fmi2Boolean, fmi2CallbackFunctions, fmi2Component, fmi2String, fmi2Type};
use crate::fmi::variables::{unit, UnitDef, Variable};
use crate::planar::model::{PlanarModel, VEHICLE_DOF};
use crate::resolver::Scheme;

pub mod bundle;
pub mod controller;
pub mod dynamic_parameters;
pub mod plant;
pub mod resolver_block;
pub mod spatial_controller;
pub mod spatial_plant;
pub mod spatial_systems;
pub mod spatial_torque_controller;
mod spatial_variables;
pub mod sub_steps;
pub mod system_structure;
pub mod whole_loop;

#[cfg(test)]
mod step_bounds_tests;

/// Largest number of arm links of an FMU (its variable table and saved
/// states grow with it; the core supports [`crate::planar::model::MAX_LINKS`]).
pub const MAX_FMU_LINKS: usize = 16;

/// The model of `structure` (by its `model` key), or why there is none.
pub fn definition(structure: &Structure) -> Result<Box<dyn ModelDefinition>, String> {
    match structure.model() {
        whole_loop::MODEL_IDENTIFIER => Ok(Box::new(whole_loop::WholeLoop::new(structure)?)),
        controller::MODEL_IDENTIFIER => {
            Ok(Box::new(controller::ControllerDefinition::new(structure)?))
        }
        plant::MODEL_IDENTIFIER => Ok(Box::new(plant::PlantDefinition::new(structure)?)),
        spatial_controller::MODEL_IDENTIFIER => Ok(Box::new(
            spatial_controller::SpatialControllerDefinition::new(structure)?,
        )),
        spatial_plant::MODEL_IDENTIFIER => Ok(Box::new(
            spatial_plant::SpatialPlantDefinition::new(structure)?,
        )),
        spatial_torque_controller::MODEL_IDENTIFIER => Ok(Box::new(
            spatial_torque_controller::SpatialTorqueControllerDefinition::new(structure)?,
        )),
        other => Err(format!(
            "the structure names model `{other}`, this library serves: {}",
            [
                whole_loop::MODEL_IDENTIFIER,
                controller::MODEL_IDENTIFIER,
                plant::MODEL_IDENTIFIER,
                spatial_controller::MODEL_IDENTIFIER,
                spatial_plant::MODEL_IDENTIFIER,
                spatial_torque_controller::MODEL_IDENTIFIER
            ]
            .join(", ")
        )),
    }
}

/// `fmi2Instantiate` (FMI 2.0, 2.1.5) of the FMUs of this library: the FMI
/// glue's [`crate::fmi::functions::instantiate`] with [`definition`] as its
/// registry.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    fmu_resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: forwarded contract.
    unsafe {
        crate::fmi::functions::instantiate(
            definition,
            instance_name,
            fmu_type,
            fmu_guid,
            fmu_resource_location,
            functions,
            visible,
            logging_on,
        )
    }
}

/// Shortest communication step of the controller, spatial controller and
/// plant FMUs, s (the C API's `URVM_DT_MIN`).
pub const COMM_STEP_MIN: f64 = 1e-9;
/// Longest communication step of the controller and spatial controller FMUs
/// (one tick per step), s (the C API's `URVM_DT_MAX`). The plant's bound is
/// `plant::MAX_SUBSTEPS` sub-steps of its `dt`.
pub const COMM_STEP_MAX: f64 = 1e3;

/// [`crate::fmi::model::Model::check_step`] of a model: the target must be
/// after the model's `time`, by a step `h` of at least [`COMM_STEP_MIN`] (to
/// within half of it, for the rounding of `t + h` at large `t`) and at most
/// `max`. A step that does not advance the time (`t + h == t`, or
/// `h = 5e-324` at `t = 0`) is refused.
pub fn check_advance(time: f64, target: f64, max: f64) -> Result<(), String> {
    let h = target - time;
    if target <= time || h < 0.5 * COMM_STEP_MIN {
        Err(format!(
            "it does not advance the time {time} by at least {COMM_STEP_MIN:e} s"
        ))
    } else if h > max {
        Err(format!(
            "a step of {h:e} s is longer than {max:e} s (split it)"
        ))
    } else {
        Ok(())
    }
}

/// The arm of a URVM FMU, from its structure (see the module docs); the
/// default is the paper's.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArmStructure {
    /// The geometry (`r` and the link lengths).
    pub model: PlanarModel,
}

impl ArmStructure {
    /// Read `links` and `r` (defaults: the paper's arm); any other key but
    /// those in `extra` is refused.
    pub fn from_structure(s: &Structure, extra: &[&str]) -> Result<ArmStructure, String> {
        for k in s.keys() {
            if k != "links" && k != "r" && !extra.contains(&k) {
                return Err(format!(
                    "unknown structure key `{k}` (known: links, r{})",
                    extra.iter().map(|e| format!(", {e}")).collect::<String>()
                ));
            }
        }
        let d = PlanarModel::default();
        let r = match s.get("r") {
            Some(t) => parse_length("r", t)?,
            None => d.r(),
        };
        let links = match s.get("links") {
            Some(t) => {
                let l: Vec<f64> = t
                    .split(',')
                    .map(|x| parse_length("links", x.trim()))
                    .collect::<Result<_, _>>()?;
                if l.is_empty() || l.len() > MAX_FMU_LINKS {
                    return Err(format!(
                        "`links` must list 1 to {MAX_FMU_LINKS} lengths, got {}",
                        l.len()
                    ));
                }
                l
            }
            None => d.links().to_vec(),
        };
        let model = PlanarModel::new(r, &links).map_err(|e| format!("structure: {e}"))?;
        Ok(ArmStructure { model })
    }

    /// The structure entries of this arm (what `urvm fmu` writes).
    pub fn entries(&self) -> Vec<(&'static str, String)> {
        let links: Vec<String> = self
            .model
            .links()
            .iter()
            .map(|l| format!("{l:?}"))
            .collect();
        vec![
            ("links", links.join(", ")),
            ("r", format!("{:?}", self.model.r())),
        ]
    }

    /// Number of links.
    pub fn n_links(&self) -> usize {
        self.model.n_links()
    }

    /// Number of generalised coordinates, `3 + n`.
    pub fn n_dof(&self) -> usize {
        self.model.n_dof()
    }
}

fn parse_length(key: &str, t: &str) -> Result<f64, String> {
    match t.parse::<f64>() {
        Ok(x) if (0.0..=1e3).contains(&x) => Ok(x),
        _ => Err(format!("`{key}`: `{t}` is not a length in [0, 1000] m")),
    }
}

/// Names of the coordinates of `q` of an arm of `n` links, or of their rates
/// (`rate`), with `suffix` (e.g. `_ref`): `vehicle.x`, `vehicle.y`,
/// `vehicle.yaw`, `arm.q[1..n]`; `vehicle.dx_ref` ... `arm.dq_ref[n]`.
pub fn coordinate_names(n: usize, rate: bool, suffix: &str) -> Vec<String> {
    let d = if rate { "d" } else { "" };
    let mut v: Vec<String> = ["x", "y", "yaw"]
        .iter()
        .map(|c| format!("vehicle.{d}{c}{suffix}"))
        .collect();
    v.extend((1..=n).map(|i| format!("arm.{d}q{suffix}[{i}]")));
    v
}

/// Units of the coordinates of `q` (`m, m, rad, rad...`) and of their rates.
pub fn coordinate_units(n_dof: usize) -> (Vec<&'static str>, Vec<&'static str>) {
    let q = (0..n_dof)
        .map(|i| if i < 2 { "m" } else { "rad" })
        .collect();
    let v = (0..n_dof)
        .map(|i| if i < 2 { "m/s" } else { "rad/s" })
        .collect();
    (q, v)
}

/// What coordinate `i` of `q` is, for descriptions.
pub fn coordinate_what(i: usize) -> String {
    match i {
        0 => "vehicle x position (world frame)".into(),
        1 => "vehicle y position (world frame)".into(),
        2 => "vehicle yaw angle".into(),
        i if i == VEHICLE_DOF => "joint 1 angle, relative to the vehicle".into(),
        i => format!(
            "joint {} angle, relative to link {}",
            i - VEHICLE_DOF + 1,
            i - VEHICLE_DOF
        ),
    }
}

/// Every unit the URVM models use. `rho` has the unit of the arm's
/// manipulability, `sqrt(det(J_m,p J_m,p^T))` with the arm Jacobian in
/// m/rad: m2. The weights and `lambda` are the paper's pure numbers: "1".
pub const UNITS: &[UnitDef] = &[
    unit("1", 0, 0, 0, 0),
    unit("m", 0, 1, 0, 0),
    unit("rad", 0, 0, 0, 1),
    unit("s", 0, 0, 1, 0),
    unit("m/s", 0, 1, -1, 0),
    unit("rad/s", 0, 0, -1, 1),
    unit("1/s", 0, 0, -1, 0),
    unit("m2", 0, 2, 0, 0),
    unit("m2/s", 0, 2, -1, 0),
    unit("N", 1, 1, -2, 0),
    unit("N.m", 1, 2, -2, 0),
    unit("1/s2", 0, 0, -2, 0),
    unit("kg", 1, 0, 0, 0),
    unit("kg.m2", 1, 2, 0, 0),
    unit("kg/m3", 1, -3, 0, 0),
];

/// The String parameter `scheme` of every controller FMU: one of
/// [`Scheme::NAMES`] (held as its index in [`Scheme::ALL`]; the glue refuses
/// any other text with the list), [`Scheme::DEFAULT`] unless set.
pub fn scheme_variable() -> Variable {
    let schemes = Scheme::ALL
        .iter()
        .map(|s| format!("{} ({})", s.name(), s.description()))
        .collect::<Vec<_>>()
        .join("; ");
    Variable::choice(
        "scheme",
        &Scheme::C_NAMES,
        format!("Redundancy-resolution scheme, by name: {schemes}"),
    )
    .param(scheme_choice(Scheme::DEFAULT))
}

/// The scheme of the choice `x` of `scheme` as the value store holds it. The
/// store holds only indices of choices ([`crate::fmi::variables`] checks every
/// set), so the fallback is never taken.
pub fn scheme_of(x: f64) -> Scheme {
    Scheme::from_index(x as u32).unwrap_or(Scheme::DEFAULT)
}

/// The choice index of `s`.
pub fn scheme_choice(s: Scheme) -> f64 {
    s as u32 as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scheme_choices_are_the_schemes_names_in_order() {
        let v = scheme_variable();
        assert_eq!(v.choices.len(), Scheme::ALL.len());
        for (c, s) in v.choices.iter().zip(Scheme::ALL) {
            assert_eq!(c.to_str().unwrap(), s.name());
            assert_eq!(scheme_of(scheme_choice(s)), s);
        }
    }

    #[test]
    fn arm_structures_parse_with_defaults_and_limits() {
        let s = Structure::parse("model = urvm\nlinks = 1, 1, 0.5\nr = 0.8").unwrap();
        let a = ArmStructure::from_structure(&s, &[]).unwrap();
        assert_eq!(a.model.links(), &[1.0, 1.0, 0.5]);
        assert_eq!(a.model.r(), 0.8);
        let back = Structure::new("urvm", &a.entries());
        assert_eq!(ArmStructure::from_structure(&back, &[]).unwrap(), a);
        let d = ArmStructure::from_structure(&Structure::parse("model = urvm").unwrap(), &[]);
        assert_eq!(d.unwrap(), ArmStructure::default());
        let bad =
            |t: &str| ArmStructure::from_structure(&Structure::parse(t).unwrap(), &[]).unwrap_err();
        assert!(bad("model = urvm\nlinks = 1, x").contains("not a length"));
        assert!(bad("model = urvm\nlinks = 1, 0").contains("links"));
        assert!(bad("model = urvm\nlinks = nan").contains("not a length"));
        assert!(bad("model = urvm\nr = 1e308").contains("not a length"));
        assert!(bad(&format!(
            "model = urvm\nlinks = {}",
            vec!["1"; 17].join(",")
        ))
        .contains("1 to 16"));
        assert!(bad("model = urvm\ncolour = red").contains("unknown structure key"));
    }
}
