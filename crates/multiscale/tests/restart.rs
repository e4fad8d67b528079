//! A run stopped after 2 load steps and resumed from its plain-data state
//! (what a checkpoint stores: the FEM state, the DEM state and the rows)
//! continues bit for bit as the uninterrupted run.

mod common;

use multiscale::{BiaxialConfig, BiaxialRun, Heterogeneity, WeakPoints};

fn config() -> BiaxialConfig {
    BiaxialConfig {
        width: 0.05,
        height: 0.05,
        nx: 2,
        ny: 2,
        confining_pressure: common::cell_sigma3(),
        strain_increment: 1.555e-3,
        steps: 4,
        heterogeneity: Heterogeneity::WeakPoints(WeakPoints {
            strength: 1e7,
            points: None,
        }),
        hydrostatic_to: None,
        ..BiaxialConfig::default()
    }
}

#[test]
fn resumed_run_matches_the_uninterrupted_one() {
    let template = common::small_cell();
    let mut straight = BiaxialRun::new(config(), template).unwrap();
    while !straight.finished() {
        straight.step().unwrap();
    }
    let mut first = BiaxialRun::new(config(), template).unwrap();
    first.step().unwrap();
    first.step().unwrap();
    // The checkpoint: plain data only.
    let (fem, dem, rows) = (
        first.solver.state.clone(),
        first.material.state().clone(),
        first.rows.clone(),
    );
    drop(first);
    let mut resumed = BiaxialRun::from_state(config(), fem, dem, rows).unwrap();
    assert_eq!(resumed.steps_done(), 2);
    while !resumed.finished() {
        resumed.step().unwrap();
    }
    for (a, b) in straight.rows.iter().zip(&resumed.rows) {
        println!(
            "{:.6e} {:.6e} | {:.6e} {:.6e} | debond {:?}",
            a.eps1, a.q, b.eps1, b.q, b.debond_total
        );
        // Work counters differ (the restart re-evaluates at ∇Δu = 0); the physics does not.
        assert_eq!(
            (a.eps1, a.sigma1, a.q, a.eps3, a.eps_v, a.mean_porosity),
            (b.eps1, b.sigma1, b.q, b.eps3, b.eps_v, b.mean_porosity)
        );
        assert_eq!(
            (a.debond_step, a.debond_total, a.newton_iterations),
            (b.debond_step, b.debond_total, b.newton_iterations)
        );
    }
    assert_eq!(
        straight.material.state().cells,
        resumed.material.state().cells
    );
    assert_eq!(straight.solver.state, resumed.solver.state);
    assert!(straight.rows.last().unwrap().debond_total.total() > 0);
}
