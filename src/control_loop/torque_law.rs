//! What the torque-level controller ([`super::TorqueControlLoop`]) needs from
//! a model's control law: the paper's Eq. 22 generalised,
//! `tau = M_hat(x) (zeta_d' + K_v e' + K_p e) + n_hat(x, v)`, from the
//! reference `(x_d, v_d, v_d')` and the measured state `(x, v)` to the
//! actuator command, clipped to the actuators' limits and flagged.
//!
//! The reference comes from the resolver in its velocity coordinates `zeta`
//! ([`crate::task_model::TaskModel::n_dof`]); the law works in the model's
//! generalised velocity `v` (the dynamics' coordinates), which
//! [`TorqueLaw::lift`] maps `zeta` into: the identity for the planar model
//! (`zeta = v = q'`), the embedding of the commanded body-velocity components
//! into the full body twist for a spatial model that commands fewer than six.

use std::fmt::Debug;

use crate::error::Result;
use crate::task_model::TaskModel;

/// The channels of an actuator command the limits clipped, as a bit mask
/// (bit `c` for channel `c` of `tau`; at most 64 channels).
pub trait ChannelFlags: Copy + Debug + Default + PartialEq {
    /// The mask.
    fn bits(&self) -> u64;
    /// The flags of a mask (as [`ChannelFlags::bits`] gives).
    fn from_bits(bits: u64) -> Self;
}

/// A model's computed-torque law (Eq. 22) for the resolver's model `M`: see
/// the module docs. [`TorqueLaw::step`] does not allocate.
pub trait TorqueLaw<M: TaskModel>: Clone + Debug {
    /// Which channels of `tau` the limits clipped.
    type Saturation: ChannelFlags;

    /// Refuse a law built for another model than the resolver's (other
    /// geometry, other dimensions).
    fn check_model(&self, model: &M) -> Result<()>;
    /// Length of the generalised velocity `v` (measured and lifted).
    fn n_velocity(&self) -> usize;
    /// Length of the actuator command `tau`.
    fn n_outputs(&self) -> usize;
    /// Length of the command before saturation ([`TorqueLaw::demand`]): `tau`'s
    /// by default; a law that allocates a wrench to thrusters demands the
    /// generalised force (`6 + l`) and outputs thrusts.
    fn n_demand(&self) -> usize {
        self.n_outputs()
    }
    /// The generalised velocity of the resolver's `zeta` (`n_dof` long): the
    /// identity (`zeta` itself) by default; otherwise written into `scratch`
    /// ([`TorqueLaw::n_velocity`] long) and returned.
    fn lift<'a>(&self, zeta: &'a [f64], scratch: &'a mut [f64]) -> &'a [f64] {
        let _ = scratch;
        zeta
    }
    /// Eq. 22 at time `t` (s: for what the law assumes of the environment,
    /// e.g. a current) at the measured state `(x, v)` tracking
    /// `(x_d, v_d, a_d)`: `tau` written (clipped if the law is configured
    /// to), the clipped channels returned. Refuses inputs of the wrong length
    /// or not finite.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        t: f64,
        x: &[f64],
        v: &[f64],
        x_d: &[f64],
        v_d: &[f64],
        a_d: &[f64],
        tau: &mut [f64],
    ) -> Result<Self::Saturation>;
    /// The command of the last step before saturation
    /// ([`TorqueLaw::n_demand`] long).
    fn demand(&self) -> &[f64];
    /// The commanded acceleration of the last step,
    /// `a_d + K_v (v_d - v) + K_p e` ([`TorqueLaw::n_velocity`] long).
    fn commanded_acceleration(&self) -> &[f64];
}
