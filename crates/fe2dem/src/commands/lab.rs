//! `fe2dem rve prepare | test | envelope` (issue 3).

use super::{bad, load_packing, read_material};
use crate::output::plot::{Chart, Series, line_chart};
use anyhow::Context;
use clap::{Args, Subcommand};
use dem::homogenize;
use dem::labtest;
use rayon::prelude::*;
use std::path::Path;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `rve prepare`. Every recipe knob can be overridden; the
/// defaults are the tuned recipe of the type (see `dem::prepare`).
#[derive(Debug, Args)]
pub struct PrepareArgs {
    /// Recipe type.
    #[arg(long = "type", value_enum)]
    pub kind: crate::cli::RveType,
    /// Target confining pressure (Pa).
    #[arg(long, allow_negative_numbers = true)]
    pub pressure: f64,
    /// Random seed of the cloud.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output `.pack`.
    #[arg(long)]
    pub out: PathBuf,
    /// Recipe knobs (each overrides the type's default).
    #[command(flatten)]
    pub knobs: Box<RecipeKnobs>,
    /// Material / DEM settings (TOML) replacing Table 1 defaults.
    #[arg(long)]
    pub material: Option<PathBuf>,
    /// After preparing, bring the cell isotropically (bonds intact) to this
    /// pressure (Pa), e.g. Case II's cell: `--pressure 10e6 --to-pressure 1e6`.
    #[arg(long, allow_negative_numbers = true)]
    pub to_pressure: Option<f64>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// The calibrated recipe of the type (`dem::prepare::Recipe::calibrated`:
    /// Table 2 and the single-cell P* over seeds 1–5, σ_xy relaxed) instead
    /// of the original defaults; the knobs below still override it.
    #[arg(long)]
    pub calibrated: bool,
}

/// The recipe knobs of `rve prepare`.
#[derive(Debug, Args)]
pub struct RecipeKnobs {
    /// Disks in the cloud, placeholders included (default 800).
    #[arg(long)]
    pub particles: Option<usize>,
    /// Fraction of placeholder (large) disks (default A 0.02, B 0).
    #[arg(long)]
    pub large_fraction: Option<f64>,
    /// Radius of the placeholders (m, default 0.015).
    #[arg(long)]
    pub large_radius: Option<f64>,
    /// Smallest ordinary radius (m, default 0.004).
    #[arg(long)]
    pub rmin: Option<f64>,
    /// Largest ordinary radius (m, default 0.006).
    #[arg(long)]
    pub rmax: Option<f64>,
    /// Solid fraction of the initial cloud (default 0.45).
    #[arg(long)]
    pub initial_solid_fraction: Option<f64>,
    /// Friction angle during compaction (degrees).
    #[arg(long)]
    pub compaction_friction: Option<f64>,
    /// Stage 2 goes to this fraction of the pressure (default 0.9).
    #[arg(long)]
    pub pre_fraction: Option<f64>,
    /// Local damping during preparation (kept in the saved cell; default 0.2).
    #[arg(long)]
    pub damping: Option<f64>,
    /// Servo: relative stress tolerance (default 1e-3).
    #[arg(long)]
    pub tol_stress: Option<f64>,
    /// Servo: unbalanced-force ratio tolerance (default 1e-3).
    #[arg(long)]
    pub tol_unbalanced: Option<f64>,
    /// Servo: strain-rate bound (1/s, default 1).
    #[arg(long)]
    pub max_rate: Option<f64>,
    /// Servo: gain (fraction of the affine correction per update, default 0.3).
    #[arg(long)]
    pub gain: Option<f64>,
    /// Servo: step budget per stage (default 3e6).
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// Servo: drive the shear stress σ_xy to zero as well (`true`/`false`;
    /// default false, true with `--calibrated`).
    #[arg(long)]
    pub relax_shear: Option<bool>,
}

/// `rve test …`
#[derive(Debug, Subcommand)]
pub enum TestCommand {
    /// Isotropic compression: p versus porosity change, and the knee P*.
    Isotropic(IsoArgs),
    /// Drained (or fixed-lateral) biaxial test, and the yield point C*.
    Biaxial(BiaxArgs),
}

