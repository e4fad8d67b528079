//! Energy conservation of the undamped cell (H fixed, L = 0, damping 0, no
//! breakage): a bonded cell is given small random fluctuation velocities and
//! run; kinetic + elastic energy must stay constant.
//!
//! Elastic energy: Σ ½F_n²/k_n + ½F_s²/k_t over the active contacts, with
//! the forces of the force pass at x_n. Velocities live at half steps
//! (v_{n−½} before a step, v_{n+½} after it), so the kinetic energy at t_n
//! is taken as Σ ½ m v_{n−½}·v_{n+½} (+ the same for spins): for a linear
//! system this "leapfrog energy" is exactly conserved by the central
//! difference scheme, whereas ½ m v_{n+½}² alone is off by O(ω dt) of the
//! vibration energy (printed for comparison).
//!
//! Measured on the YADE reference cell (691 disks, 1155 bonds at 10 MPa,
//! shear forces up to ~1e3 N in the prestress): the energy error grows
//! secularly at a rate proportional to dt — +2.5e-3 of the injected energy
//! per 0.01 s at dt = 1e-6 s (the reference dt: 3.1e-2 after 1e5 steps),
//! 1.3e-3 at 5e-7 s, 0.9e-3 at 2.5e-7 s, ~5e-4 at 1e-7 s — and does not
//! depend on the vibration amplitude. It comes from the incremental shear
//! law (`docs/model.md`, "Contact law"; as YADE): the increment −k_t Δu_t of the step
//! x_{n−1} → x_n is taken in the contact frame at x_n (end point, not
//! midpoint), so the prestressed shear force F_s⁰ does O(F_s⁰ Δθ Δδ) of
//! unbooked work per step. It vanishes with dt and is absent without shear
//! prestress (the lattice below keeps it to 4e-6 at dt = 1e-6 s), so it is an
//! integration error, not a physics error; a wrong torque arm or a missing
//! term in Δu_t would give an error that does not shrink with dt.
//! Hence: 1e5 steps at dt = 1e-7 s must stay within 1e-3 (the brief's
//! tolerance), and halving dt must halve the drift.

mod common;

use common::{Rng, cell_of, load_reference, undamped};
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::Matrix2;

fn elastic(rve: &Rve) -> f64 {
    rve.pairs
        .active()
        .map(|p| {
            let (f_n, f_s) = (rve.pairs.fn_[p], rve.pairs.fs[p]);
            0.5 * f_n * f_n / rve.pairs.kn[p] + 0.5 * f_s * f_s / rve.pairs.kt[p]
        })
        .sum()
}

/// Σ ½ m v_a·v_b + ½ I ω_a ω_b with (v_a, ω_a) given and (v_b, ω_b) the cell's.
fn kinetic_product(rve: &Rve, vel: &[[f64; 2]], w: &[f64]) -> f64 {
    let p = &rve.parts;
    (0..p.len())
        .map(|i| {
            0.5 * p.mass[i] * (vel[i][0] * p.vel[i][0] + vel[i][1] * p.vel[i][1])
                + 0.5 * p.inertia[i] * w[i] * p.ang_vel[i]
        })
        .sum()
}

/// Undamped, unbreakable (C = 1e20 Pa) and slide-proof (φ = 89°: no
/// contact that might form could slide) version of `rve` with time step dt.
fn conservative(mut rve: Rve, dt: f64) -> Rve {
    let mut material = rve.material;
    material.friction_angle = 89.0;
    rve.set_material(material, undamped(dt));
    rve.set_cohesion(1e20, 1e20);
    assert_eq!(rve.dt, dt);
    assert_eq!(rve.cell.vel_grad, Matrix2::zeros());
    rve
}

/// Random fluctuations of `v0` (spins v0/r), net momentum removed; returns
/// the injected kinetic energy.
fn kick(rve: &mut Rve, v0: f64, seed: u64) -> f64 {
    let mut rng = Rng(seed);
    let n = rve.len();
    for i in 0..n {
        rve.parts.vel[i] = [v0 * rng.next_f64(), v0 * rng.next_f64()];
        rve.parts.ang_vel[i] = v0 / rve.parts.radius[i] * rng.next_f64();
    }
    let mtot: f64 = rve.parts.mass.iter().sum();
    for c in 0..2 {
        let mom: f64 = (0..n)
            .map(|i| rve.parts.mass[i] * rve.parts.vel[i][c])
            .sum();
        for i in 0..n {
            rve.parts.vel[i][c] -= mom / mtot;
        }
    }
    let p = &rve.parts;
    (0..n)
        .map(|i| {
            0.5 * p.mass[i] * (p.vel[i][0].powi(2) + p.vel[i][1].powi(2))
                + 0.5 * p.inertia[i] * p.ang_vel[i].powi(2)
        })
        .sum()
}

struct Record {
    /// (E_n − E_0) / E_kin,0 every `every` steps (leapfrog energy).
    errors: Vec<f64>,
    /// Largest |E_n − E_0| / E_kin,0 with ½ m v_{n+½}² as kinetic energy.
    naive: f64,
}

