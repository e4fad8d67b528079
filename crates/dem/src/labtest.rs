//! Single-cell laboratory tests (`docs/model.md`, "Laboratory tests on one
//! cell"): isotropic compression with its
//! knee P*, and drained (constant σ3) or fixed-lateral biaxial tests with
//! their yield point C*. Each returns curve rows ([`Row`], the columns of
//! `curve.csv`, `docs/cli.md`, "Outputs").
//!
//! Axes: x lateral, y axial. σ1 = σ_yy, σ3 = σ_xx (compression positive),
//! p = (σ1 + σ3)/2, q = σ1 − σ3, ε1 = 1 − H_yy/H_yy,0, ε3 = 1 − H_xx/H_xx,0,
//! ε_v = 1 − A/A_0 (engineering, compression positive), all from the state
//! at the start of the test; `debonded` counts the bonds present at the
//! start that are broken now.
//!
//! **P\* (isotropic knee).** The test loads in equal pressure increments,
//! each converged by the servo. P\* is the knee of p against the porosity
//! reduction by the offset rule of [`crate::onset::knee`] (inelastic
//! porosity reduction `knee_offset`, default 0.005): the pressure where
//! pore collapse sets in, robust to the bursts of a single cell. The
//! former rule (the first increment whose secant modulus Δp/Δε_v falls
//! below ½ of the largest before it) is kept as [`knee`]; it stops at the
//! first burst.
//!
//! **C\* (biaxial yield).** With a hydrostatic curve of the same cell
//! (starting at or below σ3), C\* is where the test's porosity reduction
//! departs from it for good, by the rule of [`crate::onset::departure`]
//! (`BiaxOptions::departure`), as the paper defines it (Fig. 9). Without
//! one, the former rule below is used, and `rve envelope` runs the
//! hydrostatic curve itself. Former rule: the porosity reduction Δn =
//! n_0 − n of the test is compared, at the same mean stress p, with the
//! initial linear trend of Δn
//! versus p fitted (least squares, through the start point) to the rows
//! before the first bond breaks (at least [`MIN_FIT_ROWS`] rows). C\* is
//! the first row, searched from the first bond break on, where
//! |Δn − Δn_ref(p)| exceeds `threshold` × |Δn_ref(p)| and `abs_threshold`
//! (defaults 0.1 and 2e-4): the onset of shear-enhanced compaction (or of
//! dilation). The search starts at the first break because an intact
//! bonded cell is elastic; note that under deviatoric load its elastic
//! porosity reduction per unit p already exceeds the hydrostatic one by
//! ~20 %, so with a hydrostatic reference C\* is in practice the first
//! break after which the porosity departs — in the type-A cells of issue 3
//! it coincides with the first bond break of each test. A hydrostatic curve
//! that does not reach down to the test's p is extrapolated flat.

use crate::control::{self, Axis, ControlError, Controller, ServoReport, ServoSettings};
use crate::homogenize;
use crate::rve::{Rve, Stepper};
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

/// One row of `curve.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Axial strain 1 − H_yy/H_yy,0.
    pub eps1: f64,
    /// Axial stress σ_yy (Pa, compression +).
    pub sigma1: f64,
    /// Lateral stress σ_xx (Pa).
    pub sigma3: f64,
    /// Mean stress (σ1 + σ3)/2.
    pub p: f64,
    /// Deviator σ1 − σ3.
    pub q: f64,
    /// Porosity.
    pub porosity: f64,
    /// Bonds present at the start broken now.
    pub debonded: u64,
    /// Lateral strain 1 − H_xx/H_xx,0.
    pub eps3: f64,
    /// Volumetric strain 1 − A/A_0.
    pub eps_v: f64,
    /// Shear stress σ_xy (Pa).
    pub sigma_xy: f64,
    /// Broken in tension since the start.
    pub debonded_tension: u64,
    /// Broken in shear since the start.
    pub debonded_shear: u64,
    /// Force-carrying contacts.
    pub contacts: usize,
    /// Intact bonds.
    pub bonds: usize,
    /// Unbalanced-force ratio.
    pub unbalanced: f64,
}

