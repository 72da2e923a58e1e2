//! The planar vehicle's deployable controller of Fig. 3: the core's
//! torque-level loop ([`TorqueControlLoop`]) on the planar model with the
//! computed-torque law of Eq. 22 ([`ComputedTorque`]), `q = x_d`,
//! `q' = zeta_d` (the resolver's velocity is the generalised velocity).
//!
//! One tick ([`ControlLoop::tick`]) at the measured `(q, q')` with the
//! pilot's command `(x_p,d, x_p,d')` (WORLD frame, m and m/s): the reference
//! `q_d(t_k)`, `q'_d(t_k)` of the resolver, `q''_d(t_k)` by backward
//! difference (or the Hermite of [`Interpolation::Hermite`]),
//! `tau = M_hat (q''_d + K_v (q'_d - q') + K_c (q_d - q)) + xi_hat` (Eq. 22)
//! at the measured state, clipped, and `q_d(t_k+1)` by the integrator. The
//! defaults are what `urvm_control_loop_step` (C) does, bit for bit; the
//! controller FMU runs one tick per `fmi2DoStep`. The saved memory is
//! [`crate::control_loop::torque_memory`]'s layout, `10 n_dof + 41` entries
//! ([`ControlLoop::memory_len_for`]).
//!
//! This file holds what the planar model adds to the core: the law as a
//! [`TorqueLaw`], its saturation report as [`ChannelFlags`], and the
//! command's record ([`CommandRecord`] for [`TaskSample`]).

use crate::control_loop::{ChannelFlags, CommandRecord, TorqueControlLoop, TorqueLaw};
pub use crate::control_loop::{ControlLoopConfig, Interpolation, StepTimes};
use crate::error::{check_finite, Error, Result};
use crate::planar::control::ComputedTorque;
use crate::planar::dynamics::SaturationReport;
use crate::planar::model::PlanarModel;
use crate::planar::trajectory::TaskSample;

/// The planar vehicle's controller (Fig. 3: "RR" and "MC"): the resolver on
/// the planar model and computed torque (Eq. 22).
pub type ControlLoop = TorqueControlLoop<PlanarModel, ComputedTorque>;

/// What one tick of the planar controller decided.
pub type Tick = crate::control_loop::Tick<SaturationReport>;

impl ControlLoop {
    /// [`ControlLoop::memory_len`] for `n_dof` coordinates: `10 n_dof + 41`
    /// (the layout of [`crate::control_loop::torque_memory`] with the planar
    /// model's dimensions).
    pub const fn memory_len_for(n_dof: usize) -> usize {
        10 * n_dof + 41
    }
}

impl ChannelFlags for SaturationReport {
    fn bits(&self) -> u64 {
        SaturationReport::bits(self)
    }
    fn from_bits(bits: u64) -> Self {
        SaturationReport::from_bits(bits)
    }
}

impl CommandRecord for PlanarModel {
    /// `[x, y, alpha]`.
    const END_EFFECTOR_LEN: usize = 3;
    /// Position, velocity and acceleration, two each.
    const REFERENCE_LEN: usize = 6;
    fn check_reference(r: &TaskSample) -> Result<()> {
        check_finite("command position", &r.position)?;
        check_finite("command velocity", &r.velocity)
    }
    fn write_reference(r: &TaskSample, out: &mut [f64]) {
        out[..2].copy_from_slice(&r.position);
        out[2..4].copy_from_slice(&r.velocity);
        out[4..].copy_from_slice(&r.acceleration);
    }
    fn read_reference(v: &[f64]) -> TaskSample {
        TaskSample {
            position: [v[0], v[1]],
            velocity: [v[2], v[3]],
            acceleration: [v[4], v[5]],
        }
    }
}

impl TorqueLaw<PlanarModel> for ComputedTorque {
    type Saturation = SaturationReport;

    fn check_model(&self, model: &PlanarModel) -> Result<()> {
        crate::error::check_len(
            "the controller's gains (n_dof)",
            model.n_dof(),
            self.kc().len(),
        )?;
        if self.estimate().model() != model {
            return Err(Error::invalid(
                "controller",
                "its model's geometry differs from the resolver's",
            ));
        }
        Ok(())
    }
    fn n_velocity(&self) -> usize {
        self.kc().len()
    }
    fn n_outputs(&self) -> usize {
        self.kc().len()
    }
    /// Eq. 22; the planar law's environment estimate does not depend on `t`.
    fn step(
        &mut self,
        _t: f64,
        q: &[f64],
        qd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
        tau: &mut [f64],
    ) -> Result<SaturationReport> {
        ComputedTorque::step(self, q, qd, q_d, qd_d, qdd_d, tau)
    }
    fn demand(&self) -> &[f64] {
        ComputedTorque::demand(self)
    }
    fn commanded_acceleration(&self) -> &[f64] {
        ComputedTorque::commanded_acceleration(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::control::ComputedTorqueConfig;
    use crate::planar::dynamics::DynamicsParams;
    use crate::resolver::{Resolver, ResolverParams, Scheme};

    /// The layout's general length equals the planar closed form.
    #[test]
    fn memory_len_is_the_closed_form() {
        for links in [1usize, 3, 5] {
            let model = PlanarModel::new(0.5, &vec![0.7; links]).unwrap();
            let r = Resolver::new(
                model.clone(),
                ResolverParams::paper(&model, Scheme::DexterousStrict),
            )
            .unwrap();
            let law = ComputedTorque::new(
                &model,
                &DynamicsParams::for_model(&model),
                ComputedTorqueConfig::default(),
            )
            .unwrap();
            let c = ControlLoop::new(r, law, ControlLoopConfig::default()).unwrap();
            assert_eq!(c.memory_len(), ControlLoop::memory_len_for(links + 3));
        }
    }
}
