//! `rve test isotropic`, and the hydrostatic curve a biaxial test or an
//! envelope measures C* against.

use super::{IsoArgs, plot_or_warn};
use crate::commands::{bad, load_packing};
use crate::output::plot::{Chart, Series};
use anyhow::Context;
use dem::labtest;
use std::path::Path;

/// Writes `dir/curve.csv`.
pub(super) fn write_curve(dir: &Path, rows: &[labtest::Row]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("curve.csv");
    std::fs::write(&path, crate::output::curve::curve_csv(rows))
        .with_context(|| format!("writing {}", path.display()))
}

/// The options of `rve test isotropic` from its arguments, checked (the
/// packing and output folder are not looked at).
pub fn iso_options(a: &IsoArgs) -> anyhow::Result<labtest::IsoOptions> {
    if !(a.p_max > 0.0 && a.p_max.is_finite()) {
        return Err(bad(format!(
            "--p-max must be a positive pressure in Pa, found {}",
            a.p_max
        )));
    }
    if a.increments == 0 {
        return Err(bad("--increments must be at least 1"));
    }
    let mut o = labtest::IsoOptions::new(a.p_max);
    o.increments = a.increments;
    o.knee_offset = a.knee_offset;
    o.servo.tol_unbalanced = a.tol_unbalanced;
    o.servo.tol_stress = a.tol_stress;
    o.servo.max_rate = a.max_rate;
    o.servo.max_steps = a.max_steps;
    o.servo.validate().map_err(bad)?;
    Ok(o)
}

pub(super) fn isotropic(a: IsoArgs) -> anyhow::Result<()> {
    let o = iso_options(&a)?;
    let mut rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    let res = labtest::isotropic(&mut rve, &o, &mut |m| tracing::info!("{m}"));
    write_curve(&a.out, &res.rows)?;
    let n0 = res.rows[0].porosity;
    let chart = Chart {
        title: "Isotropic compression".into(),
        x_label: "porosity change".into(),
        y_label: "p (MPa)".into(),
        series: vec![Series {
            name: "p".into(),
            points: res
                .rows
                .iter()
                .map(|r| (n0 - r.porosity, r.p / 1e6))
                .collect(),
        }],
        vlines: Vec::new(),
    };
    plot_or_warn(&a.out.join("isotropic.png"), &chart);
    if let Some(e) = res.failure {
        return Err(bad(format!(
            "the isotropic test stopped before {:.4e} Pa ({} rows written): {e}",
            a.p_max,
            res.rows.len()
        )));
    }
    match res.p_star {
        Some(p) => println!("P*: {p:.6e}"),
        None => println!("P*: none (no knee up to {:.4e} Pa)", a.p_max),
    }
    Ok(())
}

/// The (p, porosity) rows of a hydrostatic curve (`--hydrostatic`): at
/// least two.
pub fn read_hydrostatic(path: &Path) -> anyhow::Result<Vec<(f64, f64)>> {
    let out = crate::output::csv::read_two_columns(
        path,
        ("p", "porosity"),
        "(a curve.csv of `rve test isotropic` is expected)",
    )?;
    if out.len() < 2 {
        return Err(bad(format!("{}: fewer than 2 rows", path.display())));
    }
    Ok(out)
}

/// A hydrostatic reference must start at or below σ3 (within the servo's
/// tolerance, 1e-3).
pub fn check_reference_start(h: &[(f64, f64)], s3: f64) -> anyhow::Result<()> {
    let start = h.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
    if start > s3 * (1.0 + 1e-3) + 1.0 {
        return Err(bad(format!(
            "the hydrostatic curve starts at p = {start:.4e} Pa, above sigma3 = {s3:.4e} Pa: \
             run it from a cell brought to sigma3 or below (rve prepare --to-pressure)"
        )));
    }
    Ok(())
}
