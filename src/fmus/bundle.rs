//! `urvm fmu`: the three FMUs of one arm, from the same shared library, and
//! the system structure files that wire the controller to the plant.
//!
//! ```text
//! urvm fmu [--links 1,1,1] [--r 1] [--out-dir fmu] [--lib target/release/liburvm.so]
//! ```
//! writes into the output folder (default `fmu/`):
//!
//! | file | what |
//! |---|---|
//! | `urvm.fmu` | the whole loop of Fig. 3 ([`super::whole_loop`]) |
//! | `urvm_controller.fmu` | the controller ([`super::controller`]) |
//! | `urvm_plant.fmu` | the plant ([`super::plant`]) |
//! | `urvm_loop.ssp` | SSP 1.0: `SystemStructure.ssd` and the two component FMUs in `resources/` |
//! | `urvm_loop_osp/OspSystemStructure.xml` | libcosim's system structure, beside copies of the two component FMUs |
//!
//! The arm (`--links`: 1 to [`super::MAX_FMU_LINKS`] lengths in m, comma
//! separated; `--r`: the vehicle's lever to the first joint, m) is the FMUs'
//! structure (`resources/structure.txt`), part of their GUIDs. The system
//! structure files run the case study: every parameter at its start value
//! (written out as initial values), a communication step of
//! [`LOOP_STEP`] (one controller tick per step), from 0 to [`LOOP_STOP`].
//! See [`super::system_structure`] for their content.
//!
//! ```text
//! urvm fmu --robot FILE.urdf --tip LINK [--base LINK] [--dofs surge,sway,heave,roll,pitch,yaw]
//!          [--task position|pose] [--hydro FILE.hydro.xml|none] [--out-dir fmu] [--out FILE] [--lib PATH]
//! ```
//! writes `urvm_spatial_controller.fmu` ([`super::spatial_controller`]) and
//! beside it `urvm_spatial_plant.fmu` ([`super::spatial_plant`]): the URDF
//! (and the plant's parameter file) go into their `resources/`, named with
//! their hashes in the structure. The plant's parameter file is `--hydro`;
//! without it, `STEM.hydro.xml` beside `STEM.urdf` if there is one (the
//! shipped `robots/bluerov2_heavy_alpha5.hydro.xml` for the reference
//! robot), else none; `--hydro none`: none. Without a parameter file the
//! plant is in vacuum. With thrusters in the parameter file it also writes
//! `urvm_spatial_torque_controller.fmu` ([`super::spatial_torque_controller`],
//! the same URDF and parameter file in its `resources/`), and in any case
//! the structure files of the spatial compositions
//! ([`super::spatial_systems`]): `urvm_spatial_velocity_loop.ssp` and
//! `urvm_spatial_velocity_loop_osp/` (kinematic controller + plant), and with
//! the torque-level controller `urvm_spatial_torque_loop.ssp` and
//! `urvm_spatial_torque_loop_osp/`.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fmi::model::ModelDefinition;
use crate::fmi::package::{build_fmu, default_library};
use crate::fmi::structure::Structure;
use crate::planar::PlanarModel;

use super::dynamic_parameters::COMPONENT_UNITS;
use super::system_structure::{write_system, Component, Experiment, PLANAR_LOOP};
use super::{controller, plant, whole_loop, ArmStructure};

/// Communication step of the composed loop in the structure files (s).
pub const LOOP_STEP: f64 = 1e-3;
/// Stop time of the composed loop (s): the case study's 10 s trajectory and
/// 2 s of hold.
pub const LOOP_STOP: f64 = 12.0;
/// File name of the SSP archive.
pub const SSP_FILE: &str = "urvm_loop.ssp";
/// Folder of the OSP system structure (beside the FMUs it names).
pub const OSP_DIR: &str = "urvm_loop_osp";
/// The OSP system structure's file name.
pub use super::system_structure::OSP_FILE;
/// The outputs the SSP declares as connectors besides the wired ones, so that
/// a master records them.
pub const OBSERVED: &[&str] = &[
    "plant.ee.x",
    "plant.ee.y",
    "plant.energy.kinetic",
    "controller.ee.x_ref",
    "controller.ee.y_ref",
    "controller.rho",
    "controller.k",
    "controller.gamma",
];

/// What `urvm fmu` wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Bundle {
    /// Every file written, with its size (bytes) and, for an FMU, its GUID.
    pub files: Vec<(PathBuf, u64, Option<String>)>,
    /// The arm.
    pub model: PlanarModel,
}

