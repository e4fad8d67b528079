//! Band detection (report item 7) on synthetic fields with known tilts:
//! every detected tilt within ±2° of the truth.

#[allow(dead_code)]
#[path = "../src/report/bands.rs"]
mod bands;

use bands::{Band, Field, Options, angle_diff, detect};

/// A band: tilt (deg, CCW from horizontal), a point on its axis, its
/// Gaussian half-width σ and peak amplitude.
#[derive(Clone, Copy)]
struct Truth {
    tilt: f64,
    through: [f64; 2],
    sigma: f64,
    amp: f64,
}

/// Deterministic uniform noise in [−1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A field on the Gauss sub-cells of an `n`×`n` mesh of a `w`×`h`
/// specimen (2 × 2 sub-cells per element), slightly sheared so the cells
/// are not axis-aligned, with `noise` × the largest amplitude added.
fn synth(n: usize, w: f64, h: f64, truths: &[Truth], noise: f64, seed: u64) -> Field {
    let m = 2 * n;
    let mut rng = Lcg(seed);
    let shear = 0.03;
    let map = |x: f64, y: f64| [x + shear * (y - 0.5 * h), y];
    let amp = truths.iter().map(|t| t.amp).fold(0.0, f64::max).max(1.0);
    let mut f = Field {
        cells: Some(Vec::new()),
        ..Default::default()
    };
    for j in 0..m {
        for i in 0..m {
            let (x0, x1) = (i as f64 * w / m as f64, (i + 1) as f64 * w / m as f64);
            let (y0, y1) = (j as f64 * h / m as f64, (j + 1) as f64 * h / m as f64);
            let c = [0.5 * (x0 + x1), 0.5 * (y0 + y1)];
            // The band is straight in the deformed (sheared) configuration.
            let cd = map(c[0], c[1]);
            let mut v = 0.0;
            for t in truths {
                let th = t.tilt.to_radians();
                let d = -th.sin() * (cd[0] - t.through[0]) + th.cos() * (cd[1] - t.through[1]);
                v += t.amp * (-0.5 * (d / t.sigma).powi(2)).exp();
            }
            v += noise * amp * rng.next();
            f.points.push(map(c[0], c[1]));
            f.values.push(v);
            f.cells
                .as_mut()
                .unwrap()
                .push([map(x0, y0), map(x1, y0), map(x1, y1), map(x0, y1)]);
        }
    }
    f
}

/// Each truth matched by one detected band within `tol` degrees, and no
/// extra bands.
fn check(found: &[Band], truths: &[f64], tol: f64) -> Vec<f64> {
    assert_eq!(
        found.len(),
        truths.len(),
        "found {:?}, expected tilts {truths:?}",
        found.iter().map(|b| b.tilt_deg).collect::<Vec<_>>()
    );
    let mut errs = Vec::new();
    for &t in truths {
        let best = found
            .iter()
            .map(|b| angle_diff(b.tilt_deg, t))
            .fold(f64::INFINITY, f64::min);
        assert!(
            best <= tol,
            "tilt {t}: nearest found is {best:.2} deg off ({:?})",
            found.iter().map(|b| b.tilt_deg).collect::<Vec<_>>()
        );
        errs.push(best);
    }
    eprintln!(
        "truth {truths:?} found {:?} errors {errs:.2?} strengths {:?}",
        found.iter().map(|b| b.tilt_deg).collect::<Vec<_>>(),
        found.iter().map(|b| b.strength).collect::<Vec<_>>()
    );
    errs
}

fn one(tilt: f64, through: [f64; 2], sigma: f64) -> Truth {
    Truth {
        tilt,
        through,
        sigma,
        amp: 1.0,
    }
}

#[test]
fn single_tilted_bands() {
    for (k, &tilt) in [30.0, -32.0, 49.0, -12.0, 60.0, -75.0].iter().enumerate() {
        let f = synth(14, 1.0, 1.0, &[one(tilt, [0.5, 0.5], 0.04)], 0.0, k as u64);
        let b = detect(&f, &Options::default()).unwrap();
        check(&b, &[tilt], 2.0);
        // Angle to sigma1 (vertical).
        assert!((b[0].to_sigma1_deg - (90.0 - b[0].tilt_deg.abs())).abs() < 1e-12);
    }
}

