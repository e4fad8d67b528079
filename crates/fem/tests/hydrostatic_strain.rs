//! The hydrostatic test under strain control (`docs/model.md`, "Boundary
//! conditions"): the top edge moves down by Δε·H and the right edge left by
//! Δε·W per load step, the bottom and left edges are smooth supports.
//!
//! Patch test, linear elastic plane strain. The exact solution is the
//! homogeneous shrinkage u = −ε x (every node, ε = kΔε after k steps), and
//! Q8 elements reproduce a linear field exactly. Plane strain with
//! ε_xx = ε_yy = −e, ε_zz = 0: σ_xx = σ_yy = λ(−2e) + 2μ(−e) = −2(λ + μ) e
//! (tension positive), so the mean stress is p = (λ + μ) · 2e, a 2D bulk
//! modulus λ + μ against the volumetric strain 2e, and q = 0.
//!
//! In the updated-Lagrangian run each step's gradient is measured on the
//! configuration at the step's start: g_k = −Δε / (1 − (k−1)Δε) in x and y;
//! F = I + g_k I is diagonal, so the polar rotation is I and V − I = g_k I
//! exactly, and the Gauss-point pressure after k steps is
//! p_k = σ₀ + 2(λ + μ) Σ_{j≤k} Δε / (1 − (j−1)Δε),
//! the small-strain p = σ₀ + 2(λ + μ) kΔε to O(kΔε) relative. The reported
//! σ1 is the top reaction over the current top length: the reaction is
//! σ_yy integrated over the configuration of the step's start (width
//! W_{k−1}), divided by W_k, so σ1 = p_k · (1 − (k−1)Δε)/(1 − kΔε); the same
//! for σ3 from the right edge. Those are checked to round-off (1e-12
//! relative), the displacements too; the predictor is exact, so the Newton
//! meets the force test in its first iteration.
//!
//! The force test: with only prescribed displacements f_ext = 0, and the
//! scale of ‖R_free‖/max(‖f_int‖, ‖f_ext‖) is ‖f_int‖ over all dofs, the
//! reactions included. The second test shows it is a real test, not 0/0: a
//! heterogeneous nonlinear material starting from zero stress under the
//! same conditions shows a first force ratio of order 1 and then the
//! Newton's quadratic decrease.

mod common;

use common::Nonlinear;
use fem::materials::linear_elastic::lame;
use fem::{
    Criterion, GlobalResponse, Holds, HydrostaticStrain, LinearElastic, LoadKind, LoadStep, Mesh,
    NewtonSettings, Solver,
};
use nalgebra::Matrix2;

const E: f64 = 1e9;
const NU: f64 = 0.25;
const SIGMA0: f64 = 1e6;
/// Width ≠ height, so that a mix-up of W and H shows.
const W: f64 = 0.05;
const H: f64 = 0.04;

