//! The bands over the run and every band of the clearest band's output
//! step, with the detected axes drawn (Table 3).

use super::Writer;
use crate::report::figures::{self, MAPPED};
use crate::report::markdown::{embed, strain_title, timeline_section};
use crate::report::reader::GaussField;
use crate::report::timeline::{self, FIELDS, Timeline};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The map drawn under each searched field's band axes (an index of
/// [`MAPPED`]): θ̄ itself for both of its signs.
fn map_of(field: &str) -> usize {
    match field {
        "eps_v" => 0,
        "eps_q" => 1,
        _ => 3,
    }
}

/// Table 3; returns the field of the clearest band's step (else the last
/// output step), if there is one.
pub(in crate::report) fn table3(
    w: &mut Writer,
    tl: &Timeline,
) -> anyhow::Result<Option<GaussField>> {
    let (run, run_dir) = (w.run, w.run_dir);
    let fig_dir: &Path = &w.fig_dir;
    let (md, sum, missing) = (&mut w.md, &mut w.sum, &mut w.missing);
    let _ = writeln!(md, "## Localisation bands (Table 3)\n");
    timeline_section(md, tl);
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
            strain_title(run, f.step)
        );
        for col in FIELDS {
            let qk = map_of(col);
            match timeline::detect(f, col) {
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
                    let t = strain_title(run, f.step);
                    let fig = figures::fig_maps(
                        fig_dir,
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
        for col in FIELDS {
            let f: Vec<PathBuf> = sum
                .figures
                .iter()
                .filter(|p| {
                    p.file_stem()
                        .is_some_and(|s| s.to_string_lossy() == format!("bands_{col}"))
                })
                .cloned()
                .collect();
            embed(md, run_dir, &f, &format!("detected band axes on {col}"));
        }
    } else {
        let _ = writeln!(md, "No Gauss-point field: no band detection.\n");
    }

    Ok(band_field)
}
