//! The primary task equation `J_p zeta = xp*` (Eq. 16's closed-loop task
//! velocity) holds to rounding wherever the task is feasible and not scaled,
//! whatever the weights: on the spatial reference system with the pose task,
//! whose vehicle-attitude weight `1e-8` makes the weighted Gram matrix
//! `J W^-1 J^T` ill conditioned (condition number ~2e8) near the wrist
//! singularity. Checked on a recorded state through the Rust API and a
//! single C API step, and over random states and weights near that
//! singularity for every scheme, against an independent computation: the
//! weighted minimum-norm solution from the SVD of `J W^-1/2`. The
//! diagnostics' `task_residual` is held to the same independent residual,
//! shown large where the equation cannot be met (weights that make the task
//! rank deficient for the rank tolerance), and read the same through the C
//! API (at both sizes of `UrvmDiagnostics`) and the spatial controller FMU.

use std::ptr::null_mut;

use nalgebra::{DMatrix, DVector};
use urvm::ffi::*;
use urvm::linalg::{jacobi_svd, weighted_pinv};
use urvm::spatial::params::spatial_defaults;
use urvm::spatial::{ArmSpec, SpatialModel, SpatialTask, SpatialTaskSample, VehiclePose};
use urvm::task_model::TaskModel;
use urvm::{Diagnostics, Resolver, ResolverParams, Scheme};

mod common;
#[path = "common/fmu_host.rs"]
mod fmu_host;
use common::Rng;

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/robots/bluerov2_heavy_alpha5.urdf"
);
const DT: f64 = 0.01;

/// The recorded state near the wrist singularity: `x = [eta; q]` (vehicle
/// position in m, attitude quaternion `[w, i, j, k]`, four joint angles in
/// rad) and the commanded tool position (m) and attitude (`[w, i, j, k]`),
/// at zero commanded velocity.
const X: [f64; 11] = [
    1.1461855398698515,
    0.24945818224750752,
    5.390256628069761,
    0.9999999999997828,
    -2.573409226284902e-09,
    6.272333367048924e-07,
    -2.028812128838825e-07,
    2.9346711789363993,
    1.2980660376415394,
    1.2980678768644272,
    2.88467142056656,
];
const COMMAND: [f64; 7] = [
    1.555319194321694,
    0.2886382986535866,
    5.696892285277994,
    0.33813631317673093,
    0.6210175435486416,
    0.3381378420242189,
    0.6210183927286397,
];

/// The relative residual the task equation must meet (the Gram route gave
/// 1.5e1 here: `|J zeta - xp*| = 4.6e-8` for `|xp*| = 3.1e-9`).
const TOL: f64 = 1e-10;

fn pose_model() -> SpatialModel {
    SpatialModel::from_urdf_file(URDF, &ArmSpec::new("tool"))
        .unwrap()
        .with_task(SpatialTask::Pose)
}

/// `J_p` of `model` at `x` (`m x n`).
fn jacobian(model: &SpatialModel, x: &[f64]) -> DMatrix<f64> {
    let mut kin = model.kinematics();
    model.update(&mut kin, x);
    let (m, n) = (model.task_rows(), TaskModel::n_dof(model));
    DMatrix::from_column_slice(m, n, &model.task_jacobian(&kin)[..m * n])
}

/// `xp* = xp_d' + K_p e_p` of a step from its diagnostics and the
/// commanded velocity.
fn task_velocity(params: &ResolverParams<VehiclePose>, d: &Diagnostics, v: &[f64]) -> DVector<f64> {
    DVector::from_fn(v.len(), |r, _| v[r] + params.kp[r] * d.ep[r])
}

/// `|J zeta - xp*| / |xp*|`.
fn relative_residual(j: &DMatrix<f64>, zeta: &[f64], xp: &DVector<f64>) -> f64 {
    (j * DVector::from_column_slice(zeta) - xp).norm() / xp.norm()
}

