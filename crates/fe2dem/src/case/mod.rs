//! Case files (TOML): one serde struct per table, unknown keys rejected with
//! the key and its line. The struct docs are the reference of the format;
//! `cases/*.toml` are commented examples.
//!
//! ```toml
//! name = "case-I"                 # default: the file's stem
//! table2_case = "I"               # optional: the paper's case, for the report
//! seed = 1                        # provenance; heterogeneity seeds are in [heterogeneity]
//! [specimen]                      # width, height (m), nx, ny
//! [loading]                       # kind = "biaxial", confining_pressure, strain_per_step, axial_strain;
//!                                 # or kind = "hydrostatic", control = "pressure" (final_pressure, steps)
//!                                 # | "strain" (strain_per_step, final_strain)
//! [cell]                          # packing = "FILE.pack" | "FILE.xyr" | "builtin:yade-rve-A"; consolidate
//! [material] / [dem]              # overrides of the packing's settings (docs/cli.md, "Material table")
//! [heterogeneity]                 # kind = "homogeneous" | "gaussian" | "weak_points" | "correlated"
//! [newton]                        # criterion, tolerance, max_iterations, max_cuts
//! [output]                        # every, checkpoint_every, history_points, snapshot_points, snapshot_every
//! ```

use crate::toml_lines::toml_error;
use dem::material::{DemSettings, Material};
use multiscale::heterogeneity::Heterogeneity;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod newton;
pub use newton::*;

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name of the case (the default output folder is `runs/<name>`).
    #[serde(default)]
    pub name: String,
    /// One line saying what the case is.
    #[serde(default)]
    pub description: String,
    /// The paper's case (Table 2: "I" … "XIII"), if this is one; the report
    /// then sets its numbers beside the paper's.
    #[serde(default)]
    pub table2_case: Option<String>,
    /// Provenance seed (recorded; the heterogeneity has its own seed).
    #[serde(default)]
    pub seed: u64,
    /// The specimen and its mesh.
    #[serde(default)]
    pub specimen: Specimen,
    /// The loading.
    pub loading: Loading,
    /// The DEM cell put at every Gauss point (one of `[cell]` and `[elastic]`).
    #[serde(default)]
    pub cell: Option<CellSource>,
    /// A linear-elastic material instead of cells, to check a set-up in
    /// seconds (one of `[cell]` and `[elastic]`).
    #[serde(default)]
    pub elastic: Option<ElasticTable>,
    /// Overrides of the packing's `[material]` (`docs/cli.md`, "Material table");
    /// absent: the packing's own.
    #[serde(default)]
    pub material: Option<Material>,
    /// Overrides of the packing's `[dem]` settings.
    #[serde(default)]
    pub dem: Option<DemSettings>,
    /// Bond-strength heterogeneity.
    #[serde(default)]
    pub heterogeneity: Heterogeneity,
    /// Newton–Raphson settings.
    #[serde(default)]
    pub newton: NewtonTable,
    /// What to write and how often.
    #[serde(default)]
    pub output: OutputTable,
}

/// `[specimen]`: a rectangle lx × ly meshed with nx × ny Q8 elements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Specimen {
    /// `width` lx (m); the paper's 0.05.
    pub width: f64,
    /// `height` ly (m); the paper's 0.05.
    pub height: f64,
    /// `nx` elements across (14 in the paper, 28 in the mesh study).
    pub nx: usize,
    /// `ny` elements up.
    pub ny: usize,
}

impl Default for Specimen {
    fn default() -> Self {
        Self {
            width: 0.05,
            height: 0.05,
            nx: 14,
            ny: 14,
        }
    }
}

