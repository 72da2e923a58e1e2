//! Dynamics of the planar URVM, Eq. (21):
//! `M(q) q'' + C(q, q') q' + D(q, q') q' + G(q) = tau`.
//!
//! # Coordinates, frames, units
//! `q = [x_v, y_v, psi, q_1..q_n]` as in [`crate::planar::model`]: the vehicle's centre
//! of mass in the WORLD frame (m), its yaw (rad) and the relative joint angles
//! (rad). `tau` is the generalised force conjugate to `q`:
//! `[F_x, F_y, N, tau_1..tau_n]`, the thrust as a WORLD-frame force on the
//! vehicle's centre of mass (N), the yaw moment (N m) and the joint torques
//! (N m). (The thruster limits are in the BODY frame; see
//! [`ActuatorLimits::saturate`].)
//!
//! # Model
//! The system is `n + 1` planar bodies: body 0 is the vehicle (frame at its
//! centre of mass), body `b >= 1` is link `b` (frame at joint `b`, x along the
//! link). Each body carries a constant body-frame 3x3 inertia, rigid part plus
//! added-mass part, at its frame origin, so that the kinetic energy of body and
//! entrained water is `T_b = 1/2 nu_b^T M_b nu_b` with the body twist
//! `nu_b = [u, v, omega] = J_b(q) q'` (body-frame velocity of the frame origin
//! and angular rate). Hence
//!
//! * `M(q) = sum_b J_b^T M_b J_b` (symmetric positive definite),
//! * `C(q, q')` is built from the Christoffel symbols of `M`
//!   ([`UrvmDynamics::coriolis_matrix`]), so `M' - 2C` is skew-symmetric; the
//!   product `C q'` is computed body by body from Kirchhoff's equations
//!   ([`UrvmDynamics::coriolis_forces`]), which is the same quantity and also
//!   contains the added-mass Coriolis and Munk terms,
//! * `D(q, q') q'` is linear + quadratic drag on the velocity relative to the
//!   water: per body-frame channel on the vehicle, by strip theory along each
//!   link (integrated exactly with Gauss-Legendre quadrature split at the sign
//!   change of the normal velocity),
//! * `G(q) = dU/dq` with `U` the potential of weight and buoyancy in the
//!   in-plane component of the gravity vector (zero for a horizontal plane).
//!
//! Vehicle added mass: `M_0 = diag(m, m, I_z) + A` with `A` the body-frame
//! added-mass matrix; `J_0 = blockdiag(R(psi)^T, 1)` rotates it into the world
//! coordinates of `q`, so `M` depends on `psi` and the added-mass Coriolis
//! terms (including the Munk moment `(Y_vdot - X_udot) u v`) come out of the
//! same Lagrangian. Link added mass (strip theory): `mu = C_a rho pi d^2 / 4`
//! per unit length normal to the link, i.e. at the joint
//! `[[m_ax, 0, 0], [0, mu l, mu l^2/2], [0, mu l^2/2, mu l^3/3]]`.
//!
//! # Water current
//! A constant, uniform, irrotational current `V_c` (WORLD frame, m/s) is the
//! generalised velocity `w = [V_cx, V_cy, 0, ..., 0]`. Drag and the added-mass
//! (fluid) inertial forces act on the relative velocity `q' - w`: the fluid
//! force is `-(M_A(q) q'' + C_A(q, q' - w)(q' - w) + D(q, q' - w)(q' - w))`,
//! which is Fossen's `M_A nu_r' + C_A(nu_r) nu_r + D(nu_r) nu_r`; the rigid-body
//! terms act on `q'`. With `V_c = 0` everything reduces to Eq. (21).
//!
//! # Conserved quantities
//! With no drag, thrust or gravity in the plane, the Lagrangian does not depend
//! on `x_v, y_v`, so the generalised momenta `(M q')[0]` and `(M q')[1]` are
//! conserved. They are the WORLD-frame linear momentum of the rigid bodies plus
//! the impulse of the entrained water, not the rigid momentum alone; the energy
//! `1/2 q'^T M q'` (+ `U(q)`) is conserved too.
//!
//! # Algorithms
//! Inverse dynamics and the force terms are one recursive Newton-Euler pass
//! (outward velocities and accelerations, inward wrenches), O(n). Forward
//! dynamics is that pass for the right-hand side plus the articulated-body
//! recursion for `M^-1` (Featherstone's ABA at zero velocity, the vehicle as a
//! 3-DOF planar base), O(n), sharing one set of body poses; `M` itself is formed
//! only when asked for ([`UrvmDynamics::mass_matrix`]), and the tests check both
//! passes against it.
//!
//! # Allocation
//! [`UrvmDynamics`] is immutable; scratch lives in stack arrays (at most
//! [`MAX_LINKS`] links) or in a [`DynamicsWorkspace`] sized at construction.
//! No evaluation allocates.

