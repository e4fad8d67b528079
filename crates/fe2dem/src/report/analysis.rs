//! Curve analysis for the report: the four stages of the q–ε1 curve
//! (paper Fig. 6) and the onset of accelerated compaction C* / P*
//! (paper Fig. 9). Std only; compression positive.
//!
//! **Stages** (`detect_stages`), with a relative tolerance `tol` = 2 % of
//! the largest q:
//! - *yield* (end of stage I) = the first local maximum of q that is
//!   followed by a drop of at least `tol` before q exceeds it again; if q
//!   never drops, the first point where the tangent stiffness (over three
//!   points) falls below 30 % of the initial stiffness (least-squares slope
//!   of the first points up to 30 % of the largest q);
//! - *second rise* (end of the plateau, stage II): walking back from the
//!   largest q after the yield while q keeps rising (dips under `tol`/4
//!   allowed), the last point within `tol` of the lowest q of that rise;
//! - *second peak* (end of stage III) = the global maximum of q after the
//!   second rise, when q then drops by at least `tol` (softening, stage IV).
//! - the debonding peak = the step with the most bonds broken.
//!
//! **C* / P*** (`compaction_onset`): the porosity reduction Δφ = φ0 − φ is
//! fitted by a straight line in p over the initial part of the loading
//! (points with p ≤ p0 + 25 % of the range up to the largest p, at least
//! three); C* is the first p at which Δφ exceeds the line by more than
//! `rel` (10 %) of the line's rise b·(p − p0) and by at least 1e-4, and
//! stays above it for the next two points. For a hydrostatic run the same
//! point is P*.

/// The stages of a q–ε1 curve: indices into the curve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stages {
    /// First peak (yield), end of stage I.
    pub yield_at: Option<usize>,
    /// Start of the second rise, end of stage II (plateau).
    pub second_rise_at: Option<usize>,
    /// Second peak, end of stage III.
    pub second_peak_at: Option<usize>,
    /// The step with the largest debonding count.
    pub debond_peak_at: Option<usize>,
}

fn slope(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

/// Detect the stages of q(ε1); `n` is the debonding count per step.
pub fn detect_stages(eps1: &[f64], q: &[f64], n: &[f64]) -> Stages {
    let mut s = Stages {
        debond_peak_at: n
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite() && **v > 0.0)
            .fold(None, |b: Option<(usize, f64)>, (i, &v)| match b {
                Some((_, bv)) if bv >= v => b,
                _ => Some((i, v)),
            })
            .map(|b| b.0),
        ..Default::default()
    };
    let m = eps1.len().min(q.len());
    if m < 4 {
        return s;
    }
    let (eps1, q) = (&eps1[..m], &q[..m]);
    let qmax = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if qmax.is_nan() || qmax <= 0.0 {
        return s;
    }
    let tol = 0.02 * qmax;
    // First local maximum followed by a drop of tol.
    let mut yield_at = None;
    let mut i = 1;
    while i < m {
        if q[i] >= q[i - 1] && (i + 1 == m || q[i] > q[i + 1]) {
            let mut j = i + 1;
            let mut dropped = false;
            while j < m && q[j] <= q[i] {
                if q[i] - q[j] >= tol {
                    dropped = true;
                    break;
                }
                j += 1;
            }
            if dropped {
                yield_at = Some(i);
                break;
            }
        }
        i += 1;
    }
    if yield_at.is_none() {
        // Stiffness loss.
        let k: Vec<usize> = (0..m).take_while(|&i| q[i] <= 0.3 * qmax).collect();
        let k = if k.len() < 3 {
            (0..3.min(m)).collect()
        } else {
            k
        };
        let xs: Vec<f64> = k.iter().map(|&i| eps1[i]).collect();
        let ys: Vec<f64> = k.iter().map(|&i| q[i]).collect();
        if let Some((_, e0)) = slope(&xs, &ys)
            && e0 > 0.0
        {
            for i in 1..m - 1 {
                let de = eps1[i + 1] - eps1[i - 1];
                if de > 0.0 && q[i] > 0.3 * qmax && (q[i + 1] - q[i - 1]) / de < 0.3 * e0 {
                    yield_at = Some(i);
                    break;
                }
            }
        }
    }
    s.yield_at = yield_at;
    let Some(y) = yield_at else { return s };
    let gmax = (y..m).fold(y, |b, i| if q[i] > q[b] { i } else { b });
    if gmax > y + 1 && q[gmax] > q[y] + tol {
        // Walk back from the largest q while q keeps rising (dips under
        // tol/4 allowed), then take the last point at the plateau level
        // (within tol of the lowest q of that rise).
        let mut r0 = gmax;
        while r0 > y + 1 && q[r0 - 1] < q[r0] + 0.25 * tol {
            r0 -= 1;
        }
        let floor = (r0..=gmax).map(|i| q[i]).fold(f64::INFINITY, f64::min);
        s.second_rise_at = (r0..gmax).rev().find(|&i| q[i] <= floor + tol);
        if let Some(r) = s.second_rise_at
            && gmax > r
            && (gmax + 1..m).any(|i| q[gmax] - q[i] >= tol)
        {
            s.second_peak_at = Some(gmax);
        }
    }
    s
}

/// The onset of accelerated compaction: the index where the porosity
/// reduction `dphi` departs from its initial linear trend in `p`.
pub fn compaction_onset(p: &[f64], dphi: &[f64], rel: f64) -> Option<usize> {
    let m = p.len().min(dphi.len());
    if m < 6 {
        return None;
    }
    let imax = (0..m).fold(0, |b, i| if p[i] > p[b] { i } else { b });
    let p0 = p[0];
    let lim = p0 + 0.25 * (p[imax] - p0);
    let mut k: Vec<usize> = (0..=imax).take_while(|&i| p[i] <= lim).collect();
    if k.len() < 3 {
        k = (0..3.min(imax + 1)).collect();
    }
    if k.len() < 3 {
        return None;
    }
    let xs: Vec<f64> = k.iter().map(|&i| p[i]).collect();
    let ys: Vec<f64> = k.iter().map(|&i| dphi[i]).collect();
    let (a, b) = slope(&xs, &ys)?;
    let excess = |i: usize| {
        let lin = a + b * p[i];
        let thr = (rel * (b * (p[i] - p0)).abs()).max(1e-4);
        dphi[i] - lin > thr
    };
    let start = *k.last()? + 1;
    (start..m.saturating_sub(2)).find(|&i| excess(i) && excess(i + 1) && excess(i + 2))
}
