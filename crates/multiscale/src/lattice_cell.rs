//! A small bonded cell built in code: disks on a perturbed hexagonal lattice,
//! compressed a little by overlap, relaxed and cemented. For tests, demos and
//! benchmarks of the coupling where the physics of the cell does not matter
//! (the study's cells come from `dem`'s preparation or from files).

use dem::{DemSettings, Material, Particles, PeriodicCell, Rve, Stepper};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Parameters of [`lattice_cell`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeCell {
    /// Disks per lattice row.
    pub columns: usize,
    /// Lattice rows (even, so the hexagonal lattice is periodic).
    pub rows: usize,
    /// Mean radius r̄ (m).
    pub radius: f64,
    /// Radii uniform in r̄ (1 ± spread).
    pub radius_spread: f64,
    /// Random displacement of each disk, uniform in ±jitter · 2r̄ per axis.
    pub jitter: f64,
    /// Lattice spacing 2r̄ (1 − overlap): the compression of the packing.
    pub overlap: f64,
    /// Seed (Pcg64) of radii and jitter.
    pub seed: u64,
    /// Relaxation steps before cementation (damping raised to 0.5 meanwhile).
    pub relax_steps: u64,
}

impl Default for LatticeCell {
    /// 8 × 10 = 80 disks of r̄ = 5 mm ± 0.5 %, jitter 0.2 %, overlap 0.2 %
    /// (with the default material: σ ≈ 17 MPa, ~236 bonds).
    fn default() -> Self {
        Self {
            columns: 8,
            rows: 10,
            radius: 5e-3,
            radius_spread: 0.005,
            jitter: 0.002,
            overlap: 0.002,
            seed: 1,
            relax_steps: 3000,
        }
    }
}

/// Builds, relaxes and cements the cell (bond strengths from `material`).
pub fn lattice_cell(spec: &LatticeCell, material: Material, dem: DemSettings) -> Rve {
    let mut rng = Pcg64::seed_from_u64(spec.seed);
    let rows = spec.rows + spec.rows % 2;
    let d = 2.0 * spec.radius * (1.0 - spec.overlap);
    let dy = d * 3f64.sqrt() / 2.0;
    let mut pos = Vec::with_capacity(spec.columns * rows);
    let mut radius = Vec::with_capacity(spec.columns * rows);
    let u = |rng: &mut Pcg64| 2.0 * rng.random::<f64>() - 1.0;
    for j in 0..rows {
        for i in 0..spec.columns {
            let x = (i as f64 + 0.5 + 0.5 * (j % 2) as f64) * d
                + u(&mut rng) * spec.jitter * 2.0 * spec.radius;
            let y = (j as f64 + 0.5) * dy + u(&mut rng) * spec.jitter * 2.0 * spec.radius;
            pos.push([x, y]);
            radius.push(spec.radius * (1.0 + spec.radius_spread * u(&mut rng)));
        }
    }
    let cell = PeriodicCell::rectangle(spec.columns as f64 * d, rows as f64 * dy);
    let parts = Particles::new(pos, radius, material.density, material.thickness);
    let mut rve = Rve::new(cell, parts, material, dem);
    rve.detect_contacts();
    let damping = rve.dem.damping;
    rve.dem.damping = 0.5;
    Stepper::new().run(&mut rve, spec.relax_steps);
    rve.dem.damping = damping;
    rve.cement();
    rve
}
