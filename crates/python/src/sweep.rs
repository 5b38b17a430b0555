//! Sweeps from Python: a validated sweep ([`ppc_sweep::Sweep`]) whose runs are executed in
//! ranges (one Dask task each, on any worker) and whose `results.csv` is assembled from the
//! ranges' rows in run order, then published as `ppc sweep` publishes it.
//!
//! A range's rows are [`Sweep::results_csv`] over records that hold only that range's runs,
//! minus the header line: the same function, so the same bytes, as `ppc sweep`'s file.

use std::borrow::Cow;
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use ppc_sweep::{
    Counts, ExecOptions, RESULTS_FILE, RunOptions, RunRecord, SWEEP_FILE, Sweep, Trajectory,
    execute_map,
};

use crate::errors::{config_error, internal, outdir_error, sweep_error};
use crate::interrupt::interruptible_with;

/// `configs` with the Python controller factory `controller` (a callable returning a fresh
/// controller object per run) in place of their law, if given; its `KeyboardInterrupt` sets
/// `cancel`.
fn with_controller<'c>(
    py: Python<'_>,
    configs: &'c [ppc_sim::Config],
    controller: Option<&Bound<'_, PyAny>>,
    cancel: &Arc<AtomicBool>,
) -> PyResult<Cow<'c, [ppc_sim::Config]>> {
    let Some(c) = controller.filter(|c| !c.is_none()) else {
        return Ok(Cow::Borrowed(configs));
    };
    let factory = crate::law::callable_factory(c, cancel.clone())?;
    configs
        .iter()
        .map(|cfg| {
            cfg.with_law(factory.clone())
                .map_err(|e| config_error(py, &e))
        })
        .collect::<PyResult<Vec<_>>>()
        .map(Cow::Owned)
}

/// A sweep file loaded and validated in Rust (`ppc_sweep::Sweep::from_text`): every run's
/// scenario checked before anything runs.
#[pyclass(module = "ppc._ppc", frozen)]
pub struct SweepPlan {
    sweep: Sweep,
    text: String,
    force: bool,
    header: String,
}

/// `counts` of runs as a dict.
fn counts_dict<'py>(py: Python<'py>, c: &Counts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("total", c.total)?;
    d.set_item("finished", c.finished)?;
    d.set_item("completed", c.completed)?;
    d.set_item("funnel_violated", c.funnel_violated)?;
    d.set_item("diverged", c.diverged)?;
    d.set_item("error", c.failed)?;
    Ok(d)
}

impl SweepPlan {
    fn build(py: Python<'_>, text: String, path: &Path, force: bool) -> PyResult<SweepPlan> {
        let sweep = py
            .detach(|| Sweep::from_text(&text, path, force))
            .map_err(|e| sweep_error(py, &e))?;
        let header = sweep.results_csv(&[]).map_err(|e| sweep_error(py, &e))?;
        Ok(SweepPlan {
            sweep,
            text,
            force,
            header,
        })
    }

    fn publish_files(
        &self,
        py: Python<'_>,
        out: &Path,
        results: &str,
        counts: &Counts,
    ) -> PyResult<(PathBuf, Vec<String>)> {
        let policy = ppc_outdir::Policy { force: self.force };
        let staging = ppc_outdir::Staging::begin(out, ppc_outdir::Kind::Sweep, policy)
            .map_err(|e| outdir_error(py, &e))?;
        let mut notes: Vec<String> = staging.notes().to_vec();
        let resolved = self
            .sweep
            .resolved_toml()
            .map_err(|e| sweep_error(py, &e))?;
        for (name, text) in [(SWEEP_FILE, resolved.as_str()), (RESULTS_FILE, results)] {
            let p = staging.path().join(name);
            ppc_outdir::write_atomic(&p, text.as_bytes()).map_err(|e| {
                pyo3::exceptions::PyOSError::new_err(format!("writing {}: {e}", p.display()))
            })?;
        }
        // The summary `ppc sweep` writes into the output's marker.
        let committed = staging
            .commit(
                &format!(
                    "sweep {}: {} of {} runs",
                    self.sweep.name, counts.finished, counts.total
                ),
                !counts.interrupted(),
            )
            .map_err(|e| outdir_error(py, &e))?;
        notes.extend(committed.notes);
        if let Some(r) = &committed.replaced {
            notes.push(format!(
                "the directory's previous content (not a ppc output) was moved to {}",
                r.display()
            ));
        }
        Ok((committed.path, notes))
    }
}

