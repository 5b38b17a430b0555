//! A Python object as a control law: `controller=obj` of `ppc.run`, `ppc.Simulator`, and a
//! factory of such objects for `ppc.sweep` and `ppc.margin`.
//!
//! [`PyLaw`] is a [`ControlLaw`] holding the object; the component calls it at every control
//! instant that passed its checks, as any law, and the simulator judges it by the same
//! certificate of the true error:
//!
//! ```text
//! PyLaw::update(input, u):
//!     interrupted?                     -> u untouched (held), Ok (the run stops at its next
//!                                         cancel check)
//!     attach the GIL
//!     q_arr[:] = q(stamp);  qd_arr[:] = qd(stamp)    (two numpy arrays, reused every call)
//!     ret = obj.update(t, stamp, q_arr, qd_arr)     [+ q_ref, qd_ref, qdd_ref if asked]
//!     an exception                     -> Failed { code: -1 }, failure() = its traceback
//!     KeyboardInterrupt                -> the interrupt flag set (as Ctrl-C), u held, Ok
//!     ret not n real numbers           -> Failed { code: -2 }, failure() says what it was
//!     u = ret                          -> Ok (a NaN or inf: the component's NonFiniteCommand)
//! ```
//!
//! The object may also have `reset()` (called when the run starts), `name` (a `str`, for
//! messages and the resolved scenario's `controller.law`; default its class name) and
//! `reference` (`"t"`: the reference `x_d, x_d', x_d''` sampled at `t`, or `"stamp"`: at the
//! measurement's stamp, handed to `update` as three more arrays).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyString;

use ppc_control::{CommandHistory, ControlInput, ControlLaw, LawFactory, LawSetup, StepStatus};

use crate::convert::{read_vec, type_name};

/// The code of [`StepStatus::Failed`] when `update` raised an exception.
pub const CODE_EXCEPTION: i32 = -1;
/// The code of [`StepStatus::Failed`] when `update` returned something other than `n` real
/// numbers (a wrong length, a string, `None`, ...).
pub const CODE_BAD_RETURN: i32 = -2;

/// A Python thread state kept for a thread that Python did not create (a sweep's worker, the
/// thread of a run), from its first call of a Python law to its end: without it, every call's
/// `Python::attach` would create the thread state and destroy it again (`PyGILState_Ensure`
/// / `PyGILState_Release` with no state: tens of microseconds per call, measured), with it a
/// call takes and releases the GIL only.
struct KeptThreadState {
    tstate: *mut pyo3::ffi::PyThreadState,
    state: pyo3::ffi::PyGILState_STATE,
}

impl Drop for KeptThreadState {
    #[allow(unsafe_code)]
    fn drop(&mut self) {
        // SAFETY: at the thread's end (its thread-locals' destructors): the GIL taken back
        // with the state saved in `keep_thread_state`, then the `PyGILState_Ensure` of it
        // released, which destroys the state and releases the GIL. Skipped once the
        // interpreter is gone.
        unsafe {
            if pyo3::ffi::Py_IsInitialized() != 0 {
                pyo3::ffi::PyEval_RestoreThread(self.tstate);
                pyo3::ffi::PyGILState_Release(self.state);
            }
        }
    }
}

thread_local! {
    static KEPT: std::cell::RefCell<Option<KeptThreadState>> =
        const { std::cell::RefCell::new(None) };
}

/// Gives this thread a Python thread state that lives until the thread ends, if it has none
/// (see [`KeptThreadState`]). Called without the GIL before a law's calls into Python.
#[allow(unsafe_code)]
fn keep_thread_state() {
    KEPT.with(|k| {
        let Ok(mut k) = k.try_borrow_mut() else {
            return;
        };
        if k.is_some() {
            return;
        }
        // SAFETY: a thread without a Python thread state does not hold the GIL: `Ensure`
        // creates its state and takes the GIL, `SaveThread` releases it, keeping the state
        // (restored by every later `Python::attach` on this thread, and in `Drop`).
        unsafe {
            if pyo3::ffi::Py_IsInitialized() == 0
                || !pyo3::ffi::PyGILState_GetThisThreadState().is_null()
            {
                return;
            }
            let state = pyo3::ffi::PyGILState_Ensure();
            let tstate = pyo3::ffi::PyEval_SaveThread();
            *k = Some(KeptThreadState { tstate, state });
        }
    });
}

