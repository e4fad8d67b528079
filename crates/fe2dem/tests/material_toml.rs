//! Material table (TOML): defaults, the reference file, and error messages.

use dem::error::InputError;
use dem::material::{DemSettings, Material, MaterialFile};
use fe2dem::toml_lines::{key_line, load_material_file, parse_material_toml};
use std::path::PathBuf;

fn reference_file(name: &str) -> Option<PathBuf> {
    // The YADE reference cell ships with the binary (assets/yade-rve-A), so
    // that these tests always run (never skip) on a fresh clone.
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/yade-rve-A")
        .join(name);
    assert!(p.is_file(), "reference file {} missing", p.display());
    Some(p)
}

#[test]
fn defaults() {
    let m = Material::default();
    assert_eq!(m.density, 2650.0);
    assert_eq!(m.thickness, 0.1);
    assert_eq!(m.contact_modulus, 88e9);
    assert_eq!(m.stiffness_ratio, 0.8);
    assert_eq!(m.friction_angle, 30.0);
    assert_eq!(m.normal_cohesion, 5e9);
    assert_eq!(m.shear_cohesion, 5e9);
    assert!((m.tan_phi() - 30f64.to_radians().tan()).abs() < 1e-15);
    let d = DemSettings::default();
    assert_eq!(d.damping, 0.1);
    assert_eq!(d.dt, 0.0);
    assert_eq!(d.dt_safety, 0.3);
    assert_eq!(d.steps_per_strain, 1e5);
    assert!(m.validate().is_ok() && d.validate().is_ok());
    assert_eq!(
        parse_material_toml("", "empty").unwrap(),
        MaterialFile::default()
    );
    assert_eq!(
        parse_material_toml("[material]\n[dem]\n", "e").unwrap(),
        MaterialFile::default()
    );
}

#[test]
fn reference_material_parses() {
    let Some(path) = reference_file("material.toml") else {
        eprintln!("SKIPPED: reference/yade-rve-A/material.toml not found");
        return;
    };
    let f = load_material_file(&path).unwrap();
    assert_eq!(f.material, Material::default());
    assert_eq!(f.dem.damping, 0.2);
    assert_eq!(f.dem.dt, 1e-6);
    assert_eq!(f.dem.dt_safety, 0.3);
    assert_eq!(f.dem.steps_per_strain, 1e5);
}

#[test]
fn integers_and_partial_tables() {
    let f = parse_material_toml(
        "[dem]\nsteps_per_strain = 200000\n[material]\ndensity = 2000\n",
        "m",
    )
    .unwrap();
    assert_eq!(f.dem.steps_per_strain, 2e5);
    assert_eq!(f.material.density, 2000.0);
    assert_eq!(f.material.thickness, 0.1);
}

#[track_caller]
fn expect_key_err(text: &str, key: &str, line: usize, words: &[&str]) {
    let err = parse_material_toml(text, "m.toml").expect_err("should fail");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("m.toml: line {line}: key `{key}`: ")),
        "expected line {line}, key {key}: {msg}"
    );
    assert!(matches!(err, InputError::Key { .. }), "{msg}");
    for w in words {
        assert!(msg.contains(w), "expected `{w}` in: {msg}");
    }
}

#[test]
fn unknown_keys_and_tables() {
    expect_key_err(
        "[material]\ndensity = 2650.0\nxyz = 1\n",
        "material.xyz",
        3,
        &["unknown key `xyz` in [material]", "density"],
    );
    expect_key_err(
        "# c\n[dem]\ndamping = 0.2\n\n  dampnig = 0.1 # typo\n",
        "dem.dampnig",
        5,
        &["unknown key `dampnig` in [dem]"],
    );
    expect_key_err(
        "[material]\ndensity = 2650.0\n[mesh]\nx = 1\n",
        "mesh",
        3,
        &["unknown table `mesh`"],
    );
    expect_key_err(
        "top = 1\n[material]\n",
        "top",
        1,
        &["unknown key `top` in the top level"],
    );
}

