//! Determinism and exact restart of the cell: identical input gives
//! identical bits; a snapshot restored into any other cell continues
//! bit for bit; the `.pack` file is a lossless image of the state; the
//! `.xyr` exchange text keeps positions, radii, cell and bond set exactly.
//!
//! "Identical bits" is checked on the whole state through its `.pack`
//! encoding (postcard writes every f64 as its 8 bytes, so −0.0 ≠ 0.0 and
//! NaN payloads would show), and explicitly on stress, positions and shear
//! forces.

mod common;

use common::{cell_of, load_reference, undamped};
use dem::homogenize;
use dem::io::xyr::{parse_xyr, write_xyr};
use dem::packing::{decode_pack, encode_pack, rve_from_xyr, rve_to_xyr};
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::Matrix2;
use std::collections::BTreeMap;

fn compressing_reference() -> Rve {
    let mut rve = load_reference();
    rve.cell.vel_grad = Matrix2::new(0.0, 0.0, 0.0, -1.0);
    rve
}

fn f64_bits(v: impl IntoIterator<Item = f64>) -> Vec<u64> {
    v.into_iter().map(f64::to_bits).collect()
}

fn assert_same_bits(a: &Rve, b: &Rve, what: &str) {
    assert_eq!(
        f64_bits(homogenize::stress(a).iter().copied()),
        f64_bits(homogenize::stress(b).iter().copied()),
        "{what}: stress"
    );
    assert_eq!(
        f64_bits(a.parts.pos.iter().flatten().copied()),
        f64_bits(b.parts.pos.iter().flatten().copied()),
        "{what}: positions"
    );
    assert_eq!(
        f64_bits(a.pairs.fs.iter().copied()),
        f64_bits(b.pairs.fs.iter().copied()),
        "{what}: shear forces"
    );
    assert!(encode_pack(a) == encode_pack(b), "{what}: whole state");
}

/// The compressing reference cell after 3000 steps (its neighbour list
/// rebuilt on the way).
fn compressed_reference_after_3000_steps() -> Rve {
    let mut rve = compressing_reference();
    Stepper::new().run(&mut rve, 3000);
    rve
}

#[test]
fn identical_runs_give_identical_bits() {
    let run = compressed_reference_after_3000_steps;
    let (a, b) = (run(), run());
    assert_eq!(a.steps, 3000);
    assert!(
        a.verlet.builds > 1,
        "the neighbour list was rebuilt on the way"
    );
    assert_same_bits(&a, &b, "two runs");
}

/// The neighbour-list builds keep their working arrays per thread: a run on
/// a thread whose arrays a different cell left behind (more pairs, and a
/// damaged one with other contacts) gives the bits of a run on a fresh one.
#[test]
fn a_build_does_not_depend_on_what_the_thread_built_before() {
    let run = compressed_reference_after_3000_steps;
    let fresh = std::thread::spawn(run).join().expect("fresh thread");
    let dirty = std::thread::spawn(move || {
        let mut other = damaged_state();
        other.cell.vel_grad = Matrix2::new(0.5, 0.0, 0.0, -1.0);
        let before = other.verlet.builds;
        Stepper::new().run(&mut other, 2000);
        assert!(
            other.verlet.builds > before,
            "the other cell rebuilt its list"
        );
        run()
    })
    .join()
    .expect("thread with used scratch");
    assert_same_bits(&fresh, &dirty, "fresh against used build scratch");
}

#[test]
fn snapshot_restore_continues_bit_for_bit() {
    let mut rve = compressing_reference();
    let mut stepper = Stepper::new();
    stepper.run(&mut rve, 500);
    let snapshot = rve.clone();
    stepper.run(&mut rve, 1000);
    let reference = rve.clone();

    // Restore into the cell that went on (same sizes, different contents)
    // and into an unrelated two-disk cell (every array a different length),
    // with the old stepper and a fresh one.
    let mut other = cell_of(
        Matrix2::identity(),
        vec![[0.1, 0.1], [0.2, 0.2]],
        vec![5e-3, 4e-3],
        Material::default(),
        undamped(1e-7),
    );
    other.detect_contacts();
    for (target, fresh) in [(&mut rve, false), (&mut other, true)] {
        target.restore_from(&snapshot);
        assert!(*target == snapshot, "restored state equals the snapshot");
        let mut fresh_stepper = Stepper::new();
        let st = if fresh {
            &mut fresh_stepper
        } else {
            &mut stepper
        };
        st.run(target, 1000);
        assert_same_bits(target, &reference, "restored and continued");
    }
}

