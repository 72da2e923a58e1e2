//! THE variable table of the FMU: every variable's name, value reference,
//! type, causality, variability, start value, range, unit and description.
//! `modelDescription.xml` is generated from it ([`crate::fmi::xml`]), the
//! getters and setters check against it, and the model reads its parameters
//! and writes its outputs through the value references of [`vr`].
//!
//! The start values are those of the paper's Sec. 4 case study, taken from the
//! library's own defaults ([`crate::case_study::CaseStudy`], [`UrvmModel::default`],
//! [`ResolverParams::paper`]), so that the FMU's defaults cannot drift from the
//! CLI's.
//!
//! The arm has a fixed `n = 3` links here ([`N_LINKS`]): FMI 2.0 has no
//! structural parameters, and the paper's case study is the 3-link ROPOS arm.
//! The trajectory has up to [`MAX_WAYPOINTS`] waypoints, of which
//! `trajectory.n_waypoints` are used.

use std::sync::OnceLock;

use crate::case_study::CaseStudy;
use crate::control::{DEFAULT_KC, DEFAULT_KV};
use crate::dynamics::DynamicsParams;
use crate::model::{UrvmModel, VEHICLE_DOF};
use crate::resolver::{ResolverParams, Scheme};
use crate::trajectory::Trajectory;

use super::state::MachineState;

/// Number of arm links of the FMU's URVM (fixed: FMI 2.0 has no structural
/// parameters).
pub const N_LINKS: usize = 3;
/// Number of generalised coordinates, `3 + N_LINKS`.
pub const N_DOF: usize = VEHICLE_DOF + N_LINKS;
/// Largest number of trajectory waypoints.
pub const MAX_WAYPOINTS: usize = 8;

/// The value references. Blocks are numbered with gaps so that variables can
/// be added (the dynamic model's) without renumbering the others.
pub mod vr {
    /// `scheme` (Enumeration `Scheme`).
    pub const SCHEME: u32 = 0;
    /// `external_reference` (Boolean).
    pub const EXTERNAL_REFERENCE: u32 = 1;
    /// `dt`, the internal step.
    pub const DT: u32 = 2;
    /// `dynamics` (Boolean): the Fig. 3 loop with the plant, or kinematics only.
    pub const DYNAMICS: u32 = 3;
    /// `control.zero_order_hold` (Boolean).
    pub const ZERO_ORDER_HOLD: u32 = 4;
    /// `geometry.r`.
    pub const R: u32 = 10;
    /// `geometry.l[1]`; `l[i]` is `LINK + i - 1`.
    pub const LINK: u32 = 11;
    /// `q0.vehicle.x`, first of the 6 initial coordinates.
    pub const Q0: u32 = 20;
    /// `resolver.Winv[1]`, first of the 6 weights.
    pub const WINV: u32 = 30;
    /// `resolver.Kp[1]`, `resolver.Kp[2]`.
    pub const KP: u32 = 40;
    /// `resolver.Ks[1]`..`resolver.Ks[3]`.
    pub const KS: u32 = 42;
    /// `resolver.lambda`.
    pub const LAMBDA: u32 = 45;
    /// `resolver.rho_bar`.
    pub const RHO_BAR: u32 = 46;
    /// `trajectory.n_waypoints` (Integer).
    pub const N_WAYPOINTS: u32 = 50;
    /// `trajectory.waypoint[1].x`; waypoint `i` is at `WAYPOINT + 2 (i - 1)`
    /// (x) and the next one (y).
    pub const WAYPOINT: u32 = 51;
    /// `trajectory.duration[1]`; segment `j` is `DURATION + j - 1`.
    pub const DURATION: u32 = 71;
    /// `control.Kc`, `control.Kv`: the computed-torque gains.
    pub const KC: u32 = 80;
    /// `control.Kv`.
    pub const KV: u32 = 81;
    /// `control.model_error`.
    pub const MODEL_ERROR: u32 = 82;
    /// `control.saturate` (Boolean).
    pub const SATURATE: u32 = 83;
    /// `plant.vehicle_mass`.
    pub const VEHICLE_MASS: u32 = 90;
    /// `plant.vehicle_yaw_inertia`.
    pub const VEHICLE_YAW_INERTIA: u32 = 91;
    /// `plant.fluid_density`.
    pub const FLUID_DENSITY: u32 = 92;
    /// `current.x`, `current.y`: the water current.
    pub const CURRENT: u32 = 95;
    /// `cmd.x`, `cmd.y`, `cmd.vx`, `cmd.vy`: the pilot's command.
    pub const CMD: u32 = 100;
    /// `ext.Fx`, `ext.Fy`, `ext.Mz`: external force and moment on the vehicle.
    pub const F_EXT: u32 = 110;
    /// `vehicle.x`, `vehicle.y`, `vehicle.yaw`, `arm.q[1..3]`: the state `q`.
    pub const Q: u32 = 200;
    /// `vehicle.dx_ref` .. `arm.dq_ref[3]`: the resolver's `q'` reference.
    pub const QDOT_REF: u32 = 210;
    /// `ee.x`, `ee.y`, `ee.alpha`.
    pub const EE: u32 = 220;
    /// `ee.x_ref`, `ee.y_ref`.
    pub const EE_REF: u32 = 223;
    /// `ee.error`.
    pub const EE_ERROR: u32 = 225;
    /// `rho`.
    pub const RHO: u32 = 230;
    /// `k`.
    pub const K: u32 = 231;
    /// `gamma`.
    pub const GAMMA: u32 = 232;
    /// `rho_dot`.
    pub const RHO_DOT: u32 = 233;
    /// `sigma_min`.
    pub const SIGMA_MIN: u32 = 234;
    /// `vehicle.dx` .. `arm.dq[3]`: the velocity `q'`.
    pub const QDOT: u32 = 240;
    /// `vehicle.x_ref` .. `arm.q_ref[3]`: the joint-space reference `q_d`.
    pub const Q_REF: u32 = 250;
    /// `tau_x`, `tau_y`, `tau_yaw`, `tau[1..3]`: the actuator commands.
    pub const TAU: u32 = 260;
    /// `error.vehicle.x` .. `error.arm.q[3]`: the tracking error `q_d - q`.
    pub const ERROR: u32 = 270;
}

