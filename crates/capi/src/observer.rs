//! The observer handle: THE `ppc_control::ObserverComponent`, configured from a scenario file
//! (`Config::observer()`, as `ppc run`) or from plain parameters, inside the robot side's
//! `ppc_control::Actuation` (the observer's update with the torque applied since the previous
//! one, then `F = u_applied - d_hat`, then the drives' saturation: `ppc_observer_actuate`).

use std::cell::Cell;
use std::ffi::c_char;

use ppc_control::{
    Actuation, ChenGain, Drive, ObserverComponent, ObserverComponentConfig, ObserverLaw, StaGains,
};
use ppc_dynamics::Model;

use crate::controller::{Handle, PPC_MAX_DOF, destroy, lifecycle, with_mut, with_ref};
use crate::{
    Failure, PpcStatus, PpcStatusRecord, finish_new, guard, slice, slice_mut, text, usable,
    wrong_length,
};

/// An opaque disturbance observer: `ppc_control::ObserverComponent` (create with
/// `ppc_observer_from_scenario` or `ppc_observer_new`, free with `ppc_observer_destroy`).
#[derive(Debug)]
pub struct PpcObserver {
    actuation: Actuation,
    poisoned: Cell<bool>,
}

impl PpcObserver {
    /// The component inside (for Rust callers and tests).
    pub fn component(&self) -> &ObserverComponent {
        self.actuation.observer()
    }

    /// The robot side's actuation around it (for Rust callers and tests).
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }
}

impl Handle for PpcObserver {
    fn poisoned(&self) -> &Cell<bool> {
        &self.poisoned
    }
}

/// The observer law of `PpcObserverParams::kind`.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PpcObserverKind {
    /// No observer: the estimate is 0 for `dof` joints.
    None = 0,
    /// The paper's super-twisting observer (its section 4) over a nominal model.
    SuperTwisting = 1,
    /// Chen's nonlinear disturbance observer over a nominal model.
    Chen = 2,
}

/// The super-twisting observer's gains (all finite > 0; the paper: 3, 1, 1, 1, 0.15, 1.1).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpcStaGains {
    /// `alpha_1`, the square-root injection gain.
    pub alpha1: f64,
    /// `alpha_2`, the linear injection gain.
    pub alpha2: f64,
    /// `alpha_3`, the discontinuous integral gain.
    pub alpha3: f64,
    /// `alpha_4`, the linear integral gain.
    pub alpha4: f64,
    /// `alpha_5`, the leakage of `phi_hat`.
    pub alpha5: f64,
    /// `beta`, the scaling of `phi_hat`.
    pub beta: f64,
}

/// The plain parameters of an observer.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PpcObserverParams {
    /// A `PpcObserverKind` value.
    pub kind: u32,
    /// The nominal model (not for `PPC_OBSERVER_KIND_NONE`, where it may be NULL): a built-in
    /// robot (`"two_link"`, the paper's arm in closed form; `"two_link_urdf"`, `"planar3"`,
    /// `"ur5"`, `"panda"`) or the path of a URDF file.
    pub robot: *const c_char,
    /// The joint count: required for `PPC_OBSERVER_KIND_NONE` (1 to 4096); otherwise 0 or the
    /// model's joint count (checked).
    pub dof: usize,
    /// The gains of `PPC_OBSERVER_KIND_SUPER_TWISTING`.
    pub gains: PpcStaGains,
    /// Chen's gain `c > 0` (`PPC_OBSERVER_KIND_CHEN`): `Y = c I`, or `c [[1, 0], [1, 1]]` with
    /// `chen_lower_triangular` (two joints only).
    pub chen_c: f64,
    /// Nonzero: Chen's lower-triangular `Y`.
    pub chen_lower_triangular: u32,
    /// The sample period `T` (s) (finite > 0): every update advances the observer by `T`.
    pub period: f64,
    /// The accepted relative deviation of `t - t_last` from `T`, in `[0, 1)`: e.g. 1e-6 for a
    /// simulated clock, about 0.2 for a jittery real-time loop.
    pub period_tolerance: f64,
}

/// The nominal model named by `robot`: a built-in name, else a URDF file.
fn model(robot: &str) -> Result<Model, Failure> {
    let builtin = ppc_dynamics::builtin_names().contains(&robot);
    let loaded = if builtin {
        Model::builtin(robot)
    } else {
        Model::from_urdf_file(robot)
    };
    loaded.map_err(|e| {
        Failure::new(
            PpcStatus::InvalidConfig,
            format!(
                "invalid observer parameters: params.robot = \"{robot}\": {e}\n    fix: give a built-in robot ({}) or the path of a URDF file",
                ppc_dynamics::builtin_names().join(", ")
            ),
        )
    })
}

