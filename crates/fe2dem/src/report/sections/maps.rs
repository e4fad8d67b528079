//! Contour maps on the deformed mesh: at the stage points (Figs. 7, 22)
//! and at the strains of the paper's own figures (Figs. 7, 8, 10, 14).

use super::Writer;
use crate::report::analysis::Stages;
use crate::report::figures::{self, MAPPED};
use crate::report::markdown::{embed, strain_title};
use crate::report::paper::PaperCase;
use crate::report::reader::{GaussField, RunDir};
use std::fmt::Write as _;
use std::path::Path;

/// Up to four Gauss-file steps for the contour maps: nearest to the yield,
/// the debonding peak, the second rise and the second peak, plus the last,
/// filled up with evenly spaced ones.
pub(in crate::report) fn map_steps(run: &RunDir, st: &Stages) -> Vec<u32> {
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

/// The maps at `steps` (Gauss-file steps), crosses at `marks`.
pub(in crate::report) fn maps(w: &mut Writer, steps: &[u32], marks: &[(u32, String)]) {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum, missing) = (&mut w.md, &mut w.sum, &mut w.missing);
    let mut fields: Vec<GaussField> = Vec::new();
    for s in steps {
        match run.field(*s) {
            Ok(f) => fields.push(f),
            Err(e) => missing.push(format!("{e:#}")),
        }
    }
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
                        strain_title(run, f.step)
                    ),
                    f,
                )
            })
            .collect();
        for q in &MAPPED {
            patch_and_smooth(
                (md, sum, missing),
                (run_dir, fig_dir),
                &format!("fig07_{}", q.file),
                q,
                &titled,
                marks,
                (q.title, "map"),
            );
        }
        let _ = writeln!(
            md,
            "Colour bars are fixed across each series; crosses: the Gauss points with histories. \
             Each map is drawn twice: each Gauss point's value on its quarter of the element, and \
             smoothed (nodal values interpolated over each element, same colour bar; see Methods).\n"
        );
    }
}

/// The maps at the output steps nearest the strains of the paper's maps of
/// `paper_case`, crosses at `marks`.
pub(in crate::report) fn paper_maps(
    w: &mut Writer,
    paper_case: Option<&PaperCase>,
    marks: &[(u32, String)],
) {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum, missing) = (&mut w.md, &mut w.sum, &mut w.missing);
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
                .map(|(f, e)| (format!("{} (paper {e} %)", strain_title(run, f.step)), f))
                .collect();
            for q in &MAPPED[..3] {
                patch_and_smooth(
                    (md, sum, missing),
                    (run_dir, fig_dir),
                    &format!("fig_paper_{}", q.file),
                    q,
                    &titled,
                    marks,
                    (
                        &format!("{} at the paper's strains", q.title),
                        "paper-strain map",
                    ),
                );
            }
        }
    }
}

/// The patch map of one quantity and, after it, its smoothed rendering
/// (`docs/cases.md`, "Outputs"): each embedded in `report.md` with its
/// caption (", smoothed" added), or listed as not produced, with `what` naming
/// the map.
fn patch_and_smooth(
    (md, sum, missing): (
        &mut String,
        &mut crate::report::ReportSummary,
        &mut Vec<String>,
    ),
    (run_dir, fig_dir): (&Path, &Path),
    name: &str,
    q: &figures::Quantity,
    titled: &[(String, &GaussField)],
    marks: &[(u32, String)],
    (caption, what): (&str, &str),
) {
    for smooth in [false, true] {
        let made = if smooth {
            figures::fig_maps_smooth(fig_dir, &format!("{name}_smooth"), q, titled, marks, &[])
        } else {
            figures::fig_maps(fig_dir, name, q, titled, marks, &[])
        };
        match made {
            Ok(f) => {
                let c = if smooth {
                    format!("{caption}, smoothed")
                } else {
                    caption.to_string()
                };
                embed(md, run_dir, &f, &c);
                sum.figures.extend(f);
            }
            Err(e) => {
                let w = if smooth {
                    format!("smoothed {what}")
                } else {
                    what.to_string()
                };
                missing.push(format!("{w} of {}: {e:#}", q.column));
            }
        }
    }
}
