//! The C API called from Rust: the same components as the simulator's (bit-identical
//! commands), statuses passed through, NULL pointers, wrong lengths, invalid parameters and
//! scenarios as statuses with messages.

// Calling the C ABI from Rust takes `unsafe` (raw pointers): allowed in this test only.
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char};
use std::ptr::{null, null_mut};

use ppc_capi::*;
use ppc_control::{ControllerComponent, Measurement, ObserverComponent};

const DELAY1: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../scenarios/paper/delay1.toml"
);

fn code(s: PpcStatusRecord) -> PpcStatus {
    let all = [
        PpcStatus::Ok,
        PpcStatus::Clamped,
        PpcStatus::FunnelLeft,
        PpcStatus::NonFiniteMeasurement,
        PpcStatus::NonFiniteTime,
        PpcStatus::StampBackwards,
        PpcStatus::StampInFuture,
        PpcStatus::StampTooOld,
        PpcStatus::TimeNotIncreasing,
        PpcStatus::WrongLength,
        PpcStatus::NotActive,
        PpcStatus::History,
        PpcStatus::NonFiniteResult,
        PpcStatus::NonFiniteTorque,
        PpcStatus::PeriodMismatch,
        PpcStatus::NullPointer,
        PpcStatus::InvalidArgument,
        PpcStatus::InvalidConfig,
        PpcStatus::Panic,
        PpcStatus::NoReference,
    ];
    *all.iter()
        .find(|c| **c as u32 == s.code)
        .unwrap_or_else(|| panic!("unknown code {}", s.code))
}

