//! A scenario argument (`None`, a path, or a dict in the scenario format) and `set=`
//! overrides as a [`Source`], loaded and validated exactly as the CLI does.

use std::path::PathBuf;

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use ppc_sim::{Config, ScenarioError, Source};

use crate::convert::{inline_toml, to_toml, type_name};
use crate::errors::scenario_error;

/// The name a scenario given as a dict has in messages.
pub const DICT_NAME: &str = "<dict>";

/// `set=`: a mapping `{key: value}` (each value turned into TOML text, so
/// `{"observer.kind": "none"}` is `observer.kind="none"`) or a sequence of `"KEY=VALUE"`
/// strings, exactly as `--set` takes them.
pub fn overrides(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    if set.is_none() {
        return Ok(Vec::new());
    }
    if set.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "set: give a dict {\"sim.t_end\": 5} or a list of \"KEY=VALUE\" strings, not one string",
        ));
    }
    if let Ok(d) = set.cast::<PyDict>() {
        let mut out = Vec::with_capacity(d.len());
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "set: a key is a {}, not a str (a dotted scenario key such as \"sim.t_end\")",
                    type_name(&k)
                ))
            })?;
            let value = to_toml(&v, &key)?;
            out.push(format!("{key}={}", inline_toml(&value)));
        }
        return Ok(out);
    }
    if set.is_instance_of::<PyList>() || set.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for item in set.try_iter()? {
            let item = item?;
            out.push(item.extract::<String>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "set: a list holds \"KEY=VALUE\" strings, got a {}",
                    type_name(&item)
                ))
            })?);
        }
        return Ok(out);
    }
    Err(PyTypeError::new_err(format!(
        "set: expected a dict or a list of \"KEY=VALUE\" strings, got a {}",
        type_name(set)
    )))
}

/// Whether `obj` is a path (`str` or `os.PathLike`), and which.
fn as_path(obj: &Bound<'_, PyAny>) -> PyResult<Option<PathBuf>> {
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        return Ok(Some(obj.extract::<PathBuf>()?));
    }
    Ok(None)
}

/// The [`Source`] of a scenario argument: `None` the built-in paper scenario (Delay 1), a
/// path its file, a dict its TOML text (named `<dict>` in messages; relative URDF paths
/// resolve against the current directory, as for the built-in scenario).
pub fn source(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<Source> {
    let sets = overrides(set)?;
    let src = match scenario {
        None => Source::builtin(),
        Some(s) if s.is_none() => Source::builtin(),
        Some(s) => match as_path(s)? {
            Some(path) => Source::from_file(&path).map_err(|e| scenario_error(py, &e))?,
            None if s.cast::<PyDict>().is_ok() || s.hasattr("items")? => {
                let value = to_toml(s, "")?;
                let toml::Value::Table(table) = value else {
                    return Err(PyTypeError::new_err("scenario: expected a dict"));
                };
                let text = toml::to_string(&table).map_err(|e| {
                    PyTypeError::new_err(format!("scenario: cannot write it as TOML: {e}"))
                })?;
                Source {
                    name: DICT_NAME.to_string(),
                    text,
                    overrides: Vec::new(),
                    dir: None,
                }
            }
            None => {
                return Err(PyTypeError::new_err(format!(
                    "scenario: expected None (the paper's Delay-1 scenario), a path or a dict, got a {}",
                    type_name(s)
                )));
            }
        },
    };
    Ok(src.with_overrides(&sets))
}

/// For a scenario given as a dict, the line numbers of its generated TOML mean nothing to
/// the user: they are dropped (the key names the place); `--set` locations are kept.
pub fn for_python(src: &Source, mut e: ScenarioError) -> ScenarioError {
    if src.name == DICT_NAME
        && let ScenarioError::Invalid { problems, .. } = &mut e
    {
        for p in problems {
            if p.location
                .as_deref()
                .is_some_and(|l| l.starts_with("line "))
            {
                p.location = None;
            }
        }
    }
    e
}

/// Loads and validates a scenario argument with its overrides (errors: `ppc.ScenarioError`).
pub fn load(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<Config> {
    let src = source(py, scenario, set)?;
    Config::load(&src).map_err(|e| scenario_error(py, &for_python(&src, e)))
}
