//! What the driver reports: the convergence tables of a load step (printed
//! to the log by [`StepReport`]'s `Display`) and the noise probe's rows.

use serde::{Deserialize, Serialize};

use crate::bc::GlobalResponse;
use crate::error::StepFailure;

/// One row of the convergence table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// ‖δu‖/‖Δu‖.
    pub displacement_ratio: f64,
    /// ‖R_free‖/max(‖f_int‖, ‖f_ext‖) after the update.
    pub force_ratio: f64,
}

/// A converged sub-step [from, to] of a load step and its table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubStep {
    /// Start, as a fraction of the step.
    pub from: f64,
    /// End, as a fraction of the step.
    pub to: f64,
    /// Convergence table.
    pub iterations: Vec<IterationRecord>,
}

/// An abandoned attempt.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedAttempt {
    /// Start, as a fraction of the step.
    pub from: f64,
    /// Intended end.
    pub to: f64,
    /// Why it was abandoned.
    pub reason: StepFailure,
    /// Its table up to the failure.
    pub iterations: Vec<IterationRecord>,
}

/// Report of one load step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// Step number (0-based; the state's counter before the step).
    pub step: usize,
    /// Newton iterations over all converged and abandoned sub-steps.
    pub iterations: usize,
    /// Cuts (halvings) taken.
    pub cuts: usize,
    /// Converged sub-steps with their tables.
    pub substeps: Vec<SubStep>,
    /// Abandoned attempts.
    pub failures: Vec<FailedAttempt>,
    /// Global response after the step.
    pub response: GlobalResponse,
    /// Sub-steps accepted without convergence
    /// ([`super::NewtonSettings::accept_unconverged`]).
    pub unconverged: usize,
    /// Damped pseudo-steps committed on the way to an equilibrium state
    /// ([`super::Holds`]): not equilibrium states themselves, so apart
    /// from `substeps` (the last pseudo-step of a damped sub-step, which
    /// meets the force test, is in `substeps`).
    pub holds: Vec<SubStep>,
}

impl StepReport {
    /// The largest force ratio ‖R‖/‖f‖ of the accepted iterates (the last
    /// row of each accepted sub-step): how far from equilibrium the step was
    /// left. 0 for a step with no sub-step.
    pub fn accepted_force_ratio(&self) -> f64 {
        self.substeps
            .iter()
            .filter_map(|s| s.iterations.last())
            .map(|r| r.force_ratio)
            .fold(0.0, f64::max)
    }
}

impl std::fmt::Display for StepReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.response;
        writeln!(
            f,
            "load step {}: {} iterations, {} cuts; eps1 = {:.6e}, sigma1 = {:.6e}, sigma3 = {:.6e}, eps3 = {:.6e}, eps_v = {:.6e}",
            self.step + 1,
            self.iterations,
            self.cuts,
            r.eps1,
            r.sigma1,
            r.sigma3,
            r.eps3,
            r.eps_v
        )?;
        let table =
            |f: &mut std::fmt::Formatter<'_>, rows: &[IterationRecord]| -> std::fmt::Result {
                writeln!(f, "    iter   |du|/|Du|      |R|/|f|")?;
                for row in rows {
                    writeln!(
                        f,
                        "    {:4}   {:.4e}   {:.4e}",
                        row.iteration, row.displacement_ratio, row.force_ratio
                    )?;
                }
                Ok(())
            };
        for a in &self.failures {
            writeln!(f, "  abandoned [{:.6}, {:.6}]: {}", a.from, a.to, a.reason)?;
            table(f, &a.iterations)?;
        }
        for (k, h) in self.holds.iter().enumerate() {
            writeln!(
                f,
                "  damped pseudo-step {} at [{:.6}, {:.6}] (not in equilibrium)",
                k + 1,
                h.from,
                h.to
            )?;
            table(f, &h.iterations)?;
        }
        for s in &self.substeps {
            writeln!(f, "  sub-step [{:.6}, {:.6}]", s.from, s.to)?;
            table(f, &s.iterations)?;
        }
        Ok(())
    }
}

/// Result of [`super::Solver::noise_probe`].
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseProbe {
    /// Force ratio after each Newton iteration taken first.
    pub iterations: Vec<f64>,
    /// ‖R(Δu)‖/‖f‖ at the probed iterate.
    pub force_ratio: f64,
    /// One row per ε.
    pub rows: Vec<NoiseRow>,
}

/// ‖R‖ at Δu + ε δu.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseRow {
    /// ε.
    pub eps: f64,
    /// ‖R(Δu + ε δu)‖/‖f‖.
    pub force_ratio: f64,
    /// ‖R(Δu + ε δu) − R(Δu)‖/‖f‖.
    pub change: f64,
}
