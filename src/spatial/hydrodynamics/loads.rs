//! The per-body output for the rigid-body engine: an extra 6x6 inertia and
//! an external wrench for the vehicle and every arm body (module docs of
//! [`crate::spatial::hydrodynamics`]).
//!
//! Body 0 is the vehicle, in `{b}`; body `i` (`1..=l`) is arm body `i`, in
//! the frame of arm joint `i`'s child link ([`crate::spatial::model`]). Each
//! body carries the cylinders rigidly attached to it; the vehicle also has
//! Fossen's `M_A`, `D(nu_r)` and `g(eta)`. For every body `b`, with its
//! attitude `R_b` (`body -> {n}`) and twist `nu_b = [v; w]` in its own frame:
//!
//! * inertia `M_A,b`: the vehicle's `M_A` plus its cylinders' added inertia,
//!   or the sum of the body's cylinders' (constant);
//! * wrench `M_A,b nu_c,b' - C_A(nu_r,b) nu_r,b - sum_cyl (D_cyl(nu_r,b) nu_r,b + g_cyl(R_b))`,
//!   for the vehicle also `- D(nu_r) nu_r - g(eta)`, with
//!   `nu_r,b = nu_b - [R_b^T v_c; 0]`; `C_A` is
//!   [`crate::spatial::hydrodynamics::m2c`] of the body's total added inertia
//!   (it is linear in the inertia, so this is the sum over the parts).
//!
//! Gravity: [`Weight::Included`] puts each body's weight (`m g` at its centre
//! of mass, from the [`SpatialModel`]: the masses the engine integrates, so
//! the vehicle's is the base link with everything folded into it) into the
//! wrench, as in Fossen's `g(eta)`; [`Weight::LeftToEngine`] leaves it out
//! (buoyancy only), for an engine that applies gravity itself. Exactly one of
//! the two must apply it. Buoyancy always comes from the hydrodynamic
//! parameters.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::error::{check_len, Error, Result};
use crate::spatial::hydrodynamics::coriolis::momentum_kirchhoff_force;
use crate::spatial::hydrodynamics::{Cylinder, OceanCurrent, Restoring, VehicleHydrodynamics};
use crate::spatial::model::SpatialModel;

/// Who applies the bodies' weight (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weight {
    /// The wrenches contain weight and buoyancy.
    Included,
    /// The wrenches contain buoyancy only.
    LeftToEngine,
}

/// The cylinders of one arm body.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinkHydro {
    /// The body's cylinders, in the body's frame.
    pub cylinders: Vec<Cylinder>,
}

/// The state of one body as the engine knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Attitude, body frame -> `{n}`.
    pub rotation: Matrix3<f64>,
    /// Spatial velocity `[v; w]` of the body frame's origin, in the body
    /// frame (m/s, rad/s).
    pub twist: Vector6<f64>,
}

/// Hydrodynamic loads of a vehicle-arm system (immutable; the wrenches are
/// written into a [`HydroWorkspace`]).
#[derive(Debug, Clone, PartialEq)]
pub struct HydroLoads {
    vehicle: VehicleHydrodynamics,
    vehicle_cylinders: Vec<Cylinder>,
    links: Vec<LinkHydro>,
    /// Weight of arm body `i` at its centre of mass, when included.
    link_weights: Vec<Option<Restoring>>,
    current: OceanCurrent,
    inertias: Vec<Matrix6<f64>>,
}

/// The wrenches of one evaluation, one per body, sized at construction.
#[derive(Debug, Clone, PartialEq)]
pub struct HydroWorkspace {
    wrenches: Vec<Vector6<f64>>,
}

impl HydroWorkspace {
    /// The wrench on each body from the last [`HydroLoads::evaluate`].
    pub fn wrenches(&self) -> &[Vector6<f64>] {
        &self.wrenches
    }
}

