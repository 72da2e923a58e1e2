//! The resolver handle (Fig. 3, "RR"): parameters, the control step and the
//! diagnostics, and the scheme names.

use super::args::{
    check_dt, check_finite_out, check_out, read_array, read_into, struct_fields, write_out,
    write_value, Versioned, VersionedOut,
};
use super::handles::{call_mut, call_ref, create, release, Handle, Header};
use super::kinematics::{copy_any_model, AnyModel, UrvmModel};
use super::resolver_params::UrvmResolverParams;
use super::spatial::read_spatial_command;
use super::status::{call, FfiResult, UrvmStatus};
use crate::control_loop::Integrator;
use crate::control_loop::ReferenceGenerator;
use crate::error::Error;
use crate::planar::{PlanarModel, TaskSample};
use crate::resolver::{Diagnostics, Resolver};
use crate::spatial::SpatialModel;
use crate::task_model::TaskModel;

/// `urvm_resolver_step` flag: set the joint reference `q_d` to the measured `q`
/// before the step (with it on every step, the resolver runs on the
/// measurement instead of on its own integrated reference).
pub const URVM_STEP_RESET_REFERENCE: u32 = 1;

/// Check the `flags` of a step (`urvm_resolver_step`,
/// `urvm_control_loop_step`); true when `URVM_STEP_RESET_REFERENCE` is set.
pub(crate) fn reset_requested(flags: u32) -> FfiResult<bool> {
    if flags & !URVM_STEP_RESET_REFERENCE != 0 {
        return Err(Error::invalid("flags", format!("unknown bits in {flags:#x}")).into());
    }
    Ok(flags & URVM_STEP_RESET_REFERENCE != 0)
}

/// What one evaluation of the resolver saw and decided.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UrvmDiagnostics {
    /// `sizeof(UrvmDiagnostics)`; set by the caller.
    pub struct_size: u32,
    /// Mobility index `rho` (Eq. 17) at the evaluated configuration.
    pub rho: f64,
    /// Smallest singular value of `J_a`.
    pub sigma_min: f64,
    /// Shaping function `k(rho)` (Fig. 1), in [0, 1].
    pub k: f64,
    /// Switch `gamma` (Sec. 3.3; `gamma_s` for `dexterous-strict`).
    pub gamma: f64,
    /// The `d rho/dt` that decided `gamma` (1/s).
    pub rho_dot: f64,
    /// End-effector pose `[x_e, y_e, alpha_e]` (m, m, rad, world).
    pub end_effector: [f64; 3],
    /// Primary-task error `e_p = x_p,d - x_p` (m).
    pub ep: [f64; 2],
    /// Secondary-task error `e_s = x_s,d - x_s` (m, m, rad).
    pub es: [f64; 3],
    /// Smallest singular value of the normalised restricted secondary task, in
    /// [0, 1] (0: complete task conflict); `task-priority` and
    /// `dexterous-strict` only, -1 (not applicable) for the other schemes.
    pub conflict: f64,
    /// Largest damping applied to the secondary task (`dexterous-strict`).
    pub damping: f64,
    /// The end-effector record: a spatial model's
    /// tool position and attitude `[x, y, z, w, i, j, k]` (m, NED; unit
    /// quaternion tool to NED); planar `[x_e, y_e, alpha_e, 0, 0, 0, 0]`.
    pub tool: [f64; 7],
    /// `e_p`, every task row (the first `m`: 2 planar, 3 or 6 spatial: the
    /// position error, then the rotation-vector attitude error, NED); 0 past
    /// `m`.
    pub ep_all: [f64; 6],
    /// `e_s`, every vehicle row (the first `u`; spatial: the pose error in
    /// the body frame, commanded DOFs in `nu` order); 0 past `u`.
    pub es_all: [f64; 6],
    /// The limit stage's task scale (1: the task kept whole).
    pub task_scale: f64,
    /// Velocity coordinates the limit stage saturated.
    pub saturated: u32,
    /// Relative residual of the primary task equation as solved,
    /// `|J_p zeta - s xp*| / max(|s xp*|, 1e-6)` (`s` = `task_scale`, 2-norms
    /// over the task rows, `xp*` in m/s and rad/s): about 1e-16 to 1e-10
    /// where the equation is met, large where the resolver could not meet it
    /// (a task rank deficient for `pinv_rtol`, a weighted Gram matrix too ill
    /// conditioned to invert accurately). Unitless, finite, >= 0.
    pub task_residual: f64,
}

