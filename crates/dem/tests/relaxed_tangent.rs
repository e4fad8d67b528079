//! The relaxed cell tangent (fluctuations condensed out) against answers
//! known in closed form and against the cell's own quasi-static response.
//!
//! - Lattices with one disk per periodic cell: every disk is a centre of
//!   inversion, so the disks cannot translate non-affinely; only a uniform
//!   rotation θ of all disks may relax. A square lattice has none
//!   (relaxed = affine); one diagonal family added makes θ = (E_yy − E_xx)/4
//!   (derived below), and horizontal contacts that slide let the cell shear
//!   for free.
//! - The reference cell (691 disks, all bonded): D : G against the central
//!   difference of the stress under ±G followed by relaxation to equilibrium
//!   with H held.

mod common;

use common::{cell_of, contract, load_reference, relax, undamped};
use dem::homogenize;
use dem::laws::{BondedLinear, ContactLaw, Kinematics, PairForce};
use dem::tangent::{
    ContactStiffness, RelaxedTangent, SlidingRule, TangentCache, contact_stiffness,
};
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::{Matrix2, Matrix4, Vector2};

const N: usize = 4;
const R: f64 = 5e-3;
const D0: f64 = 1e-5;
const T: f64 = 0.1;

fn a() -> f64 {
    2.0 * R - D0
}

/// N × N square lattice of equal disks, every axis contact bonded.
fn square(bonded: bool) -> Rve {
    let a = a();
    let mut pos = Vec::new();
    for j in 0..N {
        for i in 0..N {
            pos.push([(i as f64 + 0.5) * a, (j as f64 + 0.5) * a]);
        }
    }
    let side = N as f64 * a;
    let m = Material {
        thickness: T,
        ..Default::default()
    };
    let mut rve = cell_of(
        Matrix2::new(side, 0.0, 0.0, side),
        pos,
        vec![R; N * N],
        m,
        undamped(1e-7),
    );
    if bonded {
        rve.cement();
    } else {
        rve.detect_contacts();
    }
    rve
}

/// Adds the (1, 1) diagonal bond to every disk (its neighbour up and right):
/// a bonded pair at distance a√2, put in by hand (the disks do not touch).
fn with_diagonals(mut rve: Rve) -> Rve {
    for jy in 0..N {
        for ix in 0..N {
            let d = (jy * N + ix) as u32;
            let (ix2, jy2) = ((ix + 1) % N, (jy + 1) % N);
            let e = (jy2 * N + ix2) as u32;
            let k = [(ix + 1 == N) as i32, (jy + 1 == N) as i32];
            let (i, j, k) = dem::contacts::canonical(d, e, k);
            let p = rve.insert_pair(i, j, k);
            rve.pairs.state[p] = PairState::Bonded;
            rve.pairs.an[p] = 1e9;
            rve.pairs.at[p] = 1e9;
        }
    }
    rve
}

fn relaxed(rve: &Rve, rule: SlidingRule) -> Matrix4<f64> {
    RelaxedTangent::new()
        .compute(rve, rule, &mut TangentCache::new())
        .expect("relaxed tangent")
}

/// dσ (tension positive) = (1/V) Σ K_c Δ ⊗ l over the contacts of `rve`
/// with the disks turned by θ (no translation), Δ = E l − |l| θ t.
fn response(
    rve: &Rve,
    e: &Matrix2<f64>,
    theta: f64,
    stiff: impl Fn(usize) -> [[f64; 2]; 2],
) -> Matrix2<f64> {
    let mut s = Matrix2::zeros();
    for p in rve.pairs.active() {
        let (l, _) = rve.geometry(p);
        let l = Vector2::new(l[0], l[1]);
        let n = l / l.norm();
        let t = Vector2::new(-n[1], n[0]);
        let d = e * l - l.norm() * theta * t;
        let k = stiff(p);
        let f = Vector2::new(
            k[0][0] * d[0] + k[0][1] * d[1],
            k[1][0] * d[0] + k[1][1] * d[1],
        );
        s += f * l.transpose();
    }
    let s = s / homogenize::volume(rve);
    0.5 * (s + s.transpose())
}

