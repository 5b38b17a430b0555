//! Conversions at the boundary: Python values to TOML (a scenario given as a dict becomes
//! TOML text validated exactly as a file), TOML to Python (the resolved scenario), and numpy
//! arguments to `f64` slices with clear errors.

use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// The Python type name of `obj`, for messages.
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_string())
}

/// `obj` as a TOML value; `path` (a dotted key) names it in errors. `bool`, `int`, `float`,
/// `str`, lists and tuples, mappings with `str` keys, numpy scalars and arrays (through
/// `.tolist()`). `None` is an error: TOML has no null (leave the key out for its default).
pub fn to_toml(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    let at = || {
        if path.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{path}`")
        }
    };
    if obj.is_none() {
        return Err(PyTypeError::new_err(format!(
            "{} is None: TOML has no null; leave the key out to take its default",
            at()
        )));
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            PyValueError::new_err(format!(
                "{} = {}: an integer outside the 64-bit range TOML allows",
                at(),
                obj.str().map(|s| s.to_string()).unwrap_or_default()
            ))
        });
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "a key of {} is a {}, not a str: scenario keys are strings",
                    at(),
                    type_name(&k)
                ))
            })?;
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            t.insert(key, to_toml(&v, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            a.push(to_toml(&v?, &format!("{path}[{}]", i + 1))?);
        }
        return Ok(toml::Value::Array(a));
    }
    // numpy arrays and scalars (np.float64 is a float already; np.int64, np.bool_ are not).
    if obj.is_instance_of::<PyUntypedArray>() || obj.hasattr("dtype")? && obj.hasattr("item")? {
        let plain = if obj.is_instance_of::<PyUntypedArray>() {
            obj.call_method0("tolist")?
        } else {
            obj.call_method0("item")?
        };
        if !plain.is(obj) {
            return to_toml(&plain, path);
        }
    }
    // Other mappings (e.g. a MappingProxy) through their items.
    if obj.hasattr("items")? && obj.hasattr("keys")? {
        let d = PyDict::new(obj.py());
        for item in obj.call_method0("items")?.try_iter()? {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item?.extract()?;
            d.set_item(k, v)?;
        }
        return to_toml(d.as_any(), path);
    }
    Err(PyTypeError::new_err(format!(
        "{} is a {}: give a bool, int, float, str, list or dict (the TOML types)",
        at(),
        type_name(obj)
    )))
}

/// A TOML value as Python (`Table` -> dict, `Array` -> list, datetimes as their text).
pub fn from_toml<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => PyFloat::new(py, *f).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(from_toml(py, x)?)?;
            }
            l.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, from_toml(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A TOML value as one line of inline TOML (the `VALUE` of a `--set KEY=VALUE`): strings
/// quoted and escaped, tables as `{ k = v, ... }`.
pub fn inline_toml(v: &toml::Value) -> String {
    match v {
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(inline_toml).collect();
            format!("[{}]", items.join(", "))
        }
        toml::Value::Table(t) => {
            if t.is_empty() {
                return "{}".to_string();
            }
            let items: Vec<String> = t
                .iter()
                .map(|(k, x)| format!("{} = {}", inline_key(k), inline_toml(x)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        toml::Value::String(text) => basic_string(text),
        other => other.to_string(),
    }
}

/// A TOML basic string on one line: quotes, backslashes and control characters escaped.
fn basic_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A key bare if it may be (`A-Z a-z 0-9 _ -`), else quoted.
fn inline_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        basic_string(k)
    }
}

/// Copies the 1-D float64 argument `obj` (`name` in messages) of `n` values into `out`.
///
/// A float64 numpy array is read in place (any strides); integer and float32 arrays, lists
/// and tuples of numbers are converted; anything else (a bool, complex, object or string
/// array, a scalar, a string) is a `TypeError`; a shape other than `(n,)` a `ValueError`.
pub fn read_vec(obj: &Bound<'_, PyAny>, name: &str, n: usize, out: &mut [f64]) -> PyResult<()> {
    debug_assert_eq!(out.len(), n);
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        // Element by element (any strides), without rust-numpy's borrow tracking: a
        // `readonly()` view takes a process-wide lock and a table entry per array, which
        // cost more than the copy (`get_owned` reads one element under the GIL).
        let len = a.len();
        if len != n {
            return Err(length_error(name, n, &format!("({len},)")));
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = a
                .get_owned([i])
                .ok_or_else(|| length_error(name, n, &format!("({len},)")))?;
        }
        return Ok(());
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let shape = a.shape().to_vec();
        let kind = a.dtype().kind();
        let dtype = a.dtype().str().map(|s| s.to_string()).unwrap_or_default();
        let shown = shape_text(&shape);
        if !matches!(kind, b'i' | b'u' | b'f') {
            let what = match kind {
                b'b' => "booleans",
                b'c' => "complex numbers",
                b'O' => "Python objects",
                b'U' | b'S' => "strings",
                _ => "not real numbers",
            };
            return Err(PyTypeError::new_err(format!(
                "{name}: expected a float64 array of {n} values (one per joint), got dtype {dtype} ({what}); convert it, e.g. np.asarray({name}, dtype=np.float64)"
            )));
        }
        if shape.len() != 1 || shape[0] != n {
            return Err(length_error(name, n, &shown));
        }
        // Integer or float32/float16: converted (exact for integers below 2^53).
        let converted = a.call_method1("astype", ("float64",))?;
        return read_vec(&converted, name, n, out);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let len = obj.len()?;
        if len != n {
            return Err(length_error(name, n, &format!("a sequence of {len}")));
        }
        for (i, (o, x)) in out.iter_mut().zip(obj.try_iter()?).enumerate() {
            let x = x?;
            if x.is_instance_of::<PyBool>() || x.is_instance_of::<PyString>() {
                return Err(PyTypeError::new_err(format!(
                    "{name}[{i}]: expected a number, got a {}",
                    type_name(&x)
                )));
            }
            *o = x.extract::<f64>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "{name}[{i}]: expected a number, got a {}",
                    type_name(&x)
                ))
            })?;
        }
        return Ok(());
    }
    Err(PyTypeError::new_err(format!(
        "{name}: expected a 1-D float64 numpy array of {n} values (one per joint), got a {}",
        type_name(obj)
    )))
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn length_error(name: &str, n: usize, got: &str) -> PyErr {
    PyValueError::new_err(format!(
        "{name}: expected shape ({n},), one value per joint, got {got}"
    ))
}

/// Writes `values` into `out` (`name` in messages), a writeable 1-D float64 numpy array of
/// as many values (any strides), in place: no allocation, and none of rust-numpy's borrow
/// tracking (a process-wide lock and table entry per array, more than the copy). Another
/// object, dtype, shape or a read-only array is a `TypeError` / `ValueError`.
#[allow(unsafe_code)]
pub fn write_vec(out: &Bound<'_, PyAny>, name: &str, values: &[f64]) -> PyResult<()> {
    let n = values.len();
    let Ok(a) = out.cast::<PyArray1<f64>>() else {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a writeable 1-D float64 numpy array of {n} values (one per joint), got a {}; make one with np.empty({n})",
            type_name(out)
        )));
    };
    let len = a.len();
    if len != n {
        return Err(length_error(name, n, &format!("({len},)")));
    }
    // SAFETY: `a` holds a reference to a live numpy array, whose object header is read here
    // under the GIL.
    let flags =
        unsafe { (*numpy::npyffi::objects::_PyArray_GET_ITEM_DATA(a.as_array_ptr())).flags };
    if flags & numpy::npyffi::NPY_ARRAY_WRITEABLE == 0 {
        return Err(PyValueError::new_err(format!(
            "{name}: the array is read-only; pass a writeable float64 array, e.g. np.empty({n})"
        )));
    }
    let data = a.data();
    let stride = a.strides()[0];
    for (i, &v) in values.iter().enumerate() {
        // SAFETY: element `i < len` of a writeable 1-D float64 array lies at `data + i *
        // stride` bytes (numpy's layout; `stride` may be negative), inside the array's
        // buffer, which the GIL keeps alive and no Python code can touch during this loop
        // (`write_unaligned`: numpy allows unaligned arrays). A concurrent Rust borrow of the
        // same array taken through rust-numpy's tracking elsewhere is not checked: the
        // contract of numpy's own C functions that write into an array.
        unsafe { data.byte_offset(i as isize * stride).write_unaligned(v) };
    }
    Ok(())
}

/// `read_vec` into a new vector.
pub fn vec_arg(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let mut v = vec![0.0; n];
    read_vec(obj, name, n, &mut v)?;
    Ok(v)
}

/// A 1-D numpy array holding a copy of `s`.
pub fn array<'py>(py: Python<'py>, s: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, s)
}

/// An `n x n` numpy array from a row-major slice.
pub fn matrix<'py>(py: Python<'py>, s: &[f64], n: usize) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, s).reshape([n, n])?.into_any())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_toml_is_one_parsable_line() {
        let mut t = toml::Table::new();
        t.insert("start".into(), toml::Value::Float(1.5));
        t.insert(
            "odd key\t".into(),
            toml::Value::String("a \"b\"\n\\ \u{1}".into()),
        );
        let v = toml::Value::Array(vec![
            toml::Value::Table(t),
            toml::Value::Integer(3),
            toml::Value::Boolean(true),
        ]);
        let text = inline_toml(&v);
        assert!(!text.contains('\n'), "{text}");
        let back: toml::Table = format!("v = {text}").parse().unwrap();
        assert_eq!(back["v"], v);
    }
}
