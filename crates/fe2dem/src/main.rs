//! The `fe2dem` binary: parses the command line and calls the library.
//! Exit status: 0 success, 2 bad input, 1 other failure.

mod cli;

use clap::Parser;
use cli::{Cli, Command};
use fe2dem::{commands, report, run};

fn main() {
    // Under `mpirun`, the workers serve rank 0 and print nothing; rank 0
    // runs the command below and stops them at the end.
    #[cfg(feature = "mpi")]
    let session = fe2dem::mpi::Session::init();
    #[cfg(feature = "mpi")]
    if !session.is_root() {
        session.serve();
        session.finish();
        return;
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = e.exit_code();
            let _ = e.print();
            #[cfg(feature = "mpi")]
            session.finish();
            std::process::exit(code);
        }
    };
    let level = match cli.verbose {
        // Library diagnostics (Newton sub-step cuts …) go to run.log; the
        // terminal shows the progress bar and results unless asked.
        0 => tracing::Level::ERROR,
        1 => tracing::Level::INFO,
        2 => tracing::Level::DEBUG,
        _ => tracing::Level::TRACE,
    };
    tracing_subscriber::fmt()
        .with_max_level(level)
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    let result = match cli.command {
        Command::Rve(c) => commands::rve::run(c),
        Command::Bench(c) => commands::bench::run(c),
        Command::Demo { out, no_report } => run::demo(&out, !no_report),
        Command::Run {
            case,
            out,
            threads,
            resume,
            no_report,
            stop_after,
            overwrite,
            force,
        } => run::run_command(run::RunArgs {
            case,
            out,
            threads,
            resume,
            stop_after,
            report: !no_report,
            overwrite,
            force,
        }),
        Command::Report {
            run_dir,
            compare,
            out,
            hydrostatic,
        } => report::run(run_dir, compare, out, hydrostatic),
    };
    #[cfg(feature = "mpi")]
    session.finish();
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(commands::exit_code(&e));
    }
}
