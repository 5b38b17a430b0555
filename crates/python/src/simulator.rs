//! `ppc.Simulator`: the closed loop of one scenario ([`ppc_sim::Simulator`]), stepped tick by
//! tick or run to its end, its last tick readable as numpy arrays.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use ppc_sim::{Config, MetricsProbe, Outcome, RunMetrics};

use crate::convert::array;
use crate::errors::internal;
use crate::interrupt::interruptible_with;
use crate::source::load;

/// The closed loop of one scenario: the plant, the delays, the controller and observer
/// components (the Rust simulator itself). `tick()` does one plant step (the crate docs' five
/// steps); `run()` runs to the end without the GIL (Ctrl-C raises `KeyboardInterrupt` within
/// 4096 ticks; the simulator can then go on). The properties show the last tick (a
/// `trajectory.csv` row); every tick is folded into the metrics.
#[pyclass(module = "ppc._ppc")]
pub struct Simulator {
    sim: ppc_sim::Simulator,
    metrics: MetricsProbe,
    name: String,
    t_end: f64,
    record_every: u64,
    scenario: toml::Value,
    /// The cancel flag of `run()`, which a Python controller's `KeyboardInterrupt` sets.
    cancel: Arc<AtomicBool>,
}

/// An outcome as a dict: `status`, `violation` (`None` or `{t, joint (1-based), stage,
/// value}`, as in `metrics.json`), `clamped`, `steps`, `t_stop`, `message`.
pub fn outcome_dict<'py>(py: Python<'py>, o: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("status", o.status.as_str())?;
    match &o.violation {
        Some(v) => {
            let vd = PyDict::new(py);
            vd.set_item("t", v.t)?;
            vd.set_item("joint", v.joint + 1)?;
            vd.set_item("stage", v.stage.as_str())?;
            vd.set_item("value", v.value)?;
            d.set_item("violation", vd)?;
        }
        None => d.set_item("violation", py.None())?,
    }
    d.set_item("clamped", o.clamped)?;
    d.set_item("steps", o.steps)?;
    d.set_item("t_stop", o.t_stop)?;
    d.set_item("message", o.message.as_deref())?;
    Ok(d)
}

impl Simulator {
    fn from_config(cfg: &Config, cancel: Arc<AtomicBool>) -> PyResult<Simulator> {
        let sim = ppc_sim::Simulator::new(cfg).map_err(internal)?;
        Ok(Simulator {
            sim,
            metrics: MetricsProbe::new(cfg.dof()),
            name: cfg.scenario().name.clone(),
            t_end: cfg.t_end(),
            record_every: cfg.record_every(),
            scenario: toml::Value::try_from(cfg.scenario()).map_err(internal)?,
            cancel,
        })
    }
}

#[pymethods]
impl Simulator {
    /// `Simulator(scenario=None, set=None, controller=None)`: the loop of a scenario
    /// (`None`: the paper's Delay 1; a path; or a dict in the scenario format), validated as
    /// `ppc run` does. `controller`: an object with `update(t, stamp, q, qd)` (one torque per
    /// joint) in place of the scenario's law, called at every control instant.
    #[new]
    #[pyo3(signature = (scenario=None, set=None, controller=None))]
    fn new(
        py: Python<'_>,
        scenario: Option<&Bound<'_, PyAny>>,
        set: Option<&Bound<'_, PyAny>>,
        controller: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Simulator> {
        let cfg = load(py, scenario, set)?;
        let cancel = Arc::new(AtomicBool::new(false));
        let cfg = match controller {
            Some(c) if !c.is_none() => crate::run::with_controller(py, &cfg, c, cancel.clone())?,
            _ => cfg,
        };
        Simulator::from_config(&cfg, cancel)
    }

    /// One tick (one plant step `dt`; the last tick, at `t_end`, does not integrate).
    /// Returns `None` while the run goes on, the outcome dict at the tick that ends it (and
    /// again at every later call, which does nothing).
    fn tick<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let ticked = self.sim.tick(&mut [&mut self.metrics]);
        if self.cancel.swap(false, Ordering::SeqCst) {
            return Err(crate::interrupt::interrupted_in_controller());
        }
        match ticked {
            Some(o) => Ok(Some(outcome_dict(py, &o)?)),
            None => Ok(None),
        }
    }

