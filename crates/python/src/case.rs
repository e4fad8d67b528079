//! `fe2dem.Case`: a case file (`fe2dem::case::Case`), read from TOML or
//! made from a dict, checked by the same validation as `fe2dem run`.

use crate::errors::{CaseError, case_err};
use fe2dem_lib::case::Case as LibCase;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::{Path, PathBuf};

/// The source name of a case made from a dict, in messages.
const DICT_SOURCE: &str = "case dict";

/// A validated case: what ``fe2dem run`` reads from a case file.
///
/// ``Case.from_toml(path)`` reads a file (relative packing paths are
/// resolved against its folder); ``Case(table)`` takes a dict of the same
/// tables (``{"specimen": {...}, "loading": {...}, "cell": {...}, …}``;
/// relative paths against ``base_dir``, default the current folder).
/// A key that is unknown, of the wrong type or out of range raises
/// ``CaseError`` (a ``ValueError``) with the CLI's message and the
/// attributes ``key`` and ``line`` (None for a dict).
#[pyclass(module = "fe2dem", frozen)]
pub struct Case {
    pub case: LibCase,
    /// Where relative packing paths are resolved.
    pub base_dir: PathBuf,
    /// The file (or "case dict"), for messages.
    pub source: String,
}

/// A Python value as TOML; `key` names it in errors.
fn to_toml(py: Python<'_>, key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let err = |what: String| -> PyErr {
        let e = CaseError::new_err(format!("{DICT_SOURCE}: key `{key}`: {what}"));
        let _ = e.value(py).setattr("key", key);
        let _ = e.value(py).setattr("line", py.None());
        e
    };
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| err("an integer out of the 64-bit range".into()));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(to_table(py, key, d)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (k, x) in v.try_iter()?.enumerate() {
            a.push(to_toml(py, &format!("{key}[{k}]"), &x?)?);
        }
        return Ok(toml::Value::Array(a));
    }
    // numpy scalars and arrays: their Python equivalents.
    if v.hasattr("tolist")? && v.hasattr("dtype")? {
        let kind: String = v.getattr("dtype")?.getattr("kind")?.extract()?;
        if matches!(kind.as_str(), "f" | "i" | "u" | "b") {
            return to_toml(py, key, &v.call_method0("tolist")?);
        }
    }
    Err(err(format!(
        "a value of type {} has no TOML form (numbers, strings, booleans, lists and dicts)",
        v.get_type().name()?
    )))
}

fn to_table(py: Python<'_>, prefix: &str, d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let Ok(k) = k.extract::<String>() else {
            return Err(CaseError::new_err(format!(
                "{DICT_SOURCE}: the keys of {} must be strings, found {}",
                if prefix.is_empty() {
                    "the case"
                } else {
                    prefix
                },
                k.repr()?
            )));
        };
        let full = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if v.is_none() {
            continue;
        }
        t.insert(k, to_toml(py, &full, &v)?);
    }
    Ok(t)
}

impl Case {
    /// Read a case file; relative paths are resolved against its folder.
    pub fn read(py: Python<'_>, path: &Path) -> PyResult<Case> {
        let source = path.display().to_string();
        let case = LibCase::load(path).map_err(|e| case_err(py, e, &source, true))?;
        Ok(Case {
            case,
            base_dir: path.parent().map(PathBuf::from).unwrap_or_default(),
            source,
        })
    }
}

#[pymethods]
impl Case {
    /// A case from a dict of tables (keys as in a case file; None values
    /// are left out, as absent keys). ``base_dir``: the folder relative
    /// packing paths are resolved against (default: the current folder).
    #[new]
    #[pyo3(signature = (table, base_dir = None))]
    fn new(py: Python<'_>, table: &Bound<'_, PyDict>, base_dir: Option<PathBuf>) -> PyResult<Case> {
        let t = to_table(py, "", table)?;
        let text =
            toml::to_string(&t).map_err(|e| CaseError::new_err(format!("{DICT_SOURCE}: {e}")))?;
        let case = LibCase::parse(&text, DICT_SOURCE, "case")
            .map_err(|e| case_err(py, e, DICT_SOURCE, false))?;
        Ok(Case {
            case,
            base_dir: base_dir.unwrap_or_default(),
            source: DICT_SOURCE.to_string(),
        })
    }

    /// Read and check a case file (TOML), as ``fe2dem run CASE.toml``.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> PyResult<Case> {
        Case::read(py, &path)
    }

    /// The case's name (default output folder ``runs/<name>``).
    #[getter]
    fn name(&self) -> &str {
        &self.case.name
    }

    /// Number of load steps.
    #[getter]
    fn steps(&self) -> usize {
        self.case.steps()
    }

    /// The file the case was read from ("case dict" for a dict).
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// The case as TOML with every default resolved (what a run writes
    /// to ``case.toml``, less the code version).
    fn to_toml(&self) -> String {
        self.case.to_toml()
    }

    fn __repr__(&self) -> String {
        format!(
            "<fe2dem.Case `{}` from {}: {}x{} mesh, {} load steps>",
            self.case.name,
            self.source,
            self.case.specimen.nx,
            self.case.specimen.ny,
            self.case.steps()
        )
    }
}
