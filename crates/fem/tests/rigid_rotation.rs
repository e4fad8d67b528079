//! A rigid rotation increment gives no spurious stress: the hypoelastic
//! update only rotates the committed stress, σ = R σₙ Rᵀ.
//!
//! Tolerance 1e-10 relative: the strain V − I of a rigid rotation is zero
//! up to round-off (1e-16), so any leftover C:(V − I) is round-off times
//! E/|σ| = 1e3 at most. Using sym ∇Δu instead would leave
//! (cos θ − 1)·2(λ+μ) ≈ 0.02·E for θ = 0.2: a failure by 8 orders.

use fem::material::BatchMaterial;
use fem::{Criterion, Dirichlet, LinearElastic, LoadStep, Mesh, NewtonSettings, Solver};
use nalgebra::Matrix2;

const E: f64 = 1000.0;

fn rot(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

#[test]
fn material_rigid_rotation_only_rotates_stress() {
    let sigma0 = Matrix2::new(-3.0, 1.0, 1.0, -1.0);
    let mut m = LinearElastic::with_initial_stress(1, E, 0.3, sigma0);
    let r = rot(0.2);
    let mut out = [fem::MaterialResponse::zeros()];
    m.evaluate(&[r - Matrix2::identity()], &mut out).unwrap();
    let expected = r * sigma0 * r.transpose();
    let err = (out[0].stress - expected).abs().max() / sigma0.abs().max();
    println!("material: rotated-stress error {err:.3e}");
    assert!(err < 1e-10);
}

#[test]
fn fem_rigid_rotation_in_three_steps_gives_no_spurious_stress() {
    let mesh = Mesh::rectangle(1.0, 2.0, 3, 4).unwrap();
    let ng = mesh.n_gauss_points();
    let sigma0 = Matrix2::new(-3.0, 1.0, 1.0, -1.0);
    let mut mat = LinearElastic::with_initial_stress(ng, E, 0.3, sigma0);
    let settings = NewtonSettings {
        criterion: Criterion::Force { tol: 1e-11 },
        ..Default::default()
    };
    let mut solver = Solver::new(mesh, settings).unwrap();
    let theta = 0.2;
    let r = rot(theta);
    let b = solver.mesh().boundary().clone();
    let mut nodes: Vec<usize> = [&b.bottom.nodes, &b.top.nodes, &b.left.nodes, &b.right.nodes]
        .into_iter()
        .flatten()
        .copied()
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    for _ in 0..3 {
        // Rotate about the current centre (0.5, 1.0) + what the body moved.
        let x = solver.mesh().coordinates().to_vec();
        let c = nalgebra::Vector2::new(0.5, 1.0);
        let dirichlet = nodes
            .iter()
            .flat_map(|&n| {
                let p = nalgebra::Vector2::new(x[n][0], x[n][1]);
                let d = (r - Matrix2::identity()) * (p - c);
                [
                    Dirichlet {
                        node: n,
                        component: 0,
                        increment: d[0],
                    },
                    Dirichlet {
                        node: n,
                        component: 1,
                        increment: d[1],
                    },
                ]
            })
            .collect();
        let rep = solver
            .step(&LoadStep::displacement(dirichlet), &mut mat)
            .unwrap();
        println!("{rep}");
    }
    let r3 = rot(3.0 * theta);
    let expected = r3 * sigma0 * r3.transpose();
    let mut err: f64 = 0.0;
    for s in mat.committed_stress() {
        err = err.max((s - expected).abs().max() / sigma0.abs().max());
    }
    // Interior nodes followed the rotation too.
    let (x0, x) = (
        solver.mesh().reference_coordinates(),
        solver.mesh().coordinates(),
    );
    let c = nalgebra::Vector2::new(0.5, 1.0);
    let mut uerr: f64 = 0.0;
    for (p0, p) in x0.iter().zip(x) {
        let q = r3 * (nalgebra::Vector2::new(p0[0], p0[1]) - c) + c;
        uerr = uerr.max((q[0] - p[0]).abs().max((q[1] - p[1]).abs()));
    }
    println!("fem: stress error {err:.3e}, position error {uerr:.3e}");
    assert!(err < 1e-10, "spurious stress {err:e}");
    assert!(uerr < 1e-12, "position error {uerr:e}");
}
