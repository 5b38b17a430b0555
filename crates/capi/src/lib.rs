//! The C ABI of ppc: the real-time controller and the disturbance observer of `ppc-control`
//! behind opaque handles, for C and C++ robot loops (libfranka, ros2_control, Simulink
//! S-functions). The header, `include/ppc.h`, is generated from these sources by cbindgen
//! (`build.rs`) and kept in the repository.
//!
//! # One code path
//!
//! A `PpcController` holds THE `ppc_control::ControllerComponent` that the simulator drives,
//! and a `PpcObserver` THE `ppc_control::ObserverComponent`: built from a scenario file
//! they are configured from the validated `ppc_sim::Config` (`Config::controller()`,
//! `Config::observer()`), exactly as `ppc run` configures them; built from plain parameters
//! they go through the same `configure`, which checks every parameter.
//!
//! # Rules of every function
//!
//! - Every fallible function returns a `PpcStatusRecord` (`code`, `joint`, `stage`, `value`:
//!   the layout of `ppc_control::StatusRecord`); codes 0 to 14 are the components' own
//!   (`ppc_control::status::code`), 100 and up the C API's (`PpcStatus`).
//! - No panic crosses the boundary: every entry runs under `catch_unwind`; a panic (a bug) is
//!   `PpcStatus::Panic` and poisons the handle (every later call on it returns `Panic`).
//! - A NULL or misaligned pointer is `PpcStatus::NullPointer` (`value` = the argument's
//!   1-based position); an array whose length is not the joint count is
//!   `PpcStatus::WrongLength` (`value` = the length given), checked before the array is read.
//! - Errors of the constructors come with a message copied into a caller buffer
//!   (`char *error, size_t error_len`: truncated at a UTF-8 boundary and NUL-terminated; the
//!   record's `value` is the full message's length in bytes). Nothing is ever returned that
//!   the caller must free, except the handles (`ppc_controller_destroy`,
//!   `ppc_observer_destroy`).
//! - Every allocation happens in the constructors: `update`, `command`, `estimate`,
//!   `activate`, `deactivate` and `reset` allocate nothing (a counting-allocator test checks).
//! - A handle is used by one thread at a time (it may move between threads).
//!
//! # From C
//!
//! ```c
//! #include "ppc.h"
//! char err[512];
//! PpcController *c = NULL;
//! const char *set[] = {"sim.t_end=5"};
//! PpcStatusRecord s = ppc_controller_from_scenario("scenarios/paper/delay1.toml", set, 1, &c,
//!                                                  err, sizeof err);
//! if (s.code != PPC_STATUS_OK) { fprintf(stderr, "%s\n", err); return 1; }
//! ppc_controller_activate(c);
//! double q[2], qd[2], u[2];
//! /* each cycle: the newest measurement (q, qd) taken at the robot at time `stamp` */
//! s = ppc_controller_update(c, t, stamp, q, 2, qd, 2);
//! ppc_controller_command(c, u, 2);   /* held on a failed update */
//! ppc_controller_destroy(c);
//! ```
//!
//! # From Rust
//!
//! The same functions (`unsafe`, raw pointers) are callable from Rust, which the tests and the
//! benchmark do:
//!
//! ```
//! use ppc_capi::*;
//! use std::ffi::{CStr, c_char};
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper/delay1.toml\0");
//! let mut c: *mut PpcController = std::ptr::null_mut();
//! let mut err = [0 as c_char; 256];
//! // SAFETY: a NUL-terminated path, no overrides, valid out and buffer pointers.
//! let s = unsafe {
//!     ppc_controller_from_scenario(path.as_ptr().cast(), std::ptr::null(), 0, &mut c, err.as_mut_ptr(), err.len())
//! };
//! assert_eq!(s.code, PpcStatus::Ok as u32);
//! let (q, qd, mut u) = ([0.0; 2], [0.0; 2], [0.0; 2]);
//! // SAFETY: `c` is a live handle; the arrays hold 2 values each.
//! unsafe {
//!     assert_eq!(ppc_controller_activate(c).code, PpcStatus::Ok as u32);
//!     let s = ppc_controller_update(c, 0.0, -0.008, q.as_ptr(), 2, qd.as_ptr(), 2);
//!     assert_eq!(s.code, PpcStatus::Ok as u32);
//!     assert_eq!(ppc_controller_command(c, u.as_mut_ptr(), 2).code, PpcStatus::Ok as u32);
//!     // A wrong length is a status, not a crash.
//!     let s = ppc_controller_update(c, 1e-4, -0.0079, q.as_ptr(), 3, qd.as_ptr(), 2);
//!     assert_eq!(s.code, PpcStatus::WrongLength as u32);
//!     assert_eq!(CStr::from_ptr(ppc_status_name(s.code)).to_str(), Ok("WRONG_LENGTH"));
//!     ppc_controller_destroy(c);
//! }
//! assert!((u[0] - (-0.015812660)).abs() < 1e-8); // SPEC golden value u(0)
//! ```

