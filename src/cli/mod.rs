//! The command-line front end (kept in the library so that it is tested).
//!
//! ```text
//! urvm simulate [--scheme NAME] [--duration S] [--hold S] [--dt S]
//!               [--integrator euler|rk4] [--out FILE.csv] [--links L1,L2,..]
//!               [--r R] [--quiet]
//!               [--dynamics] [--current VX,VY] [--tether FX,FY,MZ]
//!               [--mismatch F] [--zoh] [--unlimited] [--measured]
//!               [--sampled H] [--delay 0|1] [--summary-csv]
//! urvm simulate --robot FILE.urdf --tip LINK [--base LINK] [--scheme NAME]
//!               [--dofs all|xyz-yaw|planar] [--task position|pose] [--dt S] [--hold S]
//!               [--integrator euler|rk4] [--out FILE.csv] [--quiet] [--summary-csv]
//!               [--dynamics] [--hydro FILE] [--current VX,VY,VZ] [--mismatch F]
//!               [--allocation NAME] [--plant-dt S] [--duration S]
//! urvm compare  [--dt S] [--integrator euler|rk4]
//! urvm compare  --robot FILE.urdf --tip LINK [--base LINK] [--dofs ..] [--task ..] [--dt S]
//! urvm schemes
//! urvm model-description [--out FILE]
//! urvm plant   --robot FILE.urdf --tip LINK [--hydro FILE] [--replay-joints FILE.csv] ..
//! urvm fmu [--links L1,L2,..] [--r R] [--out-dir fmu] [--out FILE] [--lib target/release/liburvm.so]
//! urvm help [COMMAND] | --help | -h | --version
//! ```
//!
//! Every command takes `--help`. The case study's settings are
//! [`crate::planar::case_study::CaseStudy`]'s.

use std::io::Write;

use crate::error::{Error, Result};
use crate::planar::case_study::CaseStudy;
use crate::planar::closed_loop::{ClosedLoopConfig, ControlTiming, ReferenceSource, Sampling};
use crate::planar::dynamics::ModelScale;
use crate::planar::simulation::Summary;
use crate::planar::PlanarModel;
use crate::resolver::Scheme;

mod plant;
mod spatial;

fn triple(s: &str, flag: &'static str, n: usize) -> Result<Vec<f64>> {
    let v = s
        .split(',')
        .map(|x| number(x.trim(), flag))
        .collect::<Result<Vec<_>>>()?;
    if v.len() != n {
        return Err(Error::invalid(
            flag,
            format!("needs {n} comma-separated numbers, got `{s}`"),
        ));
    }
    Ok(v)
}

fn value<'a>(args: &'a [String], i: &mut usize, flag: &str) -> Result<&'a str> {
    *i += 1;
    args.get(*i)
        .map(|s| s.as_str())
        .ok_or_else(|| Error::invalid("arguments", format!("{flag} needs a value")))
}

fn number(s: &str, flag: &'static str) -> Result<f64> {
    let v: f64 = s
        .parse()
        .map_err(|_| Error::invalid(flag, format!("not a number: `{s}`")))?;
    if !v.is_finite() {
        return Err(Error::NonFinite { what: flag });
    }
    Ok(v)
}

/// The scheme named `s`; an unknown name is refused with the list of the
/// valid ones.
fn scheme(s: &str) -> Result<Scheme> {
    s.parse().map_err(|_| {
        Error::invalid(
            "scheme",
            format!("unknown scheme `{s}`; the schemes are {}", scheme_list()),
        )
    })
}

fn scheme_list() -> String {
    Scheme::ALL.map(Scheme::name).join(", ")
}

/// The help of `command` (`None`: an unknown command).
fn help_of(command: &str) -> Option<&'static str> {
    Some(match command {
        "simulate" => SIMULATE_HELP,
        "compare" => COMPARE_HELP,
        "schemes" => SCHEMES_HELP,
        "model-description" => MODEL_DESCRIPTION_HELP,
        "fmu" => FMU_HELP,
        "plant" => plant::PLANT_HELP,
        "help" => HELP_HELP,
        _ => return None,
    })
}

