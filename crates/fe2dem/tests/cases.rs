//! The shipped case files (`cases/*.toml`) and prepared cells (`cases/cells/`):
//! every case file is read by `fe2dem run` itself (strict parsing, unknown
//! keys are errors) and runs one load step on a 1×1 mesh (4 Gauss points)
//! with its own cell, heterogeneity, material and Newton settings; the Table 2
//! cases carry the paper's σ3, cell, C̄ and heterogeneity.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fe2dem"))
}

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../cases")
        .canonicalize()
        .expect("the cases/ folder of the workspace")
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fe2dem-cases-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every `cases/*.toml`, sorted.
fn case_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(cases_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn read_table(path: &Path) -> toml::Table {
    let text = std::fs::read_to_string(path).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn table<'a>(t: &'a toml::Table, key: &str) -> &'a toml::Table {
    t.get(key)
        .and_then(|v| v.as_table())
        .unwrap_or_else(|| panic!("no [{key}] table"))
}

fn num(t: &toml::Table, key: &str) -> f64 {
    match t.get(key) {
        Some(toml::Value::Float(x)) => *x,
        Some(toml::Value::Integer(i)) => *i as f64,
        other => panic!("{key}: expected a number, found {other:?}"),
    }
}

/// The case reduced to a 1×1 mesh and one load step, its packing path made
/// absolute; everything else as shipped.
fn reduced(case: &Path) -> String {
    let mut t = read_table(case);
    let spec = t
        .entry("specimen")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .unwrap();
    spec.insert("nx".into(), toml::Value::Integer(1));
    spec.insert("ny".into(), toml::Value::Integer(1));
    let loading = t.get_mut("loading").unwrap().as_table_mut().unwrap();
    let de = loading
        .get("strain_per_step")
        .cloned()
        .unwrap_or(toml::Value::Float(1e-3));
    let hydrostatic = loading.get("kind").and_then(|k| k.as_str()) == Some("hydrostatic");
    let strain_control = loading.get("control").and_then(|k| k.as_str()) == Some("strain");
    if hydrostatic && strain_control {
        // One displacement step of strain_per_step on each axis.
        loading.insert("final_strain".into(), de);
    } else if hydrostatic {
        // One step of the pressure ramp, to the ramp's first increment.
        let p0 = loading["confining_pressure"].as_float().unwrap();
        let p1 = loading["final_pressure"].as_float().unwrap();
        let n = loading["steps"].as_integer().unwrap() as f64;
        loading.insert(
            "final_pressure".into(),
            toml::Value::Float(p0 + (p1 - p0) / n),
        );
        loading.insert("steps".into(), toml::Value::Integer(1));
    } else {
        loading.insert("axial_strain".into(), de);
    }
    let cell = t.get_mut("cell").unwrap().as_table_mut().unwrap();
    let packing = cell["packing"].as_str().unwrap().to_string();
    if !packing.starts_with("builtin:") {
        let abs = case.parent().unwrap().join(&packing);
        assert!(
            abs.exists(),
            "{}: packing {} does not exist",
            case.display(),
            abs.display()
        );
        cell.insert(
            "packing".into(),
            toml::Value::String(abs.to_str().unwrap().into()),
        );
    }
    toml::to_string(&t).unwrap()
}

