//! Rust errors as the Python exceptions of `ppc._errors` (defined in Python, so that they
//! pickle across Dask workers and carry plain attributes): each keeps the message the CLI
//! prints (after its `error: ` prefix) as its text, and the structured parts as attributes.

use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use ppc_sim::{Problem, ScenarioError};

/// An instance of the exception class `name` of `ppc._errors`, built as
/// `name(message, **kwargs)`. If the class cannot be imported (a broken installation), a
/// `RuntimeError` with the message.
pub fn python_error(
    py: Python<'_>,
    name: &str,
    message: &str,
    kwargs: &Bound<'_, PyDict>,
) -> PyErr {
    let made = py
        .import("ppc._errors")
        .and_then(|m| m.getattr(name))
        .and_then(|cls| cls.call((message,), Some(kwargs)));
    match made {
        Ok(obj) => PyErr::from_value(obj),
        Err(e) => PyRuntimeError::new_err(format!(
            "{message} (and ppc._errors.{name} could not be raised: {e})"
        )),
    }
}

/// A `ppc.Problem` for one problem of a scenario.
fn problem<'py>(py: Python<'py>, p: &Problem) -> PyResult<Bound<'py, PyAny>> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("key", &p.key)?;
    kwargs.set_item("value", &p.value)?;
    kwargs.set_item("message", &p.message)?;
    kwargs.set_item("fix", p.fix.as_deref())?;
    kwargs.set_item("location", p.location.as_deref())?;
    py.import("ppc._errors")?
        .getattr("Problem")?
        .call((), Some(&kwargs))
}

/// A scenario error as `ppc.ScenarioError` (a `ValueError`): `kind` is `"read"`, `"syntax"`,
/// `"override"` or `"invalid"`; `file`, `problems` (a list of `ppc.Problem`), and `line`,
/// `column` for a syntax error, `arg` for a malformed override. Its text is the CLI's.
pub fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let kwargs = PyDict::new(py);
        let problems = PyList::empty(py);
        match e {
            ScenarioError::Read { file, .. } => {
                kwargs.set_item("kind", "read")?;
                kwargs.set_item("file", file)?;
            }
            ScenarioError::Syntax {
                file, line, column, ..
            } => {
                kwargs.set_item("kind", "syntax")?;
                kwargs.set_item("file", file)?;
                kwargs.set_item("line", line)?;
                kwargs.set_item("column", column)?;
            }
            ScenarioError::Override { arg, .. } => {
                kwargs.set_item("kind", "override")?;
                kwargs.set_item("arg", arg)?;
            }
            ScenarioError::Invalid { file, problems: ps } => {
                kwargs.set_item("kind", "invalid")?;
                kwargs.set_item("file", file)?;
                for p in ps {
                    problems.append(problem(py, p)?)?;
                }
            }
        }
        kwargs.set_item("problems", problems)?;
        Ok(python_error(py, "ScenarioError", &e.to_string(), &kwargs))
    };
    build().unwrap_or_else(|err| err)
}

/// A sweep error as `ppc.SweepError` (a `ValueError`); a refused output directory is
/// `ppc.OutputDirError`, as for a run; a failed write `OSError`.
pub fn sweep_error(py: Python<'_>, e: &ppc_sweep::SweepError) -> PyErr {
    use ppc_sweep::SweepError as S;
    match e {
        S::Io { .. } => return PyOSError::new_err(e.to_string()),
        S::OutDir { message } => {
            return python_error(py, "OutputDirError", message, &PyDict::new(py));
        }
        _ => {}
    }
    let build = || -> PyResult<PyErr> {
        let kwargs = PyDict::new(py);
        let (kind, file, key): (&str, Option<&str>, Option<&str>) = match e {
            S::Read { file, .. } => ("read", Some(file), None),
            S::Syntax { file, .. } => ("syntax", Some(file), None),
            S::Invalid { file, key, .. } => ("invalid", Some(file), Some(key)),
            S::Base { file, .. } => ("base", Some(file), None),
            S::Axis { file, key, .. } => ("axis", Some(file), Some(key)),
            S::TooManyRuns { file, .. } => ("too_many_runs", Some(file), None),
            S::Runs { file, .. } => ("runs", Some(file), None),
            S::ShardSpec { .. } => ("shard_spec", None, None),
            S::Shard { dir, .. } => ("shard", Some(dir), None),
            S::Merge { .. } => ("merge", None, None),
            S::OutDir { .. } => ("out_dir", None, None),
            S::Io { .. } => ("io", None, None),
        };
        kwargs.set_item("kind", kind)?;
        kwargs.set_item("file", file)?;
        kwargs.set_item("key", key)?;
        Ok(python_error(py, "SweepError", &e.to_string(), &kwargs))
    };
    build().unwrap_or_else(|err| err)
}

/// An output-directory error: `ppc.OutputDirError` (a `ValueError`) for a directory the
/// policy refuses (the CLI's exit code 2), `OSError` for a failing file system.
pub fn outdir_error(py: Python<'_>, e: &ppc_outdir::OutDirError) -> PyErr {
    if let ppc_outdir::OutDirError::Io { .. } = e {
        return PyOSError::new_err(e.to_string());
    }
    let kwargs = PyDict::new(py);
    python_error(py, "OutputDirError", &e.to_string(), &kwargs)
}

/// A model that cannot be built (a URDF that does not load, an unknown name): `ppc.ModelError`.
pub fn model_error(py: Python<'_>, e: &ppc_dynamics::ModelError, path: Option<&str>) -> PyErr {
    let kwargs = PyDict::new(py);
    if kwargs.set_item("path", path).is_err() {
        return PyRuntimeError::new_err(e.to_string());
    }
    python_error(py, "ModelError", &e.to_string(), &kwargs)
}

/// Component parameters that do not configure: `ppc.ConfigError` with one `ppc.ConfigProblem`
/// (`path`, `joint`, `value`, `message`, `fix`) per parameter.
pub fn config_error(py: Python<'_>, e: &ppc_control::ConfigErrors) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let problems = PyList::empty(py);
        let cls = py.import("ppc._errors")?.getattr("ConfigProblem")?;
        for p in &e.0 {
            let kw = PyDict::new(py);
            kw.set_item("path", p.path)?;
            kw.set_item("joint", p.joint)?;
            kw.set_item("value", p.value)?;
            kw.set_item("message", &*p.why)?;
            kw.set_item("fix", p.fix)?;
            problems.append(cls.call((), Some(&kw))?)?;
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item("problems", problems)?;
        Ok(python_error(py, "ConfigError", &e.to_string(), &kwargs))
    };
    build().unwrap_or_else(|err| err)
}

/// An internal failure (a bug: e.g. a validated config whose simulator does not build).
pub fn internal(message: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("internal error: {message}"))
}
