//! Plane-strain Q8 FEM (issue 4). Knows nothing about DEM.
//!
//! - [`mesh`]: structured rectangular Q8 meshes, numbering of nodes,
//!   elements and Gauss points, boundary sets.
//! - [`element::q8`], [`quadrature`]: shape functions and Gauss rules.
//! - [`assembly`]: B operator, sparse tangent and force assembly, follower
//!   pressure.
//! - [`bc`]: Dirichlet conditions, load steps (biaxial; hydrostatic under
//!   pressure or strain control).
//! - [`material`]: the batch material trait; [`materials::linear_elastic`].
//! - [`newton`]: Newton–Raphson with step cutting, the [`newton::Solver`].
//! - [`mod@bench`]: one timed Newton iteration (`fe2dem bench fem`).
//!
//! Conventions: tension positive inside the crate (material stresses);
//! the [`bc::GlobalResponse`] is compression positive, as the outputs.

pub mod assembly;
pub mod bc;
pub mod bench;
pub mod element;
pub mod error;
pub mod material;
pub mod materials;
pub mod mesh;
pub mod newton;
pub mod quadrature;

pub use bc::{
    Biaxial, Dirichlet, EdgePressure, GlobalResponse, Hydrostatic, HydrostaticStrain, LoadKind,
    LoadStep, NodalForces,
};
pub use error::{MeshError, NewtonError, RigidMode, StepFailure};
pub use material::{BatchMaterial, MaterialError, MaterialResponse};
pub use materials::linear_elastic::LinearElastic;
pub use mesh::Mesh;
pub use newton::{
    Criterion, FemState, HoldStart, Holds, IterationRecord, NewtonSettings, NoiseProbe, NoiseRow,
    Solver, StepReport, Tangent,
};
pub use quadrature::QuadratureRule;
