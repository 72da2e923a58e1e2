//! Computed-torque control of the spatial URVM: the paper's Eq. (22)
//! generalised to the floating base,
//!
//! `tau = M_hat(x) a + n_hat(x, v)`, `a = v'_d + K_v e' + K_p e`,
//!
//! with `v = [nu; q']` (`nu` the body twist in `{b}`, linear first), `M_hat`
//! the controller's rigid plus added inertia, `n_hat = C v + g - sum_b J_b^T
//! f_b` its velocity products, gravity and fluid loads (buoyancy, damping,
//! `C_A` in the relative velocity, the current it assumes). `M_hat a + n_hat`
//! is one recursive Newton-Euler pass of the controller's own model at the
//! measured state with `v' = a` and the fluid wrenches of that state
//! ([`rnea_at_body_motion`]); `M_hat` is never formed. The body wrench
//! `tau[0..6]` goes to the thrusters by [`Allocator::allocate`] (the method a
//! setting, default the box-constrained optimum), the joint rows are clipped
//! to the URDF efforts; both saturations are reported ([`SpatialCommand`]).
//!
//! # The configuration error
//! The configuration is `(p, R, q)`: `p` the vehicle origin in `{n}` (NED,
//! m), `R` its attitude (`{b} -> {n}`), `q` the joints; `p' = R v`,
//! `R' = R S(w)` with `nu = [v; w]`. The errors, six plus `l` rows:
//!
//! * position, in `{n}`: `e_p = p_d - p`, `e_p' = R_d v_d - R v`. The
//!   commanded acceleration `p'' = p''_d + K_v e_p' + K_p e_p`, with
//!   `p''_d = R_d (v'_d + w_d x v_d)`, becomes the body-frame
//!   `v' = R^T p'' - w x v` (from `p'' = R (v' + w x v)`): the position error
//!   obeys `e_p'' + K_v e_p' + K_p e_p = 0` exactly (Eq. 23 per NED axis).
//! * attitude, on SO(3), in `{b}`: `R_e = R^T R_d` (the rotation from the
//!   vehicle to its reference, in the vehicle's axes) and
//!   `e_R = log(R_e)^v = R^T log(R_d R^T)^v` (rotation vector, rad;
//!   [`orientation_error`] gives the `{n}` form). Its rate error is
//!   `e_w = R_e w_d - w`, with `R_e' = S(e_w) R_e` exactly, so that
//!   `e_R' = J_l^-1(e_R) e_w = e_w + O(|e_R| |e_w|)` (`J_l` the left Jacobian
//!   of SO(3)). Differentiating `e_w`,
//!   `e_w' = R_e w'_d - w x (R_e w_d) - w'`, so the command
//!   `w' = R_e w'_d - w x (R_e w_d) + K_v e_w + K_p e_R` gives
//!   `e_w' + K_v e_w + K_p e_R = 0` exactly, and to first order in the error
//!   Eq. (23) for `e_R`. No Euler angle appears; the error is defined at
//!   every attitude (the shorter rotation, `|e_R| <= pi`).
//! * joints: `e_q = q_d - q`, `e_q' = q'_d - q'`, `q'' = q''_d + K_v e_q' +
//!   K_p e_q` (Eq. 22 as printed).
//!
//! With the exact model, no saturation and the law evaluated continuously,
//! the plant's `v'` equals `a` (the plant's engine solves the same
//! equations), so every error row obeys Eq. (23): `e'' + K_v e' + K_p e = 0`
//! (the attitude rows to first order).
//!
//! # The controller's model and mismatch
//! The estimate is built like the plant ([`crate::spatial::plant`]) from the
//! URDF and the hydrodynamic parameters, with the masses, added masses and
//! drag scaled by a [`ModelScale`]: the rigid bodies by
//! [`RigidBodyModel::with_mass_scale`] (so their weight too; buoyancy is
//! kept), the vehicle's `M_A` and every cylinder's added-mass coefficients by
//! `added_mass`, the vehicle's linear and quadratic damping and every
//! cylinder's drag coefficients by `drag`. The fluid wrench of the estimate
//! is the plant's: `HydroLoads::evaluate` plus Kirchhoff's `C_A(nu) nu`, with
//! the bodies' weight left to the engine; the current is the one the
//! controller assumes ([`ComputedTorqueConfig::current_estimate`], still
//! water by default).
//!
//! [`SpatialComputedTorque::step`] does not allocate.

use nalgebra::{UnitQuaternion, Vector3, Vector6};

