//! `fe2dem rve prepare | test | envelope | plot` (issue 3).

use super::{bad, read_material};
use clap::{Args, Subcommand};
use dem::homogenize;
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
}

/// `rve test …`
#[derive(Debug, Subcommand)]
pub enum TestCommand {
    /// Isotropic compression: p versus porosity change.
    Isotropic {
        /// Packing.
        #[command(flatten)]
        packing: crate::cli::PackingArgs,
        /// Final pressure (Pa).
        #[arg(long)]
        p_max: f64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Drained (or fixed-lateral) biaxial test.
    Biaxial {
        /// Packing.
        #[command(flatten)]
        packing: crate::cli::PackingArgs,
        /// Confining pressure σ3 (Pa).
        #[arg(long)]
        sigma3: Option<f64>,
        /// Final axial strain.
        #[arg(long)]
        axial_strain: f64,
        /// Axial strain rate (1/s).
        #[arg(long)]
        rate: Option<f64>,
        /// `fixed`: hold the lateral width instead of σ3.
        #[arg(long)]
        lateral: Option<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Arguments of `rve envelope`.
#[derive(Debug, Args)]
pub struct EnvelopeArgs {
    /// Packing.
    #[arg(long)]
    pub packing: PathBuf,
    /// Confining pressures (Pa), comma separated.
    #[arg(long, value_delimiter = ',')]
    pub sigma3: Vec<f64>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `rve plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Packing.
    pub file: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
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
    let mut r = Recipe::new(kind, a.pressure, a.seed);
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
    set!(particles = a.particles);
    set!(large_fraction = a.large_fraction);
    set!(large_radius = a.large_radius);
    set!(rmin = a.rmin);
    set!(rmax = a.rmax);
    set!(initial_solid_fraction = a.initial_solid_fraction);
    set!(compaction_friction = a.compaction_friction);
    set!(pre_fraction = a.pre_fraction);
    set!(damping = a.damping);
    set!(servo.tol_stress = a.tol_stress);
    set!(servo.tol_unbalanced = a.tol_unbalanced);
    set!(servo.max_rate = a.max_rate);
    set!(servo.gain = a.gain);
    set!(servo.max_steps = a.max_steps);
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
        println!("particles:    {}", s.particles);
        println!("contacts:     {}", s.contacts);
        println!("bonds:        {}", s.bonds);
        println!("porosity:     {:.4}", s.porosity);
        println!("coordination: {:.3}", s.coordination);
        println!("rattlers:     {}", s.rattlers);
        println!(
            "stress (Pa, compression +): xx {:.4e}  yy {:.4e}  xy {:.4e}",
            s.stress[0][0], s.stress[1][1], s.stress[0][1]
        );
        println!("unbalanced:   {:.3e}", s.unbalanced);
        println!(
            "removed:      {} placeholders, {} rattlers; compaction porosity {:.4}",
            report.large_removed, report.rattlers_removed, report.compaction_porosity
        );
    }
    Ok(())
}

/// `rve test`.
pub fn test(_t: TestCommand) -> anyhow::Result<()> {
    anyhow::bail!("`rve test` is not implemented yet in this version (issue 3)")
}

/// `rve envelope`.
pub fn envelope(_a: EnvelopeArgs) -> anyhow::Result<()> {
    anyhow::bail!("`rve envelope` is not implemented yet in this version (issue 3)")
}

/// `rve plot`.
pub fn plot(_a: PlotArgs) -> anyhow::Result<()> {
    anyhow::bail!("`rve plot` is not implemented yet in this version (issue 3)")
}