struct_fields!(UrvmDiagnostics {
    struct_size,
    rho,
    sigma_min,
    k,
    gamma,
    rho_dot,
    end_effector,
    ep,
    es,
    conflict,
    damping,
    tool,
    ep_all,
    es_all,
    task_scale,
    saturated,
    task_residual
});

// SAFETY: repr(C), starts with u32 struct_size, plain numbers.
unsafe impl Versioned for UrvmDiagnostics {
    const NAME: &'static str = "UrvmDiagnostics";
    /// Before the spatial fields, before the task residual, and now.
    const KNOWN_SIZES: &'static [usize] = &[
        std::mem::offset_of!(UrvmDiagnostics, tool),
        std::mem::offset_of!(UrvmDiagnostics, task_residual),
        std::mem::size_of::<UrvmDiagnostics>(),
    ];
}

impl From<&Diagnostics> for UrvmDiagnostics {
    fn from(d: &Diagnostics) -> Self {
        UrvmDiagnostics {
            struct_size: 0,
            rho: d.rho,
            sigma_min: d.sigma_min,
            k: d.k,
            gamma: d.gamma,
            rho_dot: d.rho_dot,
            end_effector: std::array::from_fn(|i| d.end_effector[i]),
            ep: std::array::from_fn(|i| d.ep[i]),
            es: std::array::from_fn(|i| d.es[i]),
            // The crate's NaN "not applicable" becomes -1: every number a C
            // call returns with URVM_STATUS_OK is finite.
            conflict: if d.conflict.is_nan() {
                -1.0
            } else {
                d.conflict
            },
            damping: d.damping,
            tool: d.end_effector,
            ep_all: d.ep,
            es_all: d.es,
            task_scale: d.task_scale,
            saturated: d.saturated,
            task_residual: d.task_residual,
        }
    }
}

impl UrvmDiagnostics {
    /// Refuse diagnostics with a non-finite value (`URVM_STATUS_NUMERICAL`).
    pub(crate) fn check_finite(&self) -> FfiResult<()> {
        let Self {
            struct_size: _,
            rho,
            sigma_min,
            k,
            gamma,
            rho_dot,
            end_effector,
            ep,
            es,
            conflict,
            damping,
            tool,
            ep_all,
            es_all,
            task_scale,
            saturated: _,
            task_residual,
        } = *self;
        check_finite_out(
            "diagnostics",
            &[
                rho,
                sigma_min,
                k,
                gamma,
                rho_dot,
                conflict,
                damping,
                task_scale,
                task_residual,
            ],
        )?;
        check_finite_out("diagnostics.tool", &tool)?;
        check_finite_out("diagnostics.ep_all", &ep_all)?;
        check_finite_out("diagnostics.es_all", &es_all)?;
        check_finite_out("diagnostics.end_effector", &end_effector)?;
        check_finite_out("diagnostics.ep", &ep)?;
        check_finite_out("diagnostics.es", &es)
    }
}

/// A stateful redundancy resolver with its own joint reference `q_d`, for a
/// planar or a spatial model. Not thread-safe: use one handle from one thread
/// at a time (different handles are independent).
pub struct UrvmResolver {
    header: Header,
    /// The resolver integrated from its own reference (explicit Euler): the
    /// state of `urvm_resolver_step`.
    reference: AnyGenerator,
    /// The measurement of the current call (scratch, `n_coords`).
    q: Vec<f64>,
    /// The velocity reference of the current call (scratch, `n_dof`).
    qdot: Vec<f64>,
}

/// The reference generator of either model (one per handle: the size
/// difference does not matter).
#[allow(clippy::large_enum_variant)]
enum AnyGenerator {
    Planar(ReferenceGenerator<PlanarModel>),
    Spatial(ReferenceGenerator<SpatialModel>),
}

impl Handle for UrvmResolver {
    const KIND: &'static str = "resolver";
    const MAGIC: u64 = 0x5552_564D_5245_534F; // "URVMRESO"
    fn header(&self) -> &Header {
        &self.header
    }
}