/// The FMI type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// `Real`.
    Real,
    /// `Integer`.
    Integer,
    /// `Boolean`.
    Boolean,
    /// `Enumeration` of the declared type `Scheme`.
    Enumeration,
}

impl VarType {
    /// The element name in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::Enumeration => "Enumeration",
        }
    }
}

/// `causality`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// `parameter`.
    Parameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
}

impl Causality {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// `variability`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// `fixed`: set before the end of initialization only.
    Fixed,
    /// `tunable`: may also be set at communication points.
    Tunable,
    /// `continuous`.
    Continuous,
}

impl Variability {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Continuous => "continuous",
        }
    }
}

/// `initial`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// `exact`: the start value is the value.
    Exact,
    /// `calculated`: computed by the FMU (no start value).
    Calculated,
}

impl Initial {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Calculated => "calculated",
        }
    }
}

/// Which inputs an output depends on directly at a communication point (the
/// `dependencies` of `ModelStructure/Outputs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedthrough {
    /// A function of the state only: `dependencies=""`.
    None,
    /// Depends on the pilot's command `cmd.*` (through the reference).
    Command,
}

/// One variable of the FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name (structured naming convention).
    pub name: String,
    /// Value reference, unique over all types.
    pub vr: u32,
    /// Type.
    pub ty: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Start value (Integer, Boolean and Enumeration values are exact in `f64`;
    /// Boolean: 0 or 1). `None` for outputs.
    pub start: Option<f64>,
    /// Smallest legal value (inclusive).
    pub min: Option<f64>,
    /// Largest legal value (inclusive).
    pub max: Option<f64>,
    /// Unit (Real only), one of [`UNITS`].
    pub unit: Option<&'static str>,
    /// Description.
    pub description: String,
    /// For outputs: what they depend on directly.
    pub feedthrough: Feedthrough,
}

impl Variable {
    fn new(vr: u32, name: impl Into<String>, ty: VarType, description: impl Into<String>) -> Self {
        Variable {
            name: name.into(),
            vr,
            ty,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            start: None,
            min: None,
            max: None,
            unit: None,
            description: description.into(),
            feedthrough: Feedthrough::None,
        }
    }

    fn real(vr: u32, name: impl Into<String>, unit: &'static str, desc: impl Into<String>) -> Self {
        Variable {
            unit: Some(unit),
            ..Variable::new(vr, name, VarType::Real, desc)
        }
    }

