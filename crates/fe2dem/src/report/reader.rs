//! Reading a run folder (the layout `fe2dem run` writes): `case.toml`,
//! `global.csv`, `gauss/step_NNNN.csv`, `history/gp_G.csv`,
//! `cells/gp_G_step_NNNN.pack`. Every error names the file (and line).

pub use crate::output::csv::Table;
use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The global curves (`global.csv`).
#[derive(Debug, Clone, Default)]
pub struct Global {
    /// Load step.
    pub step: Vec<f64>,
    /// Axial strain ε1.
    pub eps1: Vec<f64>,
    /// Volumetric strain.
    pub eps_v: Vec<f64>,
    /// Porosity.
    pub porosity: Vec<f64>,
    /// Mean stress p (Pa).
    pub p: Vec<f64>,
    /// Deviatoric stress q (Pa).
    pub q: Vec<f64>,
    /// σ3 (Pa), if recorded.
    pub sigma3: Option<Vec<f64>>,
    /// Bonds broken in the step.
    pub debonded_step: Vec<f64>,
    /// Bonds broken since cementation.
    pub debonded_total: Option<Vec<f64>>,
    /// Sub-steps accepted without Newton convergence, per step (if recorded).
    pub unconverged: Option<Vec<f64>>,
    /// Largest force ratio left by an accepted sub-step, per step (if recorded).
    pub force_ratio: Option<Vec<f64>>,
}