// The C ABI needs `#[unsafe(no_mangle)]` and raw pointers: `unsafe` is allowed in this crate
// only (the workspace denies it). Every `unsafe` block is small and says why it is sound.
#![allow(unsafe_code)]
#![warn(clippy::undocumented_unsafe_blocks)]

use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

use ppc_control::status::code;

mod controller;
mod observer;

pub use controller::*;
pub use observer::*;

/// The version of this C ABI: bumped on any incompatible change of a function or a struct.
pub const PPC_ABI_VERSION: u32 = 1;

/// Status codes of `PpcStatusRecord::code`. 0 to 16 are the components' codes
/// (`ppc_control::status::code`, the same numbers, never renumbered); 100 and up are the C
/// API's own.
///
/// | code | name | `joint` | `value` |
/// |---|---|---|---|
/// | 0 | `OK` | -1 | 0 |
/// | 1 | `CLAMPED` | the joint | the unclamped normalised error, beyond `clamp_at` (`stage` 1 position, 2 velocity) |
/// | 2 | `FUNNEL_LEFT` | the joint | the normalised error, `>= 1` in magnitude (`stage` 1 or 2) |
/// | 3 | `NON_FINITE_MEASUREMENT` | the joint | the value of `q` or `qd` |
/// | 4 | `NON_FINITE_TIME` | -1 | the value of `t` or of the stamp |
/// | 5 | `STAMP_BACKWARDS` | -1 | `stamp - previous stamp` (< 0) |
/// | 6 | `STAMP_IN_FUTURE` | -1 | `stamp - t` (> the stamp tolerance) |
/// | 7 | `STAMP_TOO_OLD` | -1 | `tau_s = t - stamp` (> `max_state_delay`) |
/// | 8 | `TIME_NOT_INCREASING` | -1 | `t - previous t` (<= 0) |
/// | 9 | `WRONG_LENGTH` | -1 | the length given |
/// | 10 | `NOT_ACTIVE` | -1 | 0 |
/// | 11 | `HISTORY` | -1 | the time asked of the output history |
/// | 12 | `NON_FINITE_RESULT` | the joint, or -1 | 0 |
/// | 13 | `NON_FINITE_TORQUE` | the joint | the applied torque's value (observer) |
/// | 14 | `PERIOD_MISMATCH` | -1 | `t - t_last` (observer) |
/// | 15 | `NON_FINITE_COMMAND` | the joint | the law's NaN or infinite output (a user law; the command is held) |
/// | 16 | `LAW_FAILED` | -1 | the law's own error code (a user law: a plugin's return value) |
/// | 100 | `NULL_POINTER` | -1 | the 1-based position of the NULL or misaligned argument |
/// | 101 | `INVALID_ARGUMENT` | -1 | the message's length (constructors): a string not UTF-8, an unknown enum value |
/// | 102 | `INVALID_CONFIG` | -1 | the message's length: the scenario or the parameters do not validate |
/// | 103 | `PANIC` | -1 | the message's length, or 0: a bug; the handle is poisoned |
/// | 104 | `NO_REFERENCE` | -1 | 0: `ppc_controller_reference` before the first update that reached the law (since activation or reset); nothing written |
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PpcStatus {
    /// The call succeeded.
    Ok = 0,
    /// A normalised error reached +-1 and was clamped; the command was computed.
    Clamped = 1,
    /// A normalised error reached +-1; the command is held.
    FunnelLeft = 2,
    /// A measured `q` or `qd` is NaN or infinite.
    NonFiniteMeasurement = 3,
    /// `t` or the stamp is NaN or infinite.
    NonFiniteTime = 4,
    /// The stamp is older than the previous update's stamp.
    StampBackwards = 5,
    /// The stamp lies after `t` by more than the stamp tolerance.
    StampInFuture = 6,
    /// `tau_s = t - stamp` exceeds `max_state_delay`.
    StampTooOld = 7,
    /// `t` is not later than the previous update's `t`.
    TimeNotIncreasing = 8,
    /// An array's length is not the joint count.
    WrongLength = 9,
    /// The component is not active.
    NotActive = 10,
    /// The controller's output history could not serve the integral window.
    History = 11,
    /// A result would be NaN or infinite.
    NonFiniteResult = 12,
    /// The applied torque given to the observer is NaN or infinite.
    NonFiniteTorque = 13,
    /// The observer was updated after a time other than its period.
    PeriodMismatch = 14,
    /// A user law's output is NaN or infinite; the command is held.
    NonFiniteCommand = 15,
    /// A user law failed for a reason of its own; the command is held.
    LawFailed = 16,
    /// A required pointer is NULL or misaligned.
    NullPointer = 100,
    /// A string is not UTF-8, or an enum field has an unknown value.
    InvalidArgument = 101,
    /// The scenario or the parameters do not validate (the message says what and how to fix).
    InvalidConfig = 102,
    /// A bug: a panic was caught at the boundary; the handle is poisoned.
    Panic = 103,
    /// No reference has been evaluated yet: `ppc_controller_reference` before the first
    /// update that reached the law (since activation or reset); nothing was written.
    NoReference = 104,
}

