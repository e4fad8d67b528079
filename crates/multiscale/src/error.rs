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
        "key `heterogeneity.cv`: bond strength {value:.4e} Pa at Gauss point {gauss_point} is not positive (C = C_mean (1 + c_v z) with z = {z:.3}); lower c_v below {limit:.4}",
        limit = 1.0 / (-z).max(f64::MIN_POSITIVE)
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
    /// The global tangent has a zero or non-finite diagonal entry: the cells
    /// around that node give no stiffness.
    #[error(
        "singular tangent: node {node}, component {component} has diagonal stiffness {value:e}; Gauss points {gauss_points:?} around it: {cause}"
    )]
    SingularTangent {
        /// Node.
        node: usize,
        /// 0 = x, 1 = y.
        component: usize,
        /// The diagonal entry.
        value: f64,
        /// The Gauss points of the elements at the node.
        gauss_points: Vec<usize>,
        /// What their cells look like, and the likely cause.
        cause: String,
    },
    /// The mesh could not be built.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The FEM solver failed (setting up, or a load step that could not be
    /// converged even after cutting).
    #[error("{source}")]
    Newton {
        /// Load step (0-based) that failed; 0 at set-up.
        step: usize,
        /// The solver's error.
        source: NewtonError,
    },
}

impl MultiscaleError {
    /// True when the error is the input's fault (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            MultiscaleError::InvalidParameter { .. } | MultiscaleError::NonPositiveStrength { .. }
        )
    }
}
