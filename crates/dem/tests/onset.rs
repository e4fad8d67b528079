//! The P* (knee) and C* (departure) rules of `dem::onset` on synthetic
//! p – porosity-reduction curves whose answers are known by construction:
//! sharp knees, staircases of pore-collapse bursts, strain-controlled
//! curves whose p drops after a burst, and sheared curves with an elastic
//! mismatch and an early burst.

use dem::onset::{self, DepartureRule, KneeRule, OnsetError};

const MPA: f64 = 1e6;

/// Pressure-controlled hydrostatic curve from 10 to 40 MPa in 0.6 MPa
/// increments: bulk slope dp/dΔn = 2 GPa up to `p_star`, 0.1 GPa after.
fn bilinear(p_star: f64) -> (Vec<f64>, Vec<f64>) {
    let (k1, k2) = (2e9, 0.1e9);
    let p: Vec<f64> = (0..=50)
        .map(|k| 10.0 * MPA + 0.6 * MPA * k as f64)
        .collect();
    let dn = p
        .iter()
        .map(|&x| {
            if x <= p_star {
                (x - 10.0 * MPA) / k1
            } else {
                (p_star - 10.0 * MPA) / k1 + (x - p_star) / k2
            }
        })
        .collect();
    (p, dn)
}

/// Where the offset rule puts the knee of [`bilinear`]: past the knee by
/// offset / (c_e (R − 1)), c_e = 1/(2 GPa), R = 20 (module documentation).
fn offset_knee(p_star: f64) -> f64 {
    p_star + 0.005 / (0.5e-9 * 19.0)
}

#[test]
fn knee_of_a_sharp_bilinear_curve() {
    let (p, dn) = bilinear(28.0 * MPA);
    let k = onset::knee(&p, &dn, &KneeRule::default())
        .unwrap()
        .expect("a knee");
    // The curve is linear within the increment of the crossing, so the
    // interpolation is exact: 28.526 MPa.
    assert!((k.p_star - offset_knee(28.0 * MPA)).abs() < 1e3, "{k:?}");
    assert!((k.compliance - 0.5e-9).abs() < 1e-18, "{k:?}");
    // A knee between two rows (27.7 MPa).
    let (p, dn) = bilinear(27.7 * MPA);
    let k = onset::knee(&p, &dn, &KneeRule::default()).unwrap().unwrap();
    assert!((k.p_star - offset_knee(27.7 * MPA)).abs() < 1e3, "{k:?}");
}

#[test]
fn no_knee_without_enough_inelastic_compaction() {
    // Straight line, and a mild softening (to 0.7 × the modulus) from 30 to
    // 40 MPa: 2.1e-3 of inelastic porosity reduction, under the 0.005 offset.
    let p: Vec<f64> = (0..=40).map(|k| 10.0 * MPA + MPA * k as f64).collect();
    let lin: Vec<f64> = p.iter().map(|x| (x - 10.0 * MPA) / 2e9).collect();
    assert_eq!(onset::knee(&p, &lin, &KneeRule::default()).unwrap(), None);
    let mild: Vec<f64> = p
        .iter()
        .map(|&x| {
            let e = (x - 10.0 * MPA) / 2e9;
            if x > 30.0 * MPA {
                e + (x - 30.0 * MPA) / 2e9 * (1.0 / 0.7 - 1.0)
            } else {
                e
            }
        })
        .collect();
    assert_eq!(onset::knee(&p, &mild, &KneeRule::default()).unwrap(), None);
    // Too few rows is an error, not a knee.
    assert!(matches!(
        onset::knee(&p[..5], &lin[..5], &KneeRule::default()),
        Err(OnsetError::Curve(_))
    ));
}

