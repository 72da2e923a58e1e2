//! A minimal in-process FMI 2.0 Co-Simulation host of the urvm FMU that calls
//! nothing but the FMU's exported C functions (`urvm::fmi::functions::fmi2*` and `urvm::fmus::fmi2Instantiate`,
//! the symbols of `binaries/linux64/urvm.so`), in the order a simulation tool
//! calls them. Shared by the `fmi` benchmarks (`benches/urvm.rs`),
//! `examples/timing.rs --fmi` and `tests/alloc_free.rs` (each includes this
//! file with `#[path]`).
//!
//! Every call's status is checked: anything but `fmi2OK` panics with the
//! message the FMU logged, so that a failing FMU cannot pass for a fast one.
#![allow(dead_code)]

use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use urvm::fmi::functions::*;
use urvm::fmi::model::ModelDefinition;
use urvm::fmi::types::*;
use urvm::fmi::variables::{Causality, VarType};
use urvm::fmus::fmi2Instantiate;
use urvm::fmus::whole_loop::WholeLoop;
use urvm::{PlanarModel, Trajectory};

/// The stop time given to `fmi2SetupExperiment`: the 12 s of the case study.
pub const STOP_TIME: f64 = 12.0;
/// The communication step: 1 ms, one internal step of the default `dt`.
pub const H: f64 = 1e-3;
/// Steps in the whole case study (`STOP_TIME / H`).
pub const CASE_STUDY_STEPS: usize = 12_000;

// ---------------------------------------------------------------------------
// The logger
// ---------------------------------------------------------------------------

/// Number of times the FMU called the logger.
static LOG_CALLS: AtomicUsize = AtomicUsize::new(0);
/// Number of "internal error" messages (a panic caught at the boundary).
static INTERNAL_ERRORS: AtomicUsize = AtomicUsize::new(0);
/// The last message the FMU logged (kept for the panic message; never printed).
static LAST_MESSAGE: Mutex<String> = Mutex::new(String::new());

/// What the logger does: count the call and keep the message, print nothing.
/// The FMU always calls its logger with the fixed format `"%s"` and the text as
/// the one variadic argument (`src/fmi/types.rs`); on the C ABIs the trampoline
/// below is written for, that argument is passed exactly as a sixth named
/// pointer argument would be.
extern "C" fn record_log(
    _env: fmi2ComponentEnvironment,
    _instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    text: fmi2String,
) {
    LOG_CALLS.fetch_add(1, Ordering::Relaxed);
    let read = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: a NUL-terminated string from the FMU, live during the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let format = read(format);
    // The variadic argument exists (and is a string) only with "%s".
    let message = if format == "%s" { read(text) } else { format };
    if message.contains(": internal error: ") {
        INTERNAL_ERRORS.fetch_add(1, Ordering::Relaxed);
    }
    let line = format!("status {status} [{}] {message}", read(category));
    *LAST_MESSAGE.lock().unwrap_or_else(|e| e.into_inner()) = line;
}

// `fmi2CallbackLogger` is C-variadic, and stable Rust can declare and call a
// C-variadic function but not define one (`c_variadic`, rust-lang/rust#44930).
// So the logger is a one-instruction trampoline in assembly, a genuine
// C-variadic function whose body is a tail call of `record_log` with the
// argument registers untouched.
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
std::arch::global_asm!(
    ".pushsection .text.urvm_fmu_host_logger,\"ax\",@progbits",
    ".p2align 4",
    ".globl urvm_fmu_host_logger",
    ".hidden urvm_fmu_host_logger",
    ".type urvm_fmu_host_logger,@function",
    "urvm_fmu_host_logger:",
    "jmp {record}",
    ".size urvm_fmu_host_logger,.-urvm_fmu_host_logger",
    ".popsection",
    record = sym record_log,
);

#[cfg(all(target_os = "linux", target_arch = "aarch64"))]
std::arch::global_asm!(
    ".pushsection .text.urvm_fmu_host_logger,\"ax\",%progbits",
    ".p2align 2",
    ".globl urvm_fmu_host_logger",
    ".hidden urvm_fmu_host_logger",
    ".type urvm_fmu_host_logger,%function",
    "urvm_fmu_host_logger:",
    "b {record}",
    ".size urvm_fmu_host_logger,.-urvm_fmu_host_logger",
    ".popsection",
    record = sym record_log,
);