/// Where the law samples the reference, if it asks for it (the object's `reference`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reference {
    /// Not handed to `update` (4 arguments).
    None,
    /// `x_d(t)`, `x_d'(t)`, `x_d''(t)`.
    AtTime,
    /// At the measurement's stamp.
    AtStamp,
}

/// A Python object with `update(t, stamp, q, qd) -> n floats` as a [`ControlLaw`] (see the
/// module docs).
pub struct PyLaw {
    name: String,
    n: usize,
    obj: Py<PyAny>,
    /// `obj.update`, looked up once.
    update: Py<PyAny>,
    /// `obj.reset`, if it has one.
    reset: Option<Py<PyAny>>,
    reference: Reference,
    /// The arrays handed to `update`: `q`, `qd`, then `q_ref`, `qd_ref`, `qdd_ref` (reused:
    /// written in place before every call).
    arrays: Vec<Py<PyArray1<f64>>>,
    /// The last failure (an exception's traceback, a bad return value).
    failure: String,
    /// A failure of `reset()`, reported by the next update.
    pending: Option<String>,
    /// Set on a `KeyboardInterrupt` in the object's code: the run's cancel flag.
    interrupt: Arc<AtomicBool>,
}

impl std::fmt::Debug for PyLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PyLaw({})", self.name)
    }
}

/// An exception as Python prints it: its traceback, then `Type: message`.
pub fn describe(py: Python<'_>, e: &PyErr) -> String {
    let formatted = (|| -> PyResult<String> {
        let tb = py.import("traceback")?;
        let lines = tb.call_method1(
            "format_exception",
            (e.get_type(py), e.value(py), e.traceback(py)),
        )?;
        let text: String = PyString::new(py, "")
            .call_method1("join", (lines,))?
            .extract()?;
        Ok(text)
    })();
    match formatted {
        Ok(t) => t.trim_end().to_string(),
        Err(_) => e.to_string(),
    }
}

/// The name of a Python object for messages: its `name` if that is a `str`, else its
/// `__qualname__` (a class or a function), else its type's.
fn object_name(obj: &Bound<'_, PyAny>) -> String {
    if let Ok(n) = obj.getattr("name")
        && let Ok(s) = n.extract::<String>()
    {
        return s;
    }
    if let Ok(n) = obj.getattr("__qualname__")
        && let Ok(s) = n.extract::<String>()
    {
        return s;
    }
    type_name(obj)
}

/// Checks that `obj` can be a controller (a callable `update`): a `TypeError` naming what is
/// missing, before anything runs.
pub fn check_controller(obj: &Bound<'_, PyAny>) -> PyResult<()> {
    match obj.getattr("update") {
        Ok(u) if u.is_callable() => Ok(()),
        _ => Err(PyTypeError::new_err(format!(
            "controller: expected an object with a method update(t, stamp, q, qd) returning one torque per joint, got a {} without one",
            type_name(obj)
        ))),
    }
}

