//! A square lattice of equal disks (radius r, spacing a = 2r − δ0, N × N in
//! a periodic cell of side N a): every disk touches its four neighbours,
//! two contacts per disk, all with F_n = k_n δ0, k_n = E_c r. Its stress is
//! σ_xx = σ_yy = k_n δ0 a / (a² t) (one horizontal and one vertical contact
//! per unit cell of area a²), σ_xy = 0, and its contact tangent is
//! D_xxxx = D_yyyy = k_n/t, D_xyxy = D_xyyx = D_yxxy = D_yxyx = k_t/(2t),
//! everything else 0.
//!
//! Then the lattice is moved affinely by a small ∇Δu = G (`affine_move`, no
//! dynamics). Both families stay uniform, so the new stress has a closed
//! form: with l' = (I + G) l, δ' = 2r − |l'|, F_n = k_n δ', and the shear
//! increment of the force pass Δu_t = t'·(G l') − 2 (r − δ'/2) ½(G_yx − G_xy)
//! (relative displacement G l' across the contact minus the affine spin at
//! both arms), F_s = −k_t Δu_t: σ = (N²/(A' t)) Σ_families sym(f ⊗ l').
//! To first order F_s = ∓k_t a ε_xy and Δσ (tension positive) = D : G.

mod common;

use common::{cell_of, contract, undamped};
use dem::homogenize;
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::{Matrix2, Matrix4, Vector2};

const N: usize = 6;
const R: f64 = 5e-3;
const D0: f64 = 1e-5;
const T: f64 = 0.1;

fn spacing() -> f64 {
    2.0 * R - D0
}

fn lattice(bonded: bool) -> Rve {
    let a = spacing();
    let mut pos = Vec::new();
    for j in 0..N {
        for i in 0..N {
            pos.push([(i as f64 + 0.5) * a, (j as f64 + 0.5) * a]);
        }
    }
    let side = N as f64 * a;
    let mut rve = cell_of(
        Matrix2::new(side, 0.0, 0.0, side),
        pos,
        vec![R; N * N],
        Material::default(),
        undamped(1e-7),
    );
    if bonded {
        rve.cement();
    } else {
        rve.detect_contacts();
    }
    rve
}

fn kn() -> f64 {
    88e9 * R
}

/// Closed-form force (f_n, f_s) and f ⊗ l' of one contact of the family with
/// undeformed branch `l0` after the affine move G (None if a frictional
/// contact opens).
fn family(g: &Matrix2<f64>, l0: Vector2<f64>, bonded: bool) -> Option<(f64, f64, Matrix2<f64>)> {
    let l = (Matrix2::identity() + g) * l0;
    let d = l.norm();
    let n = l / d;
    let t = Vector2::new(-n[1], n[0]);
    let delta = 2.0 * R - d;
    if !bonded && delta <= 0.0 {
        return None;
    }
    let f_n = kn() * delta;
    let arm = R - 0.5 * delta;
    let spin = 0.5 * (g[(1, 0)] - g[(0, 1)]);
    let dut = t.dot(&(g * l)) - 2.0 * arm * spin;
    let f_s = -0.8 * kn() * dut;
    assert!(
        f_s.abs() < f_n.abs() * 30f64.to_radians().tan(),
        "no sliding"
    );
    Some((f_n, f_s, (f_n * n + f_s * t) * l.transpose()))
}

/// Closed-form stress (compression positive) after the move G.
fn closed_form_stress(g: &Matrix2<f64>, bonded: bool) -> Matrix2<f64> {
    let a = spacing();
    let mut m = Matrix2::zeros();
    for l0 in [Vector2::new(a, 0.0), Vector2::new(0.0, a)] {
        if let Some((_, _, fl)) = family(g, l0, bonded) {
            m += fl;
        }
    }
    let area = (Matrix2::identity() + g).determinant() * (N as f64 * a).powi(2);
    let s = (N * N) as f64 * m / (area * T);
    0.5 * (s + s.transpose())
}

#[test]
fn lattice_stress_and_tangent_are_analytic() {
    let rve = lattice(false);
    assert_eq!(rve.pairs.active().count(), 2 * N * N);
    for p in rve.pairs.active() {
        // Lattice positions (i + ½) a and the image shift N a are rounded to
        // ~1e-17 m: 1e-12 relative on δ0 = 1e-5 m.
        assert!((rve.pairs.fn_[p] - kn() * D0).abs() < 1e-10 * kn() * D0);
    }
    let a = spacing();
    let sigma = kn() * D0 * a / (a * a * T);
    let s = homogenize::stress(&rve);
    let want = Matrix2::new(sigma, 0.0, 0.0, sigma);
    assert!(
        (s - want).norm() < 1e-10 * sigma,
        "stress {s} vs σ = k_n δ0 a/(a² t) = {sigma}"
    );
    let d = homogenize::tangent(&rve);
    let (dn, ds) = (kn() / T, 0.8 * kn() / T / 2.0);
    let mut want = Matrix4::zeros();
    want[(0, 0)] = dn;
    want[(3, 3)] = dn;
    for (i, j) in [(1, 1), (1, 2), (2, 1), (2, 2)] {
        want[(i, j)] = ds;
    }
    // Branch lengths equal a to 1e-15: regression tolerance.
    assert!(
        (d - want).norm() < 1e-12 * dn,
        "tangent\n{d}\nvs analytic\n{want}"
    );
}

