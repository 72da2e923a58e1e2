//! Dynamic parameters of the planar URVM: vehicle, links, fluid, actuator limits.
//!
//! The paper takes the ROPOS parameters from a reference we do not have (\[28\]),
//! so the default set below is ours. Every value is either a published figure
//! of the ROPOS work-class ROV or a derivation from its envelope, stated next to
//! the constant. All fields are public and may be overridden; [`DynamicsParams`]
//! is checked once, by [`crate::planar::dynamics::UrvmDynamics::new`].
//!
//! # Sign and frame conventions
//! * Vehicle quantities are in the vehicle BODY frame at its centre of mass,
//!   ordered (surge, sway, yaw): `u` along body x, `v` along body y, `r` yaw rate.
//! * Drag coefficients are given as positive magnitudes of resistance (Fossen's
//!   `-X_u`, `-X_|u|u`, ... are positive here): the drag force on the left of
//!   Eq. (21) is `(d_lin + d_quad |u|) u` per channel.
//! * Link quantities are in the LINK frame with its origin at the joint and its x
//!   axis along the link.
//!
//! # Sources
//! * \[CSSF\] Canadian Scientific Submersible Facility, "ROPOS System Overview",
//!   quoted at <https://nataliesimonsniche.blogspot.com/2010/10/ropos.html>:
//!   6,000 lb in air, 5 ft wide x 9 ft long x 7 ft high, manipulators rated at
//!   600 lb each.
//! * \[Lamb\] H. Lamb, *Hydrodynamics*, 6th ed., Art. 114-115 and 373: added mass
//!   of a translating and rotating ellipsoid.
//! * \[Fossen\] T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion
//!   Control*, Wiley 2011, Ch. 6-7: added mass, linear + quadratic damping
//!   model, strip theory; seawater density 1025 kg/m^3.
//! * \[Hoerner\] S. F. Hoerner, *Fluid-Dynamic Drag*, 1965, Ch. 3: a cube or
//!   blunt box face-on has C_D ~ 1.05; a circular cylinder in cross-flow at
//!   subcritical Reynolds number (1e4 < Re < 2e5) has C_D ~ 1.0-1.2.
//! * \[Newman\] J. N. Newman, *Marine Hydrodynamics*, MIT Press 1977, Sec. 4.13:
//!   the 2-D added mass of a circular cylinder normal to its axis is
//!   `rho pi d^2 / 4` per unit length (C_a = 1).
//! * \[ITTC\] ITTC-1957 friction line `C_f = 0.075 / (log10 Re - 2)^2`.

use crate::error::{Error, Result};
use crate::planar::PlanarModel;

/// Density of sea water (kg/m^3), \[Fossen\].
pub const SEAWATER_DENSITY: f64 = 1025.0;

/// Standard gravity (m/s^2).
pub const STANDARD_GRAVITY: f64 = 9.81;

/// ROPOS length, 9 ft (m) \[CSSF\].
pub const ROPOS_LENGTH: f64 = 9.0 * 0.3048;
/// ROPOS width, 5 ft (m) \[CSSF\].
pub const ROPOS_WIDTH: f64 = 5.0 * 0.3048;
/// ROPOS height, 7 ft (m) \[CSSF\].
pub const ROPOS_HEIGHT: f64 = 7.0 * 0.3048;
/// ROPOS weight in air, 6,000 lb (kg) \[CSSF\], including its own manipulators.
pub const ROPOS_MASS_IN_AIR: f64 = 6000.0 * 0.453_592_37;

/// Mass of the modelled vehicle body (kg): ROPOS' 2,722 kg minus the ~75 kg of
/// the modelled 3-link arm (which is a separate body here), rounded.
pub const VEHICLE_MASS: f64 = 2650.0;

/// Drag coefficient of the vehicle envelope, face-on (-): a blunt box, \[Hoerner\]
/// gives 1.05 for a cube; an open frame with a foam block is of the same order.
pub const VEHICLE_DRAG_COEFFICIENT: f64 = 1.0;

/// Speed (m/s, or rad/s for yaw) at which the linear drag term equals the
/// quadratic one. Below it the linear (skin-friction / vortex-shedding-free)
/// term dominates, as in identified ROV models \[Fossen, Sec. 6.4\]; we put the
/// cross-over at 0.1 m/s, i.e. `d_lin = 0.1 * d_quad`.
pub const DRAG_CROSSOVER_SPEED: f64 = 0.1;

