//! `fe2dem report --compare`: two runs overlaid (Figs. 23, 24).

use super::ReportSummary;
use super::figures::{self, GlobalCurves, MAPPED};
use super::markdown::{embed, headline, strain_title};
use super::onset::{onset, stages_of};
use super::reader::RunDir;
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;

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
    let ha = headline(&ra, &sa, oa, None);
    let hb = headline(&rb, &sb, ob, None);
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
