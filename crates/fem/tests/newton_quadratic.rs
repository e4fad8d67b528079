//! Newton on a nonlinear material with its consistent tangent converges
//! quadratically; the follower-pressure load stiffness is part of that
//! (without it the rate drops to linear, checked as well, so the test
//! fails for the right reason).
//!
//! Material: σ = σ₀ + (1 + β ε:ε) C:ε with β = 4e4 on average (the secant
//! stiffness doubles at ε ≈ 5e-3), β varying from point to point, biaxial step Δε₁ = 1 % under σ₃ = 20 MPa with
//! E = 1 GPa (σ₃/E = 2 %, so the pressure's load stiffness matters).
//! Rate estimate p_k = ln(e_{k+1}/e_k) / ln(e_k/e_{k−1}) on the force
//! ratios e_k with e_k < 1e-2 (asymptotic range) and e_{k+1} > 1e-12
//! (well above the round-off floor ≈ 5e-15); quadratic means p → 2,
//! asserted > 1.7. Also e_{k+1}/e_k² ≤ 10 for every e_{k+1} > 1e-13
//! (measured ≤ 1.3 with the load stiffness, ~7000 without it).

mod common;

use common::Nonlinear;
use fem::{Biaxial, Criterion, Holds, LoadStep, Mesh, NewtonSettings, Solver};
use nalgebra::Matrix2;

fn force_ratios(load_stiffness: bool) -> Vec<f64> {
    let mesh = Mesh::rectangle(0.05, 0.05, 4, 4).unwrap();
    let sigma3 = 2e7;
    let mut mat = Nonlinear::new(
        mesh.n_gauss_points(),
        1e9,
        0.25,
        4e4,
        -sigma3 * Matrix2::identity(),
    );
    // Heterogeneous β (0.2 to 1.8 times the mean): a uniform field would
    // hide the load stiffness (a straight edge moving uniformly sideways
    // keeps its pressure force).
    for (g, b) in mat.beta.iter_mut().enumerate() {
        *b *= 1.0 + 0.8 * (1.7 * g as f64).sin();
    }
    let settings = NewtonSettings {
        criterion: Criterion::Force { tol: 1e-14 },
        max_iterations: 60,
        max_cuts: 0,
        load_stiffness,
        // The undamped iteration's own rate: no handing over to the holds.
        holds: Holds {
            damping: 0.0,
            ..Holds::default()
        },
        ..Default::default()
    };
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, sigma3, 1e-2));
    let mut solver = Solver::new(mesh, settings).unwrap();
    let rep = match solver.step(&load, &mut mat) {
        Ok(r) => r,
        // Force tol 1e-14 is below round-off; the table up to there is
        // what counts.
        Err(e) => panic!("{e}"),
    };
    println!("{rep}");
    rep.substeps[0]
        .iterations
        .iter()
        .map(|r| r.force_ratio)
        .collect()
}

fn rates(e: &[f64]) -> Vec<f64> {
    e.windows(3)
        .filter(|w| w[1] < 1e-2 && w[2] > 1e-12)
        .map(|w| (w[2] / w[1]).ln() / (w[1] / w[0]).ln())
        .collect()
}

#[test]
fn consistent_tangent_converges_quadratically() {
    let e = force_ratios(true);
    let p = rates(&e);
    println!(
        "force ratios {e:?}\nrates {p:.3?}",
        e = e.iter().map(|v| format!("{v:.3e}")).collect::<Vec<_>>()
    );
    assert!(
        !p.is_empty(),
        "too few iterations above the round-off floor to measure a rate"
    );
    assert!(p.iter().all(|&r| r > 1.7), "rates {p:?}");
    let c = constants(&e);
    println!("e_k+1/e_k^2 {c:.3?}");
    assert!(c.iter().all(|&c| c <= 10.0), "constants {c:?}");
}

fn constants(e: &[f64]) -> Vec<f64> {
    e.windows(2)
        .filter(|w| w[0] < 1e-1 && w[1] > 1e-13)
        .map(|w| w[1] / (w[0] * w[0]))
        .collect()
}

#[test]
fn without_load_stiffness_convergence_is_only_linear() {
    let e = force_ratios(false);
    let p = rates(&e);
    println!(
        "force ratios {e:?}\nrates {p:.3?}",
        e = e.iter().map(|v| format!("{v:.3e}")).collect::<Vec<_>>()
    );
    let mean = p.iter().sum::<f64>() / p.len() as f64;
    assert!(mean < 1.5, "rates {p:?}");
    let c = constants(&e);
    println!("e_k+1/e_k^2 {c:.3?}");
    assert!(c.iter().any(|&c| c > 10.0), "constants {c:?}");
}
