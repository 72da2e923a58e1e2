//! `fmi2DoStep` of the torque-level spatial controller FMU
//! (`urvm_spatial_torque_controller`) and of the pair it forms with the
//! spatial plant FMU, through the exported C functions as a host calls them
//! (`tests/common/component_host.rs`), on the BlueROV2 Heavy + Alpha 5 at the
//! spatial case study's 10 ms communication step: the two wired by name
//! (`tests/spatial_torque_loop.rs`), the pilot's command 0.2 m from the
//! tool's start, both reset every 3 s of simulated time.
//!
//! * `controller_do_step_10ms`: `fmi2SetReal` of the 21 measured inputs,
//!   `fmi2DoStep`, `fmi2GetReal` of the 12 actuator outputs of the
//!   controller alone (one tick: the resolver's RK4 reference step, computed
//!   torque, allocation);
//! * `pair_step_10ms`: that plus the plant's inputs, its `fmi2DoStep` (ten
//!   RK4 sub-steps of 1 ms) and its outputs: one communication step of the
//!   composed loop.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use urvm::fmi::model::ModelDefinition;
use urvm::fmus::spatial_plant::SpatialPlantDefinition;
use urvm::fmus::spatial_torque_controller::SpatialTorqueControllerDefinition;
use urvm::spatial::{SpatialTask, VehicleDofs};

#[path = "../tests/common/component_host.rs"]
mod component_host;
#[path = "../tests/common/fmu_host.rs"]
mod fmu_host;

use component_host::{wire, Component};

const H: f64 = 0.01;
const RUN_STEPS: usize = 300;

struct Pair {
    c: Component,
    p: Component,
    c_in: Vec<u32>,
    p_out: Vec<u32>,
    p_in: Vec<u32>,
    c_out: Vec<u32>,
    cmd: (Vec<u32>, Vec<f64>),
    state: Vec<f64>,
    command: Vec<f64>,
    steps: usize,
}

impl Pair {
    fn new() -> Pair {
        let r = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let (urdf, hydro) = (
            r.join("bluerov2_heavy_alpha5.urdf"),
            r.join("bluerov2_heavy_alpha5.hydro.xml"),
        );
        let cd = SpatialTorqueControllerDefinition::from_paths(
            &urdf,
            &hydro,
            "tool",
            None,
            VehicleDofs::all(),
            SpatialTask::Position,
        )
        .unwrap();
        let pd = SpatialPlantDefinition::from_paths(&urdf, "tool", None, Some(&hydro)).unwrap();
        let (c_in, p_out) = wire(&pd, &cd);
        let (p_in, c_out) = wire(&cd, &pd);
        let t = cd.variables();
        let vr = cd.layout().cmd;
        let start = |n: &str| t.by_name(n).unwrap().start.unwrap();
        let cmd = (
            vec![vr, vr + 1, vr + 2],
            vec![
                start("cmd.x") + 0.15,
                start("cmd.y") + 0.1,
                start("cmd.z") + 0.1,
            ],
        );
        let mut me = Pair {
            c: Component::new(&cd, "controller", 1e3),
            p: Component::new(&pd, "plant", 1e3),
            state: vec![0.0; p_out.len()],
            command: vec![0.0; c_out.len()],
            c_in,
            p_out,
            p_in,
            c_out,
            cmd,
            steps: 0,
        };
        me.restart();
        me
    }

    fn restart(&mut self) {
        if self.steps > 0 {
            self.c.reset();
            self.p.reset();
        }
        let (vr, x) = &self.cmd;
        self.c.set_real(vr, x);
        self.p.get_real(&self.p_out, &mut self.state);
        self.c.get_real(&self.c_out, &mut self.command);
        self.steps = 0;
    }

    /// One communication step; the time spent in the controller's calls.
    fn step(&mut self) -> Duration {
        if self.steps == RUN_STEPS {
            self.restart();
        }
        let t = Instant::now();
        self.c.set_real(&self.c_in, &self.state);
        self.c.do_step(H);
        let controller = t.elapsed();
        self.p.set_real(&self.p_in, &self.command);
        self.p.do_step(H);
        self.p.get_real(&self.p_out, &mut self.state);
        let t = Instant::now();
        self.c.get_real(&self.c_out, &mut self.command);
        self.steps += 1;
        controller + t.elapsed()
    }
}

fn bench(c: &mut Criterion) {
    if !fmu_host::supported() {
        eprintln!("spatial_fmus: skipped (the FMU host's logger is not written for this platform)");
        return;
    }
    let mut g = c.benchmark_group("spatial_fmus");
    let mut pair = Pair::new();
    g.bench_function("controller_do_step_10ms", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| pair.step()).sum())
    });
    let mut pair = Pair::new();
    g.bench_function("pair_step_10ms", |b| {
        b.iter_custom(|iters| {
            let t = Instant::now();
            for _ in 0..iters {
                pair.step();
            }
            t.elapsed()
        })
    });
    g.finish();
}

criterion_group! {
    name = group;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    targets = bench
}
criterion_main!(group);