#[test]
fn single_band_off_centre_on_a_fine_mesh() {
    let f = synth(28, 1.0, 1.0, &[one(-26.0, [0.35, 0.6], 0.03)], 0.0, 7);
    check(&detect(&f, &Options::default()).unwrap(), &[-26.0], 2.0);
}

#[test]
fn horizontal_and_vertical_bands() {
    let f = synth(14, 1.0, 1.0, &[one(0.0, [0.5, 0.4], 0.04)], 0.0, 1);
    let b = detect(&f, &Options::default()).unwrap();
    check(&b, &[0.0], 2.0);
    assert!(b[0].tilt_deg.abs() <= 2.0 && (b[0].to_sigma1_deg - 90.0).abs() <= 2.0);
    let f = synth(14, 1.0, 1.0, &[one(90.0, [0.6, 0.5], 0.04)], 0.0, 2);
    let b = detect(&f, &Options::default()).unwrap();
    check(&b, &[90.0], 2.0);
    assert!(b[0].tilt_deg > -90.0 && b[0].tilt_deg <= 90.0);
}

#[test]
fn two_crossing_bands() {
    // Table 3 cases IV, V, VI, IX: band I negative, band II positive.
    for (k, (a, b)) in [(-32.0, 49.0), (-29.0, 42.0), (-26.0, 21.0), (-12.0, 34.0)]
        .into_iter()
        .enumerate()
    {
        let f = synth(
            14,
            1.0,
            1.0,
            &[one(a, [0.5, 0.5], 0.035), one(b, [0.45, 0.55], 0.035)],
            0.0,
            10 + k as u64,
        );
        check(&detect(&f, &Options::default()).unwrap(), &[a, b], 2.0);
    }
}

#[test]
fn bands_with_noise() {
    let f = synth(28, 1.0, 1.0, &[one(14.0, [0.5, 0.5], 0.04)], 0.15, 42);
    check(&detect(&f, &Options::default()).unwrap(), &[14.0], 2.0);
    let f = synth(
        28,
        1.0,
        1.0,
        &[one(-30.0, [0.5, 0.5], 0.04), one(40.0, [0.5, 0.5], 0.04)],
        0.15,
        43,
    );
    check(
        &detect(&f, &Options::default()).unwrap(),
        &[-30.0, 40.0],
        2.0,
    );
    // Noise of 30 % of the band amplitude on the coarse mesh.
    let f = synth(14, 1.0, 1.0, &[one(-20.0, [0.5, 0.45], 0.05)], 0.3, 44);
    check(&detect(&f, &Options::default()).unwrap(), &[-20.0], 2.0);
}

#[test]
fn wide_band_is_one_band() {
    let f = synth(14, 1.0, 1.0, &[one(20.0, [0.5, 0.5], 0.09)], 0.0, 3);
    check(&detect(&f, &Options::default()).unwrap(), &[20.0], 2.0);
}

#[test]
fn pure_noise_and_flat_fields_have_no_band() {
    let f = synth(14, 1.0, 1.0, &[], 0.5, 5);
    let b = detect(&f, &Options::default()).unwrap();
    assert!(b.is_empty(), "{b:?}");
    let mut f = synth(14, 1.0, 1.0, &[], 0.0, 5);
    f.values.iter_mut().for_each(|v| *v = 3.0);
    assert!(detect(&f, &Options::default()).unwrap().is_empty());
    // A homogeneous strain with a faint band (1e-4 of its level): uniform.
    let mut f = synth(14, 1.0, 1.0, &[one(-45.0, [0.5, 0.5], 0.04)], 0.0, 6);
    f.values
        .iter_mut()
        .for_each(|v| *v = 5.7e-3 * (1.0 + 1e-4 * *v));
    assert!(detect(&f, &Options::default()).unwrap().is_empty());
    // The same band at 20 % contrast is found.
    let mut f = synth(14, 1.0, 1.0, &[one(-45.0, [0.5, 0.5], 0.04)], 0.0, 6);
    f.values
        .iter_mut()
        .for_each(|v| *v = 5.7e-3 * (1.0 + 0.2 * *v));
    check(&detect(&f, &Options::default()).unwrap(), &[-45.0], 2.0);
}