/// The state a test's rows are measured from.
#[derive(Debug, Clone, Copy)]
pub struct Origin {
    h0: Matrix2<f64>,
    area0: f64,
    breaks0: crate::BondBreaks,
}

impl Origin {
    /// The origin at the cell's current state.
    pub fn of(rve: &Rve) -> Self {
        Origin {
            h0: rve.cell.h,
            area0: rve.cell.area(),
            breaks0: rve.breaks,
        }
    }

    /// The row of the cell's current state.
    pub fn row(&self, rve: &Rve) -> Row {
        let s = homogenize::stress(rve);
        let b = rve.breaks - self.breaks0;
        let (s1, s3) = (s[(1, 1)], s[(0, 0)]);
        Row {
            eps1: 1.0 - rve.cell.h[(1, 1)] / self.h0[(1, 1)],
            sigma1: s1,
            sigma3: s3,
            p: 0.5 * (s1 + s3),
            q: s1 - s3,
            porosity: homogenize::porosity(rve),
            debonded: b.total(),
            eps3: 1.0 - rve.cell.h[(0, 0)] / self.h0[(0, 0)],
            eps_v: 1.0 - rve.cell.area() / self.area0,
            sigma_xy: 0.5 * (s[(0, 1)] + s[(1, 0)]),
            debonded_tension: b.tension,
            debonded_shear: b.shear,
            contacts: rve.pairs.active().count(),
            bonds: rve.pairs.count(crate::PairState::Bonded),
            unbalanced: homogenize::unbalanced_ratio(rve),
        }
    }
}

/// Options of the isotropic test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IsoOptions {
    /// Final pressure (Pa).
    pub p_max: f64,
    /// Equal pressure increments from the current mean stress to `p_max`.
    pub increments: usize,
    /// Servo settings of each increment.
    pub servo: ServoSettings,
    /// P*: the inelastic porosity reduction of the offset rule.
    pub knee_offset: f64,
}

impl IsoOptions {
    /// Defaults: 50 increments, unbalanced tolerance 1e-2, knee offset 0.005.
    pub fn new(p_max: f64) -> Self {
        IsoOptions {
            p_max,
            increments: 50,
            servo: ServoSettings {
                tol_unbalanced: 1e-2,
                max_steps: 2_000_000,
                ..ServoSettings::default()
            },
            knee_offset: crate::onset::KneeRule::default().offset,
        }
    }
}

/// Result of the isotropic test.
#[derive(Debug, Clone, PartialEq)]
pub struct IsoResult {
    /// One row per converged increment (row 0: the start).
    pub rows: Vec<Row>,
    /// The knee P* (Pa), if one was found.
    pub p_star: Option<f64>,
    /// Set when an increment did not converge (the rows stop before it).
    pub failure: Option<ControlError>,
}

