//! FEM patch test: on a distorted mesh, prescribing the
//! boundary nodes of a linear displacement field u = a + A x must
//! reproduce it at every interior node and give the same constant stress
//! at every Gauss point.
//!
//! Tolerance 1e-10 (relative to the largest displacement / stress): the
//! discrete solution is exact, only round-off of a ~200-dof direct solve
//! remains (≈1e-15 · condition number ≈ 1e-13).

mod common;

use common::Lcg;
use fem::{
    Criterion, Dirichlet, LinearElastic, LoadStep, Mesh, NewtonSettings, QuadratureRule, Solver,
};
use nalgebra::Matrix2;

/// Interior corner nodes moved by up to 25 % of the element size;
/// mid-side nodes at the middle of the straight edges (2×2 rule), or moved
/// off the middle as well (curved edges, `curved`, with the 3×3 rule).
fn distorted(n: usize, rule: QuadratureRule, curved: bool) -> Mesh {
    let mut mesh = Mesh::rectangle(1.0, 1.0, n, n).unwrap().with_rule(rule);
    let h = 1.0 / n as f64;
    let mut rng = Lcg(42);
    let on_boundary = |x: [f64; 2]| x[0] == 0.0 || x[1] == 0.0 || x[0] == 1.0 || x[1] == 1.0;
    let x0: Vec<[f64; 2]> = mesh.coordinates().to_vec();
    // Corners first.
    let corners: Vec<usize> = mesh
        .elements()
        .iter()
        .flat_map(|e| e[..4].to_vec())
        .collect();
    for &c in &corners {
        if !on_boundary(x0[c]) {
            let p = [
                x0[c][0] + 0.25 * h * rng.next(),
                x0[c][1] + 0.25 * h * rng.next(),
            ];
            mesh.set_node(c, p).unwrap();
        }
    }
    // Mid-sides at the middle of their (moved) corners.
    let els: Vec<[usize; 8]> = mesh.elements().to_vec();
    for el in &els {
        for (k, (a, b)) in [(0, 1), (1, 2), (2, 3), (3, 0)].into_iter().enumerate() {
            let m = el[4 + k];
            let (pa, pb) = (mesh.coordinates()[el[a]], mesh.coordinates()[el[b]]);
            let mut p = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])];
            if curved && !on_boundary(x0[m]) {
                p[0] += 0.05 * h * rng.next();
                p[1] += 0.05 * h * rng.next();
            }
            mesh.set_node(m, p).unwrap();
        }
    }
    mesh.check().unwrap();
    let moved = mesh
        .coordinates()
        .iter()
        .zip(x0.iter())
        .map(|(a, b)| (a[0] - b[0]).abs() + (a[1] - b[1]).abs())
        .fold(0.0, f64::max);
    println!("largest node move {moved:.3e}");
    mesh
}

fn run_patch(mesh: Mesh) -> f64 {
    let a = [2e-4, -1e-4];
    let big_a = Matrix2::new(1e-3, 4e-4, -2e-4, -7e-4);
    let exact = |x: [f64; 2]| {
        let v = big_a * nalgebra::Vector2::new(x[0], x[1]);
        [a[0] + v[0], a[1] + v[1]]
    };
    let b = mesh.boundary().clone();
    let mut nodes: Vec<usize> = [&b.bottom.nodes, &b.top.nodes, &b.left.nodes, &b.right.nodes]
        .into_iter()
        .flatten()
        .copied()
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    let x = mesh.coordinates().to_vec();
    let dirichlet = nodes
        .iter()
        .flat_map(|&n| (0..2).map(move |c| (n, c)))
        .map(|(node, component)| Dirichlet {
            node,
            component,
            increment: exact(x[node])[component],
        })
        .collect();
    let settings = NewtonSettings {
        criterion: Criterion::Both {
            displacement: 1e-12,
            force: 1e-10,
        },
        ..Default::default()
    };
    let mut solver = Solver::new(mesh, settings).unwrap();
    let sigma0 = Matrix2::new(-2.0, 0.3, 0.3, -1.0);
    let mut mat =
        LinearElastic::with_initial_stress(solver.mesh().n_gauss_points(), 1000.0, 0.3, sigma0);
    let report = solver
        .step(&LoadStep::displacement(dirichlet), &mut mat)
        .unwrap();
    println!("{report}");
    assert_eq!(report.cuts, 0);
    let u = &solver.state.displacement;
    let umax = x
        .iter()
        .map(|p| exact(*p)[0].abs().max(exact(*p)[1].abs()))
        .fold(0.0, f64::max);
    let mut err: f64 = 0.0;
    for (n, p) in x.iter().enumerate() {
        let e = exact(*p);
        err = err.max((u[2 * n] - e[0]).abs().max((u[2 * n + 1] - e[1]).abs()) / umax);
    }
    println!("max relative displacement error {err:.3e}");
    // Constant stress: the material's own response to G = A at every point.
    let probe = LinearElastic::new(1, 1000.0, 0.3);
    let expected = probe.response(&sigma0, &big_a).unwrap().stress;
    for s in mat.committed_stress() {
        let d = (s - expected).abs().max() / expected.abs().max();
        err = err.max(d);
    }
    err
}

#[test]
fn patch_test_straight_sided_distorted_reduced_integration() {
    let err = run_patch(distorted(4, QuadratureRule::Reduced2x2, false));
    println!("patch test (2x2, straight distorted edges): max relative error {err:.3e}");
    assert!(err < 1e-10, "error {err:e}");
}

/// Curved edges too: for Q8 the isoparametric divergence terms
/// ∂Nₐ/∂ξ ∂y/∂η − ∂Nₐ/∂η ∂y/∂ξ have degree ≤ 3 in each of ξ, η, so
/// even the 2×2 rule integrates them exactly and the patch test holds.
#[test]
fn patch_test_curved_distorted_reduced_integration() {
    let err = run_patch(distorted(4, QuadratureRule::Reduced2x2, true));
    println!("patch test (2x2, curved edges): max relative error {err:.3e}");
    assert!(err < 1e-10, "error {err:e}");
}

#[test]
fn patch_test_curved_distorted_full_integration() {
    let err = run_patch(distorted(4, QuadratureRule::Full3x3, true));
    println!("patch test (3x3, curved edges): max relative error {err:.3e}");
    assert!(err < 1e-10, "error {err:e}");
}