#[test]
fn scattered_points_without_cells() {
    let mut f = synth(14, 1.0, 1.0, &[one(35.0, [0.5, 0.5], 0.04)], 0.0, 9);
    f.cells = None;
    check(&detect(&f, &Options::default()).unwrap(), &[35.0], 2.0);
}

#[test]
fn mismatched_lengths_are_errors() {
    let f = Field {
        points: vec![[0.0, 0.0]; 3],
        values: vec![1.0; 2],
        cells: None,
    };
    assert!(detect(&f, &Options::default()).is_err());
}

/// Regression guard on real data: the ε_q field of the paper's Case XI
/// (homogeneous dense specimen, σ3 = 10 MPa) at ε1 = 3.5 % (step 35), a
/// 14 × 14 mesh with 2 × 2 Gauss points per element. Its one band runs
/// corner to corner at −45° (45° to σ1), strong at both ends and dotted
/// (alternating Gauss points) in the middle; the detector once found
/// nothing in it.
///
/// No straight strip finds it: the strongest is a short +41° corner streak
/// (strength 0.27 < `min_strength`), where the band bends at the
/// specimen's edges, and the dotted middle runs at about −56°. The
/// bent-band search (module doc, step 6) finds it as a whole. The expected
/// tilt is the band read by hand off the map, corner to corner; the 8°
/// tolerance is the paper's Table 3 tolerance on band angles (the band's
/// middle alone would be −56°, outside it).
#[test]
fn regression_real_case_xi_diagonal_band() {
    let text = include_str!("data/xi_step_0035.csv");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (ix, iy, ic, iv) = (col("x"), col("y"), col("c0x"), col("eps_q"));
    let mut f = Field {
        cells: Some(Vec::new()),
        ..Default::default()
    };
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
        f.points.push([v[ix], v[iy]]);
        f.values.push(v[iv]);
        let c = |k: usize| [v[ic + 2 * k], v[ic + 2 * k + 1]];
        f.cells.as_mut().unwrap().push([c(0), c(1), c(2), c(3)]);
    }
    assert_eq!(f.points.len(), 784);
    let b = detect(&f, &Options::default()).unwrap();
    check(&b[..1.min(b.len())], &[-45.0], 8.0);
    assert!(!b[0].straight, "found as a straight strip: {b:?}");
}

/// A band on a `14`×`14` mesh (28 × 28 Gauss points over the unit square)
/// through the centre at `tilt`, Gaussian across (σ = 0.03, about one
/// Gauss-point spacing), whose amplitude along the band is `along(s)` with
/// s the distance from the centre along the axis, on a background of 5
/// with ± `noise` uniform noise (the band's peak amplitude is 1).
fn modulated(tilt: f64, along: impl Fn(f64, usize) -> f64, noise: f64, seed: u64) -> Field {
    let mut f = synth(14, 1.0, 1.0, &[], 0.0, seed);
    let mut rng = Lcg(seed);
    let th = tilt.to_radians();
    let spacing = 1.0 / 28.0;
    for (p, v) in f.points.iter().zip(f.values.iter_mut()) {
        let (dx, dy) = (p[0] - 0.5, p[1] - 0.5);
        let d = -th.sin() * dx + th.cos() * dy;
        let s = th.cos() * dx + th.sin() * dy;
        // Index of the Gauss point along the band (alternates 0, 1, 0, ...).
        let k = (s / spacing).round().rem_euclid(2.0) as usize;
        *v = 5.0 + along(s, k) * (-0.5 * (d / 0.03).powi(2)).exp() + noise * rng.next();
    }
    f
}