/// Create a resolver for `model` (copied, planar or spatial) with `params`
/// (checked against their documented ranges; for a spatial model the fields
/// `spatial_kp`, `spatial_ks`, `spatial_station` are used instead of `kp`,
/// `ks`, `station`, and a caller with the older, shorter struct gets their
/// defaults: see `urvm_resolver_params_default_for_model`); `*resolver_out`
/// receives the handle (NULL on failure).
///
/// # Safety
/// Pointers NULL or valid; `model` a model handle.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_create(
    model: *const UrvmModel,
    params: *const UrvmResolverParams,
    resolver_out: *mut *mut UrvmResolver,
) -> UrvmStatus {
    // SAFETY: every pointer argument is checked (NULL, alignment, handle liveness, struct_size)
    // by the helpers before use, and is valid for its length by this function's contract.
    call("urvm_resolver_create", || unsafe {
        create(resolver_out, "resolver_out", |header| {
            let any = copy_any_model(model)?;
            let (nc, n) = (any.n_coords(), any.n_dof());
            let reference = match any {
                AnyModel::Planar(m) => {
                    let p = UrvmResolverParams::read(params, "params", &m)?;
                    AnyGenerator::Planar(ReferenceGenerator::new(
                        Resolver::new(m, p)?,
                        Integrator::Euler,
                    ))
                }
                AnyModel::Spatial(m) => {
                    let p = UrvmResolverParams::read_spatial(params, "params", &m)?;
                    AnyGenerator::Spatial(ReferenceGenerator::new(
                        Resolver::new(*m, p)?,
                        Integrator::Euler,
                    ))
                }
            };
            Ok(UrvmResolver {
                header,
                reference,
                q: vec![0.0; nc],
                qdot: vec![0.0; n],
            })
        })
    })
}

/// Free a resolver. NULL does nothing; a freed or foreign pointer is refused.
///
/// # Safety
/// `resolver` must be NULL or a pointer from `urvm_resolver_create`, not in use
/// by another thread.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_free(resolver: *mut UrvmResolver) -> UrvmStatus {
    // SAFETY: release looks the pointer up in the slab before dropping anything; a live handle is
    // not in use by another thread, by this function's contract.
    call("urvm_resolver_free", || unsafe { release(resolver) })
}

/// Forget the previous step (previous `rho`, station reference) and the joint
/// reference: the next `urvm_resolver_step` starts again from its measurement.
///
/// # Safety
/// `resolver` must be NULL or a resolver handle.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_reset(resolver: *mut UrvmResolver) -> UrvmStatus {
    // SAFETY: the handle is checked against the slab (call_mut/call_ref) before any dereference,
    // and every array and struct pointer is checked (NULL, alignment, length, struct_size) before
    // use; they are valid for their lengths by this function's contract.
    unsafe {
        call_mut("urvm_resolver_reset", resolver, "resolver", |r| {
            match &mut r.reference {
                AnyGenerator::Planar(g) => g.reset(),
                AnyGenerator::Spatial(g) => g.reset(),
            }
            Ok(())
        })
    }
}

/// Number of velocity coordinates `n_dof` of the resolver's model (the length
/// of `qdot`; a spatial model's `q` has `n_coords`, `urvm_model_n_coords`).
///
/// # Safety
/// `resolver` NULL or a resolver handle; `n_dof_out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_n_dof(
    resolver: *const UrvmResolver,
    n_dof_out: *mut usize,
) -> UrvmStatus {
    // SAFETY: the handle is checked against the slab (call_mut/call_ref) before any dereference,
    // and every array and struct pointer is checked (NULL, alignment, length, struct_size) before
    // use; they are valid for their lengths by this function's contract.
    unsafe {
        call_ref("urvm_resolver_n_dof", resolver, "resolver", |r| {
            write_value(n_dof_out, "n_dof_out", r.qdot.len())
        })
    }
}

/// The pilot command (`position`, `velocity`, 2 values each; no acceleration).
///
/// # Safety
/// As [`read_array`].
pub(crate) unsafe fn read_command(
    position: *const f64,
    position_len: usize,
    velocity: *const f64,
    velocity_len: usize,
) -> FfiResult<TaskSample> {
    Ok(TaskSample {
        // SAFETY: forwarded contract: the caller guarantees what this function's `# Safety`
        // section requires.
        position: unsafe { read_array::<2>(position, position_len, "position")? },
        // SAFETY: forwarded contract: the caller guarantees what this function's `# Safety`
        // section requires.
        velocity: unsafe { read_array::<2>(velocity, velocity_len, "velocity")? },
        acceleration: [0.0; 2],
    })
}

