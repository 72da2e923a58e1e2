//! The kinematic-level controller of any [`TaskModel`]: the redundancy
//! resolution of Fig. 3 ("RR") on the vehicle's measurements, without the
//! computed-torque law:
//! the pilot's end-effector command in, the reference configuration
//! `x_d(t_k)` and the velocity reference `zeta_d(t_k)` out (for the spatial
//! model: the commanded vehicle body velocities `nu_sel` and the joint rates;
//! for the planar one `q'_d`), for a vehicle whose own velocity controllers
//! track `zeta_d`.
//!
//! # One tick ([`KinematicControlLoop::tick`])
//! At `t_k`, with the measured configuration `x` and the command
//! `reference` (held over the tick), for the sample time `h`:
//! 1. the reference state: with [`ReferenceSource::Integrated`] (default) the
//!    loop's own `x_d(t_k)`, set to the measured `x` on the first tick after
//!    construction or [`KinematicControlLoop::reset`] (or when the caller asks
//!    for it); with [`ReferenceSource::Measured`] the measured `x` every tick;
//! 2. [`crate::resolver::Resolver::begin_step`] at `x_d(t_k)`, `zeta_d(t_k)` =
//!    the resolver's rate there (Eqs. 16, 19, ... and the limit stage);
//! 3. `x_d(t_k+1)` by the integrator over `h` (`x' = T(x) zeta`, then
//!    [`TaskModel::normalize`]; explicit Euler by default).
//!
//! This is [`super::ControlLoop`] without step 4 (Eq. 22); with the planar
//! model its `x_d`, `zeta_d` are the `q_d`, `q'_d` of a `ControlLoop` tick
//! bit for bit (tested). A tick does not allocate.
//!
//! # Transactional
//! A tick that returns `Err` leaves the loop bitwise as it was.
//!
//! # Memory
//! [`KinematicControlLoop::save_memory`] writes everything a tick reads or a
//! getter returns into [`KinematicControlLoop::memory_len`] `f64`s (layout in
//! [`super::kinematic_memory`]); [`KinematicControlLoop::restore_memory`]
//! checks such a buffer and refuses anything a loop could not have written,
//! without changing the loop. The resolver parameters are not memory.

use super::kinematic_memory::{self, KinematicFrame, StationMemory};
use super::Integrator;
use super::ReferenceGenerator;
use super::ReferenceSource;
use crate::error::{Error, Result};
use crate::resolver::{Diagnostics, Resolver};
use crate::task_model::TaskModel;

/// The kinematic-level controller of the model `M`: see the module docs.
/// [`KinematicControlLoop::tick`] and the memory functions do not allocate.
#[derive(Debug, Clone)]
pub struct KinematicControlLoop<M: TaskModel> {
    reference: ReferenceGenerator<M>,
    source: ReferenceSource,
    cur: KinematicFrame,
    next: KinematicFrame,
}

