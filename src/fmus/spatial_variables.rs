//! The variable blocks the two spatial controller FMUs share
//! ([`super::spatial_controller`], [`super::spatial_torque_controller`]):
//! the resolver's parameters with the spatial model's texts, the measured
//! configuration `vehicle.x` ... `vehicle.qz`, `arm.q[1..l]` and the pilot's
//! command `cmd.*`.

use super::resolver_block::{ResolverBlock, ResolverTexts};
use super::whole_loop::{Q_BOUND, V_BOUND};
use crate::fmi::variables::{Values, Variable, VariableTable};
use crate::resolver::Scheme;
use crate::spatial::params::spatial_defaults;
use crate::spatial::task_model::configuration;
use crate::spatial::{Dof, JointKind, SpatialModel, SpatialTaskSample, VehiclePose};
use crate::task_model::TaskModel;

/// The names of the body twist's components `nu.*` (Fossen's).
pub(super) const NU_NAMES: [&str; 6] = ["u", "v", "w", "p", "q", "r"];
/// The names of the pose's coordinates `vehicle.*` (position, quaternion).
pub(super) const POSE_NAMES: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];

/// The unit of joint `i`'s position (or rate) of `model`.
pub(super) fn joint_unit(model: &SpatialModel, i: usize, rate: bool) -> &'static str {
    match (model.joints()[i].kind, rate) {
        (JointKind::Prismatic, false) => "m",
        (JointKind::Prismatic, true) => "m/s",
        (JointKind::Revolute, false) => "rad",
        (JointKind::Revolute, true) => "rad/s",
    }
}

/// Push the resolver block of `model` with the spatial defaults of
/// [`Scheme::DEFAULT`] as start values.
pub(super) fn push_resolver_block(t: &mut VariableTable, model: &SpatialModel) -> ResolverBlock {
    let u = model.n_vehicle();
    let defaults = spatial_defaults(model, Scheme::DEFAULT);
    let dofs: Vec<Dof> = model.dofs().iter().collect();
    let velocity_what = |i: usize| {
        if i < u {
            format!(
                "body velocity {} ({})",
                NU_NAMES[dofs[i].index()],
                dofs[i].name()
            )
        } else {
            format!("joint {} ({})", i - u + 1, model.joints()[i - u].name)
        }
    };
    ResolverBlock::push(
        t,
        &defaults,
        &ResolverTexts {
            winv: &|i| format!("Diagonal entry {} of W^-1 (Eq. 20), for the {}: larger values allow more of it", i + 1, velocity_what(i)),
            kp: &|i| format!("Primary-task gain K_p row {} (tool {}, Eq. 16)", i + 1, if i < 3 { "position" } else { "attitude" }),
            ks: &|i| format!("Secondary-task (station keeping, {}) gain K_s (Eq. 16)", dofs[i].name()),
            rho_unit: "1",
            rho_bar: "Activation threshold rho_bar of the shaping function k (Fig. 1) on rho of J_m,p (Sec. 5; units of the arm's reach to the power m); default the spatial case study's (Sec. 4's 1.3 scaled to the arm's best rho)",
            rho_bar_min: 1e-12,
        },
    )
}

/// Push the measured configuration (`vehicle.x` ... `vehicle.qz`,
/// `arm.q[1..l]`) and the pilot's command (`cmd.*`) inputs of `model`;
/// returns their first value references.
pub(super) fn push_measurement_and_command(
    t: &mut VariableTable,
    model: &SpatialModel,
) -> (u32, u32) {
    let (m, l) = (model.task_rows(), model.n_joints());
    // Start values: vehicle at the origin, level, joints mid-range, the
    // command at the tool there (at rest).
    let x0 = configuration(&VehiclePose::default(), &model.mid_range());
    let mut kin = model.kinematics();
    model.update(&mut kin, &x0);
    let mut ee = [0.0; 7];
    model.end_effector(&kin, &mut ee);
    let x = t.len() as u32;
    for (i, name) in POSE_NAMES.iter().enumerate() {
        let (unit, bound, what) = if i < 3 {
            (
                "m",
                Q_BOUND[0],
                format!("Measured vehicle position {name} (NED)"),
            )
        } else {
            ("1", 10.0, format!("Measured vehicle attitude quaternion {name} (body to NED, scalar first; normalised on entry, not zero)"))
        };
        t.push(
            Variable::real(format!("vehicle.{name}"), unit, what)
                .input(x0[i])
                .range(-bound, bound),
        );
    }
    for i in 0..l {
        t.push(
            Variable::real(
                format!("arm.q[{}]", i + 1),
                joint_unit(model, i, false),
                format!(
                    "Measured position of joint {} ({})",
                    i + 1,
                    model.joints()[i].name
                ),
            )
            .input(x0[7 + i])
            .range(-Q_BOUND[1], Q_BOUND[1]),
        );
    }
    let cmd = t.len() as u32;
    let mut cmds: Vec<(&str, &'static str, f64, f64, &str)> = vec![
        (
            "cmd.x",
            "m",
            ee[0],
            Q_BOUND[0],
            "Pilot's tool position command x (NED)",
        ),
        (
            "cmd.y",
            "m",
            ee[1],
            Q_BOUND[0],
            "Pilot's tool position command y (NED)",
        ),
        (
            "cmd.z",
            "m",
            ee[2],
            Q_BOUND[0],
            "Pilot's tool position command z (NED)",
        ),
        (
            "cmd.vx",
            "m/s",
            0.0,
            V_BOUND,
            "Pilot's tool velocity command x (NED)",
        ),
        (
            "cmd.vy",
            "m/s",
            0.0,
            V_BOUND,
            "Pilot's tool velocity command y (NED)",
        ),
        (
            "cmd.vz",
            "m/s",
            0.0,
            V_BOUND,
            "Pilot's tool velocity command z (NED)",
        ),
    ];
    if m == 6 {
        cmds.extend([
            ("cmd.qw", "1", ee[3], 10.0, "Pilot's tool attitude command, quaternion w (tool to NED; normalised on use, not zero)"),
            ("cmd.qx", "1", ee[4], 10.0, "Pilot's tool attitude command, quaternion x"),
            ("cmd.qy", "1", ee[5], 10.0, "Pilot's tool attitude command, quaternion y"),
            ("cmd.qz", "1", ee[6], 10.0, "Pilot's tool attitude command, quaternion z"),
            ("cmd.wx", "rad/s", 0.0, V_BOUND, "Pilot's tool angular velocity command x (NED)"),
            ("cmd.wy", "rad/s", 0.0, V_BOUND, "Pilot's tool angular velocity command y (NED)"),
            ("cmd.wz", "rad/s", 0.0, V_BOUND, "Pilot's tool angular velocity command z (NED)"),
        ]);
    }
    for (name, unit, start, bound, what) in cmds {
        t.push(
            Variable::real(name, unit, what)
                .input(start)
                .range(-bound, bound),
        );
    }
    (x, cmd)
}

/// The pilot's command of the values `v`, its block from `first` (as
/// [`push_measurement_and_command`] laid it out); the attitude and angular
/// velocity only for a pose task (`task_rows == 6`).
pub(super) fn pilot_command(v: &Values, first: u32, task_rows: usize) -> SpatialTaskSample {
    let mut s = SpatialTaskSample::position(v.block(first), v.block(first + 3));
    if task_rows == 6 {
        s.orientation = v.block(first + 6);
        s.angular_velocity = v.block(first + 10);
    }
    s
}