#[pymethods]
impl SweepPlan {
    /// Reads and validates the sweep file at `path` (`force`: allow more than 10,000 runs
    /// and a foreign output directory, as `ppc sweep --force`).
    #[staticmethod]
    #[pyo3(signature = (path, force=false))]
    fn load(py: Python<'_>, path: PathBuf, force: bool) -> PyResult<SweepPlan> {
        let text =
            ppc_sim::load::read_text(&path, ppc_sweep::MAX_SWEEP_BYTES, "sweep").map_err(|e| {
                let e = match e {
                    ppc_sim::ScenarioError::Syntax {
                        file,
                        line,
                        column,
                        message,
                    } => ppc_sweep::SweepError::Syntax {
                        file,
                        line,
                        column,
                        message,
                    },
                    other => ppc_sweep::SweepError::Read {
                        file: path.display().to_string(),
                        message: match other {
                            ppc_sim::ScenarioError::Read { message, .. } => message,
                            o => o.to_string(),
                        },
                    },
                };
                sweep_error(py, &e)
            })?;
        SweepPlan::build(py, text, &path, force)
    }

    /// Validates sweep text `text` as if read from `path` (its `base` is relative to
    /// `path`'s directory): what a worker does with the text the driver sends it.
    #[staticmethod]
    #[pyo3(signature = (text, path, force=false))]
    fn from_text(py: Python<'_>, text: String, path: PathBuf, force: bool) -> PyResult<SweepPlan> {
        SweepPlan::build(py, text, &path, force)
    }

    /// The sweep file's text.
    #[getter]
    fn text(&self) -> &str {
        &self.text
    }

    /// The sweep file as given.
    #[getter]
    fn path(&self) -> PathBuf {
        self.sweep.path.clone()
    }

    /// Whether `force` was given.
    #[getter]
    fn force(&self) -> bool {
        self.force
    }

    /// The sweep's name (`name`, or the file stem).
    #[getter]
    fn name(&self) -> &str {
        &self.sweep.name
    }

    /// `ppc sweep`'s default output directory, `runs/sweep-<name>`.
    #[getter]
    fn default_out(&self) -> PathBuf {
        Path::new("runs").join(format!("sweep-{}", self.sweep.name))
    }

