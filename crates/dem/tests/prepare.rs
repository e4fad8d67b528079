//! The preparation recipe (issue 3): determinism for a seed, no rattlers,
//! particle removal that keeps the contact state, porosity of lattices.

use dem::contacts::PairState;
use dem::homogenize;
use dem::packing::encode_pack;
use dem::prepare::{CellType, Recipe, prepare, random_cloud};
use dem::{Material, Particles, PeriodicCell, Rve, Stepper};

/// A small type-A-like recipe (150 disks, 2 placeholders) at 2 MPa.
fn small(seed: u64) -> Recipe {
    let mut r = Recipe::new(CellType::A, 2e6, seed);
    r.particles = 150;
    r.large_fraction = 0.015;
    r
}

#[test]
fn preparation_is_deterministic_and_rattler_free() {
    let mut log = Vec::new();
    let (a, rep) = prepare(&small(7), &mut |m| log.push(m.to_string())).expect("prepare");
    let (b, _) = prepare(&small(7), &mut |_| {}).expect("prepare");
    assert_eq!(encode_pack(&a), encode_pack(&b), "same seed, same cell");
    let (c, _) = prepare(&small(8), &mut |_| {}).expect("prepare");
    assert_ne!(a.parts.pos, c.parts.pos, "another seed, another cell");
    let s = homogenize::summary(&a);
    assert_eq!(s.rattlers, 0, "no rattlers remain");
    assert!(
        homogenize::contacts_per_particle(&a)
            .iter()
            .all(|&c| c >= 2)
    );
    assert_eq!(rep.large_removed, 2);
    assert!(
        a.parts.radius.iter().all(|&r| r < 0.0061),
        "placeholders removed"
    );
    assert_eq!(s.particles, 150 - 2 - rep.rattlers_removed);
    // Cemented after the final compression: every contact is a bond.
    assert_eq!(s.bonds, s.contacts);
    assert_eq!(a.breaks.total(), 0);
    // At the target pressure, in equilibrium.
    for v in [s.stress[0][0], s.stress[1][1]] {
        assert!((v - 2e6).abs() < 2e-3 * 2e6, "stress {v}");
    }
    assert!(s.unbalanced < 2e-3, "unbalanced {}", s.unbalanced);
    assert_eq!(a.material.friction_angle, 30.0, "friction restored");
    assert_eq!(log.len(), 4);
}

/// `Recipe::calibrated` changes only its named knobs (`cases/README.md`,
/// "Calibrated cells"), and the original recipes keep the defaults the
/// shipped cells were made with.
#[test]
fn calibrated_recipes_change_only_their_knobs() {
    let (p, seed) = (10e6, 4);
    let mut a = Recipe::new(CellType::A, p, seed);
    a.servo.relax_shear = true;
    a.compaction_friction = 22.5;
    assert_eq!(Recipe::calibrated(CellType::A, p, seed), a);
    let mut b = Recipe::new(CellType::B, p, seed);
    b.servo.relax_shear = true;
    b.compaction_friction = 32.5;
    b.large_fraction = 0.0;
    assert_eq!(Recipe::calibrated(CellType::B, p, seed), b);
    let b = Recipe::new(CellType::B, p, seed);
    assert_eq!(
        (b.compaction_friction, b.large_fraction, b.servo.relax_shear),
        (27.5, 0.0025, false)
    );
    let a = Recipe::new(CellType::A, p, seed);
    assert_eq!(
        (a.compaction_friction, a.large_fraction, a.servo.relax_shear),
        (25.0, 0.02, false)
    );
}

/// A small calibrated type-B cell: no placeholder to remove, σ_xy relaxed.
#[test]
fn calibrated_type_b_has_no_placeholders_and_no_shear_stress() {
    let mut r = Recipe::calibrated(CellType::B, 2e6, 7);
    r.particles = 150;
    let (rve, rep) = prepare(&r, &mut |_| {}).expect("prepare");
    assert_eq!(rep.large_removed, 0);
    let s = homogenize::summary(&rve);
    assert_eq!(s.particles, 150 - rep.rattlers_removed);
    assert!(
        s.stress[0][1].abs() < 2e-3 * 2e6,
        "σ_xy = {} Pa",
        s.stress[0][1]
    );
    assert_eq!(s.bonds, s.contacts);
    assert_eq!(rve.material.friction_angle, 30.0, "friction restored");
}

