//! Controllers and single-cell tests (issue 3): the servo reaches its
//! targets, fails cleanly on a too-small budget, mixed control holds σ3,
//! the fixed-lateral test reproduces YADE's curve, and the P*/C* criteria
//! and envelope fits on synthetic data.

use dem::control::{self, ControlError, ServoSettings};
use dem::homogenize;
use dem::io::xyr::read_xyr;
use dem::labtest::{self, BiaxOptions, Lateral, Row};
use dem::material::MaterialFile;
use dem::packing::rve_from_xyr;
use dem::prepare::{CellType, Recipe, prepare, random_cloud};
use dem::{Rve, Stepper};
use std::path::PathBuf;

fn small_recipe(p: f64) -> Recipe {
    let mut r = Recipe::new(CellType::A, p, 11);
    r.particles = 150;
    r.large_fraction = 0.0;
    r
}

#[test]
fn servo_reaches_isotropic_and_anisotropic_targets() {
    let r = small_recipe(1e6);
    let mut rve = random_cloud(&r).unwrap();
    let mut st = Stepper::new();
    let s = ServoSettings {
        tol_stress: 1e-3,
        tol_unbalanced: 1e-3,
        ..ServoSettings::default()
    };
    let rep = control::isotropic(&mut rve, &mut st, 1e6, s).expect("isotropic servo");
    let sig = homogenize::stress(&rve);
    for a in 0..2 {
        assert!((sig[(a, a)] - 1e6).abs() <= 1e-3 * 1e6, "{sig}");
    }
    assert!(homogenize::unbalanced_ratio(&rve) < 1e-3);
    assert!(rep.unbalanced < 1e-3 && rep.stress_error < 1e-3);
    assert_eq!(rve.cell.vel_grad, nalgebra::Matrix2::zeros());
    // Different targets per axis on the same cell.
    control::servo(&mut rve, &mut st, [Some(1.5e6), Some(2.5e6)], s).expect("anisotropic");
    let sig = homogenize::stress(&rve);
    assert!((sig[(0, 0)] - 1.5e6).abs() <= 1.5e3, "{sig}");
    assert!((sig[(1, 1)] - 2.5e6).abs() <= 2.5e3, "{sig}");
}

