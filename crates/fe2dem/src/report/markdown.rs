//! The words of `report.md`: titles, figure links, the headline table,
//! the Table 2 comparison, the bands over the run and the methods.

use super::analysis::Stages;
use super::bands::Band;
use super::figures::{mpa, pct};
use super::reader::RunDir;
use super::{paper, timeline};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// "ε1 = … % (step N)" of an output step.
pub(super) fn strain_title(run: &RunDir, step: u32) -> String {
    match run.eps1_at(step) {
        Some(e) => format!("ε1 = {:.2} % (step {step})", pct(e)),
        None => format!("step {step}"),
    }
}

/// `v` with `digits` decimals, or a dash.
pub(super) fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

fn rel(run_dir: &Path, p: &Path) -> String {
    p.strip_prefix(run_dir)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Links a figure (its PNG, and its SVG if written) into the markdown.
pub(super) fn embed(md: &mut String, run_dir: &Path, files: &[PathBuf], caption: &str) {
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

/// The debonding peak in words: its N and ε1 when it is interior; a run
/// whose largest count is its last step (or not followed by a lower one)
/// ended while debonding still rose, which is no peak.
pub(super) fn debond_words(run: &RunDir, st: &Stages) -> String {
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
pub(super) fn case_line(case: &str, mesh: Option<(i64, i64)>) -> String {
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
/// `on_p` is the rule's C* or P* ([`super::Onset::p`]): under strain control
/// a hydrostatic run's knee row comes after the pressure has dropped in the
/// collapse, so p at that row is not P*.
pub(super) fn headline(
    run: &RunDir,
    st: &Stages,
    on: (Option<usize>, bool),
    on_p: Option<f64>,
) -> Vec<(String, String)> {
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
    if !g.is_empty() {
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
            let p = on_p.unwrap_or(g.p[i]);
            format!("p = {:.2} MPa at ε1 = {:.2} %", mpa(p), pct(g.eps1[i]))
        }),
    ));
    rows
}

/// The run beside the paper's numbers, for a case of Table 2.
pub(super) fn table2_section(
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
pub(super) fn timeline_section(md: &mut String, tl: &timeline::Timeline) {
    let _ = writeln!(
        md,
        "Bands searched at every output step ({} steps, ε_q, ε_v and θ̄ both ways).\n",
        tl.steps.len()
    );
    let Some(c) = tl.clearest else {
        let _ = writeln!(md, "No band at any output step.\n");
        return;
    };
    let row = |r: &timeline::BandRow| {
        format!(
            "{} | {:.2} | {}{} | {:.1} | {:.1} | {:.2} | {:.4}",
            r.step,
            pct(r.eps1),
            r.field,
            if r.straight { "" } else { " (bent band)" },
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

/// How the report's numbers are found.
pub(super) const METHODS: &str = "## Methods\n\n\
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
- **Smoothed maps** (`*_smooth.png`): each element's Gauss values are fitted by a bilinear \
function of (ξ, η) (for the 2 × 2 rule the one through the four values) and extrapolated to its \
corner nodes; a node's value is the mean over the elements sharing it (mid-side nodes: the \
mean of their two corners); each element is drawn as 6 × 6 sub-quads, each with the bilinear \
interpolant of the nodal values at its centre, on the deformed Q8 map. The colour bar is the \
patch map's; extrapolated values beyond it are clamped. The mesh is read from the Gauss file \
(`element` column, the shared sub-cell corners).\n\
- **Bands over the run**: the detector below at every output step on ε_q, ε_v and the mean \
particle rotation θ̄ (the paper's Figs. 12 and 15), searched as θ̄ (`theta_ccw`) and as −θ̄ \
(`theta_cw`), since the two families of a cross pattern turn their disks in opposite senses; the clearest \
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