    fn param(mut self, start: f64) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        self.start = Some(start);
        self
    }

    fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }

    fn input(mut self, start: f64) -> Self {
        self.causality = Causality::Input;
        self.variability = Variability::Continuous;
        self.start = Some(start);
        self
    }

    fn output(mut self, feedthrough: Feedthrough) -> Self {
        self.causality = Causality::Output;
        self.variability = Variability::Continuous;
        self.start = None;
        self.feedthrough = feedthrough;
        self
    }

    fn min(mut self, v: f64) -> Self {
        self.min = Some(v);
        self
    }

    fn range(mut self, lo: f64, hi: f64) -> Self {
        self.min = Some(lo);
        self.max = Some(hi);
        self
    }

    /// `initial`: `exact` for parameters, `calculated` for outputs, none for
    /// inputs (the standard does not allow it there).
    pub fn initial(&self) -> Option<Initial> {
        match self.causality {
            Causality::Parameter => Some(Initial::Exact),
            Causality::Output => Some(Initial::Calculated),
            Causality::Input => None,
        }
    }

    /// Whether the host may set the variable in `state` (FMI 2.0, Sec. 4.2.4):
    /// parameters and inputs before the end of initialization, then inputs and
    /// tunable parameters at communication points; outputs never. The error is
    /// the reason, for the log.
    pub fn settable_in(&self, state: MachineState) -> std::result::Result<(), String> {
        match (self.causality, state) {
            (Causality::Output, _) => {
                Err(format!("`{}` is an output, it cannot be set", self.name))
            }
            (_, MachineState::Instantiated | MachineState::InitializationMode) => Ok(()),
            (Causality::Input, MachineState::StepComplete) => Ok(()),
            (Causality::Parameter, MachineState::StepComplete)
                if self.variability == Variability::Tunable =>
            {
                Ok(())
            }
            (Causality::Parameter, MachineState::StepComplete) => Err(format!(
                "`{}` is a fixed parameter, it can only be set before fmi2ExitInitializationMode",
                self.name
            )),
            (_, s) => Err(format!(
                "`{}` cannot be set in state {}",
                self.name,
                s.name()
            )),
        }
    }

    /// Whether `v` is a legal value: finite, in `[min, max]`, and for the
    /// discrete types an exact integer (Boolean 0 or 1, Enumeration an item).
    pub fn check_value(&self, v: f64) -> std::result::Result<(), String> {
        if !v.is_finite() {
            return Err(format!("`{}` must be finite, got {v}", self.name));
        }
        if self.ty != VarType::Real && v.fract() != 0.0 {
            return Err(format!("`{}` must be an integer, got {v}", self.name));
        }
        match self.ty {
            VarType::Boolean if v != 0.0 && v != 1.0 => {
                return Err(format!("`{}` must be 0 or 1, got {v}", self.name));
            }
            VarType::Enumeration if Scheme::from_index(v as u32).is_none() || v < 0.0 => {
                return Err(format!(
                    "`{}` must be one of the items of Scheme (0..={}), got {v}",
                    self.name,
                    Scheme::ALL.len() - 1
                ));
            }
            _ => {}
        }
        if let Some(lo) = self.min {
            if v < lo {
                return Err(format!("`{}` = {v} is below its minimum {lo}", self.name));
            }
        }
        if let Some(hi) = self.max {
            if v > hi {
                return Err(format!("`{}` = {v} is above its maximum {hi}", self.name));
            }
        }
        Ok(())
    }
}

/// A unit of `UnitDefinitions`: its name and its exponents of the SI base units
/// `kg, m, s` and of `rad`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnitDef {
    /// Name, as used by the variables' `unit`.
    pub name: &'static str,
    /// Exponent of kg.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Exponent of rad.
    pub rad: i32,
}

const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> UnitDef {
    UnitDef {
        name,
        kg,
        m,
        s,
        rad,
    }
}

/// Every unit the variables use. `rho` has the unit of the arm's manipulability,
/// `sqrt(det(J_m,p J_m,p^T))` with the arm Jacobian in m/rad: m2. The weights
/// and `lambda` are the paper's pure numbers: "1".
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

/// The log categories of the FMU (`LogCategories`), with their descriptions.
/// Errors are always logged, whatever is enabled.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logEvents",
        "Model events: the shaping function k switching on and off, the reference source",
    ),
    ("logStatusWarning", "Calls that return fmi2Warning"),
    (
        "logStatusDiscard",
        "Calls that return fmi2Discard (status information that is not available)",
    ),
    (
        "logStatusError",
        "Calls that return fmi2Error (always logged, whatever the setting)",
    ),
    ("logCalls", "Every FMI function call with its arguments"),
];

/// The case-study defaults the table's start values come from.
struct Defaults {
    cs: CaseStudy,
    params: ResolverParams,
    plant: DynamicsParams,
    q0: Vec<f64>,
    waypoints: Vec<[f64; 2]>,
}