#[test]
fn wrong_types_and_syntax() {
    expect_key_err(
        "[material]\n\ndensity = \"heavy\"\n",
        "material.density",
        3,
        &["invalid type"],
    );
    expect_key_err("[dem]\ndt = true\n", "dem.dt", 2, &["invalid type"]);
    // Syntax errors: the line of the problem (and the key, when on a key line).
    let err = parse_material_toml("[material]\ndensity = = 3\n", "m.toml").unwrap_err();
    assert_eq!(err.line(), Some(2), "{err}");
    assert!(err.to_string().contains("line 2"), "{err}");
    let err = parse_material_toml("[material]\n\n[material\n", "m.toml").unwrap_err();
    assert_eq!(err.line(), Some(3), "{err}");
    assert!(err.to_string().starts_with("m.toml:3: "), "{err}");
    let err = parse_material_toml("[material]\ndensity = 1\ndensity = 2\n", "m.toml").unwrap_err();
    assert_eq!(err.line(), Some(3), "{err}");
    assert!(err.to_string().contains("duplicate"), "{err}");
}

#[test]
fn validation_errors() {
    expect_key_err(
        "[material]\ndensity = -2650.0\n",
        "material.density",
        2,
        &["> 0", "-2650"],
    );
    let cases: &[(&str, &str, &str)] = &[
        ("material", "thickness = 0", "> 0"),
        ("material", "contact_modulus = 0.0", "> 0"),
        ("material", "stiffness_ratio = -0.1", ">= 0"),
        ("material", "friction_angle = 90", "[0, 90)"),
        ("material", "friction_angle = -1", "[0, 90)"),
        ("material", "normal_cohesion = -1", ">= 0"),
        ("material", "shear_cohesion = -1e9", ">= 0"),
        ("material", "density = nan", "finite"),
        ("material", "contact_modulus = inf", "finite"),
        ("dem", "damping = 1.0", "[0, 1)"),
        ("dem", "damping = -0.1", "[0, 1)"),
        ("dem", "dt = -1e-6", ">= 0"),
        ("dem", "dt = inf", "finite"),
        ("dem", "dt_safety = 0", "(0, 1]"),
        ("dem", "dt_safety = 1.5", "(0, 1]"),
        ("dem", "steps_per_strain = 0.5", "[1, 1e12]"),
        ("dem", "steps_per_strain = 1e18", "[1, 1e12]"),
    ];
    for (table, line, word) in cases {
        let key = line.split(' ').next().unwrap();
        let text = format!("# header\n[{table}]\n\n{line}\n");
        expect_key_err(&text, &format!("{table}.{key}"), 4, &[word]);
    }
    // Edge values that are allowed.
    parse_material_toml(
        "[material]\nstiffness_ratio = 0\nfriction_angle = 0\nnormal_cohesion = 0\nshear_cohesion = 0\n\
         [dem]\ndamping = 0\ndt_safety = 1\nsteps_per_strain = 1\n",
        "ok",
    )
    .unwrap();
}

#[test]
fn key_line_finds_keys() {
    let text = "title = \"x\"\n[case]\ndensity = 1\n[material]\n  density=2\n\"shear_cohesion\" = 3\n\
                [rve . material]\ndensity = 4\n";
    assert_eq!(key_line(text, "material", "density"), Some(5));
    assert_eq!(key_line(text, "material", "shear_cohesion"), Some(6));
    assert_eq!(key_line(text, "case", "density"), Some(3));
    assert_eq!(key_line(text, "rve.material", "density"), Some(8));
    assert_eq!(key_line(text, "", "title"), Some(1));
    assert_eq!(key_line(text, "material", "thickness"), None);
    assert_eq!(
        key_line("material.density = 3\n", "material", "density"),
        Some(1)
    );
    // Validation of a dotted-key file finds the line too.
    let err = parse_material_toml("a = 1\n", "m").unwrap_err();
    assert!(err.to_string().contains("line 1"));
    let err = parse_material_toml("\nmaterial.density = -3\n", "m").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("m: line 2: key `material.density`"),
        "{err}"
    );
    // Inline table: falls back to the table's line.
    let err = parse_material_toml("\n\nmaterial = { density = -3 }\n", "m").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("m: line 3: key `material.density`"),
        "{err}"
    );
}

#[test]
fn messages_read_well() {
    for text in [
        "[material]\nxyz = 1\n",
        "[mesh]\n",
        "[material]\ndensity = \"heavy\"\n",
        "[material]\ndensity = 1\ndensity = 2\n",
        "[material]\n\n[material\n",
        "[dem]\ndt_safety = 2\n",
    ] {
        eprintln!("{}", parse_material_toml(text, "m.toml").unwrap_err());
    }
}

#[test]
fn missing_file_is_io_error() {
    let err = load_material_file(std::path::Path::new("/nonexistent/m.toml")).unwrap_err();
    assert!(matches!(err, InputError::Io { .. }));
    assert!(err.to_string().starts_with("/nonexistent/m.toml: "));
}
