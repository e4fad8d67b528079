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
//! **P\* (knee).** The elastic compliance c_e of the curve is the median
//! of the increment compliances (Δn̂_k − Δn̂_{k−1}) / (p̂_k − p̂_{k−1}) over
//! the first third of the increments (at least [`KneeRule::min_elastic`]):
//! a burst is one increment among many, so the median is that of the
//! elastic increments. The inelastic porosity reduction is
//! Δn_in,k = Δn̂_k − c_e (p̂_k − p̂_0), and P\* is the p̂ at which Δn_in first
//! reaches the offset [`KneeRule::offset`] (0.005, about ¾ of the porosity
//! of one placeholder pore, π (15 mm)² / A ≈ 0.007 in a type-A cell),
//! interpolated linearly in p̂ between the two rows around the crossing.
//! This is an offset yield (as the 0.2 % proof stress): bursts that
//! together release less than the offset do not count, however many, and
//! the cell may harden again after the collapse without moving P\*. On a
//! curve with a sharp knee and a soft branch of compliance R c_e, the
//! offset puts P\* later than the knee by offset / (c_e (R − 1)) in p
//! (0.2 MPa for c_e = 1.3e-9 /Pa, R = 20). The test must stay before the
//! knee for its first third of increments.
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

use serde::{Deserialize, Serialize};
use std::fmt;

/// Settings of the knee rule (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KneeRule {
    /// Inelastic porosity reduction that marks P*.
    pub offset: f64,
    /// Increments of the elastic median, at least.
    pub min_elastic: usize,
}

impl Default for KneeRule {
    fn default() -> Self {
        KneeRule {
            offset: 0.005,
            min_elastic: 3,
        }
    }
}

/// A knee found by [`knee`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knee {
    /// The first row at or past the crossing.
    pub index: usize,
    /// P* (Pa).
    pub p_star: f64,
    /// Elastic compliance c_e (1/Pa).
    pub compliance: f64,
}

/// Settings of the departure rule (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
    for (&a, &b) in p.iter().zip(dn) {
        pm = pm.max(a);
        dm = dm.max(b);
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

/// The knee P* of a hydrostatic curve (see the module documentation).
/// `Ok(None)`: the inelastic porosity reduction never reaches the offset.
pub fn knee(p: &[f64], dn: &[f64], rule: &KneeRule) -> Result<Option<Knee>, OnsetError> {
    let me = rule.min_elastic.max(1);
    check(p, dn, 3 * me + 1)?;
    let (pe, de) = envelope(p, dn);
    let n = pe.len();
    let mut c: Vec<f64> = (1..=((n - 1) / 3).max(me))
        .filter(|&k| pe[k] > pe[k - 1])
        .map(|k| (de[k] - de[k - 1]) / (pe[k] - pe[k - 1]))
        .collect();
    if c.len() < me {
        return Err(OnsetError::Curve(format!(
            "{} increments of rising p in the first third, at least {me} needed",
            c.len()
        )));
    }
    c.sort_by(f64::total_cmp);
    let m = c.len();
    let ce = if m % 2 == 1 {
        c[m / 2]
    } else {
        0.5 * (c[m / 2 - 1] + c[m / 2])
    };
    let inel = |k: usize| (de[k] - de[0]) - ce * (pe[k] - pe[0]);
    let Some(k) = (1..n).find(|&k| inel(k) >= rule.offset) else {
        return Ok(None);
    };
    let (a, b) = (inel(k - 1), inel(k));
    let t = if b > a {
        ((rule.offset - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Ok(Some(Knee {
        index: k,
        p_star: pe[k - 1] + t * (pe[k] - pe[k - 1]),
        compliance: ce,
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
