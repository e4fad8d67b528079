//! Damped holds ([`super::Holds`]): a sub-step that the undamped iteration
//! does not converge is taken as damped pseudo-steps, each committed, until
//! an iterate is in equilibrium (`docs/model.md`, "Damped holds").

use super::Solver;
use super::attempt::{Attempt, Damped, Reached};
use super::report::{FailedAttempt, StepReport, SubStep};
use super::settings::HoldStart;
use crate::bc::LoadStep;
use crate::error::{NewtonError, StepFailure};
use crate::material::BatchMaterial;

/// How the damped sub-step ended, when it did not fail the step.
pub(super) enum HoldOutcome {
    /// An iterate met the force test; its state is committed.
    Balanced,
    /// The first pseudo-step failed before anything was committed: the
    /// caller cuts the sub-step as usual.
    NotStarted(StepFailure),
}

impl Solver {
    /// Whether the undamped attempt that just failed with `reason` becomes
    /// the first pseudo-step: its last iterate's force ratio, when that is
    /// finite and, with [`HoldStart::Undamped`], no larger than the first
    /// iterate's (an attempt that drifted away is not kept);
    /// [`HoldStart::UndampedAny`] keeps any finite one.
    pub(super) fn undamped_start(
        &self,
        reason: &StepFailure,
        rows: &[super::IterationRecord],
    ) -> Option<f64> {
        let any = match self.settings.holds.start {
            HoldStart::Damped => return None,
            HoldStart::Undamped => false,
            HoldStart::UndampedAny => true,
        };
        if !matches!(reason, StepFailure::NotConverged { .. }) {
            return None;
        }
        let (first, last) = (rows.first()?.force_ratio, rows.last()?.force_ratio);
        (last.is_finite() && (any || last <= first)).then_some(last)
    }

    /// The sub-step [s, to] as damped pseudo-steps. `started`: the force
    /// ratio of a first pseudo-step already committed (the undamped
    /// attempt's last iterate), so that only holds remain. An error after
    /// the first commit fails the load step (the committed pseudo-steps
    /// cannot be taken back).
    pub(super) fn damped_substep<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        s: f64,
        to: f64,
        mat: &mut M,
        report: &mut StepReport,
        started: Option<f64>,
    ) -> Result<HoldOutcome, NewtonError> {
        let h = self.settings.holds;
        let (eta_min, eta_max) = (h.damping / ETA_RANGE, h.damping * ETA_RANGE);
        let mut eta = h.damping;
        let mut last_ratio = started.unwrap_or(f64::NAN);
        // The ratio that η adapts from: the last pseudo-step's, except after
        // an undamped start with `UndampedAny`, whose (possibly drifted)
        // iterate is no reference, so that the first hold runs at η₀.
        let mut reference = if h.start == HoldStart::UndampedAny {
            f64::NAN
        } else {
            last_ratio
        };
        let mut holds = 0;
        loop {
            let first = last_ratio.is_nan();
            let (from, min_steps) = if first { (s, 0) } else { (to, h.min_steps) };
            let damped = Damped {
                eta,
                min_steps,
                iterations: h.iterations,
            };
            match self.attempt(load, from, to, mat, Some(damped)) {
                Ok((rows, reached)) => {
                    if first {
                        tracing::info!(
                            "load step {}: sub-step [{s:.6}, {to:.6}] taken as damped pseudo-steps (eta = {eta})",
                            self.state.step + 1
                        );
                    }
                    let ratio = last_force_ratio(&rows);
                    if self.commit_pseudo_step(mat, report, rows, reached, from, to) {
                        return Ok(HoldOutcome::Balanced);
                    }
                    // Switched evolution relaxation: the damping follows the
                    // residual, so that the pseudo-steps lengthen as the
                    // specimen nears equilibrium.
                    if !first && reference > 0.0 && ratio.is_finite() {
                        eta = (eta * ratio / reference).clamp(eta_min, eta_max);
                    }
                    last_ratio = ratio;
                    reference = ratio;
                    if holds == h.max_holds {
                        return Err(self.unbalanced(
                            report,
                            s,
                            to,
                            holds,
                            ratio,
                            "the hold limit (max_holds) was reached".into(),
                        ));
                    }
                    holds += 1;
                }
                Err(Attempt::Retry(reason, rows)) => {
                    report.iterations += rows.len();
                    report.failures.push(FailedAttempt {
                        from,
                        to,
                        reason: reason.clone(),
                        iterations: rows,
                    });
                    // Nothing of this pseudo-step is committed: retry it
                    // with more damping (a shorter pseudo-time step).
                    if eta * RETRY_FACTOR <= eta_max {
                        eta *= RETRY_FACTOR;
                        tracing::debug!("  damped pseudo-step retried with eta = {eta}: {reason}");
                        continue;
                    }
                    if first {
                        return Ok(HoldOutcome::NotStarted(reason));
                    }
                    return Err(self.unbalanced(
                        report,
                        s,
                        to,
                        holds,
                        last_ratio,
                        reason.to_string(),
                    ));
                }
                Err(Attempt::Fatal(e)) => return Err(e),
            }
        }
    }

    fn unbalanced(
        &self,
        report: &StepReport,
        s: f64,
        to: f64,
        holds: usize,
        force_ratio: f64,
        last: String,
    ) -> NewtonError {
        NewtonError::StepFailed {
            step: self.state.step,
            cuts: report.cuts,
            fraction: to - s,
            at: s,
            last: StepFailure::Unbalanced {
                holds,
                force_ratio,
                last,
            },
        }
    }
}

/// η moves within [η₀/ETA_RANGE, η₀·ETA_RANGE].
const ETA_RANGE: f64 = 64.0;
/// A failed pseudo-step is retried with this many times the damping.
const RETRY_FACTOR: f64 = 4.0;

impl Solver {
    /// Commits a damped pseudo-step and files it: with `substeps` when it
    /// reached equilibrium (returns true), with `holds` otherwise.
    fn commit_pseudo_step<M: BatchMaterial>(
        &mut self,
        mat: &mut M,
        report: &mut StepReport,
        rows: Vec<super::IterationRecord>,
        reached: Reached,
        from: f64,
        to: f64,
    ) -> bool {
        report.iterations += rows.len();
        self.commit(mat);
        let sub = SubStep {
            from,
            to,
            iterations: rows,
        };
        let balanced = reached == Reached::Equilibrium;
        if balanced {
            report.substeps.push(sub);
        } else {
            report.holds.push(sub);
        }
        balanced
    }
}

fn last_force_ratio(rows: &[super::IterationRecord]) -> f64 {
    rows.last().map_or(f64::NAN, |r| r.force_ratio)
}
