//! Conversions between Python values and the simulator's: overrides, errors, images.

use crate::errors::{InputError, ScenarioError, SimulationError};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sim::scenario::{Origin, Override};
use sim::SimError;
use toml_edit::Value;

pub use sim::error_chain as chain;

/// A scenario error as `ScenarioError` with `file`, `line`, `column`, `key`, `override`.
pub fn scenario_err(py: Python<'_>, e: &sim::scenario::ScenarioError) -> PyErr {
    use sim::scenario::ScenarioError as E;
    let (mut file, mut line, mut column, mut key, mut over) = (None, None, None, None, None);
    match e {
        E::Io { path, .. } => file = Some(path.display().to_string()),
        E::Syntax {
            path,
            line: l,
            column: c,
            ..
        } => {
            file = Some(path.display().to_string());
            line = Some(*l);
            column = Some(*c);
        }
        E::Invalid { origin, key: k, .. } => {
            key = Some(k.clone());
            match origin {
                Origin::File { path, line: l } => {
                    file = Some(path.display().to_string());
                    line = *l;
                }
                Origin::Override { text } => over = Some(text.clone()),
            }
        }
        E::BadOverride { text, .. } => over = Some(text.clone()),
    }
    let err = ScenarioError::new_err(chain(e));
    let v = err.value(py);
    let set = || -> PyResult<()> {
        v.setattr("file", file)?;
        v.setattr("line", line)?;
        v.setattr("column", column)?;
        v.setattr("key", key)?;
        v.setattr("override", over)?;
        Ok(())
    };
    match set() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// A simulator error as the Python exception of its kind.
pub fn sim_err(py: Python<'_>, e: SimError) -> PyErr {
    match e {
        SimError::Scenario(s) => scenario_err(py, &s),
        e if e.is_input_error() => InputError::new_err(chain(&e)),
        e => SimulationError::new_err(chain(&e)),
    }
}

/// A Python value as a TOML value (what a `--set` value is parsed into).
pub fn py_to_toml(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::from(obj.extract::<bool>()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(Value::from(obj.extract::<i64>()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::from(obj.extract::<f64>()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::from(obj.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml_edit::InlineTable::new();
        for (k, v) in d.iter() {
            t.insert(k.extract::<String>()?.as_str(), py_to_toml(&v)?);
        }
        return Ok(Value::InlineTable(t));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut a = toml_edit::Array::new();
        for item in obj.try_iter()? {
            a.push(py_to_toml(&item?)?);
        }
        return Ok(Value::Array(a));
    }
    // os.PathLike
    if obj.hasattr("__fspath__")? {
        return Ok(Value::from(
            obj.call_method0("__fspath__")?.extract::<String>()?,
        ));
    }
    // numpy scalars and arrays, other numbers
    if obj.hasattr("tolist")? {
        return py_to_toml(&obj.call_method0("tolist")?);
    }
    if let Ok(f) = obj.extract::<f64>() {
        return Ok(Value::from(f));
    }
    Err(InputError::new_err(format!(
        "cannot use {} as a scenario value (give a bool, int, float, str, list or dict)",
        obj.repr()?
    )))
}

/// Overrides from a dict `{dotted.key: value}` or a list of `"key=value"` texts (parsed as
/// the CLI's `--set`).
pub fn overrides_from(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Override>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    if set.is_none() {
        return Ok(Vec::new());
    }
    let py = set.py();
    let mut out = Vec::new();
    if let Ok(d) = set.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                InputError::new_err(format!(
                    "set: key {} is not a str",
                    k.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
            out.push(Override::new(key.trim(), py_to_toml(&v)?));
        }
        return Ok(out);
    }
    if set.is_instance_of::<PyString>() {
        return Err(InputError::new_err(
            "set: give a dict {\"dotted.key\": value} or a list of \"key=value\" texts",
        ));
    }
    for item in set.try_iter()? {
        let item = item?;
        let text: String = item.extract().map_err(|_| {
            InputError::new_err(
                "set: give a dict {\"dotted.key\": value} or a list of \"key=value\" texts",
            )
        })?;
        out.push(text.parse::<Override>().map_err(|e| scenario_err(py, &e))?);
    }
    Ok(out)
}

/// An RGB image as an (H, W, 3) uint8 array.
pub fn gray_or_rgb<'py>(py: Python<'py>, img: &image::RgbImage) -> PyResult<Bound<'py, PyAny>> {
    let (w, h) = img.dimensions();
    let flat = PyArray1::from_vec(py, img.as_raw().clone());
    Ok(flat.reshape([h as usize, w as usize, 3])?.into_any())
}
