//! `fe2dem report`: figures and a summary of a finished run (issue 6).
//!
//! `write_report(RUN_DIR)` reads the run folder (see [`reader`]) and writes
//! `RUN_DIR/report.md` and `RUN_DIR/figures/` (PNG and SVG of each figure):
//! - `fig06_q_N`: q–ε1 above N–ε1 with the stages marked ([`analysis`]);
//! - `fig07_map_*`: contour maps of ε_v, ε_q, N and θ̄ on the deformed mesh
//!   at up to four strains (the stage points, then evenly spaced), one fixed
//!   colour bar per series, each Gauss point's value on its sub-cell;
//!   `fig07_map_*_smooth` (PNG only): the same maps smoothed, nodal values
//!   interpolated over each element ([`smooth`]), same colour bars;
//! - `fig09_p_porosity`: p versus porosity reduction, C* (P* for a
//!   hydrostatic run) marked;
//! - bands at every output step ([`timeline`]): the clearest band, its
//!   tilt drift and the band at the paper's strain in report.md;
//!   `bands_eps_q`, `bands_eps_v`, `bands_theta_ccw`, `bands_theta_cw`: the
//!   field of the clearest band's step (θ̄ for both of its signs) with
//!   the detected band axes ([`bands`]), their tilts (Table 3);
//! - `fig_paper_*`: the contour maps at the strains of the paper's own
//!   figures (Figs. 7, 8, 10, 14), where the case is one of Table 2, and
//!   `fig_paper_map_*_smooth` (PNG only), smoothed;
//! - `report.json` beside `report.md` ([`json`]): stages, P*, C*, every
//!   band detected and the clearest one;
//! - `fig17_gamma_eps_v`, `fig18_paths`, `fig19_fabric_debond`: histories of
//!   the recorded Gauss points, labelled inside/outside a band;
//! - `cells/gp_G_step_NNNN/`: force chains and roses of snapshots before and
//!   after the cell's largest debonding burst (Figs. 20, 21);
//! - where `case.toml` names a Table 2 case, the paper's numbers beside the
//!   run's.
//!
//! `compare(RUN_A, RUN_B, OUT)` overlays two runs (Figs. 23, 24).
//! Output is deterministic: no timestamps or absolute paths, sorted inputs;
//! regenerating gives identical bytes.

pub mod analysis;
pub mod bands;
mod compare;
pub mod figures;
pub mod json;
mod markdown;
mod onset;
pub mod paper;
pub mod reader;
mod sections;
pub mod smooth;
pub mod timeline;

pub use compare::compare;

use analysis::Stages;
use anyhow::Context;
use bands::Band;
use figures::{mpa, pct};
use markdown::{METHODS, case_line, headline, table2_section};
use onset::{onset_of, stages_of};
use reader::{RunDir, Table};
use sections::Writer;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What a report produced.
#[derive(Debug, Clone, Default)]
pub struct ReportSummary {
    /// The report file.
    pub report_md: PathBuf,
    /// Every figure written.
    pub figures: Vec<PathBuf>,
    /// The stages of the q–ε1 curve (indices into global.csv rows).
    pub stages: Stages,
    /// Bands found in the ε_q field of the clearest band's step.
    pub bands: Vec<Band>,
    /// Bands over the run.
    pub timeline: timeline::Timeline,
    /// C* (or P*), Pa.
    pub onset_p: Option<f64>,
    /// What could not be produced, and why.
    pub missing: Vec<String>,
}

/// Options of [`write_report_with`].
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// A hydrostatic curve for C* (a `global.csv` of a hydrostatic run or
    /// a `curve.csv` of `rve test isotropic`: columns `p`, `porosity`),
    /// starting at or below the run's σ3.
    pub hydrostatic: Option<PathBuf>,
}

/// C* or P* of a run: the global.csv row, whether the run is hydrostatic,
/// the pressure (Pa) and the rule used.
#[derive(Debug, Clone, Default)]
pub struct Onset {
    /// Row at (or just past) the point.
    pub index: Option<usize>,
    /// A hydrostatic run (the point is P*).
    pub hydro: bool,
    /// The pressure (Pa).
    pub p: Option<f64>,
    /// The rule, in words.
    pub rule: String,
}

/// Write `RUN_DIR/report.md`, `RUN_DIR/report.json` and `RUN_DIR/figures/`.
pub fn write_report(run_dir: &Path) -> anyhow::Result<ReportSummary> {
    write_report_with(run_dir, &ReportOptions::default())
}

