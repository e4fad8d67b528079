//! `fe2dem rve prepare | test | envelope | plot` (issue 3).

use clap::{Args, Subcommand};
use std::path::PathBuf;

/// Arguments of `rve prepare`.
#[derive(Debug, Args)]
pub struct PrepareArgs {
    /// Recipe type.
    #[arg(long = "type", value_enum)]
    pub kind: crate::cli::RveType,
    /// Target confining pressure (Pa).
    #[arg(long)]
    pub pressure: f64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output `.pack`.
    #[arg(long)]
    pub out: PathBuf,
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
pub fn prepare(_a: PrepareArgs) -> anyhow::Result<()> {
    anyhow::bail!("`rve prepare` is not implemented yet in this version (issue 3)")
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
