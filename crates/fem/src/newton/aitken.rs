//! Aitken's dynamic relaxation of the Newton corrections (Irons–Tuck form;
//! [`super::NewtonSettings::aitken`]).

/// The relaxation factor and the previous unrelaxed correction.
pub(super) struct Aitken {
    omega: f64,
    prev: Vec<f64>,
}

impl Aitken {
    /// ω = 1, no previous correction.
    pub(super) fn new() -> Self {
        Self {
            omega: 1.0,
            prev: Vec::new(),
        }
    }

    /// Relaxes the correction δu_k of iteration k in place: from k = 2 on
    /// δu_k ← ω_k δu_k with ω_2 = 1 and, from k = 3,
    /// ω_k = −ω_{k−1} δu_{k−1}·(δu_k − δu_{k−1}) / |δu_k − δu_{k−1}|²
    /// over the free dofs, clamped to [0.1, 10] (kept when the denominator
    /// vanishes).
    pub(super) fn relax(&mut self, iteration: usize, correction: &mut [f64], constrained: &[bool]) {
        if iteration < 2 {
            return;
        }
        if iteration >= 3 {
            let (mut num, mut den) = (0.0, 0.0);
            for ((r, p), c) in correction.iter().zip(&self.prev).zip(constrained) {
                if !c {
                    let d = r - p;
                    num += p * d;
                    den += d * d;
                }
            }
            if den > 0.0 {
                self.omega = (-self.omega * num / den).clamp(0.1, 10.0);
            }
        }
        self.prev.clear();
        self.prev.extend_from_slice(correction);
        for d in correction.iter_mut() {
            *d *= self.omega;
        }
    }
}