fn defaults() -> Defaults {
    // The FMU's start value of `scheme` stays `dexterous` until the FMI layer
    // switches it (the case study's default is now `dexterous-strict`).
    let cs = CaseStudy {
        scheme: Scheme::Dexterous,
        ..CaseStudy::default()
    };
    let model = UrvmModel::default();
    debug_assert_eq!(model.n_links(), N_LINKS);
    let q0 = model.paper_initial_state();
    let fk = model.forward_kinematics(&q0);
    let traj = Trajectory::paper([fk[0], fk[1]], cs.duration).expect("the paper's trajectory");
    Defaults {
        params: ResolverParams::paper(&model, cs.scheme),
        plant: DynamicsParams::for_model(&model),
        q0,
        waypoints: traj.waypoints().to_vec(),
        cs,
    }
}

/// Names of the coordinates of `q`, for the outputs (`vehicle.x`, ...).
pub fn coordinate_names() -> [String; N_DOF] {
    let mut n: [String; N_DOF] = Default::default();
    n[0] = "vehicle.x".into();
    n[1] = "vehicle.y".into();
    n[2] = "vehicle.yaw".into();
    for (i, s) in n[VEHICLE_DOF..].iter_mut().enumerate() {
        *s = format!("arm.q[{}]", i + 1);
    }
    n
}

