//! `ppc.run` and `ppc.check`: a whole scenario through [`ppc_sim::Simulator::run`] with the
//! recorder and the metrics probe (the probes `ppc run` uses), or into an output directory
//! through [`ppc_run`] (`ppc run`'s own path: staged, published whole, plots optional), with
//! the scenario's law or a Python controller ([`crate::law`]); and the resolved scenario.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use ppc_sim::{Config, MetricsProbe, Recorder, RunMetrics, RunResult, Simulator};

use crate::convert::from_toml;
use crate::errors::{config_error, internal, outdir_error};
use crate::interrupt::interruptible_with;
use crate::source::load;

/// The resolved scenario of `cfg` as a Python dict (every default filled in).
pub fn scenario_dict<'py>(py: Python<'py>, cfg: &Config) -> PyResult<Bound<'py, PyAny>> {
    let value = toml::Value::try_from(cfg.scenario()).map_err(internal)?;
    from_toml(py, &value)
}

/// Runs `cfg` to its end without the GIL (Ctrl-C stops it: `KeyboardInterrupt`), keeping the
/// trajectory as the scenario says (`sim.record_every`) and the metrics.
pub fn simulate(py: Python<'_>, cfg: &Config) -> PyResult<RunResult> {
    simulate_with(py, cfg, Arc::new(AtomicBool::new(false)))
}

/// [`simulate`] with the cancel flag a Python controller's `KeyboardInterrupt` sets.
pub fn simulate_with(py: Python<'_>, cfg: &Config, cancel: Arc<AtomicBool>) -> PyResult<RunResult> {
    let done = interruptible_with(py, cancel, |cancel| -> Result<Option<RunResult>, String> {
        let mut sim = Simulator::new(cfg).map_err(|e| e.to_string())?;
        let mut recorder = Recorder::new(cfg.dof(), cfg.record_every(), cfg.steps());
        let mut metrics = MetricsProbe::new(cfg.dof());
        let Ok(outcome) = sim.run(&mut [&mut recorder, &mut metrics], Some(&cancel)) else {
            return Ok(None);
        };
        let metrics = RunMetrics::new(&cfg.scenario().name, cfg.t_end(), &outcome, &metrics);
        Ok(Some(RunResult {
            outcome,
            metrics,
            recorder,
        }))
    })?;
    match done {
        Ok(Some(run)) => Ok(run),
        // Cancelled without a Python exception: cannot happen (only a signal cancels).
        Ok(None) => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the run was cancelled",
        )),
        Err(e) => Err(internal(e)),
    }
}

/// `cfg` with the Python controller `controller` (an object with `update`) in place of its
/// law ([`Config::with_law`]); its `KeyboardInterrupt` sets `cancel`.
pub fn with_controller(
    py: Python<'_>,
    cfg: &Config,
    controller: &Bound<'_, PyAny>,
    cancel: Arc<AtomicBool>,
) -> PyResult<Config> {
    let factory = crate::law::object_factory(controller, cancel)?;
    cfg.with_law(factory).map_err(|e| config_error(py, &e))
}

/// A [`ppc_run::RunError`] as a Python exception: `ppc.OutputDirError` / `OSError` for the
/// output directory, `KeyboardInterrupt` when cancelled, `OSError` for a failing file.
fn run_error(py: Python<'_>, e: &ppc_run::RunError) -> PyErr {
    match e {
        ppc_run::RunError::Output(o) => outdir_error(py, o),
        ppc_run::RunError::Interrupted(_) => {
            pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string())
        }
        ppc_run::RunError::Internal(m) => pyo3::exceptions::PyOSError::new_err(m.clone()),
    }
}

/// The recorder's columns as one `(columns, rows)` float64 array (each column contiguous).
pub fn columns_array<'py>(py: Python<'py>, rec: &Recorder) -> PyResult<Bound<'py, PyAny>> {
    let (w, rows) = (rec.width(), rec.rows());
    let mut data = vec![0.0; w * rows];
    for r in 0..rows {
        for (j, x) in rec.row(r).iter().enumerate() {
            data[j * rows + r] = *x;
        }
    }
    Ok(PyArray1::from_vec(py, data).reshape([w, rows])?.into_any())
}

