//! `fe2dem.isotropic`, `fe2dem.biaxial`, `fe2dem.envelope`: `dem::labtest`
//! on a `Cell`, with the options, defaults and checks of `fe2dem rve test
//! isotropic|biaxial` and `fe2dem rve envelope` (the library's
//! `iso_options` / `biax_options` / `envelope_options` build them, and
//! `envelope_data` runs the envelope).

use crate::cell::Cell;
use crate::convert::{self, finite, vec_out};
use crate::errors::{InputError, to_py};
use dem::labtest;
use fe2dem_lib::commands::lab::{self as cli, BiaxArgs, EnvelopeArgs, IsoArgs, PackingArgs};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The columns of `curve.csv`, in order.
pub fn curve_columns() -> Vec<&'static str> {
    fe2dem_lib::output::curve::CURVE_HEADER.split(',').collect()
}

/// The packing and output folder of the CLI's arguments: unused here (the
/// cell is given), only there to build the arguments.
fn no_packing() -> PackingArgs {
    PackingArgs {
        packing: PathBuf::new(),
        material: None,
    }
}

/// Curve rows as a dict of arrays, one per `curve.csv` column (float64;
/// the counts int64).
fn rows_dict<'py>(py: Python<'py>, rows: &[labtest::Row]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    macro_rules! f {
        ($($name:ident),*) => {$(
            d.set_item(stringify!($name), vec_out(py, &rows.iter().map(|r| r.$name).collect::<Vec<f64>>()))?;
        )*};
    }
    macro_rules! i {
        ($($name:ident),*) => {$(
            d.set_item(stringify!($name), vec_out(py, &rows.iter().map(|r| r.$name as i64).collect::<Vec<i64>>()))?;
        )*};
    }
    f!(eps1, sigma1, sigma3, p, q, porosity);
    i!(debonded);
    f!(eps3, eps_v, sigma_xy);
    i!(debonded_tension, debonded_shear, contacts, bonds);
    f!(unbalanced);
    debug_assert_eq!(d.len(), curve_columns().len());
    Ok(d)
}

/// Isotropic compression of ``cell`` to ``p_max`` (Pa) in ``increments``
/// equal pressure increments, each converged by the servo, as ``fe2dem
/// rve test isotropic`` (same parameters and defaults). The cell is left
/// at the end state (pass ``cell.copy()`` to keep it).
///
/// Returns a dict: one numpy array per ``curve.csv`` column
/// (``CURVE_COLUMNS``), and ``"p_star"``, the knee P* (Pa) by the offset
/// rule, or None. ``pandas.DataFrame(result)`` takes it as it is (the
/// scalar is broadcast). A servo failure raises ``InputError`` with the
/// rows so far in its ``curve`` attribute.
#[pyfunction]
#[pyo3(signature = (cell, p_max, *, increments = 50, tol_unbalanced = 1e-2, tol_stress = 1e-3, max_rate = 1.0, max_steps = 2_000_000, knee_offset = 0.005))]
#[allow(clippy::too_many_arguments)]
pub fn isotropic<'py>(
    py: Python<'py>,
    mut cell: PyRefMut<'_, Cell>,
    p_max: f64,
    increments: usize,
    tol_unbalanced: f64,
    tol_stress: f64,
    max_rate: f64,
    max_steps: u64,
    knee_offset: f64,
) -> PyResult<Bound<'py, PyDict>> {
    finite("knee_offset", knee_offset)?;
    let a = IsoArgs {
        packing: no_packing(),
        p_max,
        out: PathBuf::new(),
        increments,
        tol_unbalanced,
        tol_stress,
        max_rate,
        max_steps,
        knee_offset,
    };
    let o = cli::iso_options(&a).map_err(to_py)?;
    let rve = &mut cell.rve;
    let res = py.detach(|| labtest::isotropic(rve, &o, &mut |_| {}));
    let d = rows_dict(py, &res.rows)?;
    if let Some(e) = res.failure {
        let err = InputError::new_err(format!(
            "the isotropic test stopped before {:.4e} Pa ({} rows): {e}",
            p_max,
            res.rows.len()
        ));
        let _ = err.value(py).setattr("curve", d);
        return Err(err);
    }
    d.set_item("p_star", res.p_star)?;
    Ok(d)
}

/// A hydrostatic (p, porosity) curve: a ``curve.csv`` path or an n×2 array.
fn hydrostatic_curve(py: Python<'_>, h: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64)>> {
    if let Ok(path) = h.extract::<PathBuf>() {
        return cli::read_hydrostatic(&path).map_err(to_py);
    }
    let (shape, v) = convert::real_array(py, "hydrostatic", h, &[None, Some(2)])?;
    if shape[0] < 2 {
        return Err(crate::errors::arg_err(
            "hydrostatic",
            "needs at least 2 (p, porosity) rows",
        ));
    }
    Ok(v.chunks(2).map(|r| (r[0], r[1])).collect())
}