/// `Resolver::step` on the recorded state with the defaults of the pose
/// model (`dexterous-strict`): the model, its parameters, `zeta` and the
/// diagnostics.
fn recorded_step() -> (
    SpatialModel,
    ResolverParams<VehiclePose>,
    Vec<f64>,
    Diagnostics,
) {
    let model = pose_model();
    let params = spatial_defaults(&model, Scheme::DexterousStrict);
    let mut res = Resolver::new(model.clone(), params.clone()).unwrap();
    let reference = SpatialTaskSample::pose(&COMMAND, &[0.0; 6]).unwrap();
    let mut zeta = vec![0.0; TaskModel::n_dof(&model)];
    let d = res.step(&X, &reference, DT, &mut zeta).unwrap();
    (model, params, zeta, d)
}

/// Weights as the random cases draw them: vehicle position `10^[-2, 0]`,
/// attitude `10^[-10, -6]`, joints `10^[-1, 1]`.
fn random_weights(rng: &mut Rng, params: &mut ResolverParams<VehiclePose>) {
    for (i, w) in params.winv.iter_mut().enumerate() {
        *w = 10f64.powf(match i {
            0..=2 => rng.uniform(-2.0, 0.0),
            3..=5 => rng.uniform(-10.0, -6.0),
            _ => rng.uniform(-1.0, 1.0),
        });
    }
}

/// The commanded task velocity `xp_d'` of `reference` (linear, angular).
fn commanded_velocity(reference: &SpatialTaskSample) -> [f64; 6] {
    let (v, w) = (reference.velocity, reference.angular_velocity);
    [v[0], v[1], v[2], w[0], w[1], w[2]]
}

#[test]
fn the_pose_task_meets_its_equation_near_the_wrist_singularity() {
    let (model, params, zeta, d) = recorded_step();
    assert_eq!(d.task_scale, 1.0, "the task is kept whole");
    let xp = task_velocity(&params, &d, &[0.0; 6]);
    let j = jacobian(&model, &X);
    let rel = relative_residual(&j, &zeta, &xp);
    eprintln!(
        "Rust API: |xp*| = {:.3e}, relative residual {rel:.3e}",
        xp.norm()
    );
    assert!(
        rel <= TOL,
        "relative residual {rel:e} (|xp*| {:e})",
        xp.norm()
    );
}

/// One `urvm_resolver_step` on the recorded state with the C API's
/// defaults for the pose model (`dexterous-strict`), the diagnostics at
/// `struct_size` with `task_residual` preset to `preset`: the rates and
/// the diagnostics.
fn c_pose_step(struct_size: u32, preset: f64) -> ([f64; 10], UrvmDiagnostics) {
    let ok = |s: UrvmStatus| assert_eq!(s, UrvmStatus::Ok);
    let mut up: UrvmUrdfParams = unsafe { std::mem::zeroed() };
    up.struct_size = std::mem::size_of::<UrvmUrdfParams>() as u32;
    ok(unsafe { urvm_urdf_params_default(&mut up) });
    up.tip_link = c"tool".as_ptr();
    up.task = UrvmSpatialTask::Pose as u32;
    let path = std::ffi::CString::new(URDF).unwrap();
    let mut m = null_mut();
    ok(unsafe { urvm_model_create_from_urdf_file(path.as_ptr(), &up, &mut m) });
    let mut rp: UrvmResolverParams = unsafe { std::mem::zeroed() };
    rp.struct_size = std::mem::size_of::<UrvmResolverParams>() as u32;
    ok(unsafe { urvm_resolver_params_default_for_model(m, &mut rp) });
    assert_eq!(rp.scheme, Scheme::DexterousStrict as u32);
    let mut r = null_mut();
    ok(unsafe { urvm_resolver_create(m, &rp, &mut r) });
    let (mut zeta, mut next) = ([0.0; 10], [0.0; 11]);
    let mut d = UrvmDiagnostics {
        struct_size,
        task_residual: preset,
        ..Default::default()
    };
    let vel = [0.0; 6];
    ok(unsafe {
        urvm_resolver_step(
            r,
            X.as_ptr(),
            11,
            COMMAND.as_ptr(),
            7,
            vel.as_ptr(),
            6,
            DT,
            URVM_STEP_RESET_REFERENCE,
            zeta.as_mut_ptr(),
            10,
            next.as_mut_ptr(),
            11,
            &mut d,
        )
    });
    ok(unsafe { urvm_resolver_free(r) });
    ok(unsafe { urvm_model_free(m) });
    (zeta, d)
}