#[cfg(all(
    target_os = "linux",
    any(target_arch = "x86_64", target_arch = "aarch64")
))]
extern "C" {
    fn urvm_fmu_host_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

/// The host's logger, or `None` on a platform the trampoline is not written
/// for (the FMU itself is built for linux64).
#[cfg(all(
    target_os = "linux",
    any(target_arch = "x86_64", target_arch = "aarch64")
))]
pub fn logger() -> fmi2CallbackLogger {
    Some(urvm_fmu_host_logger)
}

/// The host's logger, or `None` on a platform the trampoline is not written
/// for (the FMU itself is built for linux64).
#[cfg(not(all(
    target_os = "linux",
    any(target_arch = "x86_64", target_arch = "aarch64")
)))]
pub fn logger() -> fmi2CallbackLogger {
    None
}

/// Whether this host runs on this platform (see [`logger`]).
pub fn supported() -> bool {
    logger().is_some()
}

/// How many times the FMU has called the logger (in this process).
pub fn log_calls() -> usize {
    LOG_CALLS.load(Ordering::Relaxed)
}

/// How many panics the FMU caught and reported (in this process).
pub fn internal_errors() -> usize {
    INTERNAL_ERRORS.load(Ordering::Relaxed)
}

/// The last logged message.
pub fn last_message() -> String {
    LAST_MESSAGE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .clone()
}

// The memory callbacks of an FMI 2.0 host (the FMU declares
// canNotUseMemoryManagementFunctions = true and never calls them; hosts such as
// FMPy pass calloc and free all the same).
extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

/// The callbacks this host hands to `fmi2Instantiate`: [`logger`], `calloc`
/// and `free`, no step-finished callback, no environment.
pub fn callbacks() -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: logger(),
        allocateMemory: Some(calloc),
        freeMemory: Some(free),
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    }
}

#[cold]
#[inline(never)]
fn failed(function: &str, status: fmi2Status, t: f64) -> ! {
    let name = [
        Status::Ok,
        Status::Warning,
        Status::Discard,
        Status::Error,
        Status::Fatal,
        Status::Pending,
    ]
    .into_iter()
    .find(|s| s.raw() == status)
    .map_or("not an fmi2Status", Status::name);
    panic!(
        "{function} returned {status} ({name}) at t = {t} s; the FMU's last message: {}",
        last_message()
    )
}

/// Panic unless `status` is `fmi2OK`.
#[inline(always)]
fn check(function: &str, status: fmi2Status, t: f64) {
    if status != Status::Ok as fmi2Status {
        failed(function, status, t);
    }
}

// ---------------------------------------------------------------------------
// Value references, from the variable table by name
// ---------------------------------------------------------------------------

/// The value references the host uses, looked up by name in the FMU's variable
/// table (what a host reads from modelDescription.xml).
#[derive(Debug, Clone)]
pub struct ValueRefs {
    /// `dynamics` (Boolean parameter).
    pub dynamics: fmi2ValueReference,
    /// `external_reference` (Boolean parameter).
    pub external_reference: fmi2ValueReference,
    /// The pilot's goal `cmd.x`, `cmd.y`, `cmd.vx`, `cmd.vy` (Real inputs).
    pub cmd: [fmi2ValueReference; 4],
    /// Every Real output, in table order.
    pub outputs: Vec<fmi2ValueReference>,
}

impl ValueRefs {
    /// Look the variables up by name and check their types and causalities.
    pub fn from_table() -> ValueRefs {
        let def = WholeLoop::paper();
        let t = def.variables();
        let find = |name: &str, ty: VarType, causality: Causality| {
            let v = t
                .by_name(name)
                .unwrap_or_else(|| panic!("the FMU has no variable `{name}`"));
            assert_eq!((v.ty, v.causality), (ty, causality), "variable `{name}`");
            v.vr
        };
        let outputs: Vec<_> = t
            .variables()
            .iter()
            .filter(|v| v.causality == Causality::Output && v.ty == VarType::Real)
            .map(|v| v.vr)
            .collect();
        assert!(!outputs.is_empty());
        ValueRefs {
            dynamics: find("dynamics", VarType::Boolean, Causality::Parameter),
            external_reference: find("external_reference", VarType::Boolean, Causality::Parameter),
            cmd: ["cmd.x", "cmd.y", "cmd.vx", "cmd.vy"]
                .map(|n| find(n, VarType::Real, Causality::Input)),
            outputs,
        }
    }
}

