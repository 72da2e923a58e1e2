//! The kinematic-level control loop (`KinematicControlLoop<M>`): on the planar
//! model it is the reference half of `ControlLoop` bit for bit; on the spatial
//! model its integrated reference is `x_d + h T(x_d) zeta_d` normalised, its
//! velocity reference the resolver's rate at `x_d`, a refused tick changes
//! nothing, and its memory continues a run bit for bit and refuses corrupt
//! buffers.

use urvm::control_loop::{KinematicControlLoop, ReferenceSource};
use urvm::planar::control::{ComputedTorque, ComputedTorqueConfig};
use urvm::planar::control_loop::ControlLoopConfig;
use urvm::planar::dynamics::DynamicsParams;
use urvm::planar::TaskSample;
use urvm::spatial::params::spatial_defaults;
use urvm::spatial::task_model::configuration;
use urvm::spatial::{ArmSpec, SpatialModel, SpatialTask, SpatialTaskSample, VehiclePose};
use urvm::task_model::TaskModel;
use urvm::{ControlLoop, Integrator, PlanarModel, Resolver, ResolverParams, Scheme, Trajectory};

const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/robots/bluerov2_heavy_alpha5.urdf"
);
const DT: f64 = 0.01;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn spatial(task: SpatialTask, scheme: Scheme) -> KinematicControlLoop<SpatialModel> {
    let m = SpatialModel::from_urdf_file(REFERENCE, &ArmSpec::new("tool"))
        .unwrap()
        .with_task(task);
    let p = spatial_defaults(&m, scheme);
    KinematicControlLoop::new(
        Resolver::new(m, p).unwrap(),
        ReferenceSource::Integrated,
        Integrator::Euler,
    )
}

/// The start configuration (vehicle tilted and yawed, joints mid-range) and
/// a command that moves the tool by 0.5 m over 5 s along a line.
fn start(m: &SpatialModel) -> Vec<f64> {
    let pose = VehiclePose::from_euler([0.3, -0.2, 1.0].into(), 0.05, -0.03, 0.4);
    configuration(&pose, &m.mid_range())
}

fn command(p0: [f64; 3], t: f64) -> SpatialTaskSample {
    let dir = [0.06, -0.05, 0.03];
    let s = t.min(5.0);
    let v = if t < 5.0 { dir } else { [0.0; 3] };
    let mut c = SpatialTaskSample::position(std::array::from_fn(|i| p0[i] + s * dir[i]), v);
    c.orientation = [0.9, 0.1, -0.2, 0.3];
    c
}

fn tool_position(l: &KinematicControlLoop<SpatialModel>, x: &[f64]) -> [f64; 3] {
    let m = l.model();
    let mut k = m.kinematics();
    m.update(&mut k, x);
    let mut ee = [0.0; 7];
    m.end_effector(&k, &mut ee);
    [ee[0], ee[1], ee[2]]
}

#[test]
fn planar_ticks_are_the_control_loops_reference_bit_for_bit() {
    for scheme in Scheme::ALL {
        let model = PlanarModel::default();
        let params = DynamicsParams::for_model(&model);
        let rp = ResolverParams::paper(&model, scheme);
        let law = ComputedTorque::new(&model, &params, ComputedTorqueConfig::default()).unwrap();
        let mut full = ControlLoop::new(
            Resolver::new(model.clone(), rp.clone()).unwrap(),
            law,
            ControlLoopConfig::default(),
        )
        .unwrap();
        let mut kin = KinematicControlLoop::new(
            Resolver::new(model.clone(), rp).unwrap(),
            ReferenceSource::Integrated,
            Integrator::Euler,
        );
        let mut q = model.paper_initial_state();
        let fk = model.forward_kinematics(&q);
        let traj = Trajectory::paper([fk[0], fk[1]], 10.0).unwrap();
        let qd = vec![0.0; q.len()];
        for k in 0..400 {
            let s = traj.sample(k as f64 * 1e-3);
            let cmd = TaskSample {
                acceleration: [0.0; 2],
                ..s
            };
            let reset = k == 150;
            let a = full.tick(&q, &qd, &cmd, 1e-3, reset).unwrap();
            let b = kin.tick(&q, &cmd, 1e-3, reset).unwrap();
            assert_eq!(
                format!("{:?}", a.diagnostics),
                format!("{b:?}"),
                "{scheme} tick {k}"
            );
            assert_eq!(bits(full.q_d()), bits(kin.x_d()), "{scheme} tick {k}");
            assert_eq!(bits(full.qd_d()), bits(kin.zeta_d()), "{scheme} tick {k}");
            assert_eq!(
                bits(full.integrated_reference()),
                bits(kin.integrated_reference())
            );
            // A measured state that lags the reference.
            for (qi, ri) in q.iter_mut().zip(kin.x_d()) {
                *qi = 0.5 * (*qi + ri);
            }
        }
    }
}

