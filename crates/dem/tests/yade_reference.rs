//! Against YADE: the bonded type-A cell of `tests/data/yade-rve-A` (the YADE
//! reference data supplied with the project brief) deformed with
//! L = diag(0, −1 /s) at dt = 1e-6 s reproduces YADE's `biaxial_fixed.csv`.
//! The cell physics (`docs/model.md`, "The DEM cell") agrees with YADE to about
//! four digits up to 0.8 % axial strain, so the 0.5 % tolerance on σ1 and σ3
//! leaves room only for round-off and step-order details, not for a bug
//! (e.g. dropping the affine relative velocity makes the cell ≈ 10 % soft).

use dem::homogenize;
use dem::io::xyr::read_xyr;
use dem::material::MaterialFile;
use dem::packing::rve_from_xyr;
use dem::{Rve, Stepper};
use nalgebra::Matrix2;
use std::path::PathBuf;

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/yade-rve-A")
}

fn load_reference() -> Rve {
    let dir = reference_dir();
    let xyr = read_xyr(&dir.join("packing.xyr")).expect("reference packing");
    let mat = MaterialFile::from_toml_str(
        &std::fs::read_to_string(dir.join("material.toml")).expect("reference material.toml"),
    )
    .expect("reference material");
    rve_from_xyr(&xyr, mat.material, mat.dem, false, "packing.xyr").expect("import")
}

struct Row {
    iter: u64,
    eps_eng: f64,
    sigma1: f64,
    sigma3: f64,
    n_broken: u64,
}

fn reference_rows() -> Vec<Row> {
    let text = std::fs::read_to_string(reference_dir().join("biaxial_fixed.csv")).unwrap();
    let mut rows = Vec::new();
    for line in text.lines() {
        if line.starts_with('#') || line.starts_with("iter") || line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line.split(',').map(|t| t.trim().parse().unwrap()).collect();
        rows.push(Row {
            iter: v[0] as u64,
            eps_eng: v[5],
            sigma1: v[6],
            sigma3: v[7],
            n_broken: v[14] as u64,
        });
    }
    rows
}

#[test]
fn reference_state_imports_balanced() {
    let rve = load_reference();
    let s = homogenize::summary(&rve);
    assert_eq!(s.particles, 691);
    assert_eq!(s.bonds, 1155);
    assert_eq!(s.contacts, 1155);
    // YADE: σxx = 9.999 MPa, σyy = 9.995 MPa, σxy = +0.35 MPa, porosity 0.3832.
    assert!((s.stress[0][0] - 9.999e6).abs() < 5e3, "{:?}", s.stress);
    assert!((s.stress[1][1] - 9.995e6).abs() < 5e3, "{:?}", s.stress);
    assert!((s.stress[0][1] - 0.35e6).abs() < 5e3, "{:?}", s.stress);
    assert!((s.porosity - 0.3832).abs() < 1e-4);
    // Balanced only if the shear history was read with the right sign and frame.
    assert!(s.unbalanced < 1e-4, "unbalanced ratio {}", s.unbalanced);
}

#[test]
fn biaxial_fixed_matches_yade() {
    let mut rve = load_reference();
    assert_eq!(rve.dt, 1e-6);
    rve.cell.vel_grad = Matrix2::new(0.0, 0.0, 0.0, -1.0);
    let ly0 = rve.cell.h[(1, 1)];
    let rows = reference_rows();
    let first_break_yade = rows
        .iter()
        .find(|r| r.n_broken > 0)
        .map(|r| r.iter)
        .unwrap();
    let mut stepper = Stepper::new();
    let mut first_break = None;
    let mut worst: f64 = 0.0;
    for row in rows.iter().take_while(|r| r.iter <= 12_000) {
        while rve.steps < row.iter {
            stepper.step(&mut rve);
            if first_break.is_none() && rve.breaks.total() > 0 {
                first_break = Some(rve.steps);
            }
        }
        if row.eps_eng > 0.008 || row.iter == 0 {
            continue;
        }
        let eps = 1.0 - rve.cell.h[(1, 1)] / ly0;
        assert!(
            (eps - row.eps_eng).abs() < 1e-9,
            "strain bookkeeping: {eps} vs {}",
            row.eps_eng
        );
        let s = homogenize::stress(&rve);
        let e1 = (s[(1, 1)] - row.sigma1).abs() / row.sigma1;
        let e3 = (s[(0, 0)] - row.sigma3).abs() / row.sigma3;
        worst = worst.max(e1).max(e3);
        assert!(
            e1 < 5e-3 && e3 < 5e-3,
            "step {}: sigma1 {} vs YADE {}, sigma3 {} vs {}",
            row.iter,
            s[(1, 1)],
            row.sigma1,
            s[(0, 0)],
            row.sigma3
        );
    }
    eprintln!("worst relative stress gap up to 0.8 %: {worst:.2e}");
    let fb = first_break.expect("a bond breaks before 1.2 % strain") as f64;
    eprintln!("first break: fe2dem step {fb}, YADE row {first_break_yade}");
    // YADE's CSV has a row every 100 steps: its first break lies in (row−100, row].
    assert!((fb - first_break_yade as f64).abs() <= 0.1 * first_break_yade as f64);
}
