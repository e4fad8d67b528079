//! The cell tangents with parallel bonds (`docs/model.md`, "Parallel
//! bond" and "Cell tangents") against finite differences of the stress, on
//! the reference cell's packing (691 disks, 1155 bonds) imported with the
//! parallel-bond law: every bond then carries its beam, k̄_n A, k̄_s A and
//! the bending stiffness k̄_n I, beside its contact springs.

mod common;

use common::{contract, reference_dir, relax};
use dem::homogenize;
use dem::io::xyr::read_xyr;
use dem::material::{Law, MaterialFile};
use dem::packing::rve_from_xyr;
use dem::tangent::{RelaxedTangent, SlidingRule, TangentCache};
use dem::{Rve, Stepper};
use nalgebra::Matrix2;

/// The reference packing with the parallel bond of
/// `cases/materials/parallel_bond.toml` (strengths raised so that no bond
/// breaks under the small moves here).
fn pb_reference() -> Rve {
    let dir = reference_dir();
    let xyr = read_xyr(&dir.join("packing.xyr")).expect("reference packing");
    let mut mat = MaterialFile::from_toml_str(
        &std::fs::read_to_string(dir.join("material.toml")).expect("reference material.toml"),
    )
    .expect("reference material");
    let m = &mut mat.material;
    m.law = Law::ParallelBond;
    m.bond_radius = 1.0;
    m.bond_modulus = 4e9;
    m.bond_stiffness_ratio = 0.8;
    m.bond_tensile_strength = 1e12;
    m.bond_shear_strength = 1e12;
    rve_from_xyr(&xyr, mat.material, mat.dem, false, "packing.xyr").expect("import")
}

fn moved(rve: &Rve, g: &Matrix2<f64>) -> Rve {
    let mut c = rve.clone();
    c.affine_move(g, &mut Stepper::new());
    assert_eq!(c.pairs.state, rve.pairs.state, "no pair may change state");
    // Nor may a contact part start or stop (δ crossing 0): the stress is
    // then not of one smooth branch.
    for p in rve.pairs.active() {
        assert_eq!(c.geometry(p).1 > 0.0, rve.geometry(p).1 > 0.0, "pair {p}");
    }
    c
}

const DIRS: [[f64; 4]; 5] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.3, -0.7, 0.5, -1.0],
];

/// The affine tangent: D : G plus the geometric term against the central
/// difference of the stress under ±h G (no DEM step). Each bond's force is
/// its increments k̄ A Δu over the move, linear in h up to the turn of the
/// branch (O(h²), cancelled by the central difference). The reference
/// packing has bonded pairs within 1e-10 m of touching, whose contact part
/// switches on or off at δ = 0 (a kink, not of the tangent): h = 1e-9
/// moves a branch of ~1e-2 m by 1e-11 m, so none crosses (checked in
/// `moved`). The remainder is then round-off of 1e7 Pa stresses
/// differenced over ~10 Pa: measured 1e-8 to 6e-8 of D:G; the tolerance
/// 1e-6 is well above that round-off and far below any stiffness term. Teeth: D without the beams (the contact springs
/// alone) misses by tens of per cent.
#[test]
fn affine_tangent_matches_finite_difference() {
    let rve = pb_reference();
    let d = homogenize::tangent(&rve);
    let springs_only = {
        let mut c = rve.clone();
        c.material.law = Law::BondedLinear;
        homogenize::tangent(&c)
    };
    let h = 1e-9;
    let mut worst_springs: f64 = 0.0;
    for g in DIRS {
        let g = Matrix2::new(g[0], g[1], g[2], g[3]);
        let fd = -(homogenize::stress(&moved(&rve, &(h * g)))
            - homogenize::stress(&moved(&rve, &(-h * g))))
            / (2.0 * h);
        let geo = homogenize::geometric_term(&rve, &g);
        let lin = contract(&d, &g);
        let gap = (fd - lin - geo).norm() / lin.norm();
        let gs = (fd - contract(&springs_only, &g) - geo).norm() / lin.norm();
        worst_springs = worst_springs.max(gs);
        eprintln!(
            "G = {g:?}: gap {gap:.2e} (springs only: {:.1} %)",
            100.0 * gs
        );
        assert!(gap < 1e-6, "{gap}: FD\n{fd}\nvs\n{}", lin + geo);
    }
    assert!(worst_springs > 0.1, "{worst_springs}");
}

/// The relaxed tangent (fluctuations, rotations included, condensed out;
/// the bond's bending stiffness on θ_j − θ_i) against the central
/// difference of the stress under ±h E followed by relaxation with H held
/// (unbalanced ratio < 1e-7, as in `tests/relaxed_tangent.rs`). What is
/// left out is the prestress stiffness of the fluctuations, O(|σ|/|D|):
/// 8.9 % at 10 MPa for the bonded linear law, where |σ|/|D| is twice
/// what the beams leave here (4.1e-3). Measured: 0.8-2.2 % over the
/// directions; the tolerance 4 % is about twice that, far below what
/// the affine tangent misses (over 100 %: the relaxation of the rotations
/// against the bending stiffness), so a bending term dropped or doubled
/// fails it.
#[test]
fn relaxed_tangent_matches_relaxed_finite_difference() {
    let mut base = pb_reference();
    relax(&mut base, 1e-7);
    let d = RelaxedTangent::new()
        .compute(&base, SlidingRule::Free, &mut TangentCache::new())
        .expect("relaxed tangent");
    let da = homogenize::tangent(&base);
    let sigma = homogenize::stress(&base);
    eprintln!("|σ|/|D| = {:.2e}", sigma.norm() / d.norm());
    let h = 1e-5;
    let (mut worst, mut worst_affine): (f64, f64) = (0.0, 0.0);
    for e in [
        Matrix2::new(1.0, 0.0, 0.0, 0.0),
        Matrix2::new(0.0, 0.0, 0.0, 1.0),
        Matrix2::new(0.0, 0.5, 0.5, 0.0),
        Matrix2::new(0.3, -0.2, -0.2, -1.0),
    ] {
        let run = |s: f64| {
            let mut c = base.clone();
            c.affine_move(&(s * h * e), &mut Stepper::new());
            relax(&mut c, 1e-7);
            assert_eq!(c.breaks, base.breaks, "no bond may break");
            homogenize::stress(&c)
        };
        let fd = -(run(1.0) - run(-1.0)) / (2.0 * h);
        let geo = homogenize::geometric_term(&base, &e);
        let g = (fd - contract(&d, &e) - geo).norm() / fd.norm();
        let ga = (fd - contract(&da, &e) - geo).norm() / fd.norm();
        eprintln!(
            "E = {e:?}: relaxed {:.2} %, affine {:.1} %",
            100.0 * g,
            100.0 * ga
        );
        worst = worst.max(g);
        worst_affine = worst_affine.max(ga);
    }
    eprintln!(
        "worst: relaxed {:.2} %, affine {:.1} %",
        100.0 * worst,
        100.0 * worst_affine
    );
    assert!(worst < 0.04, "{worst}");
    assert!(worst_affine > 10.0 * worst, "{worst_affine} vs {worst}");
}
