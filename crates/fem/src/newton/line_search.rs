//! The residual line search ([`super::NewtonSettings::line_search`]).

use super::attempt::Attempt;
use super::scratch::{Scratch, Target};
use crate::material::BatchMaterial;

impl Scratch {
    /// Backtracks after a full correction (in `self.rhs`, taken from
    /// `du_prev`) raised the force ratio from `r0` to `full`:
    /// Δu ← Δu_prev + α δu with α from a quadratic model of ‖R(α)‖²,
    /// clamped to [0.1, 0.5], and once more with α/2 if the ratio is still
    /// above `r0`. Returns the force ratio of the iterate kept (the last).
    pub(super) fn backtrack<M: BatchMaterial>(
        &mut self,
        target: &Target,
        mat: &mut M,
        du_prev: &[f64],
        r0: f64,
        full: f64,
    ) -> Result<f64, Attempt> {
        let mut alpha = (r0 * r0 / (full * full + r0 * r0)).clamp(0.1, 0.5);
        let mut force_ratio = full;
        for _ in 0..2 {
            for ((u, p), d) in self.du.iter_mut().zip(du_prev).zip(&self.rhs) {
                *u = p + alpha * d;
            }
            force_ratio = self.respond(target, mat)?;
            tracing::debug!("  line search: alpha = {alpha:.3}, |R|/|f| = {force_ratio:.4e}");
            if force_ratio <= r0 {
                break;
            }
            alpha *= 0.5;
        }
        Ok(force_ratio)
    }
}
