//! `fe2dem.Cell`: one periodic DEM cell (`dem::Rve`) with its stepper
//! and tangent workspace. The GIL is released while the cell steps.

use crate::convert::{self, json_to_py, mat2_out, mat4_out, rows_out, vec_out};
use crate::errors::{InputError, arg_err, to_py};
use dem::tangent::{RelaxedTangent, SlidingRule, TangentCache};
use dem::{Rve, Stepper, homogenize};
use fe2dem_lib::packing::{load_packing, read_material};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// One periodic cell of bonded disks (the RVE at a Gauss point).
///
/// Make one with ``Cell.load(path)`` or ``Cell.prepare(...)``; deform it
/// with ``apply(grad_du)`` and ``step(n)``; measure it with ``stress()``,
/// ``tangent()``, ``porosity``, ``fabric()``, ``breaks``, ``info()``.
/// Every array property (``positions``, ``radii``, ``velocities``, …) and
/// ``contacts()`` returns a new numpy array, a copy of the cell's data at
/// the time of the call: writing to it does not change the cell, and it
/// does not follow later steps.
#[pyclass(module = "fe2dem")]
pub struct Cell {
    pub rve: Rve,
    stepper: Stepper,
    cache: TangentCache,
    relaxed: RelaxedTangent,
}

impl Cell {
    pub fn new(rve: Rve) -> Self {
        Cell {
            rve,
            stepper: Stepper::new(),
            cache: TangentCache::new(),
            relaxed: RelaxedTangent::new(),
        }
    }
}

#[pymethods]
impl Cell {
    /// Load a cell: a ``.pack`` file (self-contained; ``material``, a TOML
    /// file with ``[material]`` and ``[dem]``, overrides its settings) or a
    /// ``.xyr`` packing text (with ``material``, default Table 1 values);
    /// the format is told by content, as ``fe2dem rve info``. Raises
    /// ``InputError`` naming the file (and line) when it is bad.
    #[staticmethod]
    #[pyo3(signature = (path, material = None))]
    fn load(py: Python<'_>, path: PathBuf, material: Option<PathBuf>) -> PyResult<Cell> {
        let rve = py
            .detach(|| load_packing(&path, material.as_deref()))
            .map_err(to_py)?;
        Ok(Cell::new(rve))
    }

