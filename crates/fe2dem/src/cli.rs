//! Command-line interface (`docs/cli.md`): the top-level commands; the
//! subcommands' arguments are the library's (`fe2dem::commands`). Keep
//! names stable: scripts rely on them.

use clap::{Parser, Subcommand};
use fe2dem::commands::bench::BenchCommand;
use fe2dem::commands::rve::RveCommand;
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
        /// loading.final_strain, name and description may have changed).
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
