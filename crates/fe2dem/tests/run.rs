//! The multiscale run as a user drives it: kill-and-resume identity,
//! thread-count determinism, and case-file typos named with key and line.
//! A 1×1 mesh (4 Gauss points) of small lattice cells keeps each run to seconds.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fe2dem"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fe2dem-run-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small cemented cell (80 disks) written as `.pack`, and a case using it.
fn small_case(dir: &Path, steps: usize) -> PathBuf {
    let rve = multiscale::lattice_cell(
        &multiscale::LatticeCell::default(),
        dem::Material::default(),
        dem::DemSettings {
            damping: 0.2,
            ..Default::default()
        },
    );
    dem::packing::save_pack(&rve, &dir.join("cell.pack")).unwrap();
    let case = format!(
        r#"name = "small"
[specimen]
width = 0.05
height = 0.05
nx = 1
ny = 1
[loading]
kind = "biaxial"
confining_pressure = 10e6
strain_per_step = 1e-3
axial_strain = {axial}
[cell]
packing = "cell.pack"
consolidate = true
[heterogeneity]
kind = "gaussian"
cv = 0.05
seed = 3
[newton]
criterion = "force"
force_tolerance = 1e-3
[output]
every = 1
checkpoint_every = 1
history_points = [[0.01, 0.01]]
snapshot_points = [[0.01, 0.01]]
snapshot_every = 2
"#,
        axial = steps as f64 * 1e-3
    );
    let p = dir.join("small.toml");
    std::fs::write(&p, case).unwrap();
    p
}

fn run(case: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let o = bin()
        .arg("run")
        .arg(case)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Files a rerun must reproduce byte for byte (no wall time in them).
/// `fe2dem run` on the one-step small case with `from` replaced by `to`.
fn run_edited(tag: &str, from: &str, to: &str) -> std::process::Output {
    let d = tmpdir(tag);
    let case = small_case(&d, 1);
    let text = std::fs::read_to_string(&case).unwrap().replace(from, to);
    std::fs::write(&case, text).unwrap();
    bin()
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap()
}

fn compared_files(out: &Path) -> Vec<PathBuf> {
    let mut v = vec![out.join("global.csv"), out.join("fields.pvd")];
    for sub in ["gauss", "history", "fields"] {
        let mut names: Vec<PathBuf> = std::fs::read_dir(out.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        v.extend(names);
    }
    v
}

fn assert_same_outputs(a: &Path, b: &Path) {
    let fa = compared_files(a);
    let fb = compared_files(b);
    assert_eq!(
        fa.iter()
            .map(|p| p.file_name().unwrap().to_owned())
            .collect::<Vec<_>>(),
        fb.iter()
            .map(|p| p.file_name().unwrap().to_owned())
            .collect::<Vec<_>>()
    );
    for (x, y) in fa.iter().zip(&fb) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs from {}",
            x.display(),
            y.display()
        );
    }
}

#[test]
fn kill_and_resume_gives_the_uninterrupted_result() {
    let d = tmpdir("resume");
    let case = small_case(&d, 4);
    let full = d.join("full");
    run(&case, &full, &["--threads", "2"]);
    let global = std::fs::read_to_string(full.join("global.csv")).unwrap();
    assert_eq!(global.lines().count(), 5, "{global}");
    let part = d.join("part");
    run(&case, &part, &["--threads", "2", "--stop-after", "2"]);
    assert_eq!(
        std::fs::read_to_string(part.join("global.csv"))
            .unwrap()
            .lines()
            .count(),
        3
    );
    run(&case, &part, &["--threads", "2", "--resume"]);
    assert_same_outputs(&full, &part);
}

#[test]
fn thread_count_does_not_change_a_bit() {
    let d = tmpdir("threads");
    let case = small_case(&d, 3);
    run(&case, &d.join("t1"), &["--threads", "1"]);
    run(&case, &d.join("t2"), &["--threads", "2"]);
    assert_same_outputs(&d.join("t1"), &d.join("t2"));
}

#[test]
fn case_typo_names_key_and_line() {
    let o = run_edited("typo", "confining_pressure", "confinig_pressure");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("confinig_pressure") && err.contains("line 9"),
        "{err}"
    );
}

#[test]
fn impossible_parameter_is_exit_2() {
    let o = run_edited("param", "nx = 1", "nx = 0");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("nx") && err.contains("line 5"), "{err}");
}

/// A hydrostatic ramp: the bottom reaction (σ1) follows the applied
/// pressure at every step (equilibrium; 1 % covers the Newton force
/// tolerance of the case), and q stays small against p.
#[test]
fn hydrostatic_ramp_follows_the_pressure() {
    let d = tmpdir("hydro");
    let case = small_case(&d, 1);
    let text = std::fs::read_to_string(&case)
        .unwrap()
        .replace(
            "kind = \"biaxial\"",
            "kind = \"hydrostatic\"\nfinal_pressure = 14e6\nsteps = 4",
        )
        .replace("axial_strain = 0.001\n", "");
    std::fs::write(&case, text).unwrap();
    let out = d.join("o");
    run(&case, &out, &["--threads", "2", "--no-report"]);
    let g = std::fs::read_to_string(out.join("global.csv")).unwrap();
    let rows: Vec<Vec<f64>> = g
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|t| t.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4);
    for (k, r) in rows.iter().enumerate() {
        let p = 10e6 + 1e6 * (k + 1) as f64;
        let (sigma1, sigma3) = (r[5], r[6]);
        assert!(
            (sigma1 - p).abs() / p < 1e-2,
            "step {}: sigma1 {sigma1} vs p {p}",
            k + 1
        );
        assert!(
            (sigma3 - p).abs() / p < 1e-2,
            "step {}: sigma3 {sigma3} vs p {p}",
            k + 1
        );
    }
}

