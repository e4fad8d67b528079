//! Case files (TOML): one serde struct per table, unknown keys rejected with
//! the key and its line. The struct docs are the reference of the format;
//! `cases/*.toml` are commented examples.
//!
//! ```toml
//! name = "case-I"                 # default: the file's stem
//! table2_case = "I"               # optional: the paper's case, for the report
//! seed = 1                        # provenance; heterogeneity seeds are in [heterogeneity]
//! [specimen]                      # width, height (m), nx, ny
//! [loading]                       # kind = "biaxial", confining_pressure, strain_per_step, axial_strain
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

/// `[loading]`: the drained biaxial test of the paper (Fig. 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    /// `kind`: "biaxial" (bottom smooth, top displacement-controlled, sides at σ3).
    pub kind: LoadingKind,
    /// `confining_pressure` σ3 (Pa, compression positive).
    pub confining_pressure: f64,
    /// `strain_per_step` Δε1 per load step (default 1e-3, the original's 0.1 %).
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
    /// Pressure on every side, ramped (the specimen's P*, paper Fig. 9).
    Hydrostatic,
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

/// `[newton]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonTable {
    /// `criterion`: "displacement" (‖δu‖/‖Δu‖, the original's), "force", "both"
    /// (each below its tolerance) or "either" (one of them below its tolerance).
    pub criterion: CriterionKind,
    /// `tolerance` of the displacement ratio (default 1e-2, the original's).
    pub tolerance: f64,
    /// `force_tolerance` of the force ratio (default 1e-2).
    pub force_tolerance: f64,
    /// `max_iterations` per (sub-)step before it is cut (default 40: the
    /// steps in which a band forms take 15–30; `docs/newton_study.md`).
    pub max_iterations: usize,
    /// `max_cuts`: the smallest sub-step is 2^−max_cuts of a step (default 4).
    pub max_cuts: usize,
    /// `aitken`: Aitken relaxation of the Newton corrections (default true:
    /// the cells' affine tangent is several times stiffer than the cells
    /// after yield, and the plain iteration then crawls).
    pub aitken: bool,
    /// `accept_unconverged`: at the smallest sub-step, accept an iterate that
    /// did not converge instead of stopping (as the original code goes on
    /// after its iteration limit). Default false. Each acceptance is a
    /// warning in run.log and counted in global.csv's `unconverged` column.
    pub accept_unconverged: bool,
    /// `tangent`: the tangent the Newton iterations assemble (see
    /// `docs/model.md`, "Cell tangents"):
    /// - "relaxed" (default): each cell's contact network with its disks'
    ///   fluctuations condensed out (the quasi-static stiffness);
    /// - "affine" (alias "material", the original code's): every contact at
    ///   k_n and k_t, no disk relaxes;
    /// - "blend": (1 − blend_weight)·relaxed + blend_weight·affine;
    /// - "fd": finite differences of each cell's own response (3 extra cell
    ///   evaluations per Gauss point, once per sub-step attempt or every
    ///   iteration, `tangent_every`);
    /// - "secant": Broyden updates per Gauss point over the affine tangent.
    pub tangent: TangentKind,
    /// `sliding`: tangential stiffness of sliding contacts in the relaxed
    /// tangent: "free" (none; symmetric) or "coulomb" (the consistent slider
    /// dF_s = ±tan φ dF_n; unsymmetric). Default "free".
    pub sliding: SlidingKind,
    /// `blend_weight`: weight of the affine tangent in "blend", in [0, 1]
    /// (default 0.15).
    pub blend_weight: f64,
    /// `fd_perturbation`: the finite-difference step as a fraction of the
    /// Gauss point's max|∇Δu_ij|, in (1e-6, 1] (default 0.1).
    pub fd_perturbation: f64,
    /// `tangent_every`: "iteration" (the relaxed, blend or FD tangent is
    /// recomputed at every evaluation; default: past the peak it leaves 4
    /// demo steps above 1e-2 against 9 for "attempt") or "attempt" (the
    /// tangent of the first iteration of a sub-step is reused by its later
    /// iterations: cheaper per iteration).
    pub tangent_every: FdEvery,
    /// `step_rule`: DEM steps per cell evaluation: "per_iteration"
    /// (n = max(⌊steps_per_strain·max|∇Δu|⌋, 2) from every iterate) or
    /// "per_attempt" (n fixed per cell from the first iteration of a sub-step;
    /// re-fixed only where the increment has more than doubled). Default
    /// "per_attempt".
    pub step_rule: StepRuleKind,
    /// `settle_ratio`: when a (sub-)step converges, every cell goes on
    /// stepping with its shape held until its unbalanced-force ratio is at
    /// most this (checked every 10 steps), so that the next step starts from
    /// cells near static equilibrium (`docs/model.md`, "Coupling"). 0 turns
    /// it off; otherwise in (0, 1).
    pub settle_ratio: f64,
    /// `settle_max_steps`: at most this many settling steps per cell and
    /// converged (sub-)step (default 5000), in [10, 1e7].
    pub settle_max_steps: u64,
    /// `line_search`: backtrack when a full correction increases ‖R‖ (at
    /// most 2 extra evaluations). Default false.
    pub line_search: bool,
    /// `secant_floor`: the secant stiffness along a probed direction is kept
    /// at or above this fraction of the base tangent's (default 0.05;
    /// negative values let the secant follow a softening cell).
    pub secant_floor: f64,
    /// `secant_base`: the cell tangent the secant updates start from and
    /// floor against: "affine" (default) or "relaxed".
    pub secant_base: SecantBase,
    /// `secant_min_step`: a probe shorter than this fraction of |∇Δu| does not
    /// update the secant (default 0.1: shorter ones measure DEM noise).
    pub secant_min_step: f64,
}

