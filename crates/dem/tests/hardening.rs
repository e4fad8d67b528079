//! Damaged and hostile cell files: every reproducer of the hardening
//! review is a named test, and proptest properties fuzz the `.xyr`,
//! material TOML and `.pack` readers (no panic; an error for bad input).

use dem::frame;
use dem::io::xyr::{XyrPacking, parse_xyr, write_xyr};
use dem::material::MaterialFile;
use dem::packing::{PACK_FRAME, decode_pack, encode_pack};
use dem::{Rve, Stepper, homogenize};
use proptest::prelude::*;
use std::path::PathBuf;

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../cases/cells")
        .join(name)
}

fn small_pack() -> Vec<u8> {
    std::fs::read(shipped("frictional_400.pack")).unwrap()
}

/// The shipped cells carry version 2 (their payload carried over unchanged
/// from version 1; version 3 reads it as a bonded linear cell) or 3 (what
/// `rve prepare` writes now: the calibrated cells), a checksum, and still
/// decode.
#[test]
fn shipped_cells_are_version_2_or_3_with_checksums() {
    let mut versions = std::collections::BTreeSet::new();
    for e in std::fs::read_dir(shipped("")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "pack") {
            let b = std::fs::read(&p).unwrap();
            let v = u32::from_le_bytes(b[8..12].try_into().unwrap());
            assert!(v == 2 || v == 3, "{}: version {v}", p.display());
            versions.insert(v);
            let d = frame::decode_accepting(&PACK_FRAME, &[v], &b, 1 << 30).unwrap();
            assert!(d.checked, "{}", p.display());
            decode_pack(&b, "shipped").unwrap();
        }
    }
    // Both kinds are shipped: the check reads each.
    assert_eq!(versions.len(), 2, "{versions:?}");
}

/// Review item 1: single-bit flips in a `.pack` were read with a changed
/// stress (one gave σ_yy = 9.2e46 Pa). Every flip is now an error naming
/// the file; 300 positions spread over the whole file, header included.
#[test]
fn pack_single_bit_flips_are_refused() {
    let bytes = small_pack();
    let n = bytes.len() * 8;
    for k in 0..300 {
        let bit = (k * 7919 * 13 + k) % n;
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        let e = decode_pack(&b, "cell.pack").expect_err("a flipped bit must be refused");
        assert!(e.to_string().starts_with("cell.pack: "), "{e}");
    }
}

fn with(rve: &Rve, edit: impl Fn(&mut Rve)) -> Vec<u8> {
    let mut r = rve.clone();
    edit(&mut r);
    encode_pack(&r)
}

/// Review item 1: the material and DEM settings embedded in a `.pack` were
/// never validated (damping = 5 and friction_angle = 1e308 both ran).
#[test]
fn pack_embedded_settings_are_validated_as_a_material_file() {
    let rve = decode_pack(&small_pack(), "x").unwrap();
    let e = decode_pack(&with(&rve, |r| r.dem.damping = 5.0), "c.pack").unwrap_err();
    assert!(e.to_string().contains("`dem.damping`"), "{e}");
    let e = decode_pack(&with(&rve, |r| r.material.friction_angle = 1e308), "c.pack").unwrap_err();
    assert!(e.to_string().contains("`material.friction_angle`"), "{e}");
    assert!(e.to_string().contains("1e308"), "{e}");
    let e = decode_pack(&with(&rve, |r| r.pairs.fn_[0] = f64::NAN), "c.pack").unwrap_err();
    assert!(e.to_string().contains("contact force"), "{e}");
}

