//! Typed errors of the crate. Every variant names the element, node, degree
//! of freedom or Gauss point it is about; nothing in the crate panics on bad
//! input.

use crate::material::MaterialError;

/// Problems with a mesh: bad sizes, degenerate or inverted elements.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The rectangle or its subdivision is not usable.
    #[error("invalid mesh size: {reason}")]
    InvalidSize {
        /// What is wrong.
        reason: String,
    },
    /// det J ≤ 0 (inverted) or ≈ 0 (degenerate) at a Gauss point.
    #[error(
        "element {element} is {kind} at its Gauss point {local} (global Gauss point {gauss_point}): det J = {det_j:e}"
    )]
    BadElement {
        /// Element index (e = ey·nx + ex).
        element: usize,
        /// Gauss point inside the element (ξ fastest).
        local: usize,
        /// Global Gauss-point index.
        gauss_point: usize,
        /// det ∂x/∂ξ there.
        det_j: f64,
        /// "inverted" or "degenerate".
        kind: &'static str,
    },
    /// A node index outside the mesh.
    #[error("node {node} does not exist (the mesh has {nodes} nodes)")]
    NoSuchNode {
        /// The offending index.
        node: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// A non-finite coordinate.
    #[error("node {node} has a non-finite coordinate {x:?}")]
    NonFiniteCoordinate {
        /// The node.
        node: usize,
        /// Its coordinates.
        x: [f64; 2],
    },
}

/// A rigid-body mode left free by the Dirichlet conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigidMode {
    /// No x displacement is prescribed anywhere.
    TranslationX,
    /// No y displacement is prescribed anywhere.
    TranslationY,
    /// The prescribed dofs do not prevent an in-plane rotation.
    Rotation,
}

impl std::fmt::Display for RigidMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RigidMode::TranslationX => "rigid translation in x",
            RigidMode::TranslationY => "rigid translation in y",
            RigidMode::Rotation => "rigid rotation",
        })
    }
}

/// Why one attempt at a (sub-)step failed in a way a smaller step may cure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepFailure {
    /// The material reported failure (MaterialError::Failed).
    #[error("{0}")]
    Material(MaterialError),
    /// The trial configuration inverts the material at a Gauss point.
    #[error("det(I + ∇Δu) = {det:e} ≤ 0 at Gauss point {gauss_point} (element {element})")]
    Inverted {
        /// Global Gauss point.
        gauss_point: usize,
        /// Element holding it.
        element: usize,
        /// The determinant.
        det: f64,
    },
    /// Newton did not meet the criterion within the iteration limit.
    #[error(
        "no convergence in {iterations} iterations (last |δu|/|Δu| = {displacement_ratio:e}, |R|/|f| = {force_ratio:e})"
    )]
    NotConverged {
        /// Iterations made.
        iterations: usize,
        /// Last displacement ratio.
        displacement_ratio: f64,
        /// Last force ratio.
        force_ratio: f64,
    },
    /// The residual became non-finite or exceeded the divergence limit.
    #[error("divergence at iteration {iteration}: |R|/|f| = {force_ratio:e}")]
    Diverged {
        /// Iteration at which it happened.
        iteration: usize,
        /// The force ratio.
        force_ratio: f64,
    },
    /// Damped holds ([`crate::Holds`]) did not bring the specimen into
    /// equilibrium within their limit.
    #[error(
        "not in equilibrium after {holds} damped holds (last |R|/|f| = {force_ratio:e}): {last}"
    )]
    Unbalanced {
        /// Holds taken after the first damped pseudo-step.
        holds: usize,
        /// Undamped force ratio of the last committed pseudo-step.
        force_ratio: f64,
        /// How the last pseudo-step ended.
        last: String,
    },
}

/// Errors of the Newton driver ([`crate::newton::Solver`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NewtonError {
    /// Mesh problem (including an element that became degenerate or
    /// inverted in the converged configuration).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The material returned a NaN or infinity (found by the driver or
    /// reported by the material).
    #[error(
        "material returned a non-finite {what} at Gauss point {gauss_point} (element {element}, local point {local})"
    )]
    NonFiniteMaterial {
        /// Global Gauss point.
        gauss_point: usize,
        /// Element.
        element: usize,
        /// Local point in the element.
        local: usize,
        /// "stress" or "tangent".
        what: &'static str,
    },
    /// The material serves a different number of Gauss points, or another
    /// material error that step cutting cannot cure.
    #[error("material error: {0}")]
    Material(MaterialError),
    /// A free degree of freedom has no stiffness at all (zero or non-finite
    /// diagonal of the tangent).
    #[error(
        "singular tangent: node {node}, component {component} has diagonal stiffness {value:e}"
    )]
    SingularDof {
        /// Node.
        node: usize,
        /// 0 = x, 1 = y.
        component: usize,
        /// The diagonal entry.
        value: f64,
    },
    /// The Dirichlet conditions leave a rigid-body mode free.
    #[error("unconstrained system: the Dirichlet conditions leave a {0} free")]
    Unconstrained(RigidMode),
    /// The sparse factorisation or the solution failed (singular or
    /// numerically singular tangent).
    #[error("singular tangent: {detail}")]
    Singular {
        /// What faer reported, or which node got a non-finite correction.
        detail: String,
    },
    /// Bad load input (node out of range, non-finite value, ...).
    #[error("invalid load: {reason}")]
    InvalidLoad {
        /// What is wrong.
        reason: String,
    },
    /// Step cutting gave up.
    #[error(
        "load step {} failed after {cuts} cuts (sub-step fraction {fraction:e} at load fraction {at:.6}): {last}",
        step + 1
    )]
    StepFailed {
        /// Step number (0-based, as in the state's step counter; shown 1-based).
        step: usize,
        /// Cuts taken in this step.
        cuts: usize,
        /// Sub-step size that failed last, as a fraction of the step.
        fraction: f64,
        /// Fraction of the step reached (converged) when it gave up.
        at: f64,
        /// Why the last attempt failed.
        last: StepFailure,
    },
}