/// `[loading]`: the drained biaxial test of the paper (Fig. 4), or the
/// hydrostatic test (Fig. 9) under pressure or strain control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    /// `kind`: "biaxial" (bottom smooth, top displacement-controlled, sides
    /// at σ3) or "hydrostatic".
    pub kind: LoadingKind,
    /// `control` (hydrostatic only): "pressure" (the default: a pressure
    /// ramp on the left, right and top edges) or "strain" (the top and
    /// right edges moved in, the bottom and left edges held: both axes
    /// shortened by `strain_per_step` per load step up to `final_strain`).
    /// An error on a biaxial case.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<HydrostaticControl>,
    /// `confining_pressure` σ3 (Pa, compression positive); the start of a
    /// hydrostatic test (the cells' consolidation pressure).
    pub confining_pressure: f64,
    /// `strain_per_step` Δε1 per load step (default 1e-3, the original's
    /// 0.1 %); under hydrostatic strain control the shortening of each axis
    /// per load step (a strain of its initial length).
    #[serde(default = "default_strain_per_step")]
    pub strain_per_step: f64,
    /// `axial_strain`: the final ε1 of a biaxial test (the number of steps is
    /// axial_strain / strain_per_step, rounded).
    #[serde(default)]
    pub axial_strain: f64,
    /// `final_pressure` (hydrostatic): the pressure reached at the end (Pa);
    /// the ramp starts at `confining_pressure`.
    #[serde(default)]
    pub final_pressure: f64,
    /// `steps` (hydrostatic): load steps of the pressure ramp.
    #[serde(default)]
    pub steps: usize,
    /// `final_strain` (hydrostatic, control = "strain"): the shortening of
    /// each axis at the end, ε (the number of steps is final_strain /
    /// strain_per_step, rounded; the area shrinks by 1 − (1 − ε)² ≈ 2ε).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_strain: Option<f64>,
}

fn default_strain_per_step() -> f64 {
    1e-3
}

/// Loading kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadingKind {
    /// Drained biaxial compression.
    Biaxial,
    /// Equal loading on both axes, by a pressure ramp or by prescribed
    /// edge displacements (`control`; the specimen's P*, paper Fig. 9).
    Hydrostatic,
}

/// How a hydrostatic test is driven (`[loading] control`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HydrostaticControl {
    /// The pressure on the left, right and top edges ramped from
    /// `confining_pressure` to `final_pressure` in `steps` (bottom supported).
    Pressure,
    /// Displacement control: per load step the top edge moves down by
    /// `strain_per_step` · height and the right edge left by
    /// `strain_per_step` · width; the bottom and left edges are smooth
    /// supports. Goes through the loss of stiffness at P*, which a
    /// pressure ramp cannot.
    Strain,
}

/// `[cell]`: where the cell comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSource {
    /// `packing`: a `.pack` or `.xyr` file (relative to the case file), or
    /// `builtin:yade-rve-A` (the YADE type-A cell at 10 MPa, 691 disks).
    pub packing: String,
    /// `consolidate`: bring the cell isotropically (servo, bonds intact) to
    /// σ3 before the run (default true; the specimen must start in
    /// equilibrium with every cell at σ3).
    #[serde(default = "yes")]
    pub consolidate: bool,
}

fn yes() -> bool {
    true
}

/// `[elastic]`: a plane-strain hypoelastic material at every Gauss point,
/// starting at the isotropic stress σ3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElasticTable {
    /// `young` E (Pa).
    pub young: f64,
    /// `poisson` ν (−1 < ν < 0.5).
    pub poisson: f64,
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputTable {
    /// `every`: write Gauss-point fields (VTU + CSV) every k load steps (and the last).
    pub every: usize,
    /// `checkpoint_every`: write a checkpoint every k load steps (and the last).
    pub checkpoint_every: usize,
    /// `history_points`: coordinates (m); the nearest Gauss points get CSV histories.
    pub history_points: Vec<[f64; 2]>,
    /// `snapshot_points`: coordinates (m); the nearest Gauss points get `.pack` snapshots.
    pub snapshot_points: Vec<[f64; 2]>,
    /// `snapshot_every`: snapshot those cells every k load steps (and the last).
    pub snapshot_every: usize,
}

impl Default for OutputTable {
    fn default() -> Self {
        Self {
            every: 1,
            checkpoint_every: 1,
            history_points: vec![[0.025, 0.025]],
            snapshot_points: vec![[0.025, 0.025]],
            snapshot_every: 10,
        }
    }
}