fn io(what: &str, e: impl std::fmt::Display) -> Error {
    Error::invalid("urvm fmu", format!("{what}: {e}"))
}

fn size(p: &Path) -> Result<u64> {
    Ok(std::fs::metadata(p)
        .map_err(|e| io(&format!("reading {}", p.display()), e))?
        .len())
}

/// The definition of the model `id` for `arm`.
pub fn definition_for(id: &str, arm: &ArmStructure) -> Result<Box<dyn ModelDefinition>> {
    let s = Structure::new(id, &arm.entries());
    super::definition(&s).map_err(|e| Error::invalid("structure", e))
}

/// The controller and plant of `arm` as the components of the structure files.
pub fn components(arm: &ArmStructure) -> Result<Vec<Component>> {
    let c = definition_for(controller::MODEL_IDENTIFIER, arm)?;
    let p = definition_for(plant::MODEL_IDENTIFIER, arm)?;
    Ok(vec![
        Component::of(
            "controller",
            &format!("{}.fmu", controller::MODEL_IDENTIFIER),
            c.as_ref(),
        ),
        Component::of(
            "plant",
            &format!("{}.fmu", plant::MODEL_IDENTIFIER),
            p.as_ref(),
        ),
    ])
}

/// The experiment of the structure files.
pub fn loop_experiment() -> Experiment {
    Experiment {
        start: 0.0,
        stop: LOOP_STOP,
        step: LOOP_STEP,
    }
}

/// Write the three FMUs of `arm` and the structure files into `dir`, with
/// the binary `lib`; the whole-loop FMU goes to `whole_loop_path` if given
/// (else `dir/urvm.fmu`).
pub fn build_all(
    arm: &ArmStructure,
    dir: &Path,
    whole_loop_path: Option<&Path>,
    lib: &Path,
) -> Result<Bundle> {
    std::fs::create_dir_all(dir).map_err(|e| io(&format!("creating {}", dir.display()), e))?;
    let mut files = Vec::new();
    let mut fmu = |id: &str, path: Option<&Path>| -> Result<PathBuf> {
        let def = definition_for(id, arm)?;
        let path = path.map_or_else(|| dir.join(format!("{id}.fmu")), Path::to_path_buf);
        let packed = build_fmu(def.as_ref(), &path, lib)?;
        files.push((packed.path.clone(), packed.size, Some(packed.guid)));
        Ok(path)
    };
    fmu(whole_loop::MODEL_IDENTIFIER, whole_loop_path)?;
    let c = fmu(controller::MODEL_IDENTIFIER, None)?;
    let p = fmu(plant::MODEL_IDENTIFIER, None)?;
    let comps = components(arm)?;
    for f in write_system(
        dir,
        ("urvm_loop", PLANAR_LOOP),
        &comps,
        &[&c, &p],
        OBSERVED,
        COMPONENT_UNITS,
        &loop_experiment(),
    )? {
        files.push((f.clone(), size(&f)?, None));
    }
    Ok(Bundle {
        files,
        model: arm.model.clone(),
    })
}

/// Build `urvm_spatial_controller.fmu` for the URDF `robot` (copied into the
/// FMU's `resources/`) with the arm to `tip` (from `base`), the commanded
/// `dofs` and the `task`, at `path`, from the shared library `lib`.
pub fn build_spatial_controller(
    robot: &Path,
    tip: &str,
    base: Option<&str>,
    dofs: crate::spatial::VehicleDofs,
    task: crate::spatial::SpatialTask,
    path: &Path,
    lib: &Path,
) -> Result<crate::fmi::package::Packed> {
    let def = spatial_controller_definition(robot, tip, base, dofs, task)?;
    build_fmu(def.as_ref(), path, lib)
}

/// The kinematic spatial controller's definition for the URDF `robot` (arm
/// to `tip` from `base`, the commanded `dofs`, the `task`).
pub fn spatial_controller_definition(
    robot: &Path,
    tip: &str,
    base: Option<&str>,
    dofs: crate::spatial::VehicleDofs,
    task: crate::spatial::SpatialTask,
) -> Result<Box<dyn ModelDefinition>> {
    let text = std::fs::read_to_string(robot)
        .map_err(|e| io(&format!("reading {}", robot.display()), e))?;
    let name = robot
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| Error::invalid("--robot", "not a file name"))?;
    let dir = robot
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let s = super::spatial_controller::structure_for(name, &text, tip, base, dofs, task, dir);
    super::definition(&s).map_err(|e| Error::invalid("urvm fmu", e))
}

