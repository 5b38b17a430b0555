//! Nothing is allocated after the constructors: `update`, `command`, `estimate`, the
//! lifecycle calls, the error statuses (NULL pointers, wrong lengths, refused updates) and
//! the status names, counted by the workspace's counting allocator.

// Calling the C ABI from Rust takes `unsafe` (raw pointers): allowed in this test only.
#![allow(unsafe_code)]

use std::ffi::{CString, c_char};
use std::ptr::{null, null_mut};

use ppc_capi::*;
use ppc_testkit::{CountingAllocator, allocations_during, is_counting};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

const DELAY1: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../scenarios/paper/delay1.toml"
);

#[test]
fn the_real_time_calls_allocate_nothing() {
    assert!(is_counting(), "the counting allocator must be installed");
    let path = CString::new(DELAY1).unwrap();
    let mut c = null_mut();
    let mut o = null_mut();
    let mut err = [0 as c_char; 512];
    // SAFETY: NUL-terminated path, writable outs and buffer.
    unsafe {
        let s =
            ppc_controller_from_scenario(path.as_ptr(), null(), 0, &mut c, err.as_mut_ptr(), 512);
        assert_eq!(s.code, PpcStatus::Ok as u32);
        let s = ppc_observer_from_scenario(path.as_ptr(), null(), 0, &mut o, err.as_mut_ptr(), 512);
        assert_eq!(s.code, PpcStatus::Ok as u32);
    }
    // Construction allocates (and is allowed to): the counter sees it.
    let built = allocations_during(|| {
        let mut c2 = null_mut();
        // SAFETY: as above.
        unsafe {
            ppc_controller_from_scenario(path.as_ptr(), null(), 0, &mut c2, err.as_mut_ptr(), 512);
            ppc_controller_destroy(c2);
        }
    });
    assert!(built > 0);

    let mut ok = 0usize;
    let n = allocations_during(|| {
        // SAFETY: live handles; every array holds 2 values (or is NULL on purpose).
        unsafe {
            ppc_controller_activate(c);
            ppc_observer_activate(o);
            let (mut u, mut d, mut r) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let mut f = [0.0; 2];
            for k in 0..5000 {
                let t = k as f64 * 1e-4;
                let q = [0.01 * (3.0 * t).sin(), 0.2 + 0.01 * (2.0 * t).cos()];
                let qd = [0.03 * (3.0 * t).cos(), -0.02 * (2.0 * t).sin()];
                let s = ppc_controller_update(c, t, t - 0.008, q.as_ptr(), 2, qd.as_ptr(), 2);
                ok += usize::from(s.code == PpcStatus::Ok as u32);
                ppc_controller_command(c, u.as_mut_ptr(), 2);
                ppc_controller_reference(c, r.as_mut_ptr(), 2, null_mut());
                let s = ppc_observer_update(o, t, q.as_ptr(), 2, qd.as_ptr(), 2, f.as_ptr(), 2);
                ok += usize::from(s.code == PpcStatus::Ok as u32);
                ppc_observer_estimate(o, d.as_mut_ptr(), 2);
                f = [u[0] - d[0], u[1] - d[1]];
                // Refusals and misuse: statuses, no allocation either.
                ppc_controller_update(c, t, t - 0.5, q.as_ptr(), 2, qd.as_ptr(), 2);
                ppc_controller_update(c, t, t, q.as_ptr(), 3, qd.as_ptr(), 2);
                ppc_controller_update(c, t, t, null(), 2, qd.as_ptr(), 2);
                ppc_controller_command(null(), u.as_mut_ptr(), 2);
                ppc_status_name(s.code);
            }
            ppc_controller_deactivate(c);
            ppc_controller_reset(c);
            ppc_observer_deactivate(o);
            ppc_observer_reset(o);
        }
    });
    assert_eq!(ok, 10_000, "every update succeeded");
    assert_eq!(n, 0, "allocations in the real-time calls");
    // SAFETY: live handles, not used afterwards.
    unsafe {
        ppc_controller_destroy(c);
        ppc_observer_destroy(o);
    }
}