mod aba;
mod coriolis;
pub mod crba;
mod damping;
mod energy;
mod gravity;
mod mass_matrix;
pub mod params;
pub mod plant;
mod rnea;
pub mod saturation;

pub use params::{ActuatorLimits, DynamicsParams, LinkParams, ModelScale, VehicleParams};
pub use plant::Plant;
pub use saturation::SaturationReport;

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{check_finite, check_len, Error, Result};
use crate::planar::model::{PlanarModel, MAX_LINKS, VEHICLE_DOF};

const MAX_BODIES: usize = MAX_LINKS + 1;
const MAX_DOF: usize = MAX_LINKS + VEHICLE_DOF;

/// Environmental inputs: a constant water current and an external wrench on
/// the vehicle (e.g. a tether pull).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Disturbances {
    /// Water current, WORLD frame (m/s), uniform and constant.
    pub current: [f64; 2],
    /// External wrench on the vehicle `[F_x, F_y, M_z]`: WORLD-frame force (N)
    /// at the vehicle's centre of mass and moment about it (N m). It enters the
    /// right-hand side of Eq. (21) beside `tau`. See [`wrench_at_point`].
    pub vehicle_wrench: [f64; 3],
}

impl Disturbances {
    /// No current, no external wrench.
    pub const NONE: Disturbances = Disturbances {
        current: [0.0; 2],
        vehicle_wrench: [0.0; 3],
    };

    pub(crate) fn check(&self) -> Result<()> {
        check_finite("current", &self.current)?;
        check_finite("vehicle_wrench", &self.vehicle_wrench)
    }
}

/// The wrench `[F_x, F_y, M_z]` about the vehicle's centre of mass of a
/// WORLD-frame `force` (N) applied at `point`, given in the vehicle BODY frame
/// (m), for yaw `psi` (rad): e.g. a tether attached on top of the frame.
pub fn wrench_at_point(psi: f64, point: [f64; 2], force: [f64; 2]) -> [f64; 3] {
    let (s, c) = psi.sin_cos();
    let px = c * point[0] - s * point[1];
    let py = s * point[0] + c * point[1];
    [force[0], force[1], px * force[1] - py * force[0]]
}

/// Which terms of Eq. (21) an evaluation includes.
#[derive(Debug, Clone, Copy)]
struct Terms {
    inertia: bool,
    coriolis: bool,
    drag: bool,
    gravity: bool,
}

#[derive(Debug, Clone)]
enum BodyDrag {
    /// Per body-frame channel: `(lin + quad |x|) x`.
    Vehicle { lin: [f64; 3], quad: [f64; 3] },
    /// Strip theory along `[0, length]`.
    Link {
        length: f64,
        /// Linear normal drag per unit length (N s/m^2).
        normal_lin: f64,
        /// `1/2 rho C_D d` (N s^2/m^3).
        normal_quad: f64,
        /// `1/2 rho C_f pi d l` (N s^2/m^2).
        axial_quad: f64,
    },
}

/// Constant data of one body.
#[derive(Debug, Clone)]
struct Body {
    rigid: Matrix3<f64>,
    added: Matrix3<f64>,
    total: Matrix3<f64>,
    drag: BodyDrag,
    /// Mass (kg) and body-frame centre of mass (m).
    mass: f64,
    com: [f64; 2],
    /// Displaced mass `rho V` (kg) and body-frame centre of buoyancy (m).
    displaced: f64,
    cob: [f64; 2],
    /// Distance along body x from this body's origin to the next joint (m).
    lever: f64,
    /// Net weight factor `m - rho V` (kg) and its first moment
    /// `m c_m - rho V c_b` about the frame origin (kg m, body frame).
    net_mass: f64,
    net_moment: [f64; 2],
}

