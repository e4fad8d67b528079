//! Newton–Raphson per load step with step cutting (`docs/model.md`,
//! "Newton–Raphson").
//!
//! In a (sub-)step [s₀, s₁] the unknown is the displacement increment Δu
//! from the last converged configuration xₙ, over which everything is
//! integrated (updated Lagrangian, as the original Escript code):
//!
//! 1. Predictor: with the stress and tangent of the last converged state,
//!    solve K_t δu = R with δu = ū (the prescribed increments) on the
//!    Dirichlet dofs, R = f_ext(xₙ + Δu) − Σ Bᵀ σ w|J|.
//! 2. Iterate: Δu ← Δu + δu; the material evaluates the trial G = ∇Δu
//!    restarting from its committed state; re-assemble
//!    K_t = Σ Bᵀ D B w|J| − ∂f_ext/∂u and R; test convergence; solve
//!    K_t δu = R with δu = 0 on the Dirichlet dofs.
//!
//! Convergence: ‖δu‖/‖Δu‖ < tol (the original's test, 1e-2 by default;
//! ‖Δu‖ floored at 1e-10·max(lx, ly)·√n_dofs so that a step where nothing
//! moves converges)
//! and/or ‖R_free‖/max(‖f_int‖, ‖f_ext‖) < tol (2-norms; f_int over all
//! dofs, so the reactions make the scale). One material evaluation per
//! iteration.
//!
//! Step cutting: a sub-step that does not converge within
//! `max_iterations`, whose residual diverges, whose trial configuration
//! inverts a Gauss point, or at which the material reports
//! [`MaterialError::Failed`] is abandoned (the material restarts from its
//! committed state) and retried with half the size; after each converged
//! sub-step of the full current size the size doubles again (grow back),
//! up to the whole step; the size reached is kept in the state for the
//! next step. The
//! size is 2^−level, and a level above `max_cuts` is a clear failure
//! ([`NewtonError::StepFailed`]). Non-finite material output is not cured
//! by cutting: it stops the run with the Gauss point named.
//!
//! The linear solve is a sparse LU (faer, partial pivoting, COLAMD
//! ordering); the tangent is unsymmetric in general (follower pressure,
//! DEM tangents). The pattern keeps the Dirichlet dofs as identity rows so
//! the symbolic factorisation is computed once per [`Solver`] and reused by
//! every iteration of every step. The factorisation runs on one thread
//! (`Par::Seq`): the results are then bitwise reproducible.
//!
//! Files: `settings` (the criterion and the settings), `state` (the
//! [`FemState`]), `report` (the convergence tables), `scratch` (the
//! workspace: assembly, Dirichlet conditions, checked evaluation), `lu` (the
//! sparse LU), `secant` (the Broyden secant), `aitken` (the relaxation),
//! `line_search`, `attempt` (one sub-step's iterations), `cutting` (a load
//! step's sub-steps), `probe` (the noise probe). The specimen's global
//! response is measured next to the loading, by
//! [`LoadStep::global_response`](crate::bc::LoadStep::global_response).

mod aitken;
mod attempt;
mod cutting;
mod hold;
mod line_search;
mod lu;
mod probe;
mod report;
mod scratch;
mod secant;
mod settings;
mod state;

pub use report::{FailedAttempt, IterationRecord, NoiseProbe, NoiseRow, StepReport, SubStep};
pub(crate) use scratch::Scratch;
pub use settings::{Criterion, HoldStart, Holds, NewtonSettings, Tangent};
pub use state::FemState;

use crate::error::NewtonError;
use crate::material::{BatchMaterial, MaterialError, MaterialResponse};
use crate::mesh::Mesh;

/// The Newton driver: settings and scratch, plus the [`FemState`] it
/// advances (public, plain data: serialise it to checkpoint, rebuild the
/// solver from it with [`Solver::from_state`]).
pub struct Solver {
    /// The state advanced by [`Solver::step`].
    pub state: FemState,
    settings: NewtonSettings,
    scratch: Scratch,
}

impl Solver {
    /// A solver for a fresh mesh (checked for bad elements).
    pub fn new(mesh: Mesh, settings: NewtonSettings) -> Result<Self, NewtonError> {
        Self::from_state(FemState::new(mesh), settings)
    }

    /// A solver resuming from a checkpointed state.
    pub fn from_state(state: FemState, settings: NewtonSettings) -> Result<Self, NewtonError> {
        state.mesh.check()?;
        if let Some(c) = &state.converged_response
            && c.len() != state.mesh.n_gauss_points()
        {
            return Err(NewtonError::Material(MaterialError::BatchSize {
                expected: state.mesh.n_gauss_points(),
                got: c.len(),
            }));
        }
        if state.displacement.len() != state.mesh.n_dofs() {
            return Err(NewtonError::InvalidLoad {
                reason: format!(
                    "state has {} displacement values for {} dofs",
                    state.displacement.len(),
                    state.mesh.n_dofs()
                ),
            });
        }
        let scratch = Scratch::new(&state.mesh)?;
        Ok(Self {
            state,
            settings,
            scratch,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NewtonSettings {
        &self.settings
    }

    /// Changes the settings.
    pub fn set_settings(&mut self, settings: NewtonSettings) {
        self.settings = settings;
    }

    /// The mesh in its last converged configuration.
    pub fn mesh(&self) -> &Mesh {
        &self.state.mesh
    }

    /// Forgets the cached converged material response (call after swapping
    /// or editing the material outside [`Solver::step`]).
    pub fn invalidate_material_cache(&mut self) {
        self.state.converged_response = None;
    }

    /// Stress and tangent of every Gauss point at the last converged state
    /// (None before the first step).
    pub fn converged_responses(&self) -> Option<&[MaterialResponse]> {
        self.state.converged_response.as_deref()
    }

    /// Internal force of the last assembly (dof-indexed).
    pub fn internal_force(&self) -> &[f64] {
        &self.scratch.f_int
    }

    /// External force of the last assembly (dof-indexed).
    pub fn external_force(&self) -> &[f64] {
        &self.scratch.f_ext
    }

    fn commit<M: BatchMaterial>(&mut self, mat: &mut M) {
        mat.commit();
        let sc = &mut self.scratch;
        match &mut self.state.converged_response {
            Some(c) => c.copy_from_slice(&sc.responses),
            None => self.state.converged_response = Some(sc.responses.clone()),
        }
        for (u, d) in self.state.displacement.iter_mut().zip(sc.du.iter()) {
            *u += d;
        }
        self.state.mesh.advance(&sc.du);
    }
}