impl HydroLoads {
    /// The loads of `model`'s bodies: the vehicle's terms and cylinders, and
    /// one [`LinkHydro`] per arm joint (`links.len()` must be
    /// `model.n_joints()`), in the current `current`; `gravity` (m/s^2) for
    /// the bodies' weight when `weight` is [`Weight::Included`].
    pub fn new(
        model: &SpatialModel,
        mut vehicle: VehicleHydrodynamics,
        vehicle_cylinders: Vec<Cylinder>,
        links: Vec<LinkHydro>,
        current: OceanCurrent,
        weight: Weight,
        gravity: f64,
    ) -> Result<Self> {
        check_len("hydrodynamic links", model.n_joints(), links.len())?;
        if !(gravity.is_finite() && gravity >= 0.0) {
            return Err(Error::invalid("gravity", "must be finite and >= 0"));
        }
        let link_weights = match weight {
            Weight::Included => model
                .joints()
                .iter()
                .map(|j| {
                    Restoring::new(
                        "link weight",
                        j.body.mass * gravity,
                        0.0,
                        j.body.com,
                        Vector3::zeros(),
                    )
                    .map(Some)
                })
                .collect::<Result<Vec<_>>>()?,
            Weight::LeftToEngine => vec![None; model.n_joints()],
        };
        // The weight the engine integrates is the model's (the vehicle body
        // with every link folded into it), not the hull's alone.
        let r = *vehicle.restoring();
        let (w, cog) = match weight {
            Weight::Included => (model.vehicle().mass * gravity, model.vehicle().com),
            Weight::LeftToEngine => (0.0, *r.cog()),
        };
        vehicle = vehicle.with_restoring(Restoring::new(
            "vehicle restoring",
            w,
            r.buoyancy(),
            cog,
            *r.cob(),
        )?);
        // Symmetrised once, so that `C_A(nu) nu` can be taken from the
        // momentum `M_A nu` ([`momentum_kirchhoff_force`]).
        let sym = |m: Matrix6<f64>| (m + m.transpose()) * 0.5;
        let mut inertias = Vec::with_capacity(links.len() + 1);
        inertias.push(sym(vehicle_cylinders
            .iter()
            .fold(*vehicle.added_inertia(), |m, c| m + c.added_inertia())));
        for l in &links {
            inertias.push(sym(l
                .cylinders
                .iter()
                .fold(Matrix6::zeros(), |m, c| m + c.added_inertia())));
        }
        Ok(HydroLoads {
            vehicle,
            vehicle_cylinders,
            links,
            link_weights,
            current,
            inertias,
        })
    }

    /// Number of bodies (`1 + l`).
    pub fn n_bodies(&self) -> usize {
        self.inertias.len()
    }

    /// The vehicle's terms (with the weight removed under
    /// [`Weight::LeftToEngine`]).
    pub fn vehicle(&self) -> &VehicleHydrodynamics {
        &self.vehicle
    }

    /// The current.
    pub fn current(&self) -> &OceanCurrent {
        &self.current
    }

    /// Replace the current (the terms are unchanged: only `nu_r` and
    /// `nu_c'` of the next evaluations depend on it).
    pub fn set_current(&mut self, current: OceanCurrent) {
        self.current = current;
    }

    /// The extra inertia of each body (constant, symmetric; body frame,
    /// about its origin, linear first).
    pub fn added_inertias(&self) -> &[Matrix6<f64>] {
        &self.inertias
    }

    /// A workspace for [`HydroLoads::evaluate`].
    pub fn workspace(&self) -> HydroWorkspace {
        HydroWorkspace {
            wrenches: vec![Vector6::zeros(); self.n_bodies()],
        }
    }