/// Diameter of the heavy-duty arm's links (m).
pub const LINK_DIAMETER: f64 = 0.15;

/// Mass per unit length of the heavy-duty arm's links (kg/m): an aluminium
/// tube 0.15 m x 10 mm wall (`2700 * pi/4 * (0.15^2 - 0.13^2)` = 11.9 kg/m) plus
/// ~13 kg of hydraulic rotary actuator and fittings per 1 m link.
pub const LINK_MASS_PER_LENGTH: f64 = 25.0;

/// Cross-flow drag coefficient of a link (-): circular cylinder at
/// `Re = U d / nu ~ 1.4e5` (1 m/s, 0.15 m), \[Hoerner\].
pub const LINK_DRAG_COEFFICIENT: f64 = 1.1;

/// Added-mass coefficient of a link normal to its axis (-), \[Newman\].
pub const LINK_ADDED_MASS_COEFFICIENT: f64 = 1.0;

/// Axial skin-friction coefficient of a link (-), \[ITTC\] at `Re ~ 1e6`.
pub const LINK_SKIN_FRICTION: f64 = 0.004;

/// Torque limit of each joint (N m): ROPOS' manipulators are rated at 600 lb
/// (2.67 kN) \[CSSF\]; a joint that holds that load one link length (1 m) away
/// needs 2.67 kN m. Rounded to 2.7 kN m and used for every joint.
pub const JOINT_TORQUE_LIMIT: f64 = 2700.0;

/// Horizontal thrust of each of the four vectored horizontal thrusters (N).
/// Four thrusters at +-45 deg give `4 * 1060 * cos 45deg = 3.0 kN` of surge or
/// sway, for a top surge speed of 1.29 m/s (2.5 kn) against the default drag,
/// which is typical of work-class ROVs.
pub const THRUSTER_FORCE: f64 = 1060.0;

/// Lever arm of each horizontal thruster about the centre of mass (m): thrusters
/// on a 2.0 m x 1.0 m rectangle at 45 deg, `(1.0 + 0.5) sin 45deg`.
pub const THRUSTER_LEVER: f64 = 1.06;

/// Added mass of a solid ellipsoid in an unbounded ideal fluid \[Lamb\].
///
/// Semi-axes `a` (body x, surge), `b` (body y, sway), `c` (body z); density
/// `rho`. Returns `(X_udot, Y_vdot, N_rdot)` as positive magnitudes (kg, kg,
/// kg m^2), with
/// `alpha0 = a b c int_0^inf dl / ((a^2 + l) Delta(l))` (likewise `beta0` with
/// `b^2`), `Delta = sqrt((a^2+l)(b^2+l)(c^2+l))`, evaluated in closed form as
/// Carlson's `R_D`:
/// * `X_udot = alpha0 / (2 - alpha0) rho V`, `Y_vdot = beta0 / (2 - beta0) rho V`,
/// * `N_rdot = rho V / 5 (a^2 - b^2)^2 (beta0 - alpha0) /
///   (2 (a^2 - b^2) + (a^2 + b^2)(alpha0 - beta0))`,
///
/// `V = 4/3 pi a b c`. A sphere gives `rho V / 2` and `N_rdot = 0`.
pub fn ellipsoid_added_mass(a: f64, b: f64, c: f64, rho: f64) -> Result<[f64; 3]> {
    for (name, v) in [("a", a), ("b", b), ("c", c)] {
        if !v.is_finite() || v <= 0.0 {
            return Err(Error::invalid(
                "ellipsoid semi-axis",
                format!(
                    "`{name}` must be finite and > 0, got {}",
                    crate::error::Num(v)
                ),
            ));
        }
    }
    if !rho.is_finite() || rho < 0.0 {
        return Err(Error::invalid(
            "rho",
            format!("must be finite and >= 0, got {}", crate::error::Num(rho)),
        ));
    }
    let (a2, b2, c2) = (a * a, b * b, c * c);
    let abc = a * b * c;
    let alpha0 = 2.0 / 3.0 * abc * carlson_rd(b2, c2, a2);
    let beta0 = 2.0 / 3.0 * abc * carlson_rd(a2, c2, b2);
    let mass = rho * 4.0 / 3.0 * std::f64::consts::PI * abc;
    let x = alpha0 / (2.0 - alpha0) * mass;
    let y = beta0 / (2.0 - beta0) * mass;
    let d = a2 - b2;
    let n = if d.abs() <= 1e-12 * (a2 + b2) {
        0.0
    } else {
        mass / 5.0 * d * d * (beta0 - alpha0) / (2.0 * d + (a2 + b2) * (alpha0 - beta0))
    };
    Ok([x, y, n])
}