/// `metrics.json` as text (the file's exact content).
pub fn metrics_json(m: &RunMetrics) -> PyResult<String> {
    serde_json::to_string_pretty(m)
        .map(|s| s + "\n")
        .map_err(internal)
}

/// `_ppc.run(scenario=None, set=None, out=None, force=False, controller=None, plots=False)`:
/// validates, runs, and with `out` publishes the run there as `ppc run` does
/// ([`ppc_run`]: `trajectory.csv`, `metrics.json`, `scenario.toml`, and with `plots` the
/// plots), staged and published whole. `controller`: a Python object with `update(t, stamp,
/// q, qd)` in place of the scenario's law ([`crate::law`]). Returns `(metrics_json, columns,
/// data, scenario, out, notes)`; the Python wrapper `ppc.run` makes it a `RunResult`.
#[pyfunction]
#[pyo3(signature = (scenario=None, set=None, out=None, force=false, controller=None, plots=false))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    set: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
    force: bool,
    controller: Option<&Bound<'py, PyAny>>,
    plots: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = load(py, scenario, set)?;
    let cancel = Arc::new(AtomicBool::new(false));
    let cfg = match controller {
        Some(c) if !c.is_none() => with_controller(py, &cfg, c, cancel.clone())?,
        _ => cfg,
    };
    let notes = PyList::empty(py);
    let mut published: Option<PathBuf> = None;
    let (metrics, recorder) = match &out {
        None => {
            let run = simulate_with(py, &cfg, cancel)?;
            (run.metrics, run.recorder)
        }
        Some(out) => {
            let options = ppc_run::RunOptions {
                out: out.clone(),
                force,
                plots,
            };
            // Before anything runs, as `ppc run`: the directory may be used, the run fits.
            ppc_run::check(&cfg, &options).map_err(|e| run_error(py, &e))?;
            let done = interruptible_with(py, cancel, |cancel| {
                let mut rec = Recorder::new(cfg.dof(), cfg.record_every(), cfg.steps());
                let staged =
                    ppc_run::prepare(&cfg, &options)?.simulate(&mut [&mut rec], Some(&cancel))?;
                staged.publish().map(|done| (done, rec))
            })?;
            let (done, rec) = done.map_err(|e| run_error(py, &e))?;
            for n in &done.notes {
                notes.append(n)?;
            }
            published = Some(done.out);
            (done.metrics, rec)
        }
    };
    let columns = PyList::new(py, recorder.columns())?;
    let data = columns_array(py, &recorder)?;
    let result = PyDict::new(py);
    result.set_item("metrics_json", metrics_json(&metrics)?)?;
    result.set_item("columns", columns)?;
    result.set_item("data", data)?;
    result.set_item("scenario", scenario_dict(py, &cfg)?)?;
    result.set_item("out", published)?;
    result.set_item("notes", notes)?;
    Ok(result.into_any())
}

/// `_ppc.check(scenario=None, set=None)`: the resolved scenario as a dict (every default
/// filled in), or `ppc.ScenarioError`.
#[pyfunction]
#[pyo3(signature = (scenario=None, set=None))]
pub fn check<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    set: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = load(py, scenario, set)?;
    scenario_dict(py, &cfg)
}

/// `_ppc.check_toml(scenario=None, set=None)`: the resolved scenario as TOML text, as
/// `ppc check` prints it and `ppc run` writes it to `scenario.toml`.
#[pyfunction]
#[pyo3(signature = (scenario=None, set=None))]
pub fn check_toml(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let cfg = load(py, scenario, set)?;
    toml::to_string(&cfg.scenario()).map_err(internal)
}

/// `_ppc.column_names(n)`: the `trajectory.csv` columns for `n` joints.
#[pyfunction]
pub fn column_names(n: usize) -> Vec<String> {
    ppc_sim::column_names(n)
}
