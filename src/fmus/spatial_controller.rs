//! `urvm_spatial_controller.fmu`: the kinematic-level controller of a
//! vehicle-arm system read from URDF as a component: a thin
//! adapter over [`crate::control_loop::KinematicControlLoop`] on a
//! [`SpatialModel`], which does all the arithmetic.
//!
//! # Structure (`resources/structure.txt`)
//! - `urdf`: the URDF's file name in `resources/` (copied there by
//!   `urvm fmu --robot`), read at `fmi2Instantiate`;
//! - `urdf_fnv`: the FNV-1a hash of that file (16 hex digits), checked on
//!   reading, so that the GUID (a hash of the structure) covers the URDF text;
//! - `tip` (required), `base` (optional: the URDF's root): the arm's links;
//! - `dofs`: the commanded vehicle DOFs, comma separated among `surge, sway,
//!   heave, roll, pitch, yaw` (default all six);
//! - `task`: `position` (default) or `pose`.
//!
//! # Sample time
//! One tick per `fmi2DoStep(t_k, h)` on the inputs as set before the step; the
//! outputs are that tick's from the end of the step on (zero before the
//! first). No output depends directly on an input.
//!
//! # Variables
//! - inputs: the measured vehicle pose `vehicle.x`, `.y`, `.z` (m, NED) and
//!   attitude as a quaternion `vehicle.qw`, `.qx`, `.qy`, `.qz` (body to NED,
//!   scalar first; normalised on entry, so it need not be unit, but not
//!   zero: a zero quaternion fails the step), the joint positions
//!   `arm.q[1..l]`, and the pilot command `cmd.x`, `.y`, `.z`, `cmd.vx`,
//!   `.vy`, `.vz` (tool position and velocity, NED), for the pose task also
//!   `cmd.qw` ... `cmd.qz` (tool attitude) and `cmd.wx`, `.wy`, `.wz`
//!   (angular velocity, NED);
//! - outputs: the velocity reference `zeta_d = [nu_sel; q'_d]`: the body
//!   velocities of the commanded DOFs `nu_ref.u`, `.v`, `.w`, `.p`, `.q`,
//!   `.r` (m/s, rad/s, body frame; only those commanded) and the joint rates
//!   `arm.dq_ref[1..l]`; the reference configuration `x_d(t_k)`
//!   `vehicle.x_ref` ... `vehicle.qz_ref`, `arm.q_ref[1..l]`; the resolver's
//!   `rho`, `task_scale`, `saturated`, `task_residual` (the relative residual
//!   of the task equation, [`crate::resolver::Diagnostics::task_residual`]);
//!   the tool at `x_d(t_k)` `tool.x`, `.y`,
//!   `.z` (and `tool.qw` ... `.qz` for the pose task);
//! - parameters: `scheme` (a String: one of the schemes' names), the weights
//!   `resolver.Winv[1..n]`, the gains `resolver.Kp[1..m]`,
//!   `resolver.Ks[1..u]`, `resolver.lambda`, `resolver.rho_bar` (gains and
//!   thresholds tunable); defaults of [`crate::spatial::params`] (the spatial
//!   case study's, for its 10 ms sample time).

use super::resolver_block::{retune_resolver, ResolverBlock};
use super::spatial_variables::{
    joint_unit, pilot_command, push_measurement_and_command, push_resolver_block, NU_NAMES,
    POSE_NAMES,
};

use crate::control_loop::Integrator;
use crate::control_loop::{KinematicControlLoop, ReferenceSource};
use crate::error::Result;
use crate::fmi::model::{put_f64, put_f64s, Model, ModelDefinition, ModelInfo, StateReader};
use crate::fmi::structure::Structure;
use crate::fmi::variables::{Values, Variable, VariableTable};
use crate::fmi::xml::{fnv1a, FNV_BASIS};
use crate::resolver::{Resolver, ResolverParams};
use crate::spatial::params::spatial_defaults;
use crate::spatial::{
    ArmSpec, Dof, SpatialModel, SpatialTask, SpatialTaskSample, VehicleDofs, VehiclePose,
};

use super::dynamic_parameters::COMPONENT_UNITS;
use super::{scheme_of, scheme_variable};

/// `modelIdentifier` of the spatial controller FMU.
pub const MODEL_IDENTIFIER: &str = "urvm_spatial_controller";

