//! The planar URVM's mass matrix `M(q)` of Eq. (21) at 3, 6, 12, 18 and 24
//! links, for the Pinocchio peer (`benches/peers/pinocchio_planar_bench.cpp`,
//! run by `benches/peers.py --pinocchio PREFIX`), which builds the same chain
//! (a `JointModelPlanar` root, one `JointModelRZ` per link), holds its CRBA
//! to these matrices and times it in the same run.
//!
//! The systems are the case study generalised to `n` links: `r = 1 m`, `n`
//! links of 1 m, [`DynamicsParams::for_model`] (the default vehicle, one
//! heavy-duty link per link), rigid body only ([`DynamicsParams::rigid_body`]:
//! Pinocchio's bodies carry no added mass, so the fluid's inertia is excluded
//! here rather than matched). The configurations are seeded random: vehicle
//! position in `[-5, 5]` m, yaw and joint angles in `[-pi, pi]`.
//!
//! ```text
//! cargo run --release --example planar_mass_matrix_states -- --out FILE [--states N]
//! ```
//!
//! `FILE` is whitespace-separated text, in the model's WORLD and body frames
//! and SI units, per system:
//!
//! * `system NL`, then per body `b = 0..=NL` (0 the vehicle, `b` link `b`):
//!   the lever to the next joint along the body's x axis (m; the vehicle's
//!   `r`, then the link lengths, the last link's length unused) and its
//!   body-frame 3x3 inertia at the frame origin (row by row; kg, kg m,
//!   kg m^2);
//! * `states N NV`, then per state `q` (NV) and urvm's composite-rigid-body
//!   `M(q)` (row by row), whose coordinates are `q' = [x', y', psi', q_i']`
//!   with the vehicle's velocity in the WORLD frame.
//!
//! On stdout, as the peers' benches print: per `n`, urvm's median ns per call
//! of [`composite_mass_matrix`] (`crba_ns_N`) and of the Jacobian-assembled
//! [`UrvmDynamics::mass_matrix`] (`assembled_ns_N`), medians of 400 batches of
//! 100 calls cycling through the states (the protocol of
//! `benches/peers/bench_common.hpp`), and the largest difference of the two
//! matrices relative to the largest entry (`assembled_rel_err_N`).

use std::fmt::Write as _;
use std::hint::black_box;

use nalgebra::DMatrix;
use urvm::planar::dynamics::crba::composite_mass_matrix;
use urvm::planar::dynamics::{DynamicsParams, UrvmDynamics};
use urvm::PlanarModel;

#[path = "common/batches.rs"]
mod batches;
use batches::batches;
#[path = "common/splitmix.rs"]
mod splitmix;
use splitmix::uniform;

/// The numbers of links measured.
const LINKS: [usize; 5] = [3, 6, 12, 18, 24];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
    };
    let Some(out) = arg("--out") else {
        eprintln!("usage: planar_mass_matrix_states --out FILE [--states N]");
        std::process::exit(2);
    };
    let count: usize = arg("--states").map_or(256, |s| s.parse().expect("--states N"));
    let mut text = String::new();
    let mut rng = 11u64;
    for n in LINKS {
        let model = PlanarModel::new(1.0, &vec![1.0; n]).expect("a valid chain");
        let dynamics = UrvmDynamics::new(&model, DynamicsParams::for_model(&model).rigid_body())
            .expect("valid parameters");
        let nv = model.n_dof();
        writeln!(text, "system {n}").unwrap();
        for b in 0..=n {
            let lever = if b == 0 {
                model.r()
            } else {
                model.links()[b - 1]
            };
            let i = dynamics.body_inertia(b);
            write!(text, "{lever:?}").unwrap();
            for r in 0..3 {
                for c in 0..3 {
                    write!(text, " {:?}", i[(r, c)]).unwrap();
                }
            }
            text.push('\n');
        }
        let qs: Vec<Vec<f64>> = (0..count)
            .map(|_| {
                let mut q = vec![uniform(&mut rng, -5.0, 5.0), uniform(&mut rng, -5.0, 5.0)];
                q.extend(
                    (2..nv).map(|_| uniform(&mut rng, -std::f64::consts::PI, std::f64::consts::PI)),
                );
                q
            })
            .collect();
        writeln!(text, "states {count} {nv}").unwrap();
        let (mut m, mut assembled) = (DMatrix::zeros(nv, nv), DMatrix::zeros(nv, nv));
        let mut err: f64 = 0.0;
        for q in &qs {
            composite_mass_matrix(&dynamics, q, &mut m).expect("a valid state");
            dynamics
                .mass_matrix(q, &mut assembled)
                .expect("a valid state");
            err = err.max((&m - &assembled).amax() / assembled.amax());
            let row: Vec<String> = q.iter().map(|x| format!("{x:?}")).collect();
            write!(text, "{}", row.join(" ")).unwrap();
            for r in 0..nv {
                for c in 0..nv {
                    write!(text, " {:?}", m[(r, c)]).unwrap();
                }
            }
            text.push('\n');
        }
        let crba_ns = batches(qs.len(), |i| {
            composite_mass_matrix(&dynamics, black_box(&qs[i]), &mut m).unwrap();
            black_box(m[(0, nv - 1)]);
        });
        let assembled_ns = batches(qs.len(), |i| {
            dynamics.mass_matrix(black_box(&qs[i]), &mut m).unwrap();
            black_box(m[(0, nv - 1)]);
        });
        println!("planar crba_ns_{n} {crba_ns}");
        println!("planar assembled_ns_{n} {assembled_ns}");
        println!("planar assembled_rel_err_{n} {err:e}");
    }
    std::fs::write(out, text).expect("write --out FILE");
}