#[test]
fn a_c_api_pose_step_meets_its_equation_near_the_wrist_singularity() {
    let (zeta, d) = c_pose_step(std::mem::size_of::<UrvmDiagnostics>() as u32, 0.0);
    assert_eq!(d.task_scale, 1.0, "the task is kept whole");
    let model = pose_model();
    let params = spatial_defaults(&model, Scheme::DexterousStrict);
    let xp = DVector::from_fn(6, |r, _| params.kp[r] * d.ep_all[r]);
    let rel = relative_residual(&jacobian(&model, &X), &zeta, &xp);
    eprintln!(
        "C API: |xp*| = {:.3e}, relative residual {rel:.3e}",
        xp.norm()
    );
    assert!(
        rel <= TOL,
        "relative residual {rel:e} (|xp*| {:e})",
        xp.norm()
    );
}

/// The singular values of `J W^-1/2` (by the one-sided Jacobi SVD, not the
/// resolver's algebra), largest first.
fn weighted_singular_values(j: &DMatrix<f64>, winv: &[f64]) -> Vec<f64> {
    let sq = DMatrix::from_diagonal(&DVector::from_iterator(
        winv.len(),
        winv.iter().map(|w| w.sqrt()),
    ));
    let (_, mut s, _) = jacobi_svd(&(j * sq));
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// A state near the recorded one: the joints moved by up to `10^-e` rad
/// (`e` uniform in [1, 8]: from well clear of the wrist singularity to on
/// it), the vehicle anywhere within a metre and turned by up to 0.3 rad.
fn near_singular_state(rng: &mut Rng) -> Vec<f64> {
    let mut x = X.to_vec();
    let scale = 10f64.powf(-rng.uniform(1.0, 8.0));
    for v in &mut x[7..] {
        *v += scale * rng.uniform(-1.0, 1.0);
    }
    for v in &mut x[..3] {
        *v += rng.uniform(-1.0, 1.0);
    }
    let turn = nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(
        rng.uniform(-0.3, 0.3),
        rng.uniform(-0.3, 0.3),
        rng.uniform(-0.3, 0.3),
    ));
    let q = turn
        * nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            x[3], x[4], x[5], x[6],
        ));
    x[3..7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
    x
}

/// A pose command about the tool at `x`: the position `10^-e` m away and
/// the attitude turned by `10^-e` rad (`e` uniform in [1, 8]), a velocity
/// of the same scale.
fn command_near(rng: &mut Rng, model: &SpatialModel, x: &[f64]) -> SpatialTaskSample {
    let mut kin = model.kinematics();
    model.update(&mut kin, x);
    let mut ee = [0.0; 7];
    model.end_effector(&kin, &mut ee);
    let scale = 10f64.powf(-rng.uniform(1.0, 8.0));
    let mut r = || scale * rng.uniform(-1.0, 1.0);
    let turn = nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(r(), r(), r()));
    let t = turn
        * nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            ee[3], ee[4], ee[5], ee[6],
        ));
    SpatialTaskSample {
        position: [ee[0] + r(), ee[1] + r(), ee[2] + r()],
        velocity: [r(), r(), r()],
        orientation: [t.w, t.i, t.j, t.k],
        angular_velocity: [r(), r(), r()],
    }
}