use crate::error::{check_finite, check_len, Error, Num, Result};
use crate::spatial::allocation::{Allocation, AllocationMethod, AllocationWorkspace, Allocator};
use crate::spatial::dofs::VehicleDofs;
use crate::spatial::dynamics::body_motion::{rnea_at_body_motion, update_body_motion};
use crate::spatial::dynamics::{Force, RigidBodyModel, Workspace};
use crate::spatial::hydrodynamics::coriolis::kirchhoff_force;
use crate::spatial::hydrodynamics::{
    AddedMass, BodyState, Damping, HydroLoads, HydroParams, HydroWorkspace, OceanCurrent,
    VehicleHydrodynamics, Weight,
};
use crate::spatial::model::SpatialModel;
use crate::spatial::orientation::orientation_error;
use crate::spatial::pose::VehiclePose;

/// Default position gain `K_p` (1/s^2): `omega_n^2`, `omega_n = 10 rad/s`.
pub const DEFAULT_KP: f64 = 100.0;
/// Default velocity gain `K_v` (1/s): `2 omega_n` (critically damped).
pub const DEFAULT_KV: f64 = 20.0;
/// Default wrench weights of the allocation (X Y Z K M N): the moments
/// weigh five times the forces, so that when the thrusters cannot give the
/// whole wrench the vehicle gives up translation before attitude (a moment
/// of 1 N m is made by 5 N on the thrusters' lever arms of about 0.2 m).
pub const DEFAULT_WRENCH_WEIGHTS: [f64; 6] = [1.0, 1.0, 1.0, 5.0, 5.0, 5.0];

pub use crate::model_scale::ModelScale;

/// The hydrodynamic parameters `p` with the added mass and drag scaled
/// (module docs), after [`ModelScale::check`]; an added-mass factor of 0 is
/// refused here as the vehicle's `M_A` must stay positive definite.
/// Allocates (a setup helper).
pub fn scaled_hydro(p: &HydroParams, scale: &ModelScale) -> Result<HydroParams> {
    scale.check()?;
    let v = &p.vehicle;
    let d = v.damping();
    let vehicle = VehicleHydrodynamics::new(
        AddedMass::new(
            "scaled added mass",
            v.added_mass().matrix() * scale.added_mass,
        )?,
        Damping::new(
            "scaled damping",
            d.linear().map(|x| x * scale.drag),
            d.quadratic().map(|x| x * scale.drag),
        )?,
        *v.restoring(),
        *v.reference(),
    )?;
    let mut out = p.clone();
    out.vehicle = vehicle;
    for c in &mut out.cylinders {
        let k = &mut c.coefficients;
        k.added_mass_coefficient *= scale.added_mass;
        k.axial_added_mass *= scale.added_mass;
        k.drag_coefficient *= scale.drag;
        k.linear_drag *= scale.drag;
        k.skin_friction_coefficient *= scale.drag;
    }
    Ok(out)
}

/// Diagonal gains `K_p`, `K_v`, one per row of `v = [nu; q']`: rows 0-2 the
/// NED position, 3-5 the attitude (`{b}`), then the joints.
#[derive(Debug, Clone, PartialEq)]
pub enum Gains {
    /// The same gains on every row.
    Uniform {
        /// Position gain (1/s^2, > 0).
        kp: f64,
        /// Velocity gain (1/s, > 0).
        kv: f64,
    },
    /// One gain per row, `6 + l` each.
    PerRow {
        /// Position gains (1/s^2, > 0).
        kp: Vec<f64>,
        /// Velocity gains (1/s, > 0).
        kv: Vec<f64>,
    },
}

impl Default for Gains {
    /// [`DEFAULT_KP`], [`DEFAULT_KV`] on every row.
    fn default() -> Self {
        Gains::Uniform {
            kp: DEFAULT_KP,
            kv: DEFAULT_KV,
        }
    }
}

impl Gains {
    /// Critically damped gains of natural frequency `omega_n` (rad/s):
    /// `K_p = omega_n^2`, `K_v = 2 omega_n`.
    pub fn critically_damped(omega_n: f64) -> Self {
        Gains::Uniform {
            kp: omega_n * omega_n,
            kv: 2.0 * omega_n,
        }
    }

    fn rows(&self, n: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        let (kp, kv) = match self {
            Gains::Uniform { kp, kv } => (vec![*kp; n], vec![*kv; n]),
            Gains::PerRow { kp, kv } => (kp.clone(), kv.clone()),
        };
        check_len("K_p", n, kp.len())?;
        check_len("K_v", n, kv.len())?;
        for (name, g) in [("K_p", &kp), ("K_v", &kv)] {
            if let Some(x) = g.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return Err(Error::invalid(
                    name,
                    format!("gains must be finite and > 0, got {}", Num(*x)),
                ));
            }
        }
        Ok((kp, kv))
    }
}