/// Poses of all body frames for one `q`, on the stack. They depend on the
/// geometry alone ([`PlanarModel`]), so a controller whose model estimate has
/// the plant's geometry may share them with the plant at the same state
/// ([`UrvmDynamics::pose`]).
pub(crate) struct ChainPose {
    nb: usize,
    cos: [f64; MAX_BODIES],
    sin: [f64; MAX_BODIES],
    origin: [[f64; 2]; MAX_BODIES],
}

impl ChainPose {
    fn new(bodies: &[Body], q: &[f64]) -> Self {
        let nb = bodies.len();
        let mut p = ChainPose {
            nb,
            cos: [0.0; MAX_BODIES],
            sin: [0.0; MAX_BODIES],
            origin: [[0.0; 2]; MAX_BODIES],
        };
        let mut theta = q[2];
        let mut o = [q[0], q[1]];
        for b in 0..nb {
            if b > 0 {
                theta += q[VEHICLE_DOF + b - 1];
            }
            let (s, c) = theta.sin_cos();
            p.cos[b] = c;
            p.sin[b] = s;
            p.origin[b] = o;
            o = [o[0] + bodies[b].lever * c, o[1] + bodies[b].lever * s];
        }
        p
    }

    /// WORLD position of the body-frame point `pt` of body `b`.
    fn point(&self, b: usize, pt: [f64; 2]) -> [f64; 2] {
        let (c, s) = (self.cos[b], self.sin[b]);
        let o = self.origin[b];
        [o[0] + c * pt[0] - s * pt[1], o[1] + s * pt[0] + c * pt[1]]
    }
}

/// The error of a mass matrix that is not numerically positive definite,
/// found at coordinate `pivot` with the value `d` (the vehicle's block:
/// pivot 0 and the determinant of its articulated inertia).
fn not_positive_definite(pivot: usize, d: f64) -> Error {
    Error::Numerical {
        what: format!("mass matrix is not positive definite (pivot {pivot} = {d:e})"),
    }
}

/// Kirchhoff's planar gyroscopic term for a body-frame inertia `m` and twist
/// `nu = [u, v, omega]`: with `h = m nu`, `[-omega h_y, omega h_x, u h_y - v h_x]`.
fn kirchhoff(m: &Matrix3<f64>, nu: &Vector3<f64>) -> Vector3<f64> {
    let h = m * nu;
    Vector3::new(-nu[2] * h[1], nu[2] * h[0], nu[0] * h[1] - nu[1] * h[0])
}

/// Two-point Gauss-Legendre rule on `[a, b]`, exact for cubics.
fn gauss2(a: f64, b: f64, mut f: impl FnMut(f64) -> [f64; 3]) -> [f64; 3] {
    let h = 0.5 * (b - a);
    let m = 0.5 * (a + b);
    let x = h * (1.0 / 3.0f64).sqrt();
    let f1 = f(m - x);
    let f2 = f(m + x);
    [
        h * (f1[0] + f2[0]),
        h * (f1[1] + f2[1]),
        h * (f1[2] + f2[2]),
    ]
}

/// `int_0^l g(s) [1, s, s^2] ds` over the pieces of `[0, l]` on which the normal
/// velocity `v + w s` keeps its sign (on each piece `|v + w s|` is linear, so
/// the integrands below are polynomials of degree <= 3 and [`gauss2`] is exact).
fn strip_integrate(v: f64, w: f64, l: f64, mut g: impl FnMut(f64) -> [f64; 3]) -> [f64; 3] {
    let root = if w != 0.0 { -v / w } else { f64::NAN };
    if root > 0.0 && root < l {
        let a = gauss2(0.0, root, &mut g);
        let b = gauss2(root, l, &mut g);
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    } else {
        gauss2(0.0, l, g)
    }
}