fn build() -> Vec<Variable> {
    use Feedthrough as F;
    let d = defaults();
    let mut v = Vec::new();
    let scheme_list = Scheme::ALL
        .iter()
        .map(|s| s.name())
        .collect::<Vec<_>>()
        .join(", ");
    v.push(
        Variable::new(
            vr::SCHEME,
            "scheme",
            VarType::Enumeration,
            format!(
                "Redundancy-resolution scheme ({scheme_list}); the paper's Eq. 19 is dexterous"
            ),
        )
        .param(d.cs.scheme as u32 as f64),
    );
    v.push(
        Variable::new(
            vr::EXTERNAL_REFERENCE,
            "external_reference",
            VarType::Boolean,
            "true: the pilot's command inputs cmd.* drive the end-effector; false: the waypoint trajectory does",
        )
        .param(0.0),
    );
    v.push(
        Variable::real(
            vr::DT,
            "dt",
            "s",
            "Internal integration step (RK4); a longer communication step is subdivided, the last sub-step shortened to land on the communication point",
        )
        .param(d.cs.dt)
        .range(1e-6, 0.1),
    );
    v.push(
        Variable::new(
            vr::DYNAMICS,
            "dynamics",
            VarType::Boolean,
            "true: the loop of Fig. 3, the computed-torque controller (Eq. 22) driving the URVM plant (Eq. 21) along the resolver's reference; false: kinematics only (the state is the reference q_d)",
        )
        .param(1.0),
    );
    v.push(
        Variable::new(
            vr::ZERO_ORDER_HOLD,
            "control.zero_order_hold",
            VarType::Boolean,
            "true: Eq. 22 evaluated once per internal step and held (a digital controller); false: at every RK4 stage of the plant (the ideal continuous controller)",
        )
        .param(0.0),
    );
    let model = UrvmModel::default();
    v.push(
        Variable::real(
            vr::R,
            "geometry.r",
            "m",
            "Distance from the vehicle's centre of mass to the first joint, along the body x axis",
        )
        .param(model.r())
        .min(0.0),
    );
    for i in 0..N_LINKS {
        v.push(
            Variable::real(
                vr::LINK + i as u32,
                format!("geometry.l[{}]", i + 1),
                "m",
                format!("Length of arm link {}", i + 1),
            )
            .param(model.links()[i])
            .min(1e-6),
        );
    }
    let q_units = ["m", "m", "rad", "rad", "rad", "rad"];
    let q_what = [
        "vehicle x position (world frame)".to_string(),
        "vehicle y position (world frame)".to_string(),
        "vehicle yaw angle".to_string(),
        "joint 1 angle, relative to the vehicle".to_string(),
        "joint 2 angle, relative to link 1".to_string(),
        "joint 3 angle, relative to link 2".to_string(),
    ];
    let names = coordinate_names();
    for i in 0..N_DOF {
        v.push(
            Variable::real(
                vr::Q0 + i as u32,
                format!("q0.{}", names[i]),
                q_units[i],
                format!("Initial {}", q_what[i]),
            )
            .param(d.q0[i]),
        );
    }
    for (i, name) in names.iter().enumerate() {
        v.push(
            Variable::real(
                vr::WINV + i as u32,
                format!("resolver.Winv[{}]", i + 1),
                "1",
                format!(
                    "Diagonal entry {} of the inverse weighting matrix W^-1 (Eq. 20; order x_v, y_v, psi, q1, q2, q3); larger values allow more motion of {name}",
                    i + 1,
                ),
            )
            .param(d.params.winv[i])
            .min(1e-12),
        );
    }
    for i in 0..2 {
        let axis = ["x", "y"][i];
        v.push(
            Variable::real(
                vr::KP + i as u32,
                format!("resolver.Kp[{}]", i + 1),
                "1/s",
                format!("Primary-task (end-effector {axis}) error gain K_p (Eq. 16)"),
            )
            .param(d.params.kp[i])
            .tunable()
            .min(0.0),
        );
    }
    for i in 0..3 {
        let axis = ["x_v", "y_v", "psi"][i];
        v.push(
            Variable::real(
                vr::KS + i as u32,
                format!("resolver.Ks[{}]", i + 1),
                "1/s",
                format!("Secondary-task (station keeping, {axis}) error gain K_s (Eq. 16)"),
            )
            .param(d.params.ks[i])
            .tunable()
            .min(0.0),
        );
    }
    v.push(
        Variable::real(
            vr::LAMBDA,
            "resolver.lambda",
            "1",
            "Gain lambda of the mobility-index gradient (Eqs. 4, 19)",
        )
        .param(d.params.lambda)
        .tunable()
        .min(0.0),
    );
    v.push(
        Variable::real(
            vr::RHO_BAR,
            "resolver.rho_bar",
            "m2",
            "Activation threshold rho_bar of the shaping function k (Fig. 1): k = 0 above it, 1 below rho_bar/2; may be retuned during the run",
        )
        .param(d.params.rho_bar)
        .tunable()
        .min(1e-6),
    );
    v.push(
        Variable::new(
            vr::N_WAYPOINTS,
            "trajectory.n_waypoints",
            VarType::Integer,
            format!(
                "Number of waypoints used (1 to {MAX_WAYPOINTS}); segment j joins waypoint j to j+1 by a cubic with zero end velocities"
            ),
        )
        .param(d.waypoints.len() as f64)
        .range(1.0, MAX_WAYPOINTS as f64),
    );
    let goal = *d.waypoints.last().expect("two waypoints");
    for i in 0..MAX_WAYPOINTS {
        let p = d.waypoints.get(i).copied().unwrap_or(goal);
        for (a, axis) in ["x", "y"].iter().enumerate() {
            let what = if i == 0 {
                " (the case study starts at the end-effector position of q0)"
            } else {
                ""
            };
            v.push(
                Variable::real(
                    vr::WAYPOINT + 2 * i as u32 + a as u32,
                    format!("trajectory.waypoint[{}].{axis}", i + 1),
                    "m",
                    format!(
                        "End-effector waypoint {} {axis} coordinate (world frame){what}",
                        i + 1
                    ),
                )
                .param(p[a]),
            );
        }
    }
    for j in 0..MAX_WAYPOINTS - 1 {
        let t = if j == 0 { d.cs.duration } else { 5.0 };
        v.push(
            Variable::real(
                vr::DURATION + j as u32,
                format!("trajectory.duration[{}]", j + 1),
                "s",
                format!(
                    "Duration of trajectory segment {} (waypoint {} to {}); the last waypoint is held after the end",
                    j + 1,
                    j + 1,
                    j + 2
                ),
            )
            .param(t)
            .min(1e-3),
        );
    }
    v.push(
        Variable::real(
            vr::KC,
            "control.Kc",
            "1/s2",
            "Computed-torque position gain K_c (Eq. 22), every coordinate; the error obeys e'' + K_v e' + K_c e = 0 (Eq. 23)",
        )
        .param(DEFAULT_KC)
        .min(0.0),
    );
    v.push(
        Variable::real(
            vr::KV,
            "control.Kv",
            "1/s",
            "Computed-torque velocity gain K_v (Eq. 22), every coordinate",
        )
        .param(DEFAULT_KV)
        .min(0.0),
    );
    v.push(
        Variable::real(
            vr::MODEL_ERROR,
            "control.model_error",
            "1",
            "Relative error of the controller's model: its masses, added masses and drag are the plant's times (1 + model_error); 0 is the paper's exact model",
        )
        .param(0.0)
        .range(-0.9, 10.0),
    );
    v.push(
        Variable::new(
            vr::SATURATE,
            "control.saturate",
            VarType::Boolean,
            "Clip the actuator commands to the thruster and joint-torque limits",
        )
        .param(1.0),
    );
    v.push(
        Variable::real(
            vr::VEHICLE_MASS,
            "plant.vehicle_mass",
            "kg",
            "Vehicle mass in air (ROPOS class); its added mass and drag are kept",
        )
        .param(d.plant.vehicle.mass)
        .min(1.0),
    );
    v.push(
        Variable::real(
            vr::VEHICLE_YAW_INERTIA,
            "plant.vehicle_yaw_inertia",
            "kg.m2",
            "Vehicle moment of inertia about the vertical axis through its centre of mass",
        )
        .param(d.plant.vehicle.yaw_inertia)
        .min(1e-3),
    );
    v.push(
        Variable::real(
            vr::FLUID_DENSITY,
            "plant.fluid_density",
            "kg/m3",
            "Water density: scales the links' added mass, drag and buoyancy",
        )
        .param(d.plant.fluid_density)
        .min(0.0),
    );
    for (i, axis) in ["x", "y"].iter().enumerate() {
        v.push(
            Variable::real(
                vr::CURRENT + i as u32,
                format!("current.{axis}"),
                "m/s",
                format!("Water current, world {axis} (uniform, constant between communication points; the controller does not know it)"),
            )
            .param(0.0)
            .tunable(),
        );
    }
    let cmd = [
        ("cmd.x", "m", d.waypoints[0][0], "Pilot's end-effector position command x (world frame); used when external_reference = true"),
        ("cmd.y", "m", d.waypoints[0][1], "Pilot's end-effector position command y (world frame); used when external_reference = true"),
        ("cmd.vx", "m/s", 0.0, "Pilot's end-effector velocity command x; within a communication step the position command is extrapolated with it"),
        ("cmd.vy", "m/s", 0.0, "Pilot's end-effector velocity command y; within a communication step the position command is extrapolated with it"),
    ];
    for (i, (name, unit, start, desc)) in cmd.iter().enumerate() {
        v.push(Variable::real(vr::CMD + i as u32, *name, unit, *desc).input(*start));
    }
    let ext = [
        ("ext.Fx", "N", "External force on the vehicle at its centre of mass, world x (a tether, a push); acts on the plant (dynamics = true), ignored by the kinematics-only loop"),
        ("ext.Fy", "N", "External force on the vehicle at its centre of mass, world y; acts on the plant (dynamics = true)"),
        ("ext.Mz", "N.m", "External yaw moment on the vehicle; acts on the plant (dynamics = true)"),
    ];
    for (i, (name, unit, desc)) in ext.iter().enumerate() {
        v.push(Variable::real(vr::F_EXT + i as u32, *name, unit, *desc).input(0.0));
    }
    for i in 0..N_DOF {
        v.push(
            Variable::real(vr::Q + i as u32, names[i].clone(), q_units[i], {
                let w = &q_what[i];
                format!(
                    "{}{} of the plant (the reference q_d when dynamics = false)",
                    w[..1].to_uppercase(),
                    &w[1..]
                )
            })
            .output(F::None),
        );
    }
    let rate_names = [
        "vehicle.dx_ref",
        "vehicle.dy_ref",
        "vehicle.dyaw_ref",
        "arm.dq_ref[1]",
        "arm.dq_ref[2]",
        "arm.dq_ref[3]",
    ];
    let rate_units = ["m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s"];
    for i in 0..N_DOF {
        v.push(
            Variable::real(
                vr::QDOT_REF + i as u32,
                rate_names[i],
                rate_units[i],
                format!(
                    "Rate reference for {} from the redundancy resolution (Eq. 19 and the other schemes) at the current state",
                    names[i]
                ),
            )
            .output(F::Command),
        );
    }
    let outs = [
        (vr::EE, "ee.x", "m", "End-effector x position (world frame) of the URVM's state", F::None),
        (vr::EE + 1, "ee.y", "m", "End-effector y position (world frame) of the URVM's state", F::None),
        (vr::EE + 2, "ee.alpha", "rad", "End-effector orientation (world frame) of the URVM's state", F::None),
        (vr::EE_REF, "ee.x_ref", "m", "End-effector x reference (trajectory or pilot command)", F::Command),
        (vr::EE_REF + 1, "ee.y_ref", "m", "End-effector y reference (trajectory or pilot command)", F::Command),
        (vr::EE_ERROR, "ee.error", "m", "End-effector position error |x_p,d - x_p| of the URVM's state", F::Command),
        (vr::RHO, "rho", "m2", "Mobility index rho = sqrt(det(J_a J_a^T)) (Eq. 17) at the reference q_d", F::None),
        (vr::K, "k", "1", "Shaping function k(rho) (Fig. 1): 0 above rho_bar, 1 below rho_bar/2", F::None),
        (vr::GAMMA, "gamma", "1", "Switch gamma: 1 when rho is not increasing (Sec. 3.3; continuous for dexterous-strict)", F::Command),
        (vr::RHO_DOT, "rho_dot", "m2/s", "d rho/dt that decided gamma (finite difference over the last step; the predicted rate for dexterous-strict)", F::Command),
        (vr::SIGMA_MIN, "sigma_min", "1", "Smallest singular value of the collective Jacobian J_a", F::None),
    ];
    for (r, name, unit, desc, f) in outs {
        v.push(Variable::real(r, name, unit, desc).output(f));
    }
    let vel_names = [
        "vehicle.dx",
        "vehicle.dy",
        "vehicle.dyaw",
        "arm.dq[1]",
        "arm.dq[2]",
        "arm.dq[3]",
    ];
    for i in 0..N_DOF {
        v.push(
            Variable::real(
                vr::QDOT + i as u32,
                vel_names[i],
                rate_units[i],
                format!(
                    "Rate of {} (of the plant; the reference rate when dynamics = false)",
                    names[i]
                ),
            )
            .output(F::Command),
        );
    }
    let ref_names = [
        "vehicle.x_ref",
        "vehicle.y_ref",
        "vehicle.yaw_ref",
        "arm.q_ref[1]",
        "arm.q_ref[2]",
        "arm.q_ref[3]",
    ];
    for i in 0..N_DOF {
        v.push(
            Variable::real(
                vr::Q_REF + i as u32,
                ref_names[i],
                q_units[i],
                format!(
                    "Joint-space reference q_d for {} integrated from the redundancy resolution (Fig. 3, kinematic loop)",
                    names[i]
                ),
            )
            .output(F::None),
        );
    }
    let tau = [
        (
            "tau_x",
            "N",
            "Vehicle thrust, world x (Eq. 22; 0 when dynamics = false)",
        ),
        ("tau_y", "N", "Vehicle thrust, world y (Eq. 22)"),
        ("tau_yaw", "N.m", "Vehicle yaw moment (Eq. 22)"),
        ("tau[1]", "N.m", "Joint 1 torque (Eq. 22)"),
        ("tau[2]", "N.m", "Joint 2 torque (Eq. 22)"),
        ("tau[3]", "N.m", "Joint 3 torque (Eq. 22)"),
    ];
    for (i, (name, unit, desc)) in tau.iter().enumerate() {
        v.push(
            Variable::real(
                vr::TAU + i as u32,
                *name,
                unit,
                format!("{desc} of the last internal step, evaluated at its start; clipped to the actuator limits when control.saturate"),
            )
            .output(F::Command),
        );
    }
    for i in 0..N_DOF {
        v.push(
            Variable::real(
                vr::ERROR + i as u32,
                format!("error.{}", names[i]),
                q_units[i],
                format!(
                    "Tracking error q_d - q of {} (0 when dynamics = false)",
                    names[i]
                ),
            )
            .output(F::None),
        );
    }
    v
}