/// Settings of [`SpatialComputedTorque`].
#[derive(Debug, Clone, PartialEq)]
pub struct ComputedTorqueConfig {
    /// `K_p`, `K_v` (default [`Gains::default`]).
    pub gains: Gains,
    /// The estimate's factors (default: exact).
    pub model_scale: ModelScale,
    /// The allocation of the body wrench (default the box optimum).
    pub allocation: AllocationMethod,
    /// Allocation wrench weights, X Y Z K M N (default
    /// [`DEFAULT_WRENCH_WEIGHTS`]).
    pub wrench_weights: [f64; 6],
    /// The current the controller assumes (`{n}`; default still water).
    pub current_estimate: OceanCurrent,
    /// Clip the joint torques to the URDF efforts (default true).
    pub clip_joints: bool,
}

impl Default for ComputedTorqueConfig {
    fn default() -> Self {
        ComputedTorqueConfig {
            gains: Gains::default(),
            model_scale: ModelScale::default(),
            allocation: AllocationMethod::BoxOptimal,
            wrench_weights: DEFAULT_WRENCH_WEIGHTS,
            current_estimate: OceanCurrent::default(),
            clip_joints: true,
        }
    }
}

/// A state of the system: the vehicle pose, the joints and `v = [nu; q']`
/// (`6 + l`).
#[derive(Debug, Clone, Copy)]
pub struct SpatialState<'a> {
    /// Vehicle pose in `{n}`.
    pub pose: &'a VehiclePose,
    /// Joint positions (rad, m).
    pub q: &'a [f64],
    /// `v = [nu; q']` (m/s, rad/s in `{b}`; joint rates).
    pub v: &'a [f64],
}

/// The output of one [`SpatialComputedTorque::step`]; sized once.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialCommand {
    /// The configuration error `e = [e_p ({n}); e_R ({b}); e_q]` (module
    /// docs; m, rad).
    pub error: Vec<f64>,
    /// The velocity error `e' = [e_p'; e_w; e_q']` (m/s, rad/s).
    pub rate_error: Vec<f64>,
    /// The commanded acceleration `a` (`v'`, `6 + l`).
    pub acceleration: Vec<f64>,
    /// `tau = M_hat a + n_hat` before allocation and clipping (N, N m in
    /// `{b}`; joint efforts).
    pub demand: Vec<f64>,
    /// The thrusters' allocation of `demand[0..6]` (thrusts, achieved wrench,
    /// saturated thrusters); `None` without thrusters.
    pub allocation: Option<Allocation>,
    /// Joint efforts sent to the drives, clipped if configured.
    pub joint_torque: Vec<f64>,
    /// Per joint: the effort was clipped.
    pub joint_clipped: Vec<bool>,
}

impl SpatialCommand {
    /// The largest entry of `|error|` (m or rad: the tracking error a host
    /// watches).
    pub fn largest_error(&self) -> f64 {
        self.error.iter().fold(0.0f64, |m, e| m.max(e.abs()))
    }

    /// Thrusters at a limit (0 without thrusters).
    pub fn saturated_thrusters(&self) -> usize {
        self.allocation
            .as_ref()
            .map_or(0, Allocation::saturated_count)
    }

    /// Joints whose effort was clipped.
    pub fn clipped_joints(&self) -> usize {
        self.joint_clipped.iter().filter(|c| **c).count()
    }

    /// Any actuator saturated.
    pub fn saturated(&self) -> bool {
        self.saturated_thrusters() > 0 || self.clipped_joints() > 0
    }

    /// The thrusts (N; empty without thrusters).
    pub fn thrust(&self) -> &[f64] {
        self.allocation.as_ref().map_or(&[], |a| &a.thrust)
    }
}

/// Spatial computed torque (module docs).
#[derive(Debug, Clone)]
pub struct SpatialComputedTorque {
    model: RigidBodyModel,
    ws: Workspace,
    hydro: Option<(HydroLoads, HydroWorkspace)>,
    allocator: Option<(Allocator, AllocationWorkspace)>,
    method: AllocationMethod,
    /// The vehicle components the resolver commands (for the reference's
    /// embedding into the body twist).
    dofs: VehicleDofs,
    effort: Vec<f64>,
    clip_joints: bool,
    kp: Vec<f64>,
    kv: Vec<f64>,
    bodies: Vec<BodyState>,
    f_ext: Vec<Force>,
    command: SpatialCommand,
}