/// (b) A dotted band: along the band its Gauss points alternate between
/// the full amplitude and 40 % of it, like a checkerboard along the band.
#[test]
fn dotted_bands() {
    for (k, tilt) in [-45.0_f64, 30.0].into_iter().enumerate() {
        let f = modulated(
            tilt,
            |_, k| if k == 0 { 1.0 } else { 0.4 },
            0.1,
            60 + k as u64,
        );
        check(&detect(&f, &Options::default()).unwrap(), &[tilt], 2.0);
    }
}

/// (c) A band strong (amplitude 1) only near its two ends, within 0.2 of
/// the boundary along the axis, and weak (0.3) in the middle.
#[test]
fn band_strong_only_at_its_ends() {
    for (k, tilt) in [-45.0_f64, 30.0].into_iter().enumerate() {
        let half = 0.5
            / tilt
                .to_radians()
                .cos()
                .abs()
                .max(tilt.to_radians().sin().abs());
        let f = modulated(
            tilt,
            |s, _| if s.abs() > half - 0.2 { 1.0 } else { 0.3 },
            0.1,
            70 + k as u64,
        );
        check(&detect(&f, &Options::default()).unwrap(), &[tilt], 2.0);
    }
}

/// (d) A uniform field with noise of the same amplitude as the bands of
/// (b) and (c): no band.
#[test]
fn uniform_field_with_noise_has_no_band() {
    for seed in 80..84 {
        let f = modulated(0.0, |_, _| 0.0, 0.1, seed);
        let b = detect(&f, &Options::default()).unwrap();
        assert!(b.is_empty(), "seed {seed}: {b:?}");
    }
}

/// (e) A bent band, the shape of the real Case XI band: corner to corner
/// at −45° as a whole, its middle at −63° and weak (amplitude 0.2), its
/// ends at −30° and strong (amplitude 1), on a background of 5
/// with ± `noise` uniform noise. No straight strip holds enough of it
/// (with a middle of 0.3 the −51° strip just passes); the bent-band search
/// gives the tilt of the whole within 8° (the Table 3 tolerance; it finds
/// −52° to −53°, the component's middle being wider than its ends).
fn bent(noise: f64, seed: u64) -> Field {
    let path = [[0.0, 1.0], [0.35, 0.8], [0.65, 0.2], [1.0, 0.0]];
    let amp = [1.0, 0.2, 1.0];
    let mut f = synth(14, 1.0, 1.0, &[], 0.0, seed);
    let mut rng = Lcg(seed);
    for (p, v) in f.points.iter().zip(f.values.iter_mut()) {
        let mut band = 0.0_f64;
        for (w, a) in path.windows(2).zip(amp) {
            let ab = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
            let t = (((p[0] - w[0][0]) * ab[0] + (p[1] - w[0][1]) * ab[1])
                / (ab[0] * ab[0] + ab[1] * ab[1]))
                .clamp(0.0, 1.0);
            let d = ((p[0] - w[0][0] - t * ab[0]).powi(2) + (p[1] - w[0][1] - t * ab[1]).powi(2))
                .sqrt();
            band = band.max(a * (-0.5 * (d / 0.03).powi(2)).exp());
        }
        *v = 5.0 + band + noise * rng.next();
    }
    f
}

#[test]
fn bent_band_is_found_as_a_whole() {
    for (k, noise) in [0.0, 0.05, 0.1].into_iter().enumerate() {
        let b = detect(&bent(noise, 90 + k as u64), &Options::default()).unwrap();
        check(&b, &[-45.0], 8.0);
        assert!(
            !b[0].straight,
            "noise {noise}: found as a straight strip: {b:?}"
        );
    }
}

/// (f) Noise fields of every seed give no bent band either: the largest
/// cluster above the 0.8 quantile stays far shorter than the specimen.
#[test]
fn noise_has_no_bent_band() {
    for seed in 100..120 {
        let f = modulated(0.0, |_, _| 0.0, 0.1, seed);
        let b = detect(&f, &Options::default()).unwrap();
        assert!(b.is_empty(), "seed {seed}: {b:?}");
        let f = synth(28, 1.0, 1.0, &[], 0.5, seed);
        assert!(
            detect(&f, &Options::default()).unwrap().is_empty(),
            "seed {seed}"
        );
    }
}