fn settings() -> NewtonSettings {
    NewtonSettings {
        criterion: Criterion::Force { tol: 1e-10 },
        ..Default::default()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn elastic_specimen_shrinks_homogeneously_with_the_plane_strain_bulk_modulus() {
    let mesh = Mesh::rectangle(W, H, 3, 2).unwrap();
    let x0: Vec<[f64; 2]> = mesh.reference_coordinates().to_vec();
    let ng = mesh.n_gauss_points();
    let mut m = LinearElastic::with_initial_stress(ng, E, NU, -SIGMA0 * Matrix2::identity());
    let d_eps = 1e-4;
    let h = HydrostaticStrain::from_strain_increment(&mesh, d_eps);
    assert_eq!(h.top_displacement_per_step, d_eps * H);
    assert_eq!(h.right_displacement_per_step, d_eps * W);
    let load = LoadStep::hydrostatic_strain(&mesh, &h);
    assert!(load.pressures.is_empty() && load.nodal_forces.is_none());
    assert_eq!(load.kind, LoadKind::HydrostaticStrain(h));
    let mut s = Solver::new(mesh, settings()).unwrap();
    let (lambda, mu) = lame(E, NU);
    let mut p_gauss = SIGMA0;
    for k in 1..=5usize {
        let rep = s.step(&load, &mut m).unwrap();
        println!("{rep}");
        assert!(
            rep.iterations <= 2 && rep.cuts == 0,
            "step {k}: {} iterations, {} cuts",
            rep.iterations,
            rep.cuts
        );
        let last = rep.substeps.last().unwrap().iterations.last().unwrap();
        assert!(last.force_ratio < 1e-12, "force ratio {}", last.force_ratio);
        let eps = k as f64 * d_eps;
        // The displacement field is u = −ε x at every node.
        let umax = eps * W;
        for (n, x) in x0.iter().enumerate() {
            let u = [s.state.displacement[2 * n], s.state.displacement[2 * n + 1]];
            for c in 0..2 {
                assert!(
                    (u[c] + eps * x[c]).abs() < 1e-12 * umax,
                    "step {k}: node {n} u[{c}] = {:e}, expected {:e}",
                    u[c],
                    -eps * x[c]
                );
            }
        }
        // Gauss points: σ = −p_k I exactly (isotropic, no shear).
        p_gauss += 2.0 * (lambda + mu) * d_eps / (1.0 - (k - 1) as f64 * d_eps);
        for st in m.committed_stress() {
            assert!(rel(-st[(0, 0)], p_gauss) < 1e-12, "sxx {}", st[(0, 0)]);
            assert!(rel(-st[(1, 1)], p_gauss) < 1e-12, "syy {}", st[(1, 1)]);
            assert!(st[(0, 1)].abs() < 1e-12 * p_gauss, "sxy {}", st[(0, 1)]);
        }
        let r: GlobalResponse = rep.response;
        let reported = p_gauss * (1.0 - (k - 1) as f64 * d_eps) / (1.0 - eps);
        let p = 0.5 * (r.sigma1 + r.sigma3);
        let q = r.sigma1 - r.sigma3;
        let p_small = SIGMA0 + 2.0 * (lambda + mu) * eps;
        println!(
            "step {k}: eps {eps:.1e}: sigma1 {:.12e} sigma3 {:.12e} (expected {reported:.12e}), \
             q {q:.3e}, small-strain p {p_small:.12e}",
            r.sigma1, r.sigma3
        );
        assert!(rel(r.sigma1, reported) < 1e-12, "sigma1 {}", r.sigma1);
        assert!(rel(r.sigma3, reported) < 1e-12, "sigma3 {}", r.sigma3);
        assert!(q.abs() < 1e-12 * p, "q {q}");
        // The small-strain formula p = σ₀ + (λ + μ)·2ε, to O(ε).
        assert!(rel(p, p_small) < 2.0 * eps, "p {p} vs {p_small}");
        assert!((r.eps1 - eps).abs() < 1e-14, "eps1 {}", r.eps1);
        assert!((r.eps3 - eps).abs() < 1e-14, "eps3 {}", r.eps3);
        let eps_v = 1.0 - (1.0 - eps) * (1.0 - eps);
        assert!((r.eps_v - eps_v).abs() < 1e-14, "eps_v {}", r.eps_v);
    }
}

#[test]
fn force_test_under_pure_displacement_control_is_not_zero_over_zero() {
    let mesh = Mesh::rectangle(W, H, 4, 4).unwrap();
    let ng = mesh.n_gauss_points();
    // From zero stress (no initial f_int), β from 0.2 to 1.8 times 4e4:
    // the homogeneous predictor is out of balance.
    let mut m = Nonlinear::new(ng, E, NU, 4e4, Matrix2::zeros());
    for (g, b) in m.beta.iter_mut().enumerate() {
        *b *= 1.0 + 0.8 * (1.7 * g as f64).sin();
    }
    let load = LoadStep::hydrostatic_strain(
        &mesh,
        &HydrostaticStrain::from_strain_increment(&mesh, 5e-3),
    );
    let mut s = Solver::new(
        mesh,
        NewtonSettings {
            criterion: Criterion::Force { tol: 1e-10 },
            max_iterations: 30,
            max_cuts: 0,
            // The undamped iteration's own table: no handing over to the holds.
            holds: Holds {
                damping: 0.0,
                ..Holds::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    let rep = s.step(&load, &mut m).unwrap();
    println!("{rep}");
    let e: Vec<f64> = rep.substeps[0]
        .iterations
        .iter()
        .map(|r| r.force_ratio)
        .collect();
    println!(
        "force ratios {:?}",
        e.iter().map(|v| format!("{v:.3e}")).collect::<Vec<_>>()
    );
    assert!(e.len() >= 3, "{e:?}");
    assert!(e[0] > 1e-4 && e[0].is_finite(), "first ratio {}", e[0]);
    assert!(*e.last().unwrap() < 1e-10);
    let r = rep.response;
    assert!(r.sigma1 > 0.0 && r.sigma3 > 0.0, "{r:?}");
}