/// Carlson's symmetric elliptic integral
/// `R_D(x, y, z) = 3/2 int_0^inf dt / ((t + z)^{3/2} sqrt((t + x)(t + y)))`
/// by the duplication theorem (B. C. Carlson, Numer. Algorithms 10, 1995);
/// relative error ~ 1e-16 for the tolerance used.
fn carlson_rd(x: f64, y: f64, z: f64) -> f64 {
    const ERRTOL: f64 = 0.0015;
    const C1: f64 = 3.0 / 14.0;
    const C2: f64 = 1.0 / 6.0;
    const C3: f64 = 9.0 / 22.0;
    const C4: f64 = 3.0 / 26.0;
    const C5: f64 = 0.25 * C3;
    const C6: f64 = 1.5 * C4;
    let (mut xt, mut yt, mut zt) = (x, y, z);
    let mut sum = 0.0;
    let mut fac = 1.0;
    let (mut ave, mut dx, mut dy, mut dz);
    // Each duplication divides the deviations by 4; 200 of them reach any
    // tolerance from any finite start. The bound only matters for arguments
    // whose squares overflowed (NaN deviations), which then give NaN.
    let mut iterations = 0;
    loop {
        iterations += 1;
        let (sx, sy, sz) = (xt.sqrt(), yt.sqrt(), zt.sqrt());
        let lambda = sx * (sy + sz) + sy * sz;
        sum += fac / (sz * (zt + lambda));
        fac *= 0.25;
        xt = 0.25 * (xt + lambda);
        yt = 0.25 * (yt + lambda);
        zt = 0.25 * (zt + lambda);
        ave = 0.2 * (xt + yt + 3.0 * zt);
        dx = (ave - xt) / ave;
        dy = (ave - yt) / ave;
        dz = (ave - zt) / ave;
        if dx.abs().max(dy.abs()).max(dz.abs()) <= ERRTOL || iterations >= 200 {
            break;
        }
    }
    let ea = dx * dy;
    let eb = dz * dz;
    let ec = ea - eb;
    let ed = ea - 6.0 * eb;
    let ee = ed + ec + ec;
    3.0 * sum
        + fac
            * (1.0
                + ed * (-C1 + C5 * ed - C6 * dz * ee)
                + dz * (C2 * ee + dz * (-C3 * ec + dz * C4 * ea)))
            / (ave * ave.sqrt())
}

/// Rigid-body, added-mass, drag and hydrostatic parameters of the vehicle.
///
/// BODY frame at the vehicle's centre of mass, channels (surge, sway, yaw).
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleParams {
    /// Mass in air (kg). Default [`VEHICLE_MASS`] = 2,650 kg.
    pub mass: f64,
    /// Moment of inertia about the vertical axis through the centre of mass
    /// (kg m^2). Default: uniform box of the ROPOS envelope,
    /// `m (L^2 + W^2) / 12` = 2,175 kg m^2.
    pub yaw_inertia: f64,
    /// Added-mass matrix (surge, sway, yaw) in the body frame at the centre of
    /// mass (kg, kg m, kg m^2); symmetric positive semi-definite. The fluid's
    /// kinetic energy is `1/2 nu^T A nu`, `nu = [u, v, r]` relative to the water.
    /// Default: diagonal, from [`ellipsoid_added_mass`] for the ellipsoid with
    /// the ROPOS envelope's proportions `L : W : H` and the vehicle's displaced
    /// volume (semi-axes 1.13, 0.63, 0.88 m): `X_udot` = 781 kg,
    /// `Y_vdot` = 2,255 kg, `N_rdot` = 193 kg m^2.
    pub added_mass: [[f64; 3]; 3],
    /// Linear drag (N s/m, N s/m, N m s/rad), body frame. Default
    /// [`DRAG_CROSSOVER_SPEED`] times `quadratic_drag`: 167, 300, 212.
    pub linear_drag: [f64; 3],
    /// Quadratic drag (N s^2/m^2, N s^2/m^2, N m s^2/rad^2), body frame.
    /// Default `1/2 rho C_D A` with `C_D` = [`VEHICLE_DRAG_COEFFICIENT`] and the
    /// envelope's frontal areas `A_x = W H` = 3.25 m^2 (1,666) and
    /// `A_y = L H` = 5.85 m^2 (3,000); yaw by strip theory over the four side
    /// faces, `1/2 rho C_D H (L^4 + W^4) / 32` (2,119).
    pub quadratic_drag: [f64; 3],
    /// Displaced volume (m^3). Default `mass / rho` = 2.585 m^3: the vehicle is
    /// trimmed neutrally buoyant with its foam.
    pub displaced_volume: f64,
    /// Centre of buoyancy in the body frame (m), horizontal components (its
    /// height above the centre of mass does not enter the planar model).
    /// Default `[0, 0]`.
    pub center_of_buoyancy: [f64; 2],
}

