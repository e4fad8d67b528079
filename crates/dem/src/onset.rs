//! Detectors on a p – porosity-reduction curve (paper Fig. 9): the knee P*
//! of a hydrostatic curve and the departure C* of a sheared test from the
//! hydrostatic curve. Both take the curve in loading order as mean stress
//! p (Pa, compression positive) and porosity reduction Δn = n₀ − n, and both
//! are written for curves with *bursts*: a single cell compacts in a
//! staircase (a pore collapses, Δn jumps at nearly constant p, or p drops
//! under strain control), so no rule below looks at one increment alone.
//!
//! **Envelope.** Both rules first replace the curve by its running maxima,
//! p̂_k = max_{j≤k} p_j and Δn̂_k = max_{j≤k} Δn_j: a drop of p after a
//! burst under strain control becomes a flat step, as under pressure
//! control, and an elastic rebound of Δn does not count as dilation.
//!
//! **P\* (knee).** A continuous two-segment line p = a + b₁ Δn̂ + b₂ (Δn̂ − x_b)₊
//! is fitted to the envelope by least squares in p, the break x_b tried at
//! every row with at least [`KneeRule::min_side`] rows on each side; the
//! break with the least squared residual wins. P\* is the fitted p at the
//! break, a + b₁ x_b (the meeting point of the two lines). The break is a
//! knee only if the cell softens there: b₁ > 0 and the slope after,
//! b₁ + b₂, is at most [`KneeRule::max_softening`] (½) × b₁; otherwise
//! there is none. The fit takes the whole curve, so a test should stop
//! after the collapse but before the cell hardens again (p_max ≈ 1.5 P\*).
//! A least-squares break moves by a fraction of a step when bursts smaller
//! than the collapse precede it, where a first-increment rule stops at the
//! first burst; `tests/onset.rs` measures how much on synthetic staircases.
//!
//! **C\* (departure).** The hydrostatic curve of the same cell, (p_h, Δn_h),
//! must start at or below the test's initial p₀ (else
//! [`OnsetError::ReferenceAbove`]); it is read on its envelope, linearly
//! interpolated, and shifted to the test's start: Δn_ref(p) = Δn_h(p) −
//! Δn_h(p₀) (extrapolated linearly from its last two rows beyond its end).
//! The excess is e_k = Δn̂_k − Δn_ref(p̂_k), its tolerance
//! t_k = max([`DepartureRule::abs_tol`], [`DepartureRule::rel_tol`] ×
//! Δn_ref(p̂_k)). C\* is the first row k from which e_j > t_j holds for
//! **every** later row j (the departure is sustained to the end of the
//! curve): an early burst that the growing reference outgrows is skipped,
//! and the elastic mismatch between a sheared and a hydrostatic cell
//! (the porosity of a cell under deviatoric load falls 10–20 % faster per
//! unit p while it is intact) stays under the relative tolerance (¼).
//! C\* is reported as (p̂_k, row k).

use std::fmt;

/// Settings of the knee rule (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KneeRule {
    /// The slope of p over Δn after the break must be at most this
    /// fraction of the slope before it.
    pub max_softening: f64,
    /// Rows on each side of the break, at least.
    pub min_side: usize,
}

impl Default for KneeRule {
    fn default() -> Self {
        KneeRule {
            max_softening: 0.5,
            min_side: 3,
        }
    }
}

/// A knee found by [`knee`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knee {
    /// The row at the break.
    pub index: usize,
    /// P*: the fitted p at the break (Pa).
    pub p_star: f64,
    /// Δn at the break.
    pub dn_star: f64,
    /// dp/dΔn before the break (Pa).
    pub slope_before: f64,
    /// dp/dΔn after the break (Pa).
    pub slope_after: f64,
}

/// Settings of the departure rule (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepartureRule {
    /// Relative tolerance on the excess porosity reduction.
    pub rel_tol: f64,
    /// Absolute tolerance on the excess porosity reduction.
    pub abs_tol: f64,
}

impl Default for DepartureRule {
    fn default() -> Self {
        DepartureRule {
            rel_tol: 0.25,
            abs_tol: 5e-4,
        }
    }
}

/// Why a detector could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum OnsetError {
    /// The hydrostatic reference starts above the test's initial p.
    ReferenceAbove {
        /// The reference's lowest p (Pa).
        reference_start: f64,
        /// The test's initial p (Pa).
        test_start: f64,
    },
    /// Too few rows (or a non-finite value).
    Curve(String),
}

impl fmt::Display for OnsetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OnsetError::ReferenceAbove {
                reference_start,
                test_start,
            } => write!(
                f,
                "the hydrostatic reference starts at p = {reference_start:.4e} Pa, above the \
                 test's initial p = {test_start:.4e} Pa: run it from a cell at or below σ3"
            ),
            OnsetError::Curve(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for OnsetError {}

/// Running maxima of both coordinates (the envelope of the module
/// documentation).
pub fn envelope(p: &[f64], dn: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = p.len().min(dn.len());
    let (mut pe, mut de) = (Vec::with_capacity(m), Vec::with_capacity(m));
    let (mut pm, mut dm) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for k in 0..m {
        pm = pm.max(p[k]);
        dm = dm.max(dn[k]);
        pe.push(pm);
        de.push(dm);
    }
    (pe, de)
}

fn check(p: &[f64], dn: &[f64], min: usize) -> Result<(), OnsetError> {
    if p.len() != dn.len() {
        return Err(OnsetError::Curve(format!(
            "{} p values but {} porosity reductions",
            p.len(),
            dn.len()
        )));
    }
    if p.len() < min {
        return Err(OnsetError::Curve(format!(
            "{} rows, at least {min} needed",
            p.len()
        )));
    }
    if !p.iter().chain(dn).all(|v| v.is_finite()) {
        return Err(OnsetError::Curve("a non-finite value in the curve".into()));
    }
    Ok(())
}

/// Solve the 3 × 3 symmetric system `a x = b` (Cramer); None if singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let scale = a[0][0] * a[1][1] * a[2][2];
    if !(d.abs() > 1e-12 * scale.abs()) {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        *xc = det(m) / d;
    }
    Some(x)
}

