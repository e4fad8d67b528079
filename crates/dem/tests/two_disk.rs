//! Two disks in a big periodic cell (1 m, so that no image ever interacts):
//! the bonded linear law (`docs/model.md`, "Contact law") checked against
//! hand calculations —
//! spring force and stress, tension break, shear break, sliding, rolling.
//!
//! Where the disks must follow a prescribed motion they are made "heavy"
//! (ρ = 1e25 kg/m³): the contact forces (≤ 1e5 N) then change their
//! velocities by < 1e-17 m/s over a test, so the kinematics are exactly the
//! ones set and every force can be predicted in closed form, while the
//! whole step (broad phase, force pass, integration) still runs.

mod common;

use common::{cell_of, undamped};
use dem::homogenize;
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::Matrix2;

const R1: f64 = 5e-3;
const R2: f64 = 4e-3;
const DT: f64 = 1e-7;

fn kn() -> f64 {
    88e9 * 2.0 * R1 * R2 / (R1 + R2)
}

fn heavy() -> Material {
    Material {
        density: 1e25,
        ..Material::default()
    }
}

/// Disk 0 (radius R1) at the centre, disk 1 (radius R2) along the direction
/// `angle` with overlap `delta`.
fn pair_at(delta: f64, angle: f64, mat: Material) -> Rve {
    let d = R1 + R2 - delta;
    let x1 = [0.5, 0.5];
    let x2 = [0.5 + d * angle.cos(), 0.5 + d * angle.sin()];
    cell_of(
        Matrix2::identity(),
        vec![x1, x2],
        vec![R1, R2],
        mat,
        undamped(DT),
    )
}

fn the_pair(rve: &Rve) -> usize {
    rve.pairs.find(0, 1, [0, 0]).expect("the pair is listed")
}

