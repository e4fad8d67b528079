//! Elastic biaxial compression and hydrostatic loading against the
//! analytic plane-strain solutions (the boundary conditions of
//! `docs/model.md`, "Boundary conditions").
//!
//! Biaxial, with the specimen consolidated at σ₃ (every Gauss point at
//! −σ₃ I, in equilibrium with the confining pressure): the lateral stress
//! stays σ₃, so Δε_xx = −λ/(λ+2μ) Δε_yy and
//! q = σ₁ − σ₃ = E/(1 − ν²) ε₁, ε₃ = −ν/(1 − ν) ε₁ (compression positive).
//! Hydrostatic from σ₃ to 2σ₃: ε₁ = ε₃ = Δp / (2(λ + μ)).
//!
//! Tolerance: the run is updated-Lagrangian and hypoelastic with σ₁ taken
//! on the current top length, so it differs from the small-strain formula
//! by O(ε) ≈ 5e-4 relative (and O(σ₃/E) = 1e-3 through the follower
//! pressure); 3e-3 relative leaves room for that and still catches a wrong
//! modulus, a missing initial stress or a wrong reaction (all O(1) or
//! O(ν) effects). Measured (4×4 mesh, ε₁ = 5e-4 in 5 steps): q off by
//! 4e-5, ε₃ by 8e-4, hydrostatic ε by 5e-4 (relative).

use fem::materials::linear_elastic::lame;
use fem::{Biaxial, Criterion, Hydrostatic, LinearElastic, LoadStep, Mesh, NewtonSettings, Solver};
use nalgebra::Matrix2;

const E: f64 = 1e9;
const NU: f64 = 0.25;
const SIGMA3: f64 = 1e6;

fn solver(n: usize) -> (Solver, LinearElastic) {
    let mesh = Mesh::rectangle(0.05, 0.05, n, n).unwrap();
    let ng = mesh.n_gauss_points();
    let settings = NewtonSettings {
        criterion: Criterion::Both {
            displacement: 1e-8,
            force: 1e-10,
        },
        ..Default::default()
    };
    (
        Solver::new(mesh, settings).unwrap(),
        LinearElastic::with_initial_stress(ng, E, NU, -SIGMA3 * Matrix2::identity()),
    )
}

#[test]
fn consolidated_specimen_starts_in_equilibrium() {
    let (mut s, mut m) = solver(4);
    let load = LoadStep::biaxial(
        s.mesh(),
        &Biaxial {
            confining_pressure: SIGMA3,
            top_displacement_per_step: 0.0,
        },
    );
    let r = s.step(&load, &mut m).unwrap();
    println!("{r}");
    // Nothing moves: round-off only.
    assert!(
        s.state.displacement.iter().all(|u| u.abs() < 1e-18),
        "spurious motion"
    );
    assert!(
        (r.response.sigma1 - SIGMA3).abs() < 1e-9 * SIGMA3,
        "sigma1 {}",
        r.response.sigma1
    );
    assert!(r.response.eps1.abs() < 1e-15);
}

#[test]
fn elastic_biaxial_matches_plane_strain_solution() {
    let (mut s, mut m) = solver(4);
    let b = Biaxial::from_strain_increment(s.mesh(), SIGMA3, 1e-4);
    let load = LoadStep::biaxial(s.mesh(), &b);
    let mut last = None;
    for _ in 0..5 {
        let r = s.step(&load, &mut m).unwrap();
        println!("{r}");
        last = Some(r.response);
    }
    let r = last.unwrap();
    let eps1 = 5e-4;
    assert!((r.eps1 - eps1).abs() < 1e-12, "eps1 {}", r.eps1);
    let q_exact = E / (1.0 - NU * NU) * eps1;
    let q = r.sigma1 - r.sigma3;
    let eps3_exact = -NU / (1.0 - NU) * eps1;
    println!(
        "q = {q:.6e} (analytic {q_exact:.6e}), eps3 = {:.6e} (analytic {eps3_exact:.6e})",
        r.eps3
    );
    assert!((q - q_exact).abs() < 3e-3 * q_exact, "q {q} vs {q_exact}");
    assert!(
        (r.eps3 - eps3_exact).abs() < 3e-3 * eps3_exact.abs(),
        "eps3 {} vs {eps3_exact}",
        r.eps3
    );
    let eps_v = 1.0 - (1.0 - eps1) * (1.0 - r.eps3);
    assert!(
        (r.eps_v - eps_v).abs() < 1e-9,
        "eps_v {} vs {eps_v}",
        r.eps_v
    );
    // Homogeneous field: every Gauss point carries σ_xx ≈ −σ₃, σ_yy ≈ −σ₁.
    for st in m.committed_stress() {
        assert!(
            (st[(0, 0)] + SIGMA3).abs() < 3e-3 * SIGMA3,
            "sxx {}",
            st[(0, 0)]
        );
        assert!(
            (st[(1, 1)] + r.sigma1).abs() < 3e-3 * q_exact,
            "syy {}",
            st[(1, 1)]
        );
    }
}

#[test]
fn hydrostatic_ramp_matches_plane_strain_bulk_modulus() {
    let (mut s, mut m) = solver(3);
    let mut r = None;
    for h in Hydrostatic::ramp(SIGMA3, 2.0 * SIGMA3, 4) {
        let rep = s
            .step(&LoadStep::hydrostatic(s.mesh(), &h), &mut m)
            .unwrap();
        println!("{rep}");
        r = Some(rep.response);
    }
    let r = r.unwrap();
    let (lambda, mu) = lame(E, NU);
    let eps = SIGMA3 / (2.0 * (lambda + mu));
    println!(
        "eps1 = {:.6e}, eps3 = {:.6e}, analytic {eps:.6e}; sigma1 = {:.6e}",
        r.eps1, r.eps3, r.sigma1
    );
    assert!((r.eps1 - eps).abs() < 3e-3 * eps);
    assert!((r.eps3 - eps).abs() < 3e-3 * eps);
    assert!(
        (r.sigma1 - 2.0 * SIGMA3).abs() < 3e-3 * SIGMA3,
        "sigma1 {}",
        r.sigma1
    );
    assert_eq!(r.sigma3, 2.0 * SIGMA3);
}
