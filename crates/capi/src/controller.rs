//! The controller handle: THE `ppc_control::ControllerComponent`, configured from a scenario
//! file (`Config::controller()`, as `ppc run`) or from plain parameters.

use std::cell::Cell;
use std::ffi::c_char;

use ppc_control::{
    ControllerComponent, ControllerComponentConfig, Funnel, LawConfig, Measurement, OnViolation,
    PpcConfig, Sinusoids, VelocityLaw,
};

use crate::{
    Failure, PpcStatus, PpcStatusRecord, finish_new, guard, slice, slice_mut, usable, wrong_length,
};

/// Most joints a handle built from plain parameters may have (a bound on `dof` read from the
/// caller's struct before any array is read).
pub const PPC_MAX_DOF: usize = 4096;

/// An opaque controller: `ppc_control::ControllerComponent` (create with
/// `ppc_controller_from_scenario` or `ppc_controller_new`, free with
/// `ppc_controller_destroy`).
#[derive(Debug)]
pub struct PpcController {
    component: ControllerComponent,
    poisoned: Cell<bool>,
}

impl PpcController {
    /// The component inside (for Rust callers and tests).
    pub fn component(&self) -> &ControllerComponent {
        &self.component
    }
}

/// A handle whose use may panic (a bug): the panic poisons it.
pub(crate) trait Handle {
    fn poisoned(&self) -> &Cell<bool>;
}

impl Handle for PpcController {
    fn poisoned(&self) -> &Cell<bool> {
        &self.poisoned
    }
}

/// Runs `f` on the handle at `p` (argument 1): `NULL_POINTER` if `p` is NULL or misaligned,
/// `PANIC` if the handle is poisoned or `f` panics (which poisons it).
///
/// # Safety
///
/// A non-NULL aligned `p` must be a live handle of this library, used by no other thread.
pub(crate) unsafe fn with_mut<H: Handle>(
    p: *mut H,
    f: impl FnOnce(&mut H) -> PpcStatusRecord,
) -> PpcStatusRecord {
    if !usable(p.cast_const()) {
        return crate::null_pointer(1);
    }
    // SAFETY: a live handle used by this thread only (the caller's contract).
    let h = unsafe { &mut *p };
    if h.poisoned().get() {
        return PpcStatusRecord::api(PpcStatus::Panic, 0.0);
    }
    match guard(|| f(&mut *h)) {
        Ok(r) => r,
        Err(_) => {
            h.poisoned().set(true);
            PpcStatusRecord::api(PpcStatus::Panic, 0.0)
        }
    }
}

/// A lifecycle call (`activate`, `deactivate`, `reset`): `f` on the handle, then `OK`.
///
/// # Safety
///
/// As `with_mut`.
pub(crate) unsafe fn lifecycle<H: Handle>(p: *mut H, f: impl FnOnce(&mut H)) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe {
        with_mut(p, |h| {
            f(h);
            PpcStatusRecord::OK
        })
    }
}

/// Frees a handle made by a constructor (NULL is ignored).
///
/// # Safety
///
/// `p` is NULL or a live handle from `Box::into_raw`, not used after this call.
pub(crate) unsafe fn destroy<H>(p: *mut H) {
    if usable(p.cast_const()) {
        // SAFETY: a live handle from `Box::into_raw` (the caller's contract), freed once.
        let h = unsafe { Box::from_raw(p) };
        // Dropping frees vectors only; a panic there (none is possible) must not unwind out.
        let _ = guard(move || drop(h));
    }
}

/// `with_mut` for a read-only use.
///
/// # Safety
///
/// As `with_mut`.
pub(crate) unsafe fn with_ref<H: Handle>(
    p: *const H,
    f: impl FnOnce(&H) -> PpcStatusRecord,
) -> PpcStatusRecord {
    if !usable(p) {
        return crate::null_pointer(1);
    }
    // SAFETY: a live handle not written by any other thread (the caller's contract).
    let h = unsafe { &*p };
    if h.poisoned().get() {
        return PpcStatusRecord::api(PpcStatus::Panic, 0.0);
    }
    match guard(|| f(h)) {
        Ok(r) => r,
        Err(_) => {
            h.poisoned().set(true);
            PpcStatusRecord::api(PpcStatus::Panic, 0.0)
        }
    }
}