/// A case-file error: names the file, the key and its line.
pub(crate) fn key_err(
    text: &str,
    source: &str,
    table: &str,
    key: &str,
    reason: String,
) -> anyhow::Error {
    crate::commands::BadInput(
        crate::toml_lines::key_error(text, source, table, key, reason).to_string(),
    )
    .into()
}

impl Case {
    /// Parse a case file's text; `source` names it in errors. Defaults are
    /// resolved (the name defaults to `stem`).
    pub fn parse(text: &str, source: &str, stem: &str) -> anyhow::Result<Case> {
        let mut case: Case = toml::from_str(text)
            .map_err(|e| crate::commands::BadInput(toml_error(text, source, &e).to_string()))?;
        if case.name.is_empty() {
            case.name = stem.to_string();
        }
        case.validate(text, source)?;
        Ok(case)
    }

    /// Read a case file.
    pub fn load(path: &Path) -> anyhow::Result<Case> {
        let text = dem::error::read_text(path)
            .map_err(|e| crate::commands::BadInput(format!("cannot read the case file: {e}")))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("case");
        Case::parse(&text, &path.display().to_string(), stem)
    }

    fn validate(&self, text: &str, source: &str) -> anyhow::Result<()> {
        let s = &self.specimen;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(s.width) {
            return Err(key_err(
                text,
                source,
                "specimen",
                "width",
                format!("must be > 0 (m), found {:?}", s.width),
            ));
        }
        if !pos(s.height) {
            return Err(key_err(
                text,
                source,
                "specimen",
                "height",
                format!("must be > 0 (m), found {:?}", s.height),
            ));
        }
        if s.nx == 0 || s.nx > 1000 {
            return Err(key_err(
                text,
                source,
                "specimen",
                "nx",
                format!("must be in 1..=1000, found {}", s.nx),
            ));
        }
        if s.ny == 0 || s.ny > 1000 {
            return Err(key_err(
                text,
                source,
                "specimen",
                "ny",
                format!("must be in 1..=1000, found {}", s.ny),
            ));
        }
        let l = &self.loading;
        if !(l.confining_pressure.is_finite() && l.confining_pressure > 0.0) {
            return Err(key_err(
                text,
                source,
                "loading",
                "confining_pressure",
                format!(
                    "must be > 0 (Pa, compression positive), found {:?}",
                    l.confining_pressure
                ),
            ));
        }
        if !(l.strain_per_step.is_finite() && l.strain_per_step > 0.0 && l.strain_per_step < 0.05) {
            return Err(key_err(
                text,
                source,
                "loading",
                "strain_per_step",
                format!("must be in (0, 0.05), found {:?}", l.strain_per_step),
            ));
        }
        let loading_err = |key: &str, reason: String| key_err(text, source, "loading", key, reason);
        if l.kind == LoadingKind::Biaxial {
            if l.control.is_some() {
                return Err(loading_err(
                    "control",
                    "applies to kind = \"hydrostatic\" only (a biaxial test is always displacement-controlled at the top, sigma3 on the sides)".into(),
                ));
            }
            if l.final_strain.is_some() {
                return Err(loading_err(
                    "final_strain",
                    "applies to kind = \"hydrostatic\" with control = \"strain\" only; a biaxial test ends at axial_strain".into(),
                ));
            }
        }
        if self.hydrostatic_strain() {
            let Some(eps) = l.final_strain else {
                return Err(loading_err(
                    "final_strain",
                    "a hydrostatic test under control = \"strain\" needs final_strain, the shortening of each axis at the end (e.g. 0.035)".into(),
                ));
            };
            if !(eps.is_finite() && eps >= l.strain_per_step && eps < 0.5) {
                return Err(loading_err(
                    "final_strain",
                    format!(
                        "must be in [strain_per_step, 0.5) (at least one load step), found {eps:?}"
                    ),
                ));
            }
            if l.final_pressure != 0.0 {
                return Err(loading_err(
                    "final_pressure",
                    "applies to control = \"pressure\" only; under strain control the test ends at final_strain".into(),
                ));
            }
            if l.steps != 0 {
                return Err(loading_err(
                    "steps",
                    "applies to control = \"pressure\" only; under strain control the steps are final_strain / strain_per_step".into(),
                ));
            }
            let n = crate::limits::load_steps_f64(self);
            if n > crate::limits::MAX_LOAD_STEPS as f64 {
                return Err(loading_err(
                    "strain_per_step",
                    format!(
                        "final_strain / strain_per_step = {n:e} load steps, above the limit of {}",
                        crate::limits::MAX_LOAD_STEPS
                    ),
                ));
            }
        } else if l.kind == LoadingKind::Hydrostatic {
            if l.final_strain.is_some() {
                return Err(loading_err(
                    "final_strain",
                    "applies to control = \"strain\" only; a pressure ramp ends at final_pressure"
                        .into(),
                ));
            }
            if !(l.final_pressure.is_finite() && l.final_pressure > 0.0) {
                return Err(key_err(
                    text,
                    source,
                    "loading",
                    "final_pressure",
                    format!(
                        "a hydrostatic test needs final_pressure > 0 (Pa), found {:?}",
                        l.final_pressure
                    ),
                ));
            }
            if l.steps == 0 || l.steps > crate::limits::MAX_LOAD_STEPS {
                return Err(key_err(
                    text,
                    source,
                    "loading",
                    "steps",
                    format!(
                        "a hydrostatic test needs steps in 1..={}, found {}",
                        crate::limits::MAX_LOAD_STEPS,
                        l.steps
                    ),
                ));
            }
        } else if !(l.axial_strain.is_finite()
            && l.axial_strain >= l.strain_per_step
            && l.axial_strain < 0.5)
        {
            return Err(key_err(
                text,
                source,
                "loading",
                "axial_strain",
                format!(
                    "must be in [strain_per_step, 0.5), found {:?}",
                    l.axial_strain
                ),
            ));
        }
        if l.kind == LoadingKind::Biaxial {
            let n = crate::limits::load_steps_f64(self);
            if n > crate::limits::MAX_LOAD_STEPS as f64 {
                return Err(key_err(
                    text,
                    source,
                    "loading",
                    "strain_per_step",
                    format!(
                        "axial_strain / strain_per_step = {n:e} load steps, above the limit of {}",
                        crate::limits::MAX_LOAD_STEPS
                    ),
                ));
            }
        }
        match (&self.cell, &self.elastic) {
            (Some(_), Some(_)) => {
                return Err(key_err(
                    text,
                    source,
                    "elastic",
                    "young",
                    "give either [cell] or [elastic], not both".into(),
                ));
            }
            (None, None) => {
                return Err(crate::commands::BadInput(format!(
                    "{source}: the case needs a [cell] table (DEM cells) or an [elastic] table"
                ))
                .into());
            }
            (None, Some(e)) => {
                if !(e.young.is_finite() && e.young > 0.0) {
                    return Err(key_err(
                        text,
                        source,
                        "elastic",
                        "young",
                        format!("must be > 0 (Pa), found {:?}", e.young),
                    ));
                }
                if !(e.poisson.is_finite() && e.poisson > -1.0 && e.poisson < 0.5) {
                    return Err(key_err(
                        text,
                        source,
                        "elastic",
                        "poisson",
                        format!("must be in (-1, 0.5), found {:?}", e.poisson),
                    ));
                }
            }
            (Some(_), None) => {}
        }
        if let Some(m) = &self.material
            && let Err((key, reason)) = m.validate()
        {
            return Err(key_err(text, source, "material", key, reason));
        }
        if let Some(d) = &self.dem
            && let Err((key, reason)) = d.validate()
        {
            return Err(key_err(text, source, "dem", key, reason));
        }
        if let Err(e) = self.heterogeneity.validate() {
            // The error names its key (`heterogeneity.cv` …): point at that line.
            let key = match &e {
                multiscale::MultiscaleError::InvalidParameter { what, .. } => {
                    what.strip_prefix("heterogeneity.").unwrap_or("kind")
                }
                _ => "kind",
            };
            let reason = match &e {
                multiscale::MultiscaleError::InvalidParameter { reason, .. } => reason.clone(),
                other => other.to_string(),
            };
            return Err(key_err(text, source, "heterogeneity", key, reason));
        }
        if let Heterogeneity::WeakPoints(w) = &self.heterogeneity
            && let Some(points) = &w.points
        {
            self.check_inside(text, source, "heterogeneity", "points", points)?;
        }
        self.newton.validate(text, source)?;
        let o = &self.output;
        for (key, v) in [
            ("every", o.every),
            ("checkpoint_every", o.checkpoint_every),
            ("snapshot_every", o.snapshot_every),
        ] {
            if v == 0 {
                return Err(key_err(
                    text,
                    source,
                    "output",
                    key,
                    "must be at least 1".into(),
                ));
            }
        }
        self.check_inside(text, source, "output", "history_points", &o.history_points)?;
        self.check_inside(
            text,
            source,
            "output",
            "snapshot_points",
            &o.snapshot_points,
        )?;
        Ok(())
    }