/// Arguments of `rve test isotropic`.
#[derive(Debug, Args)]
pub struct IsoArgs {
    /// Packing.
    #[command(flatten)]
    pub packing: crate::cli::PackingArgs,
    /// Final pressure (Pa).
    #[arg(long, allow_negative_numbers = true)]
    pub p_max: f64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Equal pressure increments from the current mean stress to p-max.
    #[arg(long, default_value_t = 50)]
    pub increments: usize,
    /// Servo: unbalanced-force tolerance of each increment.
    #[arg(long, default_value_t = 1e-2)]
    pub tol_unbalanced: f64,
    /// Servo: relative stress tolerance.
    #[arg(long, default_value_t = 1e-3)]
    pub tol_stress: f64,
    /// Servo: strain-rate bound (1/s).
    #[arg(long, default_value_t = 1.0)]
    pub max_rate: f64,
    /// Servo: step budget per increment.
    #[arg(long, default_value_t = 2_000_000)]
    pub max_steps: u64,
    /// P*: the inelastic porosity reduction (beyond the elastic trend)
    /// that marks the knee (`dem::onset::knee`).
    #[arg(long, default_value_t = 0.005)]
    pub knee_offset: f64,
}

/// Arguments of `rve test biaxial`.
#[derive(Debug, Args, Clone)]
pub struct BiaxArgs {
    /// Packing.
    #[command(flatten)]
    pub packing: crate::cli::PackingArgs,
    /// Confining pressure σ3 (Pa); required unless `--lateral fixed`.
    #[arg(long, allow_negative_numbers = true)]
    pub sigma3: Option<f64>,
    /// Final axial strain.
    #[arg(long, allow_negative_numbers = true)]
    pub axial_strain: f64,
    /// Axial strain rate (1/s): L_yy = −rate; with dt it sets the strain per step.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub rate: f64,
    /// `fixed`: hold the lateral width instead of σ3 (σ3 is then output);
    /// `servo` (default): hold σ3.
    #[arg(long)]
    pub lateral: Option<String>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// A row every this much axial strain.
    #[arg(long, default_value_t = 1e-4)]
    pub record_every: f64,
    /// Hydrostatic curve of the same cell (a `curve.csv` of `rve test
    /// isotropic` starting at or below σ3): C* is where the test departs
    /// from it (`dem::onset::departure`); without it, the former rule (the
    /// test's own initial linear trend).
    #[arg(long)]
    pub hydrostatic: Option<PathBuf>,
    /// C* without a hydrostatic curve: relative departure threshold.
    #[arg(long, default_value_t = 0.1)]
    pub threshold: f64,
    /// C* without a hydrostatic curve: absolute departure threshold (porosity).
    #[arg(long, default_value_t = 2e-4)]
    pub abs_threshold: f64,
    /// C* against the hydrostatic curve: relative tolerance on the excess
    /// porosity reduction.
    #[arg(long, default_value_t = 0.25)]
    pub rel_tol: f64,
    /// C* against the hydrostatic curve: absolute tolerance (porosity).
    #[arg(long, default_value_t = 5e-4)]
    pub abs_tol: f64,
    /// Consolidation servo: unbalanced-force tolerance.
    #[arg(long, default_value_t = 1e-3)]
    pub tol_unbalanced: f64,
    /// Servo: strain-rate bound of the consolidation (1/s).
    #[arg(long, default_value_t = 1.0)]
    pub max_rate: f64,
    /// Shear as the cell is, without consolidating to σ3 first.
    #[arg(long)]
    pub no_consolidate: bool,
}