/// The outcome of a call: the layout of `ppc_control::StatusRecord` (`#[repr(C)]`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpcStatusRecord {
    /// What happened: a `PpcStatus` value.
    pub code: u32,
    /// The joint concerned, 0-based, or -1 if none.
    pub joint: i32,
    /// The stage of a funnel status: 0 none, 1 position, 2 velocity.
    pub stage: u32,
    /// The status's number (see `PpcStatus` for each code), 0 if none.
    pub value: f64,
}

impl PpcStatusRecord {
    /// A record of the C API's own (`joint = -1`, `stage = 0`).
    pub const fn api(status: PpcStatus, value: f64) -> PpcStatusRecord {
        PpcStatusRecord {
            code: status as u32,
            joint: -1,
            stage: 0,
            value,
        }
    }

    /// Success.
    pub const OK: PpcStatusRecord = PpcStatusRecord::api(PpcStatus::Ok, 0.0);

    /// Whether the call succeeded (`OK`, or `CLAMPED`: a command was computed).
    pub fn is_ok(&self) -> bool {
        self.code == PpcStatus::Ok as u32 || self.code == PpcStatus::Clamped as u32
    }
}

impl From<ppc_control::StatusRecord> for PpcStatusRecord {
    fn from(r: ppc_control::StatusRecord) -> PpcStatusRecord {
        PpcStatusRecord {
            code: r.code,
            joint: r.joint,
            stage: r.stage,
            value: r.value,
        }
    }
}

/// The name of a status code (`"OK"`, `"WRONG_LENGTH"`, ..., `"UNKNOWN"` for another number):
/// a static NUL-terminated string, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn ppc_status_name(code: u32) -> *const c_char {
    guard(|| status_name(code)).unwrap_or(c"UNKNOWN").as_ptr()
}

