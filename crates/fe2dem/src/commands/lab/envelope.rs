//! `rve envelope`: biaxial tests at several σ3 and the fitted yield
//! envelope. [`envelope_options`] checks the arguments, [`envelope_data`]
//! runs the tests and returns the numbers (the Python module's
//! `fe2dem.envelope` too), and [`envelope`] writes them as files.

use super::biaxial::{biax_options, biaxial_result, write_biaxial};
use super::isotropic::{check_reference_start, read_hydrostatic, write_curve};
use super::{BiaxArgs, EnvelopeArgs, plot_or_warn};
use crate::commands::{bad, load_packing};
use crate::output::plot::{Chart, Series};
use anyhow::Context;
use dem::labtest;
use rayon::prelude::*;
use std::time::Instant;

/// Which yield-line fit gives P* (`--fit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fit {
    /// Two lines when they are a rising and a falling one and there are at
    /// least 5 C* points, else one line.
    Auto,
    /// One line.
    Linear,
    /// Two lines; P* from the high-p one.
    Bilinear,
}

/// The hydrostatic curve C* is measured against.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// Given (p, porosity) rows, starting at or below the lowest σ3.
    Curve(Vec<(f64, f64)>),
    /// Run by the envelope: a copy of the cell brought isotropically to the
    /// lowest σ3, then `rve test isotropic` to `p_max` (Pa).
    Run { p_max: f64 },
}

/// The checked options of `rve envelope`.
#[derive(Debug, Clone)]
pub struct EnvelopeOptions {
    /// The confining pressures, in the order given.
    pub sigma3: Vec<f64>,
    /// The biaxial test at each σ3.
    pub biax: Vec<labtest::BiaxOptions>,
    /// The fit asked for.
    pub fit: Fit,
    /// The hydrostatic reference.
    pub reference: Reference,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
}

/// The options of `rve envelope` from its arguments, checked: σ3 (at least
/// one, each a positive pressure), the biaxial options, `--fit`, and the
/// reference: `hydrostatic` (the rows of `--hydrostatic`, read by the
/// caller; `a.hydrostatic` is not looked at) must start at or below the
/// lowest σ3, or without it `--reference-p-max` must be above it. The
/// packing and output folder are not looked at.
pub fn envelope_options(
    a: &EnvelopeArgs,
    hydrostatic: Option<Vec<(f64, f64)>>,
) -> anyhow::Result<EnvelopeOptions> {
    if a.sigma3.is_empty() {
        return Err(bad("--sigma3 needs at least one pressure"));
    }
    let fit = match a.fit.as_str() {
        "auto" => Fit::Auto,
        "linear" => Fit::Linear,
        "bilinear" => Fit::Bilinear,
        f => {
            return Err(bad(format!(
                "--fit must be `auto`, `linear` or `bilinear`, found `{f}`"
            )));
        }
    };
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
    let mut biax = Vec::new();
    for &s in &a.sigma3 {
        let mut t = template.clone();
        t.sigma3 = Some(s);
        biax.push(biax_options(&t)?);
    }
    let s3min = lowest(&a.sigma3);
    let reference = match hydrostatic {
        Some(h) => {
            check_reference_start(&h, s3min)?;
            Reference::Curve(h)
        }
        None => {
            let p_max = a.reference_p_max;
            if !(p_max > s3min && p_max.is_finite()) {
                return Err(bad(format!(
                    "--reference-p-max ({p_max:.4e} Pa) must be above the lowest sigma3 ({s3min:.4e} Pa)"
                )));
            }
            Reference::Run { p_max }
        }
    };
    Ok(EnvelopeOptions {
        sigma3: a.sigma3.clone(),
        biax,
        fit,
        reference,
        threads: a.threads,
    })
}

fn lowest(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The yield point C* of one test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CStar {
    /// Mean stress (Pa).
    pub p: f64,
    /// Deviatoric stress (Pa).
    pub q: f64,
    /// Axial strain.
    pub eps1: f64,
    /// Porosity reduction since the test's first row.
    pub porosity_change: f64,
    /// Broken bonds.
    pub debonded: u64,
}

/// One test of an envelope.
#[derive(Debug, Clone)]
pub struct EnvelopeTest {
    /// Its σ3 (Pa).
    pub sigma3: f64,
    /// Its curve and C* row.
    pub result: labtest::BiaxResult,
    /// C*, or None when the test found none.
    pub c_star: Option<CStar>,
}

/// The fit P* comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeFit {
    /// Two lines (else one).
    pub bilinear: bool,
    /// P*: the p-intercept of the (high-p) line (Pa).
    pub p_star: f64,
}

