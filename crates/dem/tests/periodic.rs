//! A contact across the periodic boundary is the same contact as inside the
//! cell (`docs/model.md`, "Periodic cell and its kinematics": the branch
//! uses the image shift H·k, the relative velocity the affine part L·l).
//! The same bonded pair — same branch, same
//! velocities and spins, same L — is placed in the middle of the cell and
//! straddling the boundary in x, in y and at a corner (both orientations),
//! in a square and in a sheared cell H = [[L, 0.3L], [0, L]], and run for
//! 300 steps under a non-trivial velocity gradient. Forces, stress and
//! tangent must agree to round-off.

mod common;

use common::{cell_of, undamped};
use dem::homogenize;
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::{Matrix2, Vector2};

const L: f64 = 0.1;
const R1: f64 = 5e-3;
const R2: f64 = 4e-3;
const DELTA: f64 = 1e-4;
const STEPS: u64 = 300;

/// Disk 0 at reduced coordinates `s0`, disk 1 at x0 + l (wrapped into the
/// cell here, so that the code must find the image itself), bonded, moving.
fn pair_cell(h: Matrix2<f64>, s0: [f64; 2], angle: f64) -> (Rve, [i32; 2]) {
    let x0 = h * Vector2::new(s0[0], s0[1]);
    let d = R1 + R2 - DELTA;
    let l = Vector2::new(d * angle.cos(), d * angle.sin());
    let raw = x0 + l;
    let s = h.try_inverse().unwrap() * raw;
    let m = [s[0].floor(), s[1].floor()];
    let x1 = raw - h * Vector2::new(m[0], m[1]);
    let mut rve = cell_of(
        h,
        vec![[x0[0], x0[1]], [x1[0], x1[1]]],
        vec![R1, R2],
        Material::default(),
        undamped(1e-7),
    );
    assert_eq!(rve.cement(), 1, "the pair is found (s0 = {s0:?})");
    let p = rve.pairs.active().next().unwrap();
    let k = rve.pairs.k[p];
    assert_eq!(k, [m[0] as i32, m[1] as i32], "image of disk 1");
    rve.parts.vel = vec![[0.03, -0.02], [-0.05, 0.04]];
    rve.parts.ang_vel = vec![20.0, -35.0];
    rve.cell.vel_grad = Matrix2::new(20.0, 50.0, -30.0, -40.0);
    Stepper::new().run(&mut rve, STEPS);
    (rve, k)
}

struct Obs {
    f_n: f64,
    f_s: f64,
    branch: [f64; 2],
    stress: Matrix2<f64>,
    tangent: nalgebra::Matrix4<f64>,
    vel: Vec<[f64; 2]>,
    ang_vel: Vec<f64>,
}

fn observe(rve: &Rve) -> Obs {
    assert_eq!(rve.pairs.active().count(), 1);
    let p = rve.pairs.active().next().unwrap();
    assert_eq!(rve.pairs.state[p], PairState::Bonded);
    Obs {
        f_n: rve.pairs.fn_[p],
        f_s: rve.pairs.fs[p],
        branch: rve.geometry(p).0,
        stress: homogenize::stress(rve),
        tangent: homogenize::tangent(rve),
        vel: rve.parts.vel.clone(),
        ang_vel: rve.parts.ang_vel.clone(),
    }
}

/// Largest relative difference over everything observed.
fn gap(a: &Obs, b: &Obs) -> f64 {
    let r = |x: f64, y: f64, scale: f64| (x - y).abs() / scale;
    let fscale = a.f_n.abs().max(a.f_s.abs());
    // The pair vibrates (period ≈ 300 steps): velocities reach ~20 m/s.
    let vscale = a.vel.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let wscale = a.ang_vel.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut g = r(a.f_n, b.f_n, fscale).max(r(a.f_s, b.f_s, fscale));
    g = g.max((a.stress - b.stress).norm() / a.stress.norm());
    g = g.max((a.tangent - b.tangent).norm() / a.tangent.norm());
    for c in 0..2 {
        // The branch carries absolute round-off: compare it to the overlap.
        g = g.max(r(a.branch[c], b.branch[c], DELTA));
        for d in 0..2 {
            g = g.max(r(a.vel[d][c], b.vel[d][c], vscale));
        }
    }
    for d in 0..2 {
        g = g.max(r(a.ang_vel[d], b.ang_vel[d], wscale));
    }
    g
}

fn check_cell(h: Matrix2<f64>) {
    for angle in [0.7, 0.7 + std::f64::consts::PI] {
        let (inside, k_in) = pair_cell(h, [0.5, 0.5], angle);
        assert_eq!(k_in, [0, 0]);
        let reference = observe(&inside);
        assert!(
            reference.f_s.abs() > 1e-3 * reference.f_n.abs(),
            "shear loaded"
        );
        let edge = if angle < 1.0 { 0.97 } else { 0.03 };
        let mut worst: f64 = 0.0;
        for s0 in [[edge, 0.5], [0.5, edge], [edge, edge]] {
            let (rve, k) = pair_cell(h, s0, angle);
            let expect_k = [(s0[0] != 0.5) as i32, (s0[1] != 0.5) as i32];
            let sign = if angle < 1.0 { 1 } else { -1 };
            assert_eq!(k, [sign * expect_k[0], sign * expect_k[1]]);
            let g = gap(&reference, &observe(&rve));
            worst = worst.max(g);
            // Positions differ by H·k ≈ 0.1 m, so every branch carries
            // ≈ ulp(0.1) = 1.4e-17 m of extra round-off per step; on the
            // overlap δ = 1e-4 m that is ~1e-13 per step, accumulated over
            // 300 steps well below 1e-10 (regression tolerance: a wrong
            // image shift or a missing L·l term is O(1)).
            assert!(g < 1e-10, "s0 {s0:?}, angle {angle}: relative gap {g:.2e}");
        }
        eprintln!("H = {h:?}, angle {angle}: worst relative gap {worst:.2e}");
    }
}

#[test]
fn boundary_contact_equals_inside_contact_square_cell() {
    check_cell(Matrix2::new(L, 0.0, 0.0, L));
}

#[test]
fn boundary_contact_equals_inside_contact_sheared_cell() {
    check_cell(Matrix2::new(L, 0.3 * L, 0.0, L));
}
