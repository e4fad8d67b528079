//! One attempt at a sub-step: the predictor, then Newton iterations
//! (optionally Aitken-relaxed and line-searched) until the criterion is met,
//! the residual diverges or the iteration limit is reached.

use super::Solver;
use super::aitken::Aitken;
use super::report::IterationRecord;
use super::scratch::{Target, norm};
use super::secant::SecantPoint;
use super::settings::Tangent;
use crate::bc::LoadStep;
use crate::error::{NewtonError, StepFailure};
use crate::material::BatchMaterial;

/// Inner result of one attempt.
pub(super) enum Attempt {
    Retry(StepFailure, Vec<IterationRecord>),
    Fatal(NewtonError),
}

impl Attempt {
    /// A retry carries the attempt's table so far.
    pub(super) fn with_rows(self, rows: Vec<IterationRecord>) -> Self {
        match self {
            Attempt::Retry(r, _) => Attempt::Retry(r, rows),
            fatal => fatal,
        }
    }
}

impl From<NewtonError> for Attempt {
    fn from(e: NewtonError) -> Self {
        Attempt::Fatal(e)
    }
}

impl Solver {
    /// One attempt at the sub-step [s0, s1]; on success Δu is left in the
    /// scratch, uncommitted.
    pub(super) fn attempt<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        s0: f64,
        s1: f64,
        mat: &mut M,
    ) -> Result<Vec<IterationRecord>, Attempt> {
        let mesh = &self.state.mesh;
        let settings = self.settings;
        let sc = &mut self.scratch;
        sc.prepare(mesh, load, s0, s1)?;
        mat.begin_attempt();
        if let Some(c) = &self.state.converged_response {
            sc.responses.copy_from_slice(c);
        }
        let secant = match settings.tangent {
            Tangent::Material => None,
            Tangent::Secant { floor, min_step } => Some((floor, min_step)),
        };
        if secant.is_some() {
            sc.secant.clear();
            sc.secant
                .extend(sc.responses.iter().map(SecantPoint::committed));
        }
        sc.assemble(mesh, load, s1, settings.load_stiffness);
        let target = Target {
            mesh,
            load,
            s1,
            load_stiffness: settings.load_stiffness,
            secant,
        };
        let mut rows: Vec<IterationRecord> = Vec::new();
        let mut aitken = Aitken::new();
        let mut du_prev: Vec<f64> = Vec::new();
        for iteration in 1..=settings.max_iterations {
            sc.factorise()?;
            sc.solve()?;
            // The convergence test takes the Newton correction itself: a
            // relaxation factor ω < 1 must not make a step look converged.
            let dnorm = norm(&sc.rhs);
            if settings.aitken {
                aitken.relax(iteration, &mut sc.rhs, &sc.constrained);
            }
            if settings.line_search {
                du_prev.clear();
                du_prev.extend_from_slice(&sc.du);
            }
            for (u, d) in sc.du.iter_mut().zip(sc.rhs.iter()) {
                *u += d;
            }
            let unorm = norm(&sc.du);
            // Floor of the denominator: 1e-10 of the specimen size per dof,
            // so that a step in which nothing moves (‖Δu‖ at round-off)
            // does not read as ‖δu‖/‖Δu‖ ≈ 1.
            let floor = 1e-10 * mesh.lx().max(mesh.ly()) * (sc.du.len() as f64).sqrt();
            let displacement_ratio = dnorm / unorm.max(floor);
            let mut force_ratio = match sc.respond(&target, mat) {
                Ok(r) => r,
                Err(e) => return Err(e.with_rows(rows)),
            };
            if let (true, Some(r0)) = (settings.line_search, rows.last().map(|r| r.force_ratio))
                && force_ratio > r0
                && force_ratio.is_finite()
            {
                force_ratio = match sc.backtrack(&target, mat, &du_prev, r0, force_ratio) {
                    Ok(r) => r,
                    Err(e) => return Err(e.with_rows(rows)),
                };
            }
            let row = IterationRecord {
                iteration,
                displacement_ratio,
                force_ratio,
            };
            tracing::debug!(
                "  iteration {iteration}: |du|/|Du| = {displacement_ratio:.4e}, |R|/|f| = {force_ratio:.4e}"
            );
            rows.push(row);
            if !force_ratio.is_finite() || force_ratio > settings.divergence_limit {
                return Err(Attempt::Retry(
                    StepFailure::Diverged {
                        iteration,
                        force_ratio,
                    },
                    rows,
                ));
            }
            if settings.criterion.met(displacement_ratio, force_ratio) {
                return Ok(rows);
            }
        }
        let last = rows.last().copied().unwrap_or(IterationRecord {
            iteration: 0,
            displacement_ratio: f64::NAN,
            force_ratio: f64::NAN,
        });
        Err(Attempt::Retry(
            StepFailure::NotConverged {
                iterations: settings.max_iterations,
                displacement_ratio: last.displacement_ratio,
                force_ratio: last.force_ratio,
            },
            rows,
        ))
    }
}
