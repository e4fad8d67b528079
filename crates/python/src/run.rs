//! `fe2dem.run` and `fe2dem.Run`: the coupled run of `fe2dem run`
//! (`fe2dem::run::run_case_with`) and its output folder.
//!
//! The run steps on its own thread with the GIL released; the calling
//! thread waits for its load steps and checks for Ctrl-C every 0.1 s.
//! After each load step the run waits while the calling thread runs the
//! progress callback, then goes on or stops: Ctrl-C stops it after the
//! load step in progress, an exception in the callback after the step it
//! was called for; that step's outputs and a checkpoint of it are
//! written, then the exception is raised. `fe2dem.run(case, out=..., resume=True)` (or
//! `fe2dem run CASE --out ... --resume`) continues it.

use crate::case::Case;
use crate::convert::table_to_py;
use crate::errors::to_py;
use fe2dem_lib::output::csv::Table;
use fe2dem_lib::run::{RunOptions, folder_name, run_case_with};
use multiscale::StepRow;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

/// What the progress callback gets after a load step.
fn step_dict<'py>(py: Python<'py>, r: &StepRow, total: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", r.step)?;
    d.set_item("total", total)?;
    d.set_item("eps1", r.eps1)?;
    d.set_item("eps3", r.eps3)?;
    d.set_item("eps_v", r.eps_v)?;
    d.set_item("sigma1", r.sigma1)?;
    d.set_item("sigma3", r.sigma3)?;
    d.set_item("q", r.q)?;
    d.set_item("porosity", r.mean_porosity)?;
    d.set_item("debonded_step", r.debond_step.total())?;
    d.set_item("debonded_total", r.debond_total.total())?;
    d.set_item("newton_iterations", r.newton_iterations)?;
    d.set_item("cuts", r.cuts)?;
    d.set_item("unconverged", r.unconverged)?;
    d.set_item("force_ratio", r.force_ratio)?;
    d.set_item("cell_evaluations", r.cell_evaluations)?;
    d.set_item("dem_steps", r.dem_steps)?;
    d.set_item("holds", r.holds)?;
    Ok(d)
}

/// Run ``case`` (a ``Case``, or the path of a case file) as ``fe2dem run``:
/// the same outputs in ``out`` (default ``runs/<name>``), byte for byte.
///
/// - ``threads``: worker threads (default all cores; results are the same
///   for any number);
/// - ``resume``: continue from ``out/checkpoint.bin``;
/// - ``overwrite``: clear ``out`` first if it holds an earlier fe2dem run;
/// - ``force``: run past the work limit (never past the memory limit);
/// - ``stop_after``: stop after this many load steps of this call;
/// - ``progress``: called after every load step with a dict (``step``,
///   ``total``, ``eps1``, ``q``, ``sigma1``, ``sigma3``, ``porosity``,
///   ``newton_iterations``, ``debonded_step``, …) on the calling thread.
///
/// The GIL is released while the run works. Ctrl-C, or an exception raised
/// by ``progress``, stops the run after the load step in progress, with
/// that step's outputs and checkpoint written, and is then raised.
/// Returns the ``Run`` of ``out``.
#[pyfunction]
#[pyo3(signature = (case, out = None, *, threads = None, resume = false, progress = None, overwrite = false, force = false, stop_after = None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    case: &Bound<'_, PyAny>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    resume: bool,
    progress: Option<Py<PyAny>>,
    overwrite: bool,
    force: bool,
    stop_after: Option<usize>,
) -> PyResult<Run> {
    let (lib_case, base_dir, source) = if let Ok(c) = case.cast::<Case>() {
        let c = c.get();
        (c.case.clone(), c.base_dir.clone(), c.source.clone())
    } else if let Ok(p) = case.extract::<PathBuf>() {
        let c = Case::read(py, &p)?;
        (c.case, c.base_dir, c.source)
    } else {
        return Err(PyValueError::new_err(
            "case: expected a fe2dem.Case or the path of a case file",
        ));
    };
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads: must be at least 1"));
    }
    if let Some(cb) = &progress
        && !cb.bind(py).is_callable()
    {
        return Err(PyValueError::new_err("progress: not callable"));
    }
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(folder_name(&lib_case.name)));
    let opts = RunOptions {
        out: out.clone(),
        threads,
        resume,
        base_dir,
        max_steps_this_call: stop_after,
        overwrite,
        force,
        case_source: source,
    };
    // After each load step the run thread sends its row and waits for the
    // answer: go on, or stop (Ctrl-C, or the callback raised for this step).
    let (tx, rx) = mpsc::channel::<(StepRow, usize)>();
    let (ack_tx, ack_rx) = mpsc::channel::<bool>();
    let worker = {
        std::thread::Builder::new()
            .name("fe2dem-run".into())
            .spawn(move || {
                let mut after = move |row: &StepRow, total: usize| {
                    tx.send((*row, total)).is_ok() && ack_rx.recv().unwrap_or(false)
                };
                run_case_with(lib_case, &opts, &mut after)
            })
            .map_err(|e| PyRuntimeError::new_err(format!("starting the run thread: {e}")))?
    };
    // A Receiver is not Sync; the waits below borrow it from another scope.
    let rx = std::sync::Mutex::new(rx);
    // The exception to raise once the run has stopped (Ctrl-C, callback).
    let mut pending: Option<PyErr> = None;
    loop {
        let next = py.detach(|| {
            let rx = rx.lock().unwrap_or_else(|e| e.into_inner());
            rx.recv_timeout(Duration::from_millis(100))
        });
        match next {
            Ok((row, total)) => {
                if pending.is_none()
                    && let Some(cb) = &progress
                {
                    let r = step_dict(py, &row, total).and_then(|d| cb.call1(py, (d,)));
                    if let Err(e) = r {
                        pending = Some(e);
                    }
                }
                if pending.is_none()
                    && let Err(e) = py.check_signals()
                {
                    pending = Some(e);
                }
                let _ = ack_tx.send(pending.is_none());
                continue;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if pending.is_none()
            && let Err(e) = py.check_signals()
        {
            pending = Some(e);
        }
    }
    let result = py.detach(|| worker.join());
    let summary = match result {
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            return Err(PyRuntimeError::new_err(format!("the run panicked: {what}")));
        }
        Ok(r) => r,
    };
    if let Some(e) = pending {
        return Err(e);
    }
    let summary = summary.map_err(to_py)?;
    Ok(Run {
        out,
        wall_seconds: Some(summary.wall_seconds),
    })
}