/// The component configuration of `params`.
///
/// # Safety
///
/// `p.robot` is NULL or NUL-terminated.
unsafe fn params_config(p: &PpcObserverParams) -> Result<ObserverComponentConfig, Failure> {
    let invalid = |m: String| Failure::new(PpcStatus::InvalidConfig, m);
    let robot = || -> Result<Model, Failure> {
        // SAFETY: NULL or NUL-terminated (the caller's contract).
        let name = unsafe { text(p.robot, 1) }.map_err(|f| Failure {
            message: format!("argument 1 (params): params.robot: {}", f.message),
            ..f
        })?;
        let m = model(name)?;
        if p.dof != 0 && p.dof != m.dof() {
            return Err(invalid(format!(
                "invalid observer parameters: params.dof = {} but the robot \"{name}\" has {} joints\n    fix: give 0 (the model's joints) or {}",
                p.dof,
                m.dof(),
                m.dof()
            )));
        }
        Ok(m)
    };
    let law = match p.kind {
        x if x == PpcObserverKind::None as u32 => {
            if p.dof == 0 || p.dof > PPC_MAX_DOF {
                return Err(invalid(format!(
                    "invalid observer parameters: params.dof = {}: PPC_OBSERVER_KIND_NONE needs between 1 and {PPC_MAX_DOF} joints",
                    p.dof
                )));
            }
            ObserverLaw::None { dof: p.dof }
        }
        x if x == PpcObserverKind::SuperTwisting as u32 => {
            let g = p.gains;
            ObserverLaw::SuperTwisting {
                model: robot()?,
                gains: StaGains {
                    alpha1: g.alpha1,
                    alpha2: g.alpha2,
                    alpha3: g.alpha3,
                    alpha4: g.alpha4,
                    alpha5: g.alpha5,
                    beta: g.beta,
                },
            }
        }
        x if x == PpcObserverKind::Chen as u32 => ObserverLaw::Chen {
            model: robot()?,
            gain: if p.chen_lower_triangular != 0 {
                ChenGain::LowerTriangular(p.chen_c)
            } else {
                ChenGain::Identity(p.chen_c)
            },
        },
        other => {
            return Err(Failure::new(
                PpcStatus::InvalidArgument,
                format!(
                    "argument 1 (params): params.kind = {other} is not a PpcObserverKind: use PPC_OBSERVER_KIND_NONE (0), PPC_OBSERVER_KIND_SUPER_TWISTING (1) or PPC_OBSERVER_KIND_CHEN (2)"
                ),
            ));
        }
    };
    Ok(ObserverComponentConfig {
        law,
        period: p.period,
        period_tolerance: p.period_tolerance,
    })
}

/// Configures the component (every parameter checked once, by the component), inside an
/// actuation with the drives' `torque_limit` if any.
fn configure(
    config: ObserverComponentConfig,
    torque_limit: Option<Vec<f64>>,
    what: &str,
) -> Result<PpcObserver, Failure> {
    let component = ObserverComponent::configure(config).map_err(|e| {
        let lines: Vec<String> = e.errors().iter().map(|p| format!("  - {p}")).collect();
        Failure::new(
            PpcStatus::InvalidConfig,
            format!("invalid {what}:\n{}", lines.join("\n")),
        )
    })?;
    let actuation = Actuation::new(component, torque_limit).map_err(|e| {
        Failure::new(
            PpcStatus::InvalidConfig,
            format!("invalid {what}: the drives: {e}"),
        )
    })?;
    Ok(PpcObserver {
        actuation,
        poisoned: Cell::new(false),
    })
}

/// Creates an observer from plain parameters; results and errors as `ppc_controller_new`.
/// The handle starts inactive with a zero estimate.
///
/// # Safety
///
/// `params` is NULL or points to a `PpcObserverParams` whose `robot` is NULL or
/// NUL-terminated; `out` is NULL or writable; `error` is NULL or holds `error_len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_new(
    params: *const PpcObserverParams,
    out: *mut *mut PpcObserver,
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
        // SAFETY: `robot` NULL or NUL-terminated (the caller's contract).
        let config = unsafe { params_config(p) }?;
        configure(
            config,
            None,
            "observer parameters (fields of PpcObserverParams)",
        )
    });
    // SAFETY: the caller's contract on `out` and `error`.
    unsafe { finish_new(result, out, error, error_len) }
}

