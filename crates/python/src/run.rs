//! `ppc.run` and `ppc.check`: a whole scenario through [`ppc_sim::Simulator::run`] with the
//! recorder and the metrics probe (the probes `ppc run` uses), and the resolved scenario.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use ppc_sim::{Config, MetricsProbe, Recorder, RunMetrics, RunResult, Simulator};

use crate::convert::from_toml;
use crate::errors::{internal, outdir_error};
use crate::interrupt::interruptible;
use crate::source::load;

/// The resolved scenario of `cfg` as a Python dict (every default filled in).
pub fn scenario_dict<'py>(py: Python<'py>, cfg: &Config) -> PyResult<Bound<'py, PyAny>> {
    let value = toml::Value::try_from(cfg.scenario()).map_err(internal)?;
    from_toml(py, &value)
}

/// Runs `cfg` to its end without the GIL (Ctrl-C stops it: `KeyboardInterrupt`), keeping the
/// trajectory as the scenario says (`sim.record_every`) and the metrics.
pub fn simulate(py: Python<'_>, cfg: &Config) -> PyResult<RunResult> {
    let done = interruptible(py, |cancel| -> Result<Option<RunResult>, String> {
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

/// `_ppc.run(scenario=None, set=None, out=None, force=False)`: validates, runs, and with
/// `out` publishes `trajectory.csv`, `metrics.json` and `scenario.toml` there under the
/// output-directory policy of `ppc run` (no plots). Returns `(metrics_json, columns,
/// data, scenario, out, notes)`; the Python wrapper `ppc.run` makes it a `RunResult`.
#[pyfunction]
#[pyo3(signature = (scenario=None, set=None, out=None, force=false))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    set: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
    force: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = load(py, scenario, set)?;
    let policy = ppc_outdir::Policy { force };
    if let Some(out) = &out {
        // Before anything runs, as `ppc run`: the directory may be used, the run fits.
        ppc_outdir::check_target(out, ppc_outdir::Kind::Run, policy)
            .map_err(|e| outdir_error(py, &e))?;
        ppc_outdir::check_space(out, cfg.trajectory_bytes() as u64 + 64 * 1024)
            .map_err(|e| outdir_error(py, &e))?;
    }
    let run = simulate(py, &cfg)?;
    let notes = PyList::empty(py);
    let mut published: Option<PathBuf> = None;
    if let Some(out) = &out {
        let staging = ppc_outdir::Staging::begin(out, ppc_outdir::Kind::Run, policy)
            .map_err(|e| outdir_error(py, &e))?;
        for n in staging.notes() {
            notes.append(n)?;
        }
        let written = py.detach(|| ppc_sim::write_run(staging.path(), &cfg, &run));
        written.map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
        let committed = staging
            .commit(&format!("scenario {}", cfg.scenario().name), true)
            .map_err(|e| outdir_error(py, &e))?;
        for n in &committed.notes {
            notes.append(n)?;
        }
        if let Some(r) = &committed.replaced {
            notes.append(format!(
                "the directory's previous content (not a ppc output) was moved to {}",
                r.display()
            ))?;
        }
        published = Some(committed.path);
    }
    let columns = PyList::new(py, run.recorder.columns())?;
    let data = columns_array(py, &run.recorder)?;
    let result = PyDict::new(py);
    result.set_item("metrics_json", metrics_json(&run.metrics)?)?;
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