/// What a loop does with a status (ppc's one policy, `ppc_control::status::verdict`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PpcVerdict {
    /// A new command was written: send or apply it.
    Applied = 0,
    /// A new command was written from a clamped error: apply it, warn.
    Flagged = 1,
    /// An out-of-order or early measurement: hold the command, go on (count it).
    Skipped = 2,
    /// The run ends: a normalised error left its funnel.
    EndFunnelLeft = 3,
    /// The run ends: the newest measurement is too old.
    EndLinkLost = 4,
    /// The run ends: a value became non-finite.
    EndDiverged = 5,
    /// The run ends: a user's law failed or wrote NaN.
    EndControllerFailed = 6,
    /// The run ends: the caller broke the contract (lengths, not active, period, unknown
    /// code).
    EndCallerError = 7,
}

/// What a loop does with the status `code` (the one policy of every front end: the
/// simulator, `ppc controller`, Python, C): apply, warn, skip, or end the run and why.
#[unsafe(no_mangle)]
pub extern "C" fn ppc_status_verdict(code: u32) -> PpcVerdict {
    guard(|| verdict_of(code)).unwrap_or(PpcVerdict::EndCallerError)
}

/// [`ppc_status_verdict`] in Rust.
pub fn verdict_of(c: u32) -> PpcVerdict {
    use ppc_control::{EndCause as E, Verdict as V};
    match ppc_control::status::verdict(c) {
        V::Applied => PpcVerdict::Applied,
        V::Flagged => PpcVerdict::Flagged,
        V::Skipped => PpcVerdict::Skipped,
        V::Ends(E::FunnelLeft) => PpcVerdict::EndFunnelLeft,
        V::Ends(E::LinkLost) => PpcVerdict::EndLinkLost,
        V::Ends(E::Diverged) => PpcVerdict::EndDiverged,
        V::Ends(E::ControllerFailed) => PpcVerdict::EndControllerFailed,
        V::Ends(E::CallerError) => PpcVerdict::EndCallerError,
    }
}

/// What to do about a status, in one sentence naming the key or call to change (an empty
/// string for the statuses without one): `STAMP_TOO_OLD` names `delay.state.tolerance`,
/// `HISTORY` the update period against `min_period` (`ppc_control::status::code::hint`),
/// `NO_REFERENCE` the first update. A static string; never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn ppc_status_hint(code: u32) -> *const c_char {
    guard(|| status_hint(code)).unwrap_or(c"").as_ptr()
}

/// `ppc_status_hint` as a `CStr`.
pub fn status_hint(c: u32) -> &'static CStr {
    match c {
        104 => c"no reference has been evaluated yet: call ppc_controller_reference after the first ppc_controller_update that returned OK (or CLAMPED, FUNNEL_LEFT) since activation or reset",
        102 => c"the scenario or the parameters do not validate: the message in the caller's buffer names each key and its fix",
        c => code::hint(c),
    }
}

/// `ppc_status_name` as a `CStr`.
pub fn status_name(c: u32) -> &'static CStr {
    match c {
        code::OK => c"OK",
        code::CLAMPED => c"CLAMPED",
        code::FUNNEL_LEFT => c"FUNNEL_LEFT",
        code::NON_FINITE_MEASUREMENT => c"NON_FINITE_MEASUREMENT",
        code::NON_FINITE_TIME => c"NON_FINITE_TIME",
        code::STAMP_BACKWARDS => c"STAMP_BACKWARDS",
        code::STAMP_IN_FUTURE => c"STAMP_IN_FUTURE",
        code::STAMP_TOO_OLD => c"STAMP_TOO_OLD",
        code::TIME_NOT_INCREASING => c"TIME_NOT_INCREASING",
        code::WRONG_LENGTH => c"WRONG_LENGTH",
        code::NOT_ACTIVE => c"NOT_ACTIVE",
        code::HISTORY => c"HISTORY",
        code::NON_FINITE_RESULT => c"NON_FINITE_RESULT",
        code::NON_FINITE_TORQUE => c"NON_FINITE_TORQUE",
        code::PERIOD_MISMATCH => c"PERIOD_MISMATCH",
        code::NON_FINITE_COMMAND => c"NON_FINITE_COMMAND",
        code::LAW_FAILED => c"LAW_FAILED",
        100 => c"NULL_POINTER",
        101 => c"INVALID_ARGUMENT",
        102 => c"INVALID_CONFIG",
        103 => c"PANIC",
        104 => c"NO_REFERENCE",
        _ => c"UNKNOWN",
    }
}

