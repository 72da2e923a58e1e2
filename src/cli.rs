//! The command-line front end (kept in the library so that it is tested).
//!
//! ```text
//! urvm simulate [--scheme NAME] [--duration S] [--hold S] [--dt S]
//!               [--integrator euler|rk4] [--out FILE.csv] [--links L1,L2,..]
//!               [--r R] [--quiet]
//!               [--dynamics] [--current VX,VY] [--tether FX,FY,MZ]
//!               [--mismatch F] [--zoh] [--unlimited] [--measured] [--summary-csv]
//! urvm compare  [--dt S] [--integrator euler|rk4]
//! urvm schemes
//! urvm model-description [--out FILE]
//! urvm fmu [--out fmu/urvm.fmu] [--lib target/release/liburvm.so]
//! ```

use std::io::Write;

use crate::closed_loop::{
    ClosedLoop, ClosedLoopConfig, ControlTiming, DynamicSummary, ReferenceSource,
};
use crate::dynamics::ModelScale;
use crate::error::{Error, Result};
use crate::model::UrvmModel;
use crate::resolver::{Resolver, ResolverParams, Scheme};
use crate::simulation::{History, Integrator, KinematicLoop, Summary};
use crate::trajectory::Trajectory;

/// Settings of a kinematic case-study run.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseStudy {
    /// Scheme.
    pub scheme: Scheme,
    /// Duration of the trajectory segment (s); paper: 10.
    pub duration: f64,
    /// Holding time at the goal after it (s).
    pub hold: f64,
    /// Step (s).
    pub dt: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Geometry.
    pub model: UrvmModel,
    /// Run the dynamic loop of Fig. 3 with these settings (`dt` and
    /// `integrator` are taken from the fields above).
    pub dynamics: Option<ClosedLoopConfig>,
}

impl Default for CaseStudy {
    fn default() -> Self {
        CaseStudy {
            scheme: Scheme::Dexterous,
            duration: 10.0,
            hold: 2.0,
            dt: 1e-3,
            integrator: Integrator::Rk4,
            model: UrvmModel::default(),
            dynamics: None,
        }
    }
}

impl CaseStudy {
    /// Run the kinematic loop of the case study and return its history.
    pub fn run(&self) -> Result<History> {
        let q0 = self.model.paper_initial_state();
        let fk = self.model.forward_kinematics(&q0);
        let traj = Trajectory::paper([fk[0], fk[1]], self.duration)?;
        let params = ResolverParams::paper(&self.model, self.scheme);
        let resolver = Resolver::new(self.model.clone(), params)?;
        if !(self.hold.is_finite() && self.hold >= 0.0) {
            return Err(Error::invalid("hold", "must be finite and >= 0"));
        }
        let mut sim = KinematicLoop::new(resolver, traj, &q0, self.dt, self.integrator)?;
        sim.run(self.duration + self.hold)
    }

    /// Run the dynamic loop of Fig. 3 (resolver, computed torque, plant); the
    /// settings are `self.dynamics` or the defaults.
    pub fn run_dynamic(&self) -> Result<(History, DynamicSummary)> {
        let q0 = self.model.paper_initial_state();
        let fk = self.model.forward_kinematics(&q0);
        let traj = Trajectory::paper([fk[0], fk[1]], self.duration)?;
        let params = ResolverParams::paper(&self.model, self.scheme);
        let resolver = Resolver::new(self.model.clone(), params)?;
        if !(self.hold.is_finite() && self.hold >= 0.0) {
            return Err(Error::invalid("hold", "must be finite and >= 0"));
        }
        let mut cfg = self.dynamics.clone().unwrap_or_default();
        cfg.dt = self.dt;
        cfg.integrator = self.integrator;
        if cfg.plant.links.len() != self.model.n_links() {
            cfg.plant = crate::dynamics::DynamicsParams::for_model(&self.model);
        }
        let mut sim = ClosedLoop::new(resolver, traj, &q0, cfg)?;
        let h = sim.run(self.duration + self.hold)?;
        Ok((h, sim.summary()))
    }
}

impl std::fmt::Display for DynamicSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "max end-effector error (plant) {:.3e} m",
            self.max_ee_error
        )?;
        writeln!(
            f,
            "max joint tracking error       {:.3e}",
            self.max_joint_error
        )?;
        writeln!(
            f,
            "thrust peak / RMS              {:.1} / {:.1} N",
            self.peak_thrust, self.rms_thrust
        )?;
        writeln!(
            f,
            "yaw moment peak                {:.3e} N m",
            self.peak_yaw_moment
        )?;
        writeln!(
            f,
            "joint torque peak / RMS        {:.1} / {:.1} N m",
            self.peak_joint_torque, self.rms_joint_torque
        )?;
        writeln!(f, "energy used                    {:.1} J", self.energy)?;
        writeln!(
            f,
            "time in saturation             {:.3} s",
            self.saturated_time
        )?;
        write!(
            f,
            "peak desired acceleration      {:.3e}",
            self.peak_desired_acceleration
        )
    }
}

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

