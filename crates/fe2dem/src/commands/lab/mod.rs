//! `fe2dem rve prepare | test | envelope`: their arguments here, one file
//! per command (`prepare`, `isotropic`, `biaxial`, `envelope`).

mod biaxial;
mod envelope;
mod isotropic;
mod prepare;
#[cfg(test)]
mod tests;

pub use biaxial::biax_options;
pub use envelope::{
    CStar, EnvelopeFit, EnvelopeOptions, EnvelopeResult, EnvelopeTest, Fit, Reference, Stage,
    envelope, envelope_data, envelope_options,
};
pub use isotropic::{check_reference_start, iso_options, read_hydrostatic};
pub use prepare::prepare;

use crate::output::plot::{Chart, line_chart};
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

/// Which packing and material a command works on.
#[derive(Debug, Args, Clone)]
pub struct PackingArgs {
    /// A `.pack` file, or a `.xyr` file (then `--material` gives its material).
    #[arg(long)]
    pub packing: PathBuf,
    /// Material / DEM settings (TOML with [material] and [dem]) overriding the packing's.
    #[arg(long)]
    pub material: Option<PathBuf>,
}

/// Cell preparation recipe types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RveType {
    /// Loose, with macro-pores (the paper's type A).
    #[value(name = "A")]
    A,
    /// Dense (the paper's type B).
    #[value(name = "B")]
    B,
}

/// Arguments of `rve prepare`. Every recipe knob can be overridden; the
/// defaults are the tuned recipe of the type (see `dem::prepare`).
#[derive(Debug, Args)]
pub struct PrepareArgs {
    /// Recipe type.
    #[arg(long = "type", value_enum)]
    pub kind: RveType,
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
    /// Fraction of placeholder (large) disks (default A 0.02, B 0.0025).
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
    pub packing: PackingArgs,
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
    pub packing: PackingArgs,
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
    pub packing: PackingArgs,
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

/// `rve test`.
pub fn test(t: TestCommand) -> anyhow::Result<()> {
    match t {
        TestCommand::Isotropic(a) => isotropic::isotropic(a),
        TestCommand::Biaxial(a) => {
            let (res, s3) = biaxial::biaxial(&a, true)?;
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

/// Draws a chart, or warns when it cannot.
fn plot_or_warn(path: &Path, chart: &Chart) {
    if let Err(e) = line_chart(path, chart) {
        tracing::warn!("could not draw {}: {e:#}", path.display());
    }
}