/// A handle from a scenario file with overrides, or the failure's record and message.
fn from_scenario(
    path: &str,
    set: &[&str],
) -> Result<*mut PpcController, (PpcStatusRecord, String)> {
    let path = CString::new(path).unwrap();
    let set: Vec<CString> = set.iter().map(|s| CString::new(*s).unwrap()).collect();
    let ptrs: Vec<*const c_char> = set.iter().map(|s| s.as_ptr()).collect();
    let mut out = null_mut();
    let mut err = vec![0 as c_char; 4096];
    // SAFETY: NUL-terminated strings, `ptrs.len()` of them, writable out and buffer.
    let s = unsafe {
        ppc_controller_from_scenario(
            path.as_ptr(),
            ptrs.as_ptr(),
            ptrs.len(),
            &mut out,
            err.as_mut_ptr(),
            err.len(),
        )
    };
    // SAFETY: the buffer is NUL-terminated by the call.
    let message = unsafe { CStr::from_ptr(err.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    if s.code == PpcStatus::Ok as u32 {
        assert!(!out.is_null());
        assert_eq!(message, "");
        Ok(out)
    } else {
        assert!(out.is_null(), "no handle on failure");
        Err((s, message))
    }
}

/// The paper's controller as plain parameters, built by `f` (which may alter them).
fn paper_params(
    f: impl FnOnce(&mut PpcControllerParams),
) -> Result<*mut PpcController, (PpcStatusRecord, String)> {
    let kp = [2.0, 0.25];
    let kv = [25.0, 10.0];
    let pf = [PpcFunnel {
        start: 2.0,
        end: 0.05,
        rate: 3.0,
    }; 2];
    let vf = [PpcFunnel {
        start: 4.0,
        end: 2.0,
        rate: 2.0,
    }; 2];
    let a = [0.2617993877991494; 2];
    let fr = [0.1; 2];
    let ph = [0.0, std::f64::consts::FRAC_PI_2];
    let off = [0.0; 2];
    let mut p = PpcControllerParams {
        dof: 2,
        law: PpcLaw::Proposed as u32,
        k_position: kp.as_ptr(),
        k_velocity: kv.as_ptr(),
        position_funnel: pf.as_ptr(),
        velocity_funnel: vf.as_ptr(),
        input_delay_bound: 0.015,
        reference: PpcSinusoids {
            amplitude: a.as_ptr(),
            frequency_hz: fr.as_ptr(),
            phase: ph.as_ptr(),
            offset: off.as_ptr(),
        },
        max_state_delay: 0.008,
        min_period: 1e-4,
        stamp_tolerance: 0.0,
        on_violation: PpcOnViolation::Stop as u32,
    };
    f(&mut p);
    let mut out = null_mut();
    let mut err = vec![0 as c_char; 4096];
    // SAFETY: the arrays above hold 2 values and outlive the call.
    let s = unsafe { ppc_controller_new(&p, &mut out, err.as_mut_ptr(), err.len()) };
    // SAFETY: NUL-terminated by the call.
    let message = unsafe { CStr::from_ptr(err.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    if s.code == PpcStatus::Ok as u32 {
        Ok(out)
    } else {
        assert!(out.is_null());
        Err((s, message))
    }
}

/// A deterministic measurement sequence near the reference (tracking-like, within the funnels).
fn measurement(k: usize) -> ([f64; 2], [f64; 2]) {
    let t = k as f64 * 1e-4;
    (
        [0.01 * (3.0 * t).sin(), 0.2 + 0.01 * (2.0 * t).cos()],
        [0.03 * (3.0 * t).cos(), -0.02 * (2.0 * t).sin()],
    )
}

fn update(c: *mut PpcController, t: f64, stamp: f64, q: &[f64], qd: &[f64]) -> PpcStatusRecord {
    // SAFETY: a live handle; the slices' lengths are passed with them.
    unsafe { ppc_controller_update(c, t, stamp, q.as_ptr(), q.len(), qd.as_ptr(), qd.len()) }
}

fn command(c: *mut PpcController) -> [f64; 2] {
    let mut u = [f64::NAN; 2];
    // SAFETY: a live handle; `u` holds 2 values.
    let s = unsafe { ppc_controller_command(c, u.as_mut_ptr(), 2) };
    assert_eq!(code(s), PpcStatus::Ok);
    u
}

fn destroy(c: *mut PpcController) {
    // SAFETY: a live handle, not used afterwards.
    unsafe { ppc_controller_destroy(c) }
}

#[test]
fn the_scenario_handle_is_the_simulators_component() {
    let set = ["sim.t_end=1"];
    let c = from_scenario(DELAY1, &set).unwrap();
    let source = ppc_sim::Source::from_file(std::path::Path::new(DELAY1))
        .unwrap()
        .with_overrides(&set.map(String::from));
    let cfg = ppc_sim::Config::load(&source).unwrap();
    let mut rust = ControllerComponent::configure(cfg.controller().clone()).unwrap();
    rust.activate();
    // SAFETY: a live handle.
    assert_eq!(code(unsafe { ppc_controller_activate(c) }), PpcStatus::Ok);
    // SAFETY: a live handle.
    assert_eq!(unsafe { ppc_controller_dof(c) }, 2);
    for k in 0..2000 {
        let t = k as f64 * 1e-4;
        let (q, qd) = measurement(k);
        let stamp = t - 0.008;
        let s = update(c, t, stamp, &q, &qd);
        let r = rust
            .update(
                t,
                &Measurement {
                    stamp,
                    q: &q,
                    qd: &qd,
                },
            )
            .record();
        assert_eq!(
            (s.code, s.joint, s.stage),
            (r.code, r.joint, r.stage),
            "k = {k}"
        );
        assert_eq!(s.value.to_bits(), r.value.to_bits());
        let u = command(c);
        assert_eq!(
            u.map(f64::to_bits),
            [rust.command()[0].to_bits(), rust.command()[1].to_bits()],
            "k = {k}"
        );
    }
    // The reference sample of the last update: x_d at the stamp (the proposed law).
    let mut r = [0.0; 2];
    let mut t_ref = 0.0;
    // SAFETY: a live handle; 2 writable values and a writable time.
    let s = unsafe { ppc_controller_reference(c, r.as_mut_ptr(), 2, &mut t_ref) };
    assert_eq!(code(s), PpcStatus::Ok);
    assert_eq!(t_ref, 1999.0 * 1e-4 - 0.008);
    assert_eq!(
        r,
        [rust.reference_sample().q[0], rust.reference_sample().q[1]]
    );
    destroy(c);
}

#[test]
fn plain_parameters_give_the_scenarios_controller() {
    let a = from_scenario(DELAY1, &[]).unwrap();
    let b = paper_params(|_| {}).unwrap();
    // SAFETY: live handles.
    unsafe {
        ppc_controller_activate(a);
        ppc_controller_activate(b);
    }
    for k in 0..1000 {
        let t = k as f64 * 1e-4;
        let (q, qd) = measurement(k);
        let (sa, sb) = (
            update(a, t, t - 0.008, &q, &qd),
            update(b, t, t - 0.008, &q, &qd),
        );
        assert_eq!(sa, sb);
        assert_eq!(command(a).map(f64::to_bits), command(b).map(f64::to_bits));
    }
    // At t = 0 from rest: the SPEC's golden u(0).
    // SAFETY: a live handle.
    unsafe { ppc_controller_activate(b) };
    assert_eq!(
        code(update(b, 0.0, -0.008, &[0.0; 2], &[0.0; 2])),
        PpcStatus::Ok
    );
    let u = command(b);
    assert!(
        (u[0] - (-0.015812660)).abs() < 1e-8 && (u[1] - 0.158209399).abs() < 1e-8,
        "{u:?}"
    );
    destroy(a);
    destroy(b);
}

#[test]
fn the_components_statuses_come_through_with_their_numbers() {
    let c = paper_params(|_| {}).unwrap();
    // Inactive: NOT_ACTIVE, command zero.
    let s = update(c, 0.0, -0.008, &[0.0; 2], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::NotActive);
    assert_eq!(command(c), [0.0; 2]);
    // SAFETY: a live handle.
    unsafe { ppc_controller_activate(c) };
    assert_eq!(
        code(update(c, 0.0, -0.008, &[0.0; 2], &[0.0; 2])),
        PpcStatus::Ok
    );
    let held = command(c);
    // A stamp older than max_state_delay: STAMP_TOO_OLD with tau_s as the value; held.
    let s = update(c, 0.1, 0.05, &[0.0; 2], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::StampTooOld);
    assert_eq!((s.joint, s.value), (-1, 0.1 - 0.05));
    assert_eq!(command(c), held);
    // Time not increasing: the value is t - previous t.
    let s = update(c, 0.0, -0.008, &[0.0; 2], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::TimeNotIncreasing);
    // A NaN measurement: the joint and the value.
    let s = update(c, 1e-4, 1e-4 - 0.008, &[0.0, f64::NAN], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::NonFiniteMeasurement);
    assert_eq!(s.joint, 1);
    assert!(s.value.is_nan());
    // Far outside the position funnel (lambda(0) = 2): FUNNEL_LEFT, joint 0, stage 1.
    let s = update(c, 2e-4, 2e-4 - 0.008, &[3.0, 0.0], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::FunnelLeft);
    assert_eq!((s.joint, s.stage), (0, 1));
    assert!(s.value.abs() >= 1.0);
    assert_eq!(command(c), held, "held on a failed update");
    // SAFETY: the status names are static strings.
    let name = unsafe { CStr::from_ptr(ppc_status_name(s.code)) };
    assert_eq!(name.to_str(), Ok("FUNNEL_LEFT"));
    // Deactivated: refused, held; reset: zero command, inactive.
    // SAFETY: a live handle.
    assert_eq!(code(unsafe { ppc_controller_deactivate(c) }), PpcStatus::Ok);
    assert_eq!(
        code(update(c, 3e-4, 3e-4 - 0.008, &[0.0; 2], &[0.0; 2])),
        PpcStatus::NotActive
    );
    assert_eq!(command(c), held);
    // SAFETY: a live handle.
    assert_eq!(code(unsafe { ppc_controller_reset(c) }), PpcStatus::Ok);
    assert_eq!(command(c), [0.0; 2]);
    assert_eq!(
        code(update(c, 0.0, -0.008, &[0.0; 2], &[0.0; 2])),
        PpcStatus::NotActive
    );
    destroy(c);
}

#[test]
fn clamping_is_a_choice_of_the_parameters() {
    let c = paper_params(|p| p.on_violation = PpcOnViolation::Clamp as u32).unwrap();
    // SAFETY: a live handle.
    unsafe { ppc_controller_activate(c) };
    let s = update(c, 0.0, -0.008, &[3.0, 0.0], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::Clamped);
    assert!(s.is_ok());
    assert_eq!((s.joint, s.stage), (0, 1));
    assert!(
        command(c)[0].is_finite() && command(c)[0] != 0.0,
        "a command was computed"
    );
    destroy(c);
}

#[test]
fn null_pointers_and_wrong_lengths_are_statuses() {
    let c = paper_params(|_| {}).unwrap();
    let q = [0.0; 2];
    // SAFETY: every call below either has a NULL pointer (checked by the API) or valid ones.
    unsafe {
        for s in [
            ppc_controller_activate(null_mut()),
            ppc_controller_deactivate(null_mut()),
            ppc_controller_reset(null_mut()),
            ppc_controller_update(null_mut(), 0.0, 0.0, q.as_ptr(), 2, q.as_ptr(), 2),
            ppc_controller_command(null(), null_mut(), 2),
            ppc_controller_reference(null(), null_mut(), 2, null_mut()),
            ppc_observer_activate(null_mut()),
            ppc_observer_update(null_mut(), 0.0, q.as_ptr(), 2, q.as_ptr(), 2, q.as_ptr(), 2),
            ppc_observer_estimate(null(), null_mut(), 2),
        ] {
            assert_eq!(code(s), PpcStatus::NullPointer);
            assert_eq!(s.value, 1.0, "the handle is argument 1");
        }
        assert_eq!(ppc_controller_dof(null()), 0);
        assert_eq!(ppc_observer_dof(null()), 0);
        ppc_controller_destroy(null_mut()); // allowed
        ppc_observer_destroy(null_mut());
        ppc_controller_activate(c);
        // The arrays: q is argument 4, qd argument 6.
        let s = ppc_controller_update(c, 0.0, -0.008, null(), 2, q.as_ptr(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 4.0));
        let s = ppc_controller_update(c, 0.0, -0.008, q.as_ptr(), 2, null(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 6.0));
        // A misaligned pointer is refused like NULL (never read).
        let bytes = [0u8; 40];
        let odd = bytes.as_ptr().wrapping_add(1).cast::<f64>();
        let s = ppc_controller_update(c, 0.0, -0.008, odd, 2, q.as_ptr(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 4.0));
        // Lengths are checked before the arrays are read: the length given is the value.
        let s = ppc_controller_update(c, 0.0, -0.008, q.as_ptr(), 3, q.as_ptr(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::WrongLength, 3.0));
        let s = ppc_controller_update(c, 0.0, -0.008, null(), 0, q.as_ptr(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::WrongLength, 0.0));
        let mut u = [7.0; 3];
        let s = ppc_controller_command(c, u.as_mut_ptr(), 3);
        assert_eq!((code(s), s.value), (PpcStatus::WrongLength, 3.0));
        assert_eq!(u, [7.0; 3], "nothing written");
        let s = ppc_controller_command(c, null_mut(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 2.0));
        // Nothing of the above reached the component: the first update still works.
        let s = ppc_controller_update(c, 0.0, -0.008, q.as_ptr(), 2, q.as_ptr(), 2);
        assert_eq!(code(s), PpcStatus::Ok);
        ppc_controller_destroy(c);
    }
}

#[test]
fn invalid_parameters_are_every_problem_with_a_fix() {
    let (s, m) = paper_params(|p| {
        p.min_period = 0.0;
    })
    .unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    assert_eq!(s.value, m.len() as f64, "the value is the message's length");
    assert!(m.contains("min_period"), "{m}");
    // Two problems at once, each named with its joint.
    let bad = [-1.0, 0.25];
    let (s, m) = paper_params(|p| {
        p.k_position = bad.as_ptr();
        p.input_delay_bound = f64::NAN;
    })
    .unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    assert!(m.contains("k_position[joint 1] = -1"), "{m}");
    assert!(m.contains("input_delay_bound"), "{m}");
    assert_eq!(
        m.lines().filter(|l| l.starts_with("  - ")).count(),
        2,
        "{m}"
    );
    // An unknown enum value, a dof out of range, a NULL array.
    let (s, m) = paper_params(|p| p.law = 7).unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidArgument);
    assert!(
        m.contains("params.law = 7") && m.contains("PPC_LAW_PROPOSED"),
        "{m}"
    );
    let (s, m) = paper_params(|p| p.on_violation = 2).unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidArgument, "{m}");
    let (s, m) = paper_params(|p| p.dof = 0).unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    assert!(m.contains("dof = 0"), "{m}");
    let (s, m) = paper_params(|p| p.reference.phase = null()).unwrap_err();
    assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 1.0));
    assert!(m.contains("params.reference.phase is NULL"), "{m}");
    // NULL params or out.
    let mut out = null_mut();
    let mut err = [0 as c_char; 64];
    // SAFETY: NULL params is checked; the buffer holds 64 bytes.
    let s = unsafe { ppc_controller_new(null(), &mut out, err.as_mut_ptr(), 64) };
    assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 1.0));
    // SAFETY: NULL out is checked before anything is built.
    let s = unsafe { ppc_controller_new(null(), null_mut(), null_mut(), 0) };
    assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 2.0));
}