impl PyLaw {
    /// The law of `obj` for `n` joints (errors: the object's `reference` is not `None`,
    /// `"t"` or `"stamp"`, it has no callable `update`).
    pub fn new(
        py: Python<'_>,
        obj: Py<PyAny>,
        n: usize,
        interrupt: Arc<AtomicBool>,
    ) -> Result<PyLaw, String> {
        let b = obj.bind(py);
        let name = object_name(b);
        let update = match b.getattr("update") {
            Ok(u) if u.is_callable() => u.unbind(),
            _ => {
                return Err(format!(
                    "the controller {name} has no method update(t, stamp, q, qd)"
                ));
            }
        };
        let reset = match b.getattr("reset") {
            Ok(r) if r.is_callable() => Some(r.unbind()),
            _ => None,
        };
        let reference = match b.getattr("reference") {
            Err(_) => Reference::None,
            Ok(r) if r.is_none() => Reference::None,
            Ok(r) => match r.extract::<String>().as_deref() {
                Ok("t") => Reference::AtTime,
                Ok("stamp") => Reference::AtStamp,
                _ => {
                    return Err(format!(
                        "the controller {name} has reference = {}: expected None (update(t, stamp, q, qd)), \"t\" or \"stamp\" (update(t, stamp, q, qd, q_ref, qd_ref, qdd_ref) with the reference at that time)",
                        r.repr().map(|s| s.to_string()).unwrap_or_default()
                    ));
                }
            },
        };
        let count = if reference == Reference::None { 2 } else { 5 };
        let arrays = (0..count)
            .map(|_| PyArray1::<f64>::zeros(py, n, false).unbind())
            .collect();
        Ok(PyLaw {
            name,
            n,
            obj,
            update,
            reset,
            reference,
            arrays,
            failure: String::new(),
            pending: None,
            interrupt,
        })
    }

    /// The Python object.
    pub fn object(&self) -> &Py<PyAny> {
        &self.obj
    }

    /// Keeps `e` as the failure; a `KeyboardInterrupt` sets the interrupt flag instead.
    /// Returns the status of the update.
    fn failed(&mut self, py: Python<'_>, e: &PyErr, what: &str) -> StepStatus {
        if e.is_instance_of::<PyKeyboardInterrupt>(py) {
            self.interrupt.store(true, Ordering::SeqCst);
            return held();
        }
        self.failure = format!("{what} raised {}", describe(py, e));
        StepStatus::Failed {
            code: CODE_EXCEPTION,
        }
    }

    fn call(&mut self, py: Python<'_>, x: &ControlInput<'_>, u: &mut [f64]) -> StepStatus {
        let sources: [&[f64]; 5] = [x.q, x.qd, x.q_ref, x.qd_ref, x.qdd_ref];
        for (a, s) in self.arrays.iter().zip(sources) {
            fill(a.bind(py), s);
        }
        let a = &self.arrays;
        let update = self.update.bind(py);
        let ret = if self.reference == Reference::None {
            update.call1((x.t, x.stamp, a[0].bind(py), a[1].bind(py)))
        } else {
            update.call1((
                x.t,
                x.stamp,
                a[0].bind(py),
                a[1].bind(py),
                a[2].bind(py),
                a[3].bind(py),
                a[4].bind(py),
            ))
        };
        let ret = match ret {
            Ok(r) => r,
            Err(e) => return self.failed(py, &e, "update"),
        };
        match read_vec(&ret, "the value update returned", self.n, u) {
            Ok(()) => StepStatus::Ok,
            Err(e) => {
                self.failure = e.value(py).to_string();
                StepStatus::Failed {
                    code: CODE_BAD_RETURN,
                }
            }
        }
    }
}

/// The status of an update after a `KeyboardInterrupt`: its `u` untouched (the component's
/// candidate, which holds its last command: the command is held), until the run stops at its
/// next cancel check.
fn held() -> StepStatus {
    StepStatus::Ok
}

/// Writes `s` into the contiguous float64 array `a` of as many values (made by
/// [`PyLaw::new`]).
#[allow(unsafe_code)]
fn fill(a: &Bound<'_, PyArray1<f64>>, s: &[f64]) {
    // The array is ours: 1-D, contiguous, `n` values; a user who reshaped or resized it in
    // place gets no write rather than one out of bounds.
    if a.len() != s.len() || !a.is_c_contiguous() {
        return;
    }
    let data = a.data();
    // SAFETY: `data` points at `s.len()` contiguous float64 values of a live array (the GIL
    // is held, no Python code runs during the copy); `s` is a Rust slice, not inside it.
    unsafe { std::ptr::copy_nonoverlapping(s.as_ptr(), data, s.len()) };
}