    /// Points (reference coordinates) must lie in the specimen
    /// [0, width] × [0, height].
    fn check_inside(
        &self,
        text: &str,
        source: &str,
        table: &str,
        key: &str,
        points: &[[f64; 2]],
    ) -> anyhow::Result<()> {
        let (w, h) = (self.specimen.width, self.specimen.height);
        for (k, p) in points.iter().enumerate() {
            let inside = p.iter().all(|v| v.is_finite())
                && (0.0..=w).contains(&p[0])
                && (0.0..=h).contains(&p[1]);
            if !inside {
                return Err(key_err(
                    text,
                    source,
                    table,
                    key,
                    format!(
                        "point {k} [{:?}, {:?}] lies outside the specimen [0, {w:?}] x [0, {h:?}] (m)",
                        p[0], p[1]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Number of load steps: round(axial_strain / strain_per_step) (biaxial),
    /// round(final_strain / strain_per_step) (hydrostatic strain control),
    /// `steps` (hydrostatic pressure ramp).
    pub fn steps(&self) -> usize {
        let l = &self.loading;
        let by_strain = |total: f64| (total / l.strain_per_step).round().max(1.0) as usize;
        match l.kind {
            LoadingKind::Hydrostatic if self.hydrostatic_strain() => {
                by_strain(l.final_strain.unwrap_or(0.0))
            }
            LoadingKind::Hydrostatic => l.steps.max(1),
            LoadingKind::Biaxial => by_strain(l.axial_strain),
        }
    }

    /// Whether this is a hydrostatic test under strain control.
    pub fn hydrostatic_strain(&self) -> bool {
        self.loading.kind == LoadingKind::Hydrostatic
            && self.loading.control == Some(HydrostaticControl::Strain)
    }

    /// The end pressure of a hydrostatic ramp, `None` for biaxial and for
    /// hydrostatic strain control.
    pub fn hydrostatic_to(&self) -> Option<f64> {
        (self.loading.kind == LoadingKind::Hydrostatic && !self.hydrostatic_strain())
            .then_some(self.loading.final_pressure)
    }

    /// The Newton settings for the FEM solver.
    pub fn newton_settings(&self) -> fem::NewtonSettings {
        self.newton.settings()
    }

    /// How the cells are evaluated (tangent and DEM step rule).
    pub fn cell_options(&self) -> multiscale::CellOptions {
        self.newton.cell_options()
    }

    /// The case as run, every default resolved, as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# could not serialise the case: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A case without `[newton]` runs with the library's defaults
    /// (`multiscale::default_newton`, `CellOptions::default`): the two
    /// places that state the study's choice cannot drift apart.
    #[test]
    fn a_case_without_newton_gets_the_library_defaults() {
        let demo = crate::run::DEMO_CASE;
        let text: String = {
            // The demo case with any [newton] table dropped.
            let mut out = String::new();
            let mut skip = false;
            for line in demo.lines() {
                if line.starts_with('[') {
                    skip = line.trim() == "[newton]";
                }
                if !skip {
                    out.push_str(line);
                    out.push('\n');
                }
            }
            out
        };
        let case = Case::parse(&text, "demo.toml", "demo").unwrap();
        assert_eq!(case.newton_settings(), multiscale::default_newton());
        assert_eq!(case.cell_options(), multiscale::CellOptions::default());
    }
}