/// Arguments of `rve envelope`.
#[derive(Debug, Args)]
pub struct EnvelopeArgs {
    /// Packing.
    #[command(flatten)]
    pub packing: crate::cli::PackingArgs,
    /// Confining pressures (Pa), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        required = true
    )]
    pub sigma3: Vec<f64>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Final axial strain of every test.
    #[arg(long, default_value_t = 0.05)]
    pub axial_strain: f64,
    /// Axial strain rate (1/s).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Hydrostatic curve of the same cell for the C* criterion (starting
    /// at or below the lowest σ3); without it the envelope runs one: the
    /// cell brought to the lowest σ3, then compressed isotropically to
    /// `--reference-p-max` (folder `hydrostatic/`).
    #[arg(long)]
    pub hydrostatic: Option<PathBuf>,
    /// Final pressure of the hydrostatic reference the envelope runs (Pa).
    #[arg(long, default_value_t = 40e6)]
    pub reference_p_max: f64,
    /// C* against the hydrostatic curve: relative tolerance.
    #[arg(long, default_value_t = 0.25)]
    pub rel_tol: f64,
    /// C* against the hydrostatic curve: absolute tolerance (porosity).
    #[arg(long, default_value_t = 5e-4)]
    pub abs_tol: f64,
    /// Yield-line fit: `linear`, `bilinear` (two lines; P* from the
    /// high-p line) or `auto` (bilinear when it has a rising and a falling
    /// line and at least 5 points, else linear).
    #[arg(long, default_value = "auto")]
    pub fit: String,
    /// C*: relative departure threshold.
    #[arg(long, default_value_t = 0.1)]
    pub threshold: f64,
    /// C*: absolute departure threshold (porosity).
    #[arg(long, default_value_t = 2e-4)]
    pub abs_threshold: f64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// `rve prepare`.
pub fn prepare(a: PrepareArgs) -> anyhow::Result<()> {
    use dem::prepare::{CellType, Recipe};
    if !(a.pressure > 0.0 && a.pressure.is_finite()) {
        return Err(bad(format!(
            "--pressure must be a positive pressure in Pa, found {}",
            a.pressure
        )));
    }
    if let Some(p) = a.to_pressure
        && !(p > 0.0 && p.is_finite())
    {
        return Err(bad(format!(
            "--to-pressure must be a positive pressure in Pa, found {p}"
        )));
    }
    let kind = match a.kind {
        crate::cli::RveType::A => CellType::A,
        crate::cli::RveType::B => CellType::B,
    };
    let mut r = if a.calibrated {
        Recipe::calibrated(kind, a.pressure, a.seed)
    } else {
        Recipe::new(kind, a.pressure, a.seed)
    };
    if let Some(m) = &a.material {
        let m = read_material(m, None)?;
        r.material = m.material;
        r.dem = m.dem;
    }
    macro_rules! set {
        ($($field:ident).+ = $opt:expr) => {
            if let Some(v) = $opt {
                r.$($field).+ = v;
            }
        };
    }
    set!(particles = a.knobs.particles);
    set!(large_fraction = a.knobs.large_fraction);
    set!(large_radius = a.knobs.large_radius);
    set!(rmin = a.knobs.rmin);
    set!(rmax = a.knobs.rmax);
    set!(initial_solid_fraction = a.knobs.initial_solid_fraction);
    set!(compaction_friction = a.knobs.compaction_friction);
    set!(pre_fraction = a.knobs.pre_fraction);
    set!(damping = a.knobs.damping);
    set!(servo.tol_stress = a.knobs.tol_stress);
    set!(servo.tol_unbalanced = a.knobs.tol_unbalanced);
    set!(servo.max_rate = a.knobs.max_rate);
    set!(servo.gain = a.knobs.gain);
    set!(servo.max_steps = a.knobs.max_steps);
    set!(servo.relax_shear = a.knobs.relax_shear);
    r.validate().map_err(bad)?;
    let t0 = Instant::now();
    let (mut rve, report) = dem::prepare::prepare(&r, &mut |m| tracing::info!("{m}"))
        .map_err(|e| bad(e.to_string()))?;
    if let Some(p) = a.to_pressure {
        let mut stepper = dem::Stepper::new();
        let b0 = rve.breaks.total();
        let rep = dem::control::isotropic(&mut rve, &mut stepper, p, r.servo)
            .map_err(|e| bad(format!("bringing the prepared cell to {p:.4e} Pa: {e}")))?;
        tracing::info!(
            "brought to {p:.4e} Pa in {} steps, {} bonds broken",
            rep.steps,
            rve.breaks.total() - b0
        );
    }
    dem::packing::save_pack(&rve, &a.out)?;
    let s = homogenize::summary(&rve);
    tracing::info!(
        "prepared in {:.1} s ({} steps in all)",
        t0.elapsed().as_secs_f64(),
        rve.steps
    );
    if a.json {
        println!(
            "{}",
            serde_json::json!({"summary": s, "report": report, "recipe": r})
        );
    } else {
        super::print_summary(&s);
        println!(
            "removed:      {} placeholders, {} rattlers; compaction porosity {:.4}",
            report.large_removed, report.rattlers_removed, report.compaction_porosity
        );
    }
    Ok(())
}