#[test]
fn spatial_tick_integrates_fossens_map_and_rates_are_the_resolvers() {
    for task in [SpatialTask::Position, SpatialTask::Pose] {
        for scheme in Scheme::ALL {
            let mut l = spatial(task, scheme);
            let x0 = start(l.model());
            let p0 = tool_position(&l, &x0);
            let mut probe = l.resolver().clone();
            let (nc, n) = (l.n_coords(), l.n_dof());
            assert_eq!((nc, n), (7 + 4, 6 + 4));
            for k in 0..100 {
                let cmd = command(p0, k as f64 * DT);
                let xd = l.integrated_reference().to_vec();
                let d = l.tick(&x0, &cmd, DT, false).unwrap();
                // zeta_d(t_k) is the resolver's rate at x_d(t_k).
                let x_k = if k == 0 { x0.clone() } else { xd };
                assert_eq!(bits(l.x_d()), bits(&x_k));
                let mut zeta = vec![0.0; n];
                probe.begin_step(&x_k, DT).unwrap();
                let d2 = probe.rates(&x_k, &cmd, &mut zeta).unwrap();
                assert_eq!(bits(l.zeta_d()), bits(&zeta), "{scheme} {task:?} {k}");
                assert_eq!(format!("{d:?}"), format!("{d2:?}"));
                // x_d(t_k+1) = normalize(x_d + h T(x_d) zeta_d).
                let mut xdot = vec![0.0; nc];
                l.model().coordinate_rate(&x_k, &zeta, &mut xdot);
                let mut x1: Vec<f64> = x_k.iter().zip(&xdot).map(|(a, b)| a + DT * b).collect();
                l.model().normalize(&mut x1);
                assert_eq!(bits(l.integrated_reference()), bits(&x1));
                let qn: f64 = x1[3..7].iter().map(|v| v * v).sum();
                assert!((qn - 1.0).abs() < 1e-14);
            }
            // The reference follows the command (position error small).
            let e = l.diagnostics().ep;
            let err = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
            // Eq. 10 keeps station where it conflicts with the 3-D position
            // task (its end-effector error grows with the conflict); every
            // other scheme tracks the ramp to micrometres.
            let tol = if scheme == Scheme::TaskPriority {
                0.05
            } else {
                5e-5
            };
            assert!(err < tol, "{scheme} {task:?}: |e_p| = {err}");
            assert_eq!(l.diagnostics().task_scale, 1.0);
        }
    }
}