impl Body {
    /// Body-frame drag force and moment (about the frame origin) for the twist
    /// relative to the water `nu_r`, as it appears on the left of Eq. (21).
    fn drag_force(&self, nu_r: &Vector3<f64>) -> Vector3<f64> {
        match &self.drag {
            BodyDrag::Vehicle { lin, quad } => {
                Vector3::from_fn(|i, _| (lin[i] + quad[i] * nu_r[i].abs()) * nu_r[i])
            }
            BodyDrag::Link {
                length,
                normal_lin,
                normal_quad,
                axial_quad,
            } => {
                let (u, v, w) = (nu_r[0], nu_r[1], nu_r[2]);
                // f_n(s) = (c_l + c_q |v_n|) v_n, v_n = v + w s; [F_n, M] = int [1, s] f_n.
                let r = strip_integrate(v, w, *length, |s| {
                    let vn = v + w * s;
                    let f = (normal_lin + normal_quad * vn.abs()) * vn;
                    [f, s * f, 0.0]
                });
                Vector3::new(axial_quad * u.abs() * u, r[0], r[1])
            }
        }
    }

    /// Body-frame drag matrix `D_b(nu_r)` with `D_b nu_r = drag_force(nu_r)`;
    /// symmetric positive semi-definite.
    fn drag_matrix(&self, nu_r: &Vector3<f64>) -> Matrix3<f64> {
        match &self.drag {
            BodyDrag::Vehicle { lin, quad } => Matrix3::from_fn(|i, j| {
                if i == j {
                    lin[i] + quad[i] * nu_r[i].abs()
                } else {
                    0.0
                }
            }),
            BodyDrag::Link {
                length,
                normal_lin,
                normal_quad,
                axial_quad,
            } => {
                let (u, v, w) = (nu_r[0], nu_r[1], nu_r[2]);
                let r = strip_integrate(v, w, *length, |s| {
                    let c = normal_lin + normal_quad * (v + w * s).abs();
                    [c, c * s, c * s * s]
                });
                Matrix3::new(
                    axial_quad * u.abs(),
                    0.0,
                    0.0,
                    0.0,
                    r[0],
                    r[1],
                    0.0,
                    r[1],
                    r[2],
                )
            }
        }
    }
}

/// Immutable dynamic model of a planar URVM: geometry ([`PlanarModel`]) plus
/// [`DynamicsParams`], with the per-body inertias precomputed. Evaluate it with
/// a [`DynamicsWorkspace`] where scratch matrices are needed.
#[derive(Debug, Clone)]
pub struct UrvmDynamics {
    model: PlanarModel,
    params: DynamicsParams,
    bodies: Vec<Body>,
    /// In-plane gravity (m/s^2), WORLD frame.
    g: [f64; 2],
}

/// Preallocated scratch for [`UrvmDynamics::coriolis_matrix`] (Pinocchio's
/// `Data`): `n_dof x n_dof` matrices, sized once by
/// [`UrvmDynamics::workspace`]. The O(n) evaluations (inverse and forward
/// dynamics, the force terms) need none: their scratch is on the stack.
#[derive(Debug, Clone)]
pub struct DynamicsWorkspace {
    n: usize,
    dm: DMatrix<f64>,
    a: DMatrix<f64>,
}

impl DynamicsWorkspace {
    /// A workspace for a model with `n_dof` coordinates.
    pub fn new(n_dof: usize) -> Self {
        DynamicsWorkspace {
            n: n_dof,
            dm: DMatrix::zeros(n_dof, n_dof),
            a: DMatrix::zeros(n_dof, n_dof),
        }
    }
}

fn check_square(what: &'static str, n: usize, m: &DMatrix<f64>) -> Result<()> {
    check_len(what, n, m.nrows())?;
    check_len(what, n, m.ncols())
}

