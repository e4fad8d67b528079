//! Settling of the committed cells (`docs/model.md`, "Coupling"): after a
//! converged increment each cell steps on with its shape held until it is in
//! static equilibrium. Checked here on the perturbed-lattice test cell (two
//! radii, jittered, so that its disks do relax away from the affine motion),
//! with bonds made strong enough that none breaks in 0.3 % of strain: a
//! bonded linear spring network whose static equilibrium under a held cell
//! shape is unique. Its settled stress therefore may not depend on how fast each
//! increment was applied; the unsettled one does (the stress of a cell still
//! ringing from its loading).

mod common;

use dem::homogenize;
use fem::{BatchMaterial, MaterialResponse};
use multiscale::{CellOptions, DemMaterial, Settle};
use nalgebra::Matrix2;

/// σ_yy (compression positive) and the unbalanced ratio of the committed
/// cell after three increments ∇Δu = diag(0, −1e-3), each applied over
/// `steps_per_strain`·1e-3 DEM steps, with settling `settle`.
fn three_increments(steps_per_strain: f64, settle: Settle) -> (f64, f64, u64) {
    let mut cell = common::small_cell().clone();
    cell.set_cohesion(5e9, 5e9);
    cell.dem.steps_per_strain = steps_per_strain;
    let mut mat = DemMaterial::new(vec![cell]);
    mat.set_options(CellOptions {
        settle,
        ..CellOptions::default()
    });
    let grad = [Matrix2::new(0.0, 0.0, 0.0, -1e-3)];
    let mut out = [MaterialResponse::zeros()];
    for _ in 0..3 {
        mat.evaluate(&grad, &mut out).expect("evaluation");
        mat.commit();
    }
    let c = &mat.state().cells[0];
    assert_eq!(
        c.breaks.tension + c.breaks.shear,
        0,
        "no bond may break here"
    );
    (
        homogenize::stress(c)[(1, 1)],
        homogenize::unbalanced_ratio(c),
        mat.state().counters.dem_steps,
    )
}

#[test]
fn settled_cells_are_in_equilibrium_and_independent_of_the_loading_rate() {
    let settle = Settle {
        ratio: 1e-4,
        max_steps: 200_000,
    };
    let (fast, unb_fast, steps_fast) = three_increments(1e5, settle);
    let (slow, unb_slow, _) = three_increments(1e6, settle);
    let (fast_raw, unb_raw, steps_raw) = three_increments(1e5, Settle::default());
    let (slow_raw, _, _) = three_increments(1e6, Settle::default());
    eprintln!(
        "settled: fast {fast:.6e} slow {slow:.6e} (unbalanced {unb_fast:.1e}, {unb_slow:.1e}, {steps_fast} steps); \
         unsettled: fast {fast_raw:.6e} slow {slow_raw:.6e} (unbalanced {unb_raw:.1e}, {steps_raw} steps)"
    );
    // Settled means what it says.
    assert!(unb_fast <= 1e-4 && unb_slow <= 1e-4);
    assert!(steps_fast > steps_raw, "settling took no step");
    // The settled stresses differ only by what an unbalanced ratio of 1e-4
    // leaves (≈ 1e-4 of the contact forces); 1e-3 of σ bounds it with room.
    let settled_gap = (fast - slow).abs() / slow;
    assert!(
        settled_gap < 1e-3,
        "settled stress depends on the rate: {settled_gap:.2e}"
    );
    // Unsettled, the same increments leave a rate-dependent stress; the
    // test would not tell settling from doing nothing if they agreed too.
    let raw_gap = (fast_raw - slow_raw).abs() / slow_raw;
    assert!(
        raw_gap > 5.0 * settled_gap,
        "unsettled gap {raw_gap:.2e} not above the settled one {settled_gap:.2e}"
    );
}

#[test]
fn settle_keys_are_checked() {
    let bad = |ratio, max_steps| {
        CellOptions {
            settle: Settle { ratio, max_steps },
            ..CellOptions::default()
        }
        .validate()
        .unwrap_err()
        .0
    };
    assert_eq!(bad(-0.1, 100), "settle_ratio");
    assert_eq!(bad(1.0, 100), "settle_ratio");
    assert_eq!(bad(f64::NAN, 100), "settle_ratio");
    assert_eq!(bad(1e-3, 5), "settle_max_steps");
    assert!(
        CellOptions {
            settle: Settle {
                ratio: 2e-3,
                max_steps: 5000
            },
            ..CellOptions::default()
        }
        .validate()
        .is_ok()
    );
    assert!(CellOptions::default().validate().is_ok());
}