impl<M: TaskModel> KinematicControlLoop<M>
where
    M::Station: StationMemory,
{
    /// A loop of `resolver` whose reference comes from `source`, integrated
    /// with `integrator` (the deployable default: [`ReferenceSource::Integrated`]
    /// and [`Integrator::Euler`]).
    pub fn new(resolver: Resolver<M>, source: ReferenceSource, integrator: Integrator) -> Self {
        let (nc, n) = (resolver.model().n_coords(), resolver.model().n_dof());
        KinematicControlLoop {
            reference: ReferenceGenerator::new(resolver, integrator),
            source,
            cur: KinematicFrame::new(nc, n),
            next: KinematicFrame::new(nc, n),
        }
    }

    /// Where the reference state comes from.
    pub fn source(&self) -> ReferenceSource {
        self.source
    }

    /// Length of a configuration (`x`, `x_d`).
    pub fn n_coords(&self) -> usize {
        self.cur.x.len()
    }

    /// Length of a velocity (`zeta_d`).
    pub fn n_dof(&self) -> usize {
        self.cur.zeta.len()
    }

    /// The resolver.
    pub fn resolver(&self) -> &Resolver<M> {
        self.reference.resolver()
    }

    /// The resolver, mutably (a retune with
    /// [`crate::resolver::Resolver::set_params`]).
    pub fn resolver_mut(&mut self) -> &mut Resolver<M> {
        self.reference.resolver_mut()
    }

    /// The model.
    pub fn model(&self) -> &M {
        self.reference.resolver().model()
    }

    /// Forget everything: the next tick starts again from its measurement and
    /// the resolver's memory is cleared; the outputs are zero.
    pub fn reset(&mut self) {
        self.reference.reset();
        self.cur.clear();
        self.next.clear();
    }

    /// Whether the loop has a reference state (a tick since construction or
    /// reset).
    pub fn has_reference(&self) -> bool {
        self.reference.is_primed()
    }

    /// `x_d(t_k)` of the last tick.
    pub fn x_d(&self) -> &[f64] {
        &self.cur.x
    }

    /// `zeta_d(t_k)` of the last tick (for the spatial model `[nu_sel; q'_d]`).
    pub fn zeta_d(&self) -> &[f64] {
        &self.cur.zeta
    }

    /// The reference state the next tick starts from (`x_d(t_k+1)`).
    pub fn integrated_reference(&self) -> &[f64] {
        self.reference.state()
    }

    /// The resolver's diagnostics of the last tick.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.cur.diagnostics
    }

    /// One tick at the measured configuration `x` with the pilot's command
    /// `reference` for a sample time `h` (s): see the module docs.
    /// `reset_reference` sets `x_d` to the measured `x` first. Returns the
    /// diagnostics at `x_d(t_k)`. On error nothing changes.
    pub fn tick(
        &mut self,
        x: &[f64],
        reference: &M::Reference,
        h: f64,
        reset_reference: bool,
    ) -> Result<Diagnostics> {
        let from_measurement = reset_reference || self.source == ReferenceSource::Measured;
        let r = *reference;
        let info = self.reference.prepare(x, from_measurement, 0.0, h, |_| r)?;
        let finite = self.reference.rate().iter().all(|v| v.is_finite())
            && diagnostics_are_finite(&info.diagnostics);
        if !finite {
            self.reference.rollback();
            return Err(Error::Numerical {
                what: "the velocity reference or the diagnostics are not finite".into(),
            });
        }
        let f = &mut self.next;
        f.x.copy_from_slice(self.reference.state_at_start());
        f.zeta.copy_from_slice(self.reference.rate());
        f.h = h;
        f.diagnostics = info.diagnostics;
        std::mem::swap(&mut self.cur, &mut self.next);
        self.reference.commit();
        Ok(self.cur.diagnostics)
    }

    /// Number of `f64` of a saved memory (see [`super::kinematic_memory`]).
    pub fn memory_len(&self) -> usize {
        kinematic_memory::memory_len::<M::Station>(self.n_coords(), self.n_dof())
    }

    /// Write the loop's memory into `buf` (exactly
    /// [`KinematicControlLoop::memory_len`] long). Does not allocate.
    pub fn save_memory(&self, buf: &mut [f64]) -> Result<()> {
        crate::error::check_len("memory buffer", self.memory_len(), buf.len())?;
        kinematic_memory::save(
            buf,
            self.reference.is_primed(),
            self.reference.state(),
            &self.cur,
            &self.resolver().memory(),
        );
        Ok(())
    }

    /// Continue from a memory written by [`KinematicControlLoop::save_memory`]
    /// of a loop with the same model and parameters. A buffer of the wrong
    /// length, layout or flags, with a non-finite value or a configuration the
    /// model refuses, is refused and nothing changes. Does not allocate.
    pub fn restore_memory(&mut self, buf: &[f64]) -> Result<()> {
        crate::error::check_len("memory buffer", self.memory_len(), buf.len())?;
        let (nc, n) = (self.n_coords(), self.n_dof());
        let parsed = kinematic_memory::parse::<M::Station>(buf, nc, n)?;
        let model = self.reference.resolver().model();
        if parsed.primed {
            model.check_state(parsed.state)?;
            model.check_state(parsed.x)?;
        }
        if let Some(s) = parsed.memory.prev_pose.as_ref() {
            model.check_station(s)?;
        }
        self.cur.x.copy_from_slice(parsed.x);
        self.cur.zeta.copy_from_slice(parsed.zeta);
        self.cur.h = parsed.h;
        self.cur.diagnostics = parsed.diagnostics;
        self.reference
            .restore(parsed.state, parsed.zeta, parsed.primed);
        self.reference.resolver_mut().set_memory(parsed.memory);
        Ok(())
    }
}

fn diagnostics_are_finite(d: &Diagnostics) -> bool {
    let scalars = [
        d.rho,
        d.sigma_min,
        d.k,
        d.gamma,
        d.rho_dot,
        d.damping,
        d.task_scale,
        d.task_residual,
    ];
    scalars
        .iter()
        .chain(&d.end_effector)
        .chain(&d.ep)
        .chain(&d.es)
        .all(|v| v.is_finite())
        && (d.conflict.is_nan() || d.conflict.is_finite())
}
