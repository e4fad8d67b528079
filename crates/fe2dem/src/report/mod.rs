//! `fe2dem report`: figures and a summary of a finished run (issue 6).
//!
//! `write_report(RUN_DIR)` reads the run folder (see [`reader`]) and writes
//! `RUN_DIR/report.md` and `RUN_DIR/figures/` (PNG and SVG of each figure):
//! - `fig06_q_N`: q–ε1 above N–ε1 with the stages marked ([`analysis`]);
//! - `fig07_map_*`: contour maps of ε_v, ε_q, N and θ̄ on the deformed mesh
//!   at up to four strains (the stage points, then evenly spaced), one fixed
//!   colour bar per series;
//! - `fig09_p_porosity`: p versus porosity reduction, C* (P* for a
//!   hydrostatic run) marked;
//! - bands at every output step ([`timeline`]): the clearest band, its
//!   tilt drift and the band at the paper's strain in report.md;
//!   `bands_eps_q`, `bands_eps_v`: the field of the clearest band's step with
//!   the detected band axes ([`bands`]), their tilts (Table 3);
//! - `fig_paper_*`: the contour maps at the strains of the paper's own
//!   figures (Figs. 7, 8, 10, 14), where the case is one of Table 2;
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
pub mod figures;
pub mod json;
pub mod paper;
pub mod reader;
pub mod timeline;

use analysis::Stages;
use anyhow::Context;
use bands::Band;
use figures::{GlobalCurves, History, MAPPED, mpa, pct};
use reader::{GaussField, RunDir, Table};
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

/// C* / P* by the rules of `dem::onset`: P* of a hydrostatic run by the
/// offset knee; C* by the departure from `reference` (p, porosity) when
/// one is given, else by the initial linear trend ([`analysis::compaction_onset`]).
fn onset_of(run: &RunDir, reference: Option<&(Vec<f64>, Vec<f64>)>) -> anyhow::Result<Onset> {
    let (idx, hydro) = onset(run);
    let g = &run.global;
    let phi0 = g.porosity.first().copied().unwrap_or(f64::NAN);
    let d: Vec<f64> = g.porosity.iter().map(|v| phi0 - v).collect();
    if hydro {
        let k = dem::onset::knee(&g.p, &d, &dem::onset::KneeRule::default())
            .ok()
            .flatten();
        return Ok(Onset {
            index: k.map(|k| k.index),
            hydro,
            p: k.map(|k| k.p_star),
            rule: "offset knee: inelastic porosity reduction 0.005 (dem::onset::knee)".into(),
        });
    }
    if let Some((rp, rphi)) = reference {
        let r0 = rphi.first().copied().unwrap_or(f64::NAN);
        let rd: Vec<f64> = rphi.iter().map(|v| r0 - v).collect();
        let dep = dem::onset::departure(&g.p, &d, (rp, &rd), &dem::onset::DepartureRule::default())
            .map_err(|e| anyhow::anyhow!("C* against the hydrostatic curve: {e}"))?;
        return Ok(Onset {
            index: dep.map(|x| x.index),
            hydro,
            p: dep.map(|x| x.p),
            rule: "departure from the hydrostatic curve, tolerance max(5e-4, 0.25 × its porosity \
                   reduction) sustained to the end (dem::onset::departure)"
                .into(),
        });
    }
    Ok(Onset {
        index: idx,
        hydro,
        p: idx.map(|i| g.p[i]),
        rule: "departure from the run's own initial linear trend (no hydrostatic curve given)"
            .into(),
    })
}

/// Onset of accelerated compaction: (row, hydrostatic?).
fn onset(run: &RunDir) -> (Option<usize>, bool) {
    let g = &run.global;
    let phi0 = g.porosity.first().copied().unwrap_or(f64::NAN);
    let d: Vec<f64> = g.porosity.iter().map(|v| phi0 - v).collect();
    let pmax = g.p.iter().copied().fold(0.0, f64::max);
    let qmax = g.q.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let hydro = run
        .case
        .kind
        .as_deref()
        .is_some_and(|k| k.contains("hydro") || k.contains("isotropic"))
        || (pmax > 0.0 && qmax < 0.05 * pmax);
    (analysis::compaction_onset(&g.p, &d, 0.10), hydro)
}

fn stages_of(run: &RunDir) -> Stages {
    let g = &run.global;
    analysis::detect_stages(&g.eps1, &g.q, &g.debonded_step)
}