/// `rve test`.
pub fn test(t: TestCommand) -> anyhow::Result<()> {
    match t {
        TestCommand::Isotropic(a) => isotropic(a),
        TestCommand::Biaxial(a) => {
            let (res, s3) = biaxial(&a, true)?;
            match res.yield_index {
                Some(k) => {
                    let r = &res.rows[k];
                    println!(
                        "C*: eps1 {:.5} p {:.6e} q {:.6e} (sigma3 {})",
                        r.eps1,
                        r.p,
                        r.q,
                        s3.map(|v| format!("{v:.4e}")).unwrap_or("free".into())
                    );
                }
                None => println!("C*: none"),
            }
            Ok(())
        }
    }
}

fn write_curve(dir: &Path, rows: &[labtest::Row]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("curve.csv");
    std::fs::write(&path, labtest::curve_csv(rows))
        .with_context(|| format!("writing {}", path.display()))
}

fn isotropic(a: IsoArgs) -> anyhow::Result<()> {
    if !(a.p_max > 0.0 && a.p_max.is_finite()) {
        return Err(bad(format!(
            "--p-max must be a positive pressure in Pa, found {}",
            a.p_max
        )));
    }
    if a.increments == 0 {
        return Err(bad("--increments must be at least 1"));
    }
    let mut rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    let mut o = labtest::IsoOptions::new(a.p_max);
    o.increments = a.increments;
    o.knee_offset = a.knee_offset;
    o.servo.tol_unbalanced = a.tol_unbalanced;
    o.servo.tol_stress = a.tol_stress;
    o.servo.max_rate = a.max_rate;
    o.servo.max_steps = a.max_steps;
    o.servo.validate().map_err(bad)?;
    let res = labtest::isotropic(&mut rve, &o, &mut |m| tracing::info!("{m}"));
    write_curve(&a.out, &res.rows)?;
    let n0 = res.rows[0].porosity;
    let chart = Chart {
        title: "Isotropic compression".into(),
        x_label: "porosity change".into(),
        y_label: "p (MPa)".into(),
        series: vec![Series {
            name: "p".into(),
            points: res
                .rows
                .iter()
                .map(|r| (n0 - r.porosity, r.p / 1e6))
                .collect(),
        }],
        vlines: Vec::new(),
    };
    plot_or_warn(&a.out.join("isotropic.png"), &chart);
    if let Some(e) = res.failure {
        return Err(bad(format!(
            "the isotropic test stopped before {:.4e} Pa ({} rows written): {e}",
            a.p_max,
            res.rows.len()
        )));
    }
    match res.p_star {
        Some(p) => println!("P*: {p:.6e}"),
        None => println!("P*: none (no knee up to {:.4e} Pa)", a.p_max),
    }
    Ok(())
}

fn read_hydrostatic(path: &Path) -> anyhow::Result<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path).map_err(|e| dem::error::InputError::Io {
        source_name: path.display().to_string(),
        err: e,
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            bad(format!(
                "{}: no `{name}` column in the header (a curve.csv of `rve test isotropic` is expected)",
                path.display()
            ))
        })
    };
    let (cp, cn) = (col("p")?, col("porosity")?);
    let mut out = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let v: Vec<&str> = l.split(',').collect();
        let num = |c: usize| -> anyhow::Result<f64> {
            v.get(c).and_then(|t| t.trim().parse().ok()).ok_or_else(|| {
                bad(format!(
                    "{}:{}: not a number in column {}",
                    path.display(),
                    i + 2,
                    c + 1
                ))
            })
        };
        out.push((num(cp)?, num(cn)?));
    }
    if out.len() < 2 {
        return Err(bad(format!("{}: fewer than 2 rows", path.display())));
    }
    Ok(out)
}

