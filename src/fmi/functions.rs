//! The exported FMI 2.0 functions (the common ones and those of
//! Co-Simulation), with the standard's names and C signatures. Each converts
//! its pointers, checks them for NULL, and calls the [`Instance`] method inside
//! `catch_unwind`: nothing unwinds across the C boundary (a panic becomes
//! `fmi2Error`, logged, with the instance in the Error state).

#![allow(non_snake_case)]

use std::ffi::CStr;
use std::os::raw::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

use super::instance::{Instance, Logger};
use super::serialize::Snapshot;
use super::types::*;
use super::xml::guid;

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    crate::ffi::status::panic_text_or(p, "panic")
}

/// Run `f` on the instance behind `c`, catching panics.
///
/// # Safety
/// `c` is NULL or a component returned by [`fmi2Instantiate`] and not freed.
unsafe fn with_instance(
    c: fmi2Component,
    function: &'static str,
    f: impl FnOnce(&mut Instance) -> Status,
) -> fmi2Status {
    if c.is_null() {
        return Status::Error.raw();
    }
    let inst = c as *mut Instance;
    match catch_unwind(AssertUnwindSafe(|| f(&mut *inst))) {
        Ok(s) => s.raw(),
        Err(p) => {
            let text = panic_text(p.as_ref());
            let inst = &mut *inst;
            catch_unwind(AssertUnwindSafe(|| inst.internal_error(function, &text)))
                .unwrap_or(Status::Error)
                .raw()
        }
    }
}

fn null_arg(i: &Instance, function: &str, what: &str) -> Status {
    i.error(&format!("{function}: argument {what} must not be NULL"))
}

/// A slice from a C array (`n == 0` allows NULL).
///
/// # Safety
/// `p` points to `n` valid elements when `n > 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

/// A mutable slice from a C array (`n == 0` allows NULL).
///
/// # Safety
/// `p` points to `n` valid, writable elements when `n > 0`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

/// A live snapshot behind an `fmi2FMUstate`, or `None`.
///
/// # Safety
/// `s` is NULL or a pointer returned by this FMU's [`fmi2GetFMUstate`] or
/// [`fmi2DeSerializeFMUstate`].
unsafe fn snapshot<'a>(s: fmi2FMUstate) -> Option<&'a mut Snapshot> {
    let p = s as *mut Snapshot;
    match p.as_mut() {
        Some(snap) if snap.is_live() => Some(snap),
        _ => None,
    }
}

/// Store `snap` behind `*out`, reusing the snapshot already there.
///
/// # Safety
/// `out` is a valid pointer to an `fmi2FMUstate` that is NULL or one of ours.
unsafe fn store_snapshot(out: *mut fmi2FMUstate, snap: Snapshot) {
    match snapshot(*out) {
        Some(existing) => *existing = snap,
        None => *out = Box::into_raw(Box::new(snap)) as fmi2FMUstate,
    }
}

// ---------------------------------------------------------------------------
// Inquire platform and version
// ---------------------------------------------------------------------------