/// The table, with an index from value references to positions.
#[derive(Debug)]
pub struct VariableTable {
    vars: Vec<Variable>,
    index: Vec<Option<usize>>,
}

impl VariableTable {
    fn new(vars: Vec<Variable>) -> Self {
        let max_vr = vars.iter().map(|v| v.vr).max().unwrap_or(0) as usize;
        let mut index = vec![None; max_vr + 1];
        for (i, v) in vars.iter().enumerate() {
            assert!(
                index[v.vr as usize].is_none(),
                "duplicate value reference {}",
                v.vr
            );
            index[v.vr as usize] = Some(i);
        }
        VariableTable { vars, index }
    }

    /// The variables, in modelDescription.xml order.
    pub fn variables(&self) -> &[Variable] {
        &self.vars
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.vars.len()
    }

    /// Whether the table is empty (never).
    pub fn is_empty(&self) -> bool {
        self.vars.is_empty()
    }

    /// Position of the variable with value reference `vr`.
    pub fn position(&self, vr: u32) -> Option<usize> {
        self.index.get(vr as usize).copied().flatten()
    }

    /// The variable with value reference `vr`.
    pub fn get(&self, vr: u32) -> Option<&Variable> {
        self.position(vr).map(|i| &self.vars[i])
    }

    /// The variable named `name`.
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// The start values, as a value store.
    pub fn start_values(&self) -> Values {
        Values {
            v: self.vars.iter().map(|v| v.start.unwrap_or(0.0)).collect(),
        }
    }
}

