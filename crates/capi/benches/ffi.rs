//! The cost of one controller (and observer) update through the C ABI against the Rust
//! component's own `update`: the FFI overhead (the `extern "C"` call through a function
//! pointer the optimiser cannot see through, the handle and NULL checks, the length checks,
//! `catch_unwind`, the status record). Run: `cargo bench -p ppc-capi --bench ffi`.
//!
//! Each iteration is one control cycle of the paper's 2-joint controller (Delay 1) at the next
//! 0.1 ms tick, with a measurement 8 ms old (its four `sin`/`cos` are in every variant). The
//! sample size is fixed (2000 iterations, 300 samples) so that the variants are timed alike.

// Calling the C ABI from Rust takes `unsafe` (raw pointers): allowed in this bench only.
#![allow(unsafe_code)]

use std::hint::black_box;
use std::ptr::{null, null_mut};

use divan::Bencher;
use ppc_capi::*;
use ppc_control::{ControllerComponent, Measurement, ObserverComponent};

fn main() {
    divan::main();
}

const DELAY1: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../scenarios/paper/delay1.toml"
);

fn config() -> ppc_sim::Config {
    let source = ppc_sim::Source::from_file(std::path::Path::new(DELAY1)).unwrap();
    ppc_sim::Config::load(&source).unwrap()
}

/// Ticks of one episode (10 s at 0.1 ms): the components are re-activated (allocation-free)
/// every episode, so that the time stays in the scenario's range however many iterations the
/// bench takes.
const EPISODE: u64 = 100_000;

/// The tick `k` of the episode, whether it starts one, and the measurement of 8 ms before:
/// the paper's reference `x_d = (pi/12) sin(0.2 pi t + phi_i)` at the stamp, plus 1 mrad of
/// ripple (inside the funnels; `qd` the derivative of `q`, so that the observer stays bounded).
#[inline(always)]
fn measurement(k: u64) -> (f64, bool, [f64; 2], [f64; 2]) {
    let k = k % EPISODE;
    let t = k as f64 * 1e-4;
    let stamp = t - 0.008;
    let (a, w) = (std::f64::consts::PI / 12.0, 0.2 * std::f64::consts::PI);
    let phase = [0.0, std::f64::consts::FRAC_PI_2];
    let q = phase.map(|p| a * (w * stamp + p).sin() + 1e-3 * (3.0 * t).sin());
    let qd = phase.map(|p| a * w * (w * stamp + p).cos() + 3e-3 * (3.0 * t).cos());
    (t, k == 0, q, qd)
}

#[divan::bench(sample_count = 300, sample_size = 2000)]
fn controller_rust(b: Bencher) {
    let mut c = ControllerComponent::configure(config().controller().clone()).unwrap();
    let (mut k, mut fails) = (0u64, 0u64);
    b.bench_local(|| {
        let (t, start, q, qd) = measurement(k);
        k += 1;
        if start {
            c.activate();
        }
        let s = c.update(
            t,
            &Measurement {
                stamp: t - 0.008,
                q: &q,
                qd: &qd,
            },
        );
        fails += u64::from(!s.wrote_command());
        black_box(c.command()[0])
    });
    assert_eq!(fails, 0, "every update succeeded");
}

type Update = unsafe extern "C" fn(
    *mut PpcController,
    f64,
    f64,
    *const f64,
    usize,
    *const f64,
    usize,
) -> PpcStatusRecord;
type Command = unsafe extern "C" fn(*const PpcController, *mut f64, usize) -> PpcStatusRecord;

#[divan::bench(sample_count = 300, sample_size = 2000)]
fn controller_c_abi(b: Bencher) {
    let path = std::ffi::CString::new(DELAY1).unwrap();
    let mut c = null_mut();
    // SAFETY: a NUL-terminated path and a writable out; no error buffer.
    let s =
        unsafe { ppc_controller_from_scenario(path.as_ptr(), null(), 0, &mut c, null_mut(), 0) };
    assert_eq!(s.code, PpcStatus::Ok as u32);
    // SAFETY: a live handle.
    unsafe { ppc_controller_activate(c) };
    // Called through opaque function pointers, as from C: no inlining across the boundary.
    let update: Update = black_box(ppc_controller_update);
    let command: Command = black_box(ppc_controller_command);
    let mut u = [0.0; 2];
    let (mut k, mut fails) = (0u64, 0u64);
    b.bench_local(|| {
        let (t, start, q, qd) = measurement(k);
        k += 1;
        if start {
            // SAFETY: a live handle.
            unsafe { ppc_controller_activate(c) };
        }
        // SAFETY: a live handle; 2-value arrays.
        let s = unsafe { update(c, t, t - 0.008, q.as_ptr(), 2, qd.as_ptr(), 2) };
        // SAFETY: as above.
        unsafe { command(c, u.as_mut_ptr(), 2) };
        fails += u64::from(!s.is_ok());
        black_box(u[0])
    });
    assert_eq!(fails, 0, "every update succeeded");
    // SAFETY: a live handle, not used afterwards.
    unsafe { ppc_controller_destroy(c) };
}

#[divan::bench(sample_count = 300, sample_size = 2000)]
fn observer_rust(b: Bencher) {
    let mut o = ObserverComponent::configure(config().observer().clone()).unwrap();
    o.activate();
    let (mut k, mut fails) = (0u64, 0u64);
    let f = [0.1, 0.2];
    b.bench_local(|| {
        let (t, start, q, qd) = measurement(k);
        k += 1;
        if start {
            o.activate();
        }
        let s = o.update(t, &q, &qd, &f);
        fails += u64::from(!s.is_ok());
        black_box(o.estimate()[0])
    });
    assert_eq!(fails, 0, "every update succeeded");
}

type ObsUpdate = unsafe extern "C" fn(
    *mut PpcObserver,
    f64,
    *const f64,
    usize,
    *const f64,
    usize,
    *const f64,
    usize,
) -> PpcStatusRecord;
type Estimate = unsafe extern "C" fn(*const PpcObserver, *mut f64, usize) -> PpcStatusRecord;

#[divan::bench(sample_count = 300, sample_size = 2000)]
fn observer_c_abi(b: Bencher) {
    let path = std::ffi::CString::new(DELAY1).unwrap();
    let mut o = null_mut();
    // SAFETY: a NUL-terminated path and a writable out; no error buffer.
    let s = unsafe { ppc_observer_from_scenario(path.as_ptr(), null(), 0, &mut o, null_mut(), 0) };
    assert_eq!(s.code, PpcStatus::Ok as u32);
    // SAFETY: a live handle.
    unsafe { ppc_observer_activate(o) };
    let update: ObsUpdate = black_box(ppc_observer_update);
    let estimate: Estimate = black_box(ppc_observer_estimate);
    let (f, mut d) = ([0.1, 0.2], [0.0; 2]);
    let (mut k, mut fails) = (0u64, 0u64);
    b.bench_local(|| {
        let (t, start, q, qd) = measurement(k);
        k += 1;
        if start {
            // SAFETY: a live handle.
            unsafe { ppc_observer_activate(o) };
        }
        // SAFETY: a live handle; 2-value arrays.
        let s = unsafe { update(o, t, q.as_ptr(), 2, qd.as_ptr(), 2, f.as_ptr(), 2) };
        // SAFETY: as above.
        unsafe { estimate(o, d.as_mut_ptr(), 2) };
        fails += u64::from(s.code != PpcStatus::Ok as u32);
        black_box(d[0])
    });
    assert_eq!(fails, 0, "every update succeeded");
    // SAFETY: a live handle, not used afterwards.
    unsafe { ppc_observer_destroy(o) };
}