#[test]
fn bad_recipes_are_refused() {
    let mut r = small(1);
    r.pressure = -1.0;
    let e = prepare(&r, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("pressure"), "{e}");
    let mut r = small(1);
    r.initial_solid_fraction = 0.9;
    assert!(prepare(&r, &mut |_| {}).is_err());
}

#[test]
fn unreachable_pressure_reports_the_state_reached() {
    // A budget far too small: the servo stops with the closest state, no hang.
    let mut r = small(3);
    r.servo.max_steps = 2000;
    let e = prepare(&r, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("did not converge within"), "{e}");
    assert!(e.contains("closest state reached"), "{e}");
    assert!(e.contains("porosity"), "{e}");
}

#[test]
fn removing_disks_keeps_contact_state() {
    let r = small(5);
    let mut rve = random_cloud(&r).unwrap();
    let mut st = Stepper::new();
    dem::control::isotropic(&mut rve, &mut st, 1e6, r.servo).unwrap();
    rve.cement();
    let before = rve.clone();
    let n = rve.len();
    let keep: Vec<bool> = (0..n).map(|i| i % 7 != 3).collect();
    let map = rve.remove_particles(&keep);
    assert_eq!(rve.len(), keep.iter().filter(|k| **k).count());
    // Every pair between kept disks survives with its state, under new indices.
    let mut expected = 0;
    for p in before.pairs.active() {
        let (i, j) = (before.pairs.i[p] as usize, before.pairs.j[p] as usize);
        if keep[i] && keep[j] {
            expected += 1;
            let q = rve
                .pairs
                .find(map[i], map[j], before.pairs.k[p])
                .expect("pair kept");
            assert_eq!(rve.pairs.state[q], before.pairs.state[p]);
            assert_eq!(rve.pairs.fs[q], before.pairs.fs[p]);
            assert_eq!(rve.pairs.an[q], before.pairs.an[p]);
            assert_eq!(rve.parts.pos[map[i] as usize], before.parts.pos[i]);
        }
    }
    assert_eq!(rve.pairs.active().count(), expected);
    assert_eq!(rve.pairs.count(PairState::Bonded), expected);
    // The cell still steps (neighbour list rebuilt) and keeps its bonds.
    st.run(&mut rve, 10);
    assert!(rve.pairs.count(PairState::Bonded) >= expected - rve.breaks.total() as usize);
    rve.check_consistency().unwrap();
    // Rattler removal leaves none.
    rve.remove_rattlers();
    assert!(
        homogenize::contacts_per_particle(&rve)
            .iter()
            .all(|&c| c >= 2)
    );
}

fn lattice(pos: Vec<[f64; 2]>, r: f64, lx: f64, ly: f64) -> Rve {
    let m = Material::default();
    let n = pos.len();
    let parts = Particles::new(pos, vec![r; n], m.density, m.thickness);
    Rve::new(
        PeriodicCell::rectangle(lx, ly),
        parts,
        m,
        Default::default(),
    )
}

#[test]
fn porosity_of_known_lattices() {
    // Square lattice of touching disks: 1 − π/4.
    let r = 0.005;
    let mut pos = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            pos.push([(2 * i + 1) as f64 * r, (2 * j + 1) as f64 * r]);
        }
    }
    let mut sq = lattice(pos, r, 8.0 * r, 8.0 * r);
    let phi = homogenize::porosity(&sq);
    assert!(
        (phi - (1.0 - std::f64::consts::PI / 4.0)).abs() < 1e-12,
        "{phi}"
    );
    // Touching disks: detected, four contacts each, no rattlers (δ = 0 exactly
    // is not a contact, so squeeze the lattice slightly).
    sq.cell.h *= 0.999;
    for x in &mut sq.parts.pos {
        x[0] *= 0.999;
        x[1] *= 0.999;
    }
    sq.detect_contacts();
    assert!(
        homogenize::contacts_per_particle(&sq)
            .iter()
            .all(|&c| c == 4)
    );
    // Hexagonal lattice: 1 − π/(2√3).
    let (a, h) = (2.0 * r, 3f64.sqrt() * r);
    let mut pos = Vec::new();
    for j in 0..4 {
        for i in 0..4 {
            let x = i as f64 * a + if j % 2 == 1 { r } else { 0.0 };
            pos.push([x + r, j as f64 * h + r]);
        }
    }
    let hex = lattice(pos, r, 4.0 * a, 4.0 * h);
    let phi = homogenize::porosity(&hex);
    let exact = 1.0 - std::f64::consts::PI / (2.0 * 3f64.sqrt());
    assert!((phi - exact).abs() < 1e-12, "{phi} vs {exact}");
}