#[test]
fn invalid_scenarios_say_which_key_and_how_to_fix_it() {
    let (s, m) = from_scenario(DELAY1, &["controller.k_position=[-2.0, 0.25]"]).unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    assert!(m.contains("controller.k_position"), "{m}");
    assert!(m.contains("fix"), "{m}");
    let (s, m) = from_scenario("/nonexistent/scenario.toml", &[]).unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    assert!(m.contains("/nonexistent/scenario.toml"), "{m}");
    let (s, m) = from_scenario(DELAY1, &["controller.k_positon=[2.0, 0.25]"]).unwrap_err();
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    assert!(m.contains("k_position"), "a suggestion: {m}");
    // A path that is not UTF-8; a NULL path; NULL overrides with a count.
    let mut out = null_mut();
    let mut err = [0 as c_char; 256];
    let latin1 = [0xE9u8, b'.', b't', b'o', b'm', b'l', 0];
    // SAFETY: a NUL-terminated byte string; writable out and buffer.
    let s = unsafe {
        ppc_controller_from_scenario(
            latin1.as_ptr().cast(),
            null(),
            0,
            &mut out,
            err.as_mut_ptr(),
            256,
        )
    };
    assert_eq!(code(s), PpcStatus::InvalidArgument);
    // SAFETY: as above, NULL path.
    let s =
        unsafe { ppc_controller_from_scenario(null(), null(), 0, &mut out, err.as_mut_ptr(), 256) };
    assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 1.0));
    let path = CString::new(DELAY1).unwrap();
    // SAFETY: NULL overrides with a count of 2 is checked.
    let s = unsafe {
        ppc_controller_from_scenario(path.as_ptr(), null(), 2, &mut out, err.as_mut_ptr(), 256)
    };
    assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 2.0));
    assert!(out.is_null());
}

