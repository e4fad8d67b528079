//! Bad input gives typed errors whose messages name the element, node or
//! Gauss point — never a panic.

mod common;

use common::{Poisoned, Void};
use fem::{
    Biaxial, Dirichlet, LinearElastic, LoadStep, Mesh, MeshError, NewtonError, NewtonSettings,
    RigidMode, Solver,
};

fn elastic(mesh: &Mesh) -> LinearElastic {
    LinearElastic::new(mesh.n_gauss_points(), 1e9, 0.25)
}

fn biaxial(mesh: &Mesh) -> LoadStep {
    LoadStep::biaxial(mesh, &Biaxial::from_strain_increment(mesh, 1e6, 1e-3))
}

#[test]
fn bad_mesh_sizes() {
    assert!(matches!(
        Mesh::rectangle(0.0, 1.0, 2, 2),
        Err(MeshError::InvalidSize { .. })
    ));
    assert!(matches!(
        Mesh::rectangle(1.0, f64::NAN, 2, 2),
        Err(MeshError::InvalidSize { .. })
    ));
    assert!(matches!(
        Mesh::rectangle(1.0, 1.0, 0, 2),
        Err(MeshError::InvalidSize { .. })
    ));
    let mut m = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
    assert!(matches!(
        m.set_node(10_000, [0.0, 0.0]),
        Err(MeshError::NoSuchNode { node: 10_000, .. })
    ));
    assert!(matches!(
        m.set_node(3, [f64::INFINITY, 0.0]),
        Err(MeshError::NonFiniteCoordinate { node: 3, .. })
    ));
}

#[test]
fn inverted_element_is_named() {
    let mut mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
    // Element 3 (top right): swap its two top corners' roles by pushing
    // its corner 2 (the top-right corner of the mesh) to the left of corner 3.
    let e = mesh.element_index(1, 1);
    let c2 = mesh.elements()[e][2];
    mesh.set_node(c2, [0.2, 1.0]).unwrap();
    let err = Solver::new(mesh, NewtonSettings::default())
        .err()
        .expect("must fail");
    let msg = err.to_string();
    println!("{msg}");
    assert!(
        matches!(
            err,
            NewtonError::Mesh(MeshError::BadElement { element: 3, .. })
        ),
        "{err:?}"
    );
    assert!(msg.contains("element 3"), "{msg}");
}

#[test]
fn degenerate_element_is_named() {
    let mut mesh = Mesh::rectangle(1.0, 1.0, 2, 1).unwrap();
    // Collapse element 1 onto a line: its top corners and top mid-side
    // node onto its bottom edge.
    let el = mesh.elements()[1];
    for (top, bottom) in [(3, 0), (2, 1), (6, 4), (7, 0), (5, 1)] {
        let x = mesh.coordinates()[el[bottom]];
        mesh.set_node(el[top], x).unwrap();
    }
    let err = Solver::new(mesh, NewtonSettings::default())
        .err()
        .expect("must fail");
    println!("{err}");
    assert!(
        matches!(
            err,
            NewtonError::Mesh(MeshError::BadElement {
                element: 1,
                kind: "degenerate",
                ..
            })
        ),
        "{err:?}"
    );
}

#[test]
fn unconstrained_systems_are_reported_not_solved() {
    let mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
    let mut s = Solver::new(mesh.clone(), NewtonSettings::default()).unwrap();
    let mut m = elastic(&mesh);
    // Pressure all round, nothing prescribed.
    let mut load = LoadStep::hydrostatic(
        &mesh,
        &fem::Hydrostatic {
            pressure_start: 0.0,
            pressure_end: 1e5,
        },
    );
    load.dirichlet.clear();
    let err = s.step(&load, &mut m).unwrap_err();
    println!("{err}");
    assert_eq!(err, NewtonError::Unconstrained(RigidMode::TranslationX));
    // Only y fixed on the bottom: x translation free.
    load.dirichlet = mesh
        .boundary()
        .bottom
        .nodes
        .iter()
        .map(|&node| Dirichlet {
            node,
            component: 1,
            increment: 0.0,
        })
        .collect();
    assert_eq!(
        s.step(&load, &mut m).unwrap_err(),
        NewtonError::Unconstrained(RigidMode::TranslationX)
    );
    // One node pinned in x and y: rotation free.
    let pin = mesh.boundary().bottom_centre;
    load.dirichlet = vec![
        Dirichlet {
            node: pin,
            component: 0,
            increment: 0.0,
        },
        Dirichlet {
            node: pin,
            component: 1,
            increment: 0.0,
        },
    ];
    let err = s.step(&load, &mut m).unwrap_err();
    println!("{err}");
    assert_eq!(err, NewtonError::Unconstrained(RigidMode::Rotation));
    assert!(err.to_string().contains("rotation"));
    // Nothing was committed by the failed attempts.
    assert_eq!(s.state.step, 0);
}

#[test]
fn zero_stiffness_material_names_a_dof() {
    let mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
    let mut s = Solver::new(mesh.clone(), NewtonSettings::default()).unwrap();
    let mut m = Void(mesh.n_gauss_points());
    let err = s.step(&biaxial(&mesh), &mut m).unwrap_err();
    println!("{err}");
    assert!(matches!(err, NewtonError::SingularDof { .. }), "{err:?}");
    assert!(err.to_string().contains("node"));
}

#[test]
fn non_finite_stress_and_tangent_are_caught_with_their_gauss_point() {
    let mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
    for (in_tangent, what) in [(false, "stress"), (true, "tangent")] {
        let mut s = Solver::new(mesh.clone(), NewtonSettings::default()).unwrap();
        let mut m = Poisoned {
            inner: elastic(&mesh),
            at: 7,
            in_tangent,
        };
        let err = s.step(&biaxial(&mesh), &mut m).unwrap_err();
        println!("{err}");
        assert_eq!(
            err,
            NewtonError::NonFiniteMaterial {
                gauss_point: 7,
                element: 1,
                local: 3,
                what
            }
        );
        assert!(err.to_string().contains("Gauss point 7"));
        assert!(s.state.displacement.iter().all(|u| *u == 0.0));
    }
}

#[test]
fn batch_size_and_load_errors() {
    let mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
    let mut s = Solver::new(mesh.clone(), NewtonSettings::default()).unwrap();
    let mut m = LinearElastic::new(3, 1e9, 0.25);
    let err = s.step(&biaxial(&mesh), &mut m).unwrap_err();
    println!("{err}");
    assert!(matches!(
        err,
        NewtonError::Material(fem::MaterialError::BatchSize {
            expected: 16,
            got: 3
        })
    ));
    let mut m = elastic(&mesh);
    let mut load = biaxial(&mesh);
    load.dirichlet.push(Dirichlet {
        node: 9999,
        component: 0,
        increment: 0.0,
    });
    let err = s.step(&load, &mut m).unwrap_err();
    println!("{err}");
    assert!(matches!(err, NewtonError::InvalidLoad { .. }) && err.to_string().contains("9999"));
    let mut load = biaxial(&mesh);
    load.pressures[0].end = f64::NAN;
    assert!(matches!(
        s.step(&load, &mut m),
        Err(NewtonError::InvalidLoad { .. })
    ));
}