/// `fmi2GetTypesPlatform`: "default".
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: "2.0".
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`: switch the listed categories (all when
/// `nCategories == 0`) on or off; an undeclared category is an error.
///
/// # Safety
/// `c` is a live component; `categories` holds `nCategories` C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetDebugLogging", |i| {
        let Some(cats) = slice(categories, nCategories) else {
            return null_arg(i, "fmi2SetDebugLogging", "categories[]");
        };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            if p.is_null() {
                return null_arg(i, "fmi2SetDebugLogging", "categories[i]");
            }
            names.push(CStr::from_ptr(p).to_string_lossy().into_owned());
        }
        let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
        i.set_debug_logging(loggingOn != fmi2False, &refs)
    })
}

// ---------------------------------------------------------------------------
// Creation and destruction
// ---------------------------------------------------------------------------

/// `fmi2Instantiate`: a new Co-Simulation instance, or NULL (logged) when the
/// GUID is not this FMU's, the type is not `fmi2CoSimulation`, the instance
/// name is NULL or empty, or there is no logger (then on stderr, the only
/// channel left).
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let _ = (fmuResourceLocation, visible);
    let made = catch_unwind(AssertUnwindSafe(|| {
        let Some(cb) = functions.as_ref() else {
            eprintln!("urvm FMU: fmi2Instantiate: the callback functions are NULL");
            return std::ptr::null_mut();
        };
        let Some(logger) = cb.logger else {
            eprintln!("urvm FMU: fmi2Instantiate: the callback functions have no logger");
            return std::ptr::null_mut();
        };
        let name = if instanceName.is_null() {
            String::new()
        } else {
            CStr::from_ptr(instanceName).to_string_lossy().into_owned()
        };
        let inst = Instance::new(
            &name,
            Logger::Host {
                logger,
                env: cb.componentEnvironment,
            },
            loggingOn != fmi2False,
        );
        if name.is_empty() {
            inst.error("fmi2Instantiate: instanceName must not be NULL or empty");
            return std::ptr::null_mut();
        }
        if fmuType != fmi2CoSimulation {
            inst.error(&format!(
                "fmi2Instantiate: this FMU supports Co-Simulation only (fmuType = fmi2CoSimulation = {fmi2CoSimulation}), got fmuType = {fmuType}"
            ));
            return std::ptr::null_mut();
        }
        let given = if fmuGUID.is_null() {
            None
        } else {
            Some(CStr::from_ptr(fmuGUID).to_string_lossy().into_owned())
        };
        if given.as_deref() != Some(guid()) {
            inst.error(&format!(
                "fmi2Instantiate: wrong GUID {}, this FMU's is {} (is modelDescription.xml from another build?)",
                given.as_deref().unwrap_or("NULL"),
                guid()
            ));
            return std::ptr::null_mut();
        }
        inst.log_call(|| format!("fmi2Instantiate(instanceName={name:?}, loggingOn={loggingOn})"));
        Box::into_raw(Box::new(inst)) as fmi2Component
    }));
    made.unwrap_or_else(|p| {
        eprintln!(
            "urvm FMU: fmi2Instantiate: internal error: {}",
            panic_text(p.as_ref())
        );
        std::ptr::null_mut()
    })
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or a live component, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let b = Box::from_raw(c as *mut Instance);
        b.log_call(|| "fmi2FreeInstance()".into());
        drop(b);
    }));
}

// ---------------------------------------------------------------------------
// Initialization, termination, reset
// ---------------------------------------------------------------------------

/// `fmi2SetupExperiment` (the tolerance is not used: fixed-step RK4).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    let _ = (toleranceDefined, tolerance);
    with_instance(c, "fmi2SetupExperiment", |i| {
        i.setup_experiment(
            startTime,
            (stopTimeDefined != fmi2False).then_some(stopTime),
        )
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2EnterInitializationMode", |i| {
        i.enter_initialization_mode()
    })
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Terminate", |i| i.terminate())
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Reset", |i| i.reset())
}

// ---------------------------------------------------------------------------
// Getting and setting variable values
// ---------------------------------------------------------------------------

/// `fmi2Get*`/`fmi2Set*` of one type: check `vr[]` and `value[]` (read-only
/// for a setter, `slice`, writable for a getter, `slice_mut`) for NULL, then
/// the `Instance` method.
macro_rules! accessor {
    ($(#[$doc:meta])* $name:ident, $ptr:ty, $slice:ident, $method:ident) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` is a live component; `vr` and `value` hold `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: $ptr,
        ) -> fmi2Status {
            with_instance(c, stringify!($name), |i| {
                let Some(vrs) = slice(vr, nvr) else {
                    return null_arg(i, stringify!($name), "vr[]");
                };
                let Some(values) = $slice(value, nvr) else {
                    return null_arg(i, stringify!($name), "value[]");
                };
                i.$method(vrs, values)
            })
        }
    };
}

accessor!(
    /// `fmi2GetReal`.
    fmi2GetReal, *mut fmi2Real, slice_mut, get_real
);
accessor!(
    /// `fmi2GetInteger` (Integer and Enumeration variables).
    fmi2GetInteger, *mut fmi2Integer, slice_mut, get_integer
);
accessor!(
    /// `fmi2GetBoolean`.
    fmi2GetBoolean, *mut fmi2Boolean, slice_mut, get_boolean
);
accessor!(
    /// `fmi2SetReal`: NaN, infinite or out-of-range values are refused
    /// (`fmi2Error`, logged, nothing set).
    fmi2SetReal, *const fmi2Real, slice, set_real
);
accessor!(
    /// `fmi2SetInteger` (Integer and Enumeration variables).
    fmi2SetInteger, *const fmi2Integer, slice, set_integer
);
accessor!(
    /// `fmi2SetBoolean`.
    fmi2SetBoolean, *const fmi2Boolean, slice, set_boolean
);

/// `fmi2GetString`: the FMU has no String variables.
///
/// # Safety
/// `c` is a live component; `vr` holds `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    let _ = value;
    with_instance(c, "fmi2GetString", |i| {
        let Some(vrs) = slice(vr, nvr) else {
            return null_arg(i, "fmi2GetString", "vr[]");
        };
        i.get_string(vrs)
    })
}

