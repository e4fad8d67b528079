//! Errors of the multiscale layer.

use fem::{MeshError, NewtonError};

/// What can go wrong when setting up or running a coupled FEM×DEM problem.
#[derive(Debug, thiserror::Error)]
pub enum MultiscaleError {
    /// A heterogeneity or run parameter is out of range; `what` names it.
    #[error("invalid {what}: {reason}")]
    InvalidParameter {
        /// The parameter (as in the case file).
        what: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// A heterogeneous field produced a non-positive bond strength.
    #[error(
        "bond strength {value:.4e} Pa at Gauss point {gauss_point} is not positive (C = C_mean (1 + c_v z) with z = {z:.3}); lower c_v"
    )]
    NonPositiveStrength {
        /// Gauss point.
        gauss_point: usize,
        /// The strength computed.
        value: f64,
        /// The standard-normal value drawn there.
        z: f64,
    },
    /// The number of cells does not match the mesh's Gauss points.
    #[error("{cells} cells given for {gauss_points} Gauss points")]
    CellCount {
        /// Cells given.
        cells: usize,
        /// Gauss points of the mesh.
        gauss_points: usize,
    },
    /// The mesh could not be built.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The FEM solver failed (setting up, or a load step that could not be
    /// converged even after cutting).
    #[error("load step {step}: {source}")]
    Newton {
        /// Load step (0-based) that failed; 0 at set-up.
        step: usize,
        /// The solver's error.
        source: NewtonError,
    },
}
