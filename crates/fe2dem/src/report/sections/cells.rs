//! Force chains and roses of the cells before and after their largest
//! debonding burst (Figs. 20, 21).

use super::Writer;
use crate::report::analysis::{self, Stages};
use crate::report::figures::{self, History};
use crate::report::markdown::{embed, strain_title};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Figs. 20, 21 of up to four snapshot Gauss points; `hs` are the
/// histories of [`super::figs17_19`].
pub(in crate::report) fn figs20_21(w: &mut Writer, hs: &[History], st: &Stages) {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum, missing) = (&mut w.md, &mut w.sum, &mut w.missing);
    let g = &run.global;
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
                    let _ = writeln!(md, "- {}:\n", strain_title(run, s));
                    for stem in ["force_chains", "rose_compressive", "rose_tensile"] {
                        let v: Vec<PathBuf> = f
                            .iter()
                            .filter(|p| p.file_stem().is_some_and(|x| x == stem))
                            .cloned()
                            .collect();
                        embed(md, run_dir, &v, &format!("{stem} (gp {gp}, step {s})"));
                    }
                    sum.figures.extend(f);
                }
                Err(e) => missing.push(format!("{e:#}")),
            }
        }
    }
}