impl Default for VehicleParams {
    /// The ROPOS-class vehicle described on each field.
    fn default() -> Self {
        let rho = SEAWATER_DENSITY;
        let (l, w, h) = (ROPOS_LENGTH, ROPOS_WIDTH, ROPOS_HEIGHT);
        let mass = VEHICLE_MASS;
        let volume = mass / rho;
        // Ellipsoid with the envelope's proportions and the displaced volume.
        let envelope = std::f64::consts::PI / 6.0 * l * w * h;
        let s = (volume / envelope).cbrt();
        let am = ellipsoid_added_mass(0.5 * l * s, 0.5 * w * s, 0.5 * h * s, rho)
            .expect("positive semi-axes");
        let cd = VEHICLE_DRAG_COEFFICIENT;
        let quad = [
            0.5 * rho * cd * w * h,
            0.5 * rho * cd * l * h,
            0.5 * rho * cd * h * (l.powi(4) + w.powi(4)) / 32.0,
        ];
        VehicleParams {
            mass,
            yaw_inertia: mass * (l * l + w * w) / 12.0,
            added_mass: [[am[0], 0.0, 0.0], [0.0, am[1], 0.0], [0.0, 0.0, am[2]]],
            linear_drag: quad.map(|d| DRAG_CROSSOVER_SPEED * d),
            quadratic_drag: quad,
            displaced_volume: volume,
            center_of_buoyancy: [0.0, 0.0],
        }
    }
}

/// Parameters of one arm link (a cylinder along the link), LINK frame at the
/// joint, x along the link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkParams {
    /// Mass in air (kg), > 0. Default [`LINK_MASS_PER_LENGTH`] x length (25 kg).
    pub mass: f64,
    /// Distance of the centre of mass from the joint along the link (m).
    /// Default: mid-length.
    pub center_of_mass: f64,
    /// Moment of inertia about the vertical axis through the centre of mass
    /// (kg m^2), > 0. Default: solid cylinder `m (l^2/12 + d^2/16)` (2.12).
    pub inertia: f64,
    /// Outer diameter (m), >= 0; sets added mass, drag and (by default) the
    /// displaced volume. Default [`LINK_DIAMETER`] = 0.15 m.
    pub diameter: f64,
    /// Added-mass coefficient normal to the axis (-): the added mass per unit
    /// length is `C_a rho pi d^2 / 4` (strip theory). Default 1.
    pub added_mass_coefficient: f64,
    /// Added mass along the axis (kg), negligible for a slender link. Default 0.
    pub axial_added_mass: f64,
    /// Cross-flow drag coefficient (-): quadratic normal drag per unit length is
    /// `1/2 rho C_D d |v_n| v_n`. Default [`LINK_DRAG_COEFFICIENT`] = 1.1.
    pub drag_coefficient: f64,
    /// Linear normal drag per unit length (N s/m^2). Default
    /// [`DRAG_CROSSOVER_SPEED`] `* 1/2 rho C_D d` = 8.46.
    pub linear_drag: f64,
    /// Axial skin-friction coefficient (-): axial drag
    /// `1/2 rho C_f pi d l |u| u`. Default [`LINK_SKIN_FRICTION`] = 0.004.
    pub skin_friction_coefficient: f64,
    /// Displaced volume (m^3), >= 0. Default `pi d^2 / 4 l` (a sealed tube;
    /// 0.0177 m^3, i.e. 18.1 kg of buoyancy against 25 kg of mass).
    pub displaced_volume: f64,
    /// Distance of the centre of buoyancy from the joint along the link (m).
    /// Default: mid-length.
    pub center_of_buoyancy: f64,
}