/// The version of the library (the crate's, e.g. `"0.1.0"`): a static NUL-terminated string.
#[unsafe(no_mangle)]
pub extern "C" fn ppc_version() -> *const c_char {
    const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    VERSION.as_ptr().cast()
}

/// The C ABI version this library implements (`PPC_ABI_VERSION`): compare it with the
/// header's `PPC_ABI_VERSION` at start-up.
#[unsafe(no_mangle)]
pub extern "C" fn ppc_abi_version() -> u32 {
    PPC_ABI_VERSION
}

// ---------------------------------------------------------------------------------------------
// Helpers shared by the handles.

/// Runs `f`, turning a panic into `PpcStatus::Panic` (the message, if any, in `panic`).
pub(crate) fn guard<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        if let Some(s) = p.downcast_ref::<&str>() {
            (*s).to_string()
        } else if let Some(s) = p.downcast_ref::<String>() {
            s.clone()
        } else {
            "(no message)".to_string()
        }
    })
}

/// A `NULL_POINTER` record for argument `position` (1-based).
pub(crate) fn null_pointer(position: u32) -> PpcStatusRecord {
    PpcStatusRecord::api(PpcStatus::NullPointer, f64::from(position))
}

/// A `WRONG_LENGTH` record for a length `got`.
pub(crate) fn wrong_length(got: usize) -> PpcStatusRecord {
    PpcStatusRecord::api(PpcStatus::WrongLength, got as f64)
}

/// Whether `p` may be read as (or written to as) a `T`: non-NULL and aligned.
pub(crate) fn usable<T>(p: *const T) -> bool {
    !p.is_null() && p.is_aligned()
}

/// The `n` values at `p`, or `Err(NULL_POINTER at position)`; `n = 0` gives an empty slice
/// whatever `p`.
///
/// # Safety
///
/// Unless `n = 0`, a non-NULL aligned `p` must point to `n` initialised values that stay
/// valid and unwritten for `'a`.
pub(crate) unsafe fn slice<'a, T>(
    p: *const T,
    n: usize,
    position: u32,
) -> Result<&'a [T], PpcStatusRecord> {
    if n == 0 {
        return Ok(&[]);
    }
    if !usable(p) {
        return Err(null_pointer(position));
    }
    // SAFETY: non-NULL and aligned (checked); `n` values valid for `'a` by the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The `n` writable values at `p`, as `slice`.
///
/// # Safety
///
/// Unless `n = 0`, a non-NULL aligned `p` must point to `n` values writable for `'a` and not
/// otherwise accessed meanwhile.
pub(crate) unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    position: u32,
) -> Result<&'a mut [T], PpcStatusRecord> {
    if n == 0 {
        return Ok(&mut []);
    }
    if !usable(p.cast_const()) {
        return Err(null_pointer(position));
    }
    // SAFETY: non-NULL and aligned (checked); `n` writable values for `'a` by the caller's
    // contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The NUL-terminated UTF-8 string at `p`.
///
/// # Safety
///
/// A non-NULL `p` must point to a NUL-terminated string valid for `'a`.
pub(crate) unsafe fn text<'a>(p: *const c_char, position: u32) -> Result<&'a str, Failure> {
    if p.is_null() {
        return Err(Failure::null(
            position,
            format!("argument {position} is NULL"),
        ));
    }
    // SAFETY: non-NULL; NUL-terminated and valid for `'a` by the caller's contract.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str().map_err(|e| {
        Failure::new(
            PpcStatus::InvalidArgument,
            format!("argument {position} is not UTF-8 ({e}): give a UTF-8 string"),
        )
    })
}

/// A constructor's failure: a status and its message.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Failure {
    pub(crate) status: PpcStatus,
    /// For `NULL_POINTER`: the argument's position.
    pub(crate) position: u32,
    pub(crate) message: String,
}

