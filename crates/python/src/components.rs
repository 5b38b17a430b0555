//! `ppc.Controller`, `ppc.Observer` and `ppc.Status`: the real-time components of
//! `ppc-control` ([`ControllerComponent`], [`ObserverComponent`]), configured from a validated
//! scenario (the configuration the simulator uses) or from plain parameters, updated with
//! numpy arrays.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use ppc_control::{
    Actuation, ChenGain, ControllerComponent, ControllerComponentConfig, Drive, Funnel, LawConfig,
    Measurement, ObserverComponent, ObserverComponentConfig, ObserverLaw, PpcConfig, Sinusoids,
    StaGains, StatusRecord, status::code,
};

use crate::convert::{array, read_vec, vec_arg, write_vec};
use crate::errors::config_error;
use crate::model::Model;
use crate::source::load;

/// The outcome of one `update`: the component's status record (`ppc_control::StatusRecord`).
/// `code` is a stable number (`ppc.Code`), `name` its name (`"OK"`, `"FUNNEL_LEFT"`, ...),
/// `joint` the joint concerned (0-based) or `None`, `stage` `"position"`, `"velocity"` or
/// `None`, `value` the status's number (e.g. the normalised error, `tau_s`), `ok` whether the
/// update was done (`OK` or `CLAMPED`).
#[pyclass(module = "ppc._ppc", frozen, eq)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    record: StatusRecord,
}

impl Status {
    fn new(record: StatusRecord) -> Status {
        Status { record }
    }
}

#[pymethods]
impl Status {
    /// The stable status code (`ppc.Code`).
    #[getter]
    fn code(&self) -> u32 {
        self.record.code
    }

    /// The code's name: `"OK"`, `"CLAMPED"`, `"FUNNEL_LEFT"`, ...
    #[getter]
    fn name(&self) -> &'static str {
        self.record.name()
    }

    /// The joint concerned, 0-based, or `None`.
    #[getter]
    fn joint(&self) -> Option<i32> {
        (self.record.joint >= 0).then_some(self.record.joint)
    }

    /// `"position"` or `"velocity"` for a funnel status, else `None`.
    #[getter]
    fn stage(&self) -> Option<&'static str> {
        match self.record.stage {
            1 => Some("position"),
            2 => Some("velocity"),
            _ => None,
        }
    }

    /// The status's number (see `ppc.Code`), 0 if none.
    #[getter]
    fn value(&self) -> f64 {
        self.record.value
    }

    /// Whether the update was done (`OK` or `CLAMPED`).
    #[getter]
    fn ok(&self) -> bool {
        self.record.is_ok()
    }

    /// What a loop does with this status, ppc's one policy (`ppc_control::status::verdict`):
    /// `"applied"`, `"flagged"` (clamped: applied, warn), `"skipped"` (an out-of-order or
    /// early measurement: hold the command, go on), or why the run ends: `"funnel_left"`,
    /// `"link_lost"`, `"diverged"`, `"controller_failed"`, `"caller_error"`.
    #[getter]
    fn verdict(&self) -> &'static str {
        ppc_control::status::verdict(self.record.code).as_str()
    }

    /// Whether the run must end (hold the command, stop the robot).
    #[getter]
    fn ends_run(&self) -> bool {
        ppc_control::status::verdict(self.record.code).ends_run()
    }

    /// The status for a person: the name, the value and what to do about it (e.g. for
    /// `STAMP_TOO_OLD` the key to raise, `delay.state.tolerance`; for `HISTORY` that the
    /// updates came faster than `min_period`), as `ppc_control::StatusRecord::message`.
    #[getter]
    fn message(&self) -> String {
        self.record.message()
    }

    fn __str__(&self) -> String {
        self.record.message()
    }

    fn __repr__(&self) -> String {
        let opt = |s: Option<String>| s.unwrap_or_else(|| "None".into());
        format!(
            "Status(name='{}', code={}, joint={}, stage={}, value={:?})",
            self.name(),
            self.code(),
            opt(self.joint().map(|j| j.to_string())),
            opt(self.stage().map(|s| format!("'{s}'"))),
            self.value()
        )
    }
}