impl LinkParams {
    /// A uniform cylindrical link of `length` (m), `diameter` (m) and `mass`
    /// (kg); the other fields take the defaults documented on each field.
    pub fn cylinder(length: f64, diameter: f64, mass: f64) -> Self {
        let rho = SEAWATER_DENSITY;
        LinkParams {
            mass,
            center_of_mass: 0.5 * length,
            inertia: mass * (length * length / 12.0 + diameter * diameter / 16.0),
            diameter,
            added_mass_coefficient: LINK_ADDED_MASS_COEFFICIENT,
            axial_added_mass: 0.0,
            drag_coefficient: LINK_DRAG_COEFFICIENT,
            linear_drag: DRAG_CROSSOVER_SPEED * 0.5 * rho * LINK_DRAG_COEFFICIENT * diameter,
            skin_friction_coefficient: LINK_SKIN_FRICTION,
            displaced_volume: std::f64::consts::FRAC_PI_4 * diameter * diameter * length,
            center_of_buoyancy: 0.5 * length,
        }
    }

    /// A link of the default heavy-duty arm with the given `length` (m):
    /// [`LINK_DIAMETER`], [`LINK_MASS_PER_LENGTH`].
    pub fn heavy_duty(length: f64) -> Self {
        Self::cylinder(length, LINK_DIAMETER, LINK_MASS_PER_LENGTH * length)
    }
}

/// Actuator limits: the vehicle's horizontal thrust (BODY frame) and the joint
/// torques. `f64::INFINITY` disables a limit.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorLimits {
    /// Largest surge force, body x (N). Default `4 F cos 45deg` = 3.0 kN with
    /// `F` = [`THRUSTER_FORCE`].
    pub surge_force: f64,
    /// Largest sway force, body y (N). Default 3.0 kN, as surge.
    pub sway_force: f64,
    /// Largest yaw moment (N m). Default `4 F lever` = 4.5 kN m with
    /// [`THRUSTER_LEVER`].
    pub yaw_moment: f64,
    /// Largest torque of each joint (N m), one per link. Default
    /// [`JOINT_TORQUE_LIMIT`] = 2.7 kN m.
    pub joint_torque: Vec<f64>,
}

impl ActuatorLimits {
    /// The default limits for an `n_links`-link arm.
    pub fn for_links(n_links: usize) -> Self {
        let f = THRUSTER_FORCE;
        let c45 = std::f64::consts::FRAC_1_SQRT_2;
        ActuatorLimits {
            surge_force: 4.0 * f * c45,
            sway_force: 4.0 * f * c45,
            yaw_moment: 4.0 * f * THRUSTER_LEVER,
            joint_torque: vec![JOINT_TORQUE_LIMIT; n_links],
        }
    }

    /// No limits at all, for an `n_links`-link arm.
    pub fn unlimited(n_links: usize) -> Self {
        ActuatorLimits {
            surge_force: f64::INFINITY,
            sway_force: f64::INFINITY,
            yaw_moment: f64::INFINITY,
            joint_torque: vec![f64::INFINITY; n_links],
        }
    }
}

pub use crate::model_scale::ModelScale;

/// All dynamic parameters of a planar URVM (the geometry is in
/// [`PlanarModel`]). `Default` is the case study: the ROPOS-class vehicle and a
/// 3-link heavy-duty arm of 1 m links, in sea water, with the plane horizontal.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicsParams {
    /// Water density (kg/m^3), >= 0. Default [`SEAWATER_DENSITY`]. It scales
    /// the terms given as coefficients: the links' normal added mass
    /// ([`LinkParams::added_mass_coefficient`]), cross-flow drag
    /// ([`LinkParams::drag_coefficient`]) and skin friction, and the buoyancy of
    /// vehicle and links. It does **not** scale the terms given as absolute
    /// values: the vehicle's added-mass matrix and drag, and the links'
    /// [`LinkParams::axial_added_mass`] and [`LinkParams::linear_drag`]. So
    /// `fluid_density = 0` alone is not the rigid-body model;
    /// [`DynamicsParams::rigid_body`] is.
    pub fluid_density: f64,
    /// Gravity in the WORLD frame (m/s^2), `[g_x, g_y, g_z]` with `x, y` the
    /// plane of motion. Default `[0, 0, -9.81]`: the plane is horizontal and the
    /// weight/buoyancy term `G(q)` of Eq. (21) is computed but vanishes. A tilted
    /// vector (e.g. `[0, -9.81, 0]`, a vertical plane) makes it non-zero.
    pub gravity: [f64; 3],
    /// The vehicle.
    pub vehicle: VehicleParams,
    /// One entry per arm link, base to tip.
    pub links: Vec<LinkParams>,
    /// Thruster and joint-torque limits.
    pub limits: ActuatorLimits,
}