/// Creates the observer of a scenario file with overrides, configured from the validated
/// scenario exactly as the simulator configures its own: the law over the nominal model, the
/// period `sim.dt` (or the control period with `sim.sampled_observer`) and the simulator's
/// period tolerance 1e-6 (for a jittery loop, build it with `ppc_observer_new`), and the
/// scenario's `robot.torque_limit` for `ppc_observer_actuate`. Results and errors as
/// `ppc_controller_from_scenario`.
///
/// # Safety
///
/// As `ppc_controller_from_scenario`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_from_scenario(
    path: *const c_char,
    overrides: *const *const c_char,
    n_overrides: usize,
    out: *mut *mut PpcObserver,
    error: *mut c_char,
    error_len: usize,
) -> PpcStatusRecord {
    let result = guard(|| {
        // SAFETY: the caller's contract on the arguments.
        let cfg = unsafe { crate::scenario_for(path, overrides, n_overrides, out) }?;
        configure(
            cfg.observer().clone(),
            cfg.torque_limit().map(<[f64]>::to_vec),
            "observer of the scenario",
        )
    });
    // SAFETY: the caller's contract on `out` and `error`.
    unsafe { finish_new(result, out, error, error_len) }
}

/// Frees an observer (NULL is allowed and ignored).
///
/// # Safety
///
/// `observer` is NULL or a live handle from this library, not used after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_destroy(observer: *mut PpcObserver) {
    // SAFETY: the caller's contract.
    unsafe { destroy(observer) }
}

/// Starts (or restarts) observing: the next update initialises the state from its
/// measurement; the estimate is 0 until then. Allocation-free.
///
/// # Safety
///
/// `observer` is NULL or a live handle used by this thread only.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_activate(observer: *mut PpcObserver) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe { lifecycle(observer, |h| h.actuation.observer_mut().activate()) }
}

/// Stops observing; the estimate stays readable, updates return `NOT_ACTIVE`.
///
/// # Safety
///
/// As `ppc_observer_activate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_deactivate(observer: *mut PpcObserver) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe { lifecycle(observer, |h| h.actuation.observer_mut().deactivate()) }
}

/// Back to the just-configured state (inactive, zero estimate, zero applied torque).
///
/// # Safety
///
/// As `ppc_observer_activate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_reset(observer: *mut PpcObserver) -> PpcStatusRecord {
    // SAFETY: the caller's contract.
    unsafe {
        lifecycle(observer, |h| {
            h.actuation.observer_mut().reset();
            h.actuation.clear_torque();
        })
    }
}

/// One update at the robot's time `t` (s) with the local state `q`, `qd` and the torque
/// `applied` that was applied since the previous update (`F = u_applied - d_hat`, paper
/// eq. 19); every array has the joint count of values. Updates must come every period
/// (`PERIOD_MISMATCH` otherwise); on any status but `OK` the state is unchanged.
/// Allocates nothing. `ppc_observer_actuate` does this update and the torque in the right
/// order; do not mix the two on one handle.
///
/// # Safety
///
/// `observer` as `ppc_observer_activate`; the arrays are NULL or hold their counts.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_update(
    observer: *mut PpcObserver,
    t: f64,
    q: *const f64,
    n_q: usize,
    qd: *const f64,
    n_qd: usize,
    applied: *const f64,
    n_applied: usize,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_mut(observer, |h| {
            let n = h.actuation.dof();
            for len in [n_q, n_qd, n_applied] {
                if len != n {
                    return wrong_length(len);
                }
            }
            // SAFETY: each array holds `n` values (the caller's contract, lengths checked).
            let (q, qd, f) = match (slice(q, n, 3), slice(qd, n, 5), slice(applied, n, 7)) {
                (Ok(q), Ok(qd), Ok(f)) => (q, qd, f),
                (Err(r), _, _) | (_, Err(r), _) | (_, _, Err(r)) => return r,
            };
            h.actuation
                .observer_mut()
                .update(t, q, qd, f)
                .record()
                .into()
        })
    }
}