/// Structure keys of the spatial controller.
const KEYS: [&str; 6] = ["urdf", "urdf_fnv", "tip", "base", "dofs", "task"];

/// Largest URDF (or other resource file) read (bytes).
pub(super) const MAX_URDF_BYTES: u64 = 16 * 1024 * 1024;

/// Value references of the spatial controller's variables.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialControllerLayout {
    /// `scheme` (String).
    pub scheme: u32,
    /// `resolver.*`: W^-1, K_p, K_s, lambda, rho_bar.
    pub resolver: ResolverBlock,
    /// Measured `vehicle.x` ... `vehicle.qz`, `arm.q[1..l]` (`n_coords`).
    pub x: u32,
    /// `cmd.x`, `.y`, `.z`, `.vx`, `.vy`, `.vz` (and for the pose task
    /// `cmd.qw` ... `cmd.qz`, `cmd.wx`, `.wy`, `.wz`).
    pub cmd: u32,
    /// `nu_ref.*` of the commanded DOFs, then `arm.dq_ref[1..l]` (`n_dof`).
    pub zeta_ref: u32,
    /// `vehicle.x_ref` ... `arm.q_ref[l]` (`n_coords`).
    pub x_ref: u32,
    /// `rho`, `task_scale`, `saturated`, `task_residual`.
    pub diagnostics: u32,
    /// `tool.x`, `.y`, `.z` (and `tool.qw` ... `.qz` for the pose task).
    pub tool: u32,
}

/// The spatial controller FMU's model for one URDF.
#[derive(Debug)]
pub struct SpatialControllerDefinition {
    info: ModelInfo,
    structure: Structure,
    urdf_name: String,
    urdf: String,
    model: SpatialModel,
    table: VariableTable,
    layout: SpatialControllerLayout,
}

/// The FNV-1a hash of a URDF text as the structure writes it.
pub fn urdf_hash(text: &str) -> String {
    format!("{:016x}", fnv1a(text.as_bytes(), FNV_BASIS))
}

/// The structure of a spatial controller for the URDF file `urdf_name` with
/// the text `text`, the arm to `tip` (from `base`), the commanded `dofs` and
/// the `task`; its files are in `dir`.
pub fn structure_for(
    urdf_name: &str,
    text: &str,
    tip: &str,
    base: Option<&str>,
    dofs: VehicleDofs,
    task: SpatialTask,
    dir: &std::path::Path,
) -> Structure {
    let mut e = vec![
        ("urdf", urdf_name.to_string()),
        ("urdf_fnv", urdf_hash(text)),
        ("tip", tip.to_string()),
    ];
    if let Some(b) = base {
        e.push(("base", b.to_string()));
    }
    let names: Vec<&str> = dofs.iter().map(Dof::name).collect();
    e.push(("dofs", names.join(", ")));
    e.push((
        "task",
        match task {
            SpatialTask::Position => "position".into(),
            SpatialTask::Pose => "pose".into(),
        },
    ));
    Structure::new(MODEL_IDENTIFIER, &e).with_resources(dir)
}

pub(super) fn parse_dofs(text: &str) -> std::result::Result<VehicleDofs, String> {
    let mut dofs = Vec::new();
    for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let d = Dof::ALL
            .into_iter()
            .find(|d| d.name() == name)
            .ok_or_else(|| {
                format!("`dofs`: `{name}` is not one of surge, sway, heave, roll, pitch, yaw")
            })?;
        dofs.push(d);
    }
    VehicleDofs::new(&dofs).map_err(|e| format!("`dofs`: {e}"))
}

/// The spatial model of the URDF text `urdf` with the arm, the commanded
/// DOFs and the task of `structure`'s keys `tip`, `base`, `dofs`, `task` (see
/// the module docs).
pub(super) fn model_of(
    structure: &Structure,
    urdf: &str,
) -> std::result::Result<SpatialModel, String> {
    let tip = structure
        .get("tip")
        .ok_or("the structure has no `tip = LINK`")?;
    let mut spec = ArmSpec::new(tip);
    if let Some(b) = structure.get("base") {
        spec = spec.with_base(b);
    }
    let dofs = match structure.get("dofs") {
        Some(t) => parse_dofs(t)?,
        None => VehicleDofs::all(),
    };
    let task = match structure.get("task") {
        None | Some("position") => SpatialTask::Position,
        Some("pose") => SpatialTask::Pose,
        Some(o) => return Err(format!("`task = {o}`: position or pose")),
    };
    Ok(SpatialModel::from_urdf_str(urdf, &spec)
        .map_err(|e| e.to_string())?
        .with_dofs(dofs)
        .with_task(task))
}