/// The name of a status code (`"UNKNOWN"` for an unknown number).
#[pyfunction]
pub fn code_name(code: u32) -> &'static str {
    code::name(code)
}

/// One `(start, end, rate)` per joint from a 3-tuple (every joint) or a sequence of them.
fn funnels(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<Funnel>> {
    let one = |t: (f64, f64, f64)| Funnel {
        start: t.0,
        end: t.1,
        rate: t.2,
    };
    if let Ok(t) = obj.extract::<(f64, f64, f64)>() {
        return Ok(vec![one(t); n]);
    }
    match obj.extract::<Vec<(f64, f64, f64)>>() {
        Ok(v) if v.len() == n => Ok(v.into_iter().map(one).collect()),
        Ok(v) => Err(PyValueError::new_err(format!(
            "{name}: {} funnels for {n} joints; give one (start, end, rate) per joint or one for all",
            v.len()
        ))),
        Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{name}: expected (start, end, rate) or a list of them, one per joint"
        ))),
    }
}

/// The reference `q_d,i(t) = offset_i + amplitude_i sin(2 pi frequency_hz_i t + phase_i)`
/// from a dict of per-joint sequences; an omitted key takes the scenario file's default
/// (`ppc_sim::scenario::paper_reference`, for two joints; an error naming the key otherwise).
fn sinusoids(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Sinusoids> {
    let d = obj.cast::<PyDict>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "reference: expected a dict {amplitude, frequency_hz, phase, offset} of per-joint values",
        )
    })?;
    for k in d.keys() {
        let k: String = k.extract()?;
        if !["amplitude", "frequency_hz", "phase", "offset"].contains(&k.as_str()) {
            return Err(PyValueError::new_err(format!(
                "reference: unknown key `{k}`; valid: amplitude, frequency_hz, phase, offset"
            )));
        }
    }
    // An omitted key takes the scenario file's default (the paper's two-joint reference).
    let paper = ppc_sim::scenario::paper_reference();
    let get = |key: &str, default: &[f64]| -> PyResult<Vec<f64>> {
        match d.get_item(key)? {
            Some(v) => vec_arg(&v, &format!("reference[{key:?}]"), n),
            None if default.len() == n => Ok(default.to_vec()),
            None => Err(PyValueError::new_err(format!(
                "reference[{key:?}] is not given, and its default {default:?} (a scenario file's) is the paper's value for its two-joint arm; the controller has {n} joints: give one value per joint"
            ))),
        }
    };
    Ok(Sinusoids::new(
        get("amplitude", &paper.amplitude)?,
        get("frequency_hz", &paper.frequency_hz)?,
        get("phase", &paper.phase)?,
        get("offset", &paper.offset)?,
    ))
}

/// The controller component (`ppc_control::ControllerComponent`): a stamped measurement in,
/// the command out. Time is one clock in seconds; `tau_s = t - stamp`. Built from a scenario
/// (`Controller(scenario, set)`: the controller the simulator runs, with its reference) or
/// from plain parameters (`Controller.ppc(...)`).
#[pyclass(module = "ppc._ppc")]
pub struct Controller {
    c: ControllerComponent,
    q: Vec<f64>,
    qd: Vec<f64>,
    r: Vec<f64>,
    ok: Py<Status>,
}

impl Controller {
    fn wrap(py: Python<'_>, c: ControllerComponent, activate: bool) -> PyResult<Controller> {
        let n = c.dof();
        let mut c = c;
        if activate {
            c.activate();
        }
        Ok(Controller {
            c,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            r: vec![0.0; n],
            ok: Py::new(py, Status::new(ppc_control::UpdateStatus::Ok.record()))?,
        })
    }

    fn configure(
        py: Python<'_>,
        config: ControllerComponentConfig,
        activate: bool,
    ) -> PyResult<Controller> {
        let c = ControllerComponent::configure(config).map_err(|e| config_error(py, &e))?;
        Controller::wrap(py, c, activate)
    }
}