/// What `rve envelope` measures.
#[derive(Debug, Clone)]
pub struct EnvelopeResult {
    /// The tests, in the order of σ3 given.
    pub tests: Vec<EnvelopeTest>,
    /// The (p, porosity) rows of the hydrostatic reference used.
    pub hydrostatic: Vec<(f64, f64)>,
    /// The reference run by the envelope (None when one was given).
    pub hydrostatic_run: Option<labtest::IsoResult>,
    /// One line through the C* points (q = a + b p), with 2 or more of
    /// different p.
    pub linear: Option<labtest::Line>,
    /// Two lines (low p, high p) and the p where they meet, with 4 or more
    /// points.
    pub two_lines: Option<(labtest::Line, labtest::Line, f64)>,
    /// The fit `--fit` chose and its P*, or why there is none (too few C*
    /// points; the command line's error).
    pub fit: Result<EnvelopeFit, String>,
}

impl EnvelopeResult {
    /// The (p, q) of the C* points, in the order of σ3.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.tests
            .iter()
            .filter_map(|t| t.c_star.map(|c| (c.p, c.q)))
            .collect()
    }
}

/// A stage of an envelope, handed to [`envelope_data`]'s `on` as soon as it
/// is done (from the worker threads for the tests).
pub enum Stage<'a> {
    /// The hydrostatic reference the envelope ran, from `p0` to `p_max`
    /// (handed over before a failure of it is returned).
    Hydrostatic {
        p0: f64,
        p_max: f64,
        result: &'a labtest::IsoResult,
    },
    /// The test at `sigma3`.
    Test {
        sigma3: f64,
        result: &'a labtest::BiaxResult,
    },
}