#[test]
fn every_shipped_case_runs_one_step_on_a_1x1_mesh() {
    let files = case_files();
    assert!(files.len() >= 15, "found only {files:?}");
    let dir = tmpdir("run");
    for case in &files {
        let stem = case.file_stem().unwrap().to_str().unwrap();
        let small = dir.join(format!("{stem}.toml"));
        std::fs::write(&small, reduced(case)).unwrap();
        let out = dir.join(format!("out-{stem}"));
        let o = bin()
            .arg("run")
            .arg(&small)
            .arg("--out")
            .arg(&out)
            .args(["--threads", "2"])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: fe2dem run failed: {}",
            case.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        let global = std::fs::read_to_string(out.join("global.csv")).unwrap();
        let lines: Vec<&str> = global.lines().collect();
        assert_eq!(lines.len(), 2, "{}: global.csv {global}", case.display());
        assert!(lines[0].starts_with("step,eps1,"), "{}", lines[0]);
        assert!(lines[1].starts_with("1,"), "{}", lines[1]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Table 2: case, σ3 (MPa), cell, C̄ (GPa), heterogeneity kind.
const TABLE2: [(&str, f64, &str, f64, &str); 13] = [
    ("I", 10.0, "A_10MPa", 5.0, "gaussian"),
    ("II", 1.0, "A_1MPa", 5.0, "gaussian"),
    ("III", 10.0, "A_10MPa", 9.0, "homogeneous"),
    ("IV", 1.0, "A_1MPa", 5.0, "weak_points"),
    ("V", 2.0, "A_2MPa", 5.0, "weak_points"),
    ("VI", 5.0, "A_5MPa", 5.0, "weak_points"),
    ("VII", 7.5, "A_7.5MPa", 5.0, "weak_points"),
    ("VIII", 10.0, "A_10MPa", 5.0, "weak_points"),
    ("IX", 15.0, "A_15MPa", 5.0, "weak_points"),
    ("X", 20.0, "A_20MPa", 5.0, "weak_points"),
    ("XI", 10.0, "B_10MPa", 5.0, "homogeneous"),
    ("XII", 10.0, "B_10MPa", 5.0, "weak_points"),
    ("XIII", 100.0, "B_100MPa", 5.0, "weak_points"),
];

fn check_table2_case(path: &Path, row: (&str, f64, &str, f64, &str), n: i64) {
    let (roman, s3, cell, c, het) = row;
    let what = path.display();
    let t = read_table(path);
    assert_eq!(t["table2_case"].as_str(), Some(roman), "{what}");
    let spec = table(&t, "specimen");
    assert_eq!(num(spec, "width"), 0.05, "{what}");
    assert_eq!(num(spec, "height"), 0.05, "{what}");
    assert_eq!(spec["nx"].as_integer(), Some(n), "{what}");
    assert_eq!(spec["ny"].as_integer(), Some(n), "{what}");
    let l = table(&t, "loading");
    assert_eq!(num(l, "confining_pressure"), s3 * 1e6, "{what}");
    assert_eq!(num(l, "strain_per_step"), 1e-3, "{what}");
    assert_eq!(num(l, "axial_strain"), 0.06, "{what}");
    let packing = table(&t, "cell")["packing"].as_str().unwrap().to_string();
    assert_eq!(packing, format!("cells/{cell}.pack"), "{what}");
    let cohesion = match t.get("material") {
        None => 5e9,
        Some(m) => {
            let m = m.as_table().unwrap();
            // [material] replaces the packing's whole table: Table 1 values.
            for (k, v) in [
                ("density", 2650.0),
                ("thickness", 0.1),
                ("contact_modulus", 88e9),
                ("stiffness_ratio", 0.8),
                ("friction_angle", 30.0),
            ] {
                assert_eq!(num(m, k), v, "{what}: [material] {k}");
            }
            assert_eq!(num(m, "normal_cohesion"), num(m, "shear_cohesion"));
            num(m, "normal_cohesion")
        }
    };
    assert_eq!(cohesion, c * 1e9, "{what}");
    let h = table(&t, "heterogeneity");
    assert_eq!(h["kind"].as_str(), Some(het), "{what}");
    match het {
        "gaussian" => assert_eq!(num(h, "cv"), 0.05, "{what}"),
        "weak_points" => {
            assert_eq!(num(h, "strength"), 4.5e9, "{what}");
            assert!(h.get("points").is_none(), "{what}: the default pair");
        }
        _ => {}
    }
    let o = table(&t, "output");
    assert_eq!(o["every"].as_integer(), Some(5), "{what}");
    assert_eq!(o["checkpoint_every"].as_integer(), Some(1), "{what}");
    assert!(o["history_points"].as_array().unwrap().len() >= 2, "{what}");
    assert!(
        !o["snapshot_points"].as_array().unwrap().is_empty(),
        "{what}"
    );
}

#[test]
fn table2_cases_carry_the_papers_settings() {
    let dir = cases_dir();
    for row in TABLE2 {
        check_table2_case(&dir.join(format!("case_{}.toml", row.0)), row, 14);
    }
    check_table2_case(&dir.join("case_I_28x28.toml"), TABLE2[0], 28);
}

#[test]
fn mesh_study_uses_the_14x14_lattice_and_seed() {
    let dir = cases_dir();
    let coarse = read_table(&dir.join("case_I.toml"));
    let fine = read_table(&dir.join("case_I_28x28.toml"));
    let (hc, hf) = (
        table(&coarse, "heterogeneity"),
        table(&fine, "heterogeneity"),
    );
    assert_eq!(hc["seed"], hf["seed"]);
    assert_eq!(hc["cv"], hf["cv"]);
    // The 14×14 default spacing (half an element), written out in the 28×28 case.
    let a = 0.05 / 28.0;
    let spacing = hf["spacing"].as_array().unwrap();
    assert_eq!(spacing.len(), 2);
    for v in spacing {
        assert_eq!(v.as_float(), Some(a));
    }
    if let Some(s) = hc.get("spacing") {
        assert_eq!(s, &hf["spacing"]);
    }
    // Case II shares the field's seed.
    let ii = read_table(&dir.join("case_II.toml"));
    assert_eq!(table(&ii, "heterogeneity")["seed"], hc["seed"]);
}

#[test]
fn prepared_cells_are_small_and_read_back() {
    let cells = cases_dir().join("cells");
    let mut n = 0;
    for e in std::fs::read_dir(&cells).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "pack") {
            continue;
        }
        n += 1;
        let size = std::fs::metadata(&p).unwrap().len();
        assert!(size < 200_000, "{}: {size} bytes", p.display());
        let o = bin()
            .args(["rve", "info"])
            .arg(&p)
            .arg("--json")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let particles = v["particles"].as_u64().unwrap();
        // ~400 for the frictional benchmark cell, ~700 for the paper's.
        assert!((300..900).contains(&particles), "{}: {v}", p.display());
        let porosity = v["porosity"].as_f64().unwrap();
        assert!((0.15..0.45).contains(&porosity), "{}: {v}", p.display());
    }
    assert!(n >= 9, "only {n} cells in {}", cells.display());
}

/// "Converged means in equilibrium": accepting a step that is out of
/// balance is an opt-in for diagnosis, never a shipped setting. Every case
/// file is checked, so a case that sets `accept_unconverged = true` (or
/// turns the force test off) fails here. The one exception to the force
/// test is `bench_escript.toml`, which times the original code's own
/// problem as the original solves it (its displacement test).
#[test]
fn no_shipped_case_accepts_an_unconverged_step() {
    for case in case_files() {
        let t = read_table(&case);
        let Some(newton) = t.get("newton").and_then(|v| v.as_table()) else {
            continue;
        };
        assert_ne!(
            newton.get("accept_unconverged").and_then(|v| v.as_bool()),
            Some(true),
            "{} sets newton.accept_unconverged",
            case.display()
        );
        let timing_the_original = case.file_name().is_some_and(|n| n == "bench_escript.toml");
        if let Some(c) = newton.get("criterion").and_then(|v| v.as_str())
            && !timing_the_original
        {
            assert!(
                c == "force" || c == "both",
                "{}: criterion = {c:?} does not test the force ratio",
                case.display()
            );
        }
    }
}