#[pymethods]
impl Controller {
    /// `Controller(scenario=None, set=None, *, activate=True)`: the controller of a scenario
    /// (its law, reference, largest state delay and control period), as `ppc run` configures
    /// it; active unless `activate=False`.
    #[new]
    #[pyo3(signature = (scenario=None, set=None, *, activate=true))]
    fn new(
        py: Python<'_>,
        scenario: Option<&Bound<'_, PyAny>>,
        set: Option<&Bound<'_, PyAny>>,
        activate: bool,
    ) -> PyResult<Controller> {
        let cfg = load(py, scenario, set)?;
        Controller::configure(py, cfg.controller().clone(), activate)
    }

    /// The proposed PPC from plain parameters (the paper's switches: reference and funnels at
    /// the stamp, scaled velocity law, the integral, stop at the funnel): gains `k_position`,
    /// `k_velocity` (one per joint), funnels `(start, end, rate)` (one for all joints or one
    /// per joint), `input_delay_bound` (taubar_u [s]), `reference` a dict of per-joint
    /// `amplitude`, `frequency_hz`, `phase`, `offset`, `max_state_delay` (the largest
    /// `t - stamp` [s]), `min_period` (the fastest update spacing [s]), `stamp_tolerance`.
    /// Bad values raise `ppc.ConfigError` listing every problem.
    #[staticmethod]
    #[pyo3(signature = (k_position, k_velocity, position_funnel, velocity_funnel, input_delay_bound, reference, max_state_delay, min_period, *, stamp_tolerance=0.0, activate=true))]
    #[allow(clippy::too_many_arguments)]
    fn ppc(
        py: Python<'_>,
        k_position: &Bound<'_, PyAny>,
        k_velocity: &Bound<'_, PyAny>,
        position_funnel: &Bound<'_, PyAny>,
        velocity_funnel: &Bound<'_, PyAny>,
        input_delay_bound: f64,
        reference: &Bound<'_, PyAny>,
        max_state_delay: f64,
        min_period: f64,
        stamp_tolerance: f64,
        activate: bool,
    ) -> PyResult<Controller> {
        let n = k_position.len().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "k_position: expected one gain per joint (a list or a float64 array), got a {}",
                k_position
                    .get_type()
                    .name()
                    .map(|t| t.to_string())
                    .unwrap_or_else(|_| "value".into())
            ))
        })?;
        let law = PpcConfig::proposed(
            vec_arg(k_position, "k_position", n)?,
            vec_arg(k_velocity, "k_velocity", n)?,
            funnels(position_funnel, "position_funnel", n)?,
            funnels(velocity_funnel, "velocity_funnel", n)?,
            input_delay_bound,
        );
        let config = ControllerComponentConfig {
            law: LawConfig::Ppc(law),
            reference: sinusoids(reference, n)?,
            max_state_delay,
            min_period,
            stamp_tolerance,
        };
        Controller::configure(py, config, activate)
    }

    /// One update at the controller's time `t` [s] with the measurement `q`, `qd` (float64
    /// arrays, one value per joint) taken at the robot at time `stamp` [s] on the same clock.
    /// Returns the `Status`; a failed update (any status but `OK`, `CLAMPED`) holds the
    /// previous command. Wrong dtypes or shapes raise `TypeError` / `ValueError`.
    fn update(
        &mut self,
        py: Python<'_>,
        t: f64,
        stamp: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Py<Status>> {
        let n = self.c.dof();
        read_vec(q, "q", n, &mut self.q)?;
        read_vec(qd, "qd", n, &mut self.qd)?;
        let status = self.c.update(
            t,
            &Measurement {
                stamp,
                q: &self.q,
                qd: &self.qd,
            },
        );
        if status == ppc_control::UpdateStatus::Ok {
            return Ok(self.ok.clone_ref(py));
        }
        Py::new(py, Status::new(status.record()))
    }

    /// The command `u` [N m] (a new array): the last one written, held between updates and
    /// on a failed update; zero after `activate()`.
    #[getter]
    fn command<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.c.command())
    }

    /// Writes the command `u` [N m] into `out` (a writeable float64 numpy array of one value
    /// per joint, e.g. `np.empty(dof)`), in place: the allocation-free way to read it after
    /// each update. A wrong type, dtype, shape or a read-only array raises `TypeError` /
    /// `ValueError`.
    fn command_into(&self, out: &Bound<'_, PyAny>) -> PyResult<()> {
        write_vec(out, "out", self.c.command())
    }

    /// Starts (or restarts) control: zero command, no past output.
    fn activate(&mut self) {
        self.c.activate();
    }

    /// Stops control: the command is held; updates return `NOT_ACTIVE`.
    fn deactivate(&mut self) {
        self.c.deactivate();
    }

    /// Back to the just-configured state (inactive, zero command, no past output).
    fn reset(&mut self) {
        self.c.reset();
    }

    /// Whether the component is active.
    #[getter]
    fn active(&self) -> bool {
        self.c.is_active()
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.c.dof()
    }

    /// The largest `tau_s = t - stamp` accepted [s].
    #[getter]
    fn max_state_delay(&self) -> f64 {
        self.c.max_state_delay()
    }

    /// The smallest spacing of two updates [s].
    #[getter]
    fn min_period(&self) -> f64 {
        self.c.min_period()
    }

    /// How far a stamp may lie after `t` [s].
    #[getter]
    fn stamp_tolerance(&self) -> f64 {
        self.c.stamp_tolerance()
    }

    /// `(t, stamp)` of the last update that reached the law since activation, or `None`.
    #[getter]
    fn last_update(&self) -> Option<(f64, f64)> {
        self.c.last_update()
    }

    /// The time at which an update at `t` with a measurement stamped `stamp` evaluates the
    /// reference (`stamp` for the proposed PPC, `t` for the others).
    fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        self.c.reference_time(t, stamp)
    }

    /// The controller's reference `x_d(t)` [rad].
    fn reference<'py>(&mut self, py: Python<'py>, t: f64) -> Bound<'py, numpy::PyArray1<f64>> {
        self.c.reference().value(t, &mut self.r);
        array(py, &self.r)
    }

    /// The intermediate values of the last update, arrays per joint: `z`, `sigma`, `mu`,
    /// `integral`, `position_bound`, `velocity_bound`, `velocity_error` (zeros for the
    /// model-based laws).
    #[getter]
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.c.diagnostics();
        let out = PyDict::new(py);
        for (k, v) in [
            ("z", &d.z),
            ("sigma", &d.sigma),
            ("mu", &d.mu),
            ("integral", &d.integral),
            ("position_bound", &d.position_bound),
            ("velocity_bound", &d.velocity_bound),
            ("velocity_error", &d.velocity_error),
        ] {
            out.set_item(k, array(py, v))?;
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(dof={}, active={}, max_state_delay={}, min_period={})",
            self.c.dof(),
            self.c.is_active(),
            self.c.max_state_delay(),
            self.c.min_period()
        )
    }
}