/// A staircase: the bilinear curve of knee 28 MPa, plus three early bursts
/// (0.6, 2 and 1 × the elastic Δn of an increment) before the knee, and
/// after it bursts of irregular size (the collapse proceeds in jumps).
fn staircase() -> (Vec<f64>, Vec<f64>) {
    let (p, mut dn) = bilinear(28.0 * MPA);
    let mut extra = 0.0;
    // Deterministic irregularity (no RNG needed).
    let jitter = [1.4, 0.3, 1.1, 0.2, 1.9, 0.6, 1.0, 0.1, 1.6, 0.8];
    for (k, (d, &pk)) in dn.iter_mut().zip(&p).enumerate() {
        match k {
            5 => extra += 1.8e-4,
            12 => extra += 6.0e-4,
            21 => extra += 3.0e-4,
            _ => {}
        }
        if pk > 28.0 * MPA {
            // Replace the smooth post-knee increments by uneven ones with the
            // same mean.
            let inc = 0.6 * MPA / 0.1e9;
            extra += (jitter[k % jitter.len()] - 1.0) * inc;
        }
        *d += extra;
    }
    (p, dn)
}

#[test]
fn knee_survives_a_staircase() {
    let (p, dn) = staircase();
    let k = onset::knee(&p, &dn, &KneeRule::default())
        .unwrap()
        .expect("a knee");
    // The median ignores the bursts: the elastic compliance is exact.
    assert!((k.compliance - 0.5e-9).abs() < 1e-18, "{k:?}");
    // The early bursts (1.08e-3 together) stay under the offset; they and
    // the uneven collapse move P* by less than one increment (0.6 MPa)
    // from where the smooth curve has it.
    assert!(
        (k.p_star - offset_knee(28.0 * MPA)).abs() < 0.6 * MPA,
        "{k:?}"
    );
    // The first-increment rule (secant modulus below ½ of the largest so
    // far) stops before the early burst at 17.2 MPa (the one of 2 × an
    // elastic increment), at 16.6 MPa: why it was replaced.
    let rows: Vec<dem::labtest::Row> = p
        .iter()
        .zip(&dn)
        .map(|(&p, &d)| dem::labtest::Row {
            eps1: 0.0,
            sigma1: p,
            sigma3: p,
            p,
            q: 0.0,
            porosity: 0.38 - d,
            debonded: 0,
            eps3: 0.0,
            eps_v: d,
            sigma_xy: 0.0,
            debonded_tension: 0,
            debonded_shear: 0,
            contacts: 0,
            bonds: 0,
            unbalanced: 0.0,
        })
        .collect();
    let old = dem::labtest::knee(&rows, 0.5).unwrap();
    assert!((old - 16.6 * MPA).abs() < 1.0, "{old}");
}

#[test]
fn knee_under_strain_control_with_pressure_drops() {
    // Equal Δn steps; p elastic (2 GPa) to 28 MPa, then each burst drops p
    // by 1.5 MPa and the cell reloads to a slowly rising plateau.
    let mut p = Vec::new();
    let mut dn = Vec::new();
    for k in 0..=60 {
        let d = k as f64 * 3e-4;
        let elastic = 10.0 * MPA + 2e9 * d;
        let v = if elastic <= 28.0 * MPA {
            elastic
        } else {
            let d_star = 18.0 * MPA / 2e9;
            let plateau = 28.0 * MPA + 0.1e9 * (d - d_star);
            if k % 3 == 0 {
                plateau - 1.5 * MPA
            } else {
                plateau
            }
        };
        p.push(v);
        dn.push(d);
    }
    let k = onset::knee(&p, &dn, &KneeRule::default())
        .unwrap()
        .expect("a knee");
    // The envelope turns the drops into flat steps; the plateau rises at
    // 0.1 GPa, so the offset is reached 0.526 MPa past the knee as for a
    // pressure-controlled curve.
    assert!(
        (k.p_star - offset_knee(28.0 * MPA)).abs() < 0.05 * MPA,
        "{k:?}"
    );
}