/// The variable table (built once; immutable).
pub fn table() -> &'static VariableTable {
    static TABLE: OnceLock<VariableTable> = OnceLock::new();
    TABLE.get_or_init(|| VariableTable::new(build()))
}

/// The current value of every variable of one instance, in table order
/// (Integer, Boolean and Enumeration values held exactly as `f64`).
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    v: Vec<f64>,
}

impl Values {
    /// The value of the variable with value reference `vr` (a constant of
    /// [`vr`]; panics on an unknown one, which is a bug of the FMU).
    pub fn get(&self, vr: u32) -> f64 {
        self.v[table().position(vr).expect("known value reference")]
    }

    /// Boolean value of `vr`.
    pub fn flag(&self, vr: u32) -> bool {
        self.get(vr) != 0.0
    }

    /// `n` consecutive values from `vr`.
    pub fn block<const N: usize>(&self, vr: u32) -> [f64; N] {
        std::array::from_fn(|i| self.get(vr + i as u32))
    }

    /// Set the value of `vr` (a constant of [`vr`]).
    pub fn set(&mut self, vr: u32, x: f64) {
        let i = table().position(vr).expect("known value reference");
        self.v[i] = x;
    }

    /// Values in table order.
    pub fn as_slice(&self) -> &[f64] {
        &self.v
    }