/// Run the CLI with `args` (without the program name), printing to `out`.
pub fn run(args: &[String], out: &mut dyn Write) -> Result<()> {
    let io = |e: std::io::Error| Error::Numerical {
        what: format!("I/O error: {e}"),
    };
    let Some(cmd) = args.first() else {
        writeln!(out, "{}", USAGE).map_err(io)?;
        return Ok(());
    };
    match cmd.as_str() {
        "model-description" => return model_description_cmd(&args[1..], out),
        "fmu" => return fmu_cmd(&args[1..], out),
        _ => {}
    }
    let mut cs = CaseStudy::default();
    let mut out_path: Option<String> = None;
    let mut quiet = false;
    let mut summary_csv = false;
    let mut links: Option<Vec<f64>> = None;
    let mut r = 1.0;
    let mut i = 1;
    while i < args.len() {
        let a = args[i].as_str();
        match a {
            "--scheme" => cs.scheme = value(args, &mut i, a)?.parse()?,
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
            "--summary-csv" => summary_csv = true,
            "-h" | "--help" => {
                writeln!(out, "{}", USAGE).map_err(io)?;
                return Ok(());
            }
            _ => {
                return Err(Error::invalid(
                    "arguments",
                    format!("unknown option `{a}` (see `urvm --help`)"),
                ))
            }
        }
        i += 1;
    }
    if links.is_some() || r != 1.0 {
        cs.model = UrvmModel::new(r, links.as_deref().unwrap_or(&[1.0, 1.0, 1.0]))?;
    }
    if !(cs.duration.is_finite() && cs.duration > 0.0) {
        return Err(Error::invalid("duration", "must be > 0"));
    }
    match cmd.as_str() {
        "simulate" => {
            let (h, dynsum) = if cs.dynamics.is_some() {
                let (h, d) = cs.run_dynamic()?;
                (h, Some(d))
            } else {
                (cs.run()?, None)
            };
            if let Some(p) = &out_path {
                if let Some(dir) = std::path::Path::new(p).parent() {
                    if !dir.as_os_str().is_empty() {
                        std::fs::create_dir_all(dir).map_err(io)?;
                    }
                }
                let f = std::fs::File::create(p).map_err(io)?;
                h.write_csv(std::io::BufWriter::new(f)).map_err(io)?;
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
                    writeln!(out, "dynamic loop (Fig. 3):").map_err(io)?;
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
        "schemes" => {
            for s in Scheme::ALL {
                writeln!(out, "{}", s.name()).map_err(io)?;
            }
            Ok(())
        }
        other => Err(Error::UnknownName {
            kind: "command",
            name: other.to_string(),
        }),
    }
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

/// `urvm fmu [--out FILE] [--lib PATH]`: pack the FMU.
fn fmu_cmd(args: &[String], out: &mut dyn Write) -> Result<()> {
    let io = |e: std::io::Error| Error::Numerical {
        what: format!("I/O error: {e}"),
    };
    let (path, lib) = out_and_lib(args, true)?;
    let path = std::path::PathBuf::from(path.unwrap_or_else(|| "fmu/urvm.fmu".into()));
    let lib = lib
        .map(std::path::PathBuf::from)
        .unwrap_or_else(crate::fmi::package::default_library);
    let def = crate::fmus::whole_loop::WholeLoop::paper();
    let p = crate::fmi::package::build_fmu(&def, &path, &lib)?;
    writeln!(
        out,
        "wrote {} ({} bytes, GUID {}) from {}",
        p.path.display(),
        p.size,
        p.guid,
        lib.display()
    )
    .map_err(io)?;
    for e in &p.entries {
        writeln!(out, "  {e}").map_err(io)?;
    }
    Ok(())
}

/// The Markdown comparison table of README.md.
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

const USAGE: &str =
    "urvm: dexterous task-priority redundancy resolution for underwater vehicle-manipulator systems

usage:
  urvm simulate [--scheme NAME] [--duration S] [--hold S] [--dt S]
                [--integrator euler|rk4] [--out FILE.csv] [--links L1,L2,..] [--r R] [--quiet]
                [--dynamics] [--current VX,VY] [--tether FX,FY,MZ] [--mismatch F]
                [--zoh] [--unlimited] [--measured] [--summary-csv]
      run the paper's Sec. 4 case study (defaults: dexterous, 10 s + 2 s hold, 1 ms, rk4);
      --dynamics closes the loop of Fig. 3 (computed torque on the URVM dynamics);
      --current (m/s, world) and --tether (N, N, N m, world) imply it, --mismatch F
      scales the controller's mass, added mass and drag by 1+F, --zoh holds the
      torque over each step (default: Eq. 22 at every RK4 stage), --unlimited turns
      actuator saturation off, --measured feeds the resolver the plant state;
      --summary-csv prints the figures of merit as exact name,value lines instead
      (with --dynamics also the closed loop's, prefixed dynamic.)
  urvm compare [--dt S] [--integrator euler|rk4]
      the comparison table of robust-task-priority, dexterous and dexterous-strict
  urvm schemes
      list the scheme names: min-norm projected-gradient task-priority
      robust-task-priority dexterous dexterous-strict
  urvm model-description [--out FILE]
      the FMI 2.0 modelDescription.xml of the FMU, generated from its variable table
  urvm fmu [--out fmu/urvm.fmu] [--lib target/release/liburvm.so]
      pack the FMI 2.0 Co-Simulation FMU from the built shared library";