/// Up to four Gauss-file steps for the contour maps: nearest to the yield,
/// the debonding peak, the second rise and the second peak, plus the last,
/// filled up with evenly spaced ones.
fn map_steps(run: &RunDir, st: &Stages) -> Vec<u32> {
    let avail: Vec<u32> = run.gauss.keys().copied().collect();
    if avail.is_empty() {
        return Vec::new();
    }
    let nearest = |step: f64| {
        *avail
            .iter()
            .min_by(|a, b| {
                (**a as f64 - step)
                    .abs()
                    .total_cmp(&(**b as f64 - step).abs())
            })
            .unwrap_or(&avail[0])
    };
    let g = &run.global;
    let mut v: Vec<u32> = [
        st.yield_at,
        st.debond_peak_at,
        st.second_rise_at,
        st.second_peak_at,
    ]
    .iter()
    .flatten()
    .map(|&i| nearest(g.step[i]))
    .collect();
    v.push(*avail.last().unwrap_or(&0));
    v.sort();
    v.dedup();
    let n = 4.min(avail.len());
    let mut k = 0;
    while v.len() < n && k < n {
        let s = avail[((k + 1) * (avail.len() - 1)) / n];
        if !v.contains(&s) {
            v.push(s);
        }
        k += 1;
        v.sort();
    }
    for s in &avail {
        if v.len() >= n {
            break;
        }
        if !v.contains(s) {
            v.push(*s);
            v.sort();
        }
    }
    // Keep the stage points and the last when there are more than four.
    while v.len() > 4 {
        v.remove(v.len() - 2);
    }
    v
}

fn strain_title(run: &RunDir, step: u32) -> String {
    match run.eps1_at(step) {
        Some(e) => format!("ε1 = {:.2} % (step {step})", pct(e)),
        None => format!("step {step}"),
    }
}

fn detect_bands(f: &GaussField, column: &str) -> anyhow::Result<Vec<Band>> {
    let field = bands::Field {
        points: f.points.clone(),
        values: f.values(column)?,
        cells: Some(f.cells.clone()),
    };
    bands::detect(&field, &bands::Options::default())
        .map_err(|e| anyhow::anyhow!("{}: {e}", f.table.path.display()))
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

fn rel(run_dir: &Path, p: &Path) -> String {
    p.strip_prefix(run_dir)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

fn embed(md: &mut String, run_dir: &Path, files: &[PathBuf], caption: &str) {
    if let Some(png) = files
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "png"))
    {
        let svg = png.with_extension("svg");
        let _ = writeln!(md, "![{caption}]({})\n", rel(run_dir, png));
        if files.contains(&svg) {
            let _ = writeln!(md, "*{caption}* ([SVG]({}))\n", rel(run_dir, &svg));
        }
    }
}

/// Whether a position lies inside a band (within half its width of its axis).
fn inside_band(p: [f64; 2], bands: &[Band]) -> bool {
    bands.iter().any(|b| {
        let t = b.tilt_deg.to_radians();
        let d = -t.sin() * (p[0] - b.centre[0]) + t.cos() * (p[1] - b.centre[1]);
        d.abs() <= 0.5 * b.width
    })
}

/// The debonding peak in words: its N and ε1 when it is interior; a run
/// whose largest count is its last step (or not followed by a lower one)
/// ended while debonding still rose, which is no peak.
fn debond_words(run: &RunDir, st: &Stages) -> String {
    let g = &run.global;
    match (st.debond_peak_at, st.debond_max_at) {
        (Some(i), _) => format!(
            "N = {:.0} at ε1 = {:.2} %",
            g.debonded_step[i],
            pct(g.eps1[i])
        ),
        (None, Some(i)) => {
            let last = g.len().saturating_sub(1);
            if i == last {
                format!(
                    "none: debonding still rising at the end of the run (ε1 = {:.2} %, N = {:.0} in its last step)",
                    pct(g.eps1[last]),
                    g.debonded_step[i]
                )
            } else {
                format!(
                    "none: debonding still at its largest at the end of the run (ε1 = {:.2} %; N = {:.0} from ε1 = {:.2} %)",
                    pct(g.eps1[last]),
                    g.debonded_step[i],
                    pct(g.eps1[i])
                )
            }
        }
        (None, None) => "no debonding".into(),
    }
}

/// The line under the report's title for a case of Table 2: the paper's
/// case on its own 14 × 14 mesh, else the case's settings on another mesh
/// (the demo: "a reduced Case I (4 × 4)").
fn case_line(case: &str, mesh: Option<(i64, i64)>) -> String {
    match mesh {
        Some((14, 14)) | None => format!("The paper's Case {case} (Table 2)."),
        Some((nx, ny)) if nx * ny < 14 * 14 => format!(
            "A reduced Case {case} ({nx} × {ny}): Table 2's settings on a coarser mesh than \
             the paper's 14 × 14, so its numbers are not the paper's."
        ),
        Some((nx, ny)) => {
            format!("Case {case} (Table 2) on a {nx} × {ny} mesh (the paper's is 14 × 14).")
        }
    }
}