/// The robot-side disturbance observer component (`ppc_control::ObserverComponent`): at its
/// sample period, the local state and the torque applied since the previous update in, the
/// estimate `d_hat(t)` out. Built from a scenario (`Observer(scenario, set)`: the observer the
/// simulator runs) or from a model (`Observer.super_twisting(model, period)`,
/// `Observer.chen(model, period)`).
#[pyclass(module = "ppc._ppc")]
pub struct Observer {
    /// The observer inside the robot side's actuation (`actuate`: the update with the torque
    /// applied since the previous one, then `F = u_applied - d_hat`).
    a: Actuation,
    q: Vec<f64>,
    u: Vec<f64>,
    qd: Vec<f64>,
    f: Vec<f64>,
    ok: Py<Status>,
}

impl Observer {
    fn configure(
        py: Python<'_>,
        config: ObserverComponentConfig,
        torque_limit: Option<Vec<f64>>,
        activate: bool,
    ) -> PyResult<Observer> {
        let mut o = ObserverComponent::configure(config).map_err(|e| config_error(py, &e))?;
        if activate {
            o.activate();
        }
        let n = o.dof();
        let a = Actuation::new(o, torque_limit)
            .map_err(|e| PyValueError::new_err(format!("the drives: {e}")))?;
        Ok(Observer {
            a,
            q: vec![0.0; n],
            u: vec![0.0; n],
            qd: vec![0.0; n],
            f: vec![0.0; n],
            ok: Py::new(
                py,
                Status::new(ppc_control::ObserverUpdateStatus::Ok.record()),
            )?,
        })
    }

