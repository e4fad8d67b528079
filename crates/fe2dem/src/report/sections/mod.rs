//! The sections of `report.md` with their figures, one file per figure
//! group: `global` (Figs. 6, 9), `maps` (Figs. 7, 8, 10, 14, 22 and the
//! paper's strains), `bands` (Table 3), `histories` (Figs. 17–19), `cells`
//! (Figs. 20, 21). Each appends its markdown, figures and what it could not
//! produce to a [`Writer`].

mod bands;
mod cells;
mod global;
mod histories;
mod maps;

pub(super) use bands::table3;
pub(super) use cells::figs20_21;
pub(super) use global::{fig06, fig09};
pub(super) use histories::figs17_19;
pub(super) use maps::{map_steps, maps, paper_maps};

use super::ReportSummary;
use super::reader::RunDir;
use std::path::{Path, PathBuf};

/// The report being written.
pub(super) struct Writer<'a> {
    /// The run.
    pub run: &'a RunDir,
    /// Its folder (figure links are relative to it).
    pub run_dir: &'a Path,
    /// `RUN_DIR/figures`.
    pub fig_dir: PathBuf,
    /// `report.md` so far.
    pub md: String,
    /// The figures so far and the bands.
    pub sum: ReportSummary,
    /// What could not be produced, and why.
    pub missing: Vec<String>,
}