/// Headline numbers of a run, as (label, value) rows.
fn headline(run: &RunDir, st: &Stages, on: (Option<usize>, bool)) -> Vec<(String, String)> {
    let g = &run.global;
    let mut rows = Vec::new();
    let last = g.len().saturating_sub(1);
    rows.push(("load steps".into(), format!("{}", g.len())));
    if let Some(s3) = run.case.confining_pressure {
        rows.push(("σ3 (case)".into(), format!("{:.2} MPa", mpa(s3))));
    } else if let Some(s3) = g.sigma3.as_ref().and_then(|v| v.first()) {
        rows.push(("σ3 (global.csv)".into(), format!("{:.2} MPa", mpa(*s3))));
    }
    if let Some((nx, ny)) = run.case.mesh {
        rows.push(("mesh".into(), format!("{nx} × {ny} Q8")));
    }
    if g.len() > 0 {
        rows.push(("final ε1".into(), format!("{:.2} %", pct(g.eps1[last]))));
        rows.push((
            "final ε_v (specimen)".into(),
            format!("{:.2} %", pct(g.eps_v[last])),
        ));
        rows.push((
            "porosity initial → final".into(),
            format!("{:.4} → {:.4}", g.porosity[0], g.porosity[last]),
        ));
        let imax = (0..g.len()).fold(0, |b, i| if g.q[i] > g.q[b] { i } else { b });
        rows.push((
            "largest q".into(),
            format!(
                "{:.2} MPa at ε1 = {:.2} %",
                mpa(g.q[imax]),
                pct(g.eps1[imax])
            ),
        ));
        let total = g
            .debonded_total
            .as_ref()
            .map(|t| t[last])
            .unwrap_or_else(|| g.debonded_step.iter().filter(|v| v.is_finite()).sum());
        rows.push(("bonds broken in all".into(), format!("{total:.0}")));
        if let Some(u) = &g.unconverged {
            let n: f64 = u.iter().filter(|v| v.is_finite()).sum();
            let steps = u.iter().filter(|v| **v > 0.0).count();
            if n > 0.0 {
                rows.push((
                    "**sub-steps accepted without Newton convergence**".into(),
                    format!(
                        "{n:.0} in {steps} load steps (newton.accept_unconverged; see run.log and README, Quick start)"
                    ),
                ));
            }
        }
        if let Some(f) = &g.force_ratio {
            let finite: Vec<f64> = f.iter().copied().filter(|v| v.is_finite()).collect();
            if !finite.is_empty() {
                let worst = finite.iter().copied().fold(0.0, f64::max);
                let mut sorted = finite.clone();
                sorted.sort_by(f64::total_cmp);
                let median = sorted[sorted.len() / 2];
                rows.push((
                    "force ratio ‖R‖/‖f‖ left by the steps".into(),
                    format!("median {median:.1e}, largest {worst:.1e} (global.csv force_ratio)"),
                ));
            }
        }
    }
    let at = |i: Option<usize>| {
        i.map_or("not found".to_string(), |i| {
            format!("ε1 = {:.2} %, q = {:.2} MPa", pct(g.eps1[i]), mpa(g.q[i]))
        })
    };
    rows.push(("yield (first peak of q)".into(), at(st.yield_at)));
    rows.push(("debonding peak".into(), debond_words(run, st)));
    rows.push(("second rise (end of plateau)".into(), at(st.second_rise_at)));
    rows.push(("second peak".into(), at(st.second_peak_at)));
    let star = if on.1 { "P*" } else { "C*" };
    rows.push((
        format!("{star} (accelerated compaction)"),
        on.0.map_or("not found".into(), |i| {
            format!("p = {:.2} MPa at ε1 = {:.2} %", mpa(g.p[i]), pct(g.eps1[i]))
        }),
    ));
    rows
}