#[test]
fn a_short_error_buffer_gets_a_terminated_prefix_and_the_full_length() {
    let path = CString::new("/nonexistent/scenario.toml").unwrap();
    let mut out = null_mut();
    let mut err = [0x55 as c_char; 17];
    // SAFETY: a NUL-terminated path; 16 writable bytes offered (one spare to check).
    let s = unsafe {
        ppc_controller_from_scenario(path.as_ptr(), null(), 0, &mut out, err.as_mut_ptr(), 16)
    };
    assert_eq!(code(s), PpcStatus::InvalidConfig);
    // SAFETY: NUL-terminated within the 16 bytes.
    let prefix = unsafe { CStr::from_ptr(err.as_ptr()) }
        .to_str()
        .unwrap()
        .to_string();
    assert_eq!(prefix.len(), 15);
    assert!(s.value > 15.0, "the full message is longer: {}", s.value);
    assert_eq!(err[16], 0x55, "nothing past error_len");
    let (_, full) = from_scenario("/nonexistent/scenario.toml", &[]).unwrap_err();
    assert!(full.starts_with(&prefix));
    assert_eq!(full.len() as f64, s.value);
}

/// The observer from the scenario is the simulator's component; from plain parameters it is
/// the same super-twisting observer over the same model.
#[test]
fn the_observer_handles_are_the_simulators_component() {
    let path = CString::new(DELAY1).unwrap();
    let mut a = null_mut();
    let mut err = [0 as c_char; 1024];
    // SAFETY: a NUL-terminated path, writable out and buffer.
    let s = unsafe {
        ppc_observer_from_scenario(path.as_ptr(), null(), 0, &mut a, err.as_mut_ptr(), 1024)
    };
    assert_eq!(code(s), PpcStatus::Ok);
    let robot = CString::new("two_link").unwrap();
    let params = PpcObserverParams {
        kind: PpcObserverKind::SuperTwisting as u32,
        robot: robot.as_ptr(),
        dof: 2,
        gains: PpcStaGains {
            alpha1: 3.0,
            alpha2: 1.0,
            alpha3: 1.0,
            alpha4: 1.0,
            alpha5: 0.15,
            beta: 1.1,
        },
        chen_c: 0.0,
        chen_lower_triangular: 0,
        period: 1e-4,
        period_tolerance: 1e-6,
    };
    let mut b = null_mut();
    // SAFETY: valid params (a NUL-terminated robot name), writable out and buffer.
    let s = unsafe { ppc_observer_new(&params, &mut b, err.as_mut_ptr(), 1024) };
    assert_eq!(code(s), PpcStatus::Ok, "{:?}", unsafe {
        CStr::from_ptr(err.as_ptr())
    });
    let cfg =
        ppc_sim::Config::load(&ppc_sim::Source::from_file(std::path::Path::new(DELAY1)).unwrap())
            .unwrap();
    let mut rust = ObserverComponent::configure(cfg.observer().clone()).unwrap();
    rust.activate();
    // SAFETY: live handles; 2-value arrays.
    unsafe {
        assert_eq!(ppc_observer_dof(a), 2);
        ppc_observer_activate(a);
        ppc_observer_activate(b);
        let mut f = [0.0; 2];
        for k in 0..3000 {
            let t = k as f64 * 1e-4;
            let (q, qd) = measurement(k);
            let sa = ppc_observer_update(a, t, q.as_ptr(), 2, qd.as_ptr(), 2, f.as_ptr(), 2);
            let sb = ppc_observer_update(b, t, q.as_ptr(), 2, qd.as_ptr(), 2, f.as_ptr(), 2);
            let r = rust.update(t, &q, &qd, &f);
            assert!(r.is_ok() && code(sa) == PpcStatus::Ok && code(sb) == PpcStatus::Ok);
            let (mut da, mut db) = ([0.0; 2], [0.0; 2]);
            ppc_observer_estimate(a, da.as_mut_ptr(), 2);
            ppc_observer_estimate(b, db.as_mut_ptr(), 2);
            assert_eq!(da, [rust.estimate()[0], rust.estimate()[1]], "k = {k}");
            assert_eq!(db, da);
            f = [0.3 * (t * 5.0).sin() - da[0], 0.2 - da[1]];
        }
        // A missed sample: PERIOD_MISMATCH with the elapsed time; wrong lengths; NaN torque.
        let (q, qd) = measurement(0);
        let s = ppc_observer_update(a, 0.5, q.as_ptr(), 2, qd.as_ptr(), 2, f.as_ptr(), 2);
        assert_eq!(code(s), PpcStatus::PeriodMismatch);
        assert!((s.value - (0.5 - 2999e-4)).abs() < 1e-12);
        let s = ppc_observer_update(a, 0.3, q.as_ptr(), 2, qd.as_ptr(), 2, f.as_ptr(), 1);
        assert_eq!((code(s), s.value), (PpcStatus::WrongLength, 1.0));
        let s = ppc_observer_update(a, 0.3, q.as_ptr(), 2, qd.as_ptr(), 2, null(), 2);
        assert_eq!((code(s), s.value), (PpcStatus::NullPointer, 7.0));
        let nan = [f64::NAN, 0.0];
        let s = ppc_observer_update(a, 0.3, q.as_ptr(), 2, qd.as_ptr(), 2, nan.as_ptr(), 2);
        assert_eq!((code(s), s.joint), (PpcStatus::NonFiniteTorque, 0));
        ppc_observer_reset(a);
        let mut d = [1.0; 2];
        ppc_observer_estimate(a, d.as_mut_ptr(), 2);
        assert_eq!(d, [0.0; 2]);
        ppc_observer_destroy(a);
        ppc_observer_destroy(b);
    }
}

