//! Conversions at the edge: Python values to the TOML values overrides are made of (bounded in
//! depth and size), TOML and JSON values back to Python, and the 3-vectors of poses and twists.

use omnitrack_cli::config::overrides::Override;
use omnitrack_core::nalgebra::Vector3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

use crate::ConfigError;

/// How deep an override's lists may nest (a file's deepest is 2), and how many values one may
/// hold in all (a file's longest is a few hundred): past them, an error, never a stack overflow
/// or the memory filled by an endless iterator.
const MAX_DEPTH: usize = 8;
const MAX_VALUES: usize = 100_000;
/// The longest dotted key taken (a file's longest is about 40 characters).
const MAX_KEY: usize = 200;

/// A Python value as a TOML value, for the key `key`: bool, int, float (numpy's too), str, or a
/// list, tuple or numpy array of them, at most [`MAX_DEPTH`] deep and [`MAX_VALUES`] in all.
pub(crate) fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    let mut count = 0;
    to_toml_at(v, key, 0, &mut count)
}

fn to_toml_at(v: &Bound<'_, PyAny>, key: &str, depth: usize, count: &mut usize) -> PyResult<toml::Value> {
    *count += 1;
    if *count > MAX_VALUES {
        return Err(ConfigError::new_err(format!("override `{key}`: more than {MAX_VALUES} values; a file's keys take a few")));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    // numpy scalars: an integer has __index__, a float converts
    if v.hasattr("dtype")? && v.getattr("ndim")?.extract::<usize>()? == 0 {
        return match v.extract::<i64>() {
            Ok(i) if v.getattr("dtype")?.getattr("kind")?.extract::<String>()? != "f" => Ok(toml::Value::Integer(i)),
            _ => Ok(toml::Value::Float(v.extract()?)),
        };
    }
    // sequences only (a list, a tuple, an array): an iterator may never end
    let sequence = v.is_instance_of::<PyList>() || v.is_instance_of::<pyo3::types::PyTuple>() || v.hasattr("dtype")?;
    if sequence && let Ok(items) = v.try_iter() {
        if depth >= MAX_DEPTH {
            return Err(ConfigError::new_err(format!(
                "override `{key}`: lists nested more than {MAX_DEPTH} deep (or a list that holds itself)"
            )));
        }
        let mut out = Vec::new();
        for item in items {
            out.push(to_toml_at(&item?, key, depth + 1, count)?);
        }
        return Ok(toml::Value::Array(out));
    }
    Err(ConfigError::new_err(format!(
        "override `{key}`: a {} is not a value a file can hold (give a number, a string, a bool or a list of them)",
        v.get_type().name()?
    )))
}

pub(crate) fn overrides_from(d: &Bound<'_, PyDict>) -> PyResult<Vec<Override>> {
    d.iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| ConfigError::new_err("override keys are dotted strings, e.g. \"body.mass_kg\""))?;
            if key.len() > MAX_KEY || key.split('.').count() > 16 {
                return Err(ConfigError::new_err(format!(
                    "override key of {} characters and {} parts: at most {MAX_KEY} and 16 (e.g. \"body.mass_kg\")",
                    key.len(),
                    key.split('.').count()
                )));
            }
            let value = to_toml(&v, &key)?;
            Ok(Override { key, value })
        })
        .collect()
}

/// `base` with `more` set on top (a key given again takes its new value).
pub(crate) fn merged(base: &[Override], more: Vec<Override>) -> Vec<Override> {
    let mut all = base.to_vec();
    for o in more {
        all.retain(|x| x.key != o.key);
        all.push(o);
    }
    all
}

pub(crate) fn toml_to_py<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => PyList::new(py, a.iter().map(|x| toml_to_py(py, x)).collect::<PyResult<Vec<_>>>()?)?.into_any(),
        other => other.to_string().into_pyobject(py)?.into_any(),
    })
}

pub(crate) fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value as J;
    Ok(match v {
        J::Null => py.None().into_bound(py),
        J::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        J::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if !n.is_f64() => i.into_pyobject(py)?.into_any(),
            (_, Some(f)) => f.into_pyobject(py)?.into_any(),
            _ => py.None().into_bound(py),
        },
        J::String(s) => s.into_pyobject(py)?.into_any(),
        J::Array(a) => PyList::new(py, a.iter().map(|x| json_to_py(py, x)).collect::<PyResult<Vec<_>>>()?)?.into_any(),
        J::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

pub(crate) fn vec3(v: Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(crate) fn vec3_from(v: Option<Vec<f64>>, what: &str) -> PyResult<Option<Vector3<f64>>> {
    match v {
        None => Ok(None),
        Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => Ok(Some(Vector3::new(v[0], v[1], v[2]))),
        Some(v) => Err(PyValueError::new_err(format!("{what}: three finite numbers expected, got {v:?}"))),
    }
}
