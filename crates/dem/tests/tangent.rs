//! The contact-stiffness tangent against an affine finite difference of the
//! stress (`docs/model.md`, "Cell tangents") on the bonded YADE reference cell (691 disks, 1155
//! bonds, 10 MPa): for several directions G of ∇Δu, move every disk with the
//! cell by ±h G (`affine_move`, no DEM step), and compare the central
//! difference of the tension-positive stress −σ with D : G.
//!
//! D leaves out the geometric terms (change of the area, of the branch
//! vectors and of the normals under the prestress), which are O(σ/D) ≈
//! 1.4e7 Pa / 4.8e9 Pa ≈ 3e-3 relative; the measured gaps (printed) are
//! 0.34 % (volumetric) to 0.56 % (xy, yx, shear), so 1 % is a physics
//! tolerance that a wrong stiffness term (e.g. dropping k_t: tens of % on
//! shear) or a wrong symmetrisation cannot meet. The second test adds the
//! geometric term computed here and closes the gap to < 1e-9.

mod common;

use common::{contract, load_reference};
use dem::homogenize;
use dem::{Rve, Stepper};
use nalgebra::Matrix2;

fn moved(rve: &Rve, g: &Matrix2<f64>) -> Rve {
    let mut c = rve.clone();
    c.affine_move(g, &mut Stepper::new());
    // h = 1e-7 changes overlaps by ~1e-9 m (δ ~ 1e-5 m): no contact may
    // appear, open or break, or the difference is not of one smooth branch.
    assert_eq!(c.pairs.state, rve.pairs.state);
    assert_eq!(c.breaks, rve.breaks);
    c
}

#[test]
fn tangent_matches_affine_finite_difference() {
    let rve = load_reference();
    let d = homogenize::tangent(&rve);
    let sigma = homogenize::stress(&rve);
    let d_norm = d.norm();
    eprintln!(
        "|σ| = {:.3e} Pa, |D| = {:.3e} Pa, |σ|/|D| = {:.2e}",
        sigma.norm(),
        d_norm,
        sigma.norm() / d_norm
    );
    let h = 1e-7;
    let directions = [
        ("xx", Matrix2::new(1.0, 0.0, 0.0, 0.0)),
        ("yy", Matrix2::new(0.0, 0.0, 0.0, 1.0)),
        ("xy", Matrix2::new(0.0, 1.0, 0.0, 0.0)),
        ("yx", Matrix2::new(0.0, 0.0, 1.0, 0.0)),
        ("shear", Matrix2::new(0.0, 1.0, 1.0, 0.0)),
        ("mixed", Matrix2::new(0.3, -0.7, 0.5, -1.0)),
        ("volumetric", Matrix2::new(1.0, 0.0, 0.0, 1.0)),
    ];
    let mut worst: f64 = 0.0;
    for (name, g) in directions {
        let plus = moved(&rve, &(h * g));
        let minus = moved(&rve, &(-h * g));
        // Tension-positive stress: −(compression-positive).
        let fd = -(homogenize::stress(&plus) - homogenize::stress(&minus)) / (2.0 * h);
        let lin = contract(&d, &g);
        let gap = (fd - lin).norm() / lin.norm();
        worst = worst.max(gap);
        eprintln!(
            "direction {name}: |FD − D:G| / |D:G| = {:.3} %",
            100.0 * gap
        );
        assert!(gap < 1e-2, "direction {name}: FD\n{fd}\nvs D:G\n{lin}");
    }
    eprintln!("worst tangent gap {:.3} %", 100.0 * worst);
    // The gap is the geometric term, not noise: it is of the order of σ/D,
    // never far below it (a tangent fitted to the FD would be suspicious too).
    assert!(worst > 0.1 * sigma.norm() / d_norm);
}

#[test]
fn remainder_is_the_geometric_term() {
    // D : G plus the geometric term reproduces the central difference up to
    // O(h²) and round-off (stresses of 1e7 Pa differenced over ~500 Pa):
    // measured 2e-10–6e-10 of D:G. The 1e-7 tolerance is a regression
    // tolerance, 5e4 times below the 0.3–0.6 % the geometric term accounts
    // for, so the tangent's stiffness terms are verified to ~1e-7.
    let rve = load_reference();
    let d = homogenize::tangent(&rve);
    let h = 1e-7;
    for g in [
        Matrix2::new(1.0, 0.0, 0.0, 0.0),
        Matrix2::new(0.0, 1.0, 0.0, 0.0),
        Matrix2::new(0.0, 0.0, 1.0, 0.0),
        Matrix2::new(0.3, -0.7, 0.5, -1.0),
    ] {
        let p = moved(&rve, &(h * g));
        let m = moved(&rve, &(-h * g));
        let fd = -(homogenize::stress(&p) - homogenize::stress(&m)) / (2.0 * h);
        let lin = contract(&d, &g);
        let full = lin + homogenize::geometric_term(&rve, &g);
        let gap = (fd - full).norm() / lin.norm();
        eprintln!("G = {g:?}: |FD − (D:G + geometric)| / |D:G| = {gap:.2e}");
        assert!(gap < 1e-7, "{gap}");
    }
}

#[test]
fn finite_difference_is_converged_in_h() {
    // The central difference of a smooth response: halving h changes it by
    // O(h²) and round-off only (measured 1.1e-9), far below the 1 % above.
    let rve = load_reference();
    let g = Matrix2::new(0.3, -0.7, 0.5, -1.0);
    let fd = |h: f64| {
        let p = moved(&rve, &(h * g));
        let m = moved(&rve, &(-h * g));
        -(homogenize::stress(&p) - homogenize::stress(&m)) / (2.0 * h)
    };
    let (a, b) = (fd(1e-7), fd(5e-8));
    let change = (a - b).norm() / a.norm();
    eprintln!("FD change h → h/2: {change:.2e}");
    assert!(change < 1e-4, "{change}");
}
