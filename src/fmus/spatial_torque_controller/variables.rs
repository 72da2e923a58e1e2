//! The variable table of the torque-level spatial controller FMU (module
//! docs of [`super`]).

use crate::fmi::variables::{Variable, VariableTable};
use crate::spatial::control::{ComputedTorqueConfig, Gains, DEFAULT_KP, DEFAULT_KV};
use crate::spatial::{JointKind, SpatialModel};

use super::super::dynamic_parameters::COMPONENT_UNITS;
use super::super::scheme_variable;
use super::super::spatial_variables::{
    joint_unit, push_measurement_and_command, push_resolver_block, NU_NAMES,
};
use super::super::whole_loop::V_BOUND;
use super::{SpatialTorqueControllerLayout, ALLOCATIONS, N_DIAGNOSTICS};

/// What row `i` of `v = [nu; q']` is, for the gains' descriptions.
fn row_what(model: &SpatialModel, i: usize) -> String {
    match i {
        0..=2 => format!("vehicle position {} (NED)", ["north", "east", "down"][i]),
        3..=5 => format!(
            "vehicle attitude about body {} (SO(3) error)",
            ["x", "y", "z"][i - 3]
        ),
        _ => format!("joint {} ({})", i - 5, model.joints()[i - 6].name),
    }
}

/// The variable table of `model` with `n_thrusters` thrusters.
pub(super) fn table(
    model: &SpatialModel,
    n_thrusters: usize,
) -> std::result::Result<(VariableTable, SpatialTorqueControllerLayout), String> {
    let l = model.n_joints();
    let nv = 6 + l;
    let mut t = VariableTable::new();
    let scheme = t.push(scheme_variable());
    let resolver = push_resolver_block(&mut t, model);
    let allocation = t.push(
        Variable::choice(
            "allocation",
            ALLOCATIONS,
            "Thrust allocation of the body wrench: box-optimal (the exact box-constrained weighted least-squares optimum, the redundant directions used before any wrench is given up), common-scale (the weighted pseudoinverse scaled down as a whole to the limits), pseudoinverse (each thrust clamped)",
        )
        .param(0.0),
    );
    let defaults = ComputedTorqueConfig::default();
    debug_assert_eq!(
        defaults.gains,
        Gains::Uniform {
            kp: DEFAULT_KP,
            kv: DEFAULT_KV
        }
    );
    let gains = t.len() as u32;
    for (name, unit, start, what) in [
        ("Kp", "1/s2", DEFAULT_KP, "Position gain K_p (Eq. 22)"),
        ("Kv", "1/s", DEFAULT_KV, "Velocity gain K_v (Eq. 22)"),
    ] {
        for i in 0..nv {
            t.push(
                Variable::real(
                    format!("control.{name}[{}]", i + 1),
                    unit,
                    format!(
                        "{what} of row {} of v = [nu; q']: {}",
                        i + 1,
                        row_what(model, i)
                    ),
                )
                .param(start)
                .range(1e-12, 1e12),
            );
        }
    }
    let model_scale = t.len() as u32;
    let s = defaults.model_scale;
    for (name, start, lo, what) in [
        ("mass", s.mass, 1e-6, "Factor on every body's mass and inertia in the controller's estimate (model mismatch; 1: exact)"),
        ("added_mass", s.added_mass, 1e-6, "Factor on the vehicle's and links' added mass in the controller's estimate"),
        ("drag", s.drag, 0.0, "Factor on the vehicle's damping and the links' drag in the controller's estimate (0: none)"),
    ] {
        t.push(
            Variable::real(format!("model_scale.{name}"), "1", what)
                .param(start)
                .range(lo, 1e3),
        );
    }
    let clip_joints = t.push(
        Variable::boolean(
            "clip_joints",
            "Clip the joint efforts to the URDF's effort limits",
        )
        .param(f64::from(u8::from(defaults.clip_joints))),
    );
    let (x, cmd_first) = push_measurement_and_command(&mut t, model);
    // The plant's twist and joint-rate outputs, by their names.
    let v = t.len() as u32;
    for (i, n) in NU_NAMES.iter().enumerate() {
        let unit = if i < 3 { "m/s" } else { "rad/s" };
        t.push(
            Variable::real(
                format!("nu.{n}"),
                unit,
                format!(
                    "Measured body twist {n} ({{b}}): the spatial plant's output of the same name"
                ),
            )
            .input(0.0)
            .range(-V_BOUND, V_BOUND),
        );
    }
    for i in 0..l {
        t.push(
            Variable::real(
                format!("arm.dq[{}]", i + 1),
                joint_unit(model, i, true),
                format!(
                    "Measured rate of joint {} ({})",
                    i + 1,
                    model.joints()[i].name
                ),
            )
            .input(0.0)
            .range(-V_BOUND, V_BOUND),
        );
    }
    let outputs = t.len() as u32;
    for k in 0..n_thrusters {
        t.push(
            Variable::real(
                format!("thrust[{}]", k + 1),
                "N",
                format!("Thrust command of thruster {} of the last tick (within its limits except for the pseudoinverse): the spatial plant's input of the same name", k + 1),
            )
            .output(&[]),
        );
    }
    for (i, j) in model.joints().iter().enumerate() {
        let unit = match j.kind {
            JointKind::Prismatic => "N",
            JointKind::Revolute => "N.m",
        };
        t.push(
            Variable::real(
                format!("arm.tau[{}]", i + 1),
                unit,
                format!("Effort of joint {} ({}) of the last tick: the spatial plant's input of the same name", i + 1, j.name),
            )
            .output(&[]),
        );
    }
    let diagnostics: [(&str, &'static str, &str); N_DIAGNOSTICS] = [
        ("thrusters_saturated", "1", "Thrusters at a limit at the last tick"),
        ("joints_clipped", "1", "Joint efforts clipped at the last tick"),
        ("wrench_error", "1", "Largest |B f - tau_b| of the allocation at the last tick (N on the forces, N.m on the moments)"),
        ("tracking_error", "1", "Largest |e| of the configuration error against x_d at the last tick (m on the positions, rad on the angles)"),
        ("tool_error", "m", "Distance of the tool at the measured state from the pilot's commanded position at the last tick (NED)"),
        ("rho", "1", "Mobility index rho of J_m,p (Sec. 5) at x_d of the last tick"),
        ("task_scale", "1", "The limit stage's task scale of the last tick (1: the task kept whole)"),
    ];
    for (name, unit, what) in diagnostics {
        t.push(Variable::real(name, unit, what).output(&[]));
    }
    t.check(COMPONENT_UNITS)?;
    Ok((
        t,
        SpatialTorqueControllerLayout {
            n_joints: l,
            n_thrusters,
            scheme,
            resolver,
            allocation,
            gains,
            model_scale,
            clip_joints,
            x,
            v,
            cmd: cmd_first,
            outputs,
        },
    ))
}
