//! Manufactured-solution convergence rates (after fenris
//! `tests/convergence_tests/`).
//!
//! Plane-strain linear elasticity on [0, 1]² with
//! u_x = s sin(πx) cos(πy), u_y = s eˣ sin(πy) prescribed on the whole
//! boundary and the body force b = −div σ(u) =
//! −[(λ+μ) ∇(div u) + μ Δu]. Q8 with the default 2×2 rule should give
//! ‖u − u_h‖_L2 = O(h³) and the energy norm O(h²).
//!
//! The amplitude s = 1e-7 keeps the hypoelastic material's geometric
//! nonlinearity (V − I versus sym ∇u, O(s²)) at 1e-7 of the solution, far
//! below the discretisation errors measured (≥ 1e-5 relative).
//! Measured rates (3.005 and 2.000 for h = 1/8 → 1/16) are asserted within
//! ±0.2 of the theory: the finest pair
//! (h = 1/8 → 1/16) is in the asymptotic range for this smooth solution.

// Index loops mirror the tensor formulas.
#![allow(clippy::needless_range_loop)]

mod common;

use fem::assembly::body_force;
use fem::element::q8;
use fem::materials::linear_elastic::lame;
use fem::quadrature::QuadratureRule;
use fem::{
    Criterion, Dirichlet, LinearElastic, LoadStep, Mesh, NewtonSettings, NodalForces, Solver,
};
use std::f64::consts::PI;

const S: f64 = 1e-7;
const E: f64 = 1.0;
const NU: f64 = 0.3;

fn exact(x: [f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
    let (sx, cx) = (PI * x[0]).sin_cos();
    let (sy, cy) = (PI * x[1]).sin_cos();
    let ex = x[0].exp();
    let u = [S * sx * cy, S * ex * sy];
    // grad[i][j] = ∂u_i/∂x_j
    let grad = [
        [S * PI * cx * cy, -S * PI * sx * sy],
        [S * ex * sy, S * PI * ex * cy],
    ];
    (u, grad)
}

fn body(x: [f64; 2]) -> [f64; 2] {
    let (lambda, mu) = lame(E, NU);
    let (sx, cx) = (PI * x[0]).sin_cos();
    let (sy, cy) = (PI * x[1]).sin_cos();
    let ex = x[0].exp();
    // div u = sπ cos(πy)(cos(πx) + eˣ)
    let ddiv_dx = S * PI * cy * (-PI * sx + ex);
    let ddiv_dy = -S * PI * PI * sy * (cx + ex);
    let lap_ux = -2.0 * PI * PI * S * sx * cy;
    let lap_uy = S * ex * sy * (1.0 - PI * PI);
    [
        -((lambda + mu) * ddiv_dx + mu * lap_ux),
        -((lambda + mu) * ddiv_dy + mu * lap_uy),
    ]
}

/// (L2 error, energy-norm error, L2 norm of u, energy norm of u).
fn solve(n: usize) -> (f64, f64, f64, f64) {
    let mesh = Mesh::rectangle(1.0, 1.0, n, n).unwrap();
    let b = mesh.boundary().clone();
    let mut nodes: Vec<usize> = [&b.bottom.nodes, &b.top.nodes, &b.left.nodes, &b.right.nodes]
        .into_iter()
        .flatten()
        .copied()
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    let x0 = mesh.coordinates().to_vec();
    let dirichlet = nodes
        .iter()
        .flat_map(|&n| (0..2).map(move |c| (n, c)))
        .map(|(node, component)| Dirichlet {
            node,
            component,
            increment: exact(x0[node]).0[component],
        })
        .collect();
    let f = body_force(&mesh, body);
    let load = LoadStep {
        nodal_forces: Some(NodalForces {
            start: vec![0.0; f.len()],
            end: f,
        }),
        ..LoadStep::displacement(dirichlet)
    };
    let settings = NewtonSettings {
        criterion: Criterion::Force { tol: 1e-10 },
        ..Default::default()
    };
    let mut solver = Solver::new(mesh.clone(), settings).unwrap();
    let mut mat = LinearElastic::new(mesh.n_gauss_points(), E, NU);
    solver.step(&load, &mut mat).unwrap();
    let u = &solver.state.displacement;

    let (lambda, mu) = lame(E, NU);
    let energy = |g: [[f64; 2]; 2]| {
        let exx = g[0][0];
        let eyy = g[1][1];
        let exy = 0.5 * (g[0][1] + g[1][0]);
        let tr = exx + eyy;
        lambda * tr * tr + 2.0 * mu * (exx * exx + eyy * eyy + 2.0 * exy * exy)
    };
    let (mut l2, mut en, mut l2u, mut enu) = (0.0, 0.0, 0.0, 0.0);
    let pts = QuadratureRule::Full3x3.points();
    for (e, el) in mesh.elements().iter().enumerate() {
        let xe = mesh.element_coordinates(e, mesh.reference_coordinates());
        for p in &pts {
            let nn = q8::shape(p.xi);
            let pg = q8::gradients(&xe, p.xi);
            let mut x = [0.0; 2];
            let mut uh = [0.0; 2];
            let mut gh = [[0.0; 2]; 2];
            for a in 0..8 {
                let ua = [u[2 * el[a]], u[2 * el[a] + 1]];
                for i in 0..2 {
                    x[i] += nn[a] * xe[a][i];
                    uh[i] += nn[a] * ua[i];
                    for j in 0..2 {
                        gh[i][j] += ua[i] * pg.dndx[a][j];
                    }
                }
            }
            let (ue, ge) = exact(x);
            let w = p.weight * pg.det_j;
            l2 += w * ((uh[0] - ue[0]).powi(2) + (uh[1] - ue[1]).powi(2));
            l2u += w * (ue[0].powi(2) + ue[1].powi(2));
            let d: [[f64; 2]; 2] =
                std::array::from_fn(|i| std::array::from_fn(|j| gh[i][j] - ge[i][j]));
            en += w * energy(d);
            enu += w * energy(ge);
        }
    }
    (l2.sqrt(), en.sqrt(), l2u.sqrt(), enu.sqrt())
}

#[test]
fn manufactured_solution_rates_l2_three_energy_two() {
    let sizes = [4, 8, 16];
    let res: Vec<_> = sizes.iter().map(|&n| solve(n)).collect();
    for (n, r) in sizes.iter().zip(&res) {
        println!(
            "n = {n:2}: L2 rel {:.4e}, energy rel {:.4e}",
            r.0 / r.2,
            r.1 / r.3
        );
    }
    let rate = |a: f64, b: f64| (a / b).log2();
    let l2_rates: Vec<f64> = res.windows(2).map(|w| rate(w[0].0, w[1].0)).collect();
    let en_rates: Vec<f64> = res.windows(2).map(|w| rate(w[0].1, w[1].1)).collect();
    println!("L2 rates {l2_rates:?}, energy rates {en_rates:?}");
    let (l2, en) = (l2_rates[1], en_rates[1]);
    assert!((l2 - 3.0).abs() < 0.2, "L2 rate {l2}");
    assert!((en - 2.0).abs() < 0.2, "energy rate {en}");
}
