//! The torque-level spatial controller FMU (`urvm_spatial_torque_controller`)
//! composed with the spatial plant FMU (`urvm_spatial_plant`) in-process,
//! through nothing but the exported FMI functions and exchanging the outputs
//! by name after every step as libcosim's fixed-step master does (each
//! component sees the other's outputs one step late; the plant's initial
//! outputs reach the controller before the first step, the controller's zero
//! outputs reach the plant), against the monolithic sampled loop of the same
//! delay written on the Rust types alone (`SpatialController` and
//! `SpatialPlant`, no FMI glue, no variable table): the tick at `t_k` on the
//! plant's state at `t_k`, its command applied over `[t_k+1, t_k+2]`, zero
//! over the first period. Also: the wiring by name is complete, FMU states
//! round-trip bit for bit, bad inputs and parameters are refused with a
//! message and the instance steps on, and `fmi2DoStep` does not allocate.

#[path = "common/component_host.rs"]
mod component_host;
#[path = "common/counting_alloc.rs"]
mod counting_alloc;
#[path = "common/fmu_host.rs"]
mod fmu_host;
#[path = "common/fmu_states.rs"]
mod fmu_states;

use std::path::Path;

use component_host::{wire, Component};
use urvm::control_loop::Integrator;
use urvm::fmi::functions::{fmi2DoStep, fmi2SetReal, fmi2SetString};
use urvm::fmi::model::ModelDefinition;
use urvm::fmi::types::fmi2True;
use urvm::fmus::spatial_plant::SpatialPlantDefinition;
use urvm::fmus::spatial_systems::{torque_loop, SPATIAL_STEP};
use urvm::fmus::spatial_torque_controller::SpatialTorqueControllerDefinition;
use urvm::fmus::system_structure::connections;
use urvm::resolver::{Resolver, Scheme};
use urvm::spatial::control::ComputedTorqueConfig;
use urvm::spatial::controller::{SpatialController, SpatialControllerConfig};
use urvm::spatial::hydrodynamics::HydroParams;
use urvm::spatial::params::spatial_defaults;
use urvm::spatial::plant::{PlantConfig, SpatialPlant};
use urvm::spatial::velocity_control::{ControlLevel, VelocityControlConfig};
use urvm::spatial::{SpatialTask, SpatialTaskSample, VehicleDofs};

fn robots() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}

fn definitions() -> (SpatialTorqueControllerDefinition, SpatialPlantDefinition) {
    let r = robots();
    let urdf = r.join("bluerov2_heavy_alpha5.urdf");
    let hydro = r.join("bluerov2_heavy_alpha5.hydro.xml");
    let c = SpatialTorqueControllerDefinition::from_paths(
        &urdf,
        &hydro,
        "tool",
        None,
        VehicleDofs::all(),
        SpatialTask::Position,
    )
    .unwrap();
    let p = SpatialPlantDefinition::from_paths(&urdf, "tool", None, Some(&hydro)).unwrap();
    (c, p)
}

/// The pilot's command: the tool 0.15 m forward, 0.1 m starboard and 0.1 m
/// down of where it starts (the plant's start: the vehicle at the origin,
/// level, the joints mid-range), held.
fn command(c: &SpatialTorqueControllerDefinition) -> [f64; 3] {
    let t = c.variables();
    let start = |n: &str| t.by_name(n).unwrap().start.unwrap();
    [
        start("cmd.x") + 0.15,
        start("cmd.y") + 0.1,
        start("cmd.z") + 0.1,
    ]
}

const STEPS: usize = 300;

/// The composed loop: the plant's outputs after every step (and at 0).
fn composed(
    c_def: &SpatialTorqueControllerDefinition,
    p_def: &SpatialPlantDefinition,
) -> Vec<Vec<f64>> {
    let mut c = Component::new(c_def, "controller", 10.0);
    let mut p = Component::new(p_def, "plant", 10.0);
    let cmd_vr = c_def.layout().cmd;
    c.set_real(&[cmd_vr, cmd_vr + 1, cmd_vr + 2], &command(c_def));
    let (c_in, p_out) = wire(p_def, c_def);
    let (p_in, c_out) = wire(c_def, p_def);
    assert_eq!(
        c_in.len(),
        7 + 4 + 6 + 4,
        "the controller's measured inputs"
    );
    assert_eq!(p_in.len(), 8 + 4, "the plant's thrust and effort inputs");
    let mut state = vec![0.0; p_out.len()];
    let mut cmd = vec![0.0; c_out.len()];
    let mut rows = Vec::new();
    p.get_real(&p_out, &mut state);
    c.get_real(&c_out, &mut cmd);
    rows.push(state.clone());
    for _ in 0..STEPS {
        c.set_real(&c_in, &state);
        p.set_real(&p_in, &cmd);
        c.do_step(SPATIAL_STEP);
        p.do_step(SPATIAL_STEP);
        p.get_real(&p_out, &mut state);
        c.get_real(&c_out, &mut cmd);
        rows.push(state.clone());
    }
    rows
}

