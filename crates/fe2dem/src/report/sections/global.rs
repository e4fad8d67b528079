//! The global response: q and debonding against ε1 (Fig. 6), p against
//! porosity reduction (Fig. 9).

use super::Writer;
use crate::report::analysis::Stages;
use crate::report::figures::{self, GlobalCurves};
use crate::report::markdown::embed;
use std::fmt::Write as _;
use std::path::Path;

/// Fig. 6, circles at the strains of the maps (`steps`).
pub(in crate::report) fn fig06(w: &mut Writer, st: Stages, steps: &[u32]) -> anyhow::Result<()> {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum) = (&mut w.md, &mut w.sum);
    let g = &run.global;
    let _ = writeln!(md, "## Global response (Fig. 6)\n");
    if g.len() >= 2 {
        let curves = [GlobalCurves {
            name: run.case.name.clone(),
            run,
            stages: st,
        }];
        let f = figures::fig_q_n(fig_dir, "fig06_q_N", &curves, steps)?;
        embed(
            md,
            run_dir,
            &f,
            "q–ε1 and debonding N–ε1; dashed lines: stage boundaries; circles a, b, …: strains of the maps",
        );
        sum.figures.extend(f);
    }

    Ok(())
}

/// Fig. 9, C* (P* for a hydrostatic run) marked: `on` = (row, hydrostatic?).
pub(in crate::report) fn fig09(w: &mut Writer, on: (Option<usize>, bool)) -> anyhow::Result<()> {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum, missing) = (&mut w.md, &mut w.sum, &mut w.missing);
    let g = &run.global;
    let _ = writeln!(md, "## Mean stress versus porosity reduction (Fig. 9)\n");
    if g.len() >= 2 {
        let f = figures::fig_p_porosity(
            fig_dir,
            "fig09_p_porosity",
            &[(run.case.name.clone(), run, on.0, on.1)],
        )?;
        embed(
            md,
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

    Ok(())
}
