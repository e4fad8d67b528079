//! The force pass and the integration have a portable path, an AVX2 path
//! and an AVX-512 force pass (chosen at run time); all must give the same
//! bits, and all must
//! keep giving the bits the step gave before the kernels were tuned for
//! speed (the golden fingerprints below were taken with the code of
//! `main` at 2125dcd, before the `dem-speed` work).
//!
//! Two loadings: the reference cell compressed until bonds break (bonds,
//! bonds in tension, frictional contacts, removals, rebuilds), and the same
//! cell under a general velocity gradient (shear, stretch and spin), so that
//! image shifts H·k with off-diagonal H and the affine spin are exercised.

mod common;

use common::load_reference;
use dem::kernel::Simd;
use dem::{PairState, Rve, Stepper};
use nalgebra::Matrix2;

/// FNV-1a over the bits of the whole dynamic state.
fn fingerprint(rve: &Rve) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let p = &rve.parts;
    for v in p.pos.iter().chain(&p.vel).flatten() {
        eat(v.to_bits());
    }
    for v in p.ang_vel.iter().chain(&p.rot) {
        eat(v.to_bits());
    }
    let q = &rve.pairs;
    for n in 0..q.len() {
        eat(((q.i[n] as u64) << 32) | q.j[n] as u64);
        eat((((q.k[n][0] as u32) as u64) << 32) | (q.k[n][1] as u32) as u64);
        eat(q.state[n] as u64);
        eat(q.fn_[n].to_bits());
        eat(q.fs[n].to_bits());
    }
    for v in rve.cell.h.iter() {
        eat(v.to_bits());
    }
    eat(rve.breaks.tension);
    eat(rve.breaks.shear);
    eat(rve.steps);
    eat(rve.verlet.builds);
    h
}

fn compressed(steps: u64, simd: Simd) -> Rve {
    let mut rve = load_reference();
    rve.cell.vel_grad = Matrix2::new(0.0, 0.0, 0.0, -1.0);
    let mut st = Stepper::new();
    st.set_kernels(simd);
    st.run(&mut rve, steps);
    rve
}

fn sheared(steps: u64, simd: Simd) -> Rve {
    let mut rve = load_reference();
    rve.cell.vel_grad = Matrix2::new(1.0, 3.0, -1.5, -2.0);
    let mut st = Stepper::new();
    st.set_kernels(simd);
    // In pieces, so that packing and unpacking between runs is exercised.
    for _ in 0..4 {
        st.run(&mut rve, steps / 4);
    }
    rve
}

#[test]
fn simd_and_portable_paths_give_identical_bits() {
    for (what, a, b) in [
        (
            "compressed",
            compressed(10_000, Simd::Avx2),
            compressed(10_000, Simd::Off),
        ),
        (
            "sheared",
            sheared(6_000, Simd::Avx2),
            sheared(6_000, Simd::Off),
        ),
        (
            "compressed",
            compressed(10_000, Simd::Avx512),
            compressed(10_000, Simd::Off),
        ),
        (
            "sheared",
            sheared(6_000, Simd::Avx512),
            sheared(6_000, Simd::Off),
        ),
    ] {
        assert!(a.breaks.total() > 0, "{what}: bonds broke");
        assert!(
            a.pairs.count(PairState::Frictional) > 0,
            "{what}: frictional"
        );
        assert!(a.verlet.builds > 1, "{what}: rebuilt");
        assert_eq!(fingerprint(&a), fingerprint(&b), "{what}");
    }
}

/// The state after the tuned kernels equals, bit for bit, the state the
/// code gave before the tuning (both paths).
#[test]
fn tuned_kernels_keep_the_golden_bits() {
    for simd in [Simd::Off, Simd::Avx2, Simd::Avx512] {
        let a = compressed(10_000, simd);
        let b = sheared(6_000, simd);
        println!(
            "golden: {:#018x} {:#018x}",
            fingerprint(&a),
            fingerprint(&b)
        );
        assert_eq!(fingerprint(&a), GOLDEN_COMPRESSED, "compressed, {simd:?}");
        assert_eq!(fingerprint(&b), GOLDEN_SHEARED, "sheared, {simd:?}");
    }
}

const GOLDEN_COMPRESSED: u64 = 0x46c7_3347_044c_454a;
const GOLDEN_SHEARED: u64 = 0x4c89_cb57_e831_a9d8;
