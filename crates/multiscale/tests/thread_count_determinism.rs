//! Same input, 1, 2 or 4 rayon threads: bitwise-identical stresses, cell
//! states and global curve (after Rapier's
//! `thread_count_determinism.rs`). Each cell is solved by one thread with
//! thread-local scratch and written to its own index, so the thread count
//! cannot change a single bit.

mod common;

use dem::tangent::SlidingRule;
use multiscale::{
    BiaxialConfig, BiaxialRun, CellOptions, CellTangent, GaussianField, Heterogeneity, Settle,
    StepRule, run_biaxial,
};

fn run(threads: usize) -> BiaxialRun {
    run_with(threads, CellOptions::default())
}

fn run_with(threads: usize, cells: CellOptions) -> BiaxialRun {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let config = BiaxialConfig {
        width: 0.05,
        height: 0.05,
        nx: 2,
        ny: 2,
        confining_pressure: common::cell_sigma3(),
        strain_increment: 1.555e-3,
        steps: 4,
        heterogeneity: Heterogeneity::Gaussian(GaussianField {
            cv: 0.2,
            seed: 7,
            spacing: None,
        }),
        hydrostatic_to: None,
        cells,
        ..BiaxialConfig::default()
    };
    pool.install(|| {
        run_biaxial(&config, common::small_cell(), |row, _| {
            println!("{threads} thread(s): {row:?}");
        })
        .unwrap()
    })
}

fn row_bits(r: &multiscale::StepRow) -> Vec<u64> {
    let mut v: Vec<u64> = [
        r.eps1,
        r.sigma1,
        r.sigma3,
        r.q,
        r.eps3,
        r.eps_v,
        r.mean_porosity,
    ]
    .iter()
    .map(|x| x.to_bits())
    .collect();
    v.extend([
        r.debond_step.tension,
        r.debond_step.shear,
        r.debond_total.tension,
        r.debond_total.shear,
        r.newton_iterations as u64,
        r.cuts as u64,
        r.cell_evaluations,
        r.dem_steps,
    ]);
    v
}

#[test]
fn relaxed_and_fd_tangents_with_the_per_attempt_rule_give_identical_bits() {
    // The relaxed tangent's per-cell symbolic cache and per-thread
    // workspaces, and the FD probes' per-thread cell, hold no state.
    for tangent in [
        CellTangent::Relaxed {
            sliding: SlidingRule::Coulomb,
            per_iteration: false,
        },
        CellTangent::FiniteDifference {
            perturbation: 0.1,
            per_iteration: false,
        },
    ] {
        // Settling on as well: its step count per cell is part of the bits.
        let cells = CellOptions {
            tangent,
            steps: StepRule::PerAttempt,
            settle: Settle {
                ratio: 0.01,
                max_steps: 5000,
            },
            ..CellOptions::default()
        };
        let a = run_with(1, cells);
        compare(&a, &run_with(2, cells));
    }
}

#[test]
fn one_two_and_four_threads_give_identical_bits() {
    let a = run(1);
    for b in [run(2), run(4)] {
        compare(&a, &b);
    }
}

fn compare(a: &BiaxialRun, b: &BiaxialRun) {
    assert_eq!(a.rows.len(), 4);
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        assert_eq!(
            row_bits(ra),
            row_bits(rb),
            "global curve differs at step {}",
            ra.step
        );
    }
    let bits = |m: &multiscale::DemMaterial| -> Vec<u64> {
        m.stresses()
            .iter()
            .flat_map(|s| s.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(
        bits(&a.material),
        bits(&b.material),
        "Gauss-point stresses differ"
    );
    assert_eq!(a.material.state(), b.material.state(), "cell states differ");
    assert_eq!(a.solver.state, b.solver.state, "FEM states differ");
    let last = a.rows.last().unwrap();
    println!("last row: {last:?}");
    // The run is not trivial: the field is heterogeneous and bonds broke.
    assert!(last.debond_total.total() > 0, "no bond broke");
    let c: Vec<f64> = a
        .material
        .outputs()
        .iter()
        .map(|o| o.normal_cohesion)
        .collect();
    assert!(c.iter().any(|&x| x != c[0]), "homogeneous strengths");
}