fn stick(rve: &Rve, p: usize) -> [[f64; 2]; 2] {
    let (l, _) = rve.geometry(p);
    let len = (l[0] * l[0] + l[1] * l[1]).sqrt();
    let n = [l[0] / len, l[1] / len];
    let t = [-n[1], n[0]];
    let (kn, kt) = (rve.pairs.kn[p], rve.pairs.kt[p]);
    let mut k = [[0.0; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            k[r][c] = kn * n[r] * n[c] + kt * t[r] * t[c];
        }
    }
    k
}

fn sym_dirs() -> [(&'static str, Matrix2<f64>); 4] {
    [
        ("xx", Matrix2::new(1.0, 0.0, 0.0, 0.0)),
        ("yy", Matrix2::new(0.0, 0.0, 0.0, 1.0)),
        ("xy", Matrix2::new(0.0, 0.5, 0.5, 0.0)),
        ("mixed", Matrix2::new(0.3, -0.2, -0.2, -1.0)),
    ]
}

/// Relative gap |a − b| / scale.
fn gap(a: &Matrix2<f64>, b: &Matrix2<f64>, scale: f64) -> f64 {
    (a - b).norm() / scale
}

#[test]
fn square_lattice_relaxed_equals_affine() {
    // One disk per cell, centrosymmetric, and the axis contacts' tangential
    // parts balance in torque: nothing relaxes. The tolerance is round-off
    // plus the regularising springs (1e-9 of k̄): 1e-8 of |D|.
    let rve = square(true);
    let (da, dr) = (homogenize::tangent(&rve), relaxed(&rve, SlidingRule::Free));
    let g = (da - dr).norm() / da.norm();
    eprintln!("square lattice |D_relaxed − D_affine| / |D_affine| = {g:.2e}");
    assert!(g < 1e-8, "{g}\n{da}\n{dr}");
}

#[test]
fn diagonal_family_relaxes_the_rotation() {
    // Per disk three contacts: h (l = (a, 0)), v (l = (0, a)), d (l = (a, a)).
    // A uniform rotation θ changes each tangential relative displacement by
    // −|l| θ (the arms sum to |l|), so the tangential energy per disk is
    // ½ k_t [(a E_xy − a θ)² + (−a E_xy − a θ)² + (a (E_yy − E_xx)/√2 − √2 a θ)²];
    // dW/dθ = 0 gives θ = (E_yy − E_xx)/4, independent of E_xy. Translations
    // do not relax (inversion symmetry). The expected response is then
    // (1/V) Σ K_c (E l − |l| θ t) ⊗ l with that θ.
    let rve = with_diagonals(square(true));
    let d = relaxed(&rve, SlidingRule::Free);
    let da = homogenize::tangent(&rve);
    let scale = da.norm();
    let mut seen_relaxation: f64 = 0.0;
    for (name, e) in sym_dirs() {
        let theta = 0.25 * (e[(1, 1)] - e[(0, 0)]);
        let expect = response(&rve, &e, theta, |p| stick(&rve, p));
        let got = contract(&d, &e);
        let g = gap(&got, &expect, scale);
        seen_relaxation = seen_relaxation.max(gap(&contract(&da, &e), &expect, scale));
        eprintln!("diagonal lattice, E_{name}: |D:E − hand| / |D| = {g:.2e}");
        assert!(g < 1e-8, "{name}: {got} vs {expect}");
    }
    // The test has teeth: the affine tangent misses the relaxation by much more.
    eprintln!("affine tangent's largest gap from the hand answer: {seen_relaxation:.3}");
    assert!(seen_relaxation > 1e-3);
}

/// Makes every horizontal contact of the square lattice slide with F_s on the
/// Coulomb line (sign `s`), the vertical ones sticking.
fn horizontal_sliding(s: f64) -> Rve {
    let mut rve = square(false);
    let tan_phi = rve.material.tan_phi();
    for p in 0..rve.pairs.len() {
        if rve.pairs.state[p] == PairState::Frictional {
            let (l, _) = rve.geometry(p);
            if l[1].abs() < 1e-9 {
                rve.pairs.fs[p] = s * rve.pairs.fn_[p] * tan_phi;
            }
        }
    }
    rve
}

#[test]
fn sliding_contacts_free_rule() {
    // Horizontal contacts slide (k_t → 0): under E_xy the vertical contacts
    // alone resist turning, θ = −E_xy cancels their tangential relative
    // displacement, and the cell shears for free: D_xyxy = 0. Under E_xx and
    // E_yy only normal stiffness acts (as the affine tangent).
    let rve = horizontal_sliding(1.0);
    let d = relaxed(&rve, SlidingRule::Free);
    let da = homogenize::tangent(&rve);
    let scale = da.norm();
    for (name, e) in sym_dirs() {
        let theta = -e[(0, 1)];
        let expect = response(&rve, &e, theta, |p| {
            match contact_stiffness(&rve, p, SlidingRule::Free) {
                ContactStiffness::Slide { kn, .. } => [[kn, 0.0], [0.0, 0.0]],
                _ => stick(&rve, p),
            }
        });
        let g = gap(&contract(&d, &e), &expect, scale);
        eprintln!("sliding (free rule), E_{name}: gap {g:.2e}");
        assert!(g < 1e-8, "{name}");
    }
    let shear = contract(&d, &Matrix2::new(0.0, 0.5, 0.5, 0.0))[(0, 1)];
    assert!(shear.abs() < 1e-8 * scale, "shear stiffness {shear}");
    // The affine tangent keeps k_t on every contact.
    assert!(contract(&da, &Matrix2::new(0.0, 0.5, 0.5, 0.0))[(0, 1)] > 1e-3 * scale);
}

#[test]
fn sliding_contacts_coulomb_rule() {
    // The consistent slider on the horizontal contacts (F_s = s F_n tan φ):
    // their tangential force follows the normal one, dF_s = s tan φ dF_n,
    // i.e. (K_c Δ)_t = s tan φ k_n Δ_n. Torque balance of a disk (arms summing
    // to a on each family): s tan φ k_n a E_xx + k_t (−a E_xy − a θ) = 0, so
    // θ = s tan φ k_n E_xx / k_t − E_xy.
    for s in [1.0, -1.0] {
        let rve = horizontal_sliding(s);
        let d = relaxed(&rve, SlidingRule::Coulomb);
        let scale = homogenize::tangent(&rve).norm();
        let tan_phi = rve.material.tan_phi();
        let kn = rve.pairs.kn[rve.pairs.active().next().unwrap()];
        let kt = rve.material.stiffness_ratio * kn;
        for (name, e) in sym_dirs() {
            let theta = s * tan_phi * kn * e[(0, 0)] / kt - e[(0, 1)];
            let expect = response(&rve, &e, theta, |p| {
                match contact_stiffness(&rve, p, SlidingRule::Coulomb) {
                    ContactStiffness::Slide { kn, slope } => [[kn, 0.0], [slope * kn, 0.0]],
                    _ => stick(&rve, p),
                }
            });
            let g = gap(&contract(&d, &e), &expect, scale);
            eprintln!("sliding (Coulomb rule, s = {s}), E_{name}: gap {g:.2e}");
            assert!(g < 1e-8, "{name}: {}\nvs {expect}", contract(&d, &e));
        }
        // Unsymmetric: the xx column feeds σ_xy, the xy column does not feed σ_xx alike.
        assert!((d[(1, 0)] - d[(0, 1)] * 2.0).abs() > 1e-6 * scale);
    }
}

#[test]
fn contact_rules_follow_the_law() {
    // A bond broken in shear while in compression is frictional and on the
    // Coulomb line (sliding); reversing the shear a little brings it inside
    // (sticking); a pair pulled apart is open and carries nothing.
    let mut rve = square(true);
    let p = rve.pairs.active().next().unwrap();
    let law = BondedLinear {
        tan_phi: rve.material.tan_phi(),
    };
    let delta = D0;
    let (kn, kt) = (rve.pairs.kn[p], rve.pairs.kt[p]);
    let an = rve.pairs.an[p];
    let at = rve.pairs.at[p];
    let mut state = rve.pairs.state[p];
    let mut fs = 0.0;
    let update = |dut: f64, state: &mut PairState, fs: &mut f64| {
        law.update(
            &Kinematics::new(delta, dut),
            PairForce {
                kn,
                kt,
                an,
                at,
                state,
                fs,
                bond: &mut [0.0; 4],
            },
        )
    };
    // Shear far past a_t + F_n tan φ: breaks in shear.
    let (f_n, _) = update(10.0 * (at + kn * delta) / kt, &mut state, &mut fs);
    assert_eq!(state, PairState::Frictional);
    rve.pairs.state[p] = state;
    rve.pairs.fn_[p] = f_n;
    rve.pairs.fs[p] = fs;
    assert!(matches!(
        contact_stiffness(&rve, p, SlidingRule::Free),
        ContactStiffness::Slide { slope, .. } if slope == 0.0
    ));
    assert!(matches!(
        contact_stiffness(&rve, p, SlidingRule::Coulomb),
        ContactStiffness::Slide { slope, .. } if slope != 0.0
    ));
    // Unload the shear slightly: back inside the cone, sticking.
    update(-1e-3 * fs.abs() / kt, &mut state, &mut fs);
    rve.pairs.fs[p] = fs;
    assert!(matches!(
        contact_stiffness(&rve, p, SlidingRule::Free),
        ContactStiffness::Stick { .. }
    ));
    rve.pairs.state[p] = PairState::Open;
    assert_eq!(
        contact_stiffness(&rve, p, SlidingRule::Free),
        ContactStiffness::None
    );
}

/// Worst relative gap over the directions between the relaxed tangent (plus
/// the affine move's geometric term) and the central difference of the
/// stress under ±h E followed by relaxation with H held (unbalanced ratio
/// < 1e-7; at 1e-5 the leftover imbalance is ≈ 1 % of the signal).
fn worst_relaxed_gap(base: &Rve) -> f64 {
    let d = relaxed(base, SlidingRule::Free);
    let da = homogenize::tangent(base);
    let h = 1e-5;
    let mut worst: f64 = 0.0;
    for (name, e) in sym_dirs() {
        let mut plus = base.clone();
        plus.affine_move(&(h * e), &mut Stepper::new());
        relax(&mut plus, 1e-7);
        let mut minus = base.clone();
        minus.affine_move(&(-h * e), &mut Stepper::new());
        relax(&mut minus, 1e-7);
        assert_eq!(plus.breaks, base.breaks, "no bond may break");
        assert_eq!(minus.breaks, base.breaks, "no bond may break");
        let fd = -(homogenize::stress(&plus) - homogenize::stress(&minus)) / (2.0 * h);
        let lin = contract(&d, &e) + homogenize::geometric_term(base, &e);
        let g = (fd - lin).norm() / fd.norm();
        let ga = (fd - contract(&da, &e)).norm() / fd.norm();
        worst = worst.max(g);
        eprintln!(
            "  E_{name}: |FD − (D:E + geo)|/|FD| = {:.2} % (affine tangent: {:.0} %)",
            100.0 * g,
            100.0 * ga
        );
    }
    eprintln!(
        "  D_yyyy relaxed {:.3e}, affine {:.3e}; D_xxyy relaxed {:.3e}, affine {:.3e} Pa",
        d[(3, 3)],
        da[(3, 3)],
        d[(0, 3)],
        da[(0, 3)]
    );
    worst
}

#[test]
fn reference_cell_relaxed_tangent_matches_relaxed_finite_difference() {
    // The relaxed tangent leaves out the prestress (geometric) stiffness of
    // the fluctuations: contact frames that turn under the disks' own
    // displacements, O(|σ|/|D|) of the fluctuation stiffness. Measured: 8.9 %
    // (worst direction) at the reference state (10 MPa), 2.7 % (E_xx) at 5.5 MPa, 1.5 % at 2.7 MPa —
    // proportional to the pressure, as that term is. So the stiffness part is
    // verified where the prestress is small: the reference cell unloaded
    // isotropically by 0.8 % (to ≈ 2.7 MPa, no bond breaks, the same bonded
    // network) within 2 %; at 10 MPa within 12 %, and the gap must shrink with
    // the pressure (below 0.5× after unloading), or it is not the prestress.
    let mut base = load_reference();
    relax(&mut base, 1e-7);
    eprintln!("reference state, σ = {:?}", homogenize::stress(&base));
    let at_10 = worst_relaxed_gap(&base);
    base.affine_move(&(Matrix2::identity() * 0.008), &mut Stepper::new());
    relax(&mut base, 1e-7);
    assert_eq!(base.breaks.total(), 0, "unloading broke bonds");
    eprintln!("unloaded by 0.8 %, σ = {:?}", homogenize::stress(&base));
    let unloaded = worst_relaxed_gap(&base);
    eprintln!(
        "worst gap {:.2} % at 10 MPa, {:.2} % unloaded",
        100.0 * at_10,
        100.0 * unloaded
    );
    assert!(unloaded < 2e-2, "{unloaded}");
    assert!(at_10 < 0.12, "{at_10}");
    assert!(unloaded < 0.5 * at_10);
}

#[test]
fn reference_cell_symmetric_psd_and_objective() {
    // Free sliding rule: the stiffness part is symmetric positive
    // semi-definite (eigenvalues ≥ −1e-10 |D|: round-off) and a skew G loads
    // nothing; in every variant D : W = 0.
    let rve = load_reference();
    for rule in [SlidingRule::Free, SlidingRule::Coulomb] {
        let d = relaxed(&rve, rule);
        let w = Matrix2::new(0.0, 1.0, -1.0, 0.0);
        assert!(contract(&d, &w).norm() < 1e-12 * d.norm());
        if rule == SlidingRule::Free {
            assert!((d - d.transpose()).norm() < 1e-10 * d.norm());
            let eig = d.symmetric_eigenvalues();
            assert!(eig.iter().all(|&v| v > -1e-10 * d.norm()), "{eig}");
        }
    }
    let da = homogenize::tangent(&rve);
    assert!(contract(&da, &Matrix2::new(0.0, 1.0, -1.0, 0.0)).norm() < 1e-12 * da.norm());
}

#[test]
fn reference_cell_cholesky_layout_matches_lu() {
    // Fully bonded, nothing slides: the free and Coulomb rules give the same
    // K_ff, factorised two ways: Cholesky on the lower triangle in the
    // disk-graph order, LU on the full pattern in the disks' own numbering
    // (faer's ordering). The same D to round-off: measured 6e-14 of |D|;
    // 1e-9 leaves room for another machine's summation order while a
    // misplaced entry (one k_n in the wrong block) moves D by far more.
    let rve = load_reference();
    let free = relaxed(&rve, SlidingRule::Free);
    let lu = relaxed(&rve, SlidingRule::Coulomb);
    let gap = (free - lu).norm() / free.norm();
    eprintln!("Cholesky against LU: {gap:.2e} of norm D");
    assert!(gap < 1e-9, "{free} {lu}");
    // A warm cache (the same pattern) gives the same bits as a cold one.
    let mut ws = RelaxedTangent::new();
    let mut cache = TangentCache::new();
    let first = ws.compute(&rve, SlidingRule::Free, &mut cache).unwrap();
    let again = ws.compute(&rve, SlidingRule::Free, &mut cache).unwrap();
    assert_eq!(first, again);
    assert_eq!(first, free);
}

/// The stiffness key (what `hold_tangent = "on_change"` compares): equal for
/// one state and for the same state moved a little, different when one
/// contact starts to slide, or slides the other way under the Coulomb rule,
/// or opens.
#[test]
fn stiffness_key_follows_each_contacts_rule() {
    use dem::tangent::stiffness_key;
    let key = |rve: &Rve, rule| {
        let mut k = Vec::new();
        stiffness_key(rve, rule, &mut k);
        k
    };
    let stuck = square(false);
    let base = key(&stuck, SlidingRule::Free);
    assert!(base.len() > 1 && base.len() <= 1 + 3 * stuck.pairs.active().count());
    let mut moved = stuck.clone();
    moved.parts.pos[0][0] += 1e-9 * a();
    assert_eq!(key(&moved, SlidingRule::Free), base, "geometry alone");
    let plus = horizontal_sliding(1.0);
    assert_ne!(key(&plus, SlidingRule::Free), base, "sliding");
    let minus = horizontal_sliding(-1.0);
    assert_eq!(
        key(&minus, SlidingRule::Free),
        key(&plus, SlidingRule::Free),
        "the free rule has no sign"
    );
    assert_ne!(
        key(&minus, SlidingRule::Coulomb),
        key(&plus, SlidingRule::Coulomb),
        "the Coulomb slider has one"
    );
    // A bond that breaks into a sticking contact of the same k_n, k_t (the
    // linear bond law) leaves the key, and K_ff, as they were; one that
    // opens does not.
    let bonded = square(true);
    let mut broken = bonded.clone();
    let p = broken.pairs.active().next().unwrap();
    broken.pairs.state[p] = PairState::Frictional;
    assert_eq!(
        key(&broken, SlidingRule::Free),
        key(&bonded, SlidingRule::Free)
    );
    broken.pairs.state[p] = PairState::Open;
    assert_ne!(
        key(&broken, SlidingRule::Free),
        key(&bonded, SlidingRule::Free)
    );
}

/// How far two stiffness keys differ ([`dem::tangent::stiffness_change`],
/// what `hold_tangent_tolerance` compares): none for one state, 1/N' for
/// one contact that changed its rule and half that for one that opened
/// (N' the contacts of the two keys together over 2), the share of the
/// contacts that slide for a lattice whose horizontal contacts all do, and
/// all of it for cells of different sizes.
#[test]
fn stiffness_change_counts_the_contacts_that_changed() {
    use dem::tangent::{stiffness_change, stiffness_key};
    let key = |rve: &Rve| {
        let mut k = Vec::new();
        stiffness_key(rve, SlidingRule::Free, &mut k);
        k
    };
    let stuck = square(false);
    let n = stuck.pairs.active().count();
    assert_eq!(n, 2 * N * N);
    let base = key(&stuck);
    assert_eq!(stiffness_change(&base, &base), 0.0);
    let mut one = stuck.clone();
    let p = one.pairs.active().next().unwrap();
    one.pairs.fs[p] = one.pairs.fn_[p] * one.material.tan_phi();
    let changed = stiffness_change(&key(&one), &base);
    assert!((changed - 1.0 / n as f64).abs() < 1e-15, "{changed}");
    one.pairs.state[p] = PairState::Open;
    let opened = stiffness_change(&key(&one), &base);
    assert!(
        (opened - 1.0 / (2 * n - 1) as f64).abs() < 1e-15,
        "{opened}"
    );
    // Half the contacts are horizontal, and all of those slide.
    let sliding = stiffness_change(&key(&horizontal_sliding(1.0)), &base);
    assert!((sliding - 0.5).abs() < 1e-15, "{sliding}");
    let mut other = base.clone();
    other[0] += 1;
    assert_eq!(stiffness_change(&other, &base), 1.0);
}

/// The relaxed tangent's pattern cache: a pattern holding a pair that
/// carries nothing now (a contact that opened) serves as it is, with a
/// block of zeros; a contact it lacks grows it to the union; and after
/// `start_afresh` the next tangent has exactly the bits of a cold cache's.
/// A grown pattern may order the disks otherwise, which moves D by
/// round-off only (measured: 0 here, the same order); 1e-10 of |D| leaves
/// room for another order, while one contact (of ≈ 1300) left in or out
/// moves D by 8e-4 of |D|, checked below.
#[test]
fn a_grown_pattern_gives_the_same_tangent() {
    let bonded = load_reference();
    let mut opened = bonded.clone();
    let p = opened.pairs.active().nth(17).unwrap();
    opened.pairs.state[p] = PairState::Open;
    let cold = |rve: &Rve| relaxed(rve, SlidingRule::Free);
    let (d_bonded, d_opened) = (cold(&bonded), cold(&opened));
    let one_contact = (d_bonded - d_opened).norm() / d_bonded.norm();
    eprintln!("one contact moves D by {one_contact:.2e} of |D|");
    assert!(one_contact > 1e-6, "{one_contact}");

    let mut ws = RelaxedTangent::new();
    let mut cache = TangentCache::new();
    let mut d =
        |rve: &Rve, cache: &mut TangentCache| ws.compute(rve, SlidingRule::Free, cache).unwrap();
    assert_eq!(d(&opened, &mut cache), d_opened);
    assert_eq!(cache.patterns_built(), 1);
    // The closed contact is missing: the pattern grows to the union.
    let grown = d(&bonded, &mut cache);
    assert_eq!(cache.patterns_built(), 2);
    let gap = (grown - d_bonded).norm() / d_bonded.norm();
    eprintln!("grown pattern against a cold one: {gap:.2e} of |D|");
    assert!(gap < 1e-10, "{gap}");
    // The union serves the opened state too, the contact a zero block.
    let again = d(&opened, &mut cache);
    assert_eq!(cache.patterns_built(), 2);
    let gap = (again - d_opened).norm() / d_opened.norm();
    assert!(gap < 1e-10, "{gap}");
    // Afresh: the union is not the opened state's own pattern, so a new one
    // is made, and D is a cold cache's to the bit; a pattern that is
    // exactly the cell's is kept.
    cache.start_afresh();
    assert_eq!(d(&opened, &mut cache), d_opened);
    assert_eq!(cache.patterns_built(), 3);
    cache.start_afresh();
    assert_eq!(d(&opened, &mut cache), d_opened);
    assert_eq!(cache.patterns_built(), 3);
}
