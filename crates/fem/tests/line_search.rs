//! The residual line search of the Newton driver (`NewtonSettings::line_search`).
//!
//! A linear-elastic specimen whose material reports a tangent 0.3 times its
//! true stiffness: the plain iteration Δu += K⁻¹R then overshoots by
//! 1/0.3 − 1 ≈ 2.3 times the remaining error at every iteration and
//! diverges (the error grows by |1 − 1/0.3| = 2.33 per iteration). This is
//! the failure a too-soft cell tangent would bring. The line search,
//! triggered whenever a full correction raises ‖R‖, takes α ≤ 0.5 and makes
//! the iteration contract; it must reach the same equilibrium as the
//! material's own tangent, and never trigger where the full step helps.

mod common;

use common::{FixedTangent, Nonlinear};
use fem::materials::linear_elastic::plane_strain_stiffness;
use fem::{Biaxial, Criterion, Holds, LoadStep, Mesh, NewtonError, NewtonSettings, Solver};
use nalgebra::Matrix2;

const SIGMA3: f64 = 1e6;
const E: f64 = 1e9;
const NU: f64 = 0.25;

fn solve(line_search: bool, soft: bool) -> Result<(usize, Vec<f64>), NewtonError> {
    let mesh = Mesh::rectangle(0.05, 0.05, 3, 3).unwrap();
    let n = mesh.n_gauss_points();
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, SIGMA3, 1e-3));
    let settings = NewtonSettings {
        criterion: Criterion::Force { tol: 1e-8 },
        max_iterations: 200,
        max_cuts: 0,
        aitken: false,
        line_search,
        // The line search alone: with holds on, the undamped iteration
        // would hand the step to them after `holds.after` iterations.
        holds: Holds {
            damping: 0.0,
            ..Holds::default()
        },
        ..Default::default()
    };
    let mut solver = Solver::new(mesh, settings)?;
    let inner = Nonlinear::new(n, E, NU, 0.0, -SIGMA3 * Matrix2::identity());
    let report = if soft {
        let mut mat = FixedTangent {
            inner,
            d: 0.3 * plane_strain_stiffness(E, NU),
        };
        solver.step(&load, &mut mat)?
    } else {
        let mut mat = inner;
        solver.step(&load, &mut mat)?
    };
    Ok((report.iterations, solver.state.displacement.clone()))
}

#[test]
fn line_search_rescues_a_too_soft_tangent() {
    let plain = solve(false, true);
    assert!(
        plain.is_err(),
        "a 0.3x tangent must not converge without the line search"
    );
    let (its, u) = solve(true, true).expect("converges with the line search");
    let (its_exact, u_exact) = solve(false, false).unwrap();
    let d: f64 = u
        .iter()
        .zip(&u_exact)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let scale: f64 = u_exact.iter().map(|b| b * b).sum::<f64>().sqrt();
    println!(
        "iterations: line search {its}, exact tangent {its_exact}; |u − u_exact|/|u| = {:.2e}",
        d / scale
    );
    // Force tolerance 1e-8 with a tangent within a factor 3.3 of the true one:
    // the displacement error is below ~3e-8.
    assert!(d / scale < 1e-6);
}

#[test]
fn line_search_does_not_touch_a_converging_iteration() {
    // With the exact tangent the residual falls at every iteration: the same
    // iterates, bit for bit, with or without the line search.
    let a = solve(true, false).unwrap();
    let b = solve(false, false).unwrap();
    assert_eq!(a, b);
}
