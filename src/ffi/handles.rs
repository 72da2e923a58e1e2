//! Opaque handles: boxed Rust values behind a pointer, a registry of the live
//! ones, a per-kind magic number and a failed flag.
//!
//! Every call looks the pointer up in the registry before dereferencing it, so a
//! freed handle (use after free, double free), a pointer that was never a handle
//! and a handle of another kind are refused with `URVM_STATUS_INVALID_HANDLE`
//! without reading the memory behind them. The magic number, checked after the
//! look-up and overwritten on free, is a second line of defence. (A new handle
//! that happens to reuse a freed address is indistinguishable from the old one:
//! that case cannot be detected.) The look-up takes a mutex and searches a
//! `BTreeMap`; it does not allocate.
//!
//! A panic while a handle is in use is caught, the handle is marked failed, and
//! every later call with it but its `*_free` returns `URVM_STATUS_HANDLE_FAILED`.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use super::args::write_value;
use super::status::{call, panic_text, FfiError, FfiResult, UrvmStatus};

/// Written over the magic number when a handle is freed.
const FREED_MAGIC: u64 = 0xDEAD_DEAD_DEAD_DEAD;

/// Address -> kind name of every live handle.
static LIVE: Mutex<BTreeMap<usize, &'static str>> = Mutex::new(BTreeMap::new());

fn live() -> std::sync::MutexGuard<'static, BTreeMap<usize, &'static str>> {
    // The lock is never held while user code or library numerics run, so a
    // poisoned lock still guards a consistent map.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// The common head of every handle.
#[derive(Debug)]
pub(crate) struct Header {
    magic: AtomicU64,
    failed: AtomicBool,
}

impl Header {
    fn new(magic: u64) -> Self {
        Header {
            magic: AtomicU64::new(magic),
            failed: AtomicBool::new(false),
        }
    }
}

/// A kind of handle.
pub(crate) trait Handle: Sized + 'static {
    /// The kind's name in messages (`model`, `resolver`, ...).
    const KIND: &'static str;
    /// The kind's magic number.
    const MAGIC: u64;
    /// The handle's header.
    fn header(&self) -> &Header;
}

/// Box `h`, register it and return its pointer.
fn register<H: Handle>(h: H) -> *mut H {
    let p = Box::into_raw(Box::new(h));
    live().insert(p as usize, H::KIND);
    p
}

fn check_live<H: Handle>(p: *const H, what: &'static str) -> FfiResult<()> {
    if p.is_null() {
        return Err(FfiError::Null(what));
    }
    match live().get(&(p as usize)) {
        Some(k) if *k == H::KIND => Ok(()),
        Some(_) => Err(FfiError::Handle {
            kind: H::KIND,
            why: "it is a handle of another kind",
        }),
        None => Err(FfiError::Handle {
            kind: H::KIND,
            why: "freed already, or never created by this library",
        }),
    }
}

fn check_header(h: &Header, kind: &'static str, magic: u64) -> FfiResult<()> {
    if h.magic.load(Ordering::Relaxed) != magic {
        return Err(FfiError::Handle {
            kind,
            why: "its magic number is wrong (freed or corrupted)",
        });
    }
    if h.failed.load(Ordering::Relaxed) {
        return Err(FfiError::Failed(kind));
    }
    Ok(())
}

fn guarded<H: Handle, R>(h: &H, f: impl FnOnce() -> FfiResult<R>) -> FfiResult<R> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            h.header().failed.store(true, Ordering::Relaxed);
            Err(FfiError::Panic(panic_text(&*p)))
        }
    }
}

/// Run `f` on the live handle `p` (shared access). A panic in `f` marks the
/// handle failed.
///
/// # Safety
/// `p` must be NULL, or a pointer that this library returned (live handles are
/// checked in the registry before they are dereferenced).
pub(crate) unsafe fn with_ref<H: Handle, R>(
    p: *const H,
    what: &'static str,
    f: impl FnOnce(&H) -> FfiResult<R>,
) -> FfiResult<R> {
    check_live(p, what)?;
    // SAFETY: registered, hence a live Box<H> allocation.
    let h = unsafe { &*p };
    check_header(h.header(), H::KIND, H::MAGIC)?;
    guarded(h, || f(h))
}

/// Run `f` on the live handle `p` (exclusive access: the caller must not use
/// the handle from another thread at the same time). A panic in `f` marks the
/// handle failed.
///
/// # Safety
/// As [`with_ref`], and no other thread uses the handle during the call.
pub(crate) unsafe fn with_mut<H: Handle, R>(
    p: *mut H,
    what: &'static str,
    f: impl FnOnce(&mut H) -> FfiResult<R>,
) -> FfiResult<R> {
    check_live(p, what)?;
    // SAFETY: registered, hence a live Box<H> allocation; exclusive by contract.
    let h = unsafe { &mut *p };
    check_header(h.header(), H::KIND, H::MAGIC)?;
    let failed: *const AtomicBool = &h.header().failed;
    match catch_unwind(AssertUnwindSafe(|| f(h))) {
        Ok(r) => r,
        Err(payload) => {
            // SAFETY: the handle is still alive; the closure's borrow ended.
            unsafe { (*failed).store(true, Ordering::Relaxed) };
            Err(FfiError::Panic(panic_text(&*payload)))
        }
    }
}