/// Review item 1: a 109 kB `.pack` inflated to 3 GB before it was
/// rejected. A version-1 file (no declared length) now stops inflating at
/// the cap (256 MiB); here a 300 MB bomb of zeros.
#[test]
fn pack_zstd_bomb_stops_at_the_cap() {
    use std::io::Write;
    let mut enc = zstd::stream::write::Encoder::new(Vec::new(), 1).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..300 {
        enc.write_all(&zeros).unwrap();
    }
    let body = enc.finish().unwrap();
    assert!(body.len() < 200_000, "{}", body.len());
    let mut bytes = b"FE2DEMPK".to_vec();
    bytes.extend_from_slice(&1u32.to_le_bytes());
    bytes.extend_from_slice(&body);
    let t = std::time::Instant::now();
    let e = decode_pack(&bytes, "bomb.pack").unwrap_err();
    assert!(e.to_string().contains("limit"), "{e}");
    eprintln!("bomb refused in {:.2} s", t.elapsed().as_secs_f64());
}

/// A version-1 `.pack` is still read (unchecked).
#[test]
fn version_1_pack_is_still_read() {
    // A version-1 payload has the version-2 layout: a shipped cell's.
    let b = std::fs::read(shipped("A_10MPa.pack")).unwrap();
    let rve = decode_pack(&b, "x").unwrap();
    let raw = frame::decode_accepting(&PACK_FRAME, &[2], &b, 1 << 30)
        .unwrap()
        .payload;
    let mut v1 = b"FE2DEMPK".to_vec();
    v1.extend_from_slice(&1u32.to_le_bytes());
    v1.extend_from_slice(&zstd::encode_all(&raw[..], 3).unwrap());
    let (back, checked) = dem::packing::decode_pack_checked(&v1, "v1").unwrap();
    assert!(!checked);
    assert_eq!(back, rve);
}

/// Review item 4: `set_material` changed the stiffnesses but not the
/// stored contact forces, so a cell imported at one modulus and run at
/// another started 150 times off its stress. The forces now follow: for a
/// linear law with the same stiffness ratio the stress scales with E_c.
#[test]
fn set_material_keeps_forces_consistent_with_stiffness() {
    let rve = decode_pack(&small_pack(), "x").unwrap();
    let s0 = homogenize::stress(&rve);
    let mut m = rve.material;
    m.contact_modulus *= 0.01;
    let mut r = rve.clone();
    r.set_material(m, rve.dem);
    let s1 = homogenize::stress(&r);
    for k in 0..4 {
        assert!(
            (s1[k] - 0.01 * s0[k]).abs() <= 1e-9 * s0.abs().max(),
            "{s0} {s1}"
        );
    }
    // The same material again leaves every bit as it was.
    let mut same = rve.clone();
    same.set_material(rve.material, rve.dem);
    assert_eq!(encode_pack(&same), encode_pack(&rve));
}

fn text_of(disks: &[[f64; 3]]) -> String {
    write_xyr(&XyrPacking {
        cell: [1.0, 0.0, 0.0, 1.0],
        thickness: 0.1,
        disks: disks.to_vec(),
        ..Default::default()
    })
}

/// Review item 3: an `.xyr` with one disk line duplicated gave a NaN
/// stress. Coincident disks are an error naming both lines.
#[test]
fn xyr_duplicated_disk_line_names_both_lines() {
    let text = text_of(&[[0.1, 0.1, 0.05], [0.5, 0.5, 0.05], [0.1, 0.1, 0.05]]);
    let e = parse_xyr(&text, "p.xyr").unwrap_err().to_string();
    assert!(e.starts_with("p.xyr:6:"), "{e}");
    assert!(e.contains("coincides with disk 0 on line 4"), "{e}");
}

/// A disk deep inside another across the periodic boundary is refused;
/// an ordinary small overlap is not.
#[test]
fn xyr_deep_overlap_across_the_boundary_is_refused() {
    let text = text_of(&[[0.01, 0.5, 0.05], [0.98, 0.5, 0.04]]);
    let e = parse_xyr(&text, "p.xyr").unwrap_err().to_string();
    assert!(e.contains("lies deep inside disk 0 on line 4"), "{e}");
    let ok = text_of(&[[0.01, 0.5, 0.05], [0.92, 0.5, 0.04]]);
    parse_xyr(&ok, "p.xyr").unwrap();
}