#[test]
fn invalid_observer_parameters_name_the_field() {
    let mk = |f: &dyn Fn(&mut PpcObserverParams)| {
        let robot = CString::new("two_link").unwrap();
        let mut p = PpcObserverParams {
            kind: PpcObserverKind::SuperTwisting as u32,
            robot: robot.as_ptr(),
            dof: 0,
            gains: PpcStaGains {
                alpha1: 3.0,
                alpha2: 1.0,
                alpha3: 1.0,
                alpha4: 1.0,
                alpha5: 0.15,
                beta: 1.1,
            },
            chen_c: 1.0,
            chen_lower_triangular: 0,
            period: 1e-4,
            period_tolerance: 0.2,
        };
        f(&mut p);
        let mut out = null_mut();
        let mut err = vec![0 as c_char; 2048];
        // SAFETY: valid params or NULL robot (checked); writable out and buffer.
        let s = unsafe { ppc_observer_new(&p, &mut out, err.as_mut_ptr(), err.len()) };
        // SAFETY: NUL-terminated by the call.
        let m = unsafe { CStr::from_ptr(err.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        // SAFETY: NULL or a live handle.
        unsafe { ppc_observer_destroy(out) };
        (code(s), m)
    };
    assert_eq!(mk(&|_| {}).0, PpcStatus::Ok);
    let (c, m) = mk(&|p| p.gains.alpha5 = -1.0);
    assert_eq!(c, PpcStatus::InvalidConfig);
    assert!(m.contains("observer.alpha5"), "{m}");
    let (c, m) = mk(&|p| p.period_tolerance = 1.0);
    assert_eq!(c, PpcStatus::InvalidConfig);
    assert!(m.contains("observer.period_tolerance"), "{m}");
    let (c, m) = mk(&|p| p.dof = 3);
    assert_eq!(c, PpcStatus::InvalidConfig);
    assert!(m.contains("has 2 joints"), "{m}");
    let (c, m) = mk(&|p| p.robot = c"no_such_robot".as_ptr());
    assert_eq!(c, PpcStatus::InvalidConfig);
    assert!(m.contains("no_such_robot") && m.contains("two_link"), "{m}");
    let (c, _) = mk(&|p| p.robot = null());
    assert_eq!(c, PpcStatus::NullPointer);
    let (c, m) = mk(&|p| p.kind = 9);
    assert_eq!(c, PpcStatus::InvalidArgument);
    assert!(m.contains("PPC_OBSERVER_KIND_NONE"), "{m}");
    // No observer: any robot pointer, a dof required.
    let (c, _) = mk(&|p| {
        p.kind = PpcObserverKind::None as u32;
        p.robot = null();
        p.dof = 7;
    });
    assert_eq!(c, PpcStatus::Ok);
    let (c, m) = mk(&|p| {
        p.kind = PpcObserverKind::None as u32;
        p.dof = 0;
    });
    assert_eq!(c, PpcStatus::InvalidConfig, "{m}");
    // Chen over a URDF file of the repository.
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/two_link.urdf\0");
    let (c, m) = mk(&|p| {
        p.kind = PpcObserverKind::Chen as u32;
        p.robot = urdf.as_ptr().cast();
        p.chen_lower_triangular = 1;
    });
    assert_eq!(c, PpcStatus::Ok, "{m}");
}

/// Before the first update that reached the law, `ppc_controller_reference` says there is
/// no reference yet (nothing written), and again after a reset; the status's hint says
/// what to do. `STAMP_TOO_OLD`'s hint names the key to raise.
#[test]
fn the_reference_before_the_first_update_is_no_reference() {
    let c = from_scenario(DELAY1, &[]).unwrap();
    let mut r = [7.0; 2];
    let mut t_ref = 7.0;
    // SAFETY: a live handle; 2 writable values and a writable time.
    let s = unsafe { ppc_controller_reference(c, r.as_mut_ptr(), 2, &mut t_ref) };
    assert_eq!(code(s), PpcStatus::NoReference);
    assert_eq!((r, t_ref), ([7.0; 2], 7.0), "nothing written");
    // SAFETY: the hint is a static NUL-terminated string.
    let hint = unsafe { std::ffi::CStr::from_ptr(ppc_status_hint(s.code)) };
    assert!(
        hint.to_str().unwrap().contains("ppc_controller_update"),
        "{hint:?}"
    );
    // SAFETY: a live handle.
    unsafe { ppc_controller_activate(c) };
    let s = update(c, 0.0, -0.008, &[0.0; 2], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::Ok);
    // SAFETY: as above.
    let s = unsafe { ppc_controller_reference(c, r.as_mut_ptr(), 2, &mut t_ref) };
    assert_eq!(code(s), PpcStatus::Ok);
    assert_eq!(t_ref, -0.008);
    // A measurement older than max_state_delay: STAMP_TOO_OLD, whose hint names the key.
    let s = update(c, 0.1, 0.1 - 0.00801, &[0.0; 2], &[0.0; 2]);
    assert_eq!(code(s), PpcStatus::StampTooOld);
    // SAFETY: a static string.
    let hint = unsafe { std::ffi::CStr::from_ptr(ppc_status_hint(s.code)) };
    assert!(
        hint.to_str().unwrap().contains("delay.state.tolerance"),
        "{hint:?}"
    );
    // SAFETY: a live handle.
    unsafe { ppc_controller_reset(c) };
    // SAFETY: as above.
    let s = unsafe { ppc_controller_reference(c, r.as_mut_ptr(), 2, &mut t_ref) };
    assert_eq!(code(s), PpcStatus::NoReference);
    destroy(c);
}

/// One tick: (t, q, qd, the applied command, the applied torque).
type Tick = (f64, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// Keeps every tick's time, true state, applied command and applied torque.
#[derive(Default)]
struct Ticks(Vec<Tick>);

impl ppc_sim::Probe for Ticks {
    fn observe(&mut self, v: &ppc_sim::TickView<'_>) {
        self.0.push((
            v.t,
            v.q.to_vec(),
            v.qd.to_vec(),
            v.u_applied.to_vec(),
            v.f.to_vec(),
        ));
    }
}

/// The robot side in one call: `ppc_observer_actuate`, given at each tick the simulator's
/// state and the command in force at the drives, returns the torque the simulator applied,
/// bit for bit (the observer's update with the previous torque, then `u - d_hat`, then the
/// drives' saturation, here active on joint 2).
#[test]
fn actuate_gives_the_simulators_applied_torque_bit_for_bit() {
    let set = ["sim.t_end=1", "robot.torque_limit=[40.0, 1.0]"];
    let src = ppc_sim::Source::from_file(std::path::Path::new(DELAY1))
        .unwrap()
        .with_overrides(&set.map(String::from));
    let cfg = ppc_sim::Config::load(&src).unwrap();
    let mut sim = ppc_sim::Simulator::new(&cfg).unwrap();
    let mut ticks = Ticks::default();
    sim.run(&mut [&mut ticks], None).unwrap();
    let saturated = ticks.0.iter().any(|(.., f)| f[1].abs() == 1.0);
    assert!(
        saturated,
        "the limit never acted: the test would not see the saturation"
    );

    let path = CString::new(DELAY1).unwrap();
    let set: Vec<CString> = set.iter().map(|s| CString::new(*s).unwrap()).collect();
    let ptrs: Vec<*const c_char> = set.iter().map(|s| s.as_ptr()).collect();
    let mut h = null_mut();
    let mut err = [0 as c_char; 1024];
    // SAFETY: NUL-terminated strings, writable out and buffer; then a live handle and arrays
    // of two values.
    unsafe {
        let s = ppc_observer_from_scenario(
            path.as_ptr(),
            ptrs.as_ptr(),
            ptrs.len(),
            &mut h,
            err.as_mut_ptr(),
            1024,
        );
        assert_eq!(code(s), PpcStatus::Ok);
        ppc_observer_activate(h);
        let mut f = [0.0; 2];
        for (k, (t, q, qd, u, want)) in ticks.0.iter().enumerate() {
            let s = ppc_observer_actuate(
                h,
                *t,
                q.as_ptr(),
                2,
                qd.as_ptr(),
                2,
                u.as_ptr(),
                2,
                f.as_mut_ptr(),
                2,
            );
            assert_eq!(code(s), PpcStatus::Ok, "tick {k}");
            assert!(
                f.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits()),
                "tick {k}: {f:?} vs {want:?}"
            );
        }
        // The safe state: F = -damping qd; a bad damping and wrong lengths are statuses.
        let (t, q, qd, ..) = ticks.0.last().unwrap();
        let t = t + cfg.dt();
        let s =
            ppc_observer_actuate_safe(h, t, q.as_ptr(), 2, qd.as_ptr(), 2, 3.0, f.as_mut_ptr(), 2);
        assert_eq!(code(s), PpcStatus::Ok);
        assert_eq!(
            f,
            [
                (-3.0 * qd[0]).clamp(-40.0, 40.0),
                (-3.0 * qd[1]).clamp(-1.0, 1.0)
            ]
        );
        let s = ppc_observer_actuate_safe(
            h,
            t,
            q.as_ptr(),
            2,
            qd.as_ptr(),
            2,
            f64::NAN,
            f.as_mut_ptr(),
            2,
        );
        assert_eq!(code(s), PpcStatus::InvalidArgument);
        let s = ppc_observer_actuate(
            h,
            t,
            q.as_ptr(),
            2,
            qd.as_ptr(),
            2,
            q.as_ptr(),
            1,
            f.as_mut_ptr(),
            2,
        );
        assert_eq!(code(s), PpcStatus::WrongLength);
        let s = ppc_observer_actuate(
            h,
            t,
            q.as_ptr(),
            2,
            qd.as_ptr(),
            2,
            null(),
            2,
            f.as_mut_ptr(),
            2,
        );
        assert_eq!(code(s), PpcStatus::NullPointer);
        ppc_observer_destroy(h);
    }
}