/// `fmi2SetString`: the FMU has no String variables.
///
/// # Safety
/// `c` is a live component; `vr` holds `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    let _ = value;
    with_instance(c, "fmi2SetString", |i| {
        let Some(vrs) = slice(vr, nvr) else {
            return null_arg(i, "fmi2SetString", "vr[]");
        };
        i.set_string(vrs)
    })
}

// ---------------------------------------------------------------------------
// FMU state
// ---------------------------------------------------------------------------

/// `fmi2GetFMUstate`: save everything (reusing `*FMUstate` if it is one).
///
/// # Safety
/// `c` is a live component; `FMUstate` points to NULL or one of our states.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2GetFMUstate", |i| {
        if FMUstate.is_null() {
            return null_arg(i, "fmi2GetFMUstate", "FMUstate");
        }
        match i.get_fmu_state() {
            Ok(s) => {
                store_snapshot(FMUstate, s);
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// `fmi2SetFMUstate`: continue from a saved state.
///
/// # Safety
/// `c` is a live component; `FMUstate` is one of our states.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2SetFMUstate", |i| match snapshot(FMUstate) {
        Some(s) => i.set_fmu_state(s),
        None => {
            if !i.state_call_allowed("fmi2SetFMUstate") {
                return Status::Error;
            }
            i.error("fmi2SetFMUstate: FMUstate is NULL or not a state of this FMU")
        }
    })
}

/// `fmi2FreeFMUstate`: free a saved state and set `*FMUstate` to NULL.
///
/// # Safety
/// `c` is a live component; `FMUstate` points to NULL or one of our states.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2FreeFMUstate", |i| {
        if !i.state_call_allowed("fmi2FreeFMUstate") {
            return Status::Error;
        }
        if FMUstate.is_null() {
            return null_arg(i, "fmi2FreeFMUstate", "FMUstate");
        }
        if (*FMUstate).is_null() {
            return Status::Ok;
        }
        match snapshot(*FMUstate) {
            Some(s) => {
                s.kill();
                drop(Box::from_raw(s as *mut Snapshot));
                *FMUstate = std::ptr::null_mut();
                Status::Ok
            }
            None => i.error("fmi2FreeFMUstate: *FMUstate is not a state of this FMU"),
        }
    })
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `c` is a live component; `FMUstate` is one of our states; `size` is valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializedFMUstateSize", |i| {
        if !i.state_call_allowed("fmi2SerializedFMUstateSize") {
            return Status::Error;
        }
        let Some(s) = snapshot(FMUstate) else {
            return i
                .error("fmi2SerializedFMUstateSize: FMUstate is NULL or not a state of this FMU");
        };
        if size.is_null() {
            return null_arg(i, "fmi2SerializedFMUstateSize", "size");
        }
        *size = s.serialized_len();
        Status::Ok
    })
}