fn run(rve: &mut Rve, injected: f64, steps: u64, every: u64) -> Record {
    let states = rve.pairs.state.clone();
    let mut stepper = Stepper::new();
    let (mut e0, mut naive0) = (None, 0.0);
    let mut rec = Record {
        errors: Vec::new(),
        naive: 0.0,
    };
    for s in 0..steps {
        if s % every != 0 {
            stepper.step(rve);
            continue;
        }
        let (vel, w) = (rve.parts.vel.clone(), rve.parts.ang_vel.clone());
        stepper.step(rve);
        let u = elastic(rve);
        let e = u + kinetic_product(rve, &vel, &w);
        let naive = u + kinetic_product(rve, &rve.parts.vel, &rve.parts.ang_vel);
        let e0 = *e0.get_or_insert_with(|| {
            naive0 = naive;
            e
        });
        rec.errors.push((e - e0) / injected);
        rec.naive = rec.naive.max((naive - naive0).abs() / injected);
    }
    assert_eq!(
        rve.pairs.state, states,
        "no contact formed, opened or broke"
    );
    assert_eq!(rve.breaks.total(), 0);
    rec
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn reference_cell_conserves_energy_over_1e5_steps() {
    let mut rve = conservative(load_reference(), 1e-7);
    // 1 mm/s: displacements ~1e-9 m against overlaps ~1e-5 m, so the
    // response is linear and no contact forms or opens. The elastic energy
    // (1.3e3 J of prestress) is summed with ~1e-12 J round-off, far below
    // 1e-3 × 6e-6 J.
    let injected = kick(&mut rve, 1e-3, 20240611);
    let rec = run(&mut rve, injected, 100_000, 10);
    let drift = max_abs(&rec.errors);
    eprintln!(
        "reference cell, dt = 1e-7 s, 1e5 steps: injected {injected:.3e} J, \
         max |ΔE|/E_kin,0 = {drift:.2e} (½mv² at half steps: {:.2e})",
        rec.naive
    );
    assert_eq!(rve.pairs.count(PairState::Bonded), 1155);
    // The brief's tolerance; measured 5.3e-4 (the O(dt) drift explained above).
    assert!(
        drift < 1e-3,
        "energy drift {drift:.3e} of the injected energy"
    );
}

#[test]
fn energy_error_is_first_order_in_dt() {
    // Same physical time (20 ms, long enough for the secular part to
    // dominate the oscillation), same kick, dt = 1e-6 s and 5e-7 s: the
    // drift (mean error over the last fifth of the run, to average out the
    // oscillation) must halve with dt — the signature of the end-point
    // contact frame. A physics error would not shrink.
    let mut drift = Vec::new();
    for (dt, steps) in [(1e-6, 20_000u64), (5e-7, 40_000)] {
        let mut rve = conservative(load_reference(), dt);
        let injected = kick(&mut rve, 1e-3, 20240611);
        let every = steps / 500;
        let rec = run(&mut rve, injected, steps, every);
        let tail = &rec.errors[rec.errors.len() * 4 / 5..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        eprintln!("dt = {dt:e} s: mean ΔE/E_kin,0 over the last 4 ms = {mean:.3e}");
        drift.push(mean);
    }
    let ratio = drift[0] / drift[1];
    // First order: 2; 1.5–2.7 allows for the oscillating part that survives
    // the averaging (measured 4.17e-3 / 2.14e-3 = 1.95).
    assert!(
        (1.5..2.7).contains(&ratio),
        "drift ratio dt/(dt/2) = {ratio:.2} ({drift:?})"
    );
}

#[test]
fn lattice_without_shear_prestress_conserves_energy() {
    // A 6 × 6 square lattice of touching bonded disks (δ0 = 1e-5 m) has no
    // shear prestress: the system is linear and symmetric to ~1e-3 (the
    // amplitude), so the leapfrog energy is conserved up to that
    // nonlinearity and round-off even at dt = 1e-6 s (ω dt ≈ 0.3).
    let (n, r, d0) = (6usize, 5e-3, 1e-5);
    let a = 2.0 * r - d0;
    let mut pos = Vec::new();
    for j in 0..n {
        for i in 0..n {
            pos.push([(i as f64 + 0.5) * a, (j as f64 + 0.5) * a]);
        }
    }
    let side = n as f64 * a;
    let mut rve = cell_of(
        Matrix2::new(side, 0.0, 0.0, side),
        pos,
        vec![r; n * n],
        Material::default(),
        undamped(1e-6),
    );
    assert_eq!(rve.cement(), (2 * n * n) as u64);
    let mut rve = conservative(rve, 1e-6);
    let injected = kick(&mut rve, 1e-3, 99);
    let rec = run(&mut rve, injected, 100_000, 10);
    let drift = max_abs(&rec.errors);
    eprintln!(
        "lattice, dt = 1e-6 s, 1e5 steps: max |ΔE|/E_kin,0 = {drift:.2e} \
         (½mv² at half steps: {:.2e})",
        rec.naive
    );
    // Measured 3.7e-6 (½mv²: 0.17); 1e-5 leaves room for the nonlinearity
    // while the reference cell's prestress-driven drift at this dt (3e-2)
    // and any non-conservative force (O(1)) are far above.
    assert!(drift < 1e-5, "lattice energy drift {drift:.3e}");
    assert!(rec.naive > 10.0 * drift, "the half-step offset is visible");
}
