//! The batch material interface between the FEM driver and whatever serves
//! the constitutive response (a closed-form law, DEM cells on threads, MPI
//! ranks or a GPU).
//!
//! Conventions (FEM side, **tension positive**):
//! - `grad_du[g]` is G = ∇Δu, Gₖₗ = ∂Δuₖ/∂xₗ, with x the configuration of
//!   the last converged step, and Δu the *total* increment since the last
//!   [`BatchMaterial::commit`]. Every Newton iteration restarts from the
//!   committed state (path independence within a step; `docs/model.md`,
//!   "Coupling").
//! - The tangent is a 4×4 matrix over the flattened 2×2 index a = 2i + j
//!   (0: xx, 1: xy, 2: yx, 3: yy):
//!   dσᵢⱼ = D\[(2i+j, 2k+l)\] dGₖₗ. D may be unsymmetric.

use nalgebra::{Matrix2, Matrix4};
use serde::{Deserialize, Serialize};

/// Flattened index a = 2i + j of the tensor component (i, j).
#[inline]
pub const fn flat(i: usize, j: usize) -> usize {
    2 * i + j
}

/// Response of one Gauss point. FEM convention: tension positive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialResponse {
    /// Cauchy stress σ (symmetric up to the material's accuracy).
    pub stress: Matrix2<f64>,
    /// Tangent D, dσᵢⱼ = D\[(2i+j, 2k+l)\] dGₖₗ.
    pub tangent: Matrix4<f64>,
}

impl MaterialResponse {
    /// Zero stress and zero tangent.
    pub fn zeros() -> Self {
        Self {
            stress: Matrix2::zeros(),
            tangent: Matrix4::zeros(),
        }
    }

    /// Which part is non-finite, if any ("stress" is checked first).
    pub fn non_finite_part(&self) -> Option<&'static str> {
        if !self.stress.iter().all(|v| v.is_finite()) {
            Some("stress")
        } else if !self.tangent.iter().all(|v| v.is_finite()) {
            Some("tangent")
        } else {
            None
        }
    }
}

impl Default for MaterialResponse {
    fn default() -> Self {
        Self::zeros()
    }
}

/// Errors a material may return from [`BatchMaterial::evaluate`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// The material cannot take this increment at Gauss point g (e.g. a
    /// cell that failed to converge, a strain beyond its validity). The
    /// Newton driver cuts the step and retries.
    #[error("material failed at Gauss point {gauss_point}: {reason}")]
    Failed {
        /// Global Gauss point.
        gauss_point: usize,
        /// Human-readable reason.
        reason: String,
    },
    /// The material produced a NaN or infinity at Gauss point g. Not cured
    /// by step cutting: the driver stops with a clear error.
    #[error("material produced a non-finite {what} at Gauss point {gauss_point}")]
    NonFinite {
        /// Global Gauss point.
        gauss_point: usize,
        /// "stress" or "tangent" (or another field the material names).
        what: &'static str,
    },
    /// The batch sizes do not match.
    #[error("batch size mismatch: {expected} Gauss points expected, {got} given")]
    BatchSize {
        /// What the material serves.
        expected: usize,
        /// What it was given.
        got: usize,
    },
}

/// A material acting on all Gauss points at once, with trial and committed
/// state kept apart (after deal.II step-44's `PointHistory`).
pub trait BatchMaterial {
    /// Number of Gauss points served.
    fn len(&self) -> usize;

    /// True when the material serves no Gauss point.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Trial evaluation: `grad_du[g]` is the TOTAL displacement-gradient
    /// increment since the last commit (each Newton iteration restarts from
    /// the committed state). Fills `out[g]`. Errors name the Gauss point.
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError>;

    /// Accept the last evaluated trial state as committed.
    fn commit(&mut self);

    /// A new attempt at a (sub-)step starts from the committed state: the
    /// driver calls this before its first evaluation (also when it retries
    /// a cut step). A material that fixes something per attempt (the DEM
    /// cells' step count, a reused tangent) starts afresh. `min_steps` is
    /// the least number of DEM steps (or other inner steps) each evaluation
    /// of the attempt takes: 0 leaves it to the material's own rule; a damped
    /// hold (`NewtonSettings::holds`) asks for a duration in which the inner
    /// state can relax. `min_steps > 0` marks a hold: only the holds ask for
    /// it (the DEM cells then compute their tangent once per attempt).
    /// Default: nothing.
    fn begin_attempt(&mut self, min_steps: u64) {
        let _ = min_steps;
    }
}

/// Checks that the batch sizes agree.
pub fn check_batch(
    expected: usize,
    grad_du: &[Matrix2<f64>],
    out: &[MaterialResponse],
) -> Result<(), MaterialError> {
    if grad_du.len() != expected {
        return Err(MaterialError::BatchSize {
            expected,
            got: grad_du.len(),
        });
    }
    if out.len() != expected {
        return Err(MaterialError::BatchSize {
            expected,
            got: out.len(),
        });
    }
    Ok(())
}