/// Isotropic compression from the current state to `opts.p_max`.
pub fn isotropic(rve: &mut Rve, opts: &IsoOptions, log: &mut dyn FnMut(&str)) -> IsoResult {
    let mut stepper = Stepper::new();
    let origin = Origin::of(rve);
    let first = origin.row(rve);
    let p0 = first.p;
    let mut rows = vec![first];
    let n = opts.increments.max(1);
    let mut failure = None;
    for k in 1..=n {
        let p = p0 + (opts.p_max - p0) * k as f64 / n as f64;
        match control::isotropic(rve, &mut stepper, p, opts.servo) {
            Ok(rep) => {
                let r = origin.row(rve);
                log(&format!(
                    "p = {:.4e} Pa: porosity {:.4}, eps_v {:.4e}, debonded {}, {} steps",
                    r.p, r.porosity, r.eps_v, r.debonded, rep.steps
                ));
                rows.push(r);
            }
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    let p_star = iso_knee(&rows, opts.knee_offset).map(|k| k.p_star);
    IsoResult {
        rows,
        p_star,
        failure,
    }
}

/// The offset knee of an isotropic curve ([`crate::onset::knee`] on p
/// against n₀ − n, offset `offset`); None without a knee or with too few rows.
pub fn iso_knee(rows: &[Row], offset: f64) -> Option<crate::onset::Knee> {
    let n0 = rows.first()?.porosity;
    let p: Vec<f64> = rows.iter().map(|r| r.p).collect();
    let dn: Vec<f64> = rows.iter().map(|r| n0 - r.porosity).collect();
    let rule = crate::onset::KneeRule {
        offset,
        ..Default::default()
    };
    crate::onset::knee(&p, &dn, &rule).ok().flatten()
}

/// The former knee rule: the pressure at the start of the first increment
/// (after at least two) whose secant bulk modulus Δp/Δε_v is below `ratio`
/// × the largest before it. Stops at the first burst of a single cell;
/// [`iso_knee`] replaces it.
pub fn knee(rows: &[Row], ratio: f64) -> Option<f64> {
    let mut kmax: f64 = 0.0;
    for k in 1..rows.len() {
        let dp = rows[k].p - rows[k - 1].p;
        let de = rows[k].eps_v - rows[k - 1].eps_v;
        let kk = if de > 0.0 { dp / de } else { f64::INFINITY };
        if k >= 3 && kmax.is_finite() && kk < ratio * kmax {
            return Some(rows[k - 1].p);
        }
        if kk.is_finite() {
            kmax = kmax.max(kk);
        }
    }
    None
}

/// How the lateral axis is driven in a biaxial test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Lateral {
    /// Drained: σ3 (Pa) held by the servo, after isotropic consolidation to it.
    Servo(f64),
    /// The lateral width is held fixed (σ3 is output).
    Fixed,
}

/// Gain of the lateral servo while shearing (the consolidation uses the
/// settings' gain). The affine stiffness overestimates the relaxed one
/// several times, so a full affine correction per update does not overshoot.
pub const LATERAL_GAIN: f64 = 1.0;

/// Integral gain of the lateral servo while shearing (see
/// [`ServoSettings::integral`]): removes the lag behind the axial loading.
pub const LATERAL_INTEGRAL: f64 = 0.2;

/// Options of the biaxial test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BiaxOptions {
    /// Lateral control.
    pub lateral: Lateral,
    /// Final axial strain ε1.
    pub axial_strain: f64,
    /// Axial strain rate R (1/s): L_yy = −R.
    pub rate: f64,
    /// A row every this much axial strain.
    pub record_every: f64,
    /// Servo settings of the consolidation and of the lateral hold.
    pub servo: ServoSettings,
    /// Consolidate isotropically to σ3 before shearing (servo lateral only).
    pub consolidate: bool,
    /// C* criterion: relative threshold.
    pub threshold: f64,
    /// C* criterion: absolute threshold on the porosity deviation.
    pub abs_threshold: f64,
    /// C* against a hydrostatic curve: the departure rule.
    #[serde(default)]
    pub departure: crate::onset::DepartureRule,
}

impl BiaxOptions {
    /// Defaults: rate 1 /s, a row every 1e-4 strain, consolidation with
    /// unbalanced tolerance 1e-3, C* thresholds 0.1 and 2e-4.
    pub fn new(lateral: Lateral, axial_strain: f64) -> Self {
        BiaxOptions {
            lateral,
            axial_strain,
            rate: 1.0,
            record_every: 1e-4,
            servo: ServoSettings {
                tol_unbalanced: 1e-3,
                max_steps: 3_000_000,
                ..ServoSettings::default()
            },
            consolidate: true,
            threshold: 0.1,
            abs_threshold: 2e-4,
            departure: crate::onset::DepartureRule::default(),
        }
    }
}

/// Result of a biaxial test.
#[derive(Debug, Clone, PartialEq)]
pub struct BiaxResult {
    /// Rows from the start of shearing.
    pub rows: Vec<Row>,
    /// The consolidation to σ3, if done.
    pub consolidation: Option<ServoReport>,
    /// Index of C* in `rows`, if found.
    pub yield_index: Option<usize>,
    /// Largest |σ_xx − σ3|/σ3 over the rows (servo lateral; 0 otherwise).
    pub sigma3_error: f64,
    /// DEM steps of the shearing.
    pub steps: u64,
}