/// A hydrostatic reference must start at or below σ3 (within the servo's
/// tolerance, 1e-3).
fn check_reference_start(h: &[(f64, f64)], s3: f64) -> anyhow::Result<()> {
    let start = h.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
    if start > s3 * (1.0 + 1e-3) + 1.0 {
        return Err(bad(format!(
            "the hydrostatic curve starts at p = {start:.4e} Pa, above sigma3 = {s3:.4e} Pa: \
             run it from a cell brought to sigma3 or below (rve prepare --to-pressure)"
        )));
    }
    Ok(())
}

fn biax_options(a: &BiaxArgs) -> anyhow::Result<labtest::BiaxOptions> {
    let fixed = match a.lateral.as_deref() {
        None | Some("servo") | Some("stress") => false,
        Some("fixed") => true,
        Some(o) => {
            return Err(bad(format!(
                "--lateral must be `fixed` or `servo`, found `{o}`"
            )));
        }
    };
    let lateral = if fixed {
        labtest::Lateral::Fixed
    } else {
        match a.sigma3 {
            Some(s) if s > 0.0 && s.is_finite() => labtest::Lateral::Servo(s),
            Some(s) => {
                return Err(bad(format!(
                    "--sigma3 must be a positive pressure in Pa, found {s}"
                )));
            }
            None => return Err(bad("--sigma3 is required unless --lateral fixed")),
        }
    };
    if !(a.axial_strain > 0.0 && a.axial_strain < 1.0) {
        return Err(bad(format!(
            "--axial-strain must be in (0, 1), found {}",
            a.axial_strain
        )));
    }
    if !(a.rate > 0.0 && a.rate.is_finite()) {
        return Err(bad(format!("--rate must be > 0 (1/s), found {}", a.rate)));
    }
    if a.record_every.is_nan() || a.record_every <= 0.0 {
        return Err(bad("--record-every must be > 0"));
    }
    let mut o = labtest::BiaxOptions::new(lateral, a.axial_strain);
    o.rate = a.rate;
    o.record_every = a.record_every;
    o.threshold = a.threshold;
    o.abs_threshold = a.abs_threshold;
    o.departure = dem::onset::DepartureRule {
        rel_tol: a.rel_tol,
        abs_tol: a.abs_tol,
    };
    if !(a.rel_tol >= 0.0 && a.abs_tol >= 0.0) {
        return Err(bad("--rel-tol and --abs-tol must be ≥ 0"));
    }
    o.servo.tol_unbalanced = a.tol_unbalanced;
    o.servo.max_rate = a.max_rate;
    o.consolidate = !a.no_consolidate;
    o.servo.validate().map_err(bad)?;
    Ok(o)
}

/// Run one biaxial test and write its folder. Returns the result and σ3.
fn biaxial(a: &BiaxArgs, print_log: bool) -> anyhow::Result<(labtest::BiaxResult, Option<f64>)> {
    let o = biax_options(a)?;
    let hydro = a.hydrostatic.as_deref().map(read_hydrostatic).transpose()?;
    if let (Some(h), labtest::Lateral::Servo(s3)) = (&hydro, o.lateral) {
        check_reference_start(h, s3)?;
    }
    let rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    run_biaxial(rve, &o, hydro.as_deref(), &a.out, print_log)
}