    /// Values in table order, mutably.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.v
    }

    /// A store from values in table order (for deserialization); `None` if the
    /// length is not the table's.
    pub fn from_vec(v: Vec<f64>) -> Option<Values> {
        (v.len() == table().len()).then_some(Values { v })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_value_references_are_unique() {
        let t = table();
        let mut names: Vec<&str> = t.variables().iter().map(|v| v.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), t.len());
        for v in t.variables() {
            assert_eq!(t.get(v.vr).map(|x| &x.name), Some(&v.name));
        }
    }

    #[test]
    fn start_values_are_legal_and_units_declared() {
        for v in table().variables() {
            if let Some(s) = v.start {
                v.check_value(s).unwrap();
            }
            assert_eq!(
                v.start.is_none(),
                v.causality == Causality::Output,
                "{}",
                v.name
            );
            if let Some(u) = v.unit {
                assert!(UNITS.iter().any(|d| d.name == u), "{u}");
            }
            assert_eq!(v.unit.is_some(), v.ty == VarType::Real, "{}", v.name);
            assert!(!v.description.is_empty());
        }
    }

    #[test]
    fn defaults_are_the_case_study() {
        let s = table().start_values();
        assert_eq!(s.get(vr::SCHEME), Scheme::Dexterous as u32 as f64);
        assert_eq!(s.get(vr::DT), 1e-3);
        assert_eq!(s.block::<6>(vr::Q0)[3], std::f64::consts::FRAC_PI_3);
        assert_eq!(s.get(vr::WINV + 2), 1e-8);
        assert_eq!(s.get(vr::KS + 2), 100.0);
        assert_eq!(s.get(vr::RHO_BAR), 1.3);
        assert_eq!(s.get(vr::WAYPOINT + 2), 5.0);
        assert_eq!(s.get(vr::WAYPOINT + 3), 3.0 * 3f64.sqrt());
        assert_eq!(s.get(vr::DURATION), 10.0);
    }

    #[test]
    fn value_checks_refuse_nan_out_of_range_and_non_items() {
        let t = table();
        let r = t.get(vr::R).unwrap();
        assert!(r.check_value(f64::NAN).is_err());
        assert!(r.check_value(-1.0).is_err());
        assert!(r.check_value(0.0).is_ok());
        let s = t.get(vr::SCHEME).unwrap();
        assert!(s.check_value(5.0).is_ok());
        assert!(s.check_value(6.0).is_err());
        assert!(s.check_value(-1.0).is_err());
        assert!(t.get(vr::N_WAYPOINTS).unwrap().check_value(9.0).is_err());
        assert!(t
            .get(vr::EXTERNAL_REFERENCE)
            .unwrap()
            .check_value(2.0)
            .is_err());
    }

    #[test]
    fn settability_follows_causality_and_variability() {
        let t = table();
        let fixed = t.get(vr::R).unwrap();
        let tunable = t.get(vr::RHO_BAR).unwrap();
        let input = t.get(vr::CMD).unwrap();
        let output = t.get(vr::RHO).unwrap();
        use MachineState::*;
        assert!(fixed.settable_in(Instantiated).is_ok());
        assert!(fixed.settable_in(InitializationMode).is_ok());
        assert!(fixed.settable_in(StepComplete).is_err());
        assert!(tunable.settable_in(StepComplete).is_ok());
        assert!(input.settable_in(StepComplete).is_ok());
        assert!(output.settable_in(InitializationMode).is_err());
        assert!(input.settable_in(Terminated).is_err());
    }
}