/// The output folder of a run: ``global.csv``, the Gauss-point tables,
/// histories and the report. ``Run(path)`` opens an existing folder.
/// Tables are read from the files at each call, as dicts of 1-D numpy
/// arrays (float64; ``step``, ``g`` and ``element`` int64), one per
/// column in file order: ``pandas.DataFrame(run.global_table())``.
#[pyclass(module = "fe2dem", frozen)]
pub struct Run {
    out: PathBuf,
    wall_seconds: Option<f64>,
}

impl Run {
    fn table<'py>(&self, py: Python<'py>, rel: &Path, what: &str) -> PyResult<Bound<'py, PyDict>> {
        let p = self.out.join(rel);
        if !p.is_file() {
            return Err(PyValueError::new_err(format!(
                "{what}: no file {}",
                p.display()
            )));
        }
        let t = py.detach(|| Table::read(&p)).map_err(to_py)?;
        table_to_py(py, &t)
    }

    /// The N of the files `dir/prefix{N}.csv`, sorted.
    fn numbers(&self, dir: &str, prefix: &str) -> Vec<usize> {
        let mut v: Vec<usize> = std::fs::read_dir(self.out.join(dir))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                name.strip_prefix(prefix)?
                    .strip_suffix(".csv")?
                    .parse()
                    .ok()
            })
            .collect();
        v.sort_unstable();
        v
    }
}

#[pymethods]
impl Run {
    /// Open the run folder ``out`` (written by ``fe2dem run`` or ``fe2dem.run``).
    #[new]
    fn new(out: PathBuf) -> PyResult<Run> {
        if !out.is_dir() {
            return Err(PyValueError::new_err(format!(
                "out: {} is not a folder",
                out.display()
            )));
        }
        Ok(Run {
            out,
            wall_seconds: None,
        })
    }

    /// The output folder.
    #[getter]
    fn out(&self) -> PathBuf {
        self.out.clone()
    }

    /// Wall time of the load steps of the call that returned this Run (s;
    /// None for a folder opened with ``Run(path)``).
    #[getter]
    fn wall_seconds(&self) -> Option<f64> {
        self.wall_seconds
    }

    /// ``global.csv``: one row per load step (step, eps1, eps3, eps_v,
    /// porosity, sigma1, sigma3, p, q, debonded_total, …).
    fn global_table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.table(py, Path::new("global.csv"), "global")
    }

    /// ``global.csv`` as a dict of arrays (``global`` is a Python keyword):
    /// the same as ``global_table()``.
    #[getter]
    fn global_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.global_table(py)
    }

    /// ``gauss/step_NNNN.csv`` of load step ``step``: per Gauss point
    /// ``g``, ``element``, the position ``x``, ``y``, the corners of its
    /// sub-cell, and the fields (eps_v, eps_q, gamma, strain and stress
    /// components, p, q, porosity, coordination, fabric, debonding, …).
    /// Written every ``output.every`` steps (``field_steps()``).
    fn fields<'py>(&self, py: Python<'py>, step: usize) -> PyResult<Bound<'py, PyDict>> {
        self.table(
            py,
            &Path::new("gauss").join(format!("step_{step:04}.csv")),
            &format!("fields({step})"),
        )
    }

    /// The load steps with a Gauss-point table.
    fn field_steps(&self) -> Vec<usize> {
        self.numbers("gauss", "step_")
    }

    /// ``history/gp_G.csv``: Gauss point ``gp`` at every load step (step,
    /// eps1, position and fields). Only for the case's history points
    /// (``history_points()``).
    fn history<'py>(&self, py: Python<'py>, gp: usize) -> PyResult<Bound<'py, PyDict>> {
        self.table(
            py,
            &Path::new("history").join(format!("gp_{gp}.csv")),
            &format!("history({gp})"),
        )
    }

    /// The Gauss points with a history.
    fn history_points(&self) -> Vec<usize> {
        self.numbers("history", "gp_")
    }

    /// Write the report (figures and report.md, as ``fe2dem report``);
    /// returns the path of report.md (a ``pathlib.Path``).
    fn report(&self, py: Python<'_>) -> PyResult<PathBuf> {
        let out = self.out.clone();
        let s = py
            .detach(|| fe2dem_lib::report::write_report(&out))
            .map_err(to_py)?;
        Ok(s.report_md)
    }

    fn __repr__(&self) -> String {
        format!("<fe2dem.Run {}>", self.out.display())
    }
}