/// The pilot's goal at the start of each of `steps` steps of [`H`]: the case
/// study's trajectory (position and velocity), as a host driving the FMU with
/// `external_reference = true` would send it.
pub fn pilot_commands(steps: usize) -> Vec<[f64; 4]> {
    let model = PlanarModel::default();
    let q0 = model.paper_initial_state();
    let fk = model.forward_kinematics(&q0);
    let duration = urvm::CaseStudy::default().duration;
    debug_assert_eq!(model, WholeLoop::paper().arm().model);
    let traj = Trajectory::paper([fk[0], fk[1]], duration).expect("the paper's trajectory");
    (0..steps)
        .map(|k| {
            let s = traj.sample(k as f64 * H);
            [s.position[0], s.position[1], s.velocity[0], s.velocity[1]]
        })
        .collect()
}

// ---------------------------------------------------------------------------
// One instance
// ---------------------------------------------------------------------------

/// How an instance is configured before initialization.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Setup {
    /// `dynamics` (the FMU's default: true, the loop of Fig. 3 with the plant).
    pub dynamics: bool,
    /// `external_reference`: the pilot's `cmd.*` inputs drive the end-effector
    /// instead of the built-in trajectory (default false).
    pub pilot: bool,
}

impl Setup {
    /// The FMU's default configuration: the dynamic loop on its trajectory.
    pub const DYNAMIC: Setup = Setup {
        dynamics: true,
        pilot: false,
    };
    /// `dynamics = false`: the kinematic loop only.
    pub const KINEMATIC: Setup = Setup {
        dynamics: false,
        pilot: false,
    };
    /// The dynamic loop driven by the pilot's command inputs.
    pub const DYNAMIC_PILOT: Setup = Setup {
        dynamics: true,
        pilot: true,
    };
}

/// One initialized FMU instance, stepped by [`H`] from time 0.
pub struct Fmu {
    c: fmi2Component,
    // Given to fmi2Instantiate; kept alive with the instance.
    _callbacks: Box<fmi2CallbackFunctions>,
    setup: Setup,
    vrs: ValueRefs,
    steps: usize,
}

impl Fmu {
    /// `fmi2Instantiate` (Co-Simulation, this build's GUID), then
    /// [`Fmu::initialize`].
    pub fn new(setup: Setup) -> Fmu {
        let callbacks = Box::new(callbacks());
        assert!(
            callbacks.logger.is_some(),
            "the FMU host's logger is written for Linux on x86_64 and aarch64 only"
        );
        let def = WholeLoop::paper();
        let guid = CString::new(urvm::fmi::guid_of(&def)).expect("a GUID without NUL");
        // The FMU reads its structure from `resources/structure.txt` under the
        // resource location, as in the packed FMU.
        let dir =
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/fmu-host/resources");
        std::fs::create_dir_all(&dir).expect("the host's resources folder");
        let file = dir.join(urvm::fmi::structure::STRUCTURE_FILE);
        let text = def.structure().to_text();
        if std::fs::read_to_string(&file).ok().as_deref() != Some(text.as_str()) {
            std::fs::write(&file, text).expect("the host's structure file");
        }
        let resources =
            CString::new(format!("file://{}", dir.display())).expect("a path without NUL");
        // SAFETY: NUL-terminated strings and a valid callback struct, all live
        // during the call (the FMU copies what it keeps).
        let c = unsafe {
            fmi2Instantiate(
                c"urvm".as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                fmi2False,
                fmi2False,
            )
        };
        assert!(
            !c.is_null(),
            "fmi2Instantiate returned NULL; the FMU's last message: {}",
            last_message()
        );
        let mut fmu = Fmu {
            c,
            _callbacks: callbacks,
            setup,
            vrs: ValueRefs::from_table(),
            steps: 0,
        };
        fmu.initialize();
        fmu
    }