impl ControlLaw for PyLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn dof(&self) -> usize {
        self.n
    }

    fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        if self.reference == Reference::AtStamp {
            stamp
        } else {
            t
        }
    }

    fn uses_reference_derivatives(&self) -> bool {
        self.reference != Reference::None
    }

    fn reset(&mut self) {
        self.failure.clear();
        self.pending = None;
        let Some(reset) = &self.reset else {
            return;
        };
        keep_thread_state();
        let failed = Python::attach(|py| match reset.bind(py).call0() {
            Ok(_) => None,
            Err(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => Some(None),
            Err(e) => Some(Some(format!("reset raised {}", describe(py, &e)))),
        });
        match failed {
            None => {}
            Some(None) => self.interrupt.store(true, Ordering::SeqCst),
            Some(Some(why)) => self.pending = Some(why),
        }
    }

    fn update(
        &mut self,
        input: &ControlInput<'_>,
        _history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        if self.interrupt.load(Ordering::Relaxed) {
            return held();
        }
        if let Some(why) = self.pending.take() {
            self.failure = why;
            return StepStatus::Failed {
                code: CODE_EXCEPTION,
            };
        }
        keep_thread_state();
        Python::attach(|py| self.call(py, input, u))
    }

    fn failure(&self) -> Option<&str> {
        (!self.failure.is_empty()).then_some(self.failure.as_str())
    }
}

/// Where a [`PyLawFactory`]'s laws come from.
enum Origin {
    /// One object, used by every law built (a single run: `ppc.run`, `ppc.Simulator`).
    Object(Py<PyAny>),
    /// A callable returning a fresh object per law (a sweep's, a margin search's runs).
    Factory(Py<PyAny>),
}

/// Builds [`PyLaw`]s: the [`LawFactory`] of `controller=` (see [`object_factory`] and
/// [`callable_factory`]).
struct PyLawFactory {
    origin: Origin,
    name: String,
    interrupt: Arc<AtomicBool>,
}

impl ppc_control::BuildLaw for PyLawFactory {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn build(&self, setup: &LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String> {
        keep_thread_state();
        Python::attach(|py| {
            let obj = match &self.origin {
                Origin::Object(o) => o.clone_ref(py),
                Origin::Factory(f) => match f.bind(py).call0() {
                    Ok(o) => o.unbind(),
                    Err(e) => {
                        if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                            self.interrupt.store(true, Ordering::SeqCst);
                        }
                        return Err(format!(
                            "the controller factory {} raised {}",
                            self.name,
                            describe(py, &e)
                        ));
                    }
                },
            };
            if let Origin::Factory(_) = self.origin {
                check_controller(obj.bind(py)).map_err(|e| {
                    format!(
                        "the controller factory {} returned an object that is not a controller: {}",
                        self.name,
                        e.value(py)
                    )
                })?;
            }
            let law = PyLaw::new(py, obj, setup.dof, self.interrupt.clone())?;
            Ok(Box::new(law) as Box<dyn ControlLaw>)
        })
    }
}

/// The factory of one controller object `obj` (every law built uses it), whose
/// `KeyboardInterrupt` sets `interrupt`. `TypeError` if it has no callable `update`.
pub fn object_factory(obj: &Bound<'_, PyAny>, interrupt: Arc<AtomicBool>) -> PyResult<LawFactory> {
    check_controller(obj)?;
    Ok(LawFactory::new(PyLawFactory {
        name: object_name(obj),
        origin: Origin::Object(obj.clone().unbind()),
        interrupt,
    }))
}

/// The factory of a callable `factory` returning a fresh controller object per law (called
/// once more to check the law when the scenario is validated). `TypeError` if it is not
/// callable.
pub fn callable_factory(
    factory: &Bound<'_, PyAny>,
    interrupt: Arc<AtomicBool>,
) -> PyResult<LawFactory> {
    if !factory.is_callable() {
        return Err(PyTypeError::new_err(format!(
            "controller: expected a factory (a callable returning a fresh controller object per run, e.g. the controller's class), got a {}",
            type_name(factory)
        )));
    }
    Ok(LawFactory::new(PyLawFactory {
        name: object_name(factory),
        origin: Origin::Factory(factory.clone().unbind()),
        interrupt,
    }))
}