/// Unit normal (from disk 0 to disk 1), tangent (normal turned +90°),
/// branch length and overlap, computed here from the positions.
fn frame(rve: &Rve) -> ([f64; 2], [f64; 2], f64, f64) {
    let (a, b) = (rve.parts.pos[0], rve.parts.pos[1]);
    let l = [b[0] - a[0], b[1] - a[1]];
    let d = l[0].hypot(l[1]);
    let n = [l[0] / d, l[1] / d];
    (n, [-n[1], n[0]], d, R1 + R2 - d)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn normal_spring_force_stress_and_tangent() {
    let mut rve = pair_at(2e-5, 0.3, Material::default());
    rve.detect_contacts();
    let p = the_pair(&rve);
    assert_eq!(rve.pairs.active().count(), 1);
    assert_eq!(rve.pairs.state[p], PairState::Frictional);
    // k_n = E_c 2 r1 r2/(r1 + r2), k_t = ν_c k_n: the same arithmetic, so
    // only the last bit may differ.
    assert!(rel(rve.pairs.kn[p], kn()) < 1e-15);
    assert!(rel(rve.pairs.kt[p], 0.8 * kn()) < 1e-15);
    let mut stepper = Stepper::new();
    stepper.forces(&mut rve);
    let (n, _, d, delta) = frame(&rve);
    // δ is a difference of 1e-2 m lengths placed at 0.5 m: position round-off
    // (1e-16 m) gives ~1e-11 relative on δ = 2e-5 m (physics tolerance on
    // the intended overlap) …
    assert!(rel(delta, 2e-5) < 1e-9, "delta {delta}");
    // … while the force against k_n δ of the very same positions only differs
    // by the order of the sqrt/subtraction (1e-18 m on δ): regression tolerance.
    let f_n = rve.pairs.fn_[p];
    assert!(
        rel(f_n, kn() * delta) < 1e-11,
        "F_n {f_n} vs {}",
        kn() * delta
    );
    assert_eq!(rve.pairs.fs[p], 0.0);

    // σ = F_n |l| n⊗n / (A t), compression positive (A = 1 m², t = 0.1 m).
    let s = homogenize::stress(&rve);
    let scale = f_n * d / 0.1;
    for a in 0..2 {
        for b in 0..2 {
            let want = scale * n[a] * n[b];
            // Round-off of a handful of products: 1e-14 of the largest entry.
            assert!(
                (s[(a, b)] - want).abs() < 1e-14 * scale,
                "σ[{a}{b}] {} vs {want}",
                s[(a, b)]
            );
        }
    }
    assert!(s[(0, 0)] > 0.0 && s[(1, 1)] > 0.0, "compression positive");

    // D:G = (1/(A t)) sym[k_n (n·Ĝl) n⊗l + k_t (t·Ĝl) t⊗l], Ĝ = sym G.
    let g = Matrix2::new(1.0, 2.0, -0.5, 0.3);
    let gs = 0.5 * (g + g.transpose());
    let l = nalgebra::Vector2::new(n[0] * d, n[1] * d);
    let nv = nalgebra::Vector2::new(n[0], n[1]);
    let tv = nalgebra::Vector2::new(-n[1], n[0]);
    let gl = gs * l;
    let m = kn() * nv.dot(&gl) * nv * l.transpose() + 0.8 * kn() * tv.dot(&gl) * tv * l.transpose();
    let want = 0.5 * (m + m.transpose()) / 0.1;
    let got = common::contract(&homogenize::tangent(&rve), &g);
    assert!(
        (got - want).norm() < 1e-13 * want.norm(),
        "tangent {got} vs {want}"
    );

    // One step from rest (no damping): v_{½} = ±F/m dt, no spin (F_s = 0).
    stepper.step(&mut rve);
    for (disk, sign) in [(0usize, -1.0), (1, 1.0)] {
        let m = rve.parts.mass[disk];
        for (v, nc) in rve.parts.vel[disk].iter().zip(n) {
            assert!(rel(*v, sign * f_n * nc / m * DT) < 1e-13);
        }
        assert_eq!(rve.parts.ang_vel[disk], 0.0);
    }

    // An unbonded contact carries no tension: opened by 1 µm it is removed.
    let (x0, nn) = (rve.parts.pos[0], n);
    rve.parts.pos[1] = [
        x0[0] + (R1 + R2 + 1e-6) * nn[0],
        x0[1] + (R1 + R2 + 1e-6) * nn[1],
    ];
    stepper.forces(&mut rve);
    assert_eq!(rve.pairs.state[p], PairState::Open);
    assert_eq!(rve.pairs.fn_[p], 0.0);
    assert_eq!(homogenize::stress(&rve), Matrix2::zeros());
    assert_eq!(rve.breaks.total(), 0);
}

#[test]
fn forces_and_torques_act_at_the_contact_point() {
    // A frictional contact carrying a shear force: one step from rest gives
    // Δv = ±(F_n n + F_s t)/m dt and Δω = −a F_s / I dt on both disks, with
    // arms a = r − δ/2 (δ = 1e-4 makes the arm 1 % shorter than r).
    let mut rve = pair_at(1e-4, 1.1, Material::default());
    rve.detect_contacts();
    let p = the_pair(&rve);
    rve.pairs.fs[p] = 500.0;
    let (n, t, _, delta) = frame(&rve);
    let mut stepper = Stepper::new();
    stepper.step(&mut rve);
    let (f_n, f_s) = (rve.pairs.fn_[p], rve.pairs.fs[p]);
    assert_eq!(f_s, 500.0, "no relative motion: the shear force is kept");
    assert!(rel(f_n, kn() * delta) < 1e-10);
    let f = [f_n * n[0] + f_s * t[0], f_n * n[1] + f_s * t[1]];
    for (disk, sign, r) in [(0usize, -1.0, R1), (1, 1.0, R2)] {
        let m = rve.parts.mass[disk];
        for (v, fc) in rve.parts.vel[disk].iter().zip(f) {
            // Round-off of a few products and sums.
            assert!(rel(*v, sign * fc / m * DT) < 1e-12);
        }
        let arm = r - 0.5 * delta;
        let want = -arm * f_s / rve.parts.inertia[disk] * DT;
        assert!(
            rel(rve.parts.ang_vel[disk], want) < 1e-12,
            "disk {disk}: ω {} vs {want}",
            rve.parts.ang_vel[disk]
        );
    }
}

#[test]
fn bond_breaks_in_tension_exactly_at_an() {
    // Pulled apart at 1 m/s with dt = 1e-7 s: the overlap drops by 1e-7 m per
    // step, 1/2000 of the breaking opening a_n/k_n. The start overlap puts
    // the threshold half-way between two force passes so that round-off
    // (≲ 1e-13 m on positions) cannot move the break by one step.
    let angle = 2.2;
    let (v, an) = (1.0, 5e9 * R2 * R2);
    let opening = v * DT;
    let k_star = ((an / kn()) / opening).ceil() as u64 + 10;
    let delta0 = (k_star as f64 + 0.5) * opening - an / kn();
    assert!(delta0 > 0.0);
    let mut rve = pair_at(delta0, angle, heavy());
    assert_eq!(rve.cement(), 1);
    let p = the_pair(&rve);
    assert_eq!(rve.pairs.state[p], PairState::Bonded);
    assert!(rel(rve.pairs.an[p], an) < 1e-15, "a_n = C_n min(r)²");
    let n = [angle.cos(), angle.sin()];
    rve.parts.vel[0] = [-0.5 * v * n[0], -0.5 * v * n[1]];
    rve.parts.vel[1] = [0.5 * v * n[0], 0.5 * v * n[1]];
    let mut stepper = Stepper::new();
    // Force passes s = 0..=k_star: δ_s = δ0 − s v dt, −F_n ≤ a_n.
    for s in 0..=k_star {
        stepper.step(&mut rve);
        assert_eq!(rve.pairs.state[p], PairState::Bonded, "pass {s}");
        let want = kn() * (delta0 - s as f64 * opening);
        // Positions accumulate ≲ 2000 × 1e-16 m of round-off: 1e-12 m on δ.
        assert!(
            (rve.pairs.fn_[p] - want).abs() < 1e-12 * kn(),
            "pass {s}: F_n {} vs {want}",
            rve.pairs.fn_[p]
        );
    }
    let f_last = rve.pairs.fn_[p];
    assert!(f_last < 0.0 && -f_last <= an && -f_last > an - kn() * opening);
    assert_eq!(rve.breaks.total(), 0);
    // The next pass exceeds a_n by half a step: the bond breaks in tension
    // and the contact is gone at once.
    stepper.step(&mut rve);
    assert_eq!(rve.breaks.tension, 1);
    assert_eq!(rve.breaks.shear, 0);
    assert_eq!(rve.pairs.state[p], PairState::Open);
    assert_eq!((rve.pairs.fn_[p], rve.pairs.fs[p]), (0.0, 0.0));
    assert_eq!(homogenize::stress(&rve), Matrix2::zeros());
    stepper.run(&mut rve, 100);
    assert_eq!(rve.pairs.active().count(), 0);
    assert_eq!(rve.breaks.total(), 1);
}

/// Heavy bonded pair with overlap `delta0`; disk 1 spun at `omega`. Returns
/// the cell, the pair and its arm a_1 = r_2 − δ/2.
fn spun_bonded_pair(delta0: f64) -> (Rve, usize, f64) {
    let mut rve = pair_at(delta0, 0.4, heavy());
    rve.detect_contacts();
    let p = the_pair(&rve);
    rve.bond_pair(p);
    let (_, _, _, delta) = frame(&rve);
    (rve, p, R2 - 0.5 * delta)
}

#[test]
fn bond_breaks_in_shear_then_slides_at_coulomb_limit() {
    // Disk 1 spinning in place loads the contact tangentially at a constant
    // rate k_t a_1 ω dt per pass with a fixed normal: F_t is a ramp, F_n
    // constant; ω puts the limit a_t + F_n tan φ half-way between passes
    // k_star − 1 and k_star.
    let (mut rve, p, arm) = spun_bonded_pair(5e-5);
    let (_, _, _, delta) = frame(&rve);
    let (f_n, tan_phi) = (kn() * delta, 30f64.to_radians().tan());
    let limit = 5e9 * R2 * R2 + f_n * tan_phi;
    let k_star = 1000u64;
    let kt = 0.8 * kn();
    let omega = limit / (kt * arm * DT * (k_star as f64 + 0.5));
    let ramp = kt * arm * omega * DT;
    rve.parts.ang_vel[1] = omega;
    let mut stepper = Stepper::new();
    for s in 0..k_star {
        stepper.step(&mut rve);
        assert_eq!(rve.pairs.state[p], PairState::Bonded, "pass {s}");
        // Sum of s equal increments: round-off ~ s ε ≲ 1e-12 relative.
        let want = (s + 1) as f64 * ramp;
        assert!(
            (rve.pairs.fs[p] - want).abs() < 1e-10 * limit,
            "pass {s}: F_t {} vs {want}",
            rve.pairs.fs[p]
        );
        // The normal force is untouched by the spin.
        assert!(rel(rve.pairs.fn_[p], f_n) < 1e-10);
    }
    assert_eq!(rve.breaks.total(), 0);
    stepper.step(&mut rve);
    assert_eq!((rve.breaks.tension, rve.breaks.shear), (0, 1));
    assert_eq!(rve.pairs.state[p], PairState::Frictional);
    // What remains slides at the Coulomb limit F_n tan φ, in the direction
    // of the trial force (positive: disk 1's contact point moves along −t).
    let coulomb = rve.pairs.fn_[p] * tan_phi;
    assert!(rel(rve.pairs.fs[p], coulomb) < 1e-13);
    assert!(rel(coulomb, f_n * tan_phi) < 1e-10);
    for _ in 0..200 {
        stepper.step(&mut rve);
        assert_eq!(rve.pairs.state[p], PairState::Frictional);
        assert!(rel(rve.pairs.fs[p], rve.pairs.fn_[p] * tan_phi) < 1e-13);
    }
    // Reversing the spin unloads elastically at the same rate until the
    // opposite limit, where it slides again.
    rve.parts.ang_vel[1] = -omega;
    for m in 1..=300u64 {
        stepper.step(&mut rve);
        let want = (coulomb - m as f64 * ramp).max(-coulomb);
        assert!(
            (rve.pairs.fs[p] - want).abs() < 1e-10 * limit,
            "unloading pass {m}: F_t {} vs {want}",
            rve.pairs.fs[p]
        );
    }
    assert!(rel(rve.pairs.fs[p], -coulomb) < 1e-13);
    assert_eq!(rve.breaks.total(), 1, "a broken bond breaks only once");
}

#[test]
fn bond_in_tension_breaking_in_shear_is_removed() {
    // A bond in tension (δ = −2e-5 m) has the lower limit a_t + F_n tan φ
    // (F_n < 0); breaking in shear it leaves δ < 0, so the contact goes.
    let (mut rve, p, arm) = spun_bonded_pair(-2e-5);
    let (_, _, _, delta) = frame(&rve);
    let tan_phi = 30f64.to_radians().tan();
    let f_n = kn() * delta;
    assert!(f_n < 0.0 && -f_n < 5e9 * R2 * R2);
    let limit = 5e9 * R2 * R2 + f_n * tan_phi;
    let k_star = 500u64;
    let kt = 0.8 * kn();
    let omega = limit / (kt * arm * DT * (k_star as f64 + 0.5));
    rve.parts.ang_vel[1] = omega;
    let mut stepper = Stepper::new();
    stepper.run(&mut rve, k_star);
    assert_eq!(rve.pairs.state[p], PairState::Bonded);
    assert!(
        rel(rve.pairs.fn_[p], f_n) < 1e-9,
        "the bond carries tension"
    );
    assert_eq!(rve.breaks.total(), 0);
    stepper.step(&mut rve);
    assert_eq!((rve.breaks.tension, rve.breaks.shear), (0, 1));
    assert_eq!(rve.pairs.state[p], PairState::Open);
    assert_eq!((rve.pairs.fn_[p], rve.pairs.fs[p]), (0.0, 0.0));
    stepper.run(&mut rve, 10);
    assert_eq!(rve.pairs.active().count(), 0);
}

#[test]
fn bond_sheared_by_translation_breaks_then_slides_and_separates() {
    // Disk 1 slides past disk 0 along the initial tangent t0 at v: with
    // u_s = s v dt the branch is d0 n0 + u_s t0, so the tangential
    // displacement per pass is v dt d0/|l_s| and δ_s = r1 + r2 − |l_s|.
    // The prediction is summed here independently of the code's frame
    // rotation; the break must happen at the predicted pass.
    let angle = -0.8;
    let delta0 = 5e-5;
    let mut rve = pair_at(delta0, angle, heavy());
    rve.cement();
    let p = the_pair(&rve);
    let (n0, t0, d0, _) = frame(&rve);
    let _ = n0;
    let v = 2.9;
    rve.parts.vel[0] = [-0.5 * v * t0[0], -0.5 * v * t0[1]];
    rve.parts.vel[1] = [0.5 * v * t0[0], 0.5 * v * t0[1]];
    let (kt, tan_phi, at) = (0.8 * kn(), 30f64.to_radians().tan(), 5e9 * R2 * R2);
    let mut stepper = Stepper::new();
    let mut fs_pred = 0.0;
    let mut broken_at = None;
    for s in 0..20_000u64 {
        let u = s as f64 * v * DT;
        let ls = d0.hypot(u);
        let delta = R1 + R2 - ls;
        stepper.step(&mut rve);
        if broken_at.is_none() {
            fs_pred -= kt * v * DT * d0 / ls;
            let limit = at + kn() * delta * tan_phi;
            if fs_pred.abs() > limit {
                // Design check: the crossing is not within round-off of a pass.
                assert!(fs_pred.abs() - limit > 1e-6 * limit);
                broken_at = Some(s);
                assert_eq!(rve.breaks.shear, 1, "pass {s}: predicted shear break");
                assert_eq!(rve.pairs.state[p], PairState::Frictional);
            } else {
                assert!(limit - fs_pred.abs() > 1e-6 * limit);
                assert_eq!(rve.breaks.total(), 0, "pass {s}: no break yet");
                // Positions of the moving disks carry ≲ 1e-13 m round-off;
                // the code's frame-rotation update differs from the closed
                // form at second order per step (≲ 1e-9 relative overall).
                assert!(
                    (rve.pairs.fs[p] - fs_pred).abs() < 1e-8 * limit,
                    "pass {s}: F_t {} vs {fs_pred}",
                    rve.pairs.fs[p]
                );
            }
        }
        if broken_at.is_some() {
            if delta > 0.0 {
                // Sliding: F_t opposes the motion of 1 relative to 0 (+t).
                assert_eq!(rve.pairs.state[p], PairState::Frictional, "pass {s}");
                // 1e-12 m of position round-off on δ (δ → 0 near separation).
                assert!(
                    (rve.pairs.fn_[p] - kn() * delta).abs() < 1e-12 * kn(),
                    "pass {s}: F_n {} vs {}",
                    rve.pairs.fn_[p],
                    kn() * delta
                );
                assert!(rel(rve.pairs.fs[p], -rve.pairs.fn_[p] * tan_phi) < 1e-13);
            } else {
                // Separated: the frictional contact is removed, no break counted.
                assert_eq!(rve.pairs.state[p], PairState::Open, "pass {s}");
                assert_eq!((rve.breaks.tension, rve.breaks.shear), (0, 1));
                eprintln!("shear break at pass {broken_at:?}, separation at pass {s}");
                return;
            }
        }
    }
    panic!("the disks never separated");
}

#[test]
fn rolling_without_slip_carries_no_shear() {
    // Contact-point velocities: disk 0 moves its point by ω0 a0 t, disk 1 by
    // −ω1 a1 t (arms a = r − δ/2). Counter-rotating "gears" with
    // ω0 a0 = −ω1 a1 roll without slip: no shear force. Spinning both the
    // same way (ω0 a0 = ω1 a1) slips at 2 ω0 a0 and loads the contact
    // linearly. With unequal radii and δ = 1e-4 m, using r instead of r − δ/2
    // as the arm would leave a slip of 1.3e-3 of the latter.
    let omega = 100.0;
    let steps = 1000u64;
    let mut shear = [0.0; 2];
    for (case, sign) in [(0usize, -1.0), (1, 1.0)] {
        let mut rve = pair_at(1e-4, 2.7, heavy());
        rve.cement();
        let p = the_pair(&rve);
        let (_, _, _, delta) = frame(&rve);
        let (a0, a1) = (R1 - 0.5 * delta, R2 - 0.5 * delta);
        rve.parts.ang_vel[0] = omega;
        rve.parts.ang_vel[1] = sign * omega * a0 / a1;
        Stepper::new().run(&mut rve, steps);
        assert_eq!(rve.pairs.state[p], PairState::Bonded);
        shear[case] = rve.pairs.fs[p];
        if case == 1 {
            // F_t = −k_t Σ Δu_t, Δu_t = −2 a0 ω dt per pass.
            let want = steps as f64 * 0.8 * kn() * 2.0 * a0 * omega * DT;
            assert!(rel(shear[1], want) < 1e-10, "{} vs {want}", shear[1]);
        }
    }
    eprintln!(
        "rolling F_t = {:.2e} N, slipping F_t = {:.4e} N",
        shear[0], shear[1]
    );
    // Round-off of ω0 a0/a1 · a1 vs ω0 a0 (1 ulp per pass).
    assert!(
        shear[0].abs() < 1e-12 * shear[1].abs(),
        "rolling carries F_t = {} (slipping: {})",
        shear[0],
        shear[1]
    );
}
