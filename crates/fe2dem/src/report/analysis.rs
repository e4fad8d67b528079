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
//! - the debonding peak = the step with the most bonds broken, when it is
//!   interior: some later step breaks fewer (a run that ends while the
//!   count still rises has no peak: its largest count is at the end, and
//!   the report says so, [`Stages::debond_rising_at_end`]).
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
    /// The debonding peak: the step with the largest debonding count, only
    /// when a later step breaks fewer bonds (an interior maximum).
    pub debond_peak_at: Option<usize>,
    /// The step with the largest debonding count, wherever it is (the
    /// largest burst, also when it is the last step).
    pub debond_max_at: Option<usize>,
}

impl Stages {
    /// Debonding with no interior peak: the largest count is not followed
    /// by a lower one (the run ended while debonding still rose).
    pub fn debond_rising_at_end(&self) -> bool {
        self.debond_max_at.is_some() && self.debond_peak_at.is_none()
    }
}

/// The step with the largest debonding count in `n` (the first of equal
/// ones; none without debonding), and whether it is a peak: some later
/// step breaks fewer bonds.
pub fn debond_peak(n: &[f64]) -> (Option<usize>, bool) {
    let max = n
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite() && **v > 0.0)
        .fold(None, |b: Option<(usize, f64)>, (i, &v)| match b {
            Some((_, bv)) if bv >= v => b,
            _ => Some((i, v)),
        });
    match max {
        Some((i, v)) => (Some(i), n[i + 1..].iter().any(|w| *w < v)),
        None => (None, false),
    }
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
    let (debond_max_at, interior) = debond_peak(n);
    let mut s = Stages {
        debond_peak_at: debond_max_at.filter(|_| interior),
        debond_max_at,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The debonding peak is a peak only when a lower step follows it.
    #[test]
    fn debonding_peak_only_when_interior() {
        // Interior: the burst at index 2, fewer after it.
        assert_eq!(debond_peak(&[0.0, 5.0, 30.0, 10.0, 12.0]), (Some(2), true));
        // Still rising at the end (the demo to 3 %): the largest count is
        // the last step's, no peak.
        assert_eq!(
            debond_peak(&[0.0, 7.0, 87.0, 29.0, 61.0, 100.0]),
            (Some(5), false)
        );
        // Flat at its largest to the end: no lower step follows, no peak.
        assert_eq!(debond_peak(&[1.0, 9.0, 9.0]), (Some(1), false));
        // A later step as large as the first maximum but a lower one between.
        assert_eq!(debond_peak(&[1.0, 9.0, 3.0, 9.0]), (Some(1), true));
        // No debonding, or none finite.
        assert_eq!(debond_peak(&[0.0, 0.0]), (None, false));
        assert_eq!(debond_peak(&[f64::NAN]), (None, false));
        assert_eq!(debond_peak(&[]), (None, false));
        let e: Vec<f64> = (0..6).map(|i| i as f64 * 1e-3).collect();
        let q: Vec<f64> = (0..6).map(|i| i as f64 * 1e6).collect();
        let st = detect_stages(&e, &q, &[0.0, 7.0, 87.0, 29.0, 61.0, 100.0]);
        assert_eq!((st.debond_peak_at, st.debond_max_at), (None, Some(5)));
        assert!(st.debond_rising_at_end());
        let st = detect_stages(&e, &q, &[0.0, 7.0, 87.0, 29.0, 61.0, 50.0]);
        assert_eq!((st.debond_peak_at, st.debond_max_at), (Some(2), Some(2)));
        assert!(!st.debond_rising_at_end());
    }
}