impl Default for DynamicsParams {
    /// The case study: [`DynamicsParams::for_model`] of [`PlanarModel::default`].
    fn default() -> Self {
        Self::for_model(&PlanarModel::default())
    }
}

impl DynamicsParams {
    /// The default vehicle with one [`LinkParams::heavy_duty`] link per link of
    /// `model` (its mass scales with its length) and the default limits.
    pub fn for_model(model: &PlanarModel) -> Self {
        DynamicsParams {
            fluid_density: SEAWATER_DENSITY,
            gravity: [0.0, 0.0, -STANDARD_GRAVITY],
            vehicle: VehicleParams::default(),
            links: model
                .links()
                .iter()
                .map(|&l| LinkParams::heavy_duty(l))
                .collect(),
            limits: ActuatorLimits::for_links(model.n_links()),
        }
    }

    /// The rigid-body model of the same URVM: every fluid term off
    /// (`fluid_density = 0` and every term given as an absolute value, the
    /// vehicle's added mass and drag and the links' axial added mass and
    /// linear drag, set to 0); masses, inertias, gravity and limits kept. Then
    /// `M(q)` is the rigid-body inertia alone, `D = 0` and `G` the weight.
    pub fn rigid_body(mut self) -> Self {
        self.fluid_density = 0.0;
        self.vehicle.added_mass = [[0.0; 3]; 3];
        self.vehicle.linear_drag = [0.0; 3];
        self.vehicle.quadratic_drag = [0.0; 3];
        for l in &mut self.links {
            l.axial_added_mass = 0.0;
            l.linear_drag = 0.0;
        }
        self
    }

    /// The same parameters with every drag coefficient set to zero (an ideal
    /// fluid: added mass, no dissipation).
    pub fn without_drag(mut self) -> Self {
        self.vehicle.linear_drag = [0.0; 3];
        self.vehicle.quadratic_drag = [0.0; 3];
        for l in &mut self.links {
            l.drag_coefficient = 0.0;
            l.linear_drag = 0.0;
            l.skin_friction_coefficient = 0.0;
        }
        self
    }

    /// These parameters with masses, added masses and drag scaled by `scale`
    /// (buoyancy, geometry and limits unchanged).
    pub fn scaled(&self, scale: &ModelScale) -> Result<Self> {
        scale.check()?;
        let mut p = self.clone();
        let v = &mut p.vehicle;
        v.mass *= scale.mass;
        v.yaw_inertia *= scale.mass;
        for row in &mut v.added_mass {
            for a in row.iter_mut() {
                *a *= scale.added_mass;
            }
        }
        for d in v.linear_drag.iter_mut().chain(v.quadratic_drag.iter_mut()) {
            *d *= scale.drag;
        }
        for l in &mut p.links {
            l.mass *= scale.mass;
            l.inertia *= scale.mass;
            l.added_mass_coefficient *= scale.added_mass;
            l.axial_added_mass *= scale.added_mass;
            l.drag_coefficient *= scale.drag;
            l.linear_drag *= scale.drag;
            l.skin_friction_coefficient *= scale.drag;
        }
        Ok(p)
    }

