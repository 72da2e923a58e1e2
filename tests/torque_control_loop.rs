//! The core's torque-level controller (`TorqueControlLoop<M, L>`) with a law
//! whose generalised velocity is not the resolver's `zeta` and whose demand
//! is longer than its output: the planar computed torque behind an embedding
//! `v = [zeta; 0]` and a demand `[tau_before_saturation; t, 0]`. Along a
//! closed loop on the planar plant it commands the planar `ControlLoop`'s
//! `tau` bit for bit (the embedding adds nothing), its memory has the
//! layout's general length (`10 n + 41` plus the extra velocity and demand
//! entries), and a loop restored from it continues bit for bit.

use urvm::control_loop::{ControlLoopConfig, TorqueControlLoop, TorqueLaw};
use urvm::error::Result;
use urvm::planar::control::{ComputedTorque, ComputedTorqueConfig};
use urvm::planar::dynamics::{Disturbances, DynamicsParams, Plant, SaturationReport, UrvmDynamics};
use urvm::{ControlLoop, PlanarModel, Resolver, ResolverParams, Scheme, Trajectory};

const DT: f64 = 1e-3;

/// The planar law behind the embedding `v = [zeta; 0]` (one extra velocity
/// coordinate that is always 0) with the demand `[demand; t, 0]`.
#[derive(Debug, Clone)]
struct Padded {
    inner: ComputedTorque,
    demand: Vec<f64>,
    accel: Vec<f64>,
}

impl Padded {
    fn new(inner: ComputedTorque) -> Self {
        let n = inner.kc().len();
        Padded {
            inner,
            demand: vec![0.0; n + 2],
            accel: vec![0.0; n + 1],
        }
    }
    fn n(&self) -> usize {
        self.inner.kc().len()
    }
}

impl TorqueLaw<PlanarModel> for Padded {
    type Saturation = SaturationReport;
    fn check_model(&self, model: &PlanarModel) -> Result<()> {
        TorqueLaw::check_model(&self.inner, model)
    }
    fn n_velocity(&self) -> usize {
        self.n() + 1
    }
    fn n_outputs(&self) -> usize {
        self.n()
    }
    fn n_demand(&self) -> usize {
        self.n() + 2
    }
    fn lift<'a>(&self, zeta: &'a [f64], scratch: &'a mut [f64]) -> &'a [f64] {
        let n = self.n();
        scratch[..n].copy_from_slice(zeta);
        scratch[n] = 0.0;
        scratch
    }
    fn step(
        &mut self,
        t: f64,
        x: &[f64],
        v: &[f64],
        x_d: &[f64],
        v_d: &[f64],
        a_d: &[f64],
        tau: &mut [f64],
    ) -> Result<SaturationReport> {
        let n = self.n();
        assert_eq!((v.len(), v_d.len(), a_d.len()), (n + 1, n + 1, n + 1));
        assert_eq!((v[n], v_d[n], a_d[n]), (0.0, 0.0, 0.0));
        let sat = self
            .inner
            .step(x, &v[..n], x_d, &v_d[..n], &a_d[..n], tau)?;
        self.demand[..n].copy_from_slice(self.inner.demand());
        self.demand[n] = t;
        self.demand[n + 1] = 0.0;
        self.accel[..n].copy_from_slice(self.inner.commanded_acceleration());
        self.accel[n] = 0.0;
        Ok(sat)
    }
    fn demand(&self) -> &[f64] {
        &self.demand
    }
    fn commanded_acceleration(&self) -> &[f64] {
        &self.accel
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn memory<L: TorqueLaw<PlanarModel>>(c: &TorqueControlLoop<PlanarModel, L>) -> Vec<f64> {
    let mut m = vec![0.0; c.memory_len()];
    c.save_memory(&mut m).unwrap();
    m
}

#[test]
fn a_lifted_law_commands_the_planar_loop_bit_for_bit_and_its_memory_continues() {
    let model = PlanarModel::default();
    let params = DynamicsParams::for_model(&model);
    let resolver = Resolver::new(
        model.clone(),
        ResolverParams::paper(&model, Scheme::DexterousStrict),
    )
    .unwrap();
    let law = ComputedTorque::new(&model, &params, ComputedTorqueConfig::default()).unwrap();
    let mut plain =
        ControlLoop::new(resolver.clone(), law.clone(), ControlLoopConfig::default()).unwrap();
    let mut padded =
        TorqueControlLoop::new(resolver, Padded::new(law), ControlLoopConfig::default()).unwrap();
    let n = model.n_dof();
    assert_eq!(
        padded.memory_len(),
        ControlLoop::memory_len_for(n) + 1 + 2,
        "one extra commanded-acceleration entry, two extra demand entries"
    );
    assert_eq!(padded.n_velocity(), n + 1);
    let q0 = model.paper_initial_state();
    let fk = model.forward_kinematics(&q0);
    let traj = Trajectory::paper([fk[0], fk[1]], 2.0).unwrap();
    let dynamics = UrvmDynamics::new(&model, params.clone()).unwrap();
    let mut plant = Plant::new(dynamics, &q0, &vec![0.0; n]).unwrap();
    let mut v = vec![0.0; n + 1];
    let mut restored: Option<TorqueControlLoop<PlanarModel, Padded>> = None;
    for k in 0..400 {
        let t = k as f64 * DT;
        let cmd = traj.sample(t);
        v[..n].copy_from_slice(plant.qd());
        let a = plain.tick(plant.q(), plant.qd(), &cmd, DT, false).unwrap();
        let b = padded.tick_at(t, plant.q(), &v, &cmd, DT, false).unwrap();
        assert_eq!(a.saturation, b.saturation, "tick {k}");
        assert_eq!(a.diagnostics.rho.to_bits(), b.diagnostics.rho.to_bits());
        assert_eq!(bits(plain.tau()), bits(padded.tau()), "tick {k}");
        assert_eq!(bits(plain.q_d()), bits(padded.q_d()));
        assert_eq!(bits(plain.qdd_d()), bits(padded.qdd_d()));
        assert_eq!(bits(plain.demand()), bits(&padded.demand()[..n]));
        assert_eq!(padded.demand()[n], t);
        assert_eq!(padded.command(), &cmd);
        if let Some(r) = restored.as_mut() {
            r.tick_at(t, plant.q(), &v, &cmd, DT, false).unwrap();
            assert_eq!(bits(&memory(r)), bits(&memory(&padded)), "tick {k}");
        }
        if k == 150 {
            let saved = memory(&padded);
            let mut r = padded.clone();
            r.reset();
            r.restore_memory(&saved).unwrap();
            assert_eq!(bits(&memory(&r)), bits(&saved));
            // A demand entry the layout holds, forged non-finite: refused,
            // nothing changed.
            let mut bad = saved.clone();
            bad[2 + 2 * n + 4 * n + n + n] = f64::NAN;
            assert!(r.restore_memory(&bad).is_err());
            assert_eq!(bits(&memory(&r)), bits(&saved));
            restored = Some(r);
        }
        plant
            .rk4_step(DT, plain.tau(), &Disturbances::NONE)
            .unwrap();
    }
}
