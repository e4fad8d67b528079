//! The recorded Gauss points inside and outside a band (Figs. 17–19).

use super::Writer;
use crate::report::bands::{self, Band};
use crate::report::figures::{self, History};
use crate::report::markdown::{embed, fmt_opt};
use crate::report::reader::{GaussField, Table};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Whether a position lies inside a band (within half its width of its axis).
fn inside_band(p: [f64; 2], bands: &[Band]) -> bool {
    bands.iter().any(|b| {
        let t = b.tilt_deg.to_radians();
        let d = -t.sin() * (p[0] - b.centre[0]) + t.cos() * (p[1] - b.centre[1]);
        d.abs() <= 0.5 * b.width
    })
}

/// Figs. 17–19 and the table of the Gauss points; `last_field` is the
/// field of [`super::table3`]. Returns the histories drawn.
pub(in crate::report) fn figs17_19(
    w: &mut Writer,
    last_field: Option<&GaussField>,
) -> Vec<History> {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum, missing) = (&mut w.md, &mut w.sum, &mut w.missing);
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
        match figures::fig_histories(fig_dir, &hs) {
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
                    embed(md, run_dir, &v, cap);
                }
                sum.figures.extend(f);
            }
            Err(e) => missing.push(format!("histories: {e:#}")),
        }
    }

    hs
}