fn unknown_command(name: &str) -> Error {
    Error::invalid(
        "command",
        format!(
            "unknown command `{name}`; the commands are simulate, compare, schemes, \
             model-description, fmu, plant, help (see `urvm --help`)"
        ),
    )
}

/// Run the CLI with `args` (without the program name), printing to `out`.
pub fn run(args: &[String], out: &mut dyn Write) -> Result<()> {
    let io = |e: std::io::Error| Error::Numerical {
        what: format!("I/O error: {e}"),
    };
    let Some(cmd) = args.first() else {
        writeln!(out, "{}", usage()).map_err(io)?;
        return Ok(());
    };
    match cmd.as_str() {
        "-h" | "--help" | "help" => {
            let text = match args.get(1).map(String::as_str) {
                None => usage(),
                Some("-h" | "--help") => HELP_HELP.to_string(),
                Some(c) => help_of(c).ok_or_else(|| unknown_command(c))?.to_string(),
            };
            return writeln!(out, "{text}").map_err(io);
        }
        "-V" | "--version" | "version" => {
            return writeln!(out, "urvm {}", env!("CARGO_PKG_VERSION")).map_err(io);
        }
        _ => {}
    }
    let help = help_of(cmd).ok_or_else(|| unknown_command(cmd))?;
    if args[1..].iter().any(|a| a == "--help" || a == "-h") {
        return writeln!(out, "{help}").map_err(io);
    }
    match cmd.as_str() {
        "model-description" => return model_description_cmd(&args[1..], out),
        "fmu" => return fmu_cmd(&args[1..], out),
        "plant" => return plant::plant_cmd(&args[1..], out),
        "schemes" => {
            if let Some(a) = args.get(1) {
                return Err(Error::invalid(
                    "arguments",
                    format!("`urvm schemes` takes no arguments, got `{a}`"),
                ));
            }
            for s in Scheme::ALL {
                writeln!(out, "{}", s.name()).map_err(io)?;
            }
            return Ok(());
        }
        _ => {}
    }
    if matches!(cmd.as_str(), "simulate" | "compare") && args[1..].iter().any(|a| a == "--robot") {
        return spatial::spatial_cmd(cmd, &args[1..], out);
    }
    let mut cs = CaseStudy::default();
    let mut out_path: Option<String> = None;
    let mut quiet = false;
    let mut summary_csv = false;
    let mut links: Option<Vec<f64>> = None;
    let mut r = 1.0;
    let mut sampled: Option<f64> = None;
    let mut delay: Option<f64> = None;
    let mut i = 1;
    while i < args.len() {
        let a = args[i].as_str();
        // `compare` takes the settings its three kinematic runs share.
        let allowed = cmd == "simulate"
            || matches!(
                a,
                "--dt" | "--integrator" | "--duration" | "--hold" | "--links" | "--r"
            );
        if !allowed {
            return Err(Error::invalid(
                "arguments",
                format!("unknown option `{a}` of `urvm {cmd}` (see `urvm {cmd} --help`)"),
            ));
        }
        match a {
            "--scheme" => cs.scheme = scheme(value(args, &mut i, a)?)?,
            "--duration" => cs.duration = number(value(args, &mut i, a)?, "duration")?,
            "--hold" => cs.hold = number(value(args, &mut i, a)?, "hold")?,
            "--dt" => cs.dt = number(value(args, &mut i, a)?, "dt")?,
            "--integrator" => cs.integrator = value(args, &mut i, a)?.parse()?,
            "--out" => out_path = Some(value(args, &mut i, a)?.to_string()),
            "--r" => r = number(value(args, &mut i, a)?, "r")?,
            "--links" => {
                let v = value(args, &mut i, a)?;
                links = Some(
                    v.split(',')
                        .map(|s| number(s.trim(), "links"))
                        .collect::<Result<Vec<_>>>()?,
                );
            }
            "--quiet" => quiet = true,
            "--dynamics" => {
                cs.dynamics.get_or_insert_with(ClosedLoopConfig::default);
            }
            "--current" => {
                let v = triple(value(args, &mut i, a)?, "current", 2)?;
                cs.dynamics
                    .get_or_insert_with(ClosedLoopConfig::default)
                    .disturbances
                    .current = [v[0], v[1]];
            }
            "--tether" => {
                let v = triple(value(args, &mut i, a)?, "tether", 3)?;
                cs.dynamics
                    .get_or_insert_with(ClosedLoopConfig::default)
                    .disturbances
                    .vehicle_wrench = [v[0], v[1], v[2]];
            }
            "--mismatch" => {
                let f = number(value(args, &mut i, a)?, "mismatch")?;
                cs.dynamics
                    .get_or_insert_with(ClosedLoopConfig::default)
                    .controller
                    .model_scale = ModelScale::uniform(1.0 + f);
            }
            "--zoh" => {
                cs.dynamics
                    .get_or_insert_with(ClosedLoopConfig::default)
                    .timing = ControlTiming::ZeroOrderHold;
            }
            "--unlimited" => {
                cs.dynamics
                    .get_or_insert_with(ClosedLoopConfig::default)
                    .controller
                    .saturate = false;
            }
            "--measured" => {
                cs.dynamics
                    .get_or_insert_with(ClosedLoopConfig::default)
                    .reference = ReferenceSource::Measured;
            }
            "--sampled" => {
                sampled = Some(number(value(args, &mut i, a)?, "sampled")?);
                cs.dynamics.get_or_insert_with(ClosedLoopConfig::default);
            }
            "--delay" => delay = Some(number(value(args, &mut i, a)?, "delay")?),
            "--summary-csv" => summary_csv = true,
            _ => {
                return Err(Error::invalid(
                    "arguments",
                    format!("unknown option `{a}` (see `urvm {cmd} --help`)"),
                ))
            }
        }
        i += 1;
    }
    if links.is_some() || r != 1.0 {
        cs.model = PlanarModel::new(r, links.as_deref().unwrap_or(&[1.0, 1.0, 1.0]))?;
    }
    if let Some(cfg) = cs.dynamics.as_mut() {
        cfg.sampling = sampling(sampled, delay, cfg.timing)?;
    } else if delay.is_some() {
        return Err(Error::invalid("delay", "applies to `--sampled H` only"));
    }
    cs.validate()?;
    match cmd.as_str() {
        "simulate" => {
            let (h, dynsum) = if cs.dynamics.is_some() {
                let (h, d) = cs.run_dynamic()?;
                (h, Some(d))
            } else {
                (cs.run()?, None)
            };
            if let Some(p) = &out_path {
                h.write_csv(create_out_file(p)?).map_err(io)?;
            }
            if summary_csv {
                write!(out, "{}", h.summary().to_csv()).map_err(io)?;
                if let Some(d) = dynsum {
                    for (name, v) in d.fields() {
                        writeln!(out, "dynamic.{name},{v:.17e}").map_err(io)?;
                    }
                }
            } else if !quiet {
                writeln!(
                    out,
                    "scheme {} ({} steps of {} s, {})",
                    cs.scheme,
                    h.rows() - 1,
                    cs.dt,
                    cs.integrator.name()
                )
                .map_err(io)?;
                writeln!(out, "{}", h.summary()).map_err(io)?;
                if let Some(d) = dynsum {
                    match cs.dynamics.as_ref().and_then(|c| c.sampling) {
                        Some(s) => writeln!(
                            out,
                            "dynamic loop (Fig. 3), controller sampled every {} s, {}:",
                            s.period,
                            if s.one_sample_delay {
                                "its command applied one sample later"
                            } else {
                                "its command applied at once"
                            }
                        ),
                        None => writeln!(out, "dynamic loop (Fig. 3):"),
                    }
                    .map_err(io)?;
                    writeln!(out, "{d}").map_err(io)?;
                }
                if let Some(p) = &out_path {
                    writeln!(out, "wrote {p}").map_err(io)?;
                }
            }
            Ok(())
        }
        "compare" => {
            let mut rows = Vec::new();
            for s in [
                Scheme::RobustTaskPriority,
                Scheme::Dexterous,
                Scheme::DexterousStrict,
            ] {
                let c = CaseStudy {
                    scheme: s,
                    ..cs.clone()
                };
                rows.push((s, c.run()?.summary()));
            }
            writeln!(out, "{}", comparison_table(&rows)).map_err(io)?;
            Ok(())
        }
        other => Err(unknown_command(other)),
    }
}

