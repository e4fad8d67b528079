//! DEM cells as the FEM's batch material (issue 5): the hierarchical
//! FEM×DEM coupling of fe2dem.
//!
//! - [`material`]: [`DemMaterial`], one periodic bonded-disk cell per Gauss
//!   point behind [`fem::BatchMaterial`] (trial/committed cells, rayon,
//!   bitwise-deterministic for any thread count), and per-Gauss-point
//!   outputs.
//! - [`heterogeneity`]: bond-strength fields over the Gauss points
//!   (homogeneous, position-seeded Gaussian, weak points, correlated).
//! - [`driver`]: the coupled drained biaxial test, [`run_biaxial`].
//! - [`mod@lattice_cell`]: a small bonded cell built in code (tests, demos).
//!
//! Conventions: the FEM side is tension positive; every output here
//! ([`GaussPointOutput`], [`StepRow`]) is compression positive.

pub mod cell_options;
pub mod driver;
pub mod error;
pub mod heterogeneity;
pub mod lattice_cell;
pub mod material;

pub use driver::{
    BiaxialConfig, BiaxialRun, RunMaterial, StepRow, check_state, default_newton, run_biaxial,
    singular_cells,
};
pub use error::MultiscaleError;
pub use heterogeneity::{CorrelatedField, GaussianField, Heterogeneity, WeakPoints};
pub use lattice_cell::{LatticeCell, lattice_cell};
pub use material::{
    CellOptions, CellTangent, DebondTotals, DemMaterial, DemState, GaussPointOutput,
    HOLD_TANGENT_TOLERANCE, HoldTangent, Settle, StepRule, WorkCounters,
};
