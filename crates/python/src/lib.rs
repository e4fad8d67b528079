//! fe2dem as a Python module: the library crates bound with pyo3.
//!
//! Nothing here computes physics: a [`cell::Cell`] is a `dem::Rve` with
//! its `Stepper`, the lab tests are `dem::labtest` with the options of
//! `fe2dem rve test` (built by the library's own checks), and a run is
//! `fe2dem::run::run_case_with`. Arrays handed to Python are copies;
//! arrays passed in are checked for shape, dtype and finite values
//! (`convert.rs`), so bad input is a `ValueError` naming the argument.

mod case;
mod cell;
mod convert;
mod errors;
mod lab;
mod run;

use pyo3::prelude::*;

/// fe2dem: hierarchical multiscale FEM×DEM for cemented granular rock.
///
/// - ``Cell``: one periodic DEM cell (load, prepare, deform, step, measure).
/// - ``isotropic``, ``biaxial``: the single-cell lab tests of
///   ``fe2dem rve test`` on a ``Cell``, returning dicts of numpy arrays;
///   ``envelope``: ``fe2dem rve envelope`` (biaxial tests at several σ3
///   and the fitted yield envelope).
/// - ``Case``, ``run``, ``Run``: the coupled run of ``fe2dem run`` and its
///   output folder.
///
/// Units are SI; stresses are compression positive; x is lateral, y axial.
#[pymodule]
#[pyo3(name = "fe2dem")]
fn fe2dem_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add("CaseError", py.get_type::<errors::CaseError>())?;
    m.add_class::<cell::Cell>()?;
    m.add_class::<case::Case>()?;
    m.add_class::<run::Run>()?;
    m.add_function(wrap_pyfunction!(lab::isotropic, m)?)?;
    m.add_function(wrap_pyfunction!(lab::biaxial, m)?)?;
    m.add_function(wrap_pyfunction!(lab::envelope, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add("CURVE_COLUMNS", lab::curve_columns())?;
    Ok(())
}