/// One control step at the vehicle's own rate; does not allocate.
///
/// Inputs: the measured state `q` (`q_len = n_dof`; a spatial model's
/// configuration, `q_len = n_coords`), the pilot command, i.e.
/// the desired end-effector position `position` (m, world, `position_len = 2`)
/// and velocity `velocity` (m/s, `velocity_len = 2`; a spatial model: NED,
/// 3 and 3 for the position task, for the pose task 7 = position and unit
/// quaternion `[w, i, j, k]` and 6 = linear and angular velocity), the step
/// `dt` (s, in `[URVM_DT_MIN, URVM_DT_MAX]`) and `flags` (0 or
/// `URVM_STEP_RESET_REFERENCE`).
///
/// A spatial model's `qdot` is the velocity reference `zeta_d = [nu_sel; q']`
/// (`n_dof`: the commanded body velocities, then the joint rates) and its
/// `q_ref_next` the configuration `x_d(t_k+1)` (`n_coords`) integrated through
/// Fossen's kinematic map, quaternion normalised.
///
/// The resolver runs the kinematic loop of Fig. 3 on its own joint reference
/// `q_d`: on the first step after create/reset, or with
/// `URVM_STEP_RESET_REFERENCE`, `q_d(t_k)` is set to the measured `q`
/// (otherwise the measurement is only checked). At `q_d(t_k)` it computes the
/// joint-rate reference `qdot_d(t_k)` (Eqs. 16, 19, ... for the scheme),
/// written to `qdot` (`qdot_len = n_dof`), then integrates
/// `q_d(t_k+1) = q_d(t_k) + dt qdot_d(t_k)` (explicit Euler), written to
/// `q_ref_next` (`q_ref_next_len = n_dof`, spatial `n_coords`): this call returns the **next**
/// reference `q_d(t_k+1)`, where `urvm_control_loop_step` returns the current
/// one `q_d(t_k)` (the one its `tau` tracks) in its `q_ref`. `diagnostics`
/// (may be NULL) receives what the step saw at `q_d(t_k)`.
///
/// Transactional: if an argument is refused, or a computed value is not
/// finite (`URVM_STATUS_NUMERICAL`), nothing is written and the resolver is
/// exactly as before the call (its reference, its previous `rho` and station
/// reference). The same array may be passed as `q` and `q_ref_next` (in place).
///
/// # Safety
/// `resolver` NULL or a resolver handle used by no other thread; arrays NULL or
/// valid for their lengths; `diagnostics` NULL or with its `struct_size` set.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_step(
    resolver: *mut UrvmResolver,
    q: *const f64,
    q_len: usize,
    position: *const f64,
    position_len: usize,
    velocity: *const f64,
    velocity_len: usize,
    dt: f64,
    flags: u32,
    qdot: *mut f64,
    qdot_len: usize,
    q_ref_next: *mut f64,
    q_ref_next_len: usize,
    diagnostics: *mut UrvmDiagnostics,
) -> UrvmStatus {
    // SAFETY: the handle and the arrays are checked by `call_mut`, `read_*`
    // and `check_out` before use; valid for their lengths by contract.
    unsafe {
        call_mut("urvm_resolver_step", resolver, "resolver", |r| {
            read_into(&mut r.q, q, q_len, "q")?;
            check_dt("dt", dt)?;
            let reset = reset_requested(flags)?;
            let out = StepOut {
                qdot,
                qdot_len,
                q_ref_next,
                q_ref_next_len,
                diagnostics,
            };
            match &mut r.reference {
                AnyGenerator::Planar(g) => {
                    let cmd = read_command(position, position_len, velocity, velocity_len)?;
                    step_generator(g, &r.q, cmd, dt, reset, out)
                }
                AnyGenerator::Spatial(g) => {
                    let task = g.resolver().model().task();
                    let cmd =
                        read_spatial_command(task, position, position_len, velocity, velocity_len)?;
                    step_generator(g, &r.q, cmd, dt, reset, out)
                }
            }
        })
    }
}

/// The caller's outputs of a step.
struct StepOut {
    qdot: *mut f64,
    qdot_len: usize,
    q_ref_next: *mut f64,
    q_ref_next_len: usize,
    diagnostics: *mut UrvmDiagnostics,
}