/// The parameter file of the spatial plant: `hydro` (`none`: no file), else
/// `STEM.hydro.xml` beside the URDF `STEM.urdf` if it exists.
pub fn plant_hydro_file(robot: &Path, hydro: Option<&str>) -> Option<PathBuf> {
    match hydro {
        Some("none") => None,
        Some(h) => Some(PathBuf::from(h)),
        None => {
            let stem = robot.file_stem()?.to_str()?;
            let beside = robot.with_file_name(format!("{stem}.hydro.xml"));
            beside.is_file().then_some(beside)
        }
    }
}

/// Build `urvm_spatial_plant.fmu` for the URDF `robot` with the arm to `tip`
/// (from `base`) in the fluid of the parameter file `hydro` (none: in
/// vacuum), both copied into the FMU's `resources/`, at `path`, from the
/// shared library `lib`.
pub fn build_spatial_plant(
    robot: &Path,
    tip: &str,
    base: Option<&str>,
    hydro: Option<&Path>,
    path: &Path,
    lib: &Path,
) -> Result<crate::fmi::package::Packed> {
    let def = super::spatial_plant::SpatialPlantDefinition::from_paths(robot, tip, base, hydro)
        .map_err(|e| Error::invalid("urvm fmu", e))?;
    build_fmu(&def, path, lib)
}

/// `urvm fmu --robot FILE.urdf --tip LINK [--base LINK] [--dofs surge,..]
/// [--task position|pose] [--hydro FILE|none] [--out-dir DIR] [--out FILE]
/// [--lib PATH]` (`--out FILE`: the controller's path, the plant beside it).
fn spatial_command(args: &[String], out: &mut dyn Write) -> Result<()> {
    let (mut robot, mut tip, mut base) = (None, None, None);
    let mut dofs = crate::spatial::VehicleDofs::all();
    let mut task = crate::spatial::SpatialTask::Position;
    let (mut dir, mut file, mut lib, mut hydro) = (None, None, None, None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| Error::invalid("urvm fmu", format!("{name} needs a value")))
        };
        match a.as_str() {
            "--robot" => robot = Some(PathBuf::from(value("--robot")?)),
            "--tip" => tip = Some(value("--tip")?),
            "--base" => base = Some(value("--base")?),
            "--dofs" => {
                let v = value("--dofs")?;
                let mut list = Vec::new();
                for n in v.split(',').map(str::trim) {
                    let d = crate::spatial::Dof::ALL
                        .into_iter()
                        .find(|d| d.name() == n)
                        .ok_or_else(|| {
                            Error::invalid(
                                "--dofs",
                                format!("`{n}` is not one of surge, sway, heave, roll, pitch, yaw"),
                            )
                        })?;
                    list.push(d);
                }
                dofs = crate::spatial::VehicleDofs::new(&list)?;
            }
            "--task" => {
                task = match value("--task")?.as_str() {
                    "position" => crate::spatial::SpatialTask::Position,
                    "pose" => crate::spatial::SpatialTask::Pose,
                    o => return Err(Error::invalid("--task", format!("`{o}`: position or pose"))),
                }
            }
            "--hydro" => hydro = Some(value("--hydro")?),
            "--out-dir" => dir = Some(PathBuf::from(value("--out-dir")?)),
            "--out" => file = Some(PathBuf::from(value("--out")?)),
            "--lib" => lib = Some(PathBuf::from(value("--lib")?)),
            other => {
                return Err(Error::invalid(
                    "urvm fmu",
                    format!("unknown option `{other}` with --robot (known: --robot, --tip, --base, --dofs, --task, --hydro, --out-dir, --out, --lib)"),
                ))
            }
        }
    }
    let robot = robot.expect("called with --robot");
    let tip = tip.ok_or_else(|| Error::invalid("urvm fmu", "--robot needs --tip LINK"))?;
    let id = super::spatial_controller::MODEL_IDENTIFIER;
    let path = file.unwrap_or_else(|| {
        dir.unwrap_or_else(|| PathBuf::from("fmu"))
            .join(format!("{id}.fmu"))
    });
    let lib = lib.unwrap_or_else(default_library);
    let hydro = plant_hydro_file(&robot, hydro.as_deref());
    let spec = SpatialPack {
        robot: &robot,
        tip: &tip,
        base: base.as_deref(),
        dofs,
        task,
    };
    pack_spatial(&spec, hydro.as_deref(), &path, &lib, out)
}

