//! A rigid rotation of the cell only rotates the stress and loads no contact
//! (`docs/model.md`, "Periodic cell and its kinematics": every disk turns
//! with the affine spin ½(L_yx − L_xy), and the relative velocity includes
//! L·l). Checked on the bonded YADE
//! reference cell (1155 bonds at 10 MPa) two ways:
//!
//! 1. `affine_move` by an exact finite rotation (I + G = R(0.1 rad)), no
//!    dynamics: every F_n and F_s unchanged, σ → R σ Rᵀ, to round-off.
//! 2. `apply_increment` of ∇Δu = [[0, −θ], [θ, 0]], θ = 1e-3, over 1000
//!    undamped steps, against a control run of the same 1000 steps with
//!    L = 0 (the imported cell is balanced only to 1e-4, so both relax a
//!    little; the comparison isolates the rotation).

mod common;

use common::{load_reference, rotation};
use dem::homogenize;
use dem::{Rve, Stepper};
use nalgebra::Matrix2;

fn mean_abs_fn(rve: &Rve) -> f64 {
    let (s, n) = rve.pairs.active().fold((0.0, 0usize), |(s, n), p| {
        (s + rve.pairs.fn_[p].abs(), n + 1)
    });
    s / n as f64
}

/// Largest difference of F_n and of F_s between two cells with the same
/// pairs, over the mean |F_n|.
fn force_gap(a: &Rve, b: &Rve) -> (f64, f64) {
    assert_eq!(a.pairs.state, b.pairs.state, "same contacts");
    assert_eq!(a.pairs.i, b.pairs.i);
    assert_eq!(a.pairs.j, b.pairs.j);
    let scale = mean_abs_fn(a);
    let mut g = (0.0f64, 0.0f64);
    for p in a.pairs.active() {
        g.0 = g.0.max((a.pairs.fn_[p] - b.pairs.fn_[p]).abs() / scale);
        g.1 = g.1.max((a.pairs.fs[p] - b.pairs.fs[p]).abs() / scale);
    }
    g
}

#[test]
fn finite_rigid_rotation_by_affine_move_loads_no_contact() {
    let rve = load_reference();
    let theta = 0.1;
    let r = rotation(theta);
    let mut rotated = rve.clone();
    rotated.affine_move(&(r - Matrix2::identity()), &mut Stepper::new());
    let (gn, gs) = force_gap(&rve, &rotated);
    let s0 = homogenize::stress(&rve);
    let s1 = homogenize::stress(&rotated);
    let gsig = (s1 - r * s0 * r.transpose()).norm() / s0.norm();
    eprintln!("affine rotation 0.1 rad: ΔF_n {gn:.1e}, ΔF_s {gs:.1e}, Δσ {gsig:.1e}");
    // Rotated positions (~0.3 m) carry ~1e-16 m round-off: ~1e-11 on the
    // overlaps (1e-5 m); the shear increment t'·(G l') − |l'| sin θ is a
    // difference of two ~1e-3 m terms (1e-19 m round-off). Measured: ΔF_n
    // 1.6e-12, ΔF_s 1.1e-14, σ 7e-15 (regression tolerance). A missing spin
    // term would load each contact by k_t |l| sin θ ≈ 3e5 N.
    assert!(gn < 1e-9 && gs < 1e-9, "ΔF_n {gn:e}, ΔF_s {gs:e}");
    assert!(gsig < 1e-9, "σ ≠ R σ Rᵀ: {gsig:e}");
    assert!(
        (homogenize::tangent(&rotated).trace() - homogenize::tangent(&rve).trace()).abs()
            < 1e-9 * homogenize::tangent(&rve).trace()
    );
}

#[test]
fn rotation_increment_only_rotates_the_stress() {
    let mut base = load_reference();
    let mut dem = base.dem;
    dem.damping = 0.0;
    // 1e6 steps per unit strain: θ = 1e-3 over n = 1000 steps.
    dem.steps_per_strain = 1e6;
    base.set_material(base.material, dem);
    let theta = 1e-3;
    let grad_du = Matrix2::new(0.0, -theta, theta, 0.0);

    let mut rotated = base.clone();
    let n = Stepper::new().apply_increment(&mut rotated, &grad_du);
    assert_eq!(n, 1000);
    let mut control = base.clone();
    Stepper::new().run(&mut control, n);
    assert_eq!(rotated.breaks.total(), 0);

    // The cell's rotation: (I + W dt)^n H0 is R(θ') H0 up to an isotropic
    // stretch of θ²/(2n) = 5e-10, θ' = n atan(θ/n) = θ (1 − 3e-13).
    let f = rotated.cell.h * base.cell.h.try_inverse().unwrap();
    let angle = (f[(1, 0)] - f[(0, 1)]).atan2(f[(0, 0)] + f[(1, 1)]);
    assert!((angle - theta).abs() < 1e-9 * theta, "cell angle {angle}");
    let stretch = f.determinant().sqrt() - 1.0;
    assert!(stretch.abs() < 1e-9, "stretch {stretch:e}");

    let (gn, gs) = force_gap(&control, &rotated);
    let r = rotation(angle);
    let sc = homogenize::stress(&control);
    let gsig = (homogenize::stress(&rotated) - r * sc * r.transpose()).norm() / sc.norm();
    let drot = homogenize::mean_rotation(&rotated) - homogenize::mean_rotation(&control);
    eprintln!(
        "rotation θ = 1e-3 in {n} steps vs control: ΔF_n {gn:.1e}, ΔF_s {gs:.1e} (of mean |F_n|), \
         |σ − RσRᵀ|/|σ| {gsig:.1e}, Δθ̄ − θ = {:.1e}",
        drot - theta
    );
    // What separates the runs: the stretch above (k_n |l| 5e-10 ≈ 2e-3 N
    // against a mean |F_n| of ~1e4 N) and the relaxation velocities, which
    // are not turned with the frame (O(θ) of a ~1e-9 m relaxation). Both
    // ≲ 1e-7 (measured ΔF_n 2.4e-7, ΔF_s 8.6e-8, σ 4.2e-8); 1e-6 is the
    // tolerance of the brief. A missing affine spin
    // would change F_s by k_t |l| θ ≈ 3e3 N (~0.3 of mean |F_n|); a missing
    // L·l in the relative velocity likewise.
    assert!(gn < 1e-6, "normal forces changed by {gn:e} of mean |F_n|");
    assert!(gs < 1e-6, "shear forces changed by {gs:e} of mean |F_n|");
    // Stress: the brief's 1e-4 is loose; the forces above bound it to ~1e-7.
    assert!(gsig < 1e-4, "σ ≠ R σ Rᵀ: {gsig:e}");
    // The disks turn with the cell: θ̄ grows by θ (total rotation).
    assert!((drot - theta).abs() < 1e-6 * theta, "mean rotation {drot}");
}