    /// Check every parameter against `model`: finite values, positive masses
    /// and inertias, symmetric positive semi-definite vehicle added mass,
    /// non-negative drag, one link entry and one torque limit per link, positive
    /// limits.
    pub fn validate(&self, model: &PlanarModel) -> Result<()> {
        finite_nonneg("fluid_density", self.fluid_density)?;
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(Error::NonFinite { what: "gravity" });
        }
        let v = &self.vehicle;
        finite_pos("vehicle.mass", v.mass)?;
        finite_pos("vehicle.yaw_inertia", v.yaw_inertia)?;
        check_added_mass(&v.added_mass)?;
        for &d in &v.linear_drag {
            finite_nonneg("vehicle.linear_drag", d)?;
        }
        for &d in &v.quadratic_drag {
            finite_nonneg("vehicle.quadratic_drag", d)?;
        }
        finite_nonneg("vehicle.displaced_volume", v.displaced_volume)?;
        if !v.center_of_buoyancy.iter().all(|c| c.is_finite()) {
            return Err(Error::NonFinite {
                what: "vehicle.center_of_buoyancy",
            });
        }
        if self.links.len() != model.n_links() {
            return Err(Error::DimensionMismatch {
                what: "links (dynamic parameters)",
                expected: model.n_links(),
                got: self.links.len(),
            });
        }
        for l in &self.links {
            finite_pos("link.mass", l.mass)?;
            finite_pos("link.inertia", l.inertia)?;
            finite("link.center_of_mass", l.center_of_mass)?;
            finite_nonneg("link.diameter", l.diameter)?;
            finite_nonneg("link.added_mass_coefficient", l.added_mass_coefficient)?;
            finite_nonneg("link.axial_added_mass", l.axial_added_mass)?;
            finite_nonneg("link.drag_coefficient", l.drag_coefficient)?;
            finite_nonneg("link.linear_drag", l.linear_drag)?;
            finite_nonneg(
                "link.skin_friction_coefficient",
                l.skin_friction_coefficient,
            )?;
            finite_nonneg("link.displaced_volume", l.displaced_volume)?;
            finite("link.center_of_buoyancy", l.center_of_buoyancy)?;
        }
        let lim = &self.limits;
        limit("limits.surge_force", lim.surge_force)?;
        limit("limits.sway_force", lim.sway_force)?;
        limit("limits.yaw_moment", lim.yaw_moment)?;
        if lim.joint_torque.len() != model.n_links() {
            return Err(Error::DimensionMismatch {
                what: "limits.joint_torque",
                expected: model.n_links(),
                got: lim.joint_torque.len(),
            });
        }
        for &t in &lim.joint_torque {
            limit("limits.joint_torque", t)?;
        }
        Ok(())
    }
}

fn finite(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite { what: name })
    }
}

fn finite_pos(name: &'static str, v: f64) -> Result<()> {
    finite(name, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("must be > 0, got {}", crate::error::Num(v)),
        ))
    }
}

fn finite_nonneg(name: &'static str, v: f64) -> Result<()> {
    finite(name, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("must be >= 0, got {}", crate::error::Num(v)),
        ))
    }
}

fn limit(name: &'static str, v: f64) -> Result<()> {
    if v.is_nan() {
        return Err(Error::NonFinite { what: name });
    }
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("must be > 0 (or infinite), got {}", crate::error::Num(v)),
        ))
    }
}