/// Hydrostatic reference from 1 MPa (2 GPa, knee at 28 MPa) in 0.5 MPa rows.
fn reference() -> (Vec<f64>, Vec<f64>) {
    let p: Vec<f64> = (0..=78).map(|k| MPA + 0.5 * MPA * k as f64).collect();
    let dn = p
        .iter()
        .map(|&x| {
            if x <= 28.0 * MPA {
                (x - MPA) / 2e9
            } else {
                27.0 * MPA / 2e9 + (x - 28.0 * MPA) / 0.1e9
            }
        })
        .collect();
    (p, dn)
}

#[test]
fn departure_from_the_hydrostatic_curve() {
    let (rp, rd) = reference();
    // Sheared from σ3 = 10 MPa (0.1 MPa rows in p): the intact cell compacts
    // 15 % faster per unit p than the hydrostatic one (elastic mismatch,
    // under the ¼ tolerance), then from 15 MPa an extra 5e-9 /Pa.
    let p: Vec<f64> = (0..=120)
        .map(|k| 10.0 * MPA + 0.1 * MPA * k as f64)
        .collect();
    let dn: Vec<f64> = p
        .iter()
        .map(|&x| 1.15 * (x - 10.0 * MPA) / 2e9 + (x - 15.0 * MPA).max(0.0) * 5e-9)
        .collect();
    let d = onset::departure(&p, &dn, (&rp, &rd), &DepartureRule::default())
        .unwrap()
        .expect("C*");
    // Excess 0.15 r + 5e-9 (p − 15 MPa) > max(5e-4, 0.25 r), r = (p − 10 MPa)/2 GPa:
    // p > 15.0505 MPa, i.e. the row at 15.1 MPa.
    assert!((d.p - 15.1 * MPA).abs() < 1.0, "{d:?}");
    // Without the extra compaction: no departure.
    let el: Vec<f64> = p.iter().map(|&x| 1.15 * (x - 10.0 * MPA) / 2e9).collect();
    assert_eq!(
        onset::departure(&p, &el, (&rp, &rd), &DepartureRule::default()).unwrap(),
        None
    );
}

#[test]
fn departure_skips_an_early_burst_that_the_reference_outgrows() {
    let (rp, rd) = reference();
    // Elastic as the reference; a burst of 6e-4 at 10.6 MPa (above the
    // absolute tolerance 5e-4, so at that row the curve is "off"), then
    // the true departure at 20 MPa. By 17 MPa the tolerance ¼ r = 8.75e-4
    // exceeds the burst: it is not sustained, and C* is found at 20 MPa.
    let p: Vec<f64> = (0..=150)
        .map(|k| 10.0 * MPA + 0.1 * MPA * k as f64)
        .collect();
    let dn: Vec<f64> = p
        .iter()
        .map(|&x| {
            (x - 10.0 * MPA) / 2e9
                + if x >= 10.55 * MPA { 6e-4 } else { 0.0 }
                + (x - 20.0 * MPA).max(0.0) * 1e-8
        })
        .collect();
    let d = onset::departure(&p, &dn, (&rp, &rd), &DepartureRule::default())
        .unwrap()
        .expect("C*");
    // 6e-4 + 1e-8 (p − 20 MPa) > 0.25 (p − 10 MPa)/2 GPa: p > 20.0099 MPa → 20.1 MPa.
    assert!((d.p - 20.1 * MPA).abs() < 1.0, "{d:?}");
}

#[test]
fn departure_needs_a_reference_from_below() {
    let (rp, rd) = reference();
    let rp10: Vec<f64> = rp.iter().map(|x| x + 9.0 * MPA).collect();
    let p: Vec<f64> = (0..=20).map(|k| 5.0 * MPA + 0.1 * MPA * k as f64).collect();
    let dn: Vec<f64> = p.iter().map(|x| (x - 5.0 * MPA) / 2e9).collect();
    match onset::departure(&p, &dn, (&rp10, &rd), &DepartureRule::default()) {
        Err(OnsetError::ReferenceAbove {
            reference_start, ..
        }) => assert_eq!(reference_start, 10.0 * MPA),
        other => panic!("expected ReferenceAbove, got {other:?}"),
    }
}