#[test]
fn every_scheme_meets_the_pose_task_equation_near_the_wrist_singularity_whatever_the_weights() {
    // 300 random states, commands and weights (vehicle attitude weights
    // 1e-10..1e-6, position 1e-2..1, joints 0.1..10), every scheme: where
    // the task is feasible (full rank by the SVD of J W^-1/2) and kept whole
    // (task_scale = 1), |J zeta - xp*| <= 1e-10 |xp*|, and the minimum-norm
    // part v1 = J^# xp* equals the SVD's W^-1/2 (J W^-1/2)^+ xp* to
    // eps cond(J W^-1/2) relative.
    let model = pose_model();
    let mut rng = Rng::new(209);
    let mut worst = [0.0f64; 6];
    let mut worst_v1 = [0.0f64; 6];
    let mut checked = [0usize; 6];
    let mut max_cond = 0.0f64;
    let defaults = spatial_defaults(&model, Scheme::DexterousStrict);
    for case in 0..300 {
        let x = near_singular_state(&mut rng);
        let reference = command_near(&mut rng, &model, &x);
        let mut params = defaults.clone();
        random_weights(&mut rng, &mut params);
        let j = jacobian(&model, &x);
        let s = weighted_singular_values(&j, &params.winv);
        let cond = s[0] / s[5];
        if s[5] * s[5] <= params.pinv_rtol * s[0] * s[0] {
            continue;
        }
        max_cond = max_cond.max(cond);
        let v = commanded_velocity(&reference);
        for scheme in Scheme::ALL {
            params.scheme = scheme;
            let mut res = Resolver::new(model.clone(), params.clone()).unwrap();
            let mut zeta = vec![0.0; 10];
            let d = res.step(&x, &reference, DT, &mut zeta).unwrap();
            if d.task_scale != 1.0 {
                continue;
            }
            let xp = task_velocity(&params, &d, &v);
            let rel = relative_residual(&j, &zeta, &xp);
            let k = scheme as usize;
            worst[k] = worst[k].max(rel);
            checked[k] += 1;
            assert!(
                rel <= TOL,
                "case {case} {scheme}: relative residual {rel:e}, cond {cond:e}, |xp*| {:e}",
                xp.norm()
            );
            if d.saturated == 0 {
                let v1 = DVector::from_column_slice(res.scheme_parts().0);
                let expected = weighted_pinv(&j, &params.winv, params.pinv_rtol) * &xp;
                let err = (v1 - &expected).norm() / expected.norm();
                worst_v1[k] = worst_v1[k].max(err / cond);
                assert!(
                    err <= 1e3 * f64::EPSILON * cond,
                    "case {case} {scheme}: v1 off by {err:e} relative, cond {cond:e}"
                );
            }
        }
    }
    for scheme in Scheme::ALL {
        let k = scheme as usize;
        eprintln!(
            "{scheme}: {} cases, max relative residual {:.3e}, max v1 error / cond {:.3e}",
            checked[k], worst[k], worst_v1[k]
        );
        assert!(checked[k] >= 100, "{scheme}: only {} cases", checked[k]);
    }
    eprintln!("largest cond(J W^-1/2) {max_cond:.3e}");
    assert!(max_cond > 1e4, "the cases reach the ill-conditioned region");
}

/// [`Diagnostics::task_residual`] computed independently: `|J zeta - s xp*|
/// / max(|s xp*|, 1e-6)` with nalgebra's product and norms, and the bound
/// on the difference of two roundings of it, `4 eps (|J|_F |zeta| + |s
/// xp*|) / max(|s xp*|, 1e-6)` (the residual of a met equation is itself
/// of that order, so it agrees with its recomputation only to it).
fn independent_residual(j: &DMatrix<f64>, zeta: &[f64], xp: &DVector<f64>, s: f64) -> (f64, f64) {
    let z = DVector::from_column_slice(zeta);
    let target = xp * s;
    let den = target.norm().max(urvm::resolver::TASK_RESIDUAL_FLOOR);
    let rel = (j * &z - &target).norm() / den;
    let slack = 4.0 * f64::EPSILON * (j.norm() * z.norm() + target.norm()) / den;
    (rel, slack)
}