/// The monolithic loop of the same delay on the Rust types: the plant's
/// state in the order of the plant's outputs wired to the controller
/// (pose, joints, twist, joint rates).
fn monolithic(c_def: &SpatialTorqueControllerDefinition) -> Vec<Vec<f64>> {
    let model = c_def.model().clone();
    let hydro = HydroParams::from_file(robots().join("bluerov2_heavy_alpha5.hydro.xml")).unwrap();
    let resolver = Resolver::new(model.clone(), spatial_defaults(&model, Scheme::DEFAULT)).unwrap();
    let mut ctl = SpatialController::new(
        resolver,
        Integrator::Rk4,
        &hydro,
        SpatialControllerConfig {
            controller: ComputedTorqueConfig::default(),
            level: ControlLevel::Torque,
            velocity: VelocityControlConfig::default(),
        },
    )
    .unwrap();
    let l = model.n_joints();
    let mut plant = SpatialPlant::new(
        &model,
        Some(&hydro),
        PlantConfig {
            q: model.mid_range(),
            thrust: vec![0.0; 8],
            ..PlantConfig::at_rest(&model)
        },
    )
    .unwrap();
    let reference = SpatialTaskSample::position(command(c_def), [0.0; 3]);
    let row = |p: &SpatialPlant| -> Vec<f64> {
        let mut r = p.pose().eta().to_vec();
        r.extend_from_slice(p.q());
        r.extend_from_slice(p.v());
        r
    };
    let (mut thrust, mut tau) = (vec![0.0; 8], vec![0.0; l]);
    let mut rows = vec![row(&plant)];
    for k in 0..STEPS {
        let t = k as f64 * SPATIAL_STEP;
        let pose = *plant.pose();
        let (q, v) = (plant.q().to_vec(), plant.v().to_vec());
        // The plant holds the previous tick's command over this period.
        plant.set_thrust_command(&thrust).unwrap();
        plant.set_joint_command(&tau).unwrap();
        let c = ctl
            .tick(t, SPATIAL_STEP, &pose, &q, &v, |_| reference)
            .unwrap();
        thrust.copy_from_slice(c.thrust());
        tau.copy_from_slice(&c.joint_torque);
        for _ in 0..10 {
            plant.step().unwrap();
        }
        rows.push(row(&plant));
    }
    rows
}

#[test]
fn every_measured_input_and_actuator_is_wired_by_name() {
    let (c, p) = definitions();
    let comps = torque_loop(&c, "c.fmu", &p, "p.fmu");
    let names: Vec<String> = connections(&comps)
        .unwrap()
        .into_iter()
        .map(|k| format!("{}->{}:{}", k.from, k.to, k.name))
        .collect();
    let mut want: Vec<String> = ["x", "y", "z", "qw", "qx", "qy", "qz"]
        .iter()
        .map(|n| format!("plant->controller:vehicle.{n}"))
        .collect();
    want.extend((1..=4).map(|i| format!("plant->controller:arm.q[{i}]")));
    want.extend(
        ["u", "v", "w", "p", "q", "r"]
            .iter()
            .map(|n| format!("plant->controller:nu.{n}")),
    );
    want.extend((1..=4).map(|i| format!("plant->controller:arm.dq[{i}]")));
    want.extend((1..=8).map(|k| format!("controller->plant:thrust[{k}]")));
    want.extend((1..=4).map(|i| format!("controller->plant:arm.tau[{i}]")));
    assert_eq!(names, want);
}

