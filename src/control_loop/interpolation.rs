//! The reference of the torque-level controller within one step
//! ([`super::TorqueControlLoop`]): the times of a step ([`StepTimes`]), how
//! `(x_d, zeta_d, zeta_d')` is taken between the step's ends
//! ([`Interpolation`]) and its evaluation at a point of the step
//! ([`Interp`]).
//!
//! Both interpolations work coordinate by coordinate on a configuration whose
//! rate is its velocity (`x' = zeta`, the planar model's `q' = q'`);
//! the backward difference at the step's start (`s = 0`), which is what one
//! deployable tick reads, only on velocities, for any model.

use crate::error::{Error, Result};

/// The reference within a step and its acceleration `zeta_d'`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// `x_d(t_k + s) = x_d,k + s zeta_d,k`, `zeta_d = zeta_d,k` and
    /// `zeta_d' = (zeta_d,k - zeta_d,k-1) / h` (0 at the first tick): causal,
    /// what a controller on a vehicle can do.
    #[default]
    BackwardDifference,
    /// The cubic Hermite between `(x_d, zeta_d)` at `t_k` and at `t_k + h`
    /// (the rate there previewed with the command at `t_k + h`); its second
    /// derivative is `zeta_d'`. Only with an integrated reference
    /// ([`super::ReferenceSource::Integrated`]) and a model whose
    /// configuration is its velocity's integral (`n_coords = n_dof`).
    Hermite,
}

/// The times of one step of the loop: it starts at `t` and lasts `h`; the
/// next one starts at `t_next` (`t + h` up to rounding, e.g. `(k + 1) dt`)
/// and lasts `h_next` (the rate at the step's end is previewed with these,
/// [`Interpolation::Hermite`] only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepTimes {
    /// Start (s).
    pub t: f64,
    /// Length (s), > 0.
    pub h: f64,
    /// Start of the next step (s).
    pub t_next: f64,
    /// Length of the next step (s), > 0.
    pub h_next: f64,
}

impl StepTimes {
    /// Step `k` of a fixed step `dt`: `t = k dt`, `t_next = (k + 1) dt`.
    pub fn uniform(k: u64, dt: f64) -> Self {
        StepTimes {
            t: k as f64 * dt,
            h: dt,
            t_next: (k + 1) as f64 * dt,
            h_next: dt,
        }
    }

    /// A single step of `h` at `t`, followed by another of `h`.
    pub fn single(t: f64, h: f64) -> Self {
        StepTimes {
            t,
            h,
            t_next: t + h,
            h_next: h,
        }
    }

    /// Refuse a non-finite or non-positive `h_next` (`h` is checked by the
    /// reference generator).
    pub(crate) fn check(&self) -> Result<()> {
        if !self.h_next.is_finite() {
            return Err(Error::NonFinite { what: "h_next" });
        }
        if self.h_next <= 0.0 {
            return Err(Error::invalid(
                "h_next",
                format!("must be > 0, got {:e}", self.h_next),
            ));
        }
        Ok(())
    }
}

/// `zeta_d'(t_k)` into `acc` per `interpolation`: the backward difference
/// `(v0 - v_prev) / h`, or the Hermite's second derivative at the step's
/// start `(6 (q1 - q0) - h (4 v0 + 2 v1)) / h^2`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn start_acceleration(
    interpolation: Interpolation,
    h: f64,
    q0: &[f64],
    q1: &[f64],
    v0: &[f64],
    v1: &[f64],
    v_prev: &[f64],
    acc: &mut [f64],
) {
    for i in 0..acc.len() {
        acc[i] = match interpolation {
            Interpolation::BackwardDifference => (v0[i] - v_prev[i]) / h,
            Interpolation::Hermite => {
                let dp = q1[i] - q0[i];
                (6.0 * dp - h * (4.0 * v0[i] + 2.0 * v1[i])) / (h * h)
            }
        };
    }
}

/// The reference over one step: cubic Hermite between `(q0, v0)` and
/// `(q1, v1)`, or (`measured`) the linear extrapolation of `(q0, v0)` with the
/// backward-difference acceleration `(v0 - v_prev) / h`.
pub(crate) struct Interp<'a> {
    pub(crate) h: f64,
    pub(crate) measured: bool,
    pub(crate) q0: &'a [f64],
    pub(crate) v0: &'a [f64],
    pub(crate) q1: &'a [f64],
    pub(crate) v1: &'a [f64],
    pub(crate) v_prev: &'a [f64],
}

impl Interp<'_> {
    /// `(x_d, zeta_d, zeta_d')` at `s` seconds into the step (all of one
    /// length: a configuration whose rate is its velocity).
    pub(crate) fn at(&self, s: f64, qs: &mut [f64], vs: &mut [f64], acc: &mut [f64]) {
        let h = self.h;
        for i in 0..qs.len() {
            if self.measured {
                qs[i] = self.q0[i] + s * self.v0[i];
                vs[i] = self.v0[i];
                acc[i] = (self.v0[i] - self.v_prev[i]) / h;
                continue;
            }
            let (p0, m0, m1) = (self.q0[i], self.v0[i], self.v1[i]);
            let dp = self.q1[i] - p0;
            let a0 = (6.0 * dp - h * (4.0 * m0 + 2.0 * m1)) / (h * h);
            let j = (6.0 * h * (m0 + m1) - 12.0 * dp) / (h * h * h);
            qs[i] = p0 + s * (m0 + s * (0.5 * a0 + s * j / 6.0));
            vs[i] = m0 + s * (a0 + 0.5 * j * s);
            acc[i] = a0 + j * s;
        }
    }
}