#[test]
fn servo_stops_with_the_state_reached() {
    let r = small_recipe(1e6);
    let mut rve = random_cloud(&r).unwrap();
    let mut st = Stepper::new();
    let s = ServoSettings {
        max_steps: 500,
        ..ServoSettings::default()
    };
    match control::isotropic(&mut rve, &mut st, 1e6, s) {
        Err(ControlError::NotConverged {
            steps, porosity, ..
        }) => {
            assert_eq!(steps, 500);
            assert!((porosity - homogenize::porosity(&rve)).abs() < 1e-12);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

#[test]
fn drained_biaxial_holds_sigma3() {
    let (mut rve, _) = prepare(&small_recipe(2e6), &mut |_| {}).unwrap();
    // Consolidate from 2 to 1 MPa, then shear to 1.5 % at constant σ3.
    let opts = BiaxOptions::new(Lateral::Servo(1e6), 0.015);
    let res = labtest::biaxial(&mut rve, &opts, None, &mut |_| {}).unwrap();
    assert!(res.consolidation.is_some());
    let first = res.rows[0];
    assert!((first.sigma3 - 1e6).abs() < 2e-3 * 1e6, "{first:?}");
    assert!((first.sigma1 - 1e6).abs() < 2e-3 * 1e6, "{first:?}");
    let last = res.rows.last().unwrap();
    assert!(last.eps1 >= 0.015 && last.eps1 < 0.0151, "{}", last.eps1);
    assert!(last.q > 0.5e6, "the cell carries deviatoric load: {last:?}");
    // σ3 within 2 % while the bonds are intact (the start-up transient of a
    // 150-disk cell), and within 0.5 % on average over the test.
    let err = |r: &Row| (r.sigma3 - 1e6).abs() / 1e6;
    for r in res.rows.iter().take_while(|r| r.debonded == 0) {
        assert!(err(r) < 2e-2, "sigma3 {} at eps1 {}", r.sigma3, r.eps1);
    }
    let mean = res.rows.iter().map(err).sum::<f64>() / res.rows.len() as f64;
    eprintln!(
        "sigma3 error: mean {mean:.2e}, largest {:.2e}",
        res.sigma3_error
    );
    assert!(mean < 5e-3, "mean sigma3 error {mean}");
}

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/yade-rve-A")
}

fn load_reference() -> Rve {
    let dir = reference_dir();
    let xyr = read_xyr(&dir.join("packing.xyr")).unwrap();
    let mat = MaterialFile::from_toml_str(
        &std::fs::read_to_string(dir.join("material.toml")).expect("reference material.toml"),
    )
    .unwrap();
    rve_from_xyr(&xyr, mat.material, mat.dem, false, "packing.xyr").unwrap()
}

#[test]
fn fixed_lateral_test_reproduces_yade() {
    let mut rve = load_reference();
    let mut opts = BiaxOptions::new(Lateral::Fixed, 0.008);
    opts.rate = 1.0;
    let res = labtest::biaxial(&mut rve, &opts, None, &mut |_| {}).unwrap();
    assert!(res.consolidation.is_none());
    let text = std::fs::read_to_string(reference_dir().join("biaxial_fixed.csv")).unwrap();
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("iter"))
    {
        let v: Vec<f64> = line.split(',').map(|t| t.trim().parse().unwrap()).collect();
        let (eps, s1, s3) = (v[5], v[6], v[7]);
        if eps == 0.0 || eps > 0.008 {
            continue;
        }
        // Rows every 1e-4 strain = every 100 steps, as YADE's.
        let r = res
            .rows
            .iter()
            .find(|r| (r.eps1 - eps).abs() < 1e-9)
            .expect("a row at YADE's strain");
        worst = worst
            .max((r.sigma1 - s1).abs() / s1)
            .max((r.sigma3 - s3).abs() / s3);
        n += 1;
    }
    assert!(n >= 75, "{n} rows compared");
    assert!(worst < 5e-3, "worst relative gap {worst}");
}

fn iso_row(p: f64, eps_v: f64) -> Row {
    Row {
        eps1: eps_v / 2.0,
        sigma1: p,
        sigma3: p,
        p,
        q: 0.0,
        porosity: 0.38 - eps_v,
        debonded: 0,
        eps3: eps_v / 2.0,
        eps_v,
        sigma_xy: 0.0,
        debonded_tension: 0,
        debonded_shear: 0,
        contacts: 0,
        bonds: 0,
        unbalanced: 0.0,
    }
}

#[test]
fn knee_criterion_on_a_synthetic_curve() {
    // K = 1 GPa up to 20 MPa, then 0.2 GPa: the knee is at 20 MPa.
    let mut rows = Vec::new();
    for k in 0..=30 {
        let p = 10e6 + k as f64 * 1e6;
        let ev = if p <= 20e6 {
            (p - 10e6) / 1e9
        } else {
            0.01 + (p - 20e6) / 0.2e9
        };
        rows.push(iso_row(p, ev));
    }
    assert_eq!(labtest::knee(&rows, 0.5), Some(20e6));
    rows.truncate(11);
    assert_eq!(labtest::knee(&rows, 0.5), None);
}

#[test]
fn yield_criterion_and_envelope_fits() {
    // Porosity reduction linear in p (slope 1e-9 /Pa) until p = 15 MPa, then
    // an extra compaction; the first bond breaks at p = 12 MPa.
    let mut rows = Vec::new();
    for k in 0..=100 {
        let p = 10e6 + k as f64 * 0.1e6;
        let mut dn = (p - 10e6) * 1e-9;
        if p > 15e6 {
            dn += (p - 15e6) * 2e-9;
        }
        let mut r = iso_row(p, 0.0);
        r.porosity = 0.38 - dn;
        r.q = 2.0 * (p - 10e6);
        r.debonded = if p >= 12e6 { 1 } else { 0 };
        rows.push(r);
    }
    let k = labtest::yield_point(&rows, None, 0.1, 2e-4).expect("a yield point");
    // Departure 2e-9 (p − 15 MPa) > max(2e-4, 10 % of the trend 1e-9 (p − 10 MPa)):
    // first at p = 15.3 MPa.
    assert!((rows[k].p - 15.3e6).abs() < 1.0, "{}", rows[k].p);
    // With the hydrostatic curve given as the same linear trend, the same point.
    let hydro: Vec<(f64, f64)> = (0..=40)
        .map(|i| {
            let p = 5e6 + i as f64 * 1e6;
            (p, 0.40 - (p - 5e6) * 1e-9)
        })
        .collect();
    let kh = labtest::yield_point(&rows, Some(&hydro), 0.1, 2e-4).unwrap();
    assert_eq!(kh, k);
    // Linear envelope q = 0.8 (30 MPa − p): P* = 30 MPa.
    let pts: Vec<(f64, f64)> = [5e6, 10e6, 15e6, 20e6]
        .iter()
        .map(|&p| (p, 0.8 * (30e6 - p)))
        .collect();
    let l = labtest::fit_line(&pts).unwrap();
    assert!((l.p_intercept() - 30e6).abs() < 1.0);
    // Two lines meeting at 90 MPa, the cap reaching q = 0 at 160 MPa.
    let mut pts = Vec::new();
    for p in [20e6, 40e6, 60e6, 80e6] {
        pts.push((p, 0.5 * p));
    }
    for p in [100e6, 120e6, 140e6] {
        let q_meet = 0.5 * 90e6;
        pts.push((p, q_meet * (160e6 - p) / 70e6));
    }
    let (l1, l2, meet) = labtest::fit_two_lines(&pts).unwrap();
    assert!(l1.b > 0.0 && l2.b < 0.0);
    assert!((meet - 90e6).abs() < 1e3, "{meet}");
    assert!((l2.p_intercept() - 160e6).abs() < 1e3);
}

/// A prepared cell keeps the shear stress its packing locked in unless the
/// servo relaxes it: with `relax_shear` |σ_xy| is below the servo's stress
/// tolerance (1e-3 of p) at the end of every stage, so the saved cell
/// carries no shear load into a specimen.
#[test]
fn relax_shear_removes_the_locked_in_shear_stress() {
    let mut r = small_recipe(2e6);
    r.servo.relax_shear = true;
    let (rve, _) = prepare(&r, &mut |_| {}).unwrap();
    let s = homogenize::stress(&rve);
    let sxy = 0.5 * (s[(0, 1)] + s[(1, 0)]);
    assert!(sxy.abs() < 1e-3 * 2e6, "σ_xy = {sxy} Pa");
    for a in 0..2 {
        assert!((s[(a, a)] - 2e6).abs() < 1e-3 * 2e6, "{s}");
    }
    // The servo left no shear rate behind.
    assert_eq!(rve.cell.vel_grad, nalgebra::Matrix2::zeros());
}
