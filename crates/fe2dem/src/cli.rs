//! Command-line interface (`docs/cli.md`). Keep names stable: scripts rely on them.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// fe2dem — hierarchical multiscale FEM×DEM for cemented granular rock.
#[derive(Debug, Parser)]
#[command(name = "fe2dem", version, about)]
pub struct Cli {
    /// Log more (repeat for more detail).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

/// Top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the built-in demo: a reduced Case I, a few minutes on 2 cores.
    ///
    /// The case is cases/demo.toml: 4 × 4 Q8 with the built-in YADE type-A
    /// cell at its 64 Gauss points, c_v = 5 %, σ3 = 10 MPa, 0.1 % per load
    /// step to 3 %; the first peak near ε1 = 1.9 %.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "runs/demo")]
        out: PathBuf,
        /// Do not write the report (figures, report.md) at the end.
        #[arg(long)]
        no_report: bool,
    },
    /// Run a multiscale case file.
    Run {
        /// The case file (TOML).
        case: PathBuf,
        /// Output folder (default runs/<case name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Continue a killed or failed run from its last checkpoint (only
        /// [newton], [output] except history_points, loading.axial_strain,
        /// name and description may have changed).
        #[arg(long, conflicts_with = "overwrite")]
        resume: bool,
        /// Clear the output folder first; only a folder that holds an
        /// fe2dem run (its case.toml and run.log) is cleared.
        #[arg(long)]
        overwrite: bool,
        /// Run even when the work estimate is above the limit (README,
        /// "Limits"); the memory limit is never overridden.
        #[arg(long)]
        force: bool,
        /// Do not write the report (figures, report.md) at the end.
        #[arg(long)]
        no_report: bool,
        /// Stop (as if killed, after writing that step's checkpoint) after N
        /// load steps of this invocation; for testing restarts.
        #[arg(long, hide = true)]
        stop_after: Option<usize>,
    },
    /// Work with single cells (RVEs).
    #[command(subcommand)]
    Rve(RveCommand),
    /// Figures and summary of a finished run.
    Report {
        /// The run folder (writes RUN_DIR/report.md and RUN_DIR/figures/).
        #[arg(required_unless_present = "compare")]
        run_dir: Option<PathBuf>,
        /// Overlay two runs (e.g. the mesh study, paper Fig. 23).
        #[arg(long, num_args = 2, value_names = ["RUN_A", "RUN_B"], conflicts_with = "run_dir")]
        compare: Option<Vec<PathBuf>>,
        /// Output folder of `--compare` (default RUN_A/compare).
        #[arg(long, requires = "compare")]
        out: Option<PathBuf>,
        /// Hydrostatic curve for C* (`global.csv` of a hydrostatic run or
        /// `curve.csv` of `rve test isotropic`, starting at or below σ3).
        #[arg(long, conflicts_with = "compare")]
        hydrostatic: Option<PathBuf>,
    },
    /// Benchmarks; each prints its headline figure on its last line.
    #[command(subcommand)]
    Bench(BenchCommand),
}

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

/// `fe2dem rve …`
#[derive(Debug, Subcommand)]
pub enum RveCommand {
    /// Import a `.xyr` text packing into a native `.pack`.
    Import {
        /// The `.xyr` file.
        file: PathBuf,
        /// Material and DEM settings (TOML).
        #[arg(long)]
        material: Option<PathBuf>,
        /// Bond every overlapping pair instead of reading `bond` lines.
        #[arg(long)]
        cement: bool,
        /// The `.pack` to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Rewrite `.pack` files in the current format (with a checksum), in place.
    Upgrade {
        /// The `.pack` files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Export a `.pack` as `.xyr` text.
    Export {
        /// The `.pack` file.
        file: PathBuf,
        /// The `.xyr` to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print particles, contacts, bonds, porosity, coordination, stress.
    Info {
        /// A `.pack` or `.xyr` file.
        file: PathBuf,
        /// Material for a `.xyr` file.
        #[arg(long)]
        material: Option<PathBuf>,
        /// One JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Prepare a dual-porosity cell (paper §2.1.2).
    Prepare(crate::commands::lab::PrepareArgs),
    /// Single-cell laboratory tests.
    #[command(subcommand)]
    Test(crate::commands::lab::TestCommand),
    /// A series of drained biaxial tests and the fitted yield envelope.
    Envelope(crate::commands::lab::EnvelopeArgs),
    /// Force chains and contact-normal roses (PNG).
    Plot {
        /// A `.pack` or `.xyr` file.
        file: PathBuf,
        /// Material for a `.xyr` file.
        #[arg(long)]
        material: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `fe2dem bench …`
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// DEM stepping speed of one cell (per thread).
    Dem {
        /// Packing (default: the YADE reference type-A cell, built in).
        #[arg(long)]
        packing: Option<PathBuf>,
        /// Material for a `.xyr` packing.
        #[arg(long)]
        material: Option<PathBuf>,
        /// DEM steps per cell.
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
        /// Cells stepped in parallel, one per thread.
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// A coupled run: DEM share of the wall time (default: the demo case, a reduced Case I).
    /// Noise floor of the residual at a run's checkpointed state: Newton
    /// iterations of the next load step, then ‖R(Δu + ε δu)‖ for each ε.
    Noise {
        /// A run folder holding checkpoint.bin.
        run_dir: PathBuf,
        /// Newton iterations before probing.
        #[arg(long, default_value_t = 4)]
        iterations: usize,
        /// Comma-separated ε values.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "1e-6,1e-5,1e-4,1e-3,1e-2"
        )]
        eps: Vec<f64>,
        /// Override the DEM step rule: per_iteration or per_attempt.
        #[arg(long)]
        step_rule: Option<String>,
    },
    /// Cost of the cell tangents against one cell evaluation (the
    /// reference cell, a 0.1 % axial increment).
    Tangent {
        /// Repetitions of each measurement.
        #[arg(long, default_value_t = 50)]
        repeats: usize,
    },
    Run {
        /// Case file (default: the built-in demo case).
        case: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Load steps to time.
        #[arg(long, default_value_t = 5)]
        steps: usize,
    },
    /// One Newton iteration on the 28×28 Q8 mesh.
    Fem {
        /// Repetitions (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
}
