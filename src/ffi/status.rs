//! Status codes, the one mapping from [`crate::Error`] to them, the thread-local
//! last-error message, and the wrapper that every entry point runs its body in.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::error::Error;

/// What a C API function did. Every `urvm_*` function that can fail returns one;
/// on anything but `URVM_STATUS_OK`, `urvm_last_error_message()` explains the
/// failure in words (thread-local, valid until the next failing call on the
/// same thread).
#[repr(i32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UrvmStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument was NULL.
    NullPointer = 1,
    /// The handle is not a live handle of the expected kind: freed already
    /// (use after free, double free), never created, or of another kind.
    InvalidHandle = 2,
    /// The handle was marked failed by an earlier internal error (a caught
    /// panic); only its `*_free` function still accepts it.
    HandleFailed = 3,
    /// A parameter is out of its documented range (or a flag is unknown).
    InvalidParameter = 4,
    /// An input contains NaN or an infinity.
    NonFinite = 5,
    /// An array has the wrong length.
    DimensionMismatch = 6,
    /// A scheme, integrator or other name is not known.
    UnknownName = 7,
    /// A computation failed (for example a non-finite joint-rate solution).
    Numerical = 8,
    /// A versioned struct's `struct_size` is not one this library knows (set it
    /// to `sizeof` the struct before the call).
    VersionMismatch = 9,
    /// An internal error (a Rust panic, caught at the boundary).
    Internal = 10,
}

impl UrvmStatus {
    /// Every status, in value order.
    pub const ALL: [UrvmStatus; 11] = [
        UrvmStatus::Ok,
        UrvmStatus::NullPointer,
        UrvmStatus::InvalidHandle,
        UrvmStatus::HandleFailed,
        UrvmStatus::InvalidParameter,
        UrvmStatus::NonFinite,
        UrvmStatus::DimensionMismatch,
        UrvmStatus::UnknownName,
        UrvmStatus::Numerical,
        UrvmStatus::VersionMismatch,
        UrvmStatus::Internal,
    ];

    /// The status's name as spelled in the header (`URVM_STATUS_OK`, ...).
    pub fn name(self) -> &'static CStr {
        match self {
            UrvmStatus::Ok => c"URVM_STATUS_OK",
            UrvmStatus::NullPointer => c"URVM_STATUS_NULL_POINTER",
            UrvmStatus::InvalidHandle => c"URVM_STATUS_INVALID_HANDLE",
            UrvmStatus::HandleFailed => c"URVM_STATUS_HANDLE_FAILED",
            UrvmStatus::InvalidParameter => c"URVM_STATUS_INVALID_PARAMETER",
            UrvmStatus::NonFinite => c"URVM_STATUS_NON_FINITE",
            UrvmStatus::DimensionMismatch => c"URVM_STATUS_DIMENSION_MISMATCH",
            UrvmStatus::UnknownName => c"URVM_STATUS_UNKNOWN_NAME",
            UrvmStatus::Numerical => c"URVM_STATUS_NUMERICAL",
            UrvmStatus::VersionMismatch => c"URVM_STATUS_VERSION_MISMATCH",
            UrvmStatus::Internal => c"URVM_STATUS_INTERNAL",
        }
    }
}