#[test]
fn the_reported_task_residual_is_the_relative_residual_of_the_task_equation() {
    // On the recorded state, and over 200 random states, commands and
    // weights near it (as above, every scheme; half of them commanded at 1
    // to 10 m/s and rad/s, which the limit stage scales), the
    // diagnostics' task_residual equals the independent computation within
    // the rounding of the two; it is at most 1e-10 where the task is of full
    // rank by the SVD of J W^-1/2.
    let (model, defaults, mut zeta, d) = recorded_step();
    let xp = task_velocity(&defaults, &d, &[0.0; 6]);
    let j = jacobian(&model, &X);
    let (want, slack) = independent_residual(&j, &zeta, &xp, d.task_scale);
    eprintln!(
        "recorded state: task_residual {:.3e}, independent {want:.3e} (+- {slack:.1e})",
        d.task_residual
    );
    assert!((d.task_residual - want).abs() <= slack);
    assert!(d.task_residual <= TOL, "{:e}", d.task_residual);

    let mut rng = Rng::new(2021);
    let (mut worst, mut scaled, mut checked) = (0.0f64, 0, 0);
    for case in 0..200 {
        let x = near_singular_state(&mut rng);
        let mut reference = command_near(&mut rng, &model, &x);
        if case % 2 == 1 {
            // A fast command that the joints' and vehicle's speed limits
            // make the limit stage scale.
            let fast = 10f64.powf(rng.uniform(0.0, 1.0));
            for v in reference
                .velocity
                .iter_mut()
                .chain(&mut reference.angular_velocity)
            {
                *v = fast * rng.uniform(-1.0, 1.0);
            }
        }
        let mut params = defaults.clone();
        random_weights(&mut rng, &mut params);
        let j = jacobian(&model, &x);
        let s = weighted_singular_values(&j, &params.winv);
        let full_rank = s[5] * s[5] > params.pinv_rtol * s[0] * s[0];
        let v = commanded_velocity(&reference);
        for scheme in Scheme::ALL {
            params.scheme = scheme;
            let mut res = Resolver::new(model.clone(), params.clone()).unwrap();
            let d = res.step(&x, &reference, DT, &mut zeta).unwrap();
            let xp = task_velocity(&params, &d, &v);
            let (want, slack) = independent_residual(&j, &zeta, &xp, d.task_scale);
            assert!(
                (d.task_residual - want).abs() <= slack,
                "case {case} {scheme}: reported {:e}, independent {want:e} +- {slack:e}",
                d.task_residual
            );
            scaled += usize::from(d.task_scale < 1.0);
            if full_rank {
                worst = worst.max(d.task_residual);
                checked += 1;
                assert!(
                    d.task_residual <= TOL,
                    "case {case} {scheme}: task_residual {:e} (scale {})",
                    d.task_residual,
                    d.task_scale
                );
            }
        }
    }
    eprintln!(
        "{checked} full-rank steps ({scaled} of all scaled): largest task_residual {worst:.3e}"
    );
    assert!(checked >= 600 && scaled > 0, "{checked} {scaled}");
}