/// The reference cell compressed until bonds break, so that its state has
/// bonds, bonds in tension, frictional contacts and broken counts.
fn damaged_state() -> Rve {
    let mut rve = compressing_reference();
    Stepper::new().run(&mut rve, 10_000);
    assert!(rve.breaks.total() > 0, "bonds broke");
    rve
}

#[test]
fn pack_round_trip_is_lossless_and_continues_identically() {
    let mut rve = damaged_state();
    let bytes = encode_pack(&rve);
    let mut back = decode_pack(&bytes, "memory").expect("decode");
    assert!(back == rve, "decoded state equals the original");
    assert!(
        encode_pack(&back) == bytes,
        "re-encoding gives the same bytes"
    );
    Stepper::new().run(&mut rve, 1000);
    Stepper::new().run(&mut back, 1000);
    assert_same_bits(&back, &rve, "continued after .pack round trip");
}

/// (i, j, k) → shear force of the pairs in state `s`.
fn pair_set(rve: &Rve, s: PairState) -> BTreeMap<(u32, u32, [i32; 2]), f64> {
    rve.pairs
        .active()
        .filter(|&p| rve.pairs.state[p] == s)
        .map(|p| {
            (
                (rve.pairs.i[p], rve.pairs.j[p], rve.pairs.k[p]),
                rve.pairs.fs[p],
            )
        })
        .collect()
}

#[test]
fn xyr_round_trip_keeps_positions_radii_and_bonds_exactly() {
    let mut rve = damaged_state();
    // Export a state taken right after a force pass and neighbour rebuild,
    // so that positions are wrapped into the cell (the importer wraps too)
    // and every listed overlap is a contact.
    rve.detect_contacts();
    let text = write_xyr(&rve_to_xyr(&rve, vec!["determinism test".into()]));
    let xyr = parse_xyr(&text, "memory.xyr").expect("parse");
    let back = rve_from_xyr(&xyr, rve.material, rve.dem, false, "memory.xyr").expect("import");
    assert_eq!(
        f64_bits(back.cell.h.iter().copied()),
        f64_bits(rve.cell.h.iter().copied())
    );
    assert_eq!(
        f64_bits(back.parts.pos.iter().flatten().copied()),
        f64_bits(rve.parts.pos.iter().flatten().copied()),
        "positions"
    );
    assert_eq!(
        f64_bits(back.parts.radius.iter().copied()),
        f64_bits(rve.parts.radius.iter().copied()),
        "radii"
    );
    let fmax = rve.pairs.fs.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    for s in [PairState::Bonded, PairState::Frictional] {
        let (a, b) = (pair_set(&rve, s), pair_set(&back, s));
        assert!(!a.is_empty(), "{s:?} pairs present");
        assert_eq!(
            a.keys().collect::<Vec<_>>(),
            b.keys().collect::<Vec<_>>(),
            "{s:?} set"
        );
        for (key, fs) in &a {
            // The file holds F_s t (global vector); re-projecting on t gives
            // F_s (t·t) = F_s (1 ± 2 ε): a few ulps.
            assert!((b[key] - fs).abs() <= 4.0 * f64::EPSILON * fmax, "{key:?}");
        }
    }
    assert_eq!(
        back.pairs.count(PairState::Bonded),
        rve.pairs.count(PairState::Bonded)
    );
}

#[test]
/// Regression: a mid-run export used to list frictional contacts that had
/// just separated, which the importer rightly rejects.
fn xyr_export_of_any_mid_run_state_imports() {
    // Weak bonds (C = 2e8 Pa) under compression break by the hundred; the
    // state after a step holds forces of x_n but positions x_{n+1}, so a
    // frictional contact that separated during the last integration is
    // still listed. Already after 3 steps such a contact (483–581) is
    // written as a `contact` line and the import fails with "the disks do
    // not overlap (gap 1.099e-7 m)"; 55 % of the states sampled over 2e4
    // steps fail. Expected: every exported state imports
    // (e.g. rve_to_xyr skips frictional pairs with δ ≤ 0, which the next
    // force pass removes anyway).
    let mut rve = compressing_reference();
    rve.set_cohesion(2e8, 2e8);
    let mut stepper = Stepper::new();
    for s in 1..=50 {
        stepper.step(&mut rve);
        let xyr = rve_to_xyr(&rve, Vec::new());
        if let Err(e) = rve_from_xyr(&xyr, rve.material, rve.dem, false, "mid-run.xyr") {
            panic!("state after {s} steps does not re-import: {e}");
        }
    }
}