fn table2_section(
    md: &mut String,
    run: &RunDir,
    st: &Stages,
    on: (Option<usize>, bool),
    bands: &[Band],
) {
    let Some(name) = run.case.table2_case.as_deref() else {
        return;
    };
    let _ = writeln!(md, "## Beside the paper (Table 2, Case {name})\n");
    let Some(c) = paper::case(name) else {
        let _ = writeln!(
            md,
            "`table2_case = \"{name}\"` is not a case of Table 2 (I … XIII).\n"
        );
        return;
    };
    let g = &run.global;
    let band_of = |neg: bool| {
        bands
            .iter()
            .find(|b| (b.tilt_deg < 0.0) == neg)
            .map(|b| b.tilt_deg)
    };
    let steep = bands.first().map(|b| b.to_sigma1_deg);
    let rows: Vec<(&str, String, String)> = vec![
        (
            "σ3 (MPa)",
            format!("{:.1}", c.sigma3_mpa),
            fmt_opt(run.case.confining_pressure.map(mpa), 1),
        ),
        ("RVE type", c.rve.into(), "–".into()),
        ("C̄ (GPa)", format!("{:.0}", c.cohesion_gpa), "–".into()),
        (
            "initial porosity",
            format!("{:.3}", c.porosity),
            fmt_opt(g.porosity.first().copied(), 3),
        ),
        (
            "contacts per RVE",
            format!("{}", c.contacts),
            "– (not in the run outputs)".into(),
        ),
        (
            "heterogeneity",
            c.heterogeneity.into(),
            "(case.toml)".into(),
        ),
        (
            "band observed",
            c.band.into(),
            if bands.is_empty() {
                "no band found".into()
            } else {
                format!("{} band(s) found", bands.len())
            },
        ),
        (
            "yield ε1 (%)",
            fmt_opt(c.yield_eps1_pct, 1),
            fmt_opt(st.yield_at.map(|i| pct(g.eps1[i])), 2),
        ),
        (
            "debonding peak ε1 (%)",
            fmt_opt(c.debond_peak_eps1_pct, 1),
            if st.debond_rising_at_end() {
                "– (still rising at the end of the run)".into()
            } else {
                fmt_opt(st.debond_peak_at.map(|i| pct(g.eps1[i])), 2)
            },
        ),
        (
            "C* (MPa)",
            fmt_opt(c.c_star_mpa, 1),
            fmt_opt(on.0.map(|i| mpa(g.p[i])), 1),
        ),
        (
            "band I tilt (deg)",
            fmt_opt(c.band_i, 0),
            fmt_opt(band_of(true), 1),
        ),
        (
            "band II tilt (deg)",
            fmt_opt(c.band_ii, 0),
            fmt_opt(band_of(false), 1),
        ),
        (
            "band angle to σ1 (deg)",
            fmt_opt(c.to_sigma1, 0),
            fmt_opt(steep, 1),
        ),
    ];
    let _ = writeln!(md, "| quantity | paper | this run |\n|---|---|---|");
    for (k, p, r) in rows {
        let _ = writeln!(md, "| {k} | {p} | {r} |");
    }
    let _ = writeln!(
        md,
        "\nBand I is the strongest band with a negative tilt, band II the strongest with a \
         positive tilt (ε_q field of the last output step).\n"
    );
}