#[test]
fn a_task_equation_the_resolver_cannot_meet_is_reported_as_missed() {
    // The vehicle's weights taken down to 10^-e make J W^-1/2 ill
    // conditioned and then, for e beyond ~14 (cond(J W^-1/2) > 1e7 =
    // pinv_rtol^-1/2), rank deficient for the rank tolerance: the arm's four
    // joints cannot give the 6-D pose task alone, and the least-squares
    // solution of Eq. (11) misses the equation. The reported residual
    // follows the independent one there too, and is large.
    let model = pose_model();
    let defaults = spatial_defaults(&model, Scheme::DexterousStrict);
    // A command 1 cm and 0.01 rad away from the tool, moving.
    let mut rng = Rng::new(7);
    let reference = {
        let mut r = command_near(&mut rng, &model, &X);
        r.velocity = [0.01, -0.02, 0.005];
        r.angular_velocity = [0.02, 0.01, -0.01];
        r
    };
    let v = [0.01, -0.02, 0.005, 0.02, 0.01, -0.01];
    let j = jacobian(&model, &X);
    let mut zeta = vec![0.0; 10];
    let mut missed = 0;
    for e in [8.0, 10.0, 12.0, 13.0, 14.0, 16.0, 20.0, 30.0] {
        let mut params = defaults.clone();
        for w in &mut params.winv[..6] {
            *w = 10f64.powf(-e);
        }
        let s = weighted_singular_values(&j, &params.winv);
        let deficient = s[5] * s[5] <= params.pinv_rtol * s[0] * s[0];
        for scheme in Scheme::ALL {
            params.scheme = scheme;
            let mut res = Resolver::new(model.clone(), params.clone()).unwrap();
            let d = res.step(&X, &reference, DT, &mut zeta).unwrap();
            let xp = task_velocity(&params, &d, &v);
            let (want, slack) = independent_residual(&j, &zeta, &xp, d.task_scale);
            eprintln!(
                "vehicle weights 1e-{e}: cond(J W^-1/2) {:.2e}, {scheme}: task_residual {:.3e}",
                s[0] / s[5],
                d.task_residual
            );
            assert!(
                (d.task_residual - want).abs() <= slack.max(1e-12 * want),
                "1e-{e} {scheme}: reported {:e}, independent {want:e}",
                d.task_residual
            );
            if deficient {
                assert!(
                    d.task_residual > 1e-3,
                    "1e-{e} {scheme}: {:e}",
                    d.task_residual
                );
                missed += 1;
            } else if e <= 12.0 {
                assert!(
                    d.task_residual <= TOL,
                    "1e-{e} {scheme}: {:e}",
                    d.task_residual
                );
            }
        }
    }
    assert!(missed >= 12, "{missed}");
}

#[test]
fn the_c_api_reports_the_rust_task_residual_at_both_struct_sizes() {
    // One step on the recorded state through urvm_resolver_step: the
    // rates and the task residual bit for bit those of Resolver::step; a
    // caller of the struct before the field (struct_size at its offset)
    // is served and the field's bytes are left as they were.
    let (_, _, want, dr) = recorded_step();
    let older = std::mem::offset_of!(UrvmDiagnostics, task_residual) as u32;
    for size in [std::mem::size_of::<UrvmDiagnostics>() as u32, older] {
        let (zeta, d) = c_pose_step(size, -7.0);
        assert_eq!(d.struct_size, size);
        for (a, b) in zeta.iter().zip(&want) {
            assert_eq!(a.to_bits(), b.to_bits(), "zeta {zeta:?} vs {want:?}");
        }
        if size == older {
            assert_eq!(d.task_residual, -7.0, "a field past struct_size is written");
        } else {
            eprintln!("C API: task_residual {:.3e}", d.task_residual);
            assert_eq!(d.task_residual.to_bits(), dr.task_residual.to_bits());
        }
    }
}

mod fmu {
    //! The spatial controller FMU in-process (the pose task, through the
    //! exported fmi2 functions): its `task_residual` output after a tick is
    //! that of the Rust kinematic loop it runs, bit for bit.

    use std::ffi::CString;

    use super::{fmu_host, pose_model, COMMAND, DT, TOL, X};
    use urvm::control_loop::{KinematicControlLoop, ReferenceSource};
    use urvm::fmi::functions::*;
    use urvm::fmi::model::ModelDefinition;
    use urvm::fmi::structure::Structure;
    use urvm::fmi::types::*;
    use urvm::fmi::xml::{fnv1a, FNV_BASIS};
    use urvm::fmus::fmi2Instantiate;
    use urvm::fmus::spatial_controller::{SpatialControllerDefinition, MODEL_IDENTIFIER};
    use urvm::spatial::params::spatial_defaults;
    use urvm::spatial::SpatialTaskSample;
    use urvm::{Integrator, Resolver, Scheme};