/// The spatial system of `urvm fmu --robot`.
struct SpatialPack<'a> {
    robot: &'a Path,
    tip: &'a str,
    base: Option<&'a str>,
    dofs: crate::spatial::VehicleDofs,
    task: crate::spatial::SpatialTask,
}

/// Pack the spatial FMUs of `s` (the kinematic controller at `path`, the
/// plant in the fluid of `hydro` and, with thrusters, the torque-level
/// controller beside it) from the library `lib`, and the structure files of
/// the compositions; report each file on `out`.
fn pack_spatial(
    s: &SpatialPack,
    hydro: Option<&Path>,
    path: &Path,
    lib: &Path,
    out: &mut dyn Write,
) -> Result<()> {
    let (robot, tip, base, dofs, task) = (s.robot, s.tip, s.base, s.dofs, s.task);
    let kinematic = spatial_controller_definition(robot, tip, base, dofs, task)?;
    let p = build_fmu(kinematic.as_ref(), path, lib)?;
    let fmu_beside = |id: &str| path.with_file_name(format!("{id}.fmu"));
    let plant_path = fmu_beside(super::spatial_plant::MODEL_IDENTIFIER);
    let plant = super::spatial_plant::SpatialPlantDefinition::from_paths(robot, tip, base, hydro)
        .map_err(|e| Error::invalid("urvm fmu", e))?;
    let q = build_fmu(&plant, &plant_path, lib)?;
    writeln!(
        out,
        "robot {} (tip {tip}); plant parameters {}; binary {}",
        robot.display(),
        hydro
            .as_ref()
            .map_or("none (vacuum)".to_string(), |h| h.display().to_string()),
        lib.display(),
    )
    .map_err(|e| io("output", e))?;
    let mut packed = vec![p, q];
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let name_of = |p: &Path| {
        p.file_name()
            .and_then(|n| n.to_str())
            .map(str::to_string)
            .ok_or_else(|| Error::invalid("--out", "not a file name"))
    };
    let (c_name, p_name) = (name_of(path)?, name_of(&plant_path)?);
    let exp = super::spatial_systems::spatial_experiment();
    let observed = super::spatial_systems::SPATIAL_OBSERVED;
    let mut files = write_system(
        &dir,
        (super::spatial_systems::VELOCITY_LOOP, VELOCITY_LOOP),
        &super::spatial_systems::velocity_loop(kinematic.as_ref(), &c_name, &plant, &p_name)?,
        &[path, &plant_path],
        observed,
        COMPONENT_UNITS,
        &exp,
    )?;
    match hydro {
        Some(h) if plant.layout().n_thrusters > 0 => {
            let id = super::spatial_torque_controller::MODEL_IDENTIFIER;
            let torque =
                super::spatial_torque_controller::SpatialTorqueControllerDefinition::from_paths(
                    robot, h, tip, base, dofs, task,
                )
                .map_err(|e| Error::invalid("urvm fmu", e))?;
            let t_path = fmu_beside(id);
            packed.push(build_fmu(&torque, &t_path, lib)?);
            files.extend(write_system(
                &dir,
                (super::spatial_systems::TORQUE_LOOP, TORQUE_LOOP),
                &super::spatial_systems::torque_loop(&torque, &name_of(&t_path)?, &plant, &p_name),
                &[&t_path, &plant_path],
                observed,
                COMPONENT_UNITS,
                &exp,
            )?);
        }
        _ => writeln!(
            out,
            "no thrusters in the plant's parameters: no torque-level controller"
        )
        .map_err(|e| io("output", e))?,
    }
    for p in packed {
        writeln!(
            out,
            "wrote {} ({} bytes, GUID {})",
            p.path.display(),
            p.size,
            p.guid
        )
        .map_err(|e| io("output", e))?;
    }
    for f in files {
        writeln!(out, "wrote {} ({} bytes)", f.display(), size(&f)?)
            .map_err(|e| io("output", e))?;
    }
    Ok(())
}