#[test]
fn a_refused_tick_changes_nothing_and_memory_continues_bit_for_bit() {
    let mut l = spatial(SpatialTask::Pose, Scheme::DexterousStrict);
    let x0 = start(l.model());
    let p0 = tool_position(&l, &x0);
    let len = l.memory_len();
    assert_eq!(len, 3 + 2 * 11 + 10 + 30 + 13 + 14);
    let mut saved = vec![0.0; len];
    for k in 0..30 {
        l.tick(&x0, &command(p0, k as f64 * DT), DT, false).unwrap();
    }
    l.save_memory(&mut saved).unwrap();
    // Refused ticks: NaN configuration, zero quaternion, bad h, NaN command,
    // zero command quaternion, wrong length.
    let mut bad_x = x0.clone();
    bad_x[8] = f64::NAN;
    let mut zero_q = x0.clone();
    zero_q[3..7].fill(0.0);
    let mut nan_cmd = command(p0, 0.3);
    nan_cmd.velocity[1] = f64::INFINITY;
    let mut zero_att = command(p0, 0.3);
    zero_att.orientation = [0.0; 4];
    let good = command(p0, 0.3);
    assert!(l.tick(&bad_x, &good, DT, false).is_err());
    assert!(l.tick(&zero_q, &good, DT, false).is_err());
    assert!(l.tick(&x0, &good, 0.0, false).is_err());
    assert!(l.tick(&x0, &good, f64::NAN, false).is_err());
    assert!(l.tick(&x0, &nan_cmd, DT, false).is_err());
    assert!(l.tick(&x0, &zero_att, DT, false).is_err());
    assert!(l.tick(&x0[..10], &good, DT, false).is_err());
    let mut after = vec![0.0; len];
    l.save_memory(&mut after).unwrap();
    assert_eq!(
        bits(&saved),
        bits(&after),
        "a refused tick changed the loop"
    );

    // Continue 40 ticks, restore, continue again: the same bits.
    let run = |l: &mut KinematicControlLoop<SpatialModel>| {
        let mut out = Vec::new();
        for k in 30..70 {
            l.tick(&x0, &command(p0, k as f64 * DT), DT, k == 50)
                .unwrap();
            out.extend(bits(l.x_d()));
            out.extend(bits(l.zeta_d()));
        }
        out
    };
    let first = run(&mut l);
    let mut end = vec![0.0; len];
    l.save_memory(&mut end).unwrap();
    l.restore_memory(&saved).unwrap();
    assert_eq!(first, run(&mut l));
    let mut end2 = vec![0.0; len];
    l.save_memory(&mut end2).unwrap();
    assert_eq!(bits(&end), bits(&end2));

    // A fresh loop restored from the buffer continues the same way.
    let mut fresh = spatial(SpatialTask::Pose, Scheme::DexterousStrict);
    fresh.restore_memory(&saved).unwrap();
    assert_eq!(first, run(&mut fresh));

    // Corrupt buffers are refused and change nothing.
    let before = {
        let mut b = vec![0.0; len];
        l.save_memory(&mut b).unwrap();
        b
    };
    let mut cases: Vec<(usize, f64)> = vec![
        (0, 1.0),            // tag
        (1, 0.5),            // primed flag
        (2, f64::NAN),       // state
        (2 + 3, 0.0),        // state quaternion scalar -> zero quaternion with the rest
        (2 + 22 + 10, -1.0), // h
    ];
    let diag = 2 + 22 + 10 + 1;
    cases.push((diag + 28, 3.5)); // saturated count not an integer
    cases.push((diag + 24, 2.0)); // conflict flag
    cases.push((diag + 29, -1.0)); // task residual negative
    for (i, v) in cases {
        let mut b = saved.clone();
        b[i] = v;
        if i == 2 + 3 {
            b[2 + 3..2 + 7].fill(0.0);
        }
        assert!(l.restore_memory(&b).is_err(), "entry {i} = {v} accepted");
    }
    let mut b = saved.clone();
    assert!(l.restore_memory(&b[..len - 1]).is_err());
    // A non-unit station quaternion in the previous pose.
    let pose = diag + 30 + 2 + 1;
    b[pose + 3] *= 2.0;
    assert!(l.restore_memory(&b).is_err());
    let mut now = vec![0.0; len];
    l.save_memory(&mut now).unwrap();
    assert_eq!(bits(&before), bits(&now));
}

#[test]
fn measured_source_starts_every_tick_at_the_measurement() {
    let m = SpatialModel::from_urdf_file(REFERENCE, &ArmSpec::new("tool")).unwrap();
    let p = spatial_defaults(&m, Scheme::TaskPriority);
    let mut l = KinematicControlLoop::new(
        Resolver::new(m, p).unwrap(),
        ReferenceSource::Measured,
        Integrator::Euler,
    );
    let x0 = start(l.model());
    let p0 = tool_position(&l, &x0);
    for k in 0..5 {
        l.tick(&x0, &command(p0, k as f64 * DT), DT, false).unwrap();
        assert_eq!(bits(l.x_d()), bits(&x0));
    }
    l.reset();
    assert!(!l.has_reference());
    assert!(l.zeta_d().iter().all(|v| *v == 0.0));
}

/// A memory the loop accepts is one it saves again bit for bit: each entry
/// changed to another finite value is refused or kept, never read and
/// dropped (an absent item's entries must be the zeros a loop writes).
#[test]
fn an_accepted_memory_is_saved_again_bit_for_bit() {
    let mut l = spatial(SpatialTask::Pose, Scheme::DexterousStrict);
    let x0 = start(l.model());
    let p0 = tool_position(&l, &x0);
    let len = l.memory_len();
    let (mut good, mut again) = (vec![0.0; len], vec![0.0; len]);
    let mut accepted = 0;
    // Before the first tick (nothing latched) and after thirty.
    for ticks in [0, 30] {
        for k in 0..ticks {
            l.tick(&x0, &command(p0, k as f64 * DT), DT, false).unwrap();
        }
        l.save_memory(&mut good).unwrap();
        for i in 0..len {
            for v in [0.25, 1.0, -3.0] {
                let mut b = good.clone();
                b[i] = v;
                if l.restore_memory(&b).is_ok() {
                    accepted += 1;
                    l.save_memory(&mut again).unwrap();
                    assert_eq!(bits(&again), bits(&b), "entry {i} = {v} was dropped");
                }
            }
        }
        l.restore_memory(&good).unwrap();
    }
    assert!(accepted > 50, "{accepted}");
}