    /// The `Status` of an update (`OK` shared, anything else a new object).
    fn status(
        &self,
        py: Python<'_>,
        status: ppc_control::ObserverUpdateStatus,
    ) -> PyResult<Py<Status>> {
        if status.is_ok() {
            return Ok(self.ok.clone_ref(py));
        }
        Py::new(py, Status::new(status.record()))
    }
}

#[pymethods]
impl Observer {
    /// `Observer(scenario=None, set=None, *, activate=True)`: the observer of a scenario (its
    /// law, nominal model and period: `dt`, or the control period with
    /// `sim.sampled_observer`), as `ppc run` configures it, with the scenario's
    /// `robot.torque_limit` for `actuate`.
    #[new]
    #[pyo3(signature = (scenario=None, set=None, *, activate=true))]
    fn new(
        py: Python<'_>,
        scenario: Option<&Bound<'_, PyAny>>,
        set: Option<&Bound<'_, PyAny>>,
        activate: bool,
    ) -> PyResult<Observer> {
        let cfg = load(py, scenario, set)?;
        Observer::configure(
            py,
            cfg.observer().clone(),
            cfg.torque_limit().map(<[f64]>::to_vec),
            activate,
        )
    }

    /// The paper's super-twisting observer over `model` at sample period `period` [s], with
    /// the paper's gains unless given.
    #[staticmethod]
    #[pyo3(signature = (model, period, *, alpha1=3.0, alpha2=1.0, alpha3=1.0, alpha4=1.0, alpha5=0.15, beta=1.1, period_tolerance=1e-6, activate=true))]
    #[allow(clippy::too_many_arguments)]
    fn super_twisting(
        py: Python<'_>,
        model: &Model,
        period: f64,
        alpha1: f64,
        alpha2: f64,
        alpha3: f64,
        alpha4: f64,
        alpha5: f64,
        beta: f64,
        period_tolerance: f64,
        activate: bool,
    ) -> PyResult<Observer> {
        let gains = StaGains {
            alpha1,
            alpha2,
            alpha3,
            alpha4,
            alpha5,
            beta,
        };
        let config = ObserverComponentConfig {
            law: ObserverLaw::SuperTwisting {
                model: model.inner().clone(),
                gains,
            },
            period,
            period_tolerance,
        };
        Observer::configure(py, config, None, activate)
    }

    /// Chen's nonlinear disturbance observer over `model`: `Y = c I` (`y="identity"`) or
    /// `c [[1, 0], [1, 1]]` (`y="lower_triangular"`, two joints).
    #[staticmethod]
    #[pyo3(signature = (model, period, *, c=5.0, y="identity", period_tolerance=1e-6, activate=true))]
    fn chen(
        py: Python<'_>,
        model: &Model,
        period: f64,
        c: f64,
        y: &str,
        period_tolerance: f64,
        activate: bool,
    ) -> PyResult<Observer> {
        let gain = match y {
            "identity" => ChenGain::Identity(c),
            "lower_triangular" => ChenGain::LowerTriangular(c),
            other => {
                return Err(PyValueError::new_err(format!(
                    "y = {other:?}: expected \"identity\" or \"lower_triangular\""
                )));
            }
        };
        let config = ObserverComponentConfig {
            law: ObserverLaw::Chen {
                model: model.inner().clone(),
                gain,
            },
            period,
            period_tolerance,
        };
        Observer::configure(py, config, None, activate)
    }

    /// One update at the robot's time `t` [s] with the local `q`, `qd` and the torque `f`
    /// applied since the previous update (float64 arrays, one per joint). Returns the
    /// `Status`; anything but `OK` leaves the observer as it was. `actuate` does this update
    /// and the torque in the right order; do not mix the two on one observer.
    fn update(
        &mut self,
        py: Python<'_>,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        f: &Bound<'_, PyAny>,
    ) -> PyResult<Py<Status>> {
        let n = self.a.dof();
        read_vec(q, "q", n, &mut self.q)?;
        read_vec(qd, "qd", n, &mut self.qd)?;
        read_vec(f, "f", n, &mut self.f)?;
        let status = self.a.observer_mut().update(t, &self.q, &self.qd, &self.f);
        self.status(py, status)
    }