fn run_biaxial(
    mut rve: dem::Rve,
    o: &labtest::BiaxOptions,
    hydro: Option<&[(f64, f64)]>,
    out: &Path,
    print_log: bool,
) -> anyhow::Result<(labtest::BiaxResult, Option<f64>)> {
    let s3 = match o.lateral {
        labtest::Lateral::Servo(s) => Some(s),
        labtest::Lateral::Fixed => None,
    };
    let tag = s3.map(|v| format!("sigma3 {v:.3e}: ")).unwrap_or_default();
    let res = labtest::biaxial(&mut rve, o, hydro, &mut |m| {
        if print_log {
            tracing::info!("{tag}{m}")
        } else {
            tracing::debug!("{tag}{m}")
        }
    })
    .map_err(|e| bad(format!("{tag}{e}")))?;
    write_curve(out, &res.rows)?;
    let mut vlines = Vec::new();
    if let Some(k) = res.yield_index {
        vlines.push((res.rows[k].eps1, "C*".to_string()));
    }
    let q = Chart {
        title: "Biaxial test".into(),
        x_label: "axial strain".into(),
        y_label: "q (MPa)".into(),
        series: vec![Series {
            name: "q".into(),
            points: res.rows.iter().map(|r| (r.eps1, r.q / 1e6)).collect(),
        }],
        vlines: vlines.clone(),
    };
    plot_or_warn(&out.join("q_eps1.png"), &q);
    let n0 = res.rows[0].porosity;
    let por = Chart {
        title: "Porosity reduction".into(),
        x_label: "p (MPa)".into(),
        y_label: "porosity change".into(),
        series: vec![Series {
            name: "biaxial".into(),
            points: res
                .rows
                .iter()
                .map(|r| (r.p / 1e6, n0 - r.porosity))
                .collect(),
        }],
        vlines: res
            .yield_index
            .map(|k| vec![(res.rows[k].p / 1e6, "C*".to_string())])
            .unwrap_or_default(),
    };
    plot_or_warn(&out.join("porosity_p.png"), &por);
    let deb = Chart {
        title: "Debonding".into(),
        x_label: "axial strain".into(),
        y_label: "broken bonds".into(),
        series: vec![Series {
            name: "debonded".into(),
            points: res
                .rows
                .iter()
                .map(|r| (r.eps1, r.debonded as f64))
                .collect(),
        }],
        vlines,
    };
    plot_or_warn(&out.join("debonded_eps1.png"), &deb);
    if s3.is_some() {
        tracing::debug!("{tag}largest sigma3 error {:.2e}", res.sigma3_error);
    }
    Ok((res, s3))
}

fn plot_or_warn(path: &Path, chart: &Chart) {
    if let Err(e) = line_chart(path, chart) {
        tracing::warn!("could not draw {}: {e:#}", path.display());
    }
}

/// The hydrostatic reference of an envelope: a copy of the cell brought
/// isotropically to `p0` (the lowest σ3), then `rve test isotropic` to
/// `p_max`, written to `dir/curve.csv`. Returns its (p, porosity) rows.
fn hydrostatic_reference(
    rve: &dem::Rve,
    p0: f64,
    p_max: f64,
    dir: &Path,
) -> anyhow::Result<Vec<(f64, f64)>> {
    if !(p_max > p0 && p_max.is_finite()) {
        return Err(bad(format!(
            "--reference-p-max ({p_max:.4e} Pa) must be above the lowest sigma3 ({p0:.4e} Pa)"
        )));
    }
    let mut cell = rve.clone();
    let o = labtest::IsoOptions::new(p_max);
    let mut stepper = dem::Stepper::new();
    dem::control::isotropic(&mut cell, &mut stepper, p0, o.servo).map_err(|e| {
        bad(format!(
            "bringing the cell to {p0:.4e} Pa for the hydrostatic reference: {e}"
        ))
    })?;
    let res = labtest::isotropic(&mut cell, &o, &mut |m| tracing::debug!("hydrostatic: {m}"));
    write_curve(dir, &res.rows)?;
    if let Some(e) = res.failure {
        return Err(bad(format!("the hydrostatic reference stopped: {e}")));
    }
    match res.p_star {
        Some(p) => println!("hydrostatic reference from {p0:.4e} Pa: P* {p:.6e}"),
        None => println!("hydrostatic reference from {p0:.4e} Pa: no P* up to {p_max:.4e} Pa"),
    }
    Ok(res.rows.iter().map(|r| (r.p, r.porosity)).collect())
}