/// `fmi2SerializeFMUstate`: write the versioned byte form
/// ([`super::serialize`]); `size` must be the one given by
/// [`fmi2SerializedFMUstateSize`].
///
/// # Safety
/// `c` is a live component; `FMUstate` is one of our states;
/// `serializedState` holds `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializeFMUstate", |i| {
        if !i.state_call_allowed("fmi2SerializeFMUstate") {
            return Status::Error;
        }
        let Some(s) = snapshot(FMUstate) else {
            return i.error("fmi2SerializeFMUstate: FMUstate is NULL or not a state of this FMU");
        };
        let bytes = s.to_bytes();
        if size != bytes.len() {
            return i.error(&format!(
                "fmi2SerializeFMUstate: size = {size}, but the state takes {} bytes (fmi2SerializedFMUstateSize)",
                bytes.len()
            ));
        }
        let Some(out) = slice_mut(serializedState as *mut u8, size) else {
            return null_arg(i, "fmi2SerializeFMUstate", "serializedState");
        };
        out.copy_from_slice(&bytes);
        Status::Ok
    })
}

/// `fmi2DeSerializeFMUstate`: read a serialized state (refusing one of another
/// version or FMU) into `*FMUstate` (reused if it is one of ours).
///
/// # Safety
/// `c` is a live component; `serializedState` holds `size` bytes; `FMUstate`
/// points to NULL or one of our states.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2DeSerializeFMUstate", |i| {
        if FMUstate.is_null() {
            return null_arg(i, "fmi2DeSerializeFMUstate", "FMUstate");
        }
        let Some(bytes) = slice(serializedState as *const u8, size) else {
            return null_arg(i, "fmi2DeSerializeFMUstate", "serializedState");
        };
        match i.deserialize(bytes) {
            Ok(s) => {
                store_snapshot(FMUstate, s);
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// `fmi2GetDirectionalDerivative`: not supported (logged error).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let _ = (
        vUnknown_ref,
        nUnknown,
        vKnown_ref,
        nKnown,
        dvKnown,
        dvUnknown,
    );
    with_instance(c, "fmi2GetDirectionalDerivative", |i| {
        i.get_directional_derivative()
    })
}

// ---------------------------------------------------------------------------
// Co-Simulation
// ---------------------------------------------------------------------------

/// `fmi2SetRealInputDerivatives`: not supported (logged error).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let _ = (vr, nvr, order, value);
    with_instance(c, "fmi2SetRealInputDerivatives", |i| {
        i.set_real_input_derivatives()
    })
}

/// `fmi2GetRealOutputDerivatives`: not supported (logged error).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vr, nvr, order, value);
    with_instance(c, "fmi2GetRealOutputDerivatives", |i| {
        i.get_real_output_derivatives()
    })
}

/// `fmi2DoStep`: advance from `currentCommunicationPoint` (the FMU's time) by
/// `communicationStepSize`, in internal steps of `dt`, the last one shortened
/// to land on the communication point.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let _ = noSetFMUStatePriorToCurrentPoint;
    with_instance(c, "fmi2DoStep", |i| {
        i.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

/// `fmi2CancelStep`: only legal during an asynchronous step (never here).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2CancelStep", |i| i.cancel_step())
}

/// `fmi2GetStatus`.
///
/// # Safety
/// `c` is a live component; `value` is valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    with_instance(c, "fmi2GetStatus", |i| {
        if value.is_null() {
            return null_arg(i, "fmi2GetStatus", "value");
        }
        i.get_status(s)
    })
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
///
/// # Safety
/// `c` is a live component; `value` is valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealStatus", |i| match value.as_mut() {
        Some(v) => i.get_real_status(s, v),
        None => null_arg(i, "fmi2GetRealStatus", "value"),
    })
}

/// `fmi2GetIntegerStatus`: no Integer status exists (`fmi2Discard`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    let _ = value;
    with_instance(c, "fmi2GetIntegerStatus", |i| i.get_integer_status(s))
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (always false).
///
/// # Safety
/// `c` is a live component; `value` is valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBooleanStatus", |i| match value.as_mut() {
        Some(v) => i.get_boolean_status(s, v),
        None => null_arg(i, "fmi2GetBooleanStatus", "value"),
    })
}

/// `fmi2GetStringStatus`: no asynchronous step, so no pending status
/// (`fmi2Discard`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    let _ = value;
    with_instance(c, "fmi2GetStringStatus", |i| i.get_string_status(s))
}
