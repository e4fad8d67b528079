//! The secant (Broyden) tangent of the Newton driver (`Tangent::Secant`).
//!
//! A softening nonlinear-elastic material, σ = σ₀ + (1 + β ε:ε) C:ε with
//! β < 0 varying per Gauss point, reports the fixed initial stiffness C as
//! its tangent — an upper bound, as the DEM cells' affine tangent is. With
//! it Newton converges only linearly (rate ≈ 1 − secant/initial stiffness).
//! The per-Gauss-point Broyden updates rebuild the stiffness along the
//! probed directions from the observed stresses and must (a) reach the same
//! equilibrium as the material's own consistent tangent and (b) need far
//! fewer iterations than the fixed tangent. Nothing here is tuned to the
//! outcome: the bounds are "same answer to the tolerance" and "at most half
//! the iterations".

mod common;

use common::{FixedTangent, Nonlinear};
use fem::materials::linear_elastic::plane_strain_stiffness;
use fem::{Biaxial, Criterion, Holds, LoadStep, Mesh, NewtonSettings, Solver, StepReport, Tangent};
use nalgebra::Matrix2;

const SIGMA3: f64 = 1e6;
const E: f64 = 1e9;
const NU: f64 = 0.25;
/// Force-ratio tolerance: tight, so that the iteration counts measure the
/// convergence rate and the end states agree to ~1e-7.
const TOL: f64 = 1e-9;

fn material(n: usize) -> Nonlinear {
    let mut m = Nonlinear::new(n, E, NU, 0.0, -SIGMA3 * Matrix2::identity());
    // After the two steps ε:ε ≈ 5e-6: a secant 10–20 % below C and a
    // consistent tangent 30–60 % below it, well before the peak of the
    // cubic law (where 1 + 3βε:ε = 0).
    for (g, b) in m.beta.iter_mut().enumerate() {
        *b = -2.0e4 - 2.0e4 * ((g * 7919) % 13) as f64 / 12.0;
    }
    m
}

fn run(tangent: Tangent, fixed: bool) -> (Vec<StepReport>, Vec<f64>) {
    let mesh = Mesh::rectangle(0.05, 0.05, 4, 4).unwrap();
    let n = mesh.n_gauss_points();
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, SIGMA3, 1e-3));
    let settings = NewtonSettings {
        criterion: Criterion::Force { tol: TOL },
        max_iterations: 400,
        max_cuts: 0,
        tangent,
        // The undamped iteration's own counts: no handing over to the holds.
        holds: Holds {
            damping: 0.0,
            ..Holds::default()
        },
        ..Default::default()
    };
    let mut solver = Solver::new(mesh, settings).unwrap();
    let mut reports = Vec::new();
    if fixed {
        let mut mat = FixedTangent {
            inner: material(n),
            d: plane_strain_stiffness(E, NU),
        };
        for _ in 0..2 {
            reports.push(solver.step(&load, &mut mat).unwrap());
        }
    } else {
        let mut mat = material(n);
        for _ in 0..2 {
            reports.push(solver.step(&load, &mut mat).unwrap());
        }
    }
    (reports, solver.state.displacement.clone())
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n
}

#[test]
fn secant_updates_recover_the_equilibrium_in_far_fewer_iterations_than_a_stiff_tangent() {
    let (consistent, u_ref) = run(Tangent::Material, false);
    let (stiff, u_stiff) = run(Tangent::Material, true);
    let secant = Tangent::Secant {
        floor: 0.0,
        min_step: 1e-6,
    };
    let (broyden, u_sec) = run(secant, true);
    let its = |r: &[StepReport]| r.iter().map(|s| s.iterations).collect::<Vec<_>>();
    println!(
        "iterations per step: consistent {:?}, fixed stiff tangent {:?}, secant {:?}",
        its(&consistent),
        its(&stiff),
        its(&broyden)
    );
    let (d_stiff, d_sec) = (rel_diff(&u_stiff, &u_ref), rel_diff(&u_sec, &u_ref));
    println!("|u - u_consistent|/|u|: stiff {d_stiff:.2e}, secant {d_sec:.2e}");
    // Same equilibrium: the force tolerance 1e-9 and a stiffness ratio of at
    // most ~2 bound the displacement error by ~1e-8; 1e-6 leaves margin.
    assert!(d_stiff < 1e-6 && d_sec < 1e-6);
    let total = |r: &[StepReport]| r.iter().map(|s| s.iterations).sum::<usize>();
    assert!(
        2 * total(&broyden) <= total(&stiff),
        "secant {} vs stiff {} iterations",
        total(&broyden),
        total(&stiff)
    );
}

#[test]
fn the_secant_floor_keeps_the_stiffness_along_the_probe_from_dropping_below_its_fraction() {
    // With a floor of 0.9 of the reported stiffness (above the material's
    // softened 40–70 % tangent), the secant cannot follow the softening: it must
    // still converge, but no faster than the stiff tangent by much.
    let floored = Tangent::Secant {
        floor: 0.9,
        min_step: 1e-6,
    };
    let free = Tangent::Secant {
        floor: 0.0,
        min_step: 1e-6,
    };
    let (a, u_a) = run(floored, true);
    let (b, u_b) = run(free, true);
    let (_, u_ref) = run(Tangent::Material, false);
    assert!(rel_diff(&u_a, &u_ref) < 1e-6 && rel_diff(&u_b, &u_ref) < 1e-6);
    let total = |r: &[StepReport]| r.iter().map(|s| s.iterations).sum::<usize>();
    println!("floored {} vs free {}", total(&a), total(&b));
    assert!(total(&a) > total(&b), "the floor must bind here");
}
