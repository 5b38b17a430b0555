//! Long calls without the GIL, interruptible by Ctrl-C.
//!
//! The work runs on a scoped thread with a cancel flag (the simulator's and the sweep
//! executor's own, checked every [`ppc_sim::CANCEL_CHECK_TICKS`] ticks); the calling thread
//! waits for it without the GIL, waking every [`POLL`] to run Python's signal handlers
//! (`py.check_signals()`). When a handler raises (Ctrl-C: `KeyboardInterrupt`), the flag is
//! set, the work stops at its next check, and the exception is returned. Python runs signal
//! handlers on its main thread only: called from another thread, the work runs to its end.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::prelude::*;

/// How often the waiting thread runs Python's signal handlers.
pub const POLL: Duration = Duration::from_millis(20);

/// Runs `work(cancel)` without the GIL on a scoped thread, polling Python's signal handlers.
/// Returns its value, or the handler's exception after the work has stopped (the work's
/// value is then dropped; whatever it published stays published).
pub fn interruptible<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(Arc<AtomicBool>) -> T + Send,
{
    interruptible_with(py, Arc::new(AtomicBool::new(false)), work)
}

/// [`interruptible`] with a given cancel flag (cleared first), which a Python controller's
/// `KeyboardInterrupt` also sets ([`crate::law`]): the work then stops as on Ctrl-C, and a
/// `KeyboardInterrupt` is raised once it has (the flag cleared again, so that the work can
/// be resumed).
pub fn interruptible_with<T, F>(py: Python<'_>, cancel: Arc<AtomicBool>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(Arc<AtomicBool>) -> T + Send,
{
    cancel.store(false, Ordering::SeqCst);
    let out = interruptible_inner(py, cancel.clone(), work);
    if cancel.swap(false, Ordering::SeqCst) && out.is_ok() {
        return Err(interrupted_in_controller());
    }
    out
}

/// The `KeyboardInterrupt` raised when a controller's own code was interrupted.
pub fn interrupted_in_controller() -> PyErr {
    pyo3::exceptions::PyKeyboardInterrupt::new_err(
        "interrupted in the controller's code (KeyboardInterrupt): the run was stopped as by Ctrl-C",
    )
}

fn interruptible_inner<T, F>(py: Python<'_>, cancel: Arc<AtomicBool>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(Arc<AtomicBool>) -> T + Send,
{
    let flag = cancel.clone();
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<T>(1);
        // Waited on without the GIL, from closures that must be `Send`.
        let rx = std::sync::Mutex::new(rx);
        let recv_timeout = || match rx.lock() {
            Ok(rx) => rx.recv_timeout(POLL),
            Err(_) => Err(std::sync::mpsc::RecvTimeoutError::Disconnected),
        };
        let handle = scope.spawn(move || {
            let out = work(flag);
            // The receiver lives until the scope ends.
            let _ = tx.send(out);
        });
        loop {
            match py.detach(recv_timeout) {
                Ok(out) => {
                    // Without the GIL: the thread's end may need it (a Python law's thread
                    // state is released then, `crate::law`).
                    let _ = py.detach(|| handle.join());
                    return Ok(out);
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        cancel.store(true, Ordering::SeqCst);
                        // The work stops at its next check (a bounded number of ticks).
                        py.detach(|| {
                            if let Ok(rx) = rx.lock() {
                                let _ = rx.recv();
                            }
                            let _ = handle.join();
                        });
                        return Err(e);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    // The work panicked: join re-raises it (a PanicException in Python).
                    if let Err(panic) = py.detach(|| handle.join()) {
                        std::panic::resume_unwind(panic);
                    }
                    return Err(crate::errors::internal("the work ended without a result"));
                }
            }
        }
    })
}
