//! `ppc.margin`: the largest value of a scenario key for which the run keeps its funnel
//! ([`ppc_tune::margin::MarginSearch`], the search of `ppc margin`), optionally with a Python
//! controller factory in place of the scenario's law at every point, and `margin.json` with
//! its plot published into an output directory as `ppc margin` does.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use ppc_sweep::ExecOptions;
use ppc_tune::TuneError;
use ppc_tune::margin::{MarginRequest, MarginSearch};

use crate::errors::{outdir_error, python_error};
use crate::interrupt::interruptible_with;
use crate::source::source;

/// A [`TuneError`] as a Python exception: `ppc.MarginError` for the user's input,
/// `KeyboardInterrupt`, `OSError` otherwise.
fn tune_error(py: Python<'_>, e: &TuneError) -> PyErr {
    match e {
        TuneError::Input(m) => python_error(py, "MarginError", m, &PyDict::new(py)),
        TuneError::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string()),
        TuneError::Internal(m) => pyo3::exceptions::PyOSError::new_err(m.clone()),
    }
}

/// `_ppc.margin(scenario, over, set, lo, hi, tol, controller, out, force, jobs)`: the search
/// of `ppc margin` on `jobs` threads (0: one per core), without the GIL (Ctrl-C or a
/// controller's `KeyboardInterrupt`: `KeyboardInterrupt`, nothing written). `controller`: a
/// factory returning a fresh Python controller per run. With `out`, `margin.json` and the
/// search's plot are published there (`ppc margin`'s output policy). Returns
/// `(margin_json, out)`.
#[pyfunction]
#[pyo3(signature = (scenario, over, set=None, lo=None, hi=None, tol=None, controller=None, out=None, force=false, jobs=0))]
#[allow(clippy::too_many_arguments)]
pub fn margin(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    over: String,
    set: Option<&Bound<'_, PyAny>>,
    lo: Option<f64>,
    hi: Option<f64>,
    tol: Option<String>,
    controller: Option<&Bound<'_, PyAny>>,
    out: Option<PathBuf>,
    force: bool,
    jobs: usize,
) -> PyResult<(String, Option<PathBuf>)> {
    let src = source(py, scenario, set)?;
    let cancel = Arc::new(AtomicBool::new(false));
    let law = match controller {
        Some(c) if !c.is_none() => Some(crate::law::callable_factory(c, cancel.clone())?),
        _ => None,
    };
    let request = MarginRequest {
        source: src,
        over,
        lo,
        hi,
        tol,
        law,
    };
    let search = MarginSearch::new(&request).map_err(|e| tune_error(py, &e))?;
    let policy = ppc_outdir::Policy { force };
    if let Some(out) = &out {
        ppc_outdir::check_target(out, ppc_outdir::Kind::Margin, policy)
            .map_err(|e| outdir_error(py, &e))?;
        ppc_outdir::check_space(out, 4 * 1024 * 1024).map_err(|e| outdir_error(py, &e))?;
    }
    let report = interruptible_with(py, cancel, |cancel| {
        search.run(&ExecOptions {
            jobs,
            progress: None,
            cancel: Some(cancel),
        })
    })?
    .map_err(|e| tune_error(py, &e))?;
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("margin.json: {e}")))?;
    let mut published = None;
    if let Some(out) = &out {
        let staging = ppc_outdir::Staging::begin(out, ppc_outdir::Kind::Margin, policy)
            .map_err(|e| outdir_error(py, &e))?;
        py.detach(|| report.write(staging.path()))
            .map_err(|e| tune_error(py, &e))?;
        let committed = staging
            .commit(&report.summary, true)
            .map_err(|e| outdir_error(py, &e))?;
        published = Some(committed.path);
    }
    Ok((json, published))
}