/// The rotation field θ̄ of a cross pattern (the paper's Fig. 12): the two
/// families shear in opposite senses, so one is a ridge of θ̄ and the other
/// a trough. Searched as θ̄ the detector finds the ridge alone, as −θ̄ the
/// trough alone (each within 2°), which is why the report searches θ̄ both
/// ways (`theta_ccw`, `theta_cw`). A trough is not a band of θ̄ itself: the
/// detector looks at the top of a field's range.
#[test]
fn a_cross_in_the_rotation_field_is_one_band_each_way() {
    for (k, (ridge, trough)) in [(-32.0, 49.0), (-26.0, 21.0), (40.0, -38.0)]
        .into_iter()
        .enumerate()
    {
        let up = Truth {
            tilt: ridge,
            through: [0.5, 0.5],
            sigma: 0.035,
            amp: 1.0,
        };
        let down = Truth {
            tilt: trough,
            through: [0.45, 0.55],
            sigma: 0.035,
            amp: -0.8,
        };
        let theta = synth(14, 1.0, 1.0, &[up, down], 0.05, 30 + k as u64);
        let ccw = detect(&theta, &Options::default()).unwrap();
        check(&ccw, &[ridge], 2.0);
        let mut cw = theta.clone();
        cw.values.iter_mut().for_each(|v| *v = -*v);
        check(&detect(&cw, &Options::default()).unwrap(), &[trough], 2.0);
    }
}

/// A strip along a platen or a lateral side (the axis within one and a half
/// elements of it) is told from a band through the specimen: the θ̄ search leaves
/// such strips out ([`Band::along_an_edge`]).
#[test]
fn a_strip_along_a_side_is_not_a_band_through_the_specimen() {
    // A sharp strip (σ 0.03, no noise) of tilt `tilt` through `through`, and
    // what the detector makes of it. 14 elements over a height of 1: one
    // element is 1/14 ≈ 0.071.
    let strip = |tilt: f64, through: [f64; 2], seed: u64| {
        let t = Truth {
            tilt,
            through,
            sigma: 0.03,
            amp: 1.0,
        };
        let f = synth(14, 1.0, 1.0, &[t], 0.0, seed);
        let b = detect(&f, &Options::default()).unwrap();
        (f, b)
    };
    // Along the bottom platen, the top one and the left side (the 28 × 28
    // Case I at 0.5 %).
    let (f, b) = strip(-1.0, [0.5, 0.03], 51);
    check(&b, &[-1.0], 2.0);
    assert!(b[0].along_an_edge(&f), "{b:?}");
    for (tilt, through, seed) in [(2.0, [0.5, 0.96], 52), (89.0, [0.03, 0.5], 53)] {
        let (f, b) = strip(tilt, through, seed);
        assert!(b[0].along_an_edge(&f), "tilt {tilt}: {b:?}");
    }
    // Through the specimen: a horizontal band two elements up, and tilted
    // bands that start near a corner, are bands.
    for (k, (tilt, y)) in [(0.0, 0.16), (-45.0, 0.5), (30.0, 0.3), (-12.0, 0.12)]
        .into_iter()
        .enumerate()
    {
        let (f, b) = strip(tilt, [0.5, y], 60 + k as u64);
        check(&b, &[tilt], 2.0);
        assert!(!b[0].along_an_edge(&f), "tilt {tilt} at y {y}: {b:?}");
    }
}

/// A band of tilt `tilt` through `centre`, for the geometric rules.
fn axis(tilt: f64, centre: [f64; 2]) -> Band {
    Band {
        tilt_deg: tilt,
        to_sigma1_deg: 90.0 - tilt.abs(),
        centre,
        width: 0.0,
        strength: 1.0,
        straight: true,
    }
}