impl SpatialComputedTorque {
    /// The controller of the system `spatial` in the fluid of `hydro`
    /// (`None`: in vacuum, gravity 9.81 m/s^2, no thrusters: the wrench is
    /// reported, not allocated), its estimate scaled by
    /// `config.model_scale`. Refuses bad gains, factors or weights.
    pub fn new(
        spatial: &SpatialModel,
        hydro: Option<&HydroParams>,
        config: ComputedTorqueConfig,
    ) -> Result<Self> {
        let ComputedTorqueConfig {
            gains,
            model_scale,
            allocation,
            wrench_weights,
            current_estimate,
            clip_joints,
        } = config;
        model_scale.check()?;
        let nv = 6 + spatial.n_joints();
        let (kp, kv) = gains.rows(nv)?;
        let mut model = RigidBodyModel::from_spatial(spatial)?.with_mass_scale(model_scale.mass)?;
        let (hydro, allocator) = match hydro {
            Some(p) => {
                let p = scaled_hydro(p, &model_scale)?;
                let loads = p.bind(spatial, current_estimate, Weight::LeftToEngine)?;
                model = model.with_gravity(Vector3::new(0.0, 0.0, p.gravity))?;
                for (b, m) in loads.added_inertias().iter().enumerate() {
                    model.set_added_inertia(b, m)?;
                }
                let allocator = match &p.thrusters {
                    Some(t) => {
                        let a = Allocator::from_thrusters(t, &wrench_weights, &vec![1.0; t.len()])?;
                        let w = a.workspace();
                        Some((a, w))
                    }
                    None => None,
                };
                let hws = loads.workspace();
                (Some((loads, hws)), allocator)
            }
            None => (None, None),
        };
        let l = spatial.n_joints();
        let nb = model.n_bodies();
        let command = SpatialCommand {
            error: vec![0.0; nv],
            rate_error: vec![0.0; nv],
            acceleration: vec![0.0; nv],
            demand: vec![0.0; nv],
            allocation: allocator.as_ref().map(|(a, _)| a.output()),
            joint_torque: vec![0.0; l],
            joint_clipped: vec![false; l],
        };
        Ok(SpatialComputedTorque {
            ws: Workspace::new(&model),
            model,
            hydro,
            allocator,
            method: allocation,
            dofs: spatial.dofs(),
            effort: spatial.joints().iter().map(|j| j.limits.effort).collect(),
            clip_joints,
            kp,
            kv,
            bodies: vec![
                BodyState {
                    rotation: nalgebra::Matrix3::identity(),
                    twist: Vector6::zeros(),
                };
                nb
            ],
            f_ext: vec![Force::zeros(); nb],
            command,
        })
    }

    /// The vehicle components of `nu` the resolver commands (the model's).
    pub fn dofs(&self) -> VehicleDofs {
        self.dofs
    }

    /// The controller's rigid-body model (masses scaled, added inertias set).
    pub fn estimate(&self) -> &RigidBodyModel {
        &self.model
    }

    /// The controller's fluid loads, if any.
    pub fn hydro(&self) -> Option<&HydroLoads> {
        self.hydro.as_ref().map(|(h, _)| h)
    }

    /// The allocator, if there are thrusters.
    pub fn allocator(&self) -> Option<&Allocator> {
        self.allocator.as_ref().map(|(a, _)| a)
    }

    /// `K_p` per row.
    pub fn kp(&self) -> &[f64] {
        &self.kp
    }

    /// `K_v` per row.
    pub fn kv(&self) -> &[f64] {
        &self.kv
    }

    /// The last command.
    pub fn command(&self) -> &SpatialCommand {
        &self.command
    }