    #[test]
    fn the_spatial_fmu_outputs_the_rust_task_residual() {
        if !fmu_host::supported() {
            eprintln!("skipped: the FMU host's logger is not written for this platform");
            return;
        }
        let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("target/fmu-fuzz")
            .join(format!("task-residual-{}", std::process::id()))
            .join("resources");
        std::fs::create_dir_all(&dir).unwrap();
        let doc = std::fs::read(super::URDF).unwrap();
        std::fs::write(dir.join("robot.urdf"), &doc).unwrap();
        std::fs::write(
            dir.join(urvm::fmi::structure::STRUCTURE_FILE),
            format!(
                "# FMU structure, read by fmi2Instantiate (see src/fmi/structure.rs)\nmodel = {MODEL_IDENTIFIER}\nurdf = robot.urdf\nurdf_fnv = {:016x}\ntip = tool\ntask = pose\n",
                fnv1a(&doc, FNV_BASIS)
            ),
        )
        .unwrap();
        let uri = CString::new(format!("file://{}", dir.display())).unwrap();
        let structure = Structure::from_resource_location(uri.to_str().unwrap()).unwrap();
        let def = SpatialControllerDefinition::new(&structure).unwrap();
        let guid = CString::new(urvm::fmi::guid_of(&def)).unwrap();
        let l = def.layout().clone();
        let out_vr = def.variables().by_name("task_residual").unwrap().vr;
        let callbacks = fmu_host::callbacks();
        let mut got = f64::NAN;
        // SAFETY: NUL-terminated strings, a valid callback struct and arrays
        // of the lengths passed; the instance is freed once.
        unsafe {
            let c = fmi2Instantiate(
                c"residual".as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                uri.as_ptr(),
                &callbacks,
                fmi2False,
                fmi2False,
            );
            assert!(!c.is_null(), "{}", fmu_host::last_message());
            let s = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 10.0)
                .max(fmi2EnterInitializationMode(c))
                .max(fmi2ExitInitializationMode(c));
            assert_eq!(s, 0, "{}", fmu_host::last_message());
            let x_vr: Vec<u32> = (0..11).map(|i| l.x + i).collect();
            assert_eq!(fmi2SetReal(c, x_vr.as_ptr(), 11, X.as_ptr()), 0);
            // cmd.x..z, cmd.vx..vz, cmd.qw..qz, cmd.wx..wz.
            let mut cmd = [0.0; 13];
            cmd[..3].copy_from_slice(&COMMAND[..3]);
            cmd[6..10].copy_from_slice(&COMMAND[3..]);
            let cmd_vr: Vec<u32> = (0..13).map(|i| l.cmd + i).collect();
            assert_eq!(fmi2SetReal(c, cmd_vr.as_ptr(), 13, cmd.as_ptr()), 0);
            let s = fmi2DoStep(c, 0.0, DT, fmi2True);
            assert_eq!(s, 0, "{}", fmu_host::last_message());
            assert_eq!(fmi2GetReal(c, &out_vr, 1, &mut got), 0);
            fmi2FreeInstance(c);
        }
        let model = pose_model();
        let r = Resolver::new(
            model.clone(),
            spatial_defaults(&model, Scheme::DexterousStrict),
        )
        .unwrap();
        let mut lp = KinematicControlLoop::new(r, ReferenceSource::Integrated, Integrator::Euler);
        let reference = SpatialTaskSample::pose(&COMMAND, &[0.0; 6]).unwrap();
        let d = lp.tick(&X, &reference, DT, false).unwrap();
        eprintln!(
            "FMU: task_residual {got:.3e}, Rust loop {:.3e}",
            d.task_residual
        );
        assert_eq!(got.to_bits(), d.task_residual.to_bits());
        assert!(got <= TOL, "{got:e}");
        let _ = std::fs::remove_dir_all(dir.parent().unwrap());
    }
}