/// The "bands over the run" section of report.md.
fn timeline_section(md: &mut String, tl: &timeline::Timeline) {
    let _ = writeln!(
        md,
        "Bands searched at every output step ({} steps, ε_q and ε_v).\n",
        tl.steps.len()
    );
    let Some(c) = tl.clearest else {
        let _ = writeln!(md, "No band at any output step.\n");
        return;
    };
    let row = |r: &timeline::BandRow| {
        format!(
            "{} | {:.2} | {} | {:.1} | {:.1} | {:.2} | {:.4}",
            r.step,
            pct(r.eps1),
            r.field,
            r.tilt_deg,
            r.angle_to_sigma1_deg,
            r.strength,
            r.width
        )
    };
    let _ = writeln!(
        md,
        "| which | step | ε1 (%) | field | tilt to horizontal (deg) | angle to σ1 (deg) | strength | width (m) |\n|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(md, "| clearest band | {} |", row(&c));
    match (tl.paper_eps1, tl.at_paper) {
        (Some(e), Some(r)) => {
            let _ = writeln!(md, "| at the paper's ε1 = {:.1} % | {} |", pct(e), row(&r));
        }
        (Some(e), None) => {
            let _ = writeln!(
                md,
                "| at the paper's ε1 = {:.1} % | no band (or no output step within {:.1} %) |||||||",
                pct(e),
                pct(timeline::PAPER_STRAIN_TOL)
            );
        }
        (None, _) => {
            let _ = writeln!(
                md,
                "| (the paper gives no strain for this case: the clearest band stands for it) |||||||| "
            );
        }
    }
    md.push('\n');
    if let Some(d) = tl.drift {
        let _ = writeln!(
            md,
            "Tilt drift of the clearest band's family (tilts within {:.0}° of it, same field): \
             {:.1}° at ε1 = {:.2} % → {:.1}° at ε1 = {:.2} %, range {:.1}° … {:.1}°.\n",
            timeline::FAMILY_DEG,
            d.first_tilt_deg,
            pct(d.first_eps1),
            d.last_tilt_deg,
            pct(d.last_eps1),
            d.min_tilt_deg,
            d.max_tilt_deg
        );
        let _ = writeln!(
            md,
            "| step | ε1 (%) | field | tilt (deg) | angle to σ1 (deg) | strength | width (m) |\n|---|---|---|---|---|---|---|"
        );
        for r in &tl.family {
            let _ = writeln!(md, "| {} |", row(r));
        }
        md.push('\n');
    }
}

const METHODS: &str = "## Methods\n\n\
- **Stages** (Fig. 6): tolerance = 2 % of the largest q. Yield = the first local maximum of q \
followed by a drop of at least the tolerance before q exceeds it again (else the first point \
where the tangent stiffness falls below 30 % of the initial one). Second rise (end of the \
plateau): walking back from the largest q while q keeps rising (dips below a quarter of the \
tolerance allowed), the last point within the tolerance of the lowest q of that rise. Second peak = \
the largest q after the second rise when q then drops by the tolerance (softening). Debonding \
peak = the load step with the most bonds broken, when a later step breaks fewer; a run whose \
largest count is not followed by a lower one ended while debonding still rose and has no peak.\n\
- **P\\*** (Fig. 9, hydrostatic runs, where q < 5 % of p throughout): the offset knee of \
`dem::onset`: the elastic compliance is the median of the increment compliances dΔφ/dp over the \
first third of the curve; P\\* is the p at which the porosity reduction beyond that elastic trend \
reaches 0.005 (interpolated), on the running maxima of p and Δφ.\n\
- **C\\*** (Fig. 9): with `--hydrostatic CURVE` (a hydrostatic run starting at or below σ3), the \
first p from which the porosity reduction exceeds the hydrostatic curve's (shifted to the run's \
start) by more than max(5e-4, 25 % of the latter) to the end of the run. Without it, the former \
rule: φ0 − φ fitted by a straight line in p over the points with p below p0 + 25 % of the range, \
C\\* the first p where φ0 − φ exceeds the line by more than 10 % of its rise and by 1e-4, for \
three points in a row.\n\
- **Bands over the run**: the detector below at every output step on ε_q and ε_v; the clearest \
band is the detection of largest strength; its family is, at each step, the band of the same \
field within 15° of its tilt; the band at the paper's strain is the strongest band of the output \
step within 0.3 % of it.\n\
- **Bands** (Table 3): the field is resampled on a 96-node grid (value of the sub-cell \
containing each node), soft-thresholded between its 75 % and 99 % quantiles (a field whose 99 % quantile is within 5 % of its median has no band), and searched for \
straight strips (3 grid spacings wide, angles every 0.5°) with the largest mean; the best strip \
is a band if its mean exceeds the field's by 0.3 (and 35 % of the first band's), is then \
removed (± its half-maximum width) and the search repeated with angles ≥ 20° from the bands \
found; each band's tilt is refined by a weighted principal-axis fit. Tilt: to the horizontal, \
counter-clockwise positive, in (−90°, 90°]; angle to σ1 (vertical) = 90° − |tilt|. Tested on \
synthetic fields (single, crossing, horizontal, vertical, noisy bands): errors below 1°.\n";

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
    for (k, v) in headline(&run, &st, on) {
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
    let steps = map_steps(&run, &st);
    let _ = writeln!(md, "## Global response (Fig. 6)\n");
    if g.len() >= 2 {
        let curves = [GlobalCurves {
            name: run.case.name.clone(),
            run: &run,
            stages: st,
        }];
        let f = figures::fig_q_n(&fig_dir, "fig06_q_N", &curves, &steps)?;
        embed(
            &mut md,
            run_dir,
            &f,
            "q–ε1 and debonding N–ε1; dashed lines: stage boundaries; circles a, b, …: strains of the maps",
        );
        sum.figures.extend(f);
    }

    // Contour maps (Figs. 7, 8, 10, 11, 14, 22, 24).
    let mut fields: Vec<GaussField> = Vec::new();
    for s in &steps {
        match run.field(*s) {
            Ok(f) => fields.push(f),
            Err(e) => missing.push(format!("{e:#}")),
        }
    }
    let marks: Vec<(u32, String)> = run.history.keys().map(|g| (*g, format!("{g}"))).collect();
    let _ = writeln!(md, "## Contour maps on the deformed mesh (Figs. 7, 22)\n");
    if fields.is_empty() {
        missing
            .push("no Gauss-point fields (gauss/step_NNNN.csv): no contour maps, no bands".into());
    } else {
        let titled: Vec<(String, &GaussField)> = fields
            .iter()
            .enumerate()
            .map(|(k, f)| {
                (
                    format!(
                        "({}) {}",
                        (b'a' + k as u8) as char,
                        strain_title(&run, f.step)
                    ),
                    f,
                )
            })
            .collect();
        for q in &MAPPED {
            match figures::fig_maps(
                &fig_dir,
                &format!("fig07_{}", q.file),
                q,
                &titled,
                &marks,
                &[],
            ) {
                Ok(f) => {
                    embed(&mut md, run_dir, &f, q.title);
                    sum.figures.extend(f);
                }
                Err(e) => missing.push(format!("map of {}: {e:#}", q.column)),
            }
        }
        let _ = writeln!(
            md,
            "Colour bars are fixed across each series; crosses: the Gauss points with histories.\n"
        );
    }

    // Maps at the paper's strains.
    if let Some(c) = paper_case.filter(|c| !c.map_eps1_pct.is_empty()) {
        let _ = writeln!(
            md,
            "## Contour maps at the strains of the paper's figures\n\nThe output steps nearest ε1 = {} % (the strains of the paper's maps of Case {}).\n",
            c.map_eps1_pct
                .iter()
                .map(|e| format!("{e}"))
                .collect::<Vec<_>>()
                .join(", "),
            c.case
        );
        let mut picked: Vec<(u32, f64)> = Vec::new();
        for &e in c.map_eps1_pct {
            let near = run
                .gauss
                .keys()
                .filter_map(|s| run.eps1_at(*s).map(|x| (*s, x)))
                .min_by(|a, b| (a.1 - e / 100.0).abs().total_cmp(&(b.1 - e / 100.0).abs()));
            if let Some((s, _)) = near
                && !picked.iter().any(|p| p.0 == s)
            {
                picked.push((s, e));
            }
        }
        let pf: Vec<(GaussField, f64)> = picked
            .iter()
            .filter_map(|(s, e)| run.field(*s).ok().map(|f| (f, *e)))
            .collect();
        if pf.is_empty() {
            missing.push("no Gauss-point field for the paper's strains".into());
        } else {
            let titled: Vec<(String, &GaussField)> = pf
                .iter()
                .map(|(f, e)| (format!("{} (paper {e} %)", strain_title(&run, f.step)), f))
                .collect();
            for q in &MAPPED[..3] {
                match figures::fig_maps(
                    &fig_dir,
                    &format!("fig_paper_{}", q.file),
                    q,
                    &titled,
                    &marks,
                    &[],
                ) {
                    Ok(f) => {
                        embed(
                            &mut md,
                            run_dir,
                            &f,
                            &format!("{} at the paper's strains", q.title),
                        );
                        sum.figures.extend(f);
                    }
                    Err(e) => missing.push(format!("paper-strain map of {}: {e:#}", q.column)),
                }
            }
        }
    }

    // Fig. 9.
    let _ = writeln!(md, "## Mean stress versus porosity reduction (Fig. 9)\n");
    if g.len() >= 2 {
        let f = figures::fig_p_porosity(
            &fig_dir,
            "fig09_p_porosity",
            &[(run.case.name.clone(), &run, on.0, on.1)],
        )?;
        embed(
            &mut md,
            run_dir,
            &f,
            if on.1 {
                "p against porosity reduction, P* marked"
            } else {
                "p against porosity reduction, C* marked"
            },
        );
        sum.figures.extend(f);
        if on.0.is_none() {
            missing.push(
                "C*/P*: the porosity reduction does not depart from its initial linear trend \
                 (or too few steps)"
                    .into(),
            );
        }
    }

    // Bands (Table 3).
    let _ = writeln!(md, "## Localisation bands (Table 3)\n");
    timeline_section(&mut md, &tl);
    let band_step = tl
        .clearest
        .map(|c| c.step)
        .or_else(|| run.gauss.keys().next_back().copied());
    let band_field = band_step.and_then(|s| run.field(s).ok());
    let last_field = band_field.as_ref();
    if let Some(f) = last_field {
        let _ = writeln!(
            md,
            "Every band of the clearest band's output step ({}).\n\n| field | band | tilt to horizontal (deg) | angle to σ1 (deg) | width | strength |\n|---|---|---|---|---|---|",
            strain_title(&run, f.step)
        );
        for (col, qk) in [("eps_q", 1), ("eps_v", 0)] {
            match detect_bands(f, col) {
                Ok(b) => {
                    if b.is_empty() {
                        let _ = writeln!(md, "| {col} | none found | – | – | – | – |");
                    }
                    for (k, band) in b.iter().enumerate() {
                        let _ = writeln!(
                            md,
                            "| {col} | {} | {:.1} | {:.1} | {:.4} | {:.2} |",
                            k + 1,
                            band.tilt_deg,
                            band.to_sigma1_deg,
                            band.width,
                            band.strength
                        );
                    }
                    let lines = vec![figures::band_lines(f, &b)];
                    let t = strain_title(&run, f.step);
                    let fig = figures::fig_maps(
                        &fig_dir,
                        &format!("bands_{col}"),
                        &MAPPED[qk],
                        &[(t, f)],
                        &[],
                        &lines,
                    )?;
                    sum.figures.extend(fig);
                    if col == "eps_q" {
                        sum.bands = b;
                    }
                }
                Err(e) => missing.push(format!("bands in {col}: {e:#}")),
            }
        }
        md.push('\n');
        for col in ["eps_q", "eps_v"] {
            let f: Vec<PathBuf> = sum
                .figures
                .iter()
                .filter(|p| {
                    p.file_stem()
                        .is_some_and(|s| s.to_string_lossy() == format!("bands_{col}"))
                })
                .cloned()
                .collect();
            embed(
                &mut md,
                run_dir,
                &f,
                &format!("detected band axes on {col}"),
            );
        }
    } else {
        let _ = writeln!(md, "No Gauss-point field: no band detection.\n");
    }

    // Histories (Figs. 17–19).
    let _ = writeln!(
        md,
        "## Gauss points inside and outside a band (Figs. 17–19)\n"
    );
    let mut hs: Vec<History> = Vec::new();
    let q80 = last_field
        .and_then(|f| f.values("eps_q").ok())
        .and_then(|v| bands::quantile(&v, 0.8));
    for (gp, path) in &run.history {
        match Table::read(path) {
            Ok(t) => {
                let pos = t
                    .rows
                    .last()
                    .and_then(|r| Some([r[t.idx("x")?], r[t.idx("y")?]]));
                let eq = t.rows.last().and_then(|r| t.idx("eps_q").map(|i| r[i]));
                let inside = match (pos, &sum.bands[..]) {
                    (Some(p), b) if !b.is_empty() => Some(inside_band(p, b)),
                    _ => eq.zip(q80).map(|(e, q)| e >= q),
                };
                let label = match inside {
                    Some(true) => format!("gp {gp} (inside band)"),
                    Some(false) => format!("gp {gp} (outside)"),
                    None => format!("gp {gp}"),
                };
                hs.push(History { label, table: t });
            }
            Err(e) => missing.push(format!("{e:#}")),
        }
    }
    if hs.len() > 6 {
        missing.push(format!("{} history points: the first six drawn", hs.len()));
        hs.truncate(6);
    }
    if !hs.is_empty() {
        let _ = writeln!(
            md,
            "| Gauss point | final position (m) | final ε_q | final ε_v |\n|---|---|---|---|"
        );
        for h in &hs {
            let last = |c: &str| {
                h.table
                    .idx(c)
                    .and_then(|i| h.table.rows.last().map(|r| r[i]))
            };
            let _ = writeln!(
                md,
                "| {} | ({}, {}) | {} | {} |",
                h.label,
                fmt_opt(last("x"), 4),
                fmt_opt(last("y"), 4),
                fmt_opt(last("eps_q"), 4),
                fmt_opt(last("eps_v"), 4)
            );
        }
        let _ = writeln!(
            md,
            "\nInside: within half a band width of a detected ε_q band's axis (without bands: \
             final ε_q above the field's 80 % quantile).\n"
        );
    }
    if hs.is_empty() {
        missing.push("no Gauss-point histories (history/gp_G.csv): no Figs. 17–19".into());
    } else {
        match figures::fig_histories(&fig_dir, &hs) {
            Ok(f) => {
                for (stem, cap) in [
                    ("fig17_gamma_eps_v", "γ and ε_v at the chosen Gauss points"),
                    ("fig18_paths", "p–q path, q–ε_q, ε_v–ε_q"),
                    ("fig19_fabric_debond", "F_a^c, F_a^t and debonding"),
                ] {
                    let v: Vec<PathBuf> = f
                        .iter()
                        .filter(|p| p.file_stem().is_some_and(|s| s == stem))
                        .cloned()
                        .collect();
                    embed(&mut md, run_dir, &v, cap);
                }
                sum.figures.extend(f);
            }
            Err(e) => missing.push(format!("histories: {e:#}")),
        }
    }

    // Cells (Figs. 20, 21).
    let _ = writeln!(
        md,
        "## Cells before and after a debonding burst (Figs. 20, 21)\n"
    );
    let mut gps: Vec<u32> = run.cells.keys().map(|k| k.0).collect();
    gps.dedup();
    if gps.is_empty() {
        missing.push("no cell snapshots (cells/gp_G_step_NNNN.pack): no Figs. 20, 21".into());
    }
    for gp in gps.iter().take(4) {
        let snaps: Vec<u32> = run
            .cells
            .keys()
            .filter(|k| k.0 == *gp)
            .map(|k| k.1)
            .collect();
        // The burst: the step of the cell's largest debonding (history),
        // else of the specimen's.
        let burst = hs
            .iter()
            .zip(run.history.keys())
            .find(|(_, g)| **g == *gp)
            .and_then(|(h, _)| {
                let s = h.table.col("step")?;
                let n = h.table.col("debond_step")?;
                analysis::debond_peak(&n).0.map(|i| s[i])
            })
            .or_else(|| st.debond_max_at.map(|i| g.step[i]));
        let mut pick: Vec<u32> = match burst {
            Some(b) => {
                let before = snaps.iter().rev().find(|s| (**s as f64) < b).copied();
                let after = snaps.iter().find(|s| (**s as f64) >= b).copied();
                [before, after].into_iter().flatten().collect()
            }
            None => Vec::new(),
        };
        if pick.is_empty() {
            pick = [snaps.first().copied(), snaps.last().copied()]
                .into_iter()
                .flatten()
                .collect();
            pick.dedup();
        }
        let _ = writeln!(
            md,
            "Gauss point {gp}{}:\n",
            burst.map_or(String::new(), |b| format!(
                " (largest debonding burst at step {b:.0})"
            ))
        );
        for s in pick {
            let pack = &run.cells[&(*gp, s)];
            let d = fig_dir.join("cells").join(format!("gp_{gp}_step_{s:04}"));
            match figures::fig_cell(&d, pack) {
                Ok(f) => {
                    let _ = writeln!(md, "- {}:\n", strain_title(&run, s));
                    for stem in ["force_chains", "rose_compressive", "rose_tensile"] {
                        let v: Vec<PathBuf> = f
                            .iter()
                            .filter(|p| p.file_stem().is_some_and(|x| x == stem))
                            .cloned()
                            .collect();
                        embed(&mut md, run_dir, &v, &format!("{stem} (gp {gp}, step {s})"));
                    }
                    sum.figures.extend(f);
                }
                Err(e) => missing.push(format!("{e:#}")),
            }
        }
    }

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

/// Overlay two runs (the mesh study, paper Figs. 23, 24) into `out`:
/// `compare.md` and its figures.
pub fn compare(a: &Path, b: &Path, out: &Path) -> anyhow::Result<ReportSummary> {
    let ra = RunDir::open(a)?;
    let rb = RunDir::open(b)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut names = [ra.case.name.clone(), rb.case.name.clone()];
    if names[0] == names[1] {
        let dn = |p: &Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        names = [dn(a), dn(b)];
        if names[0] == names[1] || names[0].is_empty() {
            names = ["A".into(), "B".into()];
        }
    }
    let sa = stages_of(&ra);
    let sb = stages_of(&rb);
    let mut sum = ReportSummary {
        report_md: out.join("compare.md"),
        stages: sa,
        ..Default::default()
    };
    let mut md = format!("# Comparison: {} and {}\n\n", names[0], names[1]);
    let _ = writeln!(
        md,
        "| quantity | {} | {} |\n|---|---|---|",
        names[0], names[1]
    );
    let oa = onset(&ra);
    let ob = onset(&rb);
    let ha = headline(&ra, &sa, oa);
    let hb = headline(&rb, &sb, ob);
    for (x, y) in ha.iter().zip(&hb) {
        let _ = writeln!(md, "| {} | {} | {} |", x.0, x.1, y.1);
    }
    md.push('\n');
    let curves = [
        GlobalCurves {
            name: names[0].clone(),
            run: &ra,
            stages: sa,
        },
        GlobalCurves {
            name: names[1].clone(),
            run: &rb,
            stages: sb,
        },
    ];
    let f = figures::fig_q_n(out, "fig23_q_N", &curves, &[])?;
    embed(&mut md, out, &f, "q–ε1 and N–ε1 of both runs (Fig. 23)");
    sum.figures.extend(f);
    let f = figures::fig_p_porosity(
        out,
        "fig09_p_porosity",
        &[
            (names[0].clone(), &ra, oa.0, oa.1),
            (names[1].clone(), &rb, ob.0, ob.1),
        ],
    )?;
    embed(
        &mut md,
        out,
        &f,
        "p against porosity reduction of both runs",
    );
    sum.figures.extend(f);
    // Maps at a common strain: the largest output strain both runs reached.
    let last_e = |r: &RunDir| {
        r.gauss
            .keys()
            .filter_map(|s| r.eps1_at(*s))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let target = last_e(&ra).min(last_e(&rb));
    let nearest = |r: &RunDir| {
        r.gauss
            .keys()
            .filter_map(|s| r.eps1_at(*s).map(|e| (*s, (e - target).abs())))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|x| x.0)
    };
    match (nearest(&ra), nearest(&rb)) {
        (Some(x), Some(y)) if target.is_finite() => {
            let fa = ra.field(x)?;
            let fb = rb.field(y)?;
            let titled = [
                (format!("{}: {}", names[0], strain_title(&ra, x)), &fa),
                (format!("{}: {}", names[1], strain_title(&rb, y)), &fb),
            ];
            for q in &MAPPED[..3] {
                let f = figures::fig_maps(out, &format!("fig24_{}", q.file), q, &titled, &[], &[])?;
                embed(
                    &mut md,
                    out,
                    &f,
                    &format!("{} of both runs (Fig. 24)", q.title),
                );
                sum.figures.extend(f);
            }
        }
        _ => {
            let m =
                "no Gauss-point field with a recorded ε1 in one of the runs: no maps".to_string();
            let _ = writeln!(md, "{m}\n");
            sum.missing.push(m);
        }
    }
    std::fs::write(&sum.report_md, &md)
        .with_context(|| format!("writing {}", sum.report_md.display()))?;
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
            return Err(crate::commands::bad("--compare takes two run folders"));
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
        return Err(crate::commands::bad(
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

#[cfg(test)]
mod tests {
    use super::case_line;

    #[test]
    fn case_line_says_reduced_off_the_papers_mesh() {
        assert_eq!(
            case_line("I", Some((14, 14))),
            "The paper's Case I (Table 2)."
        );
        let demo = case_line("I", Some((4, 4)));
        assert!(demo.starts_with("A reduced Case I (4 × 4)"), "{demo}");
        assert!(!demo.contains("The paper's Case"), "{demo}");
        assert!(case_line("I", Some((28, 28))).contains("on a 28 × 28 mesh"));
    }
}