/// A drained (``lateral="servo"``, σ3 held at ``sigma3`` Pa after an
/// isotropic consolidation to it) or fixed-lateral (``lateral="fixed"``)
/// biaxial test of ``cell`` to ``axial_strain``, as ``fe2dem rve test
/// biaxial`` (same parameters and defaults; ``consolidate=False`` is its
/// ``--no-consolidate``). ``hydrostatic``: the (p, porosity) curve of the
/// same cell (a ``curve.csv`` path or an n×2 array) that C* is measured
/// against. The cell is left at the end state.
///
/// Returns a dict: one numpy array per ``curve.csv`` column, and scalars
/// ``"c_star"`` (the row index of C*, or None), ``"sigma3_error"``
/// (largest |σ_xx − σ3|/σ3) and ``"steps"`` (DEM steps of the shearing).
#[pyfunction]
#[pyo3(signature = (cell, sigma3 = None, *, axial_strain, rate = 1.0, lateral = None, record_every = 1e-4, hydrostatic = None, threshold = 0.1, abs_threshold = 2e-4, rel_tol = 0.25, abs_tol = 5e-4, tol_unbalanced = 1e-3, max_rate = 1.0, consolidate = true))]
#[allow(clippy::too_many_arguments)]
pub fn biaxial<'py>(
    py: Python<'py>,
    mut cell: PyRefMut<'_, Cell>,
    sigma3: Option<f64>,
    axial_strain: f64,
    rate: f64,
    lateral: Option<String>,
    record_every: f64,
    hydrostatic: Option<&Bound<'_, PyAny>>,
    threshold: f64,
    abs_threshold: f64,
    rel_tol: f64,
    abs_tol: f64,
    tol_unbalanced: f64,
    max_rate: f64,
    consolidate: bool,
) -> PyResult<Bound<'py, PyDict>> {
    finite("threshold", threshold)?;
    finite("abs_threshold", abs_threshold)?;
    let a = BiaxArgs {
        packing: no_packing(),
        sigma3,
        axial_strain,
        rate,
        lateral,
        out: PathBuf::new(),
        record_every,
        hydrostatic: None,
        threshold,
        abs_threshold,
        rel_tol,
        abs_tol,
        tol_unbalanced,
        max_rate,
        no_consolidate: !consolidate,
    };
    let o = cli::biax_options(&a).map_err(to_py)?;
    let hydro = hydrostatic.map(|h| hydrostatic_curve(py, h)).transpose()?;
    if let (Some(h), labtest::Lateral::Servo(s3)) = (&hydro, o.lateral) {
        cli::check_reference_start(h, s3).map_err(to_py)?;
    }
    let tag = match o.lateral {
        labtest::Lateral::Servo(s) => format!("sigma3 {s:.3e}: "),
        labtest::Lateral::Fixed => String::new(),
    };
    let rve = &mut cell.rve;
    let res = py
        .detach(|| labtest::biaxial(rve, &o, hydro.as_deref(), &mut |_| {}))
        .map_err(|e| InputError::new_err(format!("{tag}{e}")))?;
    biaxial_dict(py, &res)
}

/// A biaxial result as `fe2dem.biaxial` returns it.
fn biaxial_dict<'py>(py: Python<'py>, res: &labtest::BiaxResult) -> PyResult<Bound<'py, PyDict>> {
    let d = rows_dict(py, &res.rows)?;
    d.set_item("c_star", res.yield_index)?;
    d.set_item("sigma3_error", res.sigma3_error)?;
    d.set_item("steps", res.steps)?;
    Ok(d)
}