/// The description of the kinematic spatial composition's system.
const VELOCITY_LOOP: &str = "The spatial kinematic-level loop as a co-simulation: the URVM spatial controller (redundancy resolution, one tick per communication step) and the spatial plant with its joints on ideal velocity servos (joint_mode = velocity), wired by variable name; the body-velocity references have no receiver";
/// The description of the torque-level spatial composition's system.
const TORQUE_LOOP: &str = "Fig. 3 in 3-D as a co-simulation: the URVM spatial torque-level controller (resolver, spatial computed torque, thrust allocation; one tick per communication step) and the spatial plant (floating-base dynamics, hydrodynamics, thrusters), wired by variable name";

/// `urvm fmu [--links L1,L2,..] [--r R] [--out-dir DIR] [--out FILE] [--lib PATH]`
/// (`--out FILE`: the whole-loop FMU's path, the other files beside it); with
/// `--robot FILE.urdf --tip LINK` the spatial controller FMU instead.
pub fn fmu_command(args: &[String], out: &mut dyn Write) -> Result<()> {
    if args.iter().any(|a| a == "--robot") {
        return spatial_command(args, out);
    }
    let d = PlanarModel::default();
    let mut links: Vec<f64> = d.links().to_vec();
    let mut r = d.r();
    let mut dir = None;
    let mut whole = None;
    let mut lib = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| Error::invalid("urvm fmu", format!("{name} needs a value")))
        };
        match a.as_str() {
            "--links" => {
                let v = value("--links")?;
                links = v
                    .split(',')
                    .map(|x| {
                        x.trim().parse::<f64>().map_err(|_| {
                            Error::invalid("--links", format!("`{x}` is not a length (m)"))
                        })
                    })
                    .collect::<Result<_>>()?;
            }
            "--r" => {
                let v = value("--r")?;
                r = v
                    .parse()
                    .map_err(|_| Error::invalid("--r", format!("`{v}` is not a length (m)")))?;
            }
            "--out-dir" => dir = Some(PathBuf::from(value("--out-dir")?)),
            "--out" => whole = Some(PathBuf::from(value("--out")?)),
            "--lib" => lib = Some(PathBuf::from(value("--lib")?)),
            other => {
                return Err(Error::invalid(
                    "urvm fmu",
                    format!(
                        "unknown option `{other}` (known: --links, --r, --out-dir, --out, --lib)"
                    ),
                ))
            }
        }
    }
    if links.is_empty() || links.len() > super::MAX_FMU_LINKS {
        return Err(Error::invalid(
            "--links",
            format!(
                "an FMU's arm has 1 to {} links, got {}",
                super::MAX_FMU_LINKS,
                links.len()
            ),
        ));
    }
    let arm = ArmStructure {
        model: PlanarModel::new(r, &links)?,
    };
    // The structure file must read back as this arm (e.g. lengths in range).
    ArmStructure::from_structure(&Structure::new("urvm", &arm.entries()), &[])
        .map_err(|e| Error::invalid("urvm fmu", e))?;
    let dir = match (dir, &whole) {
        (Some(d), _) => d,
        (None, Some(w)) => w
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
        (None, None) => PathBuf::from("fmu"),
    };
    let lib = lib.unwrap_or_else(default_library);
    let b = build_all(&arm, &dir, whole.as_deref(), &lib)?;
    writeln!(
        out,
        "arm: r = {} m, links {:?} m; binary {}",
        arm.model.r(),
        arm.model.links(),
        lib.display()
    )
    .map_err(|e| io("output", e))?;
    for (p, n, guid) in &b.files {
        let g = guid
            .as_ref()
            .map_or(String::new(), |g| format!(", GUID {g}"));
        writeln!(out, "wrote {} ({n} bytes{g})", p.display()).map_err(|e| io("output", e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plants_parameter_file_is_given_beside_the_urdf_or_none() {
        let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let urdf = robots.join("bluerov2_heavy_alpha5.urdf");
        assert_eq!(
            plant_hydro_file(&urdf, None),
            Some(robots.join("bluerov2_heavy_alpha5.hydro.xml"))
        );
        assert_eq!(plant_hydro_file(&urdf, Some("none")), None);
        assert_eq!(
            plant_hydro_file(&urdf, Some("x/wu.hydro.xml")),
            Some(PathBuf::from("x/wu.hydro.xml"))
        );
        assert_eq!(
            plant_hydro_file(Path::new("/no/such/robot.urdf"), None),
            None
        );
    }
}
