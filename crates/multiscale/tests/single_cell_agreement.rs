//! Issue 5: the coupled run of a homogeneous specimen and a single-cell
//! drained biaxial test at the same σ3 give the same σ1–ε1 curve. With a
//! uniform material the specimen deforms affinely, so every Gauss point is
//! one drained biaxial test whose lateral stress is held by the follower
//! pressure instead of a servo. The two differ by the Newton tolerance and
//! by the servo's lag on σ3 (both ≪ 1 %) and by the loading path within an
//! increment; the 2 % of the issue bounds all three, while a wrong sign or
//! convention in the coupling (tension/compression, tangent indices,
//! ∇Δu vs its transpose) would miss it by far.

mod common;

use dem::homogenize;
use dem::labtest::{BiaxOptions, Lateral, biaxial};
use fem::{Criterion, NewtonSettings};
use multiscale::{BiaxialConfig, Heterogeneity, run_biaxial};

#[test]
fn coupled_homogeneous_specimen_matches_single_cell_biaxial() {
    let cell = common::symmetric_cell().clone();
    let s = homogenize::stress(&cell);
    let sigma3 = 0.5 * (s[(0, 0)] + s[(1, 1)]);
    let d_eps = 1e-3;
    let steps = 6;
    let config = BiaxialConfig {
        width: 0.05,
        height: 0.05,
        nx: 1,
        ny: 1,
        confining_pressure: sigma3,
        strain_increment: d_eps,
        steps,
        newton: NewtonSettings {
            criterion: Criterion::Force { tol: 1e-4 },
            ..Default::default()
        },
        heterogeneity: Heterogeneity::Homogeneous,
        hydrostatic_to: None,
        hydrostatic_strain: false,
        cells: Default::default(),
    };
    let run = run_biaxial(&config, &cell, |_, _| {}).expect("coupled run");

    // The single cell, loaded at the coupled run's rate: Δε1 over
    // n = ⌊steps_per_strain·Δε1⌋ DEM steps.
    let mut single = cell.clone();
    let n = (single.dem.steps_per_strain * d_eps).floor();
    let mut opts = BiaxOptions::new(Lateral::Servo(sigma3), steps as f64 * d_eps);
    opts.rate = d_eps / (n * single.dt);
    opts.consolidate = false;
    opts.record_every = d_eps / 10.0;
    let res = biaxial(&mut single, &opts, None, &mut |_| {}).expect("single-cell test");

    let mut worst: f64 = 0.0;
    for row in &run.rows {
        let near = res
            .rows
            .iter()
            .min_by(|a, b| {
                (a.eps1 - row.eps1)
                    .abs()
                    .total_cmp(&(b.eps1 - row.eps1).abs())
            })
            .unwrap();
        assert!(
            (near.eps1 - row.eps1).abs() < 2e-5,
            "no single-cell row near eps1 = {}",
            row.eps1
        );
        let q_run = row.sigma1 - row.sigma3;
        let q_cell = near.sigma1 - near.sigma3;
        let gap = (row.sigma1 - near.sigma1).abs() / near.sigma1;
        eprintln!(
            "eps1 {:.4}: sigma1 run {:.6e} cell {:.6e} (gap {:.2e}); q run {:.4e} cell {:.4e}",
            row.eps1, row.sigma1, near.sigma1, gap, q_run, q_cell
        );
        worst = worst.max(gap);
    }
    assert!(worst < 0.02, "sigma1 gap {worst}");
}
