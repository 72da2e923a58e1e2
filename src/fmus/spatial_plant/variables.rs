//! The variable table of the spatial plant FMU (module docs of [`super`]):
//! the modes, the initial state, the hydrodynamic parameters
//! ([`super::hydro_block`]), the inputs and the outputs.

use crate::fmi::variables::{Variable, VariableTable};
use crate::spatial::hydrodynamics::HydroParams;
use crate::spatial::{JointKind, SpatialModel};

use super::super::dynamic_parameters::COMPONENT_UNITS;
use super::super::spatial_variables::{NU_NAMES, POSE_NAMES};
use super::super::whole_loop::{F_BOUND, Q_BOUND, V_BOUND};
use super::{HydroBlock, SpatialPlantLayout, JOINT_MODES, THRUST_MODES};

const WRENCH_NAMES: [&str; 6] = ["X", "Y", "Z", "K", "M", "N"];
const EULER_NAMES: [&str; 3] = ["roll", "pitch", "yaw"];
const ENERGY_NAMES: [(&str, &str); 4] = [
    (
        "kinetic",
        "Kinetic energy T of the bodies and the added fluid (velocities relative to still water)",
    ),
    ("potential", "Potential energy V of gravity"),
    (
        "fluid_work",
        "Work of the fluid wrenches (buoyancy included) since the start",
    ),
    (
        "actuator_work",
        "Work of the thrusters (or the body wrench) and of torque-driven joints since the start",
    ),
];

/// The variable table of `model` with the parameter file `hydro`.
pub(super) fn table(
    model: &SpatialModel,
    hydro: Option<&HydroParams>,
) -> std::result::Result<(VariableTable, SpatialPlantLayout), String> {
    let nj = model.n_joints();
    let n_thr = hydro
        .and_then(|h| h.thrusters.as_ref())
        .map_or(0, |t| t.len());
    let mut t = VariableTable::new();
    let dt = t.push(
        Variable::real(
            "dt",
            "s",
            "RK4 sub-step; a longer communication step is subdivided, the last sub-step shortened to land on the communication point",
        )
        .param(crate::spatial::plant::DEFAULT_DT)
        .range(1e-7, 1.0),
    );
    let joint_mode = t.push(
        Variable::choice(
            "joint_mode",
            JOINT_MODES,
            "The arm's input: torque (arm.tau, clamped to the URDF effort limits) or velocity (an ideal servo following arm.dq_ref, clamped to the URDF velocity limits)",
        )
        .param(0.0),
    );
    let thrust_mode = t.push(
        Variable::choice(
            "thrust_mode",
            THRUST_MODES,
            "The base's input: thrusters (the commands thrust[k]) or wrench (the body wrench tau.X ... tau.N; thrusters idle)",
        )
        .param(0.0),
    );
    let arm_hydrodynamics = t.push(
        Variable::boolean(
            "arm_hydrodynamics",
            "Keep the links' added mass and drag (false: their buoyancy only)",
        )
        .param(1.0),
    );
    let init = push_initial_state(&mut t, model);
    let hydro_block = hydro.map(|h| HydroBlock::push(&mut t, h));
    let layout = inputs_and_outputs(
        &mut t,
        model,
        n_thr,
        SpatialPlantLayout {
            n_joints: nj,
            n_thrusters: n_thr,
            dt,
            joint_mode,
            thrust_mode,
            arm_hydrodynamics,
            init,
            hydro: hydro_block,
            thrust: 0,
            wrench: 0,
            tau: 0,
            dq_ref: 0,
            current: 0,
            pose: 0,
            nu: 0,
            q: 0,
            tool: 0,
            force: 0,
            energy: 0,
        },
    );
    t.check(COMPONENT_UNITS)?;
    Ok((t, layout))
}

/// Push `init.x/y/z`, `init.roll/pitch/yaw`, `init.u` ... `init.r`,
/// `init.q[1..l]` (default mid-range) and `init.dq[1..l]`; returns the first
/// value reference.
fn push_initial_state(t: &mut VariableTable, model: &SpatialModel) -> u32 {
    let init = t.len() as u32;
    let pose_init = [
        ("x", "m", "north"),
        ("y", "m", "east"),
        ("z", "m", "down"),
        ("roll", "rad", "roll (zyx Euler)"),
        ("pitch", "rad", "pitch (zyx Euler)"),
        ("yaw", "rad", "yaw (zyx Euler)"),
    ];
    for (i, (name, unit, what)) in pose_init.into_iter().enumerate() {
        t.push(
            Variable::real(
                format!("init.{name}"),
                unit,
                format!("Initial vehicle {what} (NED)"),
            )
            .param(0.0)
            .range(-Q_BOUND[usize::from(i >= 3)], Q_BOUND[usize::from(i >= 3)]),
        );
    }
    for (i, n) in NU_NAMES.iter().enumerate() {
        let unit = if i < 3 { "m/s" } else { "rad/s" };
        t.push(
            Variable::real(
                format!("init.{n}"),
                unit,
                format!("Initial body twist {n} ({{b}})"),
            )
            .param(0.0)
            .range(-V_BOUND, V_BOUND),
        );
    }
    let mid = model.mid_range();
    for (rate, what) in [(false, "position"), (true, "rate")] {
        for (i, j) in model.joints().iter().enumerate() {
            let name = format!("init.{}[{}]", if rate { "dq" } else { "q" }, i + 1);
            t.push(
                Variable::real(name, joint_unit(j.kind, rate), format!("Initial {what} of joint {} ({}); default mid-range, the spatial controller's start", i + 1, j.name))
                    .param(if rate { 0.0 } else { mid[i] })
                    .range(-Q_BOUND[1], Q_BOUND[1]),
            );
        }
    }
    init
}