/// One step of `g` at the measured `q`, written to `out` (see
/// `urvm_resolver_step`).
///
/// # Safety
/// The pointers of `out` NULL or valid for their lengths.
unsafe fn step_generator<M: TaskModel>(
    g: &mut ReferenceGenerator<M>,
    q: &[f64],
    cmd: M::Reference,
    dt: f64,
    reset: bool,
    out: StepOut,
) -> FfiResult<()> {
    let (nc, n) = (q.len(), g.resolver().model().n_dof());
    check_out(out.qdot, out.qdot_len, n, "qdot")?;
    check_out(out.q_ref_next, out.q_ref_next_len, nc, "q_ref_next")?;
    // SAFETY: forwarded contract.
    let diagnostics = unsafe { VersionedOut::optional(out.diagnostics, "diagnostics")? };
    // The generator steps into its own state and rolls it back on any
    // failure, so a refused step changes nothing.
    let info = g.prepare(q, reset, 0.0, dt, |_| cmd)?;
    let d = UrvmDiagnostics::from(&info.diagnostics);
    let checked = check_finite_out("joint reference q_d(t_k+1)", g.state())
        .and_then(|()| check_finite_out("velocity reference", g.rate()))
        .and_then(|()| d.check_finite());
    if let Err(e) = checked {
        g.rollback();
        return Err(e);
    }
    g.commit();
    // SAFETY: checked above, valid for their lengths by contract.
    unsafe {
        write_out(out.qdot, g.rate());
        write_out(out.q_ref_next, g.state());
        diagnostics.write(d);
    }
    Ok(())
}

/// Low level, for callers with their own integrator (as the kinematic loop's
/// RK4): start a control step at the state `q` (`q_len = n_dof`) with step `dt`:
/// latch the paper's switch `gamma` from `(rho(q) - rho_prev)/dt` and the
/// station reference. Every `urvm_resolver_rates` call until the next
/// `urvm_resolver_begin_step` uses them. Does not touch the handle's `q_d`.
///
/// # Safety
/// As `urvm_resolver_step`.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_begin_step(
    resolver: *mut UrvmResolver,
    q: *const f64,
    q_len: usize,
    dt: f64,
) -> UrvmStatus {
    // SAFETY: the handle is checked against the slab (call_mut/call_ref) before any dereference,
    // and every array and struct pointer is checked (NULL, alignment, length, struct_size) before
    // use; they are valid for their lengths by this function's contract.
    unsafe {
        call_mut("urvm_resolver_begin_step", resolver, "resolver", |r| {
            read_into(&mut r.q, q, q_len, "q")?;
            check_dt("dt", dt)?;
            match &mut r.reference {
                AnyGenerator::Planar(g) => g.resolver_mut().begin_step(&r.q, dt)?,
                AnyGenerator::Spatial(g) => g.resolver_mut().begin_step(&r.q, dt)?,
            }
            Ok(())
        })
    }
}

/// Low level: the joint-rate reference `qdot` (`qdot_len = n_dof`) at the state
/// `q` for the end-effector reference (`position`, `velocity`, 2 each), using
/// the latch of the last `urvm_resolver_begin_step` (an error before the first
/// one). `diagnostics` may be NULL. Does not allocate.
///
/// # Safety
/// As `urvm_resolver_step`.
#[no_mangle]
pub unsafe extern "C" fn urvm_resolver_rates(
    resolver: *mut UrvmResolver,
    q: *const f64,
    q_len: usize,
    position: *const f64,
    position_len: usize,
    velocity: *const f64,
    velocity_len: usize,
    qdot: *mut f64,
    qdot_len: usize,
    diagnostics: *mut UrvmDiagnostics,
) -> UrvmStatus {
    // SAFETY: the handle is checked against the slab (call_mut/call_ref) before any dereference,
    // and every array and struct pointer is checked (NULL, alignment, length, struct_size) before
    // use; they are valid for their lengths by this function's contract.
    unsafe {
        call_mut("urvm_resolver_rates", resolver, "resolver", |r| {
            let n = r.qdot.len();
            read_into(&mut r.q, q, q_len, "q")?;
            let d = match &mut r.reference {
                AnyGenerator::Planar(g) => {
                    let cmd = read_command(position, position_len, velocity, velocity_len)?;
                    check_out(qdot, qdot_len, n, "qdot")?;
                    g.resolver_mut().rates(&r.q, &cmd, &mut r.qdot)?
                }
                AnyGenerator::Spatial(g) => {
                    let task = g.resolver().model().task();
                    let cmd =
                        read_spatial_command(task, position, position_len, velocity, velocity_len)?;
                    check_out(qdot, qdot_len, n, "qdot")?;
                    g.resolver_mut().rates(&r.q, &cmd, &mut r.qdot)?
                }
            };
            let diagnostics = VersionedOut::optional(diagnostics, "diagnostics")?;
            let d = UrvmDiagnostics::from(&d);
            d.check_finite()?;
            write_out(qdot, &r.qdot);
            diagnostics.write(d);
            Ok(())
        })
    }
}
