//! The `fe2dem` binary. Exit status: 0 success, 2 bad input, 1 other failure.

mod cli;
mod commands;
mod output;
mod report;

use clap::Parser;
use cli::{Cli, Command};

fn main() {
    let cli = Cli::parse();
    let level = match cli.verbose {
        0 => tracing::Level::INFO,
        1 => tracing::Level::DEBUG,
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
        Command::Demo { out } => {
            println!(
                "fe2dem demo: the multiscale demo (Case I, reduced) arrives with the run issue (issue 5); \
                 it will write to {}. Meanwhile: `fe2dem rve info --material M.toml FILE.xyr`, `fe2dem bench dem`.",
                out.display()
            );
            Ok(())
        }
        Command::Run { out, .. } => commands::not_yet(
            "run (the multiscale run, issue 5)",
            &out.unwrap_or_default(),
        ),
        Command::Report {
            run_dir,
            compare,
            out,
        } => report::run(run_dir, compare, out),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(commands::exit_code(&e));
    }
}