/// `rve envelope`.
pub fn envelope(a: EnvelopeArgs) -> anyhow::Result<()> {
    if a.sigma3.is_empty() {
        return Err(bad("--sigma3 needs at least one pressure"));
    }
    let fit = a.fit.as_str();
    if !matches!(fit, "auto" | "linear" | "bilinear") {
        return Err(bad(format!(
            "--fit must be `auto`, `linear` or `bilinear`, found `{fit}`"
        )));
    }
    let template = BiaxArgs {
        packing: a.packing.clone(),
        sigma3: Some(a.sigma3[0]),
        axial_strain: a.axial_strain,
        rate: a.rate,
        lateral: None,
        out: a.out.clone(),
        record_every: 1e-4,
        hydrostatic: None,
        threshold: a.threshold,
        abs_threshold: a.abs_threshold,
        rel_tol: a.rel_tol,
        abs_tol: a.abs_tol,
        tol_unbalanced: 1e-3,
        max_rate: 1.0,
        no_consolidate: false,
    };
    let mut opts = Vec::new();
    for &s in &a.sigma3 {
        let mut t = template.clone();
        t.sigma3 = Some(s);
        opts.push(biax_options(&t)?);
    }
    let rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let s3min = a.sigma3.iter().copied().fold(f64::INFINITY, f64::min);
    let hydro = match a.hydrostatic.as_deref() {
        Some(h) => read_hydrostatic(h)?,
        None => hydrostatic_reference(&rve, s3min, a.reference_p_max, &a.out.join("hydrostatic"))?,
    };
    check_reference_start(&hydro, s3min)?;
    let hydro = Some(hydro);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()?;
    let t0 = Instant::now();
    let results: Vec<anyhow::Result<(labtest::BiaxResult, Option<f64>)>> = pool.install(|| {
        opts.par_iter()
            .zip(a.sigma3.par_iter())
            .map(|(o, s)| {
                let dir = a.out.join(format!("sigma3_{s:e}"));
                let r = run_biaxial(rve.clone(), o, hydro.as_deref(), &dir, false);
                if r.is_ok() {
                    tracing::info!("sigma3 {s:.3e} Pa done");
                }
                r
            })
            .collect()
    });
    let mut pts = Vec::new();
    let mut table = String::from("sigma3,p,q,eps1,porosity_change,debonded\n");
    for (res, &s) in results.into_iter().zip(&a.sigma3) {
        let (res, _) = res?;
        match res.yield_index {
            Some(k) => {
                let r = &res.rows[k];
                let dn = res.rows[0].porosity - r.porosity;
                table.push_str(&format!(
                    "{s:e},{:e},{:e},{:e},{dn:e},{}\n",
                    r.p, r.q, r.eps1, r.debonded
                ));
                println!(
                    "sigma3 {s:.4e}: C* at eps1 {:.5}, p {:.6e}, q {:.6e}",
                    r.eps1, r.p, r.q
                );
                pts.push((r.p, r.q));
            }
            None => println!(
                "sigma3 {s:.4e}: no yield point up to eps1 {}",
                a.axial_strain
            ),
        }
    }
    tracing::info!(
        "{} tests in {:.1} s",
        a.sigma3.len(),
        t0.elapsed().as_secs_f64()
    );
    std::fs::write(a.out.join("envelope.csv"), table)?;
    let lin = labtest::fit_line(&pts);
    let two = if pts.len() >= 4 {
        labtest::fit_two_lines(&pts)
    } else {
        None
    };
    if let Some(l) = lin {
        println!(
            "linear fit: q = {:.6e} + {:.6e} p, p-intercept {:.6e} Pa",
            l.a,
            l.b,
            l.p_intercept()
        );
    }
    if let Some((l1, l2, meet)) = two {
        println!(
            "two lines: q = {:.6e} + {:.6e} p (low p), q = {:.6e} + {:.6e} p (high p), meeting at p = {meet:.6e} Pa, p-intercept {:.6e} Pa",
            l1.a,
            l1.b,
            l2.a,
            l2.b,
            l2.p_intercept()
        );
    }
    let use_two = match fit {
        "bilinear" => true,
        "linear" => false,
        _ => two.is_some_and(|(l1, l2, _)| pts.len() >= 5 && l1.b > 0.0 && l2.b < 0.0),
    };
    let mut series = vec![Series {
        name: "C*".into(),
        points: pts.iter().map(|p| (p.0 / 1e6, p.1 / 1e6)).collect(),
    }];
    let p_star = if use_two {
        let (l1, l2, meet) =
            two.ok_or_else(|| bad("a two-line fit needs at least 4 yield points (2 per line)"))?;
        let pmin = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let ps = l2.p_intercept();
        series.push(Series {
            name: "fit".into(),
            points: vec![
                (pmin / 1e6, (l1.a + l1.b * pmin) / 1e6),
                (meet / 1e6, (l1.a + l1.b * meet) / 1e6),
                (ps / 1e6, 0.0),
            ],
        });
        ps
    } else {
        let l = lin.ok_or_else(|| {
            bad("the envelope needs at least 2 yield points with different p for a fit")
        })?;
        let pmin = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let ps = l.p_intercept();
        series.push(Series {
            name: "fit".into(),
            points: vec![(pmin / 1e6, (l.a + l.b * pmin) / 1e6), (ps / 1e6, 0.0)],
        });
        ps
    };
    let chart = Chart {
        title: "Yield envelope".into(),
        x_label: "p (MPa)".into(),
        y_label: "q (MPa)".into(),
        series,
        vlines: Vec::new(),
    };
    plot_or_warn(&a.out.join("envelope.png"), &chart);
    println!("P*: {p_star:.6e}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference_dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../dem/tests/data/yade-rve-A")
    }

    /// `fe2dem rve test biaxial --lateral fixed --rate 1` on the YADE cell
    /// reproduces YADE's curve (σ1, σ3 within 0.5 % up to 0.8 % strain).
    #[test]
    fn biaxial_fixed_cli_reproduces_yade() {
        let dir = reference_dir();
        let out = std::env::temp_dir().join(format!("fe2dem-lab-test-{}", std::process::id()));
        let args = BiaxArgs {
            packing: crate::cli::PackingArgs {
                packing: dir.join("packing.xyr"),
                material: Some(dir.join("material.toml")),
            },
            sigma3: None,
            axial_strain: 0.008,
            rate: 1.0,
            lateral: Some("fixed".into()),
            out: out.clone(),
            record_every: 1e-4,
            hydrostatic: None,
            threshold: 0.1,
            abs_threshold: 2e-4,
            rel_tol: 0.25,
            abs_tol: 5e-4,
            tol_unbalanced: 1e-3,
            max_rate: 1.0,
            no_consolidate: false,
        };
        test(TestCommand::Biaxial(args)).unwrap();
        let ours = std::fs::read_to_string(out.join("curve.csv")).unwrap();
        let mut lines = ours.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(
            &header[..7],
            &["eps1", "sigma1", "sigma3", "p", "q", "porosity", "debonded"]
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|t| t.parse().unwrap()).collect())
            .collect();
        let yade = std::fs::read_to_string(dir.join("biaxial_fixed.csv")).unwrap();
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for l in yade
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("iter"))
        {
            let v: Vec<f64> = l.split(',').map(|t| t.trim().parse().unwrap()).collect();
            if v[5] == 0.0 || v[5] > 0.008 {
                continue;
            }
            let r = rows
                .iter()
                .find(|r| (r[0] - v[5]).abs() < 1e-9)
                .expect("a row at YADE's strain");
            worst = worst
                .max((r[1] - v[6]).abs() / v[6])
                .max((r[2] - v[7]).abs() / v[7]);
            n += 1;
        }
        let _ = std::fs::remove_dir_all(&out);
        assert!(n >= 75);
        assert!(worst < 5e-3, "worst gap {worst}");
    }

    #[test]
    fn bad_input_is_exit_status_2() {
        let dir = reference_dir();
        let mut args = BiaxArgs {
            packing: crate::cli::PackingArgs {
                packing: dir.join("packing.xyr"),
                material: Some(dir.join("material.toml")),
            },
            sigma3: Some(-1.0),
            axial_strain: 0.01,
            rate: 1.0,
            lateral: None,
            out: std::env::temp_dir().join("fe2dem-never-written"),
            record_every: 1e-4,
            hydrostatic: None,
            threshold: 0.1,
            abs_threshold: 2e-4,
            rel_tol: 0.25,
            abs_tol: 5e-4,
            tol_unbalanced: 1e-3,
            max_rate: 1.0,
            no_consolidate: false,
        };
        let e = test(TestCommand::Biaxial(args.clone())).unwrap_err();
        assert_eq!(super::super::exit_code(&e), 2, "{e}");
        args.sigma3 = Some(1e6);
        args.lateral = Some("sideways".into());
        let e = test(TestCommand::Biaxial(args.clone())).unwrap_err();
        assert_eq!(super::super::exit_code(&e), 2, "{e}");
        args.lateral = None;
        args.packing.packing = dir.join("no-such-file.pack");
        let e = test(TestCommand::Biaxial(args)).unwrap_err();
        assert_eq!(super::super::exit_code(&e), 2, "{e:#}");
    }
}