/// The exponential funnel `lambda(t) = (start - end) exp(-rate t) + end` (paper eq. 8):
/// finite, `end > 0`, `rate > 0`, `start >= end`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpcFunnel {
    /// `lambda_0`, the bound at `t = 0`.
    pub start: f64,
    /// `lambda_inf > 0`, the steady-state bound.
    pub end: f64,
    /// `phi > 0`, the convergence rate (1/s).
    pub rate: f64,
}

/// Per-joint sinusoids `x_i(t) = offset_i + amplitude_i sin(2 pi frequency_hz_i t + phase_i)`:
/// four arrays of `dof` values each.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PpcSinusoids {
    /// Amplitudes (rad).
    pub amplitude: *const f64,
    /// Frequencies (Hz), finite >= 0.
    pub frequency_hz: *const f64,
    /// Phases (rad).
    pub phase: *const f64,
    /// Offsets (rad).
    pub offset: *const f64,
}

/// The control law of `PpcControllerParams::law`.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PpcLaw {
    /// The paper's delay-compensating PPC: the reference and the funnels at the measurement's
    /// stamp, the integral of its own past outputs over `[stamp - taubar_u, t]`, the scaled
    /// velocity law (eq. 13).
    Proposed = 0,
    /// Bechlioulis and Rovithakis's delay-unaware PPC, scaled velocity law (variant B1).
    BechlioulisScaled = 1,
    /// Bechlioulis and Rovithakis's delay-unaware PPC, plain velocity law (variant B2).
    BechlioulisPlain = 2,
}

/// What an update does when a normalised error reaches +-1
/// (`PpcControllerParams::on_violation`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PpcOnViolation {
    /// Return `FUNNEL_LEFT` and hold the previous command.
    Stop = 0,
    /// Hold the error at +-0.94 (`ppc_control::DEFAULT_CLAMP_AT`; a scenario's
    /// `controller.clamp_at` through `ppc_controller_from_scenario`), compute the command,
    /// return `CLAMPED`.
    Clamp = 1,
}

/// The plain parameters of a PPC controller (the paper's section 3): every array has `dof`
/// values. The sign `s` of the law is +1 (the mass matrix of any robot is positive definite).
/// The model-based yardsticks (PD + gravity, computed torque) need a robot model: build them
/// from a scenario file (`ppc_controller_from_scenario`).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PpcControllerParams {
    /// The number of joints (1 to `PPC_MAX_DOF`).
    pub dof: usize,
    /// A `PpcLaw` value.
    pub law: u32,
    /// Position-stage gains `k_i1 > 0`.
    pub k_position: *const f64,
    /// Velocity-stage gains `k_i2 > 0`.
    pub k_velocity: *const f64,
    /// Position funnels `lambda_i1`.
    pub position_funnel: *const PpcFunnel,
    /// Velocity funnels `lambda_i2`.
    pub velocity_funnel: *const PpcFunnel,
    /// `taubar_u >= 0`, the known bound of the input delay (s) (the integral's window).
    pub input_delay_bound: f64,
    /// The reference trajectory `x_d(t)`.
    pub reference: PpcSinusoids,
    /// The largest state delay `tau_s = t - stamp` that will be met (s) (finite >= 0): an
    /// older stamp is `STAMP_TOO_OLD`; it sizes the history of the controller's own outputs.
    pub max_state_delay: f64,
    /// The smallest spacing of two updates (s) (finite > 0; sizes the history).
    pub min_period: f64,
    /// How far a stamp may lie after `t` (s) (finite >= 0): 0 when the robot and the
    /// controller read one clock.
    pub stamp_tolerance: f64,
    /// A `PpcOnViolation` value.
    pub on_violation: u32,
}