/// The file `p` for writing (its directory made if need be), buffered.
fn create_out_file(p: &str) -> Result<std::io::BufWriter<std::fs::File>> {
    let io = |e: std::io::Error| Error::Numerical {
        what: format!("I/O error: {e}"),
    };
    if let Some(dir) = std::path::Path::new(p).parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
    }
    Ok(std::io::BufWriter::new(
        std::fs::File::create(p).map_err(io)?,
    ))
}

/// The sampled controller of `--sampled H --delay D` (default delay 1).
fn sampling(
    period: Option<f64>,
    delay: Option<f64>,
    timing: ControlTiming,
) -> Result<Option<Sampling>> {
    let Some(period) = period else {
        if delay.is_some() {
            return Err(Error::invalid("delay", "applies to `--sampled H` only"));
        }
        return Ok(None);
    };
    if timing == ControlTiming::ZeroOrderHold {
        return Err(Error::invalid(
            "zoh",
            "`--sampled` holds the command over the sample period already",
        ));
    }
    let one_sample_delay = match delay {
        None => true,
        Some(1.0) => true,
        Some(0.0) => false,
        Some(d) => {
            return Err(Error::invalid(
                "delay",
                format!("is 0 or 1 (samples of actuation delay), got {d}"),
            ))
        }
    };
    Ok(Some(Sampling {
        period,
        one_sample_delay,
    }))
}

