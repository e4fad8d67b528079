//! Shared set-up of the multiscale tests: a small bonded cell (80 disks on a
//! perturbed hexagonal lattice, cemented), built once per test binary.

#![allow(dead_code)]

use dem::{DemSettings, Material, Rve, homogenize};
use multiscale::{LatticeCell, lattice_cell};
use std::sync::OnceLock;

/// Bond strength of the test cell (Pa): low, so that bonds break within a
/// few 0.1 % load steps.
pub const TEST_COHESION: f64 = 2e7;

/// The small cemented test cell.
pub fn small_cell() -> &'static Rve {
    static CELL: OnceLock<Rve> = OnceLock::new();
    CELL.get_or_init(|| {
        let material = Material {
            normal_cohesion: TEST_COHESION,
            shear_cohesion: TEST_COHESION,
            ..Material::default()
        };
        lattice_cell(&LatticeCell::default(), material, DemSettings::default())
    })
}

/// A cemented cell on the perfect hexagonal lattice (equal radii, no
/// jitter): mirror-symmetric about x and y, so its stress is isotropic with
/// σ_xy = 0 (round-off) and stays free of shear under a diagonal ∇Δu.
pub fn symmetric_cell() -> &'static Rve {
    static CELL: OnceLock<Rve> = OnceLock::new();
    CELL.get_or_init(|| {
        let material = Material {
            normal_cohesion: TEST_COHESION,
            shear_cohesion: TEST_COHESION,
            ..Material::default()
        };
        let spec = LatticeCell {
            radius_spread: 0.0,
            jitter: 0.0,
            ..LatticeCell::default()
        };
        lattice_cell(&spec, material, DemSettings::default())
    })
}

/// Lateral stress σ_xx of the test cell (compression positive): the
/// confining pressure that keeps the specimen in equilibrium.
pub fn cell_sigma3() -> f64 {
    homogenize::stress(small_cell())[(0, 0)]
}
