//! Machine-readable values and timings of the spatial mobility index for
//! `benches/compare.py` (the side-by-side numpy comparison of
//! `benches/numpy_spatial.py`), on the reference BlueROV2 Heavy + Alpha 5
//! (`robots/bluerov2_heavy_alpha5.urdf`, tool `tool`, 3-D position task).
//!
//! ```text
//! cargo run --release --example spatial_mobility [-- --states N --out FILE.csv]
//! ```
//!
//! Writes `FILE.csv` with one row per seeded joint configuration (within the
//! joint limits): `q1..q4, rho, g1..g4` (`g` the joint entries of the gradient
//! of `rho` on `J_m,p`, Eq. 18 corrected; the vehicle entries are 0), by the
//! default path. Prints lines `spatial fk_jacobian_ns MEDIAN`,
//! `spatial fk_jacobian_rho_grad_ns MEDIAN` (default path) and
//! `spatial fk_jacobian_rho_grad_svd_ns MEDIAN` (the SVD path alone), medians
//! of batches of 100 cold evaluations cycling through the states.

use std::hint::black_box;
use std::io::Write;

use urvm::spatial::mobility::MobilityPath;
use urvm::spatial::{
    spatial_mobility_gradient, ArmSpec, SpatialKinematics, SpatialMobilityWorkspace, SpatialModel,
    VehiclePose,
};

#[path = "common/batches.rs"]
mod batches;
use batches::batches;

/// SplitMix64 in `[0, 1)`.
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn main() {
    let mut states = 256usize;
    let mut out = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--states" => {
                states = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .expect("--states N")
            }
            "--out" => out = Some(args.next().expect("--out FILE")),
            _ => panic!("unknown argument {a}"),
        }
    }
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/bluerov2_heavy_alpha5.urdf"
    );
    let model = SpatialModel::from_urdf_file(path, &ArmSpec::new("tool")).expect("reference");
    let mut seed = 17u64;
    let qs: Vec<Vec<f64>> = (0..states)
        .map(|_| {
            model
                .joints()
                .iter()
                .map(|j| {
                    let (lo, hi) = (j.limits.lower, j.limits.upper);
                    lo + (hi - lo) * uniform(&mut seed)
                })
                .collect()
        })
        .collect();
    let pose = VehiclePose::default();
    let mut kin = SpatialKinematics::new(&model);
    let mut ws = SpatialMobilityWorkspace::new(&kin);
    let mut g = vec![0.0; model.n_dof()];
    let u = model.n_vehicle();
    if let Some(out) = out {
        let mut f = std::fs::File::create(&out).expect("create the CSV");
        let l = model.n_joints();
        let head: Vec<String> = (1..=l)
            .map(|i| format!("q{i}"))
            .chain(["rho".to_string()])
            .chain((1..=l).map(|i| format!("g{i}")))
            .collect();
        writeln!(f, "{}", head.join(",")).unwrap();
        for q in &qs {
            kin.update(&model, &pose, q);
            let mob = spatial_mobility_gradient(&kin, &mut ws, &mut g);
            let row: Vec<String> = q
                .iter()
                .chain([mob.rho].iter())
                .chain(g[u..].iter())
                .map(|x| format!("{x:e}"))
                .collect();
            writeln!(f, "{}", row.join(",")).unwrap();
        }
    }
    let fk = batches(qs.len(), |i| {
        kin.update(&model, &pose, black_box(&qs[i]));
        black_box(kin.jacobian()[(0, 0)]);
    });
    println!("spatial fk_jacobian_ns {fk:.1}");
    for (name, path) in [("", MobilityPath::Auto), ("_svd", MobilityPath::Svd)] {
        ws.set_path(path);
        let t = batches(qs.len(), |i| {
            kin.update(&model, &pose, black_box(&qs[i]));
            black_box(spatial_mobility_gradient(&kin, &mut ws, &mut g));
        });
        println!("spatial fk_jacobian_rho_grad{name}_ns {t:.1}");
    }
}