/// Tangent of the Newton iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TangentKind {
    /// The cells' affine tangent ("material" is accepted for it).
    #[serde(alias = "material")]
    Affine,
    /// The relaxed (condensed) tangent.
    Relaxed,
    /// Relaxed and affine blended.
    Blend,
    /// Finite differences of the cells' response.
    Fd,
    /// Broyden secant updates per Gauss point.
    Secant,
}

/// Base tangent of the secant updates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SecantBase {
    /// The affine tangent.
    Affine,
    /// The relaxed tangent.
    Relaxed,
}

/// Sliding contacts in the relaxed tangent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SlidingKind {
    /// No tangential stiffness.
    Free,
    /// The consistent Coulomb slider.
    Coulomb,
}

/// When the relaxed, blend or FD tangent is recomputed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FdEvery {
    /// Once per sub-step attempt.
    Attempt,
    /// At every evaluation.
    Iteration,
}

/// DEM step count rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepRuleKind {
    /// From every iterate.
    PerIteration,
    /// Fixed per sub-step attempt.
    PerAttempt,
}

impl Default for NewtonTable {
    fn default() -> Self {
        Self {
            criterion: CriterionKind::Force,
            tolerance: 1e-2,
            force_tolerance: 1e-2,
            max_iterations: 40,
            max_cuts: 4,
            aitken: true,
            accept_unconverged: false,
            tangent: TangentKind::Relaxed,
            sliding: SlidingKind::Free,
            blend_weight: 0.15,
            fd_perturbation: 0.1,
            tangent_every: FdEvery::Iteration,
            step_rule: StepRuleKind::PerAttempt,
            settle_ratio: 0.0,
            settle_max_steps: 5000,
            line_search: false,
            secant_floor: 0.05,
            secant_base: SecantBase::Affine,
            secant_min_step: 0.1,
        }
    }
}

/// Convergence criteria.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CriterionKind {
    /// ‖δu‖/‖Δu‖ < tolerance.
    Displacement,
    /// ‖R‖/‖f‖ < force_tolerance.
    Force,
    /// Both.
    Both,
    /// Either ratio below its tolerance.
    Either,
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

/// Smallest Newton tolerance: a ratio below it is below double precision.
pub const MIN_TOLERANCE: f64 = 1e-14;
/// Most Newton iterations per (sub-)step.
pub const MAX_ITERATIONS: usize = 1000;
/// Deepest step cutting (the smallest sub-step is 2^−20 of a step).
pub const MAX_CUTS: usize = 20;