/// The vehicle's added-mass matrix must be finite, symmetric and positive
/// semi-definite (the fluid's kinetic energy `1/2 nu^T A nu` can not be negative).
fn check_added_mass(a: &[[f64; 3]; 3]) -> Result<()> {
    const NAME: &str = "vehicle.added_mass";
    if !a.iter().flatten().all(|v| v.is_finite()) {
        return Err(Error::NonFinite { what: NAME });
    }
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-9 * scale.max(f64::MIN_POSITIVE);
    for (i, row) in a.iter().enumerate() {
        for (j, &aij) in row.iter().enumerate().take(i) {
            // Written so that a NaN (never below the tolerance) fails too.
            let within = (0.5 * aij - 0.5 * a[j][i]).abs() <= 0.5 * tol;
            if !within {
                return Err(Error::invalid(
                    NAME,
                    format!(
                        "must be symmetric, entry ({i},{j}) = {aij} but ({j},{i}) = {}",
                        a[j][i]
                    ),
                ));
            }
        }
    }
    if scale == 0.0 {
        return Ok(());
    }
    // Eigenvalues of A / scale (entries of at most 1, so nothing overflows;
    // 0.5 (a + b) / scale is formed as 0.5 a / scale + 0.5 b / scale), by the
    // crate's bounded Jacobi method on finite entries. A NaN anywhere fails
    // the test below: it is written so that only a number `>= -tol` passes.
    let m = nalgebra::Matrix3::from_fn(|i, j| 0.5 * (a[i][j] / scale) + 0.5 * (a[j][i] / scale));
    let (vals, _) = crate::linalg::sym_eigen(&m);
    let min_eig = vals.iter().fold(
        f64::INFINITY,
        |lo, &l| if l < lo || l.is_nan() { l } else { lo },
    );
    // A NaN eigenvalue is no number >= -1e-9: it fails.
    let semi_definite = min_eig >= -1e-9;
    if !semi_definite {
        return Err(Error::invalid(
            NAME,
            format!(
                "must be positive semi-definite, smallest eigenvalue {}",
                crate::error::Num(min_eig * scale)
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_added_mass_is_half_displaced_mass() {
        let [x, y, n] = ellipsoid_added_mass(0.7, 0.7, 0.7, 1000.0).unwrap();
        let half = 0.5 * 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.343;
        assert!((x - half).abs() < 1e-10 * half);
        assert!((y - half).abs() < 1e-10 * half);
        assert_eq!(n, 0.0);
    }

    #[test]
    fn prolate_spheroid_added_mass_matches_lamb_closed_form() {
        // a/b = 10: closed forms in the eccentricity e (Lamb Art. 115, 373).
        let (a, b) = (10.0f64, 1.0f64);
        let e = (1.0 - b * b / (a * a)).sqrt();
        let lg = ((1.0 + e) / (1.0 - e)).ln();
        let alpha0 = 2.0 * (1.0 - e * e) / e.powi(3) * (0.5 * lg - e);
        let beta0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e.powi(3)) * lg;
        let k1 = alpha0 / (2.0 - alpha0);
        let k2 = beta0 / (2.0 - beta0);
        let kp = e.powi(4) * (beta0 - alpha0)
            / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (beta0 - alpha0)));
        let rho_v = 4.0 / 3.0 * std::f64::consts::PI * a * b * b;
        let [x, y, n] = ellipsoid_added_mass(a, b, b, 1.0).unwrap();
        assert!((x / rho_v - k1).abs() < 1e-12, "{} {}", x / rho_v, k1);
        assert!((y / rho_v - k2).abs() < 1e-12);
        assert!((n / (rho_v * (a * a + b * b) / 5.0) - kp).abs() < 1e-12);
        // Lamb's table: 0.021, 0.960, 0.883.
        assert!(
            (k1 - 0.021).abs() < 5e-4 && (k2 - 0.960).abs() < 5e-4 && (kp - 0.883).abs() < 1e-3
        );
    }

    #[test]
    fn default_vehicle_matches_documented_values() {
        let v = VehicleParams::default();
        let close = |a: f64, b: f64, rel: f64| (a - b).abs() <= rel * b.abs();
        assert!(close(v.yaw_inertia, 2175.0, 1e-3), "{}", v.yaw_inertia);
        assert!(
            close(v.added_mass[0][0], 781.0, 2e-3),
            "{}",
            v.added_mass[0][0]
        );
        assert!(
            close(v.added_mass[1][1], 2255.0, 2e-3),
            "{}",
            v.added_mass[1][1]
        );
        assert!(
            close(v.added_mass[2][2], 193.0, 5e-3),
            "{}",
            v.added_mass[2][2]
        );
        assert!(
            close(v.quadratic_drag[0], 1666.0, 1e-3),
            "{}",
            v.quadratic_drag[0]
        );
        assert!(
            close(v.quadratic_drag[1], 3000.0, 1e-3),
            "{}",
            v.quadratic_drag[1]
        );
        assert!(
            close(v.quadratic_drag[2], 2119.0, 1e-3),
            "{}",
            v.quadratic_drag[2]
        );
        assert!(close(v.displaced_volume, 2.585, 1e-3));
        let lim = ActuatorLimits::for_links(3);
        assert!(close(lim.surge_force, 3000.0, 1e-3) && close(lim.yaw_moment, 4494.0, 1e-3));
        // Top surge speed against the default drag: d_q u^2 + d_l u = F.
        let (dq, dl) = (v.quadratic_drag[0], v.linear_drag[0]);
        let u = (-dl + (dl * dl + 4.0 * dq * lim.surge_force).sqrt()) / (2.0 * dq);
        assert!((u - 1.29).abs() < 0.01, "{u}");
        let l = LinkParams::heavy_duty(1.0);
        assert!(close(l.inertia, 2.1185, 1e-4) && close(l.linear_drag, 8.456, 1e-3));
        assert!(close(SEAWATER_DENSITY * l.displaced_volume, 18.11, 1e-3));
    }
}