    /// The wrench on every body at time `t` (s) for the bodies' `states`
    /// (one per body, vehicle first), written into `ws` and returned.
    /// Refuses a wrong number of states or workspace size, and non-finite
    /// states or time. Does not allocate.
    pub fn evaluate<'w>(
        &self,
        ws: &'w mut HydroWorkspace,
        t: f64,
        states: &[BodyState],
    ) -> Result<&'w [Vector6<f64>]> {
        self.wrenches(ws, t, states, false)
    }

    /// [`HydroLoads::evaluate`] plus `C_A,b(nu_b) nu_b` on every body: the
    /// fluid wrench for a rigid-body engine that carries each body's added
    /// inertia `M_A,b` in its inertia, whose velocity product then holds
    /// `C_A,b(nu_b) nu_b` already (Kirchhoff's form, Fossen 2021,
    /// Eqs. 6.43-6.44). The two Coriolis terms are taken together,
    /// `C_A(nu_b) nu_b - C_A(nu_r,b) nu_r,b`, which vanishes in still water
    /// (`nu_r,b = nu_b`) and is then not computed.
    pub fn evaluate_for_engine<'w>(
        &self,
        ws: &'w mut HydroWorkspace,
        t: f64,
        states: &[BodyState],
    ) -> Result<&'w [Vector6<f64>]> {
        self.wrenches(ws, t, states, true)
    }

    /// [`HydroLoads::evaluate`] (`engine_kirchhoff` false) or
    /// [`HydroLoads::evaluate_for_engine`] (true). The current and its rate
    /// are read once for all bodies.
    fn wrenches<'w>(
        &self,
        ws: &'w mut HydroWorkspace,
        t: f64,
        states: &[BodyState],
        engine_kirchhoff: bool,
    ) -> Result<&'w [Vector6<f64>]> {
        check_len("body states", self.n_bodies(), states.len())?;
        check_len("hydrodynamic workspace", self.n_bodies(), ws.wrenches.len())?;
        for s in states {
            if !(s.rotation.iter().all(|v| v.is_finite()) && s.twist.iter().all(|v| v.is_finite()))
            {
                return Err(Error::NonFinite { what: "body state" });
            }
        }
        let (v_c, v_c_rate) = (self.current.velocity(t)?, self.current.rate(t)?);
        let still = v_c == Vector3::zeros() && v_c_rate == Vector3::zeros();
        for (b, s) in states.iter().enumerate() {
            let (cylinders, extra) = if b == 0 {
                (&self.vehicle_cylinders[..], None)
            } else {
                (
                    &self.links[b - 1].cylinders[..],
                    self.link_weights[b - 1].as_ref(),
                )
            };
            let m_a = &self.inertias[b];
            // nu_r = nu - [R^T v_c; 0], nu_c' = [R^T v_c' - w x R^T v_c; 0]
            // (the current's terms, [`OceanCurrent::relative_twist`] and
            // [`OceanCurrent::body_twist_rate`]).
            let (nu_r, nu_c_rate) = if still {
                (s.twist, None)
            } else {
                let rt = s.rotation.transpose();
                let vb = rt * v_c;
                let omega = Vector3::new(s.twist[3], s.twist[4], s.twist[5]);
                let a = rt * v_c_rate - omega.cross(&vb);
                let nu_c = Vector6::new(vb.x, vb.y, vb.z, 0.0, 0.0, 0.0);
                (
                    s.twist - nu_c,
                    Some(Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0)),
                )
            };
            let mut lhs = match (engine_kirchhoff, still) {
                (true, true) => Vector6::zeros(),
                (true, false) => {
                    momentum_kirchhoff_force(&(m_a * nu_r), &nu_r)
                        - momentum_kirchhoff_force(&(m_a * s.twist), &s.twist)
                }
                (false, _) => momentum_kirchhoff_force(&(m_a * nu_r), &nu_r),
            };
            for c in cylinders {
                lhs += c.drag(&nu_r) + c.buoyancy(&s.rotation);
            }
            if b == 0 {
                lhs += self.vehicle.damping_force(&nu_r)
                    + self.vehicle.restoring().vector(&s.rotation);
            }
            if let Some(w) = extra {
                lhs += w.vector(&s.rotation);
            }
            ws.wrenches[b] = match nu_c_rate {
                Some(rate) => m_a * rate - lhs,
                None => -lhs,
            };
        }
        Ok(&ws.wrenches)
    }
}