    /// The robot side of one tick in the order it must keep (`ppc_control::Actuation`, the
    /// simulator's own): the observer updates at `t` with the local `q`, `qd` and the torque
    /// the previous `actuate` applied (zero at the first), then the torque to apply is `F =
    /// u_applied - d_hat(t)` (paper eq. 19), saturated at the scenario's `robot.torque_limit`:
    /// read it from `applied` or `applied_into(out)`. `u_applied` is the command in force at
    /// the drives, `u(t - tau_u)`. Returns the observer's `Status` (`F` is computed from the
    /// previous estimate when it is not `OK`).
    fn actuate(
        &mut self,
        py: Python<'_>,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        u_applied: &Bound<'_, PyAny>,
    ) -> PyResult<Py<Status>> {
        let n = self.a.dof();
        read_vec(q, "q", n, &mut self.q)?;
        read_vec(qd, "qd", n, &mut self.qd)?;
        read_vec(u_applied, "u_applied", n, &mut self.u)?;
        let status = self
            .a
            .actuate(t, &self.q, &self.qd, Drive::Command(&self.u), true);
        self.status(py, status)
    }

    /// The safe state through the same order as `actuate`: `F = -damping qd` (saturated).
    fn actuate_safe(
        &mut self,
        py: Python<'_>,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        damping: f64,
    ) -> PyResult<Py<Status>> {
        if !(damping.is_finite() && damping >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "damping = {damping}: must be finite and >= 0 [N m s/rad]"
            )));
        }
        let n = self.a.dof();
        read_vec(q, "q", n, &mut self.q)?;
        read_vec(qd, "qd", n, &mut self.qd)?;
        let status = self
            .a
            .actuate(t, &self.q, &self.qd, Drive::Safe { damping }, true);
        self.status(py, status)
    }

    /// The torque `F` [N m] of the last `actuate` (zero before; a new array).
    #[getter]
    fn applied<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.a.applied())
    }

    /// Writes `applied` into `out` (a writeable float64 array), without allocating.
    fn applied_into(&self, out: &Bound<'_, PyAny>) -> PyResult<()> {
        write_vec(out, "out", self.a.applied())
    }

    /// `d_hat(t)` of the last successful update [N m] (a new array).
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.a.estimate())
    }

    /// Writes `d_hat(t)` [N m] into `out` (a writeable float64 numpy array of one value per
    /// joint), in place, without allocating (see `Controller.command_into`).
    fn estimate_into(&self, out: &Bound<'_, PyAny>) -> PyResult<()> {
        write_vec(out, "out", self.a.estimate())
    }

    /// Starts (or restarts): the next update initialises the state from its measurement.
    fn activate(&mut self) {
        self.a.observer_mut().activate();
    }

    /// Stops; the estimate stays readable, updates return `NOT_ACTIVE`.
    fn deactivate(&mut self) {
        self.a.observer_mut().deactivate();
    }

    /// Back to the just-configured state (inactive, `d_hat = 0`).
    fn reset(&mut self) {
        self.a.observer_mut().reset();
        self.a.clear_torque();
    }

    /// Whether the component is active.
    #[getter]
    fn active(&self) -> bool {
        self.a.observer().is_active()
    }

    /// Whether a real observer runs (`False` for `observer.kind = "none"`: `d_hat = 0`).
    #[getter]
    fn is_observer(&self) -> bool {
        self.a.observer().is_observer()
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.a.observer().dof()
    }

    /// The sample period `T` [s]: every update advances by exactly `T`.
    #[getter]
    fn period(&self) -> f64 {
        self.a.observer().period()
    }

    /// The time of the last successful update since activation, or `None`.
    #[getter]
    fn last_time(&self) -> Option<f64> {
        self.a.observer().last_time()
    }

    fn __repr__(&self) -> String {
        format!(
            "Observer(dof={}, period={}, active={}, is_observer={})",
            self.a.observer().dof(),
            self.a.observer().period(),
            self.a.observer().is_active(),
            self.a.observer().is_observer()
        )
    }
}