impl UrvmDynamics {
    /// Build the dynamic model of `model` with `params` (checked by
    /// [`DynamicsParams::validate`]).
    pub fn new(model: &PlanarModel, params: DynamicsParams) -> Result<Self> {
        params.validate(model)?;
        let rho = params.fluid_density;
        let v = &params.vehicle;
        let mut bodies = Vec::with_capacity(model.n_links() + 1);
        let rigid0 = Matrix3::from_diagonal(&Vector3::new(v.mass, v.mass, v.yaw_inertia));
        let added0 = Matrix3::from_fn(|i, j| 0.5 * (v.added_mass[i][j] + v.added_mass[j][i]));
        bodies.push(Body {
            rigid: rigid0,
            added: added0,
            total: rigid0 + added0,
            drag: BodyDrag::Vehicle {
                lin: v.linear_drag,
                quad: v.quadratic_drag,
            },
            mass: v.mass,
            com: [0.0, 0.0],
            displaced: rho * v.displaced_volume,
            cob: v.center_of_buoyancy,
            lever: model.r(),
            net_mass: 0.0,
            net_moment: [0.0; 2],
        });
        for (lp, &l) in params.links.iter().zip(model.links()) {
            let (m, c) = (lp.mass, lp.center_of_mass);
            let rigid = Matrix3::new(
                m,
                0.0,
                0.0,
                0.0,
                m,
                m * c,
                0.0,
                m * c,
                lp.inertia + m * c * c,
            );
            let mu = lp.added_mass_coefficient
                * rho
                * std::f64::consts::FRAC_PI_4
                * lp.diameter
                * lp.diameter;
            let added = Matrix3::new(
                lp.axial_added_mass,
                0.0,
                0.0,
                0.0,
                mu * l,
                mu * l * l / 2.0,
                0.0,
                mu * l * l / 2.0,
                mu * l * l * l / 3.0,
            );
            bodies.push(Body {
                rigid,
                added,
                total: rigid + added,
                drag: BodyDrag::Link {
                    length: l,
                    normal_lin: lp.linear_drag,
                    normal_quad: 0.5 * rho * lp.drag_coefficient * lp.diameter,
                    axial_quad: 0.5
                        * rho
                        * lp.skin_friction_coefficient
                        * std::f64::consts::PI
                        * lp.diameter
                        * l,
                },
                mass: m,
                com: [c, 0.0],
                displaced: rho * lp.displaced_volume,
                cob: [lp.center_of_buoyancy, 0.0],
                lever: l,
                net_mass: 0.0,
                net_moment: [0.0; 2],
            });
        }
        for b in &mut bodies {
            b.net_mass = b.mass - b.displaced;
            b.net_moment = [
                b.mass * b.com[0] - b.displaced * b.cob[0],
                b.mass * b.com[1] - b.displaced * b.cob[1],
            ];
        }
        let g = [params.gravity[0], params.gravity[1]];
        Ok(UrvmDynamics {
            model: model.clone(),
            params,
            bodies,
            g,
        })
    }

    /// The case study: [`PlanarModel::default`] with [`DynamicsParams::default`].
    pub fn case_study() -> Self {
        Self::new(&PlanarModel::default(), DynamicsParams::default())
            .expect("default parameters are valid")
    }

    /// The geometry.
    pub fn model(&self) -> &PlanarModel {
        &self.model
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &DynamicsParams {
        &self.params
    }

    /// Number of generalised coordinates, `3 + n`.
    pub fn n_dof(&self) -> usize {
        self.model.n_dof()
    }

    /// A workspace sized for this model.
    pub fn workspace(&self) -> DynamicsWorkspace {
        DynamicsWorkspace::new(self.n_dof())
    }

    /// Body-frame inertia (rigid + added) of body `b` at its frame origin
    /// (0 = vehicle at its centre of mass, `i` = link `i` at joint `i`),
    /// ordered (x, y, rotation): kg, kg m, kg m^2.
    ///
    /// # Panics
    /// If `b > n_links`.
    pub fn body_inertia(&self, b: usize) -> Matrix3<f64> {
        self.bodies[b].total
    }

    fn check_ws(&self, ws: &DynamicsWorkspace) -> Result<()> {
        check_len("workspace", self.n_dof(), ws.n)
    }

    fn check_q_qd(&self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.model.check_state(q)?;
        check_len("qd", self.n_dof(), qd.len())?;
        check_finite("qd", qd)
    }
}