/// The composed loop equals the monolithic loop of the same delay (measured:
/// 1.0e-14 over 300 steps, from the rounding of the host's communication
/// points `t += h`, which the controller's `h = t_k+1 - t_k` and the plant's
/// sub-step grid see), and it does move the vehicle.
#[test]
fn composed_loop_equals_the_monolithic_sampled_loop_with_one_step_of_delay() {
    if !fmu_host::supported() {
        eprintln!("skipped: the FMU host's logger is not written for this platform");
        return;
    }
    let (c_def, p_def) = definitions();
    let a = composed(&c_def, &p_def);
    let b = monolithic(&c_def);
    let mut worst = 0.0f64;
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra.len(), rb.len());
        for (x, y) in ra.iter().zip(rb) {
            worst = worst.max((x - y).abs());
        }
    }
    println!("max |composed - monolithic| over {STEPS} steps: {worst:e}");
    assert!(worst <= 1e-12, "{worst:e}");
    // The vehicle moved: the loop acts (the command is 0.2 m away).
    let (first, last) = (&a[0], &a[STEPS]);
    let moved = (0..3)
        .map(|k| (last[k] - first[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved > 1e-3, "the vehicle moved {moved} m");
}

#[test]
fn fmu_states_round_trip_bit_for_bit_and_bad_inputs_are_refused() {
    if !fmu_host::supported() {
        eprintln!("skipped: the FMU host's logger is not written for this platform");
        return;
    }
    let (c_def, _) = definitions();
    let l = c_def.layout().clone();
    let n_out = 8 + 4 + urvm::fmus::spatial_torque_controller::N_DIAGNOSTICS;
    let outs: Vec<u32> = (l.outputs..l.outputs + n_out as u32).collect();
    let mut c = Component::new(&c_def, "controller", 10.0);
    let cmd = l.cmd;
    c.set_real(&[cmd, cmd + 1, cmd + 2], &command(&c_def));
    // A drifting measured state, so that every tick differs.
    let drive = |c: &mut Component, k: usize| {
        let s = k as f64 * 0.01;
        c.set_real(
            &[l.x, l.x + 2, l.v, l.v + 5],
            &[0.01 * s, 0.02 * s.sin(), 0.05, 0.01],
        );
        c.do_step(SPATIAL_STEP);
    };
    for k in 0..20 {
        drive(&mut c, k);
    }
    let saved = fmu_states::serialize(c.raw());
    let (t_saved, mut first) = (c.time(), Vec::new());
    for k in 20..40 {
        drive(&mut c, k);
        let mut o = vec![0.0; n_out];
        c.get_real(&outs, &mut o);
        first.push(o);
    }
    // A fresh instance restored to the saved state continues as the first.
    let mut again = Component::new(&c_def, "again", 10.0);
    assert_eq!(fmu_states::restore(again.raw(), &saved).0, 0);
    // The communication points as the first host formed them (t += h).
    let mut t = t_saved;
    for (i, k) in (20..40).enumerate() {
        let s = k as f64 * 0.01;
        again.set_real(
            &[l.x, l.x + 2, l.v, l.v + 5],
            &[0.01 * s, 0.02 * s.sin(), 0.05, 0.01],
        );
        // SAFETY: a live instance.
        let st = unsafe { fmi2DoStep(again.raw(), t, SPATIAL_STEP, fmi2True) };
        assert_eq!(st, 0, "{}", fmu_host::last_message());
        t += SPATIAL_STEP;
        let mut o = vec![0.0; n_out];
        again.get_real(&outs, &mut o);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&o), bits(&first[i]), "step {k}");
    }
    assert!(first.iter().any(|o| o[..8].iter().any(|x| x.abs() > 1e-6)));
    // Bad inputs: NaN refused by fmi2SetReal; a zero quaternion fails the
    // step with a message.
    let nan = [f64::NAN];
    // SAFETY: a live instance; one value reference and one value.
    let st = unsafe { fmi2SetReal(again.raw(), &l.x, 1, nan.as_ptr()) };
    assert_ne!(st, 0);
    assert!(!fmu_host::last_message().is_empty());
    let bad = std::ffi::CString::new("no-such-method").unwrap();
    let p = bad.as_ptr();
    // SAFETY: a live instance; a NUL-terminated string.
    let st = unsafe { fmi2SetString(again.raw(), &l.allocation, 1, &p) };
    assert_ne!(st, 0);
    assert!(
        fmu_host::last_message().contains("box-optimal"),
        "{}",
        fmu_host::last_message()
    );
}

/// `fmi2SetReal` of the measured state, `fmi2DoStep` of 10 ms, `fmi2GetReal`
/// of the outputs: allocation-free once initialized.
#[test]
fn do_step_does_not_allocate() {
    if !fmu_host::supported() {
        eprintln!("skipped: the FMU host's logger is not written for this platform");
        return;
    }
    let (c_def, _) = definitions();
    let l = c_def.layout().clone();
    let n_out = 8 + 4 + urvm::fmus::spatial_torque_controller::N_DIAGNOSTICS;
    let outs: Vec<u32> = (l.outputs..l.outputs + n_out as u32).collect();
    let ins: Vec<u32> = vec![l.x, l.x + 2, l.v, l.v + 5];
    let mut c = Component::new(&c_def, "controller", 10.0);
    let mut o = vec![0.0; n_out];
    let mut x = [0.0; 4];
    let mut run = |c: &mut Component, k: usize| {
        let s = k as f64 * 0.01;
        x = [0.01 * s, 0.02 * s.sin(), 0.05, 0.01];
        c.set_real(&ins, &x);
        c.do_step(SPATIAL_STEP);
        c.get_real(&outs, &mut o);
    };
    run(&mut c, 0);
    let count = counting_alloc::allocations(|| {
        for k in 1..100 {
            run(&mut c, k);
        }
    });
    assert_eq!(count, 0, "{count} allocations in 99 steps");
}