    /// Prepare a dual-porosity cell by the recipe of ``type`` ("A": loose
    /// with macro-pores, "B": dense) at ``pressure`` (Pa), as ``fe2dem rve
    /// prepare``; ``calibrated`` takes the calibrated recipe, ``material``
    /// a material TOML replacing Table 1 defaults, ``to_pressure`` brings
    /// the prepared cell isotropically to that pressure afterwards. Takes
    /// seconds to minutes; the GIL is released meanwhile.
    #[staticmethod]
    #[pyo3(signature = (r#type = "A", pressure = 10e6, seed = 1, *, calibrated = false, material = None, to_pressure = None))]
    fn prepare(
        py: Python<'_>,
        r#type: &str,
        pressure: f64,
        seed: u64,
        calibrated: bool,
        material: Option<PathBuf>,
        to_pressure: Option<f64>,
    ) -> PyResult<Cell> {
        use dem::prepare::{CellType, Recipe};
        let kind = match r#type {
            "A" | "a" => CellType::A,
            "B" | "b" => CellType::B,
            o => {
                return Err(arg_err(
                    "type",
                    format!("must be \"A\" or \"B\", found {o:?}"),
                ));
            }
        };
        if !(pressure > 0.0 && pressure.is_finite()) {
            return Err(arg_err(
                "pressure",
                format!("must be a positive pressure in Pa, found {pressure}"),
            ));
        }
        if let Some(p) = to_pressure
            && !(p > 0.0 && p.is_finite())
        {
            return Err(arg_err(
                "to_pressure",
                format!("must be a positive pressure in Pa, found {p}"),
            ));
        }
        let mut r = if calibrated {
            Recipe::calibrated(kind, pressure, seed)
        } else {
            Recipe::new(kind, pressure, seed)
        };
        if let Some(m) = &material {
            let m = read_material(m, None).map_err(to_py)?;
            r.material = m.material;
            r.dem = m.dem;
        }
        r.validate().map_err(InputError::new_err)?;
        let rve = py.detach(|| -> Result<Rve, String> {
            let (mut rve, _) = dem::prepare::prepare(&r, &mut |_| {}).map_err(|e| e.to_string())?;
            if let Some(p) = to_pressure {
                let mut stepper = Stepper::new();
                dem::control::isotropic(&mut rve, &mut stepper, p, r.servo)
                    .map_err(|e| format!("bringing the prepared cell to {p:.4e} Pa: {e}"))?;
            }
            Ok(rve)
        });
        Ok(Cell::new(rve.map_err(InputError::new_err)?))
    }

    /// Save the cell: ``.xyr`` (by the path's extension) as packing text,
    /// anything else as a native ``.pack`` (the whole state).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let r = py.detach(|| {
            if path.extension().is_some_and(|e| e == "xyr") {
                let xyr = dem::packing::rve_to_xyr(
                    &self.rve,
                    vec![format!("exported by fe2dem {}", env!("CARGO_PKG_VERSION"))],
                );
                dem::io::write_xyr_file(&path, &xyr)
            } else {
                dem::packing::save_pack(&self.rve, &path)
            }
        });
        r.map_err(|e| to_py(e.into()))
    }

    /// A copy of the cell (its whole state).
    fn copy(&self) -> Cell {
        Cell::new(self.rve.clone())
    }

    fn __copy__(&self) -> Cell {
        self.copy()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Cell {
        self.copy()
    }

    /// What ``fe2dem rve info --json`` prints: particles, contacts, bonds,
    /// porosity, coordination, rattlers, stress (Pa, compression +),
    /// unbalanced ratio, thickness, cell, broken bonds, dt, …
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = homogenize::summary(&self.rve);
        let v = serde_json::to_value(&s).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }

    /// Apply the displacement-gradient increment ``grad_du`` (2×2, w.r.t.
    /// the current configuration: ``grad_du[i][j] = d(Δu_i)/dx_j``) over
    /// ``steps`` DEM steps with the velocity gradient L = ∇Δu/(n dt) held
    /// constant, as a Gauss point's cell in a run. Without ``steps``, n =
    /// max(⌊steps_per_strain · max|∇Δu_ij|⌋, 2). Returns n. The GIL is
    /// released while the cell steps.
    #[pyo3(signature = (grad_du, steps = None))]
    fn apply(
        &mut self,
        py: Python<'_>,
        grad_du: &Bound<'_, PyAny>,
        steps: Option<u64>,
    ) -> PyResult<u64> {
        let g = convert::matrix2(py, "grad_du", grad_du)?;
        if steps == Some(0) {
            return Err(arg_err("steps", "must be at least 1"));
        }
        let Cell { rve, stepper, .. } = self;
        Ok(py.detach(|| match steps {
            Some(n) => {
                stepper.apply_increment_over(rve, &g, n);
                n
            }
            None => stepper.apply_increment(rve, &g),
        }))
    }

    /// ``n`` DEM steps with the cell's current velocity gradient (zero
    /// after ``apply``: the disks relax in a fixed cell). The GIL is
    /// released meanwhile; Ctrl-C takes effect when the call returns.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) {
        let Cell { rve, stepper, .. } = self;
        py.detach(|| stepper.run(rve, n));
    }

    /// Cauchy stress (Pa, 2×2, **compression positive**).
    fn stress<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        mat2_out(py, &homogenize::stress(&self.rve))
    }

    /// The cell's tangent D (4×4, index 2i+j, tension-positive stress rate
    /// against the displacement-gradient rate, as the FEM uses it):
    /// ``kind="affine"`` the contact-stiffness (upper bound) tangent,
    /// ``"relaxed"`` the contact network's stiffness with the disks'
    /// fluctuations condensed out (``sliding`` "free" or "coulomb" for
    /// sliding contacts).
    #[pyo3(signature = (kind = "affine", sliding = "free"))]
    fn tangent<'py>(
        &mut self,
        py: Python<'py>,
        kind: &str,
        sliding: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let rule = match sliding {
            "free" => SlidingRule::Free,
            "coulomb" => SlidingRule::Coulomb,
            o => {
                return Err(arg_err(
                    "sliding",
                    format!("must be \"free\" or \"coulomb\", found {o:?}"),
                ));
            }
        };
        let d = match kind {
            "affine" => homogenize::tangent(&self.rve),
            "relaxed" => {
                let Cell {
                    rve,
                    cache,
                    relaxed,
                    ..
                } = self;
                py.detach(|| relaxed.compute(rve, rule, cache))
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            }
            o => {
                return Err(arg_err(
                    "kind",
                    format!("must be \"affine\" or \"relaxed\", found {o:?}"),
                ));
            }
        };
        Ok(mat4_out(py, &d))
    }

    /// Porosity (1 − solid area / cell area).
    #[getter]
    fn porosity(&self) -> f64 {
        homogenize::porosity(&self.rve)
    }

    /// Fabric of the compressive and of the tensile contacts: a dict
    /// ``{"compressive": f, "tensile": f}``, each f a dict with ``count``,
    /// ``phi`` (2×2, (1/N) Σ n⊗n), ``anisotropy`` (√(½ F:F), F = 4(φ − ½I))
    /// and ``direction`` (rad, major principal axis of φ from x).
    fn fabric<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (c, t) = homogenize::fabrics(&self.rve);
        let out = PyDict::new(py);
        for (name, f) in [("compressive", c), ("tensile", t)] {
            let d = PyDict::new(py);
            d.set_item("count", f.count)?;
            d.set_item("phi", rows_out(py, &f.phi))?;
            d.set_item("anisotropy", f.anisotropy)?;
            d.set_item("direction", f.direction)?;
            out.set_item(name, d)?;
        }
        Ok(out)
    }

    /// Bonds broken since cementation: ``{"tension", "shear", "total"}``.
    #[getter]
    fn breaks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let b = self.rve.breaks;
        let d = PyDict::new(py);
        d.set_item("tension", b.tension)?;
        d.set_item("shear", b.shear)?;
        d.set_item("total", b.total())?;
        Ok(d)
    }

    /// Unbalanced-force ratio (mean resultant over mean contact force).
    #[getter]
    fn unbalanced(&self) -> f64 {
        homogenize::unbalanced_ratio(&self.rve)
    }

    /// Disk centres (n×2, m; a copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        rows_out(py, &self.rve.parts.pos)
    }

    /// Disk velocities (n×2, m/s, the fluctuation about L·x; a copy).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        rows_out(py, &self.rve.parts.vel)
    }

    /// Disk radii (n, m; a copy).
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vec_out(py, &self.rve.parts.radius)
    }

    /// Disk angular velocities (n, rad/s; a copy).
    #[getter]
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vec_out(py, &self.rve.parts.ang_vel)
    }

    /// Disk rotations (n, rad; a copy).
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vec_out(py, &self.rve.parts.rot)
    }

    /// The cell matrix H (2×2, m; columns are the base vectors).
    #[getter]
    fn h<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        mat2_out(py, &self.rve.cell.h)
    }

    /// Time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.rve.dt
    }

    /// DEM steps taken since the cell was made.
    #[getter]
    fn steps(&self) -> u64 {
        self.rve.steps
    }

    /// The contact list as a dict of arrays (copies), one entry per pair:
    /// ``i``, ``j`` (disk indices), ``k`` (n×2 periodic image of j: branch
    /// = x_j + H k − x_i), ``state`` (0 open, 1 frictional, 2 bonded),
    /// ``fn`` (normal force, N, compression +), ``fs`` (shear force on j
    /// along t = n turned +90°, N), ``kn``, ``kt`` (N/m). By default only
    /// the touching pairs (state ≠ 0); ``all_pairs=True`` adds the open
    /// candidate pairs of the neighbour list.
    #[pyo3(signature = (all_pairs = false))]
    fn contacts<'py>(&self, py: Python<'py>, all_pairs: bool) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.rve.pairs;
        let idx: Vec<usize> = if all_pairs {
            (0..p.len()).collect()
        } else {
            p.active().collect()
        };
        let d = PyDict::new(py);
        let pick_u = |v: &[u32]| idx.iter().map(|&q| v[q]).collect::<Vec<u32>>();
        let pick_f = |v: &[f64]| idx.iter().map(|&q| v[q]).collect::<Vec<f64>>();
        d.set_item("i", vec_out(py, &pick_u(&p.i)))?;
        d.set_item("j", vec_out(py, &pick_u(&p.j)))?;
        let k: Vec<[i32; 2]> = idx.iter().map(|&q| p.k[q]).collect();
        d.set_item("k", rows_out(py, &k))?;
        let st: Vec<u8> = idx.iter().map(|&q| p.state[q] as u8).collect();
        d.set_item("state", vec_out(py, &st))?;
        d.set_item("fn", vec_out(py, &pick_f(&p.fn_)))?;
        d.set_item("fs", vec_out(py, &pick_f(&p.fs)))?;
        d.set_item("kn", vec_out(py, &pick_f(&p.kn)))?;
        d.set_item("kt", vec_out(py, &pick_f(&p.kt)))?;
        Ok(d)
    }

    /// Number of disks.
    fn __len__(&self) -> usize {
        self.rve.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "<fe2dem.Cell: {} disks, {} contacts, porosity {:.4}, {} steps>",
            self.rve.len(),
            self.rve.pairs.active().count(),
            homogenize::porosity(&self.rve),
            self.rve.steps
        )
    }
}
