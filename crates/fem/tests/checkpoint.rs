//! The FEM state is plain serialisable data; a solver rebuilt from a copy
//! of it (plus the material's own state) continues bitwise identically to
//! an uninterrupted run.

use fem::{Biaxial, FemState, LinearElastic, LoadStep, Mesh, NewtonSettings, Solver};
use nalgebra::Matrix2;

fn assert_serde<T: serde::Serialize + serde::de::DeserializeOwned>() {}

#[test]
fn resume_from_state_is_bitwise_identical() {
    assert_serde::<FemState>();
    assert_serde::<LinearElastic>();
    assert_serde::<NewtonSettings>();
    assert_serde::<LoadStep>();
    let mesh = Mesh::rectangle(0.05, 0.05, 3, 3).unwrap();
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, 1e6, 1e-3));
    let mat0 = LinearElastic::with_initial_stress(
        mesh.n_gauss_points(),
        1e9,
        0.25,
        -1e6 * Matrix2::identity(),
    );

    let mut a = Solver::new(mesh.clone(), NewtonSettings::default()).unwrap();
    let mut ma = mat0.clone();
    let mut ra = Vec::new();
    for _ in 0..4 {
        ra.push(a.step(&load, &mut ma).unwrap().response);
    }

    let mut b = Solver::new(mesh, NewtonSettings::default()).unwrap();
    let mut mb = mat0;
    let mut rb = Vec::new();
    for _ in 0..2 {
        rb.push(b.step(&load, &mut mb).unwrap().response);
    }
    let (state, mat_state) = (b.state.clone(), mb.clone());
    drop(b);
    let mut c = Solver::from_state(state, NewtonSettings::default()).unwrap();
    let mut mc = mat_state;
    for _ in 0..2 {
        rb.push(c.step(&load, &mut mc).unwrap().response);
    }
    assert_eq!(ra, rb);
    assert_eq!(a.state, c.state);
    assert_eq!(ma.committed_stress(), mc.committed_stress());
}

#[test]
fn bench_reports_all_parts() {
    let r = fem::bench::bench_newton_iteration(4, 4, 3);
    assert_eq!(r.dofs, 2 * (9 * 5 + 5 * 4));
    assert!(r.total_ms > 0.0 && r.total_ms.is_finite());
    assert!(
        (r.assemble_ms + r.factorise_ms + r.solve_ms - r.total_ms).abs() <= 0.5 * r.total_ms + 1e-3
    );
}
