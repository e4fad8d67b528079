//! Bond-strength fields (`docs/model.md`, "Heterogeneity"): reproducible by seed, position-based
//! Gaussian values that a 2× refined mesh reproduces, the documented weak
//! points, and the correlated field's statistics.

use fem::Mesh;
use multiscale::heterogeneity::WEAK_POINT_STRENGTH;
use multiscale::{CorrelatedField, GaussianField, Heterogeneity, WeakPoints};

const C: f64 = 5e9;

fn gaussian(seed: u64, spacing: Option<[f64; 2]>) -> Heterogeneity {
    Heterogeneity::Gaussian(GaussianField {
        cv: 0.05,
        seed,
        spacing,
    })
}

#[test]
fn same_seed_same_field_other_seed_other_field() {
    let mesh = Mesh::rectangle(0.05, 0.05, 14, 14).unwrap();
    let a = gaussian(3, None).strengths(&mesh, [C, C]).unwrap();
    let b = gaussian(3, None).strengths(&mesh, [C, C]).unwrap();
    let c = gaussian(4, None).strengths(&mesh, [C, C]).unwrap();
    assert_eq!(a, b);
    assert!(a.iter().zip(&c).filter(|(x, y)| x != y).count() > 700);
    // Both strengths scaled by the same factor; C̄(1 + c_v z).
    let z = gaussian(3, None).z_values(&mesh).unwrap();
    for (s, z) in a.iter().zip(&z) {
        assert_eq!(s[0], s[1]);
        assert!((s[0] - C * (1.0 + 0.05 * z)).abs() < 1e-6);
    }
    // Independent standard-normal values per Gauss point: all distinct,
    // sample mean and variance of 784 values within 4 standard errors.
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    println!("784 Gauss points: mean z = {mean:.4}, variance = {var:.4}");
    assert!(mean.abs() < 4.0 / n.sqrt());
    assert!((var - 1.0).abs() < 4.0 * (2.0 / n).sqrt());
    let mut sorted = z.clone();
    sorted.sort_by(f64::total_cmp);
    assert!(sorted.windows(2).all(|w| w[0] != w[1]));
    // Correlated and homogeneous fields are reproducible too.
    let cf = Heterogeneity::Correlated(CorrelatedField {
        cv: 0.05,
        seed: 9,
        correlation_length: 0.01,
        modes: 64,
    });
    assert_eq!(
        cf.strengths(&mesh, [C, C]).unwrap(),
        cf.strengths(&mesh, [C, C]).unwrap()
    );
    assert!(
        Heterogeneity::Homogeneous
            .strengths(&mesh, [C, 2.0 * C])
            .unwrap()
            .iter()
            .all(|s| *s == [C, 2.0 * C])
    );
}

/// Case I (14×14) against the 28×28 mesh: with the coarse lattice given to
/// the fine mesh, the four Gauss points of the fine element that contains a
/// coarse Gauss point carry exactly the coarse point's value, and every fine
/// element is uniform.
#[test]
fn refined_mesh_reproduces_the_coarse_field_position_wise() {
    let coarse = Mesh::rectangle(0.05, 0.05, 14, 14).unwrap();
    let fine = Mesh::rectangle(0.05, 0.05, 28, 28).unwrap();
    let spacing = GaussianField::default_spacing(&coarse);
    assert_eq!(spacing, [0.05 / 28.0, 0.05 / 28.0]);
    let zc = gaussian(11, None).z_values(&coarse).unwrap();
    let zf = gaussian(11, Some(spacing)).z_values(&fine).unwrap();
    let pc = coarse.reference_gauss_points();
    let h = 0.05 / 28.0;
    let mut matched = 0;
    for (g, x) in pc.iter().enumerate() {
        let (ex, ey) = ((x[0] / h) as usize, (x[1] / h) as usize);
        let e = fine.element_index(ex, ey);
        for q in 0..4 {
            assert_eq!(
                zf[fine.gauss_index(e, q)],
                zc[g],
                "coarse Gauss point {g}, fine element {e}"
            );
            matched += 1;
        }
    }
    assert_eq!(matched, 4 * pc.len());
    for e in 0..fine.n_elements() {
        let v = zf[fine.gauss_index(e, 0)];
        assert!(
            (1..4).all(|q| zf[fine.gauss_index(e, q)] == v),
            "fine element {e} not uniform"
        );
    }
    // The field is a function of position only: the same coarse mesh with
    // the explicit default spacing gives the same values.
    assert_eq!(gaussian(11, Some(spacing)).z_values(&coarse).unwrap(), zc);
}