    /// From the Instantiated state: `fmi2SetupExperiment` (start 0, stop
    /// [`STOP_TIME`]), `fmi2SetBoolean` of the parameters that differ from the
    /// FMU's defaults, `fmi2EnterInitializationMode`,
    /// `fmi2ExitInitializationMode`; then check with `fmi2GetBoolean` that the
    /// configuration took.
    fn initialize(&mut self) {
        let c = self.c;
        let mut vrs = Vec::new();
        let mut vals = Vec::new();
        if !self.setup.dynamics {
            vrs.push(self.vrs.dynamics);
            vals.push(fmi2False);
        }
        if self.setup.pilot {
            vrs.push(self.vrs.external_reference);
            vals.push(fmi2True);
        }
        // SAFETY: a live instance; the arrays hold `len` elements.
        unsafe {
            check(
                "fmi2SetupExperiment",
                fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, STOP_TIME),
                0.0,
            );
            if !vrs.is_empty() {
                check(
                    "fmi2SetBoolean",
                    fmi2SetBoolean(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()),
                    0.0,
                );
            }
            check(
                "fmi2EnterInitializationMode",
                fmi2EnterInitializationMode(c),
                0.0,
            );
            check(
                "fmi2ExitInitializationMode",
                fmi2ExitInitializationMode(c),
                0.0,
            );
            let vr = [self.vrs.dynamics, self.vrs.external_reference];
            let mut got = [-1; 2];
            check(
                "fmi2GetBoolean",
                fmi2GetBoolean(c, vr.as_ptr(), 2, got.as_mut_ptr()),
                0.0,
            );
            let want = [self.setup.dynamics, self.setup.pilot].map(fmi2Boolean::from);
            assert_eq!(
                got, want,
                "dynamics, external_reference after initialization"
            );
        }
        self.steps = 0;
    }

    /// `fmi2Reset` and initialize again: back to time 0.
    pub fn reset(&mut self) {
        // SAFETY: a live instance.
        check("fmi2Reset", unsafe { fmi2Reset(self.c) }, self.time());
        self.initialize();
    }

    /// How the instance is configured.
    pub fn setup(&self) -> Setup {
        self.setup
    }

    /// The value references in use.
    pub fn value_refs(&self) -> &ValueRefs {
        &self.vrs
    }

    /// Steps of [`H`] since the initialization.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The current communication point (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 * H
    }

    /// `fmi2DoStep(c, t, H, fmi2True)` from the current communication point.
    #[inline]
    pub fn do_step(&mut self) {
        let t = self.time();
        // SAFETY: a live instance.
        let s = unsafe { fmi2DoStep(self.c, t, H, fmi2True) };
        check("fmi2DoStep", s, t);
        self.steps += 1;
    }

    /// `fmi2DoStep(c, t, H, fmi2True)` from any `t`, returning the status
    /// unchecked (to see the FMU refuse a call).
    pub fn try_do_step_from(&mut self, t: f64) -> fmi2Status {
        // SAFETY: a live instance.
        unsafe { fmi2DoStep(self.c, t, H, fmi2True) }
    }

    /// `fmi2SetReal` of the pilot's goal `cmd.x`, `cmd.y`, `cmd.vx`, `cmd.vy`.
    #[inline]
    pub fn set_command(&mut self, cmd: &[f64; 4]) {
        // SAFETY: a live instance; both arrays hold 4 elements.
        let s = unsafe { fmi2SetReal(self.c, self.vrs.cmd.as_ptr(), 4, cmd.as_ptr()) };
        check("fmi2SetReal", s, self.time());
    }

    /// The instance, for calls this host does not wrap.
    pub fn component(&self) -> fmi2Component {
        self.c
    }

    /// Number of Real outputs.
    pub fn n_outputs(&self) -> usize {
        self.vrs.outputs.len()
    }

    /// `fmi2GetReal` of every Real output into `out` (of [`Fmu::n_outputs`]).
    #[inline]
    pub fn get_outputs(&mut self, out: &mut [f64]) {
        let vr = &self.vrs.outputs;
        assert_eq!(out.len(), vr.len());
        // SAFETY: a live instance; both arrays hold `vr.len()` elements.
        let s = unsafe { fmi2GetReal(self.c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) };
        check("fmi2GetReal", s, self.time());
    }
}

impl Drop for Fmu {
    /// `fmi2Terminate` and `fmi2FreeInstance`.
    fn drop(&mut self) {
        // SAFETY: a live instance, not used afterwards.
        unsafe {
            let s = fmi2Terminate(self.c);
            fmi2FreeInstance(self.c);
            if !std::thread::panicking() {
                check("fmi2Terminate", s, self.steps as f64 * H);
            }
        }
    }
}