/// A drained or fixed-lateral biaxial test from the current state.
/// `hydrostatic` is an optional (p, porosity) curve of the same cell for C*.
pub fn biaxial(
    rve: &mut Rve,
    opts: &BiaxOptions,
    hydrostatic: Option<&[(f64, f64)]>,
    log: &mut dyn FnMut(&str),
) -> Result<BiaxResult, ControlError> {
    let mut stepper = Stepper::new();
    let mut consolidation = None;
    let lateral_axis = match opts.lateral {
        Lateral::Servo(s3) => {
            if opts.consolidate {
                let rep = control::isotropic(rve, &mut stepper, s3, opts.servo)?;
                log(&format!(
                    "consolidated to {s3:.4e} Pa in {} steps (porosity {:.4}, {} bonds broken)",
                    rep.steps,
                    homogenize::porosity(rve),
                    rve.breaks.total()
                ));
                consolidation = Some(rep);
            }
            Axis::Stress(s3)
        }
        Lateral::Fixed => Axis::Rate(0.0),
    };
    let mut settings = opts.servo;
    settings.max_rate = settings.max_rate.max(5.0 * opts.rate);
    settings.gain = LATERAL_GAIN;
    settings.integral = LATERAL_INTEGRAL;
    let mut ctrl = Controller::new([lateral_axis, Axis::Rate(-opts.rate)], settings);
    let origin = Origin::of(rve);
    let mut rows = vec![origin.row(rve)];
    let per_row = ((opts.record_every / (opts.rate * rve.dt)).round() as u64).max(1);
    let h0 = rve.cell.h[(1, 1)];
    let mut steps = 0u64;
    let mut sigma3_error: f64 = 0.0;
    let s3 = match opts.lateral {
        Lateral::Servo(s) => Some(s),
        Lateral::Fixed => None,
    };
    let mut next_log = 0.01;
    while 1.0 - rve.cell.h[(1, 1)] / h0 < opts.axial_strain {
        ctrl.step(rve, &mut stepper);
        steps += 1;
        if steps.is_multiple_of(per_row) || 1.0 - rve.cell.h[(1, 1)] / h0 >= opts.axial_strain {
            let r = origin.row(rve);
            if !(r.sigma1.is_finite() && r.sigma3.is_finite()) {
                rve.cell.vel_grad = Matrix2::zeros();
                return Err(ControlError::Unstable { steps });
            }
            if let Some(s) = s3 {
                sigma3_error = sigma3_error.max((r.sigma3 - s).abs() / s.abs().max(1.0));
            }
            if r.eps1 >= next_log {
                log(&format!(
                    "eps1 {:.4}: q {:.4e} Pa, sigma3 {:.4e} Pa, porosity {:.4}, debonded {}",
                    r.eps1, r.q, r.sigma3, r.porosity, r.debonded
                ));
                next_log += 0.01;
            }
            rows.push(r);
        }
    }
    rve.cell.vel_grad = Matrix2::zeros();
    let yield_index = match hydrostatic {
        Some(h) => match departure_point(&rows, h, &opts.departure) {
            Ok(k) => k,
            Err(e) => {
                log(&format!("C*: {e}"));
                None
            }
        },
        None => yield_point(&rows, None, opts.threshold, opts.abs_threshold),
    };
    Ok(BiaxResult {
        rows,
        consolidation,
        yield_index,
        sigma3_error,
        steps,
    })
}

/// C* of a biaxial curve against a hydrostatic (p, porosity) curve by
/// [`crate::onset::departure`]: the row index, None without a departure.
pub fn departure_point(
    rows: &[Row],
    hydrostatic: &[(f64, f64)],
    rule: &crate::onset::DepartureRule,
) -> Result<Option<usize>, crate::onset::OnsetError> {
    let Some(first) = rows.first() else {
        return Ok(None);
    };
    let n0 = first.porosity;
    let p: Vec<f64> = rows.iter().map(|r| r.p).collect();
    let dn: Vec<f64> = rows.iter().map(|r| n0 - r.porosity).collect();
    let nh0 = hydrostatic.first().map_or(0.0, |h| h.1);
    let hp: Vec<f64> = hydrostatic.iter().map(|h| h.0).collect();
    let hd: Vec<f64> = hydrostatic.iter().map(|h| nh0 - h.1).collect();
    Ok(crate::onset::departure(&p, &dn, (&hp, &hd), rule)?.map(|d| d.index))
}