impl Global {
    /// Read `global.csv`.
    pub fn read(path: &Path) -> anyhow::Result<Global> {
        let t = Table::read(path)?;
        Ok(Global {
            step: t.req("step")?,
            eps1: t.req("eps1")?,
            eps_v: t
                .col("eps_v")
                .unwrap_or_else(|| vec![f64::NAN; t.rows.len()]),
            porosity: t.req("porosity")?,
            p: t.req("p")?,
            q: t.req("q")?,
            sigma3: t.col("sigma3"),
            debonded_step: t.req("debonded_step")?,
            debonded_total: t.col("debonded_total"),
            unconverged: t.col("unconverged"),
            force_ratio: t.col("force_ratio"),
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.step.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.step.is_empty()
    }

    /// Row of a load step, if recorded.
    pub fn row_of_step(&self, step: u32) -> Option<usize> {
        self.step.iter().position(|&s| s == step as f64)
    }
}

/// A Gauss-point field file (`gauss/step_NNNN.csv`).
#[derive(Debug, Clone)]
pub struct GaussField {
    /// Load step.
    pub step: u32,
    /// The table (columns as written by the run).
    pub table: Table,
    /// Current positions.
    pub points: Vec<[f64; 2]>,
    /// Sub-cell polygons (deformed, counter-clockwise).
    pub cells: Vec<[[f64; 2]; 4]>,
    /// Gauss-point numbers (column `g`).
    pub g: Vec<u32>,
}

impl GaussField {
    /// Read one Gauss-point field file.
    pub fn read(path: &Path, step: u32) -> anyhow::Result<GaussField> {
        let table = Table::read(path)?;
        let x = table.req("x")?;
        let y = table.req("y")?;
        let mut corner = Vec::new();
        for k in 0..4 {
            corner.push((table.req(&format!("c{k}x"))?, table.req(&format!("c{k}y"))?));
        }
        let g = table.req("g")?;
        let points = x.iter().zip(&y).map(|(a, b)| [*a, *b]).collect();
        let cells = (0..table.rows.len())
            .map(|r| std::array::from_fn(|k| [corner[k].0[r], corner[k].1[r]]))
            .collect();
        Ok(GaussField {
            step,
            g: g.iter().map(|v| *v as u32).collect(),
            table,
            points,
            cells,
        })
    }

    /// A column.
    pub fn values(&self, name: &str) -> anyhow::Result<Vec<f64>> {
        self.table.req(name)
    }

    /// Row of Gauss point `g`.
    pub fn row_of(&self, g: u32) -> Option<usize> {
        self.g.iter().position(|&x| x == g)
    }
}

/// What `case.toml` says that the report uses.
#[derive(Debug, Clone, Default)]
pub struct CaseInfo {
    /// The case name.
    pub name: String,
    /// σ3 (Pa).
    pub confining_pressure: Option<f64>,
    /// The paper's Table 2 case, if any.
    pub table2_case: Option<String>,
    /// Loading kind (e.g. "biaxial", "hydrostatic").
    pub kind: Option<String>,
    /// Elements along x and y.
    pub mesh: Option<(i64, i64)>,
}

impl CaseInfo {
    /// Read the keys the report uses from a case file.
    pub fn read(path: &Path) -> anyhow::Result<CaseInfo> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let v: toml::Table = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: not valid TOML: {e}", path.display()))?;
        let loading = v.get("loading").and_then(|l| l.as_table());
        let num = |t: Option<&toml::Table>, k: &str| {
            t.and_then(|t| t.get(k))
                .and_then(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
        };
        let spec = v.get("specimen").and_then(|s| s.as_table());
        let int = |k: &str| spec.and_then(|s| s.get(k)).and_then(|x| x.as_integer());
        Ok(CaseInfo {
            name: v
                .get("name")
                .and_then(|n| n.as_str())
                .unwrap_or_default()
                .to_string(),
            confining_pressure: num(loading, "confining_pressure"),
            table2_case: v
                .get("table2_case")
                .and_then(|n| n.as_str())
                .map(|s| s.trim().to_string()),
            kind: loading
                .and_then(|l| l.get("kind"))
                .and_then(|k| k.as_str())
                .map(str::to_string),
            mesh: int("nx").zip(int("ny")),
        })
    }
}

/// A run folder: what is there (files are read on demand).
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The case (defaults when `case.toml` is missing or unreadable).
    pub case: CaseInfo,
    /// Global curves.
    pub global: Global,
    /// Gauss-point field files by load step.
    pub gauss: BTreeMap<u32, PathBuf>,
    /// History files by Gauss point.
    pub history: BTreeMap<u32, PathBuf>,
    /// Cell snapshots by (Gauss point, load step).
    pub cells: BTreeMap<(u32, u32), PathBuf>,
    /// Problems found while reading that did not stop the report.
    pub notes: Vec<String>,
}

/// Parse `PREFIX<number>SUFFIX`.
fn number_in(name: &str, prefix: &str, suffix: &str) -> Option<u32> {
    name.strip_prefix(prefix)?
        .strip_suffix(suffix)?
        .parse()
        .ok()
}

fn list(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    v.sort();
    v
}

impl RunDir {
    /// Open a run folder; `global.csv` is required.
    pub fn open(dir: &Path) -> anyhow::Result<RunDir> {
        if !dir.is_dir() {
            return Err(crate::error::bad(format!(
                "{}: not a run folder (no such directory)",
                dir.display()
            )));
        }
        let mut notes = Vec::new();
        let case_path = dir.join("case.toml");
        let mut case = if case_path.exists() {
            match CaseInfo::read(&case_path) {
                Ok(c) => c,
                Err(e) => {
                    notes.push(format!("{e:#}"));
                    CaseInfo::default()
                }
            }
        } else {
            notes.push(format!("{}: missing", case_path.display()));
            CaseInfo::default()
        };
        if case.name.is_empty() {
            case.name = dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
        }
        let gpath = dir.join("global.csv");
        if !gpath.exists() {
            return Err(crate::error::bad(format!(
                "{}: missing (is {} a finished run folder?)",
                gpath.display(),
                dir.display()
            )));
        }
        let global = Global::read(&gpath)?;
        let mut gauss = BTreeMap::new();
        for n in list(&dir.join("gauss")) {
            if let Some(s) = number_in(&n, "step_", ".csv") {
                gauss.insert(s, dir.join("gauss").join(&n));
            }
        }
        let mut history = BTreeMap::new();
        for n in list(&dir.join("history")) {
            if let Some(g) = number_in(&n, "gp_", ".csv") {
                history.insert(g, dir.join("history").join(&n));
            }
        }
        let mut cells = BTreeMap::new();
        for n in list(&dir.join("cells")) {
            let Some(rest) = n.strip_prefix("gp_").and_then(|r| r.strip_suffix(".pack")) else {
                continue;
            };
            let Some((g, s)) = rest.split_once("_step_") else {
                continue;
            };
            if let (Ok(g), Ok(s)) = (g.parse(), s.parse()) {
                cells.insert((g, s), dir.join("cells").join(&n));
            }
        }
        Ok(RunDir {
            case,
            global,
            gauss,
            history,
            cells,
            notes,
        })
    }

    /// Read the Gauss field of a load step.
    pub fn field(&self, step: u32) -> anyhow::Result<GaussField> {
        let p = self
            .gauss
            .get(&step)
            .with_context(|| format!("no Gauss field for step {step}"))?;
        GaussField::read(p, step)
    }

    /// ε1 at a load step (from global.csv), if recorded.
    pub fn eps1_at(&self, step: u32) -> Option<f64> {
        self.global.row_of_step(step).map(|r| self.global.eps1[r])
    }
}