/// The component configuration of `params` (argument 1 of `ppc_controller_new`).
///
/// # Safety
///
/// Every array of `params` must hold `params.dof` values.
unsafe fn params_config(p: &PpcControllerParams) -> Result<ControllerComponentConfig, Failure> {
    let n = p.dof;
    if n == 0 || n > PPC_MAX_DOF {
        return Err(Failure::new(
            PpcStatus::InvalidConfig,
            format!(
                "invalid controller parameters: dof = {n}: needs between 1 and {PPC_MAX_DOF} joints (the length of every array of PpcControllerParams)"
            ),
        ));
    }
    let null = |field: &str| {
        Failure::null(
            1,
            format!("argument 1 (params): params.{field} is NULL (or misaligned) with dof = {n}"),
        )
    };
    // SAFETY: each array holds `n` values (the caller's contract).
    let values = |p: *const f64, field: &str| match unsafe { slice(p, n, 1) } {
        Ok(s) => Ok(s.to_vec()),
        Err(_) => Err(null(field)),
    };
    // SAFETY: as above.
    let funnels = |p: *const PpcFunnel, field: &str| match unsafe { slice(p, n, 1) } {
        Ok(s) => Ok(s
            .iter()
            .map(|f| Funnel {
                start: f.start,
                end: f.end,
                rate: f.rate,
            })
            .collect::<Vec<_>>()),
        Err(_) => Err(null(field)),
    };
    let velocity_law = match p.law {
        x if x == PpcLaw::Proposed as u32 => None,
        x if x == PpcLaw::BechlioulisScaled as u32 => Some(VelocityLaw::Scaled),
        x if x == PpcLaw::BechlioulisPlain as u32 => Some(VelocityLaw::Plain),
        other => {
            return Err(Failure::new(
                PpcStatus::InvalidArgument,
                format!(
                    "argument 1 (params): params.law = {other} is not a PpcLaw: use PPC_LAW_PROPOSED (0), PPC_LAW_BECHLIOULIS_SCALED (1) or PPC_LAW_BECHLIOULIS_PLAIN (2)"
                ),
            ));
        }
    };
    let on_violation = match p.on_violation {
        x if x == PpcOnViolation::Stop as u32 => OnViolation::Stop,
        x if x == PpcOnViolation::Clamp as u32 => OnViolation::Clamp,
        other => {
            return Err(Failure::new(
                PpcStatus::InvalidArgument,
                format!(
                    "argument 1 (params): params.on_violation = {other} is not a PpcOnViolation: use PPC_ON_VIOLATION_STOP (0) or PPC_ON_VIOLATION_CLAMP (1)"
                ),
            ));
        }
    };
    let mut law = PpcConfig::proposed(
        values(p.k_position, "k_position")?,
        values(p.k_velocity, "k_velocity")?,
        funnels(p.position_funnel, "position_funnel")?,
        funnels(p.velocity_funnel, "velocity_funnel")?,
        p.input_delay_bound,
    );
    if let Some(v) = velocity_law {
        law = law.bechlioulis(v);
    }
    law.on_violation = on_violation;
    let r = &p.reference;
    let reference = Sinusoids::new(
        values(r.amplitude, "reference.amplitude")?,
        values(r.frequency_hz, "reference.frequency_hz")?,
        values(r.phase, "reference.phase")?,
        values(r.offset, "reference.offset")?,
    );
    Ok(ControllerComponentConfig {
        law: LawConfig::Ppc(law),
        reference,
        max_state_delay: p.max_state_delay,
        min_period: p.min_period,
        stamp_tolerance: p.stamp_tolerance,
    })
}

/// Configures the component (every parameter checked once, by the component).
fn configure(config: ControllerComponentConfig, what: &str) -> Result<PpcController, Failure> {
    ControllerComponent::configure(config)
        .map(|component| PpcController {
            component,
            poisoned: Cell::new(false),
        })
        .map_err(|e| {
            let lines: Vec<String> = e.errors().iter().map(|p| format!("  - {p}")).collect();
            Failure::new(
                PpcStatus::InvalidConfig,
                format!("invalid {what}:\n{}", lines.join("\n")),
            )
        })
}

/// Creates a controller from plain parameters. On success `*out` is the new handle (inactive,
/// zero command) and the record is `OK`; on failure `*out` is NULL, the record's code says
/// why (`NULL_POINTER`, `INVALID_ARGUMENT`, `INVALID_CONFIG`: every parameter problem, with
/// its field and a fix) and `error` holds the message.
///
/// # Safety
///
/// `params` is NULL or points to a `PpcControllerParams` whose arrays hold `dof` values each;
/// `out` is NULL or writable; `error` is NULL or points to `error_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_new(
    params: *const PpcControllerParams,
    out: *mut *mut PpcController,
    error: *mut c_char,
    error_len: usize,
) -> PpcStatusRecord {
    let result = guard(|| {
        if !usable(out.cast_const()) {
            return Err(Failure::null(2, "argument 2 (out) is NULL".into()));
        }
        if !usable(params) {
            return Err(Failure::null(1, "argument 1 (params) is NULL".into()));
        }
        // SAFETY: non-NULL and aligned (checked); a valid struct by the caller's contract.
        let p = unsafe { &*params };
        // SAFETY: the arrays hold `dof` values (the caller's contract).
        let config = unsafe { params_config(p) }?;
        configure(
            config,
            "controller parameters (fields of PpcControllerParams)",
        )
    });
    // SAFETY: the caller's contract on `out` and `error`.
    unsafe { finish_new(result, out, error, error_len) }
}