    /// One evaluation of the law at time `t` (s, for the assumed current)
    /// for the measured `state`, the reference `reference` (`x_d`, `v_d`)
    /// and its acceleration `a_d` (`v'_d`, `6 + l`, in the reference's body
    /// frame). Refuses wrong lengths and non-finite input; no allocation.
    pub fn step(
        &mut self,
        t: f64,
        state: &SpatialState,
        reference: &SpatialState,
        a_d: &[f64],
    ) -> Result<&SpatialCommand> {
        let l = self.effort.len();
        let nv = 6 + l;
        check_finite("time", &[t])?;
        for (what, s) in [("state", state), ("reference", reference)] {
            check_len(what, l, s.q.len())?;
            check_len(what, nv, s.v.len())?;
            check_finite(what, s.q)?;
            check_finite(what, s.v)?;
            check_finite(what, s.pose.position.as_slice())?;
            check_finite(what, s.pose.orientation.coords.as_slice())?;
        }
        check_len("reference acceleration", nv, a_d.len())?;
        check_finite("reference acceleration", a_d)?;
        self.error_and_acceleration(state, reference, a_d);
        let c = &mut self.command;
        if !c.acceleration.iter().all(|a| a.is_finite()) {
            return Err(Error::Numerical {
                what: "the commanded acceleration is not finite".into(),
            });
        }
        update_body_motion(&self.model, &mut self.ws, state.pose, state.q, state.v)?;
        let f_ext = match &mut self.hydro {
            Some((h, hws)) => {
                for (b, st) in self.bodies.iter_mut().enumerate() {
                    if let (Some((r, _)), Some(tw)) =
                        (self.ws.body_pose(b), self.ws.body_velocity(b))
                    {
                        *st = BodyState {
                            rotation: r,
                            twist: tw,
                        };
                    }
                }
                let w = h.evaluate(hws, t, &self.bodies)?;
                for (b, f) in self.f_ext.iter_mut().enumerate() {
                    *f = w[b] + kirchhoff_force(&h.added_inertias()[b], &self.bodies[b].twist);
                }
                Some(&self.f_ext[..])
            }
            None => None,
        };
        let tau = rnea_at_body_motion(&self.model, &mut self.ws, &c.acceleration, f_ext)?;
        c.demand.copy_from_slice(tau);
        if !c.demand.iter().all(|x| x.is_finite()) {
            return Err(Error::Numerical {
                what: "the computed torque is not finite".into(),
            });
        }
        if let (Some((a, aws)), Some(out)) = (&mut self.allocator, &mut c.allocation) {
            let wrench = Vector6::from_column_slice(&c.demand[..6]);
            a.allocate(self.method, &wrench, aws, out)?;
        }
        for i in 0..l {
            let (d, lim) = (c.demand[6 + i], self.effort[i]);
            let clipped = if self.clip_joints && lim.is_finite() && lim > 0.0 {
                d.clamp(-lim, lim)
            } else {
                d
            };
            c.joint_torque[i] = clipped;
            c.joint_clipped[i] = clipped != d;
        }
        Ok(&self.command)
    }

    /// The errors and the commanded acceleration (module docs) into the
    /// command.
    fn error_and_acceleration(&mut self, s: &SpatialState, r: &SpatialState, a_d: &[f64]) {
        let c = &mut self.command;
        let (kp, kv) = (&self.kp, &self.kv);
        let v3 = |x: &[f64], i: usize| Vector3::new(x[i], x[i + 1], x[i + 2]);
        let rot = s.pose.rotation();
        let rot_d = r.pose.rotation();
        let (v, w) = (v3(s.v, 0), v3(s.v, 3));
        let (v_d, w_d) = (v3(r.v, 0), v3(r.v, 3));
        let (dv_d, dw_d) = (v3(a_d, 0), v3(a_d, 3));
        // Position, {n}.
        let e_p = r.pose.position - s.pose.position;
        let de_p = rot_d * v_d - rot * v;
        let mut p_dd = rot_d * (dv_d + w_d.cross(&v_d));
        for k in 0..3 {
            p_dd[k] += kv[k] * de_p[k] + kp[k] * e_p[k];
        }
        let a_lin = rot.transpose() * p_dd - w.cross(&v);
        // Attitude, {b}.
        let r_e = rot.transpose() * rot_d;
        let e_r = attitude_error(&r.pose.orientation, &s.pose.orientation);
        let w_db = r_e * w_d;
        let e_w = w_db - w;
        let mut a_ang = r_e * dw_d - w.cross(&w_db);
        for k in 0..3 {
            a_ang[k] += kv[3 + k] * e_w[k] + kp[3 + k] * e_r[k];
        }
        for k in 0..3 {
            c.error[k] = e_p[k];
            c.error[3 + k] = e_r[k];
            c.rate_error[k] = de_p[k];
            c.rate_error[3 + k] = e_w[k];
            c.acceleration[k] = a_lin[k];
            c.acceleration[3 + k] = a_ang[k];
        }
        for i in 0..s.q.len() {
            let j = 6 + i;
            c.error[j] = r.q[i] - s.q[i];
            c.rate_error[j] = r.v[j] - s.v[j];
            c.acceleration[j] = a_d[j] + kv[j] * c.rate_error[j] + kp[j] * c.error[j];
        }
    }
}

/// The attitude error `e_R = log(R^T R_d)^v` in the body frame of `current`
/// (rad; module docs), `R`, `R_d` the rotations of `current` and `desired`.
pub fn attitude_error(
    desired: &UnitQuaternion<f64>,
    current: &UnitQuaternion<f64>,
) -> Vector3<f64> {
    current.inverse_transform_vector(&orientation_error(desired, current))
}
