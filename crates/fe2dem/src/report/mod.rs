//! `fe2dem report`: figures and a summary of a finished run (issue 6).

use std::path::{Path, PathBuf};

/// What a report produced.
#[derive(Debug, Clone, Default)]
pub struct ReportSummary {
    /// The report file.
    pub report_md: PathBuf,
    /// Every figure written.
    pub figures: Vec<PathBuf>,
}

/// Write `RUN_DIR/report.md` and `RUN_DIR/figures/`.
pub fn write_report(run_dir: &Path) -> anyhow::Result<ReportSummary> {
    anyhow::bail!("report of {} is not implemented yet", run_dir.display())
}

/// The `fe2dem report` command.
pub fn run(
    run_dir: Option<PathBuf>,
    compare: Option<Vec<PathBuf>>,
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    let _ = (compare, out);
    let dir = run_dir.unwrap_or_default();
    let s = write_report(&dir)?;
    println!("{}", s.report_md.display());
    Ok(())
}
