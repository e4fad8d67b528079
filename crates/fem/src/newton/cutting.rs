//! Step cutting (module doc of [`super`]): a load step is taken as
//! sub-steps of size 2^−level; a failed attempt halves the size, a
//! converged sub-step of the full current size doubles it again.

use nalgebra::Matrix2;

use super::Solver;
use super::attempt::Attempt;
use super::hold::HoldOutcome;
use super::report::{FailedAttempt, StepReport, SubStep};
use super::scratch::evaluate_checked;
use crate::bc::{GlobalResponse, LoadStep, check_rigid_modes};
use crate::error::{NewtonError, StepFailure};
use crate::material::{BatchMaterial, MaterialError};

impl Solver {
    /// Advances the state by one load step, cutting it as needed.
    pub fn step<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        mat: &mut M,
    ) -> Result<StepReport, NewtonError> {
        let mesh = &self.state.mesh;
        load.validate(mesh)?;
        if mat.len() != mesh.n_gauss_points() {
            return Err(NewtonError::Material(MaterialError::BatchSize {
                expected: mesh.n_gauss_points(),
                got: mat.len(),
            }));
        }
        let mut constrained = vec![false; mesh.n_dofs()];
        for d in &load.dirichlet {
            constrained[2 * d.node + d.component] = true;
        }
        check_rigid_modes(mesh, &constrained)?;
        if self.state.converged_response.is_none() {
            self.scratch.grads.fill(Matrix2::zeros());
            match evaluate_checked(mesh, mat, &self.scratch.grads, &mut self.scratch.responses) {
                Ok(()) => {}
                Err(Attempt::Fatal(e)) => return Err(e),
                Err(Attempt::Retry(reason, _)) => {
                    return Err(NewtonError::StepFailed {
                        step: self.state.step,
                        cuts: 0,
                        fraction: 0.0,
                        at: 0.0,
                        last: reason,
                    });
                }
            }
            self.state.converged_response = Some(self.scratch.responses.clone());
        }

        let step = self.state.step;
        let mut report = StepReport {
            step,
            iterations: 0,
            cuts: 0,
            substeps: Vec::new(),
            failures: Vec::new(),
            response: GlobalResponse::default(),
            unconverged: 0,
            holds: Vec::new(),
        };
        let mut level = self.state.substep_level.min(self.settings.max_cuts as u32);
        let mut s = 0.0_f64;
        while s < 1.0 {
            let size = 0.5_f64.powi(level as i32);
            let to = (s + size).min(1.0);
            match self.attempt(load, s, to, mat, None) {
                Ok((rows, _)) => {
                    report.iterations += rows.len();
                    self.commit(mat);
                    report.substeps.push(SubStep {
                        from: s,
                        to,
                        iterations: rows,
                    });
                    // Grow back only after a sub-step of the full current
                    // size (not one truncated by the end of the step).
                    let full = to - s == size;
                    s = to;
                    if self.settings.grow_back && level > 0 && full {
                        level -= 1;
                    }
                }
                Err(Attempt::Retry(reason, rows)) => {
                    report.iterations += rows.len();
                    let (reason, rows) = if self.settings.holds.enabled() {
                        tracing::warn!(
                            "load step {}: sub-step [{s:.6}, {to:.6}]: {reason}; trying damped holds",
                            step + 1
                        );
                        let start = self.undamped_start(&reason, &rows);
                        if let Some(ratio) = start {
                            // The last iterate is the first pseudo-step: its
                            // cells are ready (the attempt's last evaluation).
                            tracing::info!(
                                "load step {}: sub-step [{s:.6}, {to:.6}]: its last undamped iterate (|R|/|f| = {ratio:.4e}) committed as the first pseudo-step",
                                step + 1
                            );
                            self.commit(mat);
                            report.holds.push(SubStep {
                                from: s,
                                to,
                                iterations: rows,
                            });
                        } else {
                            report.failures.push(FailedAttempt {
                                from: s,
                                to,
                                reason,
                                iterations: rows,
                            });
                        }
                        match self.damped_substep(load, s, to, mat, &mut report, start)? {
                            HoldOutcome::Balanced => {
                                s = to;
                                continue;
                            }
                            HoldOutcome::NotStarted(reason) => {
                                let rows =
                                    report.failures.pop().map_or(Vec::new(), |f| f.iterations);
                                (reason, rows)
                            }
                        }
                    } else {
                        (reason, rows)
                    };
                    let at_smallest = level as usize >= self.settings.max_cuts;
                    if at_smallest
                        && self.settings.accept_unconverged
                        && matches!(reason, StepFailure::NotConverged { .. })
                    {
                        tracing::warn!(
                            "load step {}: sub-step [{s:.6}, {to:.6}] ACCEPTED WITHOUT CONVERGENCE ({reason}; accept_unconverged, explained in README, \"Quick start\")",
                            step + 1
                        );
                        report.unconverged += 1;
                        self.commit(mat);
                        report.substeps.push(SubStep {
                            from: s,
                            to,
                            iterations: rows,
                        });
                        s = to;
                        continue;
                    }
                    tracing::warn!(
                        "load step {}: sub-step [{s:.6}, {to:.6}] abandoned: {reason}",
                        step + 1
                    );
                    report.cuts += 1;
                    report.failures.push(FailedAttempt {
                        from: s,
                        to,
                        reason: reason.clone(),
                        iterations: rows,
                    });
                    level += 1;
                    if level as usize > self.settings.max_cuts {
                        return Err(NewtonError::StepFailed {
                            step,
                            cuts: report.cuts,
                            fraction: to - s,
                            at: s,
                            last: reason,
                        });
                    }
                }
                Err(Attempt::Fatal(e)) => return Err(e),
            }
        }
        self.state.step += 1;
        self.state.substep_level = level;
        report.response =
            load.global_response(&self.state.mesh, &self.scratch.f_int, &self.scratch.f_ext);
        tracing::info!("{report}");
        Ok(report)
    }
}
