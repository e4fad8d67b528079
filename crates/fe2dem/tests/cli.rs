//! The command line as scripts see it: exit statuses, error messages that
//! name the line/key, `--json` output, the bench's last line.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fe2dem"))
}

fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../dem/tests/data/yade-rve-A")
        .join(name)
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fe2dem-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn info_json_of_reference_cell() {
    let out = bin()
        .args(["rve", "info", "--json", "--material"])
        .arg(reference("material.toml"))
        .arg(reference("packing.xyr"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    assert_eq!(v["particles"], 691);
    assert_eq!(v["bonds"], 1155);
    assert_eq!(v["contacts"], 1155);
    assert_eq!(v["thickness"], 0.1);
    let sxx = v["stress"][0][0].as_f64().unwrap();
    assert!((sxx - 9.999e6).abs() < 1e4, "σxx {sxx}");
}

#[test]
fn import_export_round_trip_keeps_the_packing() {
    let d = tmpdir("roundtrip");
    let pack = d.join("a.pack");
    let xyr = d.join("a.xyr");
    let st = bin()
        .args(["rve", "import"])
        .arg(reference("packing.xyr"))
        .arg("--material")
        .arg(reference("material.toml"))
        .arg("--out")
        .arg(&pack)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let st = bin()
        .args(["rve", "export"])
        .arg(&pack)
        .arg("--out")
        .arg(&xyr)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let a = dem::io::read_xyr(&reference("packing.xyr")).unwrap();
    let b = dem::io::read_xyr(&xyr).unwrap();
    assert_eq!(a.disks.len(), b.disks.len());
    // Positions, radii and the cell are exact; the disks are not wrapped here
    // because the reference cell's disks are inside it already.
    for (p, q) in a.disks.iter().zip(&b.disks) {
        assert_eq!(p, q);
    }
    assert_eq!(a.cell, b.cell);
    assert_eq!(a.bonds.len(), b.bonds.len());
}

#[test]
fn malformed_packing_is_exit_2_with_line() {
    let d = tmpdir("bad");
    let f = d.join("bad.xyr");
    std::fs::write(
        &f,
        "# fe2dem packing text v1\ncell 1 0 0 1\nthickness 0.1\n0.5 0.5 -0.01\n",
    )
    .unwrap();
    let out = bin().args(["rve", "info"]).arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(":4:") && err.contains("radius"), "{err}");
}

#[test]
fn unknown_material_key_is_exit_2_naming_key() {
    let d = tmpdir("mat");
    let m = d.join("m.toml");
    std::fs::write(&m, "[material]\ndensity = 2650.0\nfriction = 30.0\n").unwrap();
    let out = bin()
        .args(["rve", "info", "--material"])
        .arg(&m)
        .arg(reference("packing.xyr"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("friction") && err.contains("line 3"), "{err}");
}

#[test]
fn wrong_pack_version_is_exit_2() {
    let d = tmpdir("ver");
    let f = d.join("x.pack");
    let mut bytes = b"FE2DEMPK".to_vec();
    bytes.extend_from_slice(&99u32.to_le_bytes());
    bytes.extend_from_slice(&[0u8; 16]);
    std::fs::write(&f, bytes).unwrap();
    let out = bin().args(["rve", "info"]).arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("version 99"));
}

#[test]
fn bench_dem_last_line() {
    let out = bin()
        .args(["bench", "dem", "--steps", "200"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap();
    let (name, value) = last.split_once(": ").unwrap();
    assert_eq!(name, "particle-steps/s");
    assert!(value.parse::<f64>().unwrap() > 0.0);
}

/// The command exited 0 (else its stderr is the failure message).
fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn shipped_material(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../cases/materials")
        .join(name)
}

/// `rve import FILE.xyr --material cases/materials/parallel_bond.toml`
/// makes a parallel-bond cell: the law and the bond keys are the file's,
/// every `bond` line a parallel bond with its scattered strengths (Pa, not
/// the bonded linear law's N), and `rve test biaxial` runs on it.
#[test]
fn import_with_the_parallel_bond_material() {
    let d = tmpdir("pbimport");
    let pack = d.join("pb.pack");
    let out = bin()
        .args(["rve", "import"])
        .arg(reference("packing.xyr"))
        .arg("--material")
        .arg(shipped_material("parallel_bond.toml"))
        .arg("--out")
        .arg(&pack)
        .output()
        .unwrap();
    assert_success(&out);
    let rve = dem::packing::decode_pack(&std::fs::read(&pack).unwrap(), "pb.pack").unwrap();
    assert_eq!(rve.material.law, dem::material::Law::ParallelBond);
    assert_eq!(rve.material.bond_modulus, 4e9);
    let bonded: Vec<usize> = (0..rve.pairs.len())
        .filter(|&p| rve.pairs.state[p] == dem::PairState::Bonded)
        .collect();
    assert_eq!(bonded.len(), 1155);
    // σ̄_c = 1.1e8 Pa with a 10 % scatter: every strength within 6
    // standard deviations, and not all equal.
    for &p in &bonded {
        assert!(
            (rve.pairs.an[p] / 1.1e8 - 1.0).abs() < 0.6,
            "{}",
            rve.pairs.an[p]
        );
    }
    assert!(
        bonded
            .iter()
            .any(|&p| rve.pairs.an[p] != rve.pairs.an[bonded[0]])
    );
    let biax = d.join("biax");
    let out = bin()
        .args(["rve", "test", "biaxial", "--packing"])
        .arg(&pack)
        .args(["--sigma3", "1e6", "--axial-strain", "0.002", "--out"])
        .arg(&biax)
        .output()
        .unwrap();
    assert_success(&out);
    assert!(biax.join("curve.csv").exists());
}

/// A misspelt law is exit 2 naming the key and its line.
#[test]
fn unknown_law_is_exit_2_naming_key_and_line() {
    let d = tmpdir("badlaw");
    let m = d.join("m.toml");
    let text = std::fs::read_to_string(shipped_material("parallel_bond.toml")).unwrap();
    let line = text.lines().position(|l| l.starts_with("law")).unwrap() + 1;
    std::fs::write(&m, text.replace("\"parallel_bond\"", "\"parallel_bonds\"")).unwrap();
    let out = bin()
        .args(["rve", "import"])
        .arg(reference("packing.xyr"))
        .arg("--material")
        .arg(&m)
        .arg("--out")
        .arg(d.join("x.pack"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("law") && err.contains(&format!("line {line}")),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}