/// A case-file error: names the file, the key and its line.
fn key_err(text: &str, source: &str, table: &str, key: &str, reason: String) -> anyhow::Error {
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
        if l.kind == LoadingKind::Hydrostatic {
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
        let n = &self.newton;
        if !(n.tolerance.is_finite() && n.tolerance > 0.0 && n.tolerance < 1.0) {
            return Err(key_err(
                text,
                source,
                "newton",
                "tolerance",
                format!("must be in (0, 1), found {:?}", n.tolerance),
            ));
        }
        if !(n.force_tolerance.is_finite() && n.force_tolerance > 0.0 && n.force_tolerance < 1.0) {
            return Err(key_err(
                text,
                source,
                "newton",
                "force_tolerance",
                format!("must be in (0, 1), found {:?}", n.force_tolerance),
            ));
        }
        if !(n.secant_floor.is_finite() && (-1.0..=1.0).contains(&n.secant_floor)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "secant_floor",
                format!("must be in [-1, 1], found {:?}", n.secant_floor),
            ));
        }
        if !(n.secant_min_step.is_finite() && (0.0..1.0).contains(&n.secant_min_step)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "secant_min_step",
                format!("must be in [0, 1), found {:?}", n.secant_min_step),
            ));
        }
        if !(n.blend_weight.is_finite() && (0.0..=1.0).contains(&n.blend_weight)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "blend_weight",
                format!("must be in [0, 1], found {}", n.blend_weight),
            ));
        }
        if let Err((key, reason)) = self.cell_options().validate() {
            return Err(key_err(text, source, "newton", key, reason));
        }
        if n.tolerance < MIN_TOLERANCE {
            return Err(key_err(
                text,
                source,
                "newton",
                "tolerance",
                format!(
                    "must be at least {MIN_TOLERANCE:e} (a ratio below double precision), found {:?}",
                    n.tolerance
                ),
            ));
        }
        if n.force_tolerance < MIN_TOLERANCE {
            return Err(key_err(
                text,
                source,
                "newton",
                "force_tolerance",
                format!(
                    "must be at least {MIN_TOLERANCE:e} (a ratio below double precision), found {:?}",
                    n.force_tolerance
                ),
            ));
        }
        if n.max_iterations == 0 || n.max_iterations > MAX_ITERATIONS {
            return Err(key_err(
                text,
                source,
                "newton",
                "max_iterations",
                format!(
                    "must be in 1..={MAX_ITERATIONS}, found {}",
                    n.max_iterations
                ),
            ));
        }
        if n.max_cuts > MAX_CUTS {
            return Err(key_err(
                text,
                source,
                "newton",
                "max_cuts",
                format!(
                    "must be in 0..={MAX_CUTS} (the smallest sub-step is 2^-max_cuts of a step), found {}",
                    n.max_cuts
                ),
            ));
        }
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

    /// Number of load steps: round(axial_strain / strain_per_step).
    pub fn steps(&self) -> usize {
        match self.loading.kind {
            LoadingKind::Hydrostatic => self.loading.steps.max(1),
            LoadingKind::Biaxial => (self.loading.axial_strain / self.loading.strain_per_step)
                .round()
                .max(1.0) as usize,
        }
    }

    /// The end pressure of a hydrostatic ramp, `None` for biaxial.
    pub fn hydrostatic_to(&self) -> Option<f64> {
        (self.loading.kind == LoadingKind::Hydrostatic).then_some(self.loading.final_pressure)
    }

    /// The Newton settings for the FEM solver.
    pub fn newton_settings(&self) -> fem::NewtonSettings {
        let n = &self.newton;
        let criterion = match n.criterion {
            CriterionKind::Displacement => fem::Criterion::Displacement { tol: n.tolerance },
            CriterionKind::Force => fem::Criterion::Force {
                tol: n.force_tolerance,
            },
            CriterionKind::Both => fem::Criterion::Both {
                displacement: n.tolerance,
                force: n.force_tolerance,
            },
            CriterionKind::Either => fem::Criterion::Either {
                displacement: n.tolerance,
                force: n.force_tolerance,
            },
        };
        fem::NewtonSettings {
            criterion,
            max_iterations: n.max_iterations,
            max_cuts: n.max_cuts,
            aitken: n.aitken,
            accept_unconverged: n.accept_unconverged,
            tangent: match n.tangent {
                TangentKind::Secant => fem::Tangent::Secant {
                    floor: n.secant_floor,
                    min_step: n.secant_min_step,
                },
                _ => fem::Tangent::Material,
            },
            line_search: n.line_search,
            ..Default::default()
        }
    }

    /// How the cells are evaluated (tangent and DEM step rule).
    pub fn cell_options(&self) -> multiscale::CellOptions {
        use multiscale::{CellTangent, StepRule};
        let n = &self.newton;
        let sliding = match n.sliding {
            SlidingKind::Free => dem::tangent::SlidingRule::Free,
            SlidingKind::Coulomb => dem::tangent::SlidingRule::Coulomb,
        };
        multiscale::CellOptions {
            tangent: match n.tangent {
                TangentKind::Affine => CellTangent::Affine,
                TangentKind::Secant if n.secant_base == SecantBase::Affine => CellTangent::Affine,
                TangentKind::Secant => CellTangent::Relaxed {
                    sliding,
                    per_iteration: n.tangent_every == FdEvery::Iteration,
                },
                TangentKind::Relaxed => CellTangent::Relaxed {
                    sliding,
                    per_iteration: n.tangent_every == FdEvery::Iteration,
                },
                TangentKind::Blend => CellTangent::Blend {
                    sliding,
                    weight: n.blend_weight,
                    per_iteration: n.tangent_every == FdEvery::Iteration,
                },
                TangentKind::Fd => CellTangent::FiniteDifference {
                    perturbation: n.fd_perturbation,
                    per_iteration: n.tangent_every == FdEvery::Iteration,
                },
            },
            steps: match n.step_rule {
                StepRuleKind::PerIteration => StepRule::PerIteration,
                StepRuleKind::PerAttempt => StepRule::PerAttempt,
            },
            settle: multiscale::Settle {
                ratio: n.settle_ratio,
                max_steps: n.settle_max_steps,
            },
        }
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
