//! The FEM side of a run's state (plain data, checkpointed).

use serde::{Deserialize, Serialize};

use crate::material::MaterialResponse;
use crate::mesh::Mesh;

/// Everything a checkpoint needs of the FEM side (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FemState {
    /// The mesh with the last converged configuration.
    pub mesh: Mesh,
    /// Total displacement from the initial configuration (dof-indexed).
    pub displacement: Vec<f64>,
    /// Converged load steps so far.
    pub step: usize,
    /// Sub-step size the next step starts with is 2^−substep_level
    /// (remembered so that a restart takes the same sub-steps).
    pub substep_level: u32,
    /// Stress and tangent of every Gauss point from the material's last
    /// converged evaluation: the predictor of the next step uses them.
    /// Kept in the state so that a resumed run takes bitwise the same
    /// iterations; `None` before the first step (the driver then evaluates
    /// the material at ∇Δu = 0).
    pub converged_response: Option<Vec<MaterialResponse>>,
}

impl FemState {
    /// The initial state of a mesh.
    pub fn new(mesh: Mesh) -> Self {
        let n = mesh.n_dofs();
        Self {
            mesh,
            displacement: vec![0.0; n],
            step: 0,
            substep_level: 0,
            converged_response: None,
        }
    }
}