/// [`write_report`] with options.
pub fn write_report_with(run_dir: &Path, opts: &ReportOptions) -> anyhow::Result<ReportSummary> {
    let run = RunDir::open(run_dir)?;
    let reference = match &opts.hydrostatic {
        Some(p) => {
            let t = Table::read(p)?;
            Some((t.req("p")?, t.req("porosity")?))
        }
        None => None,
    };
    let fig_dir = run_dir.join("figures");
    if fig_dir.exists() {
        std::fs::remove_dir_all(&fig_dir)
            .with_context(|| format!("clearing {}", fig_dir.display()))?;
    }
    std::fs::create_dir_all(&fig_dir).with_context(|| format!("creating {}", fig_dir.display()))?;
    let mut sum = ReportSummary {
        report_md: run_dir.join("report.md"),
        ..Default::default()
    };
    let mut missing: Vec<String> = run.notes.clone();
    let g = &run.global;
    let st = stages_of(&run);
    let onset_full = onset_of(&run, reference.as_ref())?;
    let on = (onset_full.index, onset_full.hydro);
    sum.stages = st;
    sum.onset_p = onset_full.p;
    let paper_case = run.case.table2_case.as_deref().and_then(paper::case);
    let tl = timeline::bands_over_run(
        &run,
        paper_case.and_then(|c| c.band_eps1_pct.map(|e| e / 100.0)),
    );
    missing.extend(tl.problems.iter().cloned());
    let mut md = String::new();
    let _ = writeln!(md, "# Report: {}\n", run.case.name);
    if let Some(c) = &run.case.table2_case {
        let _ = writeln!(md, "{}\n", case_line(c, run.case.mesh));
    }
    let _ = writeln!(md, "## Headline numbers\n\n| quantity | value |\n|---|---|");
    for (k, v) in headline(&run, &st, on, onset_full.p) {
        let _ = writeln!(md, "| {k} | {v} |");
    }
    let _ = writeln!(
        md,
        "| {} by the rule | {} ({}) |",
        if onset_full.hydro { "P*" } else { "C*" },
        onset_full
            .p
            .map_or("not found".into(), |p| format!("{:.2} MPa", mpa(p))),
        onset_full.rule
    );
    if let Some(c) = &tl.clearest {
        let _ = writeln!(
            md,
            "| clearest band | {}: tilt {:.1}°, {:.1}° to σ1, strength {:.2} at ε1 = {:.2} % |",
            c.field,
            c.tilt_deg,
            c.angle_to_sigma1_deg,
            c.strength,
            pct(c.eps1)
        );
    }
    md.push('\n');
    if g.len() < 2 {
        missing.push("global.csv has fewer than two rows: no curves".into());
    }

    // Fig. 6.
    let steps = sections::map_steps(&run, &st);
    let mut w = Writer {
        run: &run,
        run_dir,
        fig_dir,
        md,
        sum,
        missing,
    };
    sections::fig06(&mut w, st, &steps)?;
    // Contour maps (Figs. 7, 8, 10, 11, 14, 22, 24).
    let marks: Vec<(u32, String)> = run.history.keys().map(|g| (*g, format!("{g}"))).collect();
    sections::maps(&mut w, &steps, &marks);
    sections::paper_maps(&mut w, paper_case, &marks);
    sections::fig09(&mut w, on)?;
    let band_field = sections::table3(&mut w, &tl)?;
    let hs = sections::figs17_19(&mut w, band_field.as_ref());
    sections::figs20_21(&mut w, &hs, &st);
    let Writer {
        mut md,
        mut sum,
        missing,
        ..
    } = w;
    table2_section(&mut md, &run, &st, on, &sum.bands);
    sum.timeline = tl;
    let js = json::report_json(&run, &st, &onset_full, &sum.timeline);
    let json_path = run_dir.join("report.json");
    std::fs::write(&json_path, format!("{js:#}\n"))
        .with_context(|| format!("writing {}", json_path.display()))?;

    let _ = writeln!(md, "## Not produced\n");
    if missing.is_empty() {
        let _ = writeln!(md, "Nothing: every figure was produced.\n");
    } else {
        for m in &missing {
            let _ = writeln!(
                md,
                "- {}",
                m.replace(&run_dir.display().to_string(), "RUN_DIR")
            );
        }
        md.push('\n');
    }
    md.push_str(METHODS);
    std::fs::write(&sum.report_md, &md)
        .with_context(|| format!("writing {}", sum.report_md.display()))?;
    sum.missing = missing;
    Ok(sum)
}

/// The `fe2dem report` command.
pub fn run(
    run_dir: Option<PathBuf>,
    compare_runs: Option<Vec<PathBuf>>,
    out: Option<PathBuf>,
    hydrostatic: Option<PathBuf>,
) -> anyhow::Result<()> {
    if let Some(v) = compare_runs {
        let [a, b] = v.as_slice() else {
            return Err(crate::error::bad("--compare takes two run folders"));
        };
        let out = out.unwrap_or_else(|| a.join("compare"));
        let s = compare(a, b, &out)?;
        println!(
            "comparison written: {} ({} figures)",
            s.report_md.display(),
            s.figures.len()
        );
        return Ok(());
    }
    let Some(dir) = run_dir else {
        return Err(crate::error::bad(
            "give a run folder or --compare RUN_A RUN_B",
        ));
    };
    let s = write_report_with(&dir, &ReportOptions { hydrostatic })?;
    println!(
        "report written: {} ({} figures{})",
        s.report_md.display(),
        s.figures.len(),
        if s.missing.is_empty() {
            String::new()
        } else {
            format!(
                ", {} items not produced (listed in report.md)",
                s.missing.len()
            )
        }
    );
    Ok(())
}