impl Failure {
    pub(crate) fn new(status: PpcStatus, message: String) -> Failure {
        Failure {
            status,
            position: 0,
            message,
        }
    }
    pub(crate) fn null(position: u32, message: String) -> Failure {
        Failure {
            status: PpcStatus::NullPointer,
            position,
            message,
        }
    }
}

/// Copies `message` into the caller's buffer `buf` of `len` bytes: at most `len - 1` bytes
/// (cut at a UTF-8 boundary), then a NUL. Nothing is written when `buf` is NULL or `len` is 0.
/// Returns the full message's length in bytes.
///
/// # Safety
///
/// A non-NULL `buf` must point to `len` writable bytes.
pub(crate) unsafe fn write_message(buf: *mut c_char, len: usize, message: &str) -> usize {
    if buf.is_null() || len == 0 {
        return message.len();
    }
    let mut n = message.len().min(len - 1);
    while !message.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: `buf` points to `len` writable bytes (the caller's contract); `n + 1 <= len`.
    let out = unsafe { std::slice::from_raw_parts_mut(buf.cast::<u8>(), n + 1) };
    out[..n].copy_from_slice(&message.as_bytes()[..n]);
    out[n] = 0;
    message.len()
}

/// Ends a constructor: stores the handle (or NULL) in `*out`, the message (or "") in the
/// buffer, and returns the record.
///
/// # Safety
///
/// `out` is NULL or points to a writable handle pointer; `error` as `write_message`.
pub(crate) unsafe fn finish_new<H>(
    result: Result<Result<H, Failure>, String>,
    out: *mut *mut H,
    error: *mut c_char,
    error_len: usize,
) -> PpcStatusRecord {
    let result = match result {
        Ok(r) => r,
        Err(panic) => Err(Failure::new(
            PpcStatus::Panic,
            format!("internal error (a bug, please report it): {panic}"),
        )),
    };
    let (handle, failure) = match result {
        Ok(h) => (Box::into_raw(Box::new(h)), None),
        Err(f) => (std::ptr::null_mut(), Some(f)),
    };
    if usable(out.cast_const()) {
        // SAFETY: `out` is non-NULL, aligned and writable (the caller's contract).
        unsafe { out.write(handle) };
    } else if !handle.is_null() {
        // Nowhere to put it (the constructors check `out` first; kept for safety).
        // SAFETY: `handle` came from `Box::into_raw` just above and was never shared.
        drop(unsafe { Box::from_raw(handle) });
    }
    let message = failure.as_ref().map_or("", |f| f.message.as_str());
    // SAFETY: the caller's contract on `error`.
    let length = unsafe { write_message(error, error_len, message) };
    match failure {
        None => PpcStatusRecord::OK,
        Some(f) if f.status == PpcStatus::NullPointer => null_pointer(f.position),
        Some(f) => PpcStatusRecord::api(f.status, length as f64),
    }
}

/// The overrides `KEY=VALUE` at `p` (`n` strings).
///
/// # Safety
///
/// Unless `n = 0`, `p` must point to `n` pointers to NUL-terminated strings.
pub(crate) unsafe fn overrides(
    p: *const *const c_char,
    n: usize,
    position: u32,
) -> Result<Vec<String>, Failure> {
    // SAFETY: the caller's contract.
    let ptrs = unsafe { slice(p, n, position) }.map_err(|_| {
        Failure::null(
            position,
            format!("argument {position} (the overrides) is NULL with a count of {n}"),
        )
    })?;
    let mut out = Vec::with_capacity(n);
    for (i, &s) in ptrs.iter().enumerate() {
        if s.is_null() {
            return Err(Failure::null(
                position,
                format!("argument {position}: override {} of {n} is NULL", i + 1),
            ));
        }
        // SAFETY: non-NULL; NUL-terminated by the caller's contract.
        let s = unsafe { CStr::from_ptr(s) };
        out.push(
            s.to_str()
                .map_err(|e| {
                    Failure::new(
                        PpcStatus::InvalidArgument,
                        format!(
                            "argument {position}: override {} of {n} is not UTF-8 ({e})",
                            i + 1
                        ),
                    )
                })?
                .to_string(),
        );
    }
    Ok(out)
}

/// The validated scenario of a `*_from_scenario` constructor: `out` (argument 4) must not be
/// NULL, `path` (argument 1) and the `n_overrides` overrides (argument 2) are read, and the
/// file is loaded with them as `ppc run --set` does.
///
/// # Safety
///
/// `path` is NULL or NUL-terminated; `overrides` points to `n_overrides` NUL-terminated strings
/// (unless `n_overrides` is 0).
pub(crate) unsafe fn scenario_for<H>(
    path: *const c_char,
    overrides: *const *const c_char,
    n_overrides: usize,
    out: *mut *mut H,
) -> Result<ppc_sim::Config, Failure> {
    if !usable(out.cast_const()) {
        return Err(Failure::null(4, "argument 4 (out) is NULL".into()));
    }
    // SAFETY: NUL-terminated (the caller's contract).
    let path = unsafe { text(path, 1) }?;
    // SAFETY: `n_overrides` NUL-terminated strings (the caller's contract).
    let set = unsafe { crate::overrides(overrides, n_overrides, 2) }?;
    load_config(path, &set)
}

/// Loads and validates a scenario file with overrides, as `ppc run --set` does.
pub(crate) fn load_config(path: &str, set: &[String]) -> Result<ppc_sim::Config, Failure> {
    let source = ppc_sim::Source::from_file(std::path::Path::new(path))
        .map_err(|e| Failure::new(PpcStatus::InvalidConfig, e.to_string()))?
        .with_overrides(set);
    ppc_sim::Config::load(&source)
        .map_err(|e| Failure::new(PpcStatus::InvalidConfig, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_the_components_codes() {
        for c in 0..=code::LAST {
            assert_eq!(status_name(c).to_str().unwrap(), code::name(c), "code {c}");
        }
        assert_eq!(status_name(100).to_str(), Ok("NULL_POINTER"));
        assert_eq!(status_name(103).to_str(), Ok("PANIC"));
        assert_eq!(status_name(code::LAST + 1).to_str(), Ok("UNKNOWN"));
        assert_eq!(code::name(code::LAST + 1), "UNKNOWN");
        assert_eq!(status_name(104).to_str(), Ok("NO_REFERENCE"));
        // The hints name the key to change.
        assert!(
            status_hint(code::STAMP_TOO_OLD)
                .to_str()
                .unwrap()
                .contains("delay.state.tolerance")
        );
        assert!(
            status_hint(code::HISTORY)
                .to_str()
                .unwrap()
                .contains("min_period")
        );
        assert_eq!(status_hint(code::OK).to_str(), Ok(""));
    }

    #[test]
    fn the_verdicts_are_the_components_policy() {
        assert_eq!(verdict_of(code::OK), PpcVerdict::Applied);
        assert_eq!(verdict_of(code::CLAMPED), PpcVerdict::Flagged);
        assert_eq!(verdict_of(code::STAMP_BACKWARDS), PpcVerdict::Skipped);
        assert_eq!(verdict_of(code::FUNNEL_LEFT), PpcVerdict::EndFunnelLeft);
        assert_eq!(verdict_of(code::STAMP_TOO_OLD), PpcVerdict::EndLinkLost);
        assert_eq!(verdict_of(code::NON_FINITE_RESULT), PpcVerdict::EndDiverged);
        assert_eq!(
            verdict_of(code::LAW_FAILED),
            PpcVerdict::EndControllerFailed
        );
        assert_eq!(verdict_of(100), PpcVerdict::EndCallerError);
    }

    #[test]
    fn the_enum_mirrors_the_component_codes() {
        use PpcStatus as S;
        let pairs = [
            (S::Ok, code::OK),
            (S::Clamped, code::CLAMPED),
            (S::FunnelLeft, code::FUNNEL_LEFT),
            (S::NonFiniteMeasurement, code::NON_FINITE_MEASUREMENT),
            (S::NonFiniteTime, code::NON_FINITE_TIME),
            (S::StampBackwards, code::STAMP_BACKWARDS),
            (S::StampInFuture, code::STAMP_IN_FUTURE),
            (S::StampTooOld, code::STAMP_TOO_OLD),
            (S::TimeNotIncreasing, code::TIME_NOT_INCREASING),
            (S::WrongLength, code::WRONG_LENGTH),
            (S::NotActive, code::NOT_ACTIVE),
            (S::History, code::HISTORY),
            (S::NonFiniteResult, code::NON_FINITE_RESULT),
            (S::NonFiniteTorque, code::NON_FINITE_TORQUE),
            (S::PeriodMismatch, code::PERIOD_MISMATCH),
            (S::NonFiniteCommand, code::NON_FINITE_COMMAND),
            (S::LawFailed, code::LAW_FAILED),
        ];
        for (s, c) in pairs {
            assert_eq!(s as u32, c, "{s:?}");
        }
    }

    #[test]
    fn the_record_has_the_components_layout() {
        use std::mem::{align_of, offset_of, size_of};
        type R = ppc_control::StatusRecord;
        assert_eq!(size_of::<PpcStatusRecord>(), size_of::<R>());
        assert_eq!(align_of::<PpcStatusRecord>(), align_of::<R>());
        assert_eq!(offset_of!(PpcStatusRecord, code), offset_of!(R, code));
        assert_eq!(offset_of!(PpcStatusRecord, joint), offset_of!(R, joint));
        assert_eq!(offset_of!(PpcStatusRecord, stage), offset_of!(R, stage));
        assert_eq!(offset_of!(PpcStatusRecord, value), offset_of!(R, value));
    }

    #[test]
    fn a_panic_is_caught_with_its_message() {
        let r: Result<(), String> = guard(|| panic!("boom {}", 7));
        assert_eq!(r, Err("boom 7".to_string()));
        let r: Result<(), String> = guard(|| std::panic::panic_any(3u8));
        assert_eq!(r, Err("(no message)".to_string()));
        assert_eq!(guard(|| 5), Ok(5));
    }

    #[test]
    fn messages_are_cut_at_a_character_boundary_and_terminated() {
        let mut buf = [0x55 as c_char; 8];
        // "é" is two bytes: 6 bytes of "abcdé" plus NUL fit in 7, the "é" would straddle 8.
        // SAFETY: `buf` holds 8 writable bytes.
        let n = unsafe { write_message(buf.as_mut_ptr(), 7, "abcdéfgh") };
        assert_eq!(n, "abcdéfgh".len());
        // SAFETY: NUL-terminated within the buffer (written above).
        let s = unsafe { CStr::from_ptr(buf.as_ptr()) };
        assert_eq!(s.to_str(), Ok("abcdé"));
        assert_eq!(buf[7], 0x55, "nothing written past len");
        // SAFETY: 5 writable bytes; the cut falls inside "é" (bytes 4 and 5): only "abcd".
        let n = unsafe { write_message(buf.as_mut_ptr(), 5, "abcdé") };
        assert_eq!(n, 6);
        // SAFETY: NUL-terminated (written above).
        assert_eq!(unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str(), Ok("abcd"));
        // A NULL buffer or a zero length: nothing written, the length returned.
        // SAFETY: NULL is allowed.
        assert_eq!(unsafe { write_message(std::ptr::null_mut(), 10, "xyz") }, 3);
        let mut one = [0x55 as c_char; 1];
        // SAFETY: 1 writable byte: only the NUL.
        unsafe { write_message(one.as_mut_ptr(), 1, "xyz") };
        assert_eq!(one[0], 0);
    }

    #[test]
    fn version_strings_are_terminated() {
        // SAFETY: static NUL-terminated strings.
        let v = unsafe { CStr::from_ptr(ppc_version()) };
        assert_eq!(v.to_str(), Ok(env!("CARGO_PKG_VERSION")));
        assert_eq!(ppc_abi_version(), PPC_ABI_VERSION);
    }
}
