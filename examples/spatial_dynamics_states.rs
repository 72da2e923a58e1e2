//! The reference BlueROV2 Heavy + Alpha 5 as a floating-base rigid-body tree,
//! and urvm's RNEA, CRBA and ABA at seeded states, for the Pinocchio peer
//! (`benches/peers/pinocchio_dynamics_bench.cpp`, run by
//! `benches/peers.py --pinocchio PREFIX`), which builds the same tree and
//! holds its results to these.
//!
//! ```text
//! cargo run --example spatial_dynamics_states -- --out FILE [--states N]
//! ```
//!
//! `FILE` is whitespace-separated text, in Fossen's frames (`{n}` NED,
//! `{b}` forward-starboard-down) and SI units:
//!
//! * `bodies NB`, then per body `i = 0..NB`: `kind` (0 the free vehicle, 1
//!   revolute, 2 prismatic), the joint origin in the parent's frame
//!   (`x y z` and the rotation matrix row by row), the unit axis, the mass,
//!   the centre of mass (3) and the inertia about it (`xx xy xz yy yz zz`);
//! * `gravity gx gy gz`;
//! * `states N nv`, then per state: the pose `x y z qw qx qy qz`, `q` (NB - 1),
//!   `v`, `a`, urvm's `tau = RNEA(x, v, a)`, `M` (row by row) and
//!   `ABA(x, v, tau = a)`.

use std::io::Write;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use urvm::spatial::dynamics::{aba, crba, rnea, RigidBodyModel, Workspace};
use urvm::spatial::{ArmSpec, JointKind, RigidInertia, SpatialModel, Transform, VehiclePose};

#[path = "common/splitmix.rs"]
mod splitmix;
use splitmix::uniform;

fn body_line(kind: u8, origin: &Transform, axis: &Vector3<f64>, b: &RigidInertia) -> String {
    let r = origin.rotation;
    let t = origin.translation;
    let i = b.inertia;
    let nums = [
        t.x,
        t.y,
        t.z,
        r[(0, 0)],
        r[(0, 1)],
        r[(0, 2)],
        r[(1, 0)],
        r[(1, 1)],
        r[(1, 2)],
        r[(2, 0)],
        r[(2, 1)],
        r[(2, 2)],
        axis.x,
        axis.y,
        axis.z,
        b.mass,
        b.com.x,
        b.com.y,
        b.com.z,
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)],
    ];
    let mut s = kind.to_string();
    for x in nums {
        s += &format!(" {x:e}");
    }
    s
}

fn join(x: &[f64]) -> String {
    x.iter()
        .map(|v| format!("{v:e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let out = arg("--out").ok_or("usage: spatial_dynamics_states --out FILE [--states N]")?;
    let count: usize = arg("--states").map_or(Ok(256), |s| s.parse())?;
    let s = SpatialModel::from_urdf_str(
        urvm::spatial::case_study::REFERENCE_URDF,
        &ArmSpec::new("tool"),
    )?;
    let model = RigidBodyModel::from_spatial(&s)?;
    let mut ws = Workspace::new(&model);
    let nv = model.nv();
    let mut f = std::io::BufWriter::new(std::fs::File::create(&out)?);
    writeln!(f, "bodies {}", model.n_bodies())?;
    writeln!(
        f,
        "{}",
        body_line(
            0,
            &Transform::identity(),
            &Vector3::zeros(),
            model.rigid_body(0).ok_or("no vehicle body")?
        )
    )?;
    for (k, j) in model.joints().iter().enumerate() {
        let body = model.rigid_body(k + 1).ok_or("no arm body")?;
        let kind = match j.kind {
            JointKind::Revolute => 1,
            JointKind::Prismatic => 2,
        };
        writeln!(f, "{}", body_line(kind, &j.origin, &j.axis, body))?;
    }
    let g = model.gravity();
    writeln!(f, "gravity {:e} {:e} {:e}", g.x, g.y, g.z)?;
    writeln!(f, "states {count} {nv}")?;
    let mut rng = 11u64;
    for _ in 0..count {
        let e = Quaternion::new(
            uniform(&mut rng, -1.0, 1.0),
            uniform(&mut rng, -1.0, 1.0),
            uniform(&mut rng, -1.0, 1.0),
            uniform(&mut rng, -1.0, 1.0),
        );
        let pose = VehiclePose::new(
            Vector3::new(
                uniform(&mut rng, -5.0, 5.0),
                uniform(&mut rng, -5.0, 5.0),
                uniform(&mut rng, 0.0, 20.0),
            ),
            UnitQuaternion::from_quaternion(e),
        );
        let q: Vec<f64> = s
            .joints()
            .iter()
            .map(|j| uniform(&mut rng, j.limits.lower, j.limits.upper))
            .collect();
        let v: Vec<f64> = (0..nv).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let a: Vec<f64> = (0..nv).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let tau = rnea(&model, &mut ws, &pose, &q, &v, &a, None)?.to_vec();
        let m: Vec<f64> = {
            let m = crba(&model, &mut ws, &pose, &q)?;
            (0..nv)
                .flat_map(|r| (0..nv).map(move |c| (r, c)))
                .map(|(r, c)| m[(r, c)])
                .collect()
        };
        let vdot = aba(&model, &mut ws, &pose, &q, &v, &a, None)?
            .as_slice()
            .to_vec();
        let eta = pose.eta();
        writeln!(
            f,
            "{} {} {} {} {} {} {}",
            join(&eta),
            join(&q),
            join(&v),
            join(&a),
            join(&tau),
            join(&m),
            join(&vdot)
        )?;
    }
    f.flush()?;
    Ok(())
}
