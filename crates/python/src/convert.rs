//! Values across the boundary. In: any array-like of real numbers
//! (float or integer dtype; not bool, complex, object or strings) with the
//! expected shape and finite values, else a `ValueError` naming the
//! argument. Out: new numpy arrays (copies of the Rust data) and JSON
//! values as Python objects.

use crate::errors::arg_err;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A real array of `shape` (None: any length on that axis) from `obj`,
/// flattened in row-major order, every value finite.
pub fn real_array(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: &[Option<usize>],
) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| arg_err(name, format!("not an array of numbers ({e})")))?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(arg_err(
            name,
            format!(
                "dtype {} is not a real number type (float or integer expected)",
                dtype.str()?
            ),
        ));
    }
    let got: Vec<usize> = arr.getattr("shape")?.extract()?;
    let fits = got.len() == shape.len()
        && got
            .iter()
            .zip(shape)
            .all(|(g, s)| s.is_none_or(|s| s == *g));
    if !fits {
        let want: Vec<String> = shape
            .iter()
            .map(|s| s.map_or("n".to_string(), |v| v.to_string()))
            .collect();
        return Err(arg_err(
            name,
            format!("expected shape ({}), found {:?}", want.join(", "), got),
        ));
    }
    let flat: Vec<f64> = arr
        .call_method1("astype", ("float64",))?
        .call_method0("ravel")?
        .call_method0("tolist")?
        .extract()?;
    if let Some(k) = flat.iter().position(|v| !v.is_finite()) {
        return Err(arg_err(
            name,
            format!(
                "element {k} (row-major) is {}, not a finite number",
                flat[k]
            ),
        ));
    }
    Ok((got, flat))
}

/// A finite real number.
pub fn finite(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(arg_err(name, format!("{v} is not a finite number")))
    }
}

/// A 2×2 matrix from an array-like.
pub fn matrix2(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<nalgebra::Matrix2<f64>> {
    let (_, v) = real_array(py, name, obj, &[Some(2), Some(2)])?;
    Ok(nalgebra::Matrix2::new(v[0], v[1], v[2], v[3]))
}

/// A 2×2 numpy array of a matrix.
pub fn mat2_out<'py>(py: Python<'py>, m: &nalgebra::Matrix2<f64>) -> Bound<'py, PyArray2<f64>> {
    rows_out(py, &[[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]])
}

/// A 4×4 numpy array of a matrix.
pub fn mat4_out<'py>(py: Python<'py>, m: &nalgebra::Matrix4<f64>) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<[f64; 4]> = (0..4)
        .map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)], m[(i, 3)]])
        .collect();
    rows_out(py, &rows)
}

/// An n×C numpy array (a copy) of rows.
pub fn rows_out<'py, T: numpy::Element + Copy, const C: usize>(
    py: Python<'py>,
    rows: &[[T; C]],
) -> Bound<'py, PyArray2<T>> {
    let flat: Vec<T> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat)
        .reshape([rows.len(), C])
        .expect("n·C elements reshape to n×C")
}

/// A 1-D numpy array (a copy).
pub fn vec_out<'py, T: numpy::Element + Copy>(py: Python<'py>, v: &[T]) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_slice(py, v)
}

/// A JSON value as Python objects (dict, list, int, float, str, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value as J;
    Ok(match v {
        J::Null => py.None().into_bound(py),
        J::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        J::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        J::String(s) => s.into_pyobject(py)?.into_any(),
        J::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        J::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A numeric CSV table (`fe2dem::output::csv::Table`) as a dict of 1-D
/// arrays, one per column in file order: float64, except the integer
/// index columns `step`, `g` and `element` (int64).
pub fn table_to_py<'py>(
    py: Python<'py>,
    t: &fe2dem_lib::output::csv::Table,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (c, name) in t.header.iter().enumerate() {
        let col: Vec<f64> = t.rows.iter().map(|r| r[c]).collect();
        if matches!(name.as_str(), "step" | "g" | "element") && col.iter().all(|v| v.fract() == 0.0)
        {
            let ints: Vec<i64> = col.iter().map(|v| *v as i64).collect();
            d.set_item(name, vec_out(py, &ints))?;
        } else {
            d.set_item(name, vec_out(py, &col))?;
        }
    }
    Ok(d)
}