/// Why a C API call failed: the crate's own errors plus what only the boundary
/// can see (pointers, handles, struct versions, panics).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FfiError {
    /// A required pointer was NULL.
    Null(&'static str),
    /// Not a live handle of the expected kind.
    Handle {
        kind: &'static str,
        why: &'static str,
    },
    /// The handle was marked failed.
    Failed(&'static str),
    /// A `struct_size` this library does not know.
    Version {
        what: &'static str,
        got: u32,
        expected: u32,
    },
    /// A caught panic, with its message.
    Panic(String),
    /// An error of the crate.
    Core(Error),
}

impl From<Error> for FfiError {
    fn from(e: Error) -> Self {
        FfiError::Core(e)
    }
}

/// Shorthand for the boundary's results.
pub(crate) type FfiResult<T> = std::result::Result<T, FfiError>;

/// The one place that maps errors to status codes.
pub(crate) fn status_of(e: &FfiError) -> UrvmStatus {
    match e {
        FfiError::Null(_) => UrvmStatus::NullPointer,
        FfiError::Handle { .. } => UrvmStatus::InvalidHandle,
        FfiError::Failed(_) => UrvmStatus::HandleFailed,
        FfiError::Version { .. } => UrvmStatus::VersionMismatch,
        FfiError::Panic(_) => UrvmStatus::Internal,
        FfiError::Core(c) => match c {
            Error::InvalidParameter { .. } => UrvmStatus::InvalidParameter,
            Error::NonFinite { .. } => UrvmStatus::NonFinite,
            Error::DimensionMismatch { .. } => UrvmStatus::DimensionMismatch,
            Error::UnknownName { .. } => UrvmStatus::UnknownName,
            Error::Numerical { .. } => UrvmStatus::Numerical,
        },
    }
}

fn message_of(e: &FfiError) -> String {
    match e {
        FfiError::Null(what) => format!("`{what}` is NULL"),
        FfiError::Handle { kind, why } => format!("not a live {kind} handle: {why}"),
        FfiError::Failed(kind) => format!(
            "this {kind} handle failed in an earlier call (internal error); free it and create a new one"
        ),
        FfiError::Version {
            what,
            got,
            expected,
        } => format!(
            "`{what}.struct_size` is {got}, this library knows {expected} (set it to sizeof the struct, or use the *_default function)"
        ),
        FfiError::Panic(m) => format!("internal error (caught panic): {m}"),
        FfiError::Core(c) => c.to_string(),
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Record `msg` as this thread's last error.
pub(crate) fn set_last_error(function: &str, msg: &str) {
    let text = format!("{function}: {msg}").replace('\0', " ");
    let c = CString::new(text).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Pointer to this thread's last error message (never NULL).
pub(crate) fn last_error_ptr() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// The text of a panic payload: its message (a `&str` or a `String`), else
/// `fallback`. Shared with the FMU's functions.
pub(crate) fn panic_text_or(payload: &(dyn std::any::Any + Send), fallback: &str) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        fallback.to_string()
    }
}

/// The text of a panic payload.
pub(crate) fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    panic_text_or(payload, "unknown panic payload")
}

/// Run the body of the entry point `function`: a panic is caught and becomes
/// `URVM_STATUS_INTERNAL`, an error becomes its status and this thread's last
/// error message.
pub(crate) fn call(function: &'static str, body: impl FnOnce() -> FfiResult<()>) -> UrvmStatus {
    let r = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(r) => r,
        Err(p) => Err(FfiError::Panic(panic_text(&*p))),
    };
    match r {
        Ok(()) => UrvmStatus::Ok,
        Err(e) => {
            // Formatting the message must not unwind across the boundary either.
            let _ = catch_unwind(AssertUnwindSafe(|| {
                set_last_error(function, &message_of(&e))
            }));
            status_of(&e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_crate_error_maps_to_its_own_status() {
        let cases = [
            (Error::invalid("x", "bad"), UrvmStatus::InvalidParameter),
            (Error::NonFinite { what: "q" }, UrvmStatus::NonFinite),
            (
                Error::DimensionMismatch {
                    what: "q",
                    expected: 6,
                    got: 5,
                },
                UrvmStatus::DimensionMismatch,
            ),
            (
                Error::UnknownName {
                    kind: "scheme",
                    name: "x".into(),
                },
                UrvmStatus::UnknownName,
            ),
            (Error::Numerical { what: "x".into() }, UrvmStatus::Numerical),
        ];
        for (e, s) in cases {
            assert_eq!(status_of(&FfiError::Core(e)), s);
        }
    }

    #[test]
    fn a_panic_in_a_body_becomes_internal_status_and_message() {
        let s = call("urvm_test", || panic!("boom"));
        assert_eq!(s, UrvmStatus::Internal);
        let msg = unsafe { std::ffi::CStr::from_ptr(last_error_ptr()) };
        let msg = msg.to_str().unwrap();
        assert!(msg.contains("urvm_test") && msg.contains("boom"), "{msg}");
    }

    #[test]
    fn status_names_follow_the_header_spelling() {
        for (i, s) in UrvmStatus::ALL.iter().enumerate() {
            assert_eq!(*s as i32, i as i32);
            assert!(s.name().to_str().unwrap().starts_with("URVM_STATUS_"));
        }
    }
}