/// The body of the entry point `function` on the handle `p`: [`with_ref`]
/// under [`call`].
///
/// # Safety
/// As [`with_ref`].
pub(crate) unsafe fn call_ref<H: Handle>(
    function: &'static str,
    p: *const H,
    what: &'static str,
    f: impl FnOnce(&H) -> FfiResult<()>,
) -> UrvmStatus {
    call(function, || unsafe { with_ref(p, what, f) })
}

/// The body of the entry point `function` on the handle `p`: [`with_mut`]
/// under [`call`].
///
/// # Safety
/// As [`with_mut`].
pub(crate) unsafe fn call_mut<H: Handle>(
    function: &'static str,
    p: *mut H,
    what: &'static str,
    f: impl FnOnce(&mut H) -> FfiResult<()>,
) -> UrvmStatus {
    call(function, || unsafe { with_mut(p, what, f) })
}

/// The body of a `urvm_*_create` function: set `*out` (named `what`) to NULL,
/// then make the handle from its header and register it in `*out`. On failure
/// `*out` stays NULL.
///
/// # Safety
/// `out` must be NULL or valid for writing a pointer.
pub(crate) unsafe fn create<H: Handle>(
    out: *mut *mut H,
    what: &'static str,
    make: impl FnOnce(Header) -> FfiResult<H>,
) -> FfiResult<()> {
    unsafe { write_value(out, what, std::ptr::null_mut())? };
    let h = make(Header::new(H::MAGIC))?;
    // SAFETY: checked writable above.
    unsafe { out.write(register(h)) };
    Ok(())
}

/// Unregister and drop the handle `p`. NULL is accepted and does nothing (as
/// `free(NULL)`); a pointer that is not a live handle of this kind (double free)
/// is refused. Failed handles are freed like any other.
///
/// # Safety
/// As [`with_mut`].
pub(crate) unsafe fn release<H: Handle>(p: *mut H) -> FfiResult<()> {
    if p.is_null() {
        return Ok(());
    }
    {
        let mut map = live();
        match map.get(&(p as usize)) {
            Some(k) if *k == H::KIND => {
                map.remove(&(p as usize));
            }
            Some(_) => {
                return Err(FfiError::Handle {
                    kind: H::KIND,
                    why: "it is a handle of another kind",
                })
            }
            None => {
                return Err(FfiError::Handle {
                    kind: H::KIND,
                    why: "freed already (double free), or never created by this library",
                })
            }
        }
    }
    // SAFETY: it was registered, so it is the live Box<H> we created.
    let b = unsafe { Box::from_raw(p) };
    b.header().magic.store(FREED_MAGIC, Ordering::Relaxed);
    drop(b);
    Ok(())
}

/// Number of live handles of every kind (for tests and leak checks).
pub(crate) fn live_count() -> usize {
    live().len()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Dummy {
        header: Header,
        value: i32,
    }
    impl Handle for Dummy {
        const KIND: &'static str = "dummy";
        const MAGIC: u64 = 0x1234;
        fn header(&self) -> &Header {
            &self.header
        }
    }

    #[test]
    fn a_panic_marks_the_handle_failed_and_free_still_works() {
        let p = register(Dummy {
            header: Header::new(Dummy::MAGIC),
            value: 3,
        });
        let r = unsafe { with_mut(p, "h", |h| Ok(h.value)) };
        assert_eq!(r, Ok(3));
        let r: FfiResult<()> = unsafe { with_mut(p, "h", |_| panic!("injected")) };
        assert!(matches!(r, Err(FfiError::Panic(ref m)) if m.contains("injected")));
        let r = unsafe { with_ref(p, "h", |h| Ok(h.value)) };
        assert_eq!(r, Err(FfiError::Failed("dummy")));
        assert_eq!(unsafe { release(p) }, Ok(()));
        assert!(matches!(
            unsafe { release(p) },
            Err(FfiError::Handle { .. })
        ));
        assert!(matches!(
            unsafe { with_ref(p, "h", |h| Ok(h.value)) },
            Err(FfiError::Handle { .. })
        ));
    }

    #[test]
    fn null_and_unknown_pointers_are_refused_without_dereferencing() {
        let r = unsafe { with_ref(std::ptr::null::<Dummy>(), "h", |h| Ok(h.value)) };
        assert_eq!(r, Err(FfiError::Null("h")));
        // An address that maps to nothing: must be refused, not read.
        let bogus = 0x10 as *const Dummy;
        assert!(matches!(
            unsafe { with_ref(bogus, "h", |h| Ok(h.value)) },
            Err(FfiError::Handle { .. })
        ));
        assert_eq!(unsafe { release(std::ptr::null_mut::<Dummy>()) }, Ok(()));
    }
}