/// Push the inputs and outputs, filling their value references in `l`.
fn inputs_and_outputs(
    t: &mut VariableTable,
    model: &SpatialModel,
    n_thr: usize,
    mut l: SpatialPlantLayout,
) -> SpatialPlantLayout {
    let joints = model.joints();
    l.thrust = t.len() as u32;
    for k in 0..n_thr {
        t.push(
            Variable::real(format!("thrust[{}]", k + 1), "N", format!("Thrust command of thruster {} (thrust_mode = thrusters; clamped to the limits)", k + 1))
                .input(0.0)
                .range(-F_BOUND, F_BOUND),
        );
    }
    l.wrench = t.len() as u32;
    for (i, n) in WRENCH_NAMES.iter().enumerate() {
        let unit = if i < 3 { "N" } else { "N.m" };
        t.push(
            Variable::real(format!("tau.{n}"), unit, format!("Body wrench {n} on the vehicle about its body origin ({{b}}; thrust_mode = wrench)"))
                .input(0.0)
                .range(-F_BOUND, F_BOUND),
        );
    }
    l.tau = t.len() as u32;
    for (i, j) in joints.iter().enumerate() {
        t.push(
            Variable::real(format!("arm.tau[{}]", i + 1), effort_unit(j.kind), format!("Effort of joint {} ({}; joint_mode = torque; clamped to the URDF effort limit)", i + 1, j.name))
                .input(0.0)
                .range(-F_BOUND, F_BOUND),
        );
    }
    l.dq_ref = t.len() as u32;
    for (i, j) in joints.iter().enumerate() {
        t.push(
            Variable::real(format!("arm.dq_ref[{}]", i + 1), joint_unit(j.kind, true), format!("Commanded rate of joint {} ({}; joint_mode = velocity; clamped to the URDF velocity limit): the spatial controller's output of the same name", i + 1, j.name))
                .input(0.0)
                .range(-V_BOUND, V_BOUND),
        );
    }
    l.current = t.len() as u32;
    for a in ["x", "y", "z"] {
        t.push(
            Variable::real(format!("current.{a}"), "m/s", format!("Ocean current {a} (NED, uniform; held over the communication step; no effect in vacuum)"))
                .input(0.0)
                .range(-V_BOUND, V_BOUND),
        );
    }
    l.pose = t.len() as u32;
    for (i, n) in POSE_NAMES.iter().enumerate() {
        let unit = if i < 3 { "m" } else { "1" };
        t.push(Variable::real(format!("vehicle.{n}"), unit, format!("Vehicle pose {n} (NED; unit quaternion, body to NED, scalar first): the spatial controller's measured input of the same name")).output(&[]));
    }
    for n in EULER_NAMES {
        t.push(
            Variable::real(
                format!("vehicle.{n}"),
                "rad",
                format!("Vehicle {n} (zyx Euler angles of the quaternion)"),
            )
            .output(&[]),
        );
    }
    l.nu = t.len() as u32;
    for (i, n) in NU_NAMES.iter().enumerate() {
        let unit = if i < 3 { "m/s" } else { "rad/s" };
        t.push(
            Variable::real(format!("nu.{n}"), unit, format!("Body twist {n} ({{b}})")).output(&[]),
        );
    }
    l.q = t.len() as u32;
    for (rate, what) in [(false, "Position"), (true, "Rate")] {
        for (i, j) in joints.iter().enumerate() {
            let name = format!("arm.{}[{}]", if rate { "dq" } else { "q" }, i + 1);
            t.push(
                Variable::real(
                    name,
                    joint_unit(j.kind, rate),
                    format!("{what} of joint {} ({})", i + 1, j.name),
                )
                .output(&[]),
            );
        }
    }
    l.tool = t.len() as u32;
    for (i, n) in POSE_NAMES.iter().enumerate() {
        let unit = if i < 3 { "m" } else { "1" };
        t.push(
            Variable::real(
                format!("tool.{n}"),
                unit,
                format!("Tool pose {n} (NED; tool to NED)"),
            )
            .output(&[]),
        );
    }
    l.force = t.len() as u32;
    for k in 0..n_thr {
        t.push(
            Variable::real(
                format!("thruster.force[{}]", k + 1),
                "N",
                format!("Thrust acting of thruster {} (clamped, lagged)", k + 1),
            )
            .output(&[]),
        );
    }
    l.energy = t.len() as u32;
    for (n, what) in ENERGY_NAMES {
        t.push(Variable::real(format!("energy.{n}"), "J", what).output(&[]));
    }
    l
}

fn joint_unit(kind: JointKind, rate: bool) -> &'static str {
    match (kind, rate) {
        (JointKind::Prismatic, false) => "m",
        (JointKind::Prismatic, true) => "m/s",
        (JointKind::Revolute, false) => "rad",
        (JointKind::Revolute, true) => "rad/s",
    }
}

fn effort_unit(kind: JointKind) -> &'static str {
    match kind {
        JointKind::Prismatic => "N",
        JointKind::Revolute => "N.m",
    }
}