/// Parse `--out FILE` and (when `lib`) `--lib PATH`.
fn out_and_lib(args: &[String], lib: bool) -> Result<(Option<String>, Option<String>)> {
    let (mut o, mut l) = (None, None);
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--out" => o = Some(value(args, &mut i, "--out")?.to_string()),
            "--lib" if lib => l = Some(value(args, &mut i, "--lib")?.to_string()),
            a => {
                return Err(Error::invalid(
                    "arguments",
                    format!("unknown option `{a}` (see `urvm --help`)"),
                ))
            }
        }
        i += 1;
    }
    Ok((o, l))
}

/// `urvm model-description [--out FILE]`: the FMU's modelDescription.xml, to
/// FILE or standard output.
fn model_description_cmd(args: &[String], out: &mut dyn Write) -> Result<()> {
    let io = |e: std::io::Error| Error::Numerical {
        what: format!("I/O error: {e}"),
    };
    let (path, _) = out_and_lib(args, false)?;
    let def = crate::fmus::whole_loop::WholeLoop::paper();
    let xml = crate::fmi::model_description(&def);
    match path {
        Some(p) => {
            std::fs::write(&p, xml).map_err(io)?;
            writeln!(out, "wrote {p} (GUID {})", crate::fmi::guid_of(&def)).map_err(io)
        }
        None => out.write_all(xml.as_bytes()).map_err(io),
    }
}

/// `urvm fmu [--links L1,L2,..] [--r R] [--out-dir DIR] [--out FILE] [--lib PATH]`:
/// the three FMUs and the system structure files (see
/// [`crate::fmus::bundle`]).
fn fmu_cmd(args: &[String], out: &mut dyn Write) -> Result<()> {
    crate::fmus::bundle::fmu_command(args, out)
}