/// Read the URDF that `structure` names (see the module docs).
fn read_urdf(structure: &Structure) -> std::result::Result<(String, String), String> {
    read_resource(structure, "urdf")?
        .ok_or_else(|| "the structure has no `urdf = FILE` entry".into())
}

/// The file (name, text) that the structure key `key` names in the FMU's
/// `resources/`, checked against the FNV-1a hash under `<key>_fnv`
/// ([`urdf_hash`]; the GUID, a hash of the structure, so covers the file's
/// text) and against [`MAX_URDF_BYTES`]; `None` without the key.
pub(super) fn read_resource(
    structure: &Structure,
    key: &str,
) -> std::result::Result<Option<(String, String)>, String> {
    let Some(name) = structure.get(key) else {
        return Ok(None);
    };
    if name.is_empty() || name.contains('/') || name.contains('\\') || name == ".." {
        return Err(format!(
            "`{key} = {name}` must be a file name in resources/"
        ));
    }
    let dir = structure
        .resources()
        .ok_or("the folder of the structure's files is not known")?;
    let path = dir.join(name);
    let meta =
        std::fs::metadata(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if meta.len() > MAX_URDF_BYTES {
        return Err(format!(
            "{} is larger than {MAX_URDF_BYTES} bytes",
            path.display()
        ));
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let want = structure
        .get(&format!("{key}_fnv"))
        .ok_or_else(|| format!("the structure has no `{key}_fnv = HASH` entry"))?;
    let got = urdf_hash(&text);
    if got != want {
        return Err(format!(
            "{} has hash {got}, the structure expects {want} (the file changed after the FMU was built)",
            path.display()
        ));
    }
    Ok(Some((name.to_string(), text)))
}

impl SpatialControllerDefinition {
    /// The controller of the URDF system `structure` names.
    pub fn new(structure: &Structure) -> std::result::Result<Self, String> {
        for k in structure.keys() {
            if !KEYS.contains(&k) {
                return Err(format!(
                    "unknown structure key `{k}` (known: {})",
                    KEYS.join(", ")
                ));
            }
        }
        let (urdf_name, urdf) = read_urdf(structure)?;
        let model = model_of(structure, &urdf)?;
        let task = model.task();
        let (table, layout) = Self::table(&model)?;
        let info = ModelInfo {
            model_name: MODEL_IDENTIFIER.into(),
            model_identifier: MODEL_IDENTIFIER.into(),
            description: format!(
                "URVM spatial controller ({}, {} joints, {} vehicle DOFs, {} task): task-priority redundancy resolution at the kinematic level; one tick per fmi2DoStep on the measured pose and joints and the pilot command; outputs the body-velocity and joint-rate references (zero before the first step)",
                model.name(),
                model.n_joints(),
                model.n_vehicle(),
                if task == SpatialTask::Pose { "pose" } else { "position" }
            ),
            default_experiment: (0.0, 1.0, 1e-2),
            units: COMPONENT_UNITS,
            events_description: "Model events: the limit stage scaling the task",
        };
        Ok(SpatialControllerDefinition {
            info,
            structure: structure.clone(),
            urdf_name,
            urdf,
            model,
            table,
            layout,
        })
    }

    /// The model.
    pub fn model(&self) -> &SpatialModel {
        &self.model
    }

    /// The value references.
    pub fn layout(&self) -> &SpatialControllerLayout {
        &self.layout
    }

    fn table(
        model: &SpatialModel,
    ) -> std::result::Result<(VariableTable, SpatialControllerLayout), String> {
        let (m, l) = (model.task_rows(), model.n_joints());
        let mut t = VariableTable::new();
        let scheme = t.push(scheme_variable());
        let dofs: Vec<Dof> = model.dofs().iter().collect();
        let resolver = push_resolver_block(&mut t, model);
        let (x, cmd) = push_measurement_and_command(&mut t, model);
        let zeta_ref = t.len() as u32;
        for d in &dofs {
            let unit = if d.is_angular() { "rad/s" } else { "m/s" };
            t.push(
                Variable::real(
                    format!("nu_ref.{}", NU_NAMES[d.index()]),
                    unit,
                    format!("Body-velocity reference {} ({}, body frame) of the last tick: for the vehicle's velocity controller", NU_NAMES[d.index()], d.name()),
                )
                .output(&[]),
            );
        }
        for i in 0..l {
            t.push(
                Variable::real(
                    format!("arm.dq_ref[{}]", i + 1),
                    joint_unit(model, i, true),
                    format!("Joint-rate reference of joint {} of the last tick", i + 1),
                )
                .output(&[]),
            );
        }
        let x_ref = t.len() as u32;
        for (i, name) in POSE_NAMES.iter().enumerate() {
            let unit = if i < 3 { "m" } else { "1" };
            t.push(
                Variable::real(
                    format!("vehicle.{name}_ref"),
                    unit,
                    format!("Reference configuration x_d(t_k) of the last tick: vehicle {name} (NED; unit quaternion)"),
                )
                .output(&[]),
            );
        }
        for i in 0..l {
            t.push(
                Variable::real(
                    format!("arm.q_ref[{}]", i + 1),
                    joint_unit(model, i, false),
                    format!(
                        "Reference configuration x_d(t_k) of the last tick: joint {}",
                        i + 1
                    ),
                )
                .output(&[]),
            );
        }
        let diagnostics = t.len() as u32;
        for (name, what) in [
            (
                "rho",
                "Mobility index rho of J_m,p (Sec. 5) at x_d of the last tick",
            ),
            (
                "task_scale",
                "The limit stage's task scale of the last tick (1: the task kept whole)",
            ),
            (
                "saturated",
                "Velocity coordinates the limit stage saturated at the last tick",
            ),
            (
                "task_residual",
                "Relative residual |J_p zeta - s xp*| / max(|s xp*|, 1e-6 m/s) of the task equation at the last tick (s = task_scale; about 1e-16..1e-10 where it is met)",
            ),
        ] {
            t.push(Variable::real(name, "1", what).output(&[]));
        }
        let tool = t.len() as u32;
        let tool_len = if m == 6 { 7 } else { 3 };
        for name in &POSE_NAMES[..tool_len] {
            let unit = if name.starts_with('q') { "1" } else { "m" };
            t.push(
                Variable::real(
                    format!("tool.{name}"),
                    unit,
                    format!("Tool {name} at x_d of the last tick (NED)"),
                )
                .output(&[]),
            );
        }
        t.check(COMPONENT_UNITS)?;
        Ok((
            t,
            SpatialControllerLayout {
                scheme,
                resolver,
                x,
                cmd,
                zeta_ref,
                x_ref,
                diagnostics,
                tool,
            },
        ))
    }

    fn resolver(&self, v: &Values) -> Result<Resolver<SpatialModel>> {
        let mut p = spatial_defaults(&self.model, scheme_of(v.get(self.layout.scheme)));
        self.layout.resolver.read(v, &mut p);
        Resolver::new(self.model.clone(), p)
    }
}

impl ModelDefinition for SpatialControllerDefinition {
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
        self.resolver(values).map(|_| ()).map_err(|e| e.to_string())
    }

    fn initialize(&self, values: &Values) -> Result<Box<dyn Model>> {
        let r = self.resolver(values)?;
        let params = r.params().clone();
        let control = KinematicControlLoop::new(r, ReferenceSource::Integrated, Integrator::Euler);
        Ok(Box::new(SpatialControllerModel {
            layout: self.layout.clone(),
            memory: vec![0.0; control.memory_len()],
            x: vec![0.0; control.n_coords()],
            control,
            retuned: params.clone(),
            params,
            time: 0.0,
        }))
    }

    fn documentation(&self) -> String {
        format!(
            "<p>The URVM spatial controller for <code>{}</code> (tip <code>{}</code>, carried in <code>resources/</code>): at each <code>fmi2DoStep</code> one tick of the kinematic-level control loop on the measured vehicle pose and joints (the inputs as set before the step): the redundancy resolution (Eq. 19 and its baselines, with the joint and vehicle limits) gives the body-velocity references of the commanded DOFs and the joint-rate references, for the vehicle's and the arm's own velocity controllers, and the reference configuration, integrated through Fossen's kinematic map. The 3-D dynamics are not part of it.</p>",
            self.urdf_name,
            self.model.tip_link()
        )
    }

    fn resources(&self) -> Vec<(String, Vec<u8>)> {
        vec![(self.urdf_name.clone(), self.urdf.clone().into_bytes())]
    }
}

/// The running spatial controller of one instance.
#[derive(Debug, Clone)]
pub struct SpatialControllerModel {
    layout: SpatialControllerLayout,
    control: KinematicControlLoop<SpatialModel>,
    params: ResolverParams<VehiclePose>,
    retuned: ResolverParams<VehiclePose>,
    time: f64,
    x: Vec<f64>,
    memory: Vec<f64>,
}

impl SpatialControllerModel {
    /// The control loop.
    pub fn control_loop(&self) -> &KinematicControlLoop<SpatialModel> {
        &self.control
    }

    fn command(&self, v: &Values) -> SpatialTaskSample {
        pilot_command(v, self.layout.cmd, self.control.model().task_rows())
    }
}

impl Model for SpatialControllerModel {
    fn time(&self) -> f64 {
        self.time
    }

    fn check_step(&self, target: f64) -> std::result::Result<(), String> {
        super::check_advance(self.time, target, super::COMM_STEP_MAX)
    }

    fn do_step(&mut self, values: &Values, target: f64) -> Result<()> {
        let nc = self.x.len();
        self.x.copy_from_slice(values.slice(self.layout.x, nc));
        let mut att = [self.x[3], self.x[4], self.x[5], self.x[6]];
        VehiclePose::normalize_quaternion(&mut att, "vehicle.qw")?;
        self.x[3..7].copy_from_slice(&att);
        let cmd = self.command(values);
        let h = target - self.time;
        self.control.tick(&self.x, &cmd, h, false)?;
        self.time = target;
        Ok(())
    }

    fn set_inputs(&mut self, _values: &Values) {
        // The inputs are read at each tick.
    }

    fn retune(&mut self, values: &Values) -> Result<()> {
        let (layout, control) = (&self.layout, &mut self.control);
        retune_resolver(
            &mut self.params,
            &mut self.retuned,
            |p| layout.resolver.read_gains(values, p),
            |p| control.resolver_mut().set_params(p),
        )
    }

    fn write_outputs(&mut self, v: &mut Values) -> Result<()> {
        let l = &self.layout;
        let c = &self.control;
        for (first, xs) in [(l.zeta_ref, c.zeta_d()), (l.x_ref, c.x_d())] {
            for (i, &x) in xs.iter().enumerate() {
                v.set(first + i as u32, x);
            }
        }
        let primed = c.has_reference();
        let d = c.diagnostics();
        let diag = [d.rho, d.task_scale, f64::from(d.saturated), d.task_residual];
        for (i, x) in diag.into_iter().enumerate() {
            v.set(l.diagnostics + i as u32, if primed { x } else { 0.0 });
        }
        let tool_len = if c.model().task_rows() == 6 { 7 } else { 3 };
        for i in 0..tool_len {
            let x = if primed { d.end_effector[i] } else { 0.0 };
            v.set(l.tool + i as u32, x);
        }
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        put_f64(out, self.time);
        let mut m = vec![0.0; self.control.memory_len()];
        // The buffer has the loop's length: this cannot fail.
        let _ = self.control.save_memory(&mut m);
        put_f64s(out, &m);
    }

    fn restore_state(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let mut r = StateReader::new(bytes);
        let time = r.finite("the controller's time")?;
        r.finite_into("the control loop's memory", &mut self.memory)?;
        r.finish()?;
        self.control
            .restore_memory(&self.memory)
            .map_err(|e| e.to_string())?;
        self.time = time;
        Ok(())
    }

    fn initialized_message(&self) -> String {
        let m = self.control.model();
        format!(
            "initialized: URVM spatial controller, {} joints, {} vehicle DOFs, scheme {}",
            m.n_joints(),
            m.n_vehicle(),
            self.params.scheme.name()
        )
    }

    fn events(&self, before: &Values, after: &Values, t: f64, log: &mut dyn FnMut(&str)) {
        let s = self.layout.diagnostics + 1;
        let (a, b) = (before.get(s), after.get(s));
        if a >= 1.0 && b < 1.0 {
            log(&format!(
                "t = {t}: the limit stage scales the task ({b:.6})"
            ));
        } else if a < 1.0 && a > 0.0 && b >= 1.0 {
            log(&format!("t = {t}: the task is kept whole again"));
        }
    }
}