#[test]
fn lattice_affine_move_matches_closed_form() {
    let g = Matrix2::new(2e-5, 3e-5, -1e-5, -4e-5);
    let mut rve = lattice(false);
    let s0 = homogenize::stress(&rve);
    let d = homogenize::tangent(&rve);
    rve.affine_move(&g, &mut Stepper::new());
    assert_eq!(rve.pairs.active().count(), 2 * N * N);
    let a = spacing();
    let (fnh, fsh, _) = family(&g, Vector2::new(a, 0.0), false).unwrap();
    let (fnv, fsv, _) = family(&g, Vector2::new(0.0, a), false).unwrap();
    // First order: F_s = −k_t a ε_xy on horizontal, +k_t a ε_xy on vertical
    // contacts; the closed form differs at O(|G|) ≈ 1e-4 relative.
    let exy = 0.5 * (g[(0, 1)] + g[(1, 0)]);
    let kt = 0.8 * kn();
    assert!((fsh + kt * a * exy).abs() < 1e-3 * kt * a * exy.abs());
    assert!((fsv - kt * a * exy).abs() < 1e-3 * kt * a * exy.abs());
    for p in rve.pairs.active() {
        let (l, _) = rve.geometry(p);
        let (f_n, f_s) = if l[0].abs() > l[1].abs() {
            (fnh, fsh)
        } else {
            (fnv, fsv)
        };
        // Positions moved by (I + G) carry ~1e-17 m round-off: 1e-12 on δ',
        // and the shear increment is a difference of two ~1e-7 m terms.
        assert!((rve.pairs.fn_[p] - f_n).abs() < 1e-9 * f_n, "F_n");
        assert!((rve.pairs.fs[p] - f_s).abs() < 1e-9 * f_s.abs(), "F_s");
    }
    let s = homogenize::stress(&rve);
    let want = closed_form_stress(&g, false);
    assert!(
        (s - want).norm() < 1e-9 * want.norm(),
        "stress {s} vs closed form {want}"
    );
    // First order: −Δσ = D : G; the rest is the geometric term (change of
    // area, of branch and of normal at the prestress), O(σ0 |G|), i.e.
    // δ0/a = 1e-3 relative to D:G here.
    let ds = -(s - s0);
    let lin = contract(&d, &g);
    let gap = (ds - lin).norm() / lin.norm();
    eprintln!("lattice: |Δσ − D:G| / |D:G| = {gap:.2e}");
    assert!(gap < 1e-2, "first-order gap {gap}");
    // D:G itself is k_n/t G_xx, k_n/t G_yy and k_t/t ε_xy.
    let analytic = Matrix2::new(
        kn() / T * g[(0, 0)],
        kt / T * exy,
        kt / T * exy,
        kn() / T * g[(1, 1)],
    );
    assert!((lin - analytic).norm() < 1e-12 * analytic.norm());
}

#[test]
fn stretched_lattice_bonds_carry_tension_frictional_contacts_open() {
    // Stretching x by 2e-3 opens the horizontal contacts by a·2e-3 = 2 δ0:
    // bonded, they carry F_n = −k_n δ0 (well below a_n); frictional, they are
    // removed and σ_xx drops to zero. The vertical contacts are untouched.
    let g = Matrix2::new(2e-3, 0.0, 0.0, 0.0);
    for bonded in [true, false] {
        let mut rve = lattice(bonded);
        rve.affine_move(&g, &mut Stepper::new());
        let s = homogenize::stress(&rve);
        let want = closed_form_stress(&g, bonded);
        assert!(
            (s - want).norm() < 1e-9 * want.norm(),
            "bonded {bonded}: stress {s} vs closed form {want}"
        );
        let horizontal = rve
            .pairs
            .active()
            .filter(|&p| {
                let (l, _) = rve.geometry(p);
                l[0].abs() > l[1].abs()
            })
            .count();
        assert_eq!(rve.breaks.total(), 0);
        if bonded {
            assert_eq!(rve.pairs.count(PairState::Bonded), 2 * N * N);
            assert!(s[(0, 0)] < 0.0, "tension: σ_xx (compression +) {s}");
            assert_eq!(horizontal, N * N);
        } else {
            assert_eq!(horizontal, 0);
            assert_eq!(s[(0, 0)], 0.0);
        }
        assert!(s[(1, 1)] > 0.0);
    }
}