/// The knee P* of a hydrostatic curve (see the module documentation).
/// `Ok(None)`: the curve does not soften by the rule's factor anywhere.
pub fn knee(p: &[f64], dn: &[f64], rule: &KneeRule) -> Result<Option<Knee>, OnsetError> {
    let side = rule.min_side.max(2);
    check(p, dn, 2 * side + 1)?;
    let (pe, de) = envelope(p, dn);
    let n = pe.len();
    // Scale both axes to O(1) for the normal equations.
    let (p0, d0) = (pe[0], de[0]);
    let ps = (pe[n - 1] - p0).abs().max(1e-300);
    let ds = (de[n - 1] - d0).abs().max(1e-300);
    let x: Vec<f64> = de.iter().map(|v| (v - d0) / ds).collect();
    let y: Vec<f64> = pe.iter().map(|v| (v - p0) / ps).collect();
    let mut best: Option<(f64, usize, [f64; 3])> = None;
    for b in side..n - side {
        let xb = x[b];
        // Rows with the same Δn as the break on both sides make the
        // hinge column degenerate; the solver rejects those.
        let mut a = [[0.0; 3]; 3];
        let mut r = [0.0; 3];
        for k in 0..n {
            let f = [1.0, x[k], (x[k] - xb).max(0.0)];
            for i in 0..3 {
                for j in 0..3 {
                    a[i][j] += f[i] * f[j];
                }
                r[i] += f[i] * y[k];
            }
        }
        let Some(c) = solve3(a, r) else { continue };
        let sse: f64 = (0..n)
            .map(|k| (y[k] - c[0] - c[1] * x[k] - c[2] * (x[k] - xb).max(0.0)).powi(2))
            .sum();
        if best.is_none_or(|bb| sse < bb.0) {
            best = Some((sse, b, c));
        }
    }
    let Some((_, b, c)) = best else {
        return Ok(None);
    };
    let (s1, s2) = (c[1], c[1] + c[2]);
    if !(s1 > 0.0 && s2 <= rule.max_softening * s1) {
        return Ok(None);
    }
    let to_pa = ps / ds;
    Ok(Some(Knee {
        index: b,
        p_star: p0 + ps * (c[0] + c[1] * x[b]),
        dn_star: de[b],
        slope_before: s1 * to_pa,
        slope_after: s2 * to_pa,
    }))
}

/// A departure found by [`departure`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Departure {
    /// The row of C*.
    pub index: usize,
    /// C*: the mean stress there (envelope, Pa).
    pub p: f64,
    /// The excess porosity reduction there.
    pub excess: f64,
}

/// C* of a sheared test against the hydrostatic curve `reference`
/// (p, Δn of its own start), see the module documentation. `Ok(None)`: no
/// sustained departure.
pub fn departure(
    p: &[f64],
    dn: &[f64],
    reference: (&[f64], &[f64]),
    rule: &DepartureRule,
) -> Result<Option<Departure>, OnsetError> {
    check(p, dn, 2)?;
    check(reference.0, reference.1, 2)?;
    let (pe, de) = envelope(p, dn);
    let (rp, rd) = envelope(reference.0, reference.1);
    // Strictly increasing p for interpolation: keep the last row of a flat step
    // (the Δn reached at that p).
    let mut h: Vec<(f64, f64)> = Vec::with_capacity(rp.len());
    for (&a, &b) in rp.iter().zip(&rd) {
        match h.last_mut() {
            Some(l) if a <= l.0 => l.1 = l.1.max(b),
            _ => h.push((a, b)),
        }
    }
    let p0 = pe[0];
    // A start within 0.1 % of the reference's counts as at it (the servo's
    // stress tolerance is 1e-3).
    if h[0].0 > p0 * (1.0 + 1e-3) + 1.0 {
        return Err(OnsetError::ReferenceAbove {
            reference_start: h[0].0,
            test_start: p0,
        });
    }
    if h.len() < 2 {
        return Err(OnsetError::Curve(
            "the hydrostatic reference does not rise in p".into(),
        ));
    }
    let interp = |x: f64| -> f64 {
        let i = h.partition_point(|v| v.0 < x).clamp(1, h.len() - 1);
        let (a, b) = (h[i - 1], h[i]);
        a.1 + (x - a.0) / (b.0 - a.0) * (b.1 - a.1)
    };
    let base = interp(p0);
    let d0 = de[0];
    let over: Vec<(bool, f64)> = (0..pe.len())
        .map(|k| {
            let r = interp(pe[k]) - base;
            let e = (de[k] - d0) - r;
            let t = rule.abs_tol.max(rule.rel_tol * r.abs());
            (e > t, e)
        })
        .collect();
    // The first row of the final run of rows above the tolerance.
    let mut k = over.len();
    while k > 0 && over[k - 1].0 {
        k -= 1;
    }
    if k == over.len() {
        return Ok(None);
    }
    Ok(Some(Departure {
        index: k,
        p: pe[k],
        excess: over[k].1,
    }))
}