/// Review item 6: an `.xyr` with a UTF-8 byte-order mark was rejected with
/// a header that looked identical.
#[test]
fn xyr_byte_order_mark_is_accepted() {
    let text = format!("\u{feff}{}", text_of(&[[0.5, 0.5, 0.05]]));
    parse_xyr(&text, "bom.xyr").unwrap();
    let t = dem::error::text_from_bytes(text.into_bytes(), "bom.xyr").unwrap();
    assert!(t.starts_with('#'));
}

/// Review item 6: non-UTF-8 text is an error naming the line, counted as
/// bad input.
#[test]
fn non_utf8_text_names_its_line() {
    let e = dem::error::text_from_bytes(b"# a\n# b\n\xff\n".to_vec(), "m.toml").unwrap_err();
    assert!(e.to_string().starts_with("m.toml:3: not UTF-8"), "{e}");
    assert!(e.is_bad_input());
}

/// Runs a few steps of a decoded cell: whatever a file decodes to must not
/// panic when used.
fn exercise(rve: &mut Rve) {
    let _ = homogenize::summary(rve);
    let mut st = Stepper::new();
    st.run(rve, 3);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// Any damage to a `.pack` file (flips, truncation, overwritten bytes)
    /// is refused without a panic.
    #[test]
    fn fuzz_pack_file_damage(pos in 0usize..100_000, len in 1usize..64, byte in any::<u8>(), cut in any::<bool>()) {
        let mut b = small_pack();
        let at = pos % b.len();
        if cut {
            b.truncate(at);
        } else {
            for x in b.iter_mut().skip(at).take(len) {
                *x ^= byte | 1;
            }
        }
        prop_assert!(decode_pack(&b, "f.pack").is_err());
    }

    /// A hostile `.pack` with a valid checksum around a damaged payload:
    /// decoding never panics, and a cell it accepts can be stepped.
    #[test]
    fn fuzz_pack_payload_with_valid_checksum(pos in 0usize..80_000, len in 1usize..16, byte in any::<u8>()) {
        let rve = decode_pack(&small_pack(), "x").unwrap();
        let mut raw = postcard::to_allocvec(&rve).unwrap();
        let at = pos % raw.len();
        for x in raw.iter_mut().skip(at).take(len) {
            *x ^= byte | 1;
        }
        let b = frame::encode(&PACK_FRAME, &raw, 1);
        if let Ok(mut r) = decode_pack(&b, "f.pack") {
            exercise(&mut r);
        }
    }

    /// Random `.xyr` text: mutated lines of a valid file never panic.
    #[test]
    fn fuzz_xyr_text(lines in prop::collection::vec(prop_oneof![
        Just("cell 1 0 0 1".to_string()),
        Just("thickness 0.1".to_string()),
        "[-+.0-9e ]{0,30}",
        "(bond|contact) [-0-9 ]{0,20}",
        any::<String>(),
    ], 0..12)) {
        let text = format!("# fe2dem packing text v1\n{}\n", lines.join("\n"));
        let _ = parse_xyr(&text, "f.xyr");
    }

    /// Random material TOML never panics; a parsed one is valid.
    #[test]
    fn fuzz_material_toml(key in prop_oneof![
        Just("material.density"), Just("material.contact_modulus"),
        Just("material.friction_angle"), Just("dem.damping"), Just("dem.dt"),
        Just("dem.steps_per_strain"), Just("material.bogus"), Just("x"),
    ], value in prop_oneof![
        Just("1e308".to_string()), Just("-1".to_string()), Just("nan".to_string()),
        Just("inf".to_string()), Just("9000000000000000000".to_string()),
        Just("\"text\"".to_string()), "[-+.0-9e]{1,12}", any::<String>(),
    ]) {
        let (table, k) = key.split_once('.').unwrap_or(("", key));
        let text = if table.is_empty() { format!("{k} = {value}\n") } else { format!("[{table}]\n{k} = {value}\n") };
        if let Ok(m) = MaterialFile::from_toml_str(&text) {
            prop_assert!(m.validate().is_ok());
        }
    }
}