    /// Runs to the end (from wherever the simulator is) without the GIL; returns the outcome
    /// dict. Ctrl-C raises `KeyboardInterrupt` within 4096 ticks and leaves the simulator
    /// where it stopped (`run()` again goes on).
    fn run<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (sim, metrics) = (&mut self.sim, &mut self.metrics);
        let done = interruptible_with(py, self.cancel.clone(), |cancel| {
            sim.run(&mut [metrics], Some(&cancel))
        })?;
        match done {
            Ok(o) => outcome_dict(py, &o),
            Err(_) => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                "the run was cancelled",
            )),
        }
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.sim.dof()
    }

    /// The plant step `dt` [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.sim.dt()
    }

    /// Plant steps of the run (`t_end = steps * dt`); the run has `steps + 1` ticks.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.steps()
    }

    /// The controller runs every this many plant steps.
    #[getter]
    fn control_every(&self) -> u64 {
        self.sim.control_every()
    }

    /// `sim.record_every` of the scenario (the decimation of `trajectory.csv`).
    #[getter]
    fn record_every(&self) -> u64 {
        self.record_every
    }

    /// The resolved scenario (a dict).
    #[getter]
    fn scenario<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::from_toml(py, &self.scenario)
    }

    /// Index `k` of the last tick (0 before the first).
    #[getter]
    fn k(&self) -> u64 {
        self.sim.view().k
    }

    /// Time of the last tick, `k dt` [s].
    #[getter]
    fn t(&self) -> f64 {
        self.sim.view().t
    }

    /// Time of the plant's current state, i.e. of the next tick [s].
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Whether the run has ended.
    #[getter]
    fn finished(&self) -> bool {
        self.sim.is_finished()
    }

    /// The outcome dict once the run has ended, else `None`.
    #[getter]
    fn outcome<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.sim.outcome().map(|o| outcome_dict(py, o)).transpose()
    }

    /// `metrics.json` as a dict once the run has ended (every tick folded), else `None`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(o) = self.sim.outcome() else {
            return Ok(None);
        };
        let m = RunMetrics::new(&self.name, self.t_end, o, &self.metrics);
        let text = crate::run::metrics_json(&m)?;
        Ok(Some(py.import("json")?.call_method1("loads", (text,))?))
    }

    /// True `q(t)` at the last tick [rad].
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().q)
    }

    /// True `qd(t)` at the last tick [rad/s].
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().qd)
    }

    /// The plant's current `q` (after the last tick's step, at `time`) [rad].
    #[getter]
    fn plant_q<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.q())
    }

    /// The plant's current `qd` (at `time`) [rad/s].
    #[getter]
    fn plant_qd<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.qd())
    }

    /// The controller output `u(t)` (held between control instants) [N m].
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().u)
    }

    /// The applied torque `F(t) = u(t - tau_u) - d_hat(t)` [N m].
    #[getter]
    fn f<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().f)
    }

    /// The true disturbance `d(t)` [N m].
    #[getter]
    fn d<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().d)
    }

    /// The observer's estimate `d_hat(t)` [N m].
    #[getter]
    fn d_hat<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().d_hat)
    }

    /// The reference `x_d(t)` [rad].
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().q_ref)
    }

    /// The reference velocity `x_d'(t)` [rad/s].
    #[getter]
    fn qd_ref<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().qd_ref)
    }

    /// The position funnel `lambda_i1(t)` [rad].
    #[getter]
    fn bound<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, self.sim.view().bound)
    }

    /// The controller's normalised position errors `z_i` at its last update.
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, &self.sim.view().diagnostics.z)
    }

    /// The controller's normalised velocity-stage errors `sigma_i` at its last update.
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array(py, &self.sim.view().diagnostics.sigma)
    }

    /// `tau_s(t)` at the last tick [s].
    #[getter]
    fn tau_s(&self) -> f64 {
        self.sim.view().tau_s
    }

    /// `tau_u(t)` at the last tick [s].
    #[getter]
    fn tau_u(&self) -> f64 {
        self.sim.view().tau_u
    }

    /// The `trajectory.csv` columns (`ppc_sim::column_names`).
    #[getter]
    fn columns(&self) -> Vec<String> {
        ppc_sim::column_names(self.sim.dof())
    }

    /// The last tick as a `trajectory.csv` row (the `columns` order), a float64 array.
    fn row<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let mut row = Vec::with_capacity(ppc_sim::column_names(self.sim.dof()).len());
        ppc_sim::recorder::write_row(&self.sim.view(), &mut row);
        array(py, &row)
    }

    /// The last tick's values as a dict `{column: value}` (`trajectory.csv`'s row).
    fn view<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut row = Vec::new();
        ppc_sim::recorder::write_row(&self.sim.view(), &mut row);
        let d = PyDict::new(py);
        for (c, x) in self.columns().iter().zip(row) {
            d.set_item(c, x)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulator({:?}, dof={}, t={}, steps={}, finished={})",
            self.name,
            self.sim.dof(),
            self.sim.view().t,
            self.sim.steps(),
            self.sim.is_finished()
        )
    }
}