#[test]
fn weak_points_are_the_documented_gauss_points() {
    let mesh = Mesh::rectangle(0.05, 0.05, 14, 14).unwrap();
    let w = WeakPoints::default();
    let g = w.resolve(&mesh).unwrap();
    // Lower-left element at the centre node (6, 6): its upper-right point
    // (local 3); upper-right element (7, 7): its lower-left point (local 0).
    let expected = vec![
        mesh.gauss_index(mesh.element_index(6, 6), 3),
        mesh.gauss_index(mesh.element_index(7, 7), 0),
    ];
    assert_eq!(g, expected);
    let pts = mesh.reference_gauss_points();
    let h = 0.05 / 14.0;
    let off = 0.5 * h * (1.0 - 1.0 / 3f64.sqrt());
    for (&gi, sign) in g.iter().zip([-1.0, 1.0]) {
        assert!(
            (pts[gi][0] - (0.025 + sign * off)).abs() < 1e-12
                && (pts[gi][1] - (0.025 + sign * off)).abs() < 1e-12
        );
    }
    let s = Heterogeneity::WeakPoints(w.clone())
        .strengths(&mesh, [C, C])
        .unwrap();
    assert_eq!(
        s.iter()
            .filter(|c| **c == [WEAK_POINT_STRENGTH, WEAK_POINT_STRENGTH])
            .count(),
        2
    );
    assert_eq!(
        s.iter().filter(|c| **c == [C, C]).count(),
        mesh.n_gauss_points() - 2
    );
    assert_eq!(s[expected[0]], [4.5e9, 4.5e9]);
    // 28×28: the same rule picks the points nearest the centre.
    let fine = Mesh::rectangle(0.05, 0.05, 28, 28).unwrap();
    let gf = w.resolve(&fine).unwrap();
    assert_eq!(
        gf,
        vec![
            fine.gauss_index(fine.element_index(13, 13), 3),
            fine.gauss_index(fine.element_index(14, 14), 0)
        ]
    );
    // Odd mesh: both in the central element.
    let odd = Mesh::rectangle(0.05, 0.05, 3, 3).unwrap();
    let go = w.resolve(&odd).unwrap();
    assert_eq!(go, vec![odd.gauss_index(4, 0), odd.gauss_index(4, 3)]);
    // Named by coordinates: the nearest Gauss point.
    let named = WeakPoints {
        strength: 4e9,
        points: Some(vec![[0.001, 0.001], [0.049, 0.026]]),
    };
    let gn = named.resolve(&mesh).unwrap();
    assert_eq!(
        gn,
        vec![
            mesh.gauss_index(0, 0),
            mesh.gauss_index(mesh.element_index(13, 7), 1)
        ]
    );
    let sn = Heterogeneity::WeakPoints(named)
        .strengths(&mesh, [C, C])
        .unwrap();
    assert_eq!(sn[gn[1]], [4e9, 4e9]);
}

/// Sample statistics of the correlated field on a 1 m square with
/// ℓ = 2 cm (50 ℓ across), averaged over 8 seeds: variance ≈ 1, and the
/// correlation at lag r follows exp(−r²/(2ℓ²)) and falls with distance.
#[test]
fn correlated_field_has_unit_variance_and_decaying_correlation() {
    let l = 0.02;
    let n = 200;
    let h = 1.0 / n as f64;
    let lags = [0usize, 1, 2, 4, 6, 8]; // in grid steps of h = ℓ/4
    let mut var_sum = 0.0;
    let mut corr_sum = vec![0.0; lags.len()];
    let seeds = 8;
    for seed in 0..seeds {
        let s = CorrelatedField {
            cv: 0.05,
            seed,
            correlation_length: l,
            modes: 256,
        }
        .sampler();
        let z: Vec<f64> = (0..n * n)
            .map(|k| s.z([(k % n) as f64 * h, (k / n) as f64 * h]))
            .collect();
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / z.len() as f64;
        var_sum += var;
        for (c, &lag) in corr_sum.iter_mut().zip(&lags) {
            let mut acc = 0.0;
            let mut cnt = 0.0;
            for j in 0..n {
                for i in 0..n - lag {
                    // Lags along x and along y.
                    acc += (z[j * n + i] - mean) * (z[j * n + i + lag] - mean);
                    acc += (z[i * n + j] - mean) * (z[(i + lag) * n + j] - mean);
                    cnt += 2.0;
                }
            }
            *c += acc / cnt / var;
        }
    }
    let var = var_sum / seeds as f64;
    println!("mean sample variance over {seeds} seeds: {var:.4}");
    assert!((var - 1.0).abs() < 0.05, "variance {var}");
    let mut prev = f64::INFINITY;
    for (c, &lag) in corr_sum.iter().zip(&lags) {
        let rho = c / seeds as f64;
        let r = lag as f64 * h;
        let exact = (-r * r / (2.0 * l * l)).exp();
        println!(
            "lag {r:.4} m = {:.2} l: correlation {rho:.4}, exp(-r^2/2l^2) = {exact:.4}",
            r / l
        );
        assert!((rho - exact).abs() < 0.05, "lag {r}: {rho} vs {exact}");
        assert!(rho < prev, "correlation does not fall with distance");
        prev = rho;
    }
}

#[test]
fn invalid_parameters_are_rejected() {
    let mesh = Mesh::rectangle(0.05, 0.05, 2, 2).unwrap();
    assert!(
        Heterogeneity::Gaussian(GaussianField {
            cv: -0.1,
            seed: 0,
            spacing: None
        })
        .strengths(&mesh, [C, C])
        .is_err()
    );
    assert!(
        Heterogeneity::Gaussian(GaussianField {
            cv: 0.1,
            seed: 0,
            spacing: Some([0.0, 1.0])
        })
        .strengths(&mesh, [C, C])
        .is_err()
    );
    assert!(
        Heterogeneity::Correlated(CorrelatedField {
            cv: 0.1,
            seed: 0,
            correlation_length: 0.0,
            modes: 8
        })
        .strengths(&mesh, [C, C])
        .is_err()
    );
    assert!(
        Heterogeneity::WeakPoints(WeakPoints {
            strength: -1.0,
            points: None
        })
        .strengths(&mesh, [C, C])
        .is_err()
    );
    // c_v so large that some strength is negative: an error naming the point.
    let e = Heterogeneity::Gaussian(GaussianField {
        cv: 10.0,
        seed: 0,
        spacing: None,
    })
    .strengths(&mesh, [C, C]);
    assert!(
        matches!(
            e,
            Err(multiscale::MultiscaleError::NonPositiveStrength { .. })
        ),
        "{e:?}"
    );
}