/// Biaxial tests of copies of ``cell`` at each confining pressure of
/// ``sigma3`` (Pa) to ``axial_strain``, run in parallel on ``threads``
/// threads (default all cores), their yield points C* and the fitted
/// yield envelope, as ``fe2dem rve envelope`` (same parameters and
/// defaults; no files are written). ``hydrostatic``: the (p, porosity)
/// curve of the same cell, starting at or below the lowest σ3 (a
/// ``curve.csv`` path or an n×2 array); without it the envelope runs one
/// (a copy of the cell brought to the lowest σ3, then compressed
/// isotropically to ``reference_p_max``). ``fit``: ``"linear"``,
/// ``"bilinear"`` (two lines, P* from the high-p one) or ``"auto"``
/// (bilinear with a rising and a falling line and at least 5 points). The
/// cell is left as it is.
///
/// Returns a dict: arrays ``"sigma3"``, and ``"p"``, ``"q"``, ``"eps1"``,
/// ``"porosity_change"``, ``"debonded"`` of each test's C* (float64, NaN
/// where a test found none: the rows of ``envelope.csv``); ``"fit"``
/// (``"linear"`` or ``"bilinear"``) and ``"p_star"`` (Pa), or both None
/// with the reason in ``"fit_error"`` when there are too few C* points
/// (where the command line stops with that error); ``"linear"`` (``(a,
/// b)`` of q = a + b·p, or None), ``"bilinear"`` (``(a1, b1, a2, b2,
/// p_meet)``, low-p then high-p line, or None); ``"tests"``, a list of
/// dicts as ``biaxial`` returns, one per σ3; ``"hydrostatic"``, the
/// reference: the curve columns and ``"p_star"`` of the one run, or
/// ``"p"`` and ``"porosity"`` of the one given.
#[pyfunction]
#[pyo3(signature = (cell, sigma3, *, axial_strain = 0.05, rate = 1.0, hydrostatic = None, reference_p_max = 40e6, rel_tol = 0.25, abs_tol = 5e-4, fit = "auto", threshold = 0.1, abs_threshold = 2e-4, threads = None))]
#[allow(clippy::too_many_arguments)]
pub fn envelope<'py>(
    py: Python<'py>,
    cell: PyRef<'_, Cell>,
    sigma3: &Bound<'_, PyAny>,
    axial_strain: f64,
    rate: f64,
    hydrostatic: Option<&Bound<'_, PyAny>>,
    reference_p_max: f64,
    rel_tol: f64,
    abs_tol: f64,
    fit: &str,
    threshold: f64,
    abs_threshold: f64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    finite("threshold", threshold)?;
    finite("abs_threshold", abs_threshold)?;
    if threads == Some(0) {
        return Err(crate::errors::arg_err("threads", "must be at least 1"));
    }
    let (_, sigma3) = convert::real_array(py, "sigma3", sigma3, &[None])?;
    let a = EnvelopeArgs {
        packing: no_packing(),
        sigma3,
        out: PathBuf::new(),
        axial_strain,
        rate,
        hydrostatic: None,
        reference_p_max,
        rel_tol,
        abs_tol,
        fit: fit.to_string(),
        threshold,
        abs_threshold,
        threads,
    };
    let hydro = hydrostatic.map(|h| hydrostatic_curve(py, h)).transpose()?;
    let o = cli::envelope_options(&a, hydro).map_err(to_py)?;
    let rve = &cell.rve;
    let res = py
        .detach(|| cli::envelope_data(rve, &o, &|_| Ok(())))
        .map_err(to_py)?;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&cli::CStar) -> f64| -> Vec<f64> {
        res.tests
            .iter()
            .map(|t| t.c_star.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    d.set_item("sigma3", vec_out(py, &o.sigma3))?;
    d.set_item("p", vec_out(py, &col(&|c| c.p)))?;
    d.set_item("q", vec_out(py, &col(&|c| c.q)))?;
    d.set_item("eps1", vec_out(py, &col(&|c| c.eps1)))?;
    d.set_item("porosity_change", vec_out(py, &col(&|c| c.porosity_change)))?;
    d.set_item("debonded", vec_out(py, &col(&|c| c.debonded as f64)))?;
    match &res.fit {
        Ok(f) => {
            d.set_item("fit", if f.bilinear { "bilinear" } else { "linear" })?;
            d.set_item("p_star", f.p_star)?;
            d.set_item("fit_error", py.None())?;
        }
        Err(e) => {
            d.set_item("fit", py.None())?;
            d.set_item("p_star", py.None())?;
            d.set_item("fit_error", e)?;
        }
    }
    d.set_item("linear", res.linear.map(|l| (l.a, l.b)))?;
    d.set_item(
        "bilinear",
        res.two_lines.map(|(l1, l2, m)| (l1.a, l1.b, l2.a, l2.b, m)),
    )?;
    let tests = res
        .tests
        .iter()
        .map(|t| biaxial_dict(py, &t.result))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("tests", tests)?;
    let h = match &res.hydrostatic_run {
        Some(run) => {
            let h = rows_dict(py, &run.rows)?;
            h.set_item("p_star", run.p_star)?;
            h
        }
        None => {
            let h = PyDict::new(py);
            let p: Vec<f64> = res.hydrostatic.iter().map(|r| r.0).collect();
            let n: Vec<f64> = res.hydrostatic.iter().map(|r| r.1).collect();
            h.set_item("p", vec_out(py, &p))?;
            h.set_item("porosity", vec_out(py, &n))?;
            h
        }
    };
    d.set_item("hydrostatic", h)?;
    Ok(d)
}