/// Creates a controller from a scenario file (TOML, as `ppc run` reads it) with `n_overrides`
/// overrides `KEY=VALUE` (as `ppc run --set`; `overrides` may be NULL when `n_overrides` is
/// 0). The component is configured from the validated scenario exactly as the simulator
/// configures its own: the law, the reference, `max_state_delay` = the largest state delay
/// over `[0, t_end]`, `min_period` = the control period, stamp tolerance 0. Results and errors
/// as `ppc_controller_new` (`INVALID_CONFIG`: the scenario's problems, each with its key,
/// value and a fix).
///
/// # Safety
///
/// `path` is NULL or NUL-terminated; `overrides` points to `n_overrides` NUL-terminated
/// strings (unless `n_overrides` is 0); `out` and `error` as `ppc_controller_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_from_scenario(
    path: *const c_char,
    overrides: *const *const c_char,
    n_overrides: usize,
    out: *mut *mut PpcController,
    error: *mut c_char,
    error_len: usize,
) -> PpcStatusRecord {
    let result = guard(|| {
        // SAFETY: the caller's contract on the arguments.
        let cfg = unsafe { crate::scenario_for(path, overrides, n_overrides, out) }?;
        configure(cfg.controller().clone(), "controller of the scenario")
    });
    // SAFETY: the caller's contract on `out` and `error`.
    unsafe { finish_new(result, out, error, error_len) }
}

/// Frees a controller (NULL is allowed and ignored).
///
/// # Safety
///
/// `controller` is NULL or a live handle from this library, not used after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_destroy(controller: *mut PpcController) {
    // SAFETY: the caller's contract.
    unsafe { destroy(controller) }
}

/// Starts (or restarts) control: zero command, no past output (the integral's pre-history
/// `u = 0`), no previous update. Allocation-free.
///
/// # Safety
///
/// `controller` is NULL or a live handle used by this thread only.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_activate(
    controller: *mut PpcController,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe { lifecycle(controller, |h| h.component.activate()) }
}

/// Stops control: the command is held; updates return `NOT_ACTIVE`.
///
/// # Safety
///
/// As `ppc_controller_activate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_deactivate(
    controller: *mut PpcController,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe { lifecycle(controller, |h| h.component.deactivate()) }
}

/// Back to the just-configured state: inactive, zero command, no past output.
///
/// # Safety
///
/// As `ppc_controller_activate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_reset(controller: *mut PpcController) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe { lifecycle(controller, |h| h.component.reset()) }
}

/// One update at the controller's time `t` (s) with the measurement `q`, `qd` (`n_q`, `n_qd`
/// values: the joint count) taken at the robot at time `stamp` on the same clock
/// (`tau_s = t - stamp`). Returns the component's status (`OK`, `CLAMPED`, `FUNNEL_LEFT`,
/// `STAMP_TOO_OLD`, ...: see `PpcStatus`); only `OK` and `CLAMPED` wrote a new command.
/// Allocates nothing, takes no lock, does no I/O.
///
/// # Safety
///
/// `controller` as `ppc_controller_activate`; `q` and `qd` are NULL or hold `n_q`, `n_qd`
/// values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_update(
    controller: *mut PpcController,
    t: f64,
    stamp: f64,
    q: *const f64,
    n_q: usize,
    qd: *const f64,
    n_qd: usize,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_mut(controller, |h| {
            let n = h.component.dof();
            for len in [n_q, n_qd] {
                if len != n {
                    return wrong_length(len);
                }
            }
            // SAFETY: `q` holds `n_q = n` values (the caller's contract).
            let q = match slice(q, n, 4) {
                Ok(s) => s,
                Err(r) => return r,
            };
            // SAFETY: `qd` holds `n_qd = n` values (the caller's contract).
            let qd = match slice(qd, n, 6) {
                Ok(s) => s,
                Err(r) => return r,
            };
            h.component
                .update(t, &Measurement { stamp, q, qd })
                .record()
                .into()
        })
    }
}