    /// Warnings of the validation (valid, but probably not meant).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.sweep.warnings.clone()
    }

    /// A fingerprint of the sweep text and of the base scenario's text with its `set`: equal
    /// on the driver and a worker iff they validated the same inputs.
    #[getter]
    fn fingerprint(&self) -> u64 {
        let mut h = DefaultHasher::new();
        self.text.hash(&mut h);
        self.sweep.base.text.hash(&mut h);
        self.sweep.base.overrides.hash(&mut h);
        self.sweep.runs.len().hash(&mut h);
        h.finish()
    }

    /// `results.csv`'s header line (with its newline).
    #[getter]
    fn header(&self) -> &str {
        &self.header
    }

    fn __len__(&self) -> usize {
        self.sweep.runs.len()
    }

    /// Runs `start <= i < stop` here, one after the other, without the GIL (each run as
    /// `ppc sweep` runs it: metrics only, a panic caught as an `error` row); returns their
    /// `results.csv` rows (text, in run order) and their counts (a dict).
    #[pyo3(signature = (start, stop, controller=None))]
    fn rows<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        stop: usize,
        controller: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(String, Bound<'py, PyDict>)> {
        let n = self.sweep.runs.len();
        if start > stop || stop > n {
            return Err(PyValueError::new_err(format!(
                "runs {start}..{stop}: the sweep has runs 0..{n}"
            )));
        }
        let cancel = Arc::new(AtomicBool::new(false));
        let configs = with_controller(py, &self.sweep.configs[start..stop], controller, &cancel)?;
        let done: Vec<RunRecord> = interruptible_with(py, cancel, |cancel| {
            execute_map(
                &configs,
                &ExecOptions {
                    jobs: 1,
                    progress: None,
                    cancel: Some(cancel),
                },
                Trajectory::EndsOnly,
                |_, _, run| Ok(run.metrics),
            )
        })?;
        let counts = Counts::of(&done);
        // Records up to `stop`, only this range's set: results_csv writes rows for them.
        let mut records: Vec<RunRecord> = vec![None; start];
        records.extend(done);
        let csv = self
            .sweep
            .results_csv(&records)
            .map_err(|e| sweep_error(py, &e))?;
        let rows = csv
            .strip_prefix(self.header.as_str())
            .ok_or_else(|| internal("results.csv does not start with its header"))?
            .to_string();
        Ok((rows, counts_dict(py, &counts)?))
    }

    /// Checks, before anything runs, that `out` may take the sweep's outputs (the policy of
    /// `ppc sweep`) and that its disk has room for `results.csv`.
    fn check_out(&self, py: Python<'_>, out: PathBuf) -> PyResult<()> {
        ppc_sweep::check_out_dir(&out, self.force).map_err(|e| sweep_error(py, &e))?;
        ppc_outdir::check_space(&out, 1024 * self.sweep.runs.len() as u64)
            .map_err(|e| outdir_error(py, &e))
    }

    /// Publishes `sweep.toml` and `results.csv` (this header, then `rows`, the rows of the
    /// finished runs in run order) into `out` as one output ([`ppc_outdir::Staging`]), with
    /// the marker `ppc sweep` writes (`complete` iff every run finished). Returns the
    /// published directory and notes.
    fn publish(
        &self,
        py: Python<'_>,
        out: PathBuf,
        rows: &str,
        counts: &Bound<'_, PyDict>,
    ) -> PyResult<(PathBuf, Vec<String>)> {
        let get = |k: &str| -> PyResult<usize> {
            counts
                .get_item(k)?
                .ok_or_else(|| PyValueError::new_err(format!("counts: no `{k}`")))?
                .extract()
        };
        let c = Counts {
            total: self.sweep.runs.len(),
            finished: get("finished")?,
            completed: get("completed")?,
            funnel_violated: get("funnel_violated")?,
            diverged: get("diverged")?,
            failed: get("error")?,
        };
        let results = format!("{}{rows}", self.header);
        self.publish_files(py, &out, &results, &c)
    }

    /// Runs the whole sweep in this process on `jobs` threads (0: one per core) exactly as
    /// `ppc sweep --jobs N` does (`ppc_sweep::Sweep::run`), without the GIL; Ctrl-C stops it,
    /// publishes the finished runs (marked incomplete) and raises `KeyboardInterrupt`.
    /// Returns `(out, counts, notes)`.
    #[pyo3(signature = (out, jobs=0, controller=None))]
    fn run_local<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        jobs: usize,
        controller: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(PathBuf, Bound<'py, PyDict>, Vec<String>)> {
        self.check_out(py, out.clone())?;
        let force = self.force;
        let cancel = Arc::new(AtomicBool::new(false));
        let sweep = match controller {
            Some(c) if !c.is_none() => {
                let mut s = self.sweep.clone();
                s.configs =
                    with_controller(py, &self.sweep.configs, Some(c), &cancel)?.into_owned();
                Cow::Owned(s)
            }
            _ => Cow::Borrowed(&self.sweep),
        };
        let report = interruptible_with(py, cancel, |cancel| {
            sweep.run(
                &out,
                &RunOptions {
                    exec: ExecOptions {
                        jobs,
                        progress: None,
                        cancel: Some(cancel),
                    },
                    save_runs: false,
                    force,
                },
            )
        })?
        .map_err(|e| sweep_error(py, &e))?;
        let path = report
            .files
            .first()
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
            .unwrap_or(out);
        Ok((path, counts_dict(py, &report.counts)?, report.notes))
    }

    /// The `results.csv` columns.
    #[getter]
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.sweep.columns())
    }

    fn __repr__(&self) -> String {
        format!(
            "SweepPlan({:?}, runs={})",
            self.sweep.name,
            self.sweep.runs.len()
        )
    }
}