/// The Markdown comparison table of docs/case-study.md.
pub fn comparison_table(rows: &[(Scheme, Summary)]) -> String {
    let mut s = String::from(
        "| scheme | min rho (at t) | final rho | vehicle displacement at 1 s (m) | final vehicle displacement (m) | max q' jump per step | total variation of gamma*k | max end-effector error (m) | max yaw (rad) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for (sch, m) in rows {
        s.push_str(&format!(
            "| `{}` | {:.4} ({:.2} s) | {:.4} | {:.2e} | {:.4} | {:.2e} | {:.2} | {:.2e} | {:.1e} |\n",
            sch,
            m.min_rho,
            m.min_rho_time,
            m.final_rho,
            m.vehicle_displacement_1s,
            m.final_vehicle_displacement,
            m.max_qdot_jump,
            m.gamma_k_variation,
            m.max_ee_error,
            m.max_abs_yaw
        ));
    }
    s
}

const SIMULATE_HELP: &str = "  urvm simulate [--scheme NAME] [--duration S] [--hold S] [--dt S]
                [--integrator euler|rk4] [--out FILE.csv] [--links L1,L2,..] [--r R] [--quiet]
                [--dynamics] [--current VX,VY] [--tether FX,FY,MZ] [--mismatch F]
                [--zoh] [--unlimited] [--measured] [--sampled H] [--delay 0|1] [--summary-csv]
      run the paper's Sec. 4 case study (defaults: dexterous-strict, 10 s + 2 s hold, 1 ms,
      rk4; --scheme dexterous is Eq. 19 as printed; `urvm schemes` lists the names);
      --dynamics closes the loop of Fig. 3 (computed torque on the URVM dynamics);
      --current (m/s, world) and --tether (N, N, N m, world) imply it, --mismatch F
      scales the controller's mass, added mass and drag by 1+F, --zoh holds the
      torque over each step (default: Eq. 22 at every RK4 stage), --unlimited turns
      actuator saturation off, --measured feeds the resolver the plant state;
      --sampled H (implies --dynamics) ticks the deployable controller once every H s
      (a whole multiple of --dt) on the plant state sampled there, as a co-simulation
      of a controller FMU and a plant FMU at communication step H does: --delay 1
      (default) applies its command over the next H (tau = 0 over the first), --delay 0
      over the same H; the plant integrates RK4 at --dt with the command held;
      --summary-csv prints the figures of merit as exact name,value lines instead
      (with --dynamics also the closed loop's, prefixed dynamic.)
  urvm simulate --robot FILE.urdf --tip LINK [--base LINK] [--scheme NAME]
                [--dofs all|xyz-yaw|planar] [--task position|pose] [--dt S] [--hold S]
                [--integrator euler|rk4] [--out FILE.csv] [--quiet] [--summary-csv]
      the spatial case study (src/spatial/case_study.rs) on the vehicle-arm system of a
      URDF: the arm from the root link (or --base) to the tool frame's link --tip, the
      jaws along a 3-D cubic path that ends beyond the arm's reach (30 s, 10 ms, rk4;
      robots/bluerov2_heavy_alpha5.urdf --tip tool is the reference run); --dofs: the
      commanded vehicle DOFs (default all); --task pose also holds the tool's start
      attitude (default position); the CSV has the pose, joints, rates,
      reference, tool, rho and the limit stage's activity per step;
      --dynamics [--hydro FILE] [--current VX,VY,VZ] [--mismatch F] [--allocation NAME]
      [--level torque|velocity] [--plant-dt S] [--duration S] closes the loop of Fig. 3 on the spatial plant
      (docs/spatial-control.md): computed torque every --dt (10 ms) on the plant
      sampled there, its wrench allocated to the thrusters (pseudoinverse,
      common-scale, box-optimal: the default), the plant at --plant-dt (1 ms); --hydro
      defaults to robots/bluerov2_heavy_alpha5.hydro.xml for the reference system;
      --current in NED m/s acts on the plant only; --mismatch F scales the
      controller's mass, added mass and drag by 1+F; --duration runs only the first S
      s; --level velocity instead feeds the kinematic controller's body-twist
      references (resolver on the measured state) to a PI velocity controller with
      the vehicle's model feed-forward and its joint rates to the joints' velocity
      servos; the CSV has one row per tick (pose, joints, target, tool, thrusts, torques)";

