//! `rve test biaxial`: one drained (or fixed-lateral) biaxial test.

use super::isotropic::{check_reference_start, read_hydrostatic, write_curve};
use super::{BiaxArgs, plot_or_warn};
use crate::commands::{bad, load_packing};
use crate::output::plot::{Chart, Series};
use dem::labtest;
use std::path::Path;

/// The options of `rve test biaxial` from its arguments, checked (the
/// packing, output folder and hydrostatic curve are not looked at).
pub fn biax_options(a: &BiaxArgs) -> anyhow::Result<labtest::BiaxOptions> {
    let fixed = match a.lateral.as_deref() {
        None | Some("servo") | Some("stress") => false,
        Some("fixed") => true,
        Some(o) => {
            return Err(bad(format!(
                "--lateral must be `fixed` or `servo`, found `{o}`"
            )));
        }
    };
    let lateral = if fixed {
        labtest::Lateral::Fixed
    } else {
        match a.sigma3 {
            Some(s) if s > 0.0 && s.is_finite() => labtest::Lateral::Servo(s),
            Some(s) => {
                return Err(bad(format!(
                    "--sigma3 must be a positive pressure in Pa, found {s}"
                )));
            }
            None => return Err(bad("--sigma3 is required unless --lateral fixed")),
        }
    };
    if !(a.axial_strain > 0.0 && a.axial_strain < 1.0) {
        return Err(bad(format!(
            "--axial-strain must be in (0, 1), found {}",
            a.axial_strain
        )));
    }
    if !(a.rate > 0.0 && a.rate.is_finite()) {
        return Err(bad(format!("--rate must be > 0 (1/s), found {}", a.rate)));
    }
    if a.record_every.is_nan() || a.record_every <= 0.0 {
        return Err(bad("--record-every must be > 0"));
    }
    let mut o = labtest::BiaxOptions::new(lateral, a.axial_strain);
    o.rate = a.rate;
    o.record_every = a.record_every;
    o.threshold = a.threshold;
    o.abs_threshold = a.abs_threshold;
    o.departure = dem::onset::DepartureRule {
        rel_tol: a.rel_tol,
        abs_tol: a.abs_tol,
    };
    if !(a.rel_tol >= 0.0 && a.abs_tol >= 0.0) {
        return Err(bad("--rel-tol and --abs-tol must be ≥ 0"));
    }
    o.servo.tol_unbalanced = a.tol_unbalanced;
    o.servo.max_rate = a.max_rate;
    o.consolidate = !a.no_consolidate;
    o.servo.validate().map_err(bad)?;
    Ok(o)
}

/// Run one biaxial test and write its folder. Returns the result and σ3.
pub(super) fn biaxial(
    a: &BiaxArgs,
    print_log: bool,
) -> anyhow::Result<(labtest::BiaxResult, Option<f64>)> {
    let o = biax_options(a)?;
    let hydro = a.hydrostatic.as_deref().map(read_hydrostatic).transpose()?;
    if let (Some(h), labtest::Lateral::Servo(s3)) = (&hydro, o.lateral) {
        check_reference_start(h, s3)?;
    }
    let rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    run_biaxial(rve, &o, hydro.as_deref(), &a.out, print_log)
}

pub(super) fn run_biaxial(
    mut rve: dem::Rve,
    o: &labtest::BiaxOptions,
    hydro: Option<&[(f64, f64)]>,
    out: &Path,
    print_log: bool,
) -> anyhow::Result<(labtest::BiaxResult, Option<f64>)> {
    let s3 = sigma3_of(o);
    let res = biaxial_result(&mut rve, o, hydro, print_log)?;
    write_biaxial(out, &res, s3)?;
    Ok((res, s3))
}

/// σ3 of a servo-controlled test, None for a fixed lateral width.
pub(super) fn sigma3_of(o: &labtest::BiaxOptions) -> Option<f64> {
    match o.lateral {
        labtest::Lateral::Servo(s) => Some(s),
        labtest::Lateral::Fixed => None,
    }
}

fn tag_of(s3: Option<f64>) -> String {
    s3.map(|v| format!("sigma3 {v:.3e}: ")).unwrap_or_default()
}

/// One biaxial test of `rve`, its log (tagged with σ3) at info level when
/// `print_log`, else at debug level; a failure is bad input tagged the same.
pub(super) fn biaxial_result(
    rve: &mut dem::Rve,
    o: &labtest::BiaxOptions,
    hydro: Option<&[(f64, f64)]>,
    print_log: bool,
) -> anyhow::Result<labtest::BiaxResult> {
    let tag = tag_of(sigma3_of(o));
    labtest::biaxial(rve, o, hydro, &mut |m| {
        if print_log {
            tracing::info!("{tag}{m}")
        } else {
            tracing::debug!("{tag}{m}")
        }
    })
    .map_err(|e| bad(format!("{tag}{e}")))
}

/// The folder of one biaxial test: `curve.csv` and its three charts.
pub(super) fn write_biaxial(
    out: &Path,
    res: &labtest::BiaxResult,
    s3: Option<f64>,
) -> anyhow::Result<()> {
    let tag = tag_of(s3);
    write_curve(out, &res.rows)?;
    let mut vlines = Vec::new();
    if let Some(k) = res.yield_index {
        vlines.push((res.rows[k].eps1, "C*".to_string()));
    }
    let q = Chart {
        title: "Biaxial test".into(),
        x_label: "axial strain".into(),
        y_label: "q (MPa)".into(),
        series: vec![Series {
            name: "q".into(),
            points: res.rows.iter().map(|r| (r.eps1, r.q / 1e6)).collect(),
        }],
        vlines: vlines.clone(),
    };
    plot_or_warn(&out.join("q_eps1.png"), &q);
    let n0 = res.rows[0].porosity;
    let por = Chart {
        title: "Porosity reduction".into(),
        x_label: "p (MPa)".into(),
        y_label: "porosity change".into(),
        series: vec![Series {
            name: "biaxial".into(),
            points: res
                .rows
                .iter()
                .map(|r| (r.p / 1e6, n0 - r.porosity))
                .collect(),
        }],
        vlines: res
            .yield_index
            .map(|k| vec![(res.rows[k].p / 1e6, "C*".to_string())])
            .unwrap_or_default(),
    };
    plot_or_warn(&out.join("porosity_p.png"), &por);
    let deb = Chart {
        title: "Debonding".into(),
        x_label: "axial strain".into(),
        y_label: "broken bonds".into(),
        series: vec![Series {
            name: "debonded".into(),
            points: res
                .rows
                .iter()
                .map(|r| (r.eps1, r.debonded as f64))
                .collect(),
        }],
        vlines,
    };
    plot_or_warn(&out.join("debonded_eps1.png"), &deb);
    if s3.is_some() {
        tracing::debug!("{tag}largest sigma3 error {:.2e}", res.sigma3_error);
    }
    Ok(())
}
