//! Step cutting: a material that fails above a strain increment (as a DEM
//! cell that cannot take too large a ∇Δu) makes the driver halve the step,
//! retry, grow back, and reach the same end state as an uncut elastic run;
//! with too few cuts allowed it stops with a clear error naming the Gauss
//! point.
//!
//! The recovered run takes four quarter sub-steps, so it must match an
//! elastic run of four steps of Δε₁ = 1e-3 to round-off (1e-9 relative to
//! q; measured ~1e-15). It differs from one uncut 4e-3 step by ≈ 3e-3 of q
//! (the updated-Lagrangian path is split differently), which is why the
//! comparison is with the four-step run.

mod common;

use common::FailsAbove;
use fem::{
    Biaxial, LinearElastic, LoadStep, Mesh, NewtonError, NewtonSettings, Solver, StepFailure,
};
use nalgebra::Matrix2;

const SIGMA3: f64 = 1e6;

fn setup() -> (Solver, LinearElastic, LoadStep) {
    let mesh = Mesh::rectangle(0.05, 0.05, 4, 4).unwrap();
    let mat = LinearElastic::with_initial_stress(
        mesh.n_gauss_points(),
        1e9,
        0.25,
        -SIGMA3 * Matrix2::identity(),
    );
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, SIGMA3, 4e-3));
    (
        Solver::new(mesh, NewtonSettings::default()).unwrap(),
        mat,
        load,
    )
}

#[test]
fn failing_material_triggers_cuts_and_recovers_with_smaller_steps() {
    let (mut reference, mut elastic, _) = setup();
    let quarter = LoadStep::biaxial(
        reference.mesh(),
        &Biaxial::from_strain_increment(reference.mesh(), SIGMA3, 1e-3),
    );
    let mut uncut = None;
    for _ in 0..4 {
        let r = reference.step(&quarter, &mut elastic).unwrap();
        assert_eq!(r.cuts, 0);
        uncut = Some(r);
    }
    let uncut = uncut.unwrap();

    let (mut solver, inner, load) = setup();
    // 4e-3 per step fails; a quarter step (1e-3) passes, half (2e-3) fails.
    let mut mat = FailsAbove {
        inner,
        limit: 1.5e-3,
        failures: 0,
    };
    let rep = solver.step(&load, &mut mat).unwrap();
    println!("{rep}");
    assert!(rep.cuts >= 2, "cuts {}", rep.cuts);
    assert!(mat.failures >= 2);
    assert!(
        rep.failures
            .iter()
            .all(|f| matches!(f.reason, StepFailure::Material(_)))
    );
    assert!(rep.substeps.len() >= 4, "sub-steps {}", rep.substeps.len());
    // The sub-steps tile [0, 1].
    let mut s = 0.0;
    for sub in &rep.substeps {
        assert_eq!(sub.from, s);
        assert!(sub.to - sub.from <= 0.25 + 1e-15);
        s = sub.to;
    }
    assert_eq!(s, 1.0);
    // Same end state as the uncut elastic run.
    assert!((rep.response.eps1 - 4e-3).abs() < 1e-12);
    let rel =
        (rep.response.sigma1 - uncut.response.sigma1).abs() / (uncut.response.sigma1 - SIGMA3);
    println!(
        "sigma1 cut {:.9e} vs four steps {:.9e}: relative (to q) {rel:.2e}",
        rep.response.sigma1, uncut.response.sigma1
    );
    assert!(rel < 1e-9);
    let du = solver
        .state
        .displacement
        .iter()
        .zip(&reference.state.displacement)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(du < 1e-9 * 4e-3 * 0.05, "displacements differ by {du:e}");
    assert_eq!(solver.state.step, 1);
    // The next step starts at the grown-back size, not at the full step.
    assert!(solver.state.substep_level >= 1);
}

#[test]
fn too_many_cuts_is_a_clear_error() {
    let (solver, inner, load) = setup();
    let mut solver = solver;
    solver.set_settings(NewtonSettings {
        max_cuts: 1,
        ..NewtonSettings::default()
    });
    let mut mat = FailsAbove {
        inner,
        limit: 1.5e-3,
        failures: 0,
    };
    let before = solver.state.clone();
    let err = solver.step(&load, &mut mat).unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(
        matches!(err, NewtonError::StepFailed { cuts: 2, .. }),
        "{err:?}"
    );
    assert!(msg.contains("Gauss point"), "{msg}");
    // Nothing was committed (the converged response is filled in by the
    // initial evaluation at ∇Δu = 0, which is not a commit).
    assert_eq!(solver.state.mesh, before.mesh);
    assert_eq!(solver.state.displacement, before.displacement);
    assert_eq!(solver.state.step, before.step);
}
