//! `rve envelope`: biaxial tests at several σ3 and the fitted yield
//! envelope.

use super::biaxial::{biax_options, hydrostatic_reference, run_biaxial};
use super::isotropic::{check_reference_start, read_hydrostatic};
use super::{BiaxArgs, EnvelopeArgs, plot_or_warn};
use crate::commands::{bad, load_packing};
use crate::output::plot::{Chart, Series};
use anyhow::Context;
use dem::labtest;
use rayon::prelude::*;
use std::time::Instant;

/// `rve envelope`.
pub fn envelope(a: EnvelopeArgs) -> anyhow::Result<()> {
    if a.sigma3.is_empty() {
        return Err(bad("--sigma3 needs at least one pressure"));
    }
    let fit = a.fit.as_str();
    if !matches!(fit, "auto" | "linear" | "bilinear") {
        return Err(bad(format!(
            "--fit must be `auto`, `linear` or `bilinear`, found `{fit}`"
        )));
    }
    let template = BiaxArgs {
        packing: a.packing.clone(),
        sigma3: Some(a.sigma3[0]),
        axial_strain: a.axial_strain,
        rate: a.rate,
        lateral: None,
        out: a.out.clone(),
        record_every: 1e-4,
        hydrostatic: None,
        threshold: a.threshold,
        abs_threshold: a.abs_threshold,
        rel_tol: a.rel_tol,
        abs_tol: a.abs_tol,
        tol_unbalanced: 1e-3,
        max_rate: 1.0,
        no_consolidate: false,
    };
    let mut opts = Vec::new();
    for &s in &a.sigma3 {
        let mut t = template.clone();
        t.sigma3 = Some(s);
        opts.push(biax_options(&t)?);
    }
    let rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let s3min = a.sigma3.iter().copied().fold(f64::INFINITY, f64::min);
    let hydro = match a.hydrostatic.as_deref() {
        Some(h) => read_hydrostatic(h)?,
        None => hydrostatic_reference(&rve, s3min, a.reference_p_max, &a.out.join("hydrostatic"))?,
    };
    check_reference_start(&hydro, s3min)?;
    let hydro = Some(hydro);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()?;
    let t0 = Instant::now();
    let results: Vec<anyhow::Result<(labtest::BiaxResult, Option<f64>)>> = pool.install(|| {
        opts.par_iter()
            .zip(a.sigma3.par_iter())
            .map(|(o, s)| {
                let dir = a.out.join(format!("sigma3_{s:e}"));
                let r = run_biaxial(rve.clone(), o, hydro.as_deref(), &dir, false);
                if r.is_ok() {
                    tracing::info!("sigma3 {s:.3e} Pa done");
                }
                r
            })
            .collect()
    });
    let mut pts = Vec::new();
    let mut table = String::from("sigma3,p,q,eps1,porosity_change,debonded\n");
    for (res, &s) in results.into_iter().zip(&a.sigma3) {
        let (res, _) = res?;
        match res.yield_index {
            Some(k) => {
                let r = &res.rows[k];
                let dn = res.rows[0].porosity - r.porosity;
                table.push_str(&format!(
                    "{s:e},{:e},{:e},{:e},{dn:e},{}\n",
                    r.p, r.q, r.eps1, r.debonded
                ));
                println!(
                    "sigma3 {s:.4e}: C* at eps1 {:.5}, p {:.6e}, q {:.6e}",
                    r.eps1, r.p, r.q
                );
                pts.push((r.p, r.q));
            }
            None => println!(
                "sigma3 {s:.4e}: no yield point up to eps1 {}",
                a.axial_strain
            ),
        }
    }
    tracing::info!(
        "{} tests in {:.1} s",
        a.sigma3.len(),
        t0.elapsed().as_secs_f64()
    );
    std::fs::write(a.out.join("envelope.csv"), table)?;
    let lin = labtest::fit_line(&pts);
    let two = if pts.len() >= 4 {
        labtest::fit_two_lines(&pts)
    } else {
        None
    };
    if let Some(l) = lin {
        println!(
            "linear fit: q = {:.6e} + {:.6e} p, p-intercept {:.6e} Pa",
            l.a,
            l.b,
            l.p_intercept()
        );
    }
    if let Some((l1, l2, meet)) = two {
        println!(
            "two lines: q = {:.6e} + {:.6e} p (low p), q = {:.6e} + {:.6e} p (high p), meeting at p = {meet:.6e} Pa, p-intercept {:.6e} Pa",
            l1.a,
            l1.b,
            l2.a,
            l2.b,
            l2.p_intercept()
        );
    }
    let use_two = match fit {
        "bilinear" => true,
        "linear" => false,
        _ => two.is_some_and(|(l1, l2, _)| pts.len() >= 5 && l1.b > 0.0 && l2.b < 0.0),
    };
    let mut series = vec![Series {
        name: "C*".into(),
        points: pts.iter().map(|p| (p.0 / 1e6, p.1 / 1e6)).collect(),
    }];
    let p_star = if use_two {
        let (l1, l2, meet) =
            two.ok_or_else(|| bad("a two-line fit needs at least 4 yield points (2 per line)"))?;
        let pmin = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let ps = l2.p_intercept();
        series.push(Series {
            name: "fit".into(),
            points: vec![
                (pmin / 1e6, (l1.a + l1.b * pmin) / 1e6),
                (meet / 1e6, (l1.a + l1.b * meet) / 1e6),
                (ps / 1e6, 0.0),
            ],
        });
        ps
    } else {
        let l = lin.ok_or_else(|| {
            bad("the envelope needs at least 2 yield points with different p for a fit")
        })?;
        let pmin = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let ps = l.p_intercept();
        series.push(Series {
            name: "fit".into(),
            points: vec![(pmin / 1e6, (l.a + l.b * pmin) / 1e6), (ps / 1e6, 0.0)],
        });
        ps
    };
    let chart = Chart {
        title: "Yield envelope".into(),
        x_label: "p (MPa)".into(),
        y_label: "q (MPa)".into(),
        series,
        vlines: Vec::new(),
    };
    plot_or_warn(&a.out.join("envelope.png"), &chart);
    println!("P*: {p_star:.6e}");
    Ok(())
}