/// Copies the estimate `d_hat` (N m) of the last successful update (`n_out` values: the
/// joint count) into `out`.
///
/// # Safety
///
/// `observer` is NULL or a live handle; `out` is NULL or holds `n_out` writable values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_estimate(
    observer: *const PpcObserver,
    out: *mut f64,
    n_out: usize,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_ref(observer, |h| {
            let d = h.actuation.estimate();
            if n_out != d.len() {
                return wrong_length(n_out);
            }
            // SAFETY: `out` holds `n_out` writable values (the caller's contract).
            match slice_mut(out, n_out, 2) {
                Ok(o) => {
                    ppc_control::copy_slice(o, d);
                    PpcStatusRecord::OK
                }
                Err(r) => r,
            }
        })
    }
}

/// The observer's joint count (0 for NULL).
///
/// # Safety
///
/// `observer` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_dof(observer: *const PpcObserver) -> usize {
    if !usable(observer) {
        return 0;
    }
    // SAFETY: a live handle (the caller's contract).
    let h = unsafe { &*observer };
    guard(|| h.actuation.dof()).unwrap_or(0)
}

/// The robot side of one tick in the order it must keep (`ppc_control::Actuation`): the
/// observer updates at `t` with the local `q`, `qd` and the torque this call returned last
/// time (the torque applied since the previous update; zero at the first call), then the torque
/// to apply is `F = u_applied - d_hat(t)` (paper eq. 19), saturated at the scenario's
/// `robot.torque_limit` if it has one, written to `applied_out`. Call it every observer
/// period with the command in force at the drives, `u(t - tau_u)`. Returns the observer's
/// status (`F` is written from the previous estimate when it is not `OK`). Allocates nothing.
///
/// # Safety
///
/// `observer` as `ppc_observer_activate`; the arrays are NULL or hold their counts.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_actuate(
    observer: *mut PpcObserver,
    t: f64,
    q: *const f64,
    n_q: usize,
    qd: *const f64,
    n_qd: usize,
    u_applied: *const f64,
    n_u: usize,
    applied_out: *mut f64,
    n_out: usize,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_mut(observer, |h| {
            if n_u != h.actuation.dof() {
                return wrong_length(n_u);
            }
            // SAFETY: `u_applied` holds `n_u` values (the caller's contract).
            let u = match slice(u_applied, n_u, 7) {
                Ok(u) => u,
                Err(r) => return r,
            };
            actuate(
                h,
                t,
                (q, n_q),
                (qd, n_qd),
                Drive::Command(u),
                (applied_out, n_out),
                9,
            )
        })
    }
}

/// The robot's safe state through the same order as `ppc_observer_actuate`: the observer
/// updates with the torque applied since its previous update, then `F = -damping qd`
/// (saturated as there) is written to `applied_out`. Allocates nothing.
///
/// # Safety
///
/// As `ppc_observer_actuate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ppc_observer_actuate_safe(
    observer: *mut PpcObserver,
    t: f64,
    q: *const f64,
    n_q: usize,
    qd: *const f64,
    n_qd: usize,
    damping: f64,
    applied_out: *mut f64,
    n_out: usize,
) -> PpcStatusRecord {
    // SAFETY: the caller's contract on the handle.
    unsafe {
        with_mut(observer, |h| {
            if !(damping.is_finite() && damping >= 0.0) {
                return PpcStatusRecord::api(PpcStatus::InvalidArgument, damping);
            }
            actuate(
                h,
                t,
                (q, n_q),
                (qd, n_qd),
                Drive::Safe { damping },
                (applied_out, n_out),
                8,
            )
        })
    }
}

/// The shared body of the two actuate calls (`out_position`: the output's argument number).
///
/// # Safety
///
/// The arrays hold their counts.
unsafe fn actuate(
    h: &mut PpcObserver,
    t: f64,
    (q, n_q): (*const f64, usize),
    (qd, n_qd): (*const f64, usize),
    drive: Drive<'_>,
    (out, n_out): (*mut f64, usize),
    out_position: u32,
) -> PpcStatusRecord {
    let n = h.actuation.dof();
    for len in [n_q, n_qd, n_out] {
        if len != n {
            return wrong_length(len);
        }
    }
    // SAFETY: each array holds `n` values (the caller's contract, lengths checked).
    let (q, qd, out) = unsafe {
        match (
            slice(q, n, 3),
            slice(qd, n, 5),
            slice_mut(out, n, out_position),
        ) {
            (Ok(q), Ok(qd), Ok(o)) => (q, qd, o),
            (Err(r), _, _) | (_, Err(r), _) | (_, _, Err(r)) => return r,
        }
    };
    let status = h.actuation.actuate(t, q, qd, drive, true);
    ppc_control::copy_slice(out, h.actuation.applied());
    status.record().into()
}