/// The corner rule worked by hand: the clipped axis's ends, the corner of
/// the two sides they lie on, and each end's distance from it over its
/// side's length (the legs), both below the reach.
#[test]
fn corner_strips_by_hand() {
    let boxed = |w: f64, h: f64| Field {
        points: vec![[0.5 * w, 0.5 * h]],
        values: vec![0.0],
        cells: Some(vec![[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]]),
    };
    let sq = boxed(1.0, 1.0);
    // 45° through (0, 0.6) and (0.4, 1): legs 0.4 and 0.4 from (0, 1).
    let b = axis(45.0, [0.2, 0.8]);
    assert!(b.cuts_a_corner(&sq, 0.7));
    assert!(!b.cuts_a_corner(&sq, 0.39));
    // The longer leg decides: 30° from the right side at y = 0.2 to the
    // bottom at x = 1 − 0.2/tan 30° = 0.654 (legs 0.2 and 0.346 from (1, 0)).
    let b = axis(30.0, [1.0, 0.2]);
    assert!(b.cuts_a_corner(&sq, 0.35));
    assert!(!b.cuts_a_corner(&sq, 0.34));
    // Through the specimen: opposite sides, corner to corner, adjacent
    // sides with a long leg (−40° through (0.45, 0.45): 0.83 up the left
    // side, 0.99 along the bottom; 10° through (0.5, 0.05), a band near the
    // platen leaving through it: 0.78 along the bottom, 0.14 up the right
    // side), and a line along a side (its ends are corners).
    for (tilt, c) in [
        (0.0, [0.5, 0.5]),
        (70.0, [0.5, 0.5]),
        (-45.0, [0.5, 0.5]),
        (45.0, [0.5, 0.5]),
        (-40.0, [0.45, 0.45]),
        (10.0, [0.5, 0.05]),
        (0.0, [0.5, 1.0]),
    ] {
        assert!(
            !axis(tilt, c).cuts_a_corner(&sq, 0.7),
            "tilt {tilt} at {c:?}"
        );
    }
    // Legs are fractions of their own side: on a 2 × 1 box, 45° from the
    // bottom at x = 1.4 to the right side at y = 0.6 has legs 0.6/2 = 0.3
    // and 0.6/1 = 0.6 from (2, 0).
    let wide = boxed(2.0, 1.0);
    let b = axis(45.0, [1.7, 0.3]);
    assert!(b.cuts_a_corner(&wide, 0.7));
    assert!(!b.cuts_a_corner(&wide, 0.59));
    // A line outside the box is no strip at all.
    assert!(!axis(0.0, [0.5, 3.0]).cuts_a_corner(&sq, 0.5));
}

/// A strip across a corner (as in the Case II run with the shear-relaxed
/// cell at 4.5 %: left side to top, at +26°) is passed over, by the strip
/// search and by the bent-band search, and a weaker band through the
/// specimen is still found.
#[test]
fn a_strip_across_a_corner_is_not_a_band() {
    // +26° through (0.25, 0.872): the left side at y = 0.75 and the top at
    // x = 0.51, legs 0.25 and 0.51 from (0, 1).
    let corner = Truth {
        tilt: 26.0,
        through: [0.25, 0.872],
        sigma: 0.03,
        amp: 1.0,
    };
    // With 10 % noise, as the real fields have a background: in a field
    // that is exactly zero but for the strip, its far flank, once the
    // corner is taken out, would be the top of what is left.
    let f = synth(14, 1.0, 1.0, &[corner], 0.1, 71);
    let keep = Options {
        corner_reach: 0.0,
        ..Options::default()
    };
    let b = detect(&f, &keep).unwrap();
    check(&b[..1], &[26.0], 2.0);
    assert!(b[0].cuts_a_corner(&f, 0.7), "{b:?}");
    let b = detect(&f, &Options::default()).unwrap();
    assert!(b.iter().all(|b| !b.cuts_a_corner(&f, 0.7)), "{b:?}");
    assert!(
        b.iter().all(|b| angle_diff(b.tilt_deg, 26.0) > 10.0),
        "the corner strip is still a band: {b:?}"
    );
    // With a through band at −40°, 0.6 as strong: that band alone.
    let through = Truth {
        tilt: -40.0,
        through: [0.5, 0.5],
        sigma: 0.03,
        amp: 0.6,
    };
    let f = synth(14, 1.0, 1.0, &[corner, through], 0.1, 72);
    let b = detect(&f, &Options::default()).unwrap();
    check(&b, &[-40.0], 2.0);
}