/// Runs an envelope on copies of `rve` (left as it is): the hydrostatic
/// reference when none is given, then the biaxial tests in parallel, then
/// the fits. `on` sees each stage as it is done; an error from it stops
/// the envelope. A failed test is an error; too few C* points for the fit
/// is not (see [`EnvelopeResult::fit`]).
pub fn envelope_data(
    rve: &dem::Rve,
    opts: &EnvelopeOptions,
    on: &(dyn Fn(Stage<'_>) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<EnvelopeResult> {
    let s3min = lowest(&opts.sigma3);
    let (hydro, run) = match &opts.reference {
        Reference::Curve(h) => (h.clone(), None),
        Reference::Run { p_max } => {
            let res = hydrostatic_reference(rve, s3min, *p_max, on)?;
            (
                res.rows.iter().map(|r| (r.p, r.porosity)).collect(),
                Some(res),
            )
        }
    };
    check_reference_start(&hydro, s3min)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()?;
    let t0 = Instant::now();
    let results: Vec<anyhow::Result<labtest::BiaxResult>> = pool.install(|| {
        opts.biax
            .par_iter()
            .zip(opts.sigma3.par_iter())
            .map(|(o, &s)| {
                let mut cell = rve.clone();
                let r = biaxial_result(&mut cell, o, Some(&hydro), false)?;
                on(Stage::Test {
                    sigma3: s,
                    result: &r,
                })?;
                tracing::info!("sigma3 {s:.3e} Pa done");
                Ok(r)
            })
            .collect()
    });
    tracing::info!(
        "{} tests in {:.1} s",
        opts.sigma3.len(),
        t0.elapsed().as_secs_f64()
    );
    let mut tests = Vec::new();
    for (res, &s) in results.into_iter().zip(&opts.sigma3) {
        let result = res?;
        let c_star = result.yield_index.map(|k| {
            let r = &result.rows[k];
            CStar {
                p: r.p,
                q: r.q,
                eps1: r.eps1,
                porosity_change: result.rows[0].porosity - r.porosity,
                debonded: r.debonded,
            }
        });
        tests.push(EnvelopeTest {
            sigma3: s,
            result,
            c_star,
        });
    }
    let mut out = EnvelopeResult {
        tests,
        hydrostatic: hydro,
        hydrostatic_run: run,
        linear: None,
        two_lines: None,
        fit: Err(String::new()),
    };
    let pts = out.points();
    out.linear = labtest::fit_line(&pts);
    out.two_lines = if pts.len() >= 4 {
        labtest::fit_two_lines(&pts)
    } else {
        None
    };
    let use_two = match opts.fit {
        Fit::Bilinear => true,
        Fit::Linear => false,
        Fit::Auto => out
            .two_lines
            .is_some_and(|(l1, l2, _)| pts.len() >= 5 && l1.b > 0.0 && l2.b < 0.0),
    };
    out.fit = if use_two {
        out.two_lines
            .map(|(_, l2, _)| EnvelopeFit {
                bilinear: true,
                p_star: l2.p_intercept(),
            })
            .ok_or_else(|| "a two-line fit needs at least 4 yield points (2 per line)".into())
    } else {
        out.linear
            .map(|l| EnvelopeFit {
                bilinear: false,
                p_star: l.p_intercept(),
            })
            .ok_or_else(|| {
                "the envelope needs at least 2 yield points with different p for a fit".into()
            })
    };
    Ok(out)
}

/// The hydrostatic reference of an envelope: a copy of the cell brought
/// isotropically to `p0` (the lowest σ3), then `rve test isotropic` to
/// `p_max`. A failure of the latter is an error after `on` has seen it.
fn hydrostatic_reference(
    rve: &dem::Rve,
    p0: f64,
    p_max: f64,
    on: &(dyn Fn(Stage<'_>) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<labtest::IsoResult> {
    let mut cell = rve.clone();
    let o = labtest::IsoOptions::new(p_max);
    let mut stepper = dem::Stepper::new();
    dem::control::isotropic(&mut cell, &mut stepper, p0, o.servo).map_err(|e| {
        bad(format!(
            "bringing the cell to {p0:.4e} Pa for the hydrostatic reference: {e}"
        ))
    })?;
    let res = labtest::isotropic(&mut cell, &o, &mut |m| tracing::debug!("hydrostatic: {m}"));
    on(Stage::Hydrostatic {
        p0,
        p_max,
        result: &res,
    })?;
    if let Some(e) = &res.failure {
        return Err(bad(format!("the hydrostatic reference stopped: {e}")));
    }
    Ok(res)
}

/// `rve envelope`: [`envelope_data`], written to `--out` as it goes
/// (`hydrostatic/curve.csv`, `sigma3_<σ3>/`), then `envelope.csv`, the
/// fits on stdout and `envelope.png`.
pub fn envelope(a: EnvelopeArgs) -> anyhow::Result<()> {
    let hydro = a.hydrostatic.as_deref().map(read_hydrostatic).transpose()?;
    let opts = envelope_options(&a, hydro)?;
    let rve = load_packing(&a.packing.packing, a.packing.material.as_deref())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let write = |st: Stage<'_>| -> anyhow::Result<()> {
        match st {
            Stage::Hydrostatic { p0, p_max, result } => {
                write_curve(&a.out.join("hydrostatic"), &result.rows)?;
                if result.failure.is_none() {
                    match result.p_star {
                        Some(p) => println!("hydrostatic reference from {p0:.4e} Pa: P* {p:.6e}"),
                        None => println!(
                            "hydrostatic reference from {p0:.4e} Pa: no P* up to {p_max:.4e} Pa"
                        ),
                    }
                }
                Ok(())
            }
            Stage::Test { sigma3, result } => write_biaxial(
                &a.out.join(format!("sigma3_{sigma3:e}")),
                result,
                Some(sigma3),
            ),
        }
    };
    let res = envelope_data(&rve, &opts, &write)?;
    let mut table = String::from("sigma3,p,q,eps1,porosity_change,debonded\n");
    for t in &res.tests {
        let s = t.sigma3;
        match t.c_star {
            Some(c) => {
                table.push_str(&format!(
                    "{s:e},{:e},{:e},{:e},{:e},{}\n",
                    c.p, c.q, c.eps1, c.porosity_change, c.debonded
                ));
                println!(
                    "sigma3 {s:.4e}: C* at eps1 {:.5}, p {:.6e}, q {:.6e}",
                    c.eps1, c.p, c.q
                );
            }
            None => println!(
                "sigma3 {s:.4e}: no yield point up to eps1 {}",
                a.axial_strain
            ),
        }
    }
    std::fs::write(a.out.join("envelope.csv"), table)?;
    if let Some(l) = res.linear {
        println!(
            "linear fit: q = {:.6e} + {:.6e} p, p-intercept {:.6e} Pa",
            l.a,
            l.b,
            l.p_intercept()
        );
    }
    if let Some((l1, l2, meet)) = res.two_lines {
        println!(
            "two lines: q = {:.6e} + {:.6e} p (low p), q = {:.6e} + {:.6e} p (high p), meeting at p = {meet:.6e} Pa, p-intercept {:.6e} Pa",
            l1.a,
            l1.b,
            l2.a,
            l2.b,
            l2.p_intercept()
        );
    }
    let fit = res.fit.clone().map_err(bad)?;
    let pts = res.points();
    let pmin = lowest(&pts.iter().map(|p| p.0).collect::<Vec<_>>());
    let ps = fit.p_star;
    let line = match (fit.bilinear, res.two_lines, res.linear) {
        (true, Some((l1, _, meet)), _) => vec![
            (pmin / 1e6, (l1.a + l1.b * pmin) / 1e6),
            (meet / 1e6, (l1.a + l1.b * meet) / 1e6),
            (ps / 1e6, 0.0),
        ],
        (false, _, Some(l)) => vec![(pmin / 1e6, (l.a + l.b * pmin) / 1e6), (ps / 1e6, 0.0)],
        _ => unreachable!("a fit comes with its lines"),
    };
    let chart = Chart {
        title: "Yield envelope".into(),
        x_label: "p (MPa)".into(),
        y_label: "q (MPa)".into(),
        series: vec![
            Series {
                name: "C*".into(),
                points: pts.iter().map(|p| (p.0 / 1e6, p.1 / 1e6)).collect(),
            },
            Series {
                name: "fit".into(),
                points: line,
            },
        ],
        vlines: Vec::new(),
    };
    plot_or_warn(&a.out.join("envelope.png"), &chart);
    println!("P*: {p_star:.6e}", p_star = ps);
    Ok(())
}