/// Rows of the linear fit of the C* criterion, at least.
pub const MIN_FIT_ROWS: usize = 3;

/// C* of a biaxial curve (see the module documentation): the index of the
/// first row whose porosity reduction departs from the reference.
pub fn yield_point(
    rows: &[Row],
    hydrostatic: Option<&[(f64, f64)]>,
    threshold: f64,
    abs_threshold: f64,
) -> Option<usize> {
    if rows.len() < 2 {
        return None;
    }
    let (p0, n0) = (rows[0].p, rows[0].porosity);
    let reference: Box<dyn Fn(f64) -> f64> = match hydrostatic {
        Some(h) if h.len() >= 2 => {
            let mut h: Vec<(f64, f64)> = h.to_vec();
            h.sort_by(|a, b| a.0.total_cmp(&b.0));
            let interp = move |p: f64| -> f64 {
                let i = h.partition_point(|x| x.0 < p).clamp(1, h.len() - 1);
                let (a, b) = (h[i - 1], h[i]);
                let t = if b.0 > a.0 {
                    (p - a.0) / (b.0 - a.0)
                } else {
                    0.0
                };
                a.1 + t * (b.1 - a.1)
            };
            let nh0 = interp(p0);
            Box::new(move |p| nh0 - interp(p))
        }
        _ => {
            let first_break = rows
                .iter()
                .position(|r| r.debonded > 0)
                .unwrap_or(rows.len());
            let m = first_break.max(MIN_FIT_ROWS).min(rows.len());
            let (mut sxx, mut sxy) = (0.0, 0.0);
            for r in &rows[1..m] {
                let x = r.p - p0;
                sxx += x * x;
                sxy += x * (n0 - r.porosity);
            }
            let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
            Box::new(move |p| b * (p - p0))
        }
    };
    let start = rows
        .iter()
        .position(|r| r.debonded > 0)
        .unwrap_or(rows.len())
        .max(1);
    (start..rows.len()).find(|&k| {
        let r = &rows[k];
        let dn = n0 - r.porosity;
        let dref = reference(r.p);
        let dev = (dn - dref).abs();
        dev > abs_threshold && dev > threshold * dref.abs()
    })
}

/// A straight line q = a + b p fitted by least squares, with its sum of
/// squared residuals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Line {
    /// Intercept (Pa).
    pub a: f64,
    /// Slope.
    pub b: f64,
    /// Sum of squared residuals (Pa²).
    pub sse: f64,
}

impl Line {
    /// The p-intercept −a/b (where q = 0).
    pub fn p_intercept(&self) -> f64 {
        -self.a / self.b
    }
}

/// Least-squares line through `pts` (p, q); None with fewer than 2 distinct p.
pub fn fit_line(pts: &[(f64, f64)]) -> Option<Line> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let sse = pts.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum();
    Some(Line { a, b, sse })
}

/// Two lines fitted to the points sorted by p, split where the total
/// squared residual is least (at least 2 points each side), preferring the
/// splits whose low-p line rises and high-p line falls (a shear line and a
/// cap) when there are any. Returns the lines (low p, high p) and the p
/// where they meet.
pub fn fit_two_lines(pts: &[(f64, f64)]) -> Option<(Line, Line, f64)> {
    let mut s = pts.to_vec();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best: Option<(Line, Line, f64, bool)> = None;
    for k in 2..=s.len().saturating_sub(2) {
        if let (Some(l1), Some(l2)) = (fit_line(&s[..k]), fit_line(&s[k..])) {
            let shaped = l1.b > 0.0 && l2.b < 0.0;
            let better = match best {
                None => true,
                Some(b) => {
                    (shaped && !b.3) || (shaped == b.3 && l1.sse + l2.sse < b.0.sse + b.1.sse)
                }
            };
            if better {
                let meet = if (l1.b - l2.b).abs() > 0.0 {
                    (l2.a - l1.a) / (l1.b - l2.b)
                } else {
                    f64::NAN
                };
                best = Some((l1, l2, meet, shaped));
            }
        }
    }
    best.map(|b| (b.0, b.1, b.2))
}