/// Copies the command `u` (N m) (`n_out` values: the joint count) into `out`: the last one
/// written, held between updates and on a failed update, zero after activation.
///
/// # Safety
///
/// `controller` is NULL or a live handle; `out` is NULL or holds `n_out` writable values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_command(
    controller: *const PpcController,
    out: *mut f64,
    n_out: usize,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_ref(controller, |h| {
            let u = h.component.command();
            if n_out != u.len() {
                return wrong_length(n_out);
            }
            // SAFETY: `out` holds `n_out` writable values (the caller's contract).
            match slice_mut(out, n_out, 2) {
                Ok(o) => {
                    ppc_control::copy_slice(o, u);
                    PpcStatusRecord::OK
                }
                Err(r) => r,
            }
        })
    }
}

/// Copies the reference `x_d` (rad) that the last update used (evaluated at the law's
/// reference time: the stamp for the proposed law, `t` for Bechlioulis's) into `out`
/// (`n_out` values: the joint count); `*t_ref` (if not NULL) gets that time (s). Before the
/// first update that reached the law (since activation or reset) there is none: the status
/// is `NO_REFERENCE` and nothing is written.
///
/// # Safety
///
/// As `ppc_controller_command`; `t_ref` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_reference(
    controller: *const PpcController,
    out: *mut f64,
    n_out: usize,
    t_ref: *mut f64,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_ref(controller, |h| {
            let r = h.component.reference_sample();
            if n_out != r.q.len() {
                return wrong_length(n_out);
            }
            if h.component.last_update().is_none() {
                return PpcStatusRecord::api(PpcStatus::NoReference, 0.0);
            }
            // SAFETY: `out` holds `n_out` writable values (the caller's contract).
            match slice_mut(out, n_out, 2) {
                Ok(o) => ppc_control::copy_slice(o, r.q),
                Err(e) => return e,
            }
            if usable(t_ref.cast_const()) {
                // SAFETY: non-NULL, aligned and writable (the caller's contract).
                t_ref.write(r.t);
            }
            PpcStatusRecord::OK
        })
    }
}

/// The controller's joint count (0 for NULL).
///
/// # Safety
///
/// `controller` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_controller_dof(controller: *const PpcController) -> usize {
    if !usable(controller) {
        return 0;
    }
    // SAFETY: a live handle (the caller's contract).
    let h = unsafe { &*controller };
    guard(|| h.component.dof()).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A panic inside a call (a bug: no public function can panic on any input) is `PANIC`,
    /// and poisons the handle for every later call.
    #[test]
    fn a_panic_poisons_the_handle() {
        let cfg = crate::load_config(
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../scenarios/paper/delay1.toml"
            ),
            &[],
        )
        .unwrap();
        let h = Box::into_raw(Box::new(
            configure(cfg.controller().clone(), "test").unwrap(),
        ));
        // SAFETY: `h` is a live handle used by this thread only.
        unsafe {
            let s = with_mut(h, |_| panic!("a bug"));
            assert_eq!(s.code, PpcStatus::Panic as u32);
            assert_eq!(ppc_controller_activate(h).code, PpcStatus::Panic as u32);
            let q = [0.0; 2];
            let s = ppc_controller_update(h, 0.0, 0.0, q.as_ptr(), 2, q.as_ptr(), 2);
            assert_eq!(s.code, PpcStatus::Panic as u32);
            let mut u = [0.0; 2];
            let s = ppc_controller_command(h, u.as_mut_ptr(), 2);
            assert_eq!(s.code, PpcStatus::Panic as u32);
            ppc_controller_destroy(h);
        }
    }

    /// A panic while building a handle is `PANIC` with its message, and no handle.
    #[test]
    fn a_panic_in_a_constructor_is_a_status_with_a_message() {
        let mut out: *mut PpcController = std::ptr::dangling_mut();
        let mut err = [0 as c_char; 128];
        let result: Result<Result<PpcController, Failure>, String> = guard(|| panic!("boom"));
        // SAFETY: writable out and a 128-byte buffer.
        let s = unsafe { finish_new(result, &mut out, err.as_mut_ptr(), err.len()) };
        assert_eq!(s.code, PpcStatus::Panic as u32);
        assert!(out.is_null());
        // SAFETY: NUL-terminated by `finish_new`.
        let m = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) };
        assert!(m.to_str().unwrap().contains("boom"));
        assert_eq!(s.value, m.to_bytes().len() as f64);
    }
}
