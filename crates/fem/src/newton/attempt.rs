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

/// A damped pseudo-step ([`super::Holds`]): η and the least inner steps of
/// each evaluation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Damped {
    pub eta: f64,
    pub min_steps: u64,
    /// Iterations after which the pseudo-step is committed as it is.
    pub iterations: usize,
}

/// How an attempt ended well.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Reached {
    /// The criterion on the undamped residual: equilibrium.
    Equilibrium,
    /// Only the damped residual of a pseudo-step met it.
    PseudoStep,
}

impl Solver {
    /// One attempt at the sub-step [s0, s1], undamped (`damped` None) or as
    /// a damped pseudo-step; on success Δu is left in the scratch,
    /// uncommitted.
    pub(super) fn attempt<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        s0: f64,
        s1: f64,
        mat: &mut M,
        damped: Option<Damped>,
    ) -> Result<(Vec<IterationRecord>, Reached), Attempt> {
        let mesh = &self.state.mesh;
        let settings = self.settings;
        let sc = &mut self.scratch;
        sc.prepare(mesh, load, s0, s1)?;
        mat.begin_attempt(damped.map_or(0, |d| d.min_steps));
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
        if let Some(d) = damped {
            sc.begin_damping(d.eta);
            sc.add_damping();
        }
        let line_search = settings.line_search && damped.is_none();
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
        // An undamped attempt that the holds would take over stops sooner.
        let limit = if damped.is_none() && settings.holds.enabled() {
            settings.holds.after.clamp(1, settings.max_iterations)
        } else {
            settings.max_iterations
        };
        for iteration in 1..=limit {
            sc.factorise()?;
            sc.solve()?;
            // The convergence test takes the Newton correction itself: a
            // relaxation factor ω < 1 must not make a step look converged.
            let dnorm = norm(&sc.rhs);
            if settings.aitken {
                aitken.relax(iteration, &mut sc.rhs, &sc.constrained);
            }
            if line_search {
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
            sc.add_damping();
            let damped_ratio = sc.damped_ratio();
            if let (true, Some(r0)) = (line_search, rows.last().map(|r| r.force_ratio))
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
            if damped.is_some() {
                tracing::debug!(
                    "  iteration {iteration}: |du|/|Du| = {displacement_ratio:.4e}, |R|/|f| = {force_ratio:.4e}, damped {damped_ratio:.4e}"
                );
            } else {
                tracing::debug!(
                    "  iteration {iteration}: |du|/|Du| = {displacement_ratio:.4e}, |R|/|f| = {force_ratio:.4e}"
                );
            }
            rows.push(row);
            let worst = force_ratio.max(damped_ratio);
            if !worst.is_finite() || damped_ratio > settings.divergence_limit {
                return Err(Attempt::Retry(
                    StepFailure::Diverged {
                        iteration,
                        force_ratio: worst,
                    },
                    rows,
                ));
            }
            if settings.criterion.met(displacement_ratio, force_ratio) {
                return Ok((rows, Reached::Equilibrium));
            }
            // The undamped iteration has stalled: the holds take it over now
            // rather than after `after` iterations.
            let stall = settings.holds.stall;
            if damped.is_none()
                && settings.holds.enabled()
                && stall > 0.0
                && iteration < limit
                && rows.len() >= 2
                && force_ratio > stall * rows[rows.len() - 2].force_ratio
            {
                tracing::debug!(
                    "  undamped iteration stalled (|R|/|f| above {stall} of the one before): handed to the holds"
                );
                return Err(not_converged(rows));
            }
            if let Some(d) = damped
                && (iteration >= d.iterations
                    || settings.criterion.met(displacement_ratio, damped_ratio))
            {
                return Ok((rows, Reached::PseudoStep));
            }
        }
        Err(not_converged(rows))
    }
}

/// The attempt that ran `rows` and did not converge.
fn not_converged(rows: Vec<IterationRecord>) -> Attempt {
    let last = rows.last().copied().unwrap_or(IterationRecord {
        iteration: 0,
        displacement_ratio: f64::NAN,
        force_ratio: f64::NAN,
    });
    Attempt::Retry(
        StepFailure::NotConverged {
            iterations: rows.len(),
            displacement_ratio: last.displacement_ratio,
            force_ratio: last.force_ratio,
        },
        rows,
    )
}