const COMPARE_HELP: &str =
    "  urvm compare [--dt S] [--integrator euler|rk4] [--duration S] [--hold S]
               [--links L1,L2,..] [--r R]
      the comparison table of robust-task-priority, dexterous and dexterous-strict
  urvm compare --robot FILE.urdf --tip LINK [--base LINK] [--dofs ..] [--task ..] [--dt S] [--hold S]
               [--integrator euler|rk4]
      the spatial case study's table, every scheme";

const SCHEMES_HELP: &str = "  urvm schemes
      list the scheme names: min-norm projected-gradient task-priority
      robust-task-priority dexterous dexterous-strict (the C enum UrvmScheme numbers
      them 0 to 5 in this order; the FMUs' String parameter `scheme` takes the names)";

const MODEL_DESCRIPTION_HELP: &str = "  urvm model-description [--out FILE]
      the FMI 2.0 modelDescription.xml of the FMU, generated from its variable table";

const FMU_HELP: &str = "  urvm fmu [--links 1,1,1] [--r 1] [--out-dir fmu] [--out FILE] [--lib target/release/liburvm.so]
      pack, from the built shared library, the FMI 2.0 Co-Simulation FMUs of an arm of
      1 to 16 links (--links: lengths in m; --r: vehicle centre to first joint, m):
      urvm.fmu (the whole loop of Fig. 3), urvm_controller.fmu, urvm_plant.fmu, and
      the loop of the two as urvm_loop.ssp (SSP 1.0) and urvm_loop_osp/ (libcosim's
      OspSystemStructure.xml beside copies of the two); --out FILE: the whole-loop
      FMU's path (the others beside it)
  urvm fmu --robot FILE.urdf --tip LINK [--base LINK] [--dofs surge,sway,heave,roll,pitch,yaw]
           [--task position|pose] [--hydro FILE.hydro.xml|none] [--out-dir fmu] [--out FILE]
           [--lib target/release/liburvm.so]
      the kinematic-level controller of the vehicle-arm system of the URDF (copied into the
      FMU): urvm_spatial_controller.fmu (measured pose, joints and pilot command in;
      body-velocity and joint-rate references out), and beside it urvm_spatial_plant.fmu
      (the spatial dynamics: thrust or a body wrench, joint torques or rates and the current
      in; pose, twist, joints, tool pose, thrusts, energy out) in the fluid of --hydro
      (default STEM.hydro.xml beside STEM.urdf if present; none: in vacuum); with thrusters
      in that file also urvm_spatial_torque_controller.fmu (the torque level: measured pose,
      twist and joints in; thrust[k] and arm.tau[i] out); and the compositions wired by
      name as urvm_spatial_velocity_loop.ssp, urvm_spatial_velocity_loop_osp/ (kinematic
      controller + plant, joint_mode = velocity) and urvm_spatial_torque_loop.ssp,
      urvm_spatial_torque_loop_osp/ (torque-level controller + plant)";

const HELP_HELP: &str = "  urvm help [COMMAND]   (also urvm --help, urvm -h; urvm --version)
      this help, or the help of COMMAND";

/// The whole help text.
fn usage() -> String {
    format!(
        "urvm {}: dexterous task-priority redundancy resolution for underwater \
         vehicle-manipulator systems\n\nusage:\n{}",
        env!("CARGO_PKG_VERSION"),
        [
            SIMULATE_HELP,
            COMPARE_HELP,
            SCHEMES_HELP,
            MODEL_DESCRIPTION_HELP,
            FMU_HELP,
            plant::PLANT_HELP,
            HELP_HELP
        ]
        .join("\n")
    )
}