fn global_rows(out: &Path) -> Vec<Vec<f64>> {
    let g = std::fs::read_to_string(out.join("global.csv")).unwrap();
    g.lines()
        .skip(1)
        .map(|l| l.split(',').map(|t| t.parse().unwrap()).collect())
        .collect()
}

/// Hydrostatic strain control on DEM cells: both axes shorten by the
/// prescribed strain at every step (ε1 = ε3 = kΔε: the top and right edges
/// are displaced, the bottom and left edges held), the specimen's p rises
/// from the cells' σ3 and the two reactions stay close (q small against p:
/// the cells are nearly isotropic, the field is heterogeneous).
#[test]
fn hydrostatic_strain_control_shortens_both_axes_equally() {
    let d = tmpdir("hydro-strain");
    let case = small_case(&d, 1);
    let text = std::fs::read_to_string(&case)
        .unwrap()
        .replace(
            "kind = \"biaxial\"",
            "kind = \"hydrostatic\"\ncontrol = \"strain\"\nfinal_strain = 0.002",
        )
        .replace("axial_strain = 0.001\n", "");
    std::fs::write(&case, text).unwrap();
    let out = d.join("o");
    run(&case, &out, &["--threads", "2", "--no-report"]);
    let rows = global_rows(&out);
    assert_eq!(rows.len(), 2);
    let mut p_prev = 10e6;
    for (k, r) in rows.iter().enumerate() {
        let eps = 1e-3 * (k + 1) as f64;
        let (eps1, eps3, eps_v) = (r[1], r[2], r[3]);
        let (sigma1, sigma3, p, q) = (r[5], r[6], r[7], r[8]);
        println!(
            "step {}: eps1 {eps1:e} eps3 {eps3:e} sigma1 {sigma1:e} sigma3 {sigma3:e} q {q:e}",
            k + 1
        );
        assert!((eps1 - eps).abs() < 1e-12, "eps1 {eps1}");
        assert!((eps3 - eps).abs() < 1e-12, "eps3 {eps3}");
        assert!((eps_v - (1.0 - (1.0 - eps) * (1.0 - eps))).abs() < 1e-12);
        assert!(p > p_prev, "step {}: p {p} not above {p_prev}", k + 1);
        assert!(q.abs() < 0.1 * p, "step {}: q {q} vs p {p}", k + 1);
        assert_eq!(p, 0.5 * (sigma1 + sigma3));
        p_prev = p;
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The same loading on an `[elastic]` case: p = σ3 + (λ + μ) · 2ε, the
/// plane-strain bulk modulus against the volumetric strain 2ε (small
/// strain; the updated-Lagrangian run differs by O(ε) = 0.3 %, hence 1 %),
/// q = 0 to round-off (a homogeneous field).
#[test]
fn elastic_hydrostatic_strain_gives_the_plane_strain_bulk_modulus() {
    let d = tmpdir("elastic-hydro-strain");
    let case = d.join("el.toml");
    let text = r#"name = "el"
[specimen]
width = 0.05
height = 0.04
nx = 2
ny = 2
[loading]
kind = "hydrostatic"
control = "strain"
confining_pressure = 1e6
strain_per_step = 1e-3
final_strain = 3e-3
[elastic]
young = 1e9
poisson = 0.25
[newton]
criterion = "force"
force_tolerance = 1e-8
aitken = false
"#;
    std::fs::write(&case, text).unwrap();
    let out = d.join("o");
    run(&case, &out, &["--no-report"]);
    let rows = global_rows(&out);
    assert_eq!(rows.len(), 3);
    let (e, nu) = (1e9, 0.25);
    let (lambda, mu) = (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    );
    for (k, r) in rows.iter().enumerate() {
        let eps = 1e-3 * (k + 1) as f64;
        let (p, q) = (r[7], r[8]);
        let expected = 1e6 + (lambda + mu) * 2.0 * eps;
        assert!(
            (p - expected).abs() / expected < 1e-2,
            "p {p} vs {expected}"
        );
        assert!(q.abs() < 1e-9 * p, "q {q}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// An `[elastic]` case runs in a blink and gives the plane-strain biaxial
/// answer q = E ε1 / (1 − ν²) (small strain; the updated-Lagrangian
/// hypoelastic law departs from it at O(ε1) ≈ 0.3 % here, hence 1 %).
#[test]
fn elastic_case_gives_the_plane_strain_modulus() {
    let d = tmpdir("elastic");
    let case = d.join("el.toml");
    let text = r#"name = "el"
[specimen]
width = 0.05
height = 0.05
nx = 2
ny = 2
[loading]
kind = "biaxial"
confining_pressure = 1e6
strain_per_step = 1e-3
axial_strain = 3e-3
[elastic]
young = 1e9
poisson = 0.25
[newton]
criterion = "force"
force_tolerance = 1e-8
aitken = false
"#;
    std::fs::write(&case, text).unwrap();
    let out = d.join("o");
    run(&case, &out, &["--no-report"]);
    let g = std::fs::read_to_string(out.join("global.csv")).unwrap();
    let last: Vec<f64> = g
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|t| t.parse().unwrap())
        .collect();
    let (eps1, q) = (last[1], last[8]);
    let expected = 1e9 * eps1 / (1.0 - 0.25f64 * 0.25);
    assert!(
        (q - expected).abs() / expected < 1e-2,
        "q {q} vs {expected}"
    );

    // [cell] and [elastic] together: an error naming the table.
    let both = format!("{text}[cell]\npacking = \"x.pack\"\n");
    std::fs::write(&case, both).unwrap();
    let o = bin()
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(d.join("o2"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("either [cell] or [elastic]"));
}
