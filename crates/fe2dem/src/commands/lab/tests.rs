//! The lab commands against YADE and their own invariants.

use super::*;

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../dem/tests/data/yade-rve-A")
}

/// `fe2dem rve test biaxial --lateral fixed --rate 1` on the YADE cell
/// reproduces YADE's curve (σ1, σ3 within 0.5 % up to 0.8 % strain).
#[test]
fn biaxial_fixed_cli_reproduces_yade() {
    let dir = reference_dir();
    let out = std::env::temp_dir().join(format!("fe2dem-lab-test-{}", std::process::id()));
    let args = BiaxArgs {
        packing: PackingArgs {
            packing: dir.join("packing.xyr"),
            material: Some(dir.join("material.toml")),
        },
        sigma3: None,
        axial_strain: 0.008,
        rate: 1.0,
        lateral: Some("fixed".into()),
        out: out.clone(),
        record_every: 1e-4,
        hydrostatic: None,
        threshold: 0.1,
        abs_threshold: 2e-4,
        rel_tol: 0.25,
        abs_tol: 5e-4,
        tol_unbalanced: 1e-3,
        max_rate: 1.0,
        no_consolidate: false,
    };
    test(TestCommand::Biaxial(args)).unwrap();
    let ours = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let mut lines = ours.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..7],
        &["eps1", "sigma1", "sigma3", "p", "q", "porosity", "debonded"]
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|t| t.parse().unwrap()).collect())
        .collect();
    let yade = std::fs::read_to_string(dir.join("biaxial_fixed.csv")).unwrap();
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for l in yade
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("iter"))
    {
        let v: Vec<f64> = l.split(',').map(|t| t.trim().parse().unwrap()).collect();
        if v[5] == 0.0 || v[5] > 0.008 {
            continue;
        }
        let r = rows
            .iter()
            .find(|r| (r[0] - v[5]).abs() < 1e-9)
            .expect("a row at YADE's strain");
        worst = worst
            .max((r[1] - v[6]).abs() / v[6])
            .max((r[2] - v[7]).abs() / v[7]);
        n += 1;
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(n >= 75);
    assert!(worst < 5e-3, "worst gap {worst}");
}

#[test]
fn bad_input_is_exit_status_2() {
    let dir = reference_dir();
    let mut args = BiaxArgs {
        packing: PackingArgs {
            packing: dir.join("packing.xyr"),
            material: Some(dir.join("material.toml")),
        },
        sigma3: Some(-1.0),
        axial_strain: 0.01,
        rate: 1.0,
        lateral: None,
        out: std::env::temp_dir().join("fe2dem-never-written"),
        record_every: 1e-4,
        hydrostatic: None,
        threshold: 0.1,
        abs_threshold: 2e-4,
        rel_tol: 0.25,
        abs_tol: 5e-4,
        tol_unbalanced: 1e-3,
        max_rate: 1.0,
        no_consolidate: false,
    };
    let e = test(TestCommand::Biaxial(args.clone())).unwrap_err();
    assert_eq!(super::super::exit_code(&e), 2, "{e}");
    args.sigma3 = Some(1e6);
    args.lateral = Some("sideways".into());
    let e = test(TestCommand::Biaxial(args.clone())).unwrap_err();
    assert_eq!(super::super::exit_code(&e), 2, "{e}");
    args.lateral = None;
    args.packing.packing = dir.join("no-such-file.pack");
    let e = test(TestCommand::Biaxial(args)).unwrap_err();
    assert_eq!(super::super::exit_code(&e), 2, "{e:#}");
}

/// `rve envelope`'s checks, all before anything runs: bad input (exit
/// status 2) naming the option.
#[test]
fn envelope_options_are_checked() {
    let args = |sigma3: Vec<f64>, fit: &str, reference_p_max: f64| EnvelopeArgs {
        packing: PackingArgs {
            packing: PathBuf::new(),
            material: None,
        },
        sigma3,
        out: PathBuf::new(),
        axial_strain: 0.05,
        rate: 1.0,
        hydrostatic: None,
        reference_p_max,
        rel_tol: 0.25,
        abs_tol: 5e-4,
        fit: fit.into(),
        threshold: 0.1,
        abs_threshold: 2e-4,
        threads: None,
    };
    let o = envelope_options(&args(vec![2e6, 1e6], "bilinear", 40e6), None).unwrap();
    assert_eq!(o.fit, Fit::Bilinear);
    assert_eq!(o.reference, Reference::Run { p_max: 40e6 });
    assert_eq!(o.biax.len(), 2);
    assert_eq!(o.biax[1].lateral, dem::labtest::Lateral::Servo(1e6));
    let curve = vec![(0.9e6, 0.2), (5e6, 0.19)];
    let o = envelope_options(&args(vec![1e6], "auto", f64::NAN), Some(curve.clone())).unwrap();
    assert_eq!(o.reference, Reference::Curve(curve));
    for (a, h, want) in [
        (args(vec![], "auto", 40e6), None, "--sigma3 needs"),
        (
            args(vec![1e6, -1.0], "auto", 40e6),
            None,
            "--sigma3 must be",
        ),
        (args(vec![1e6], "cubic", 40e6), None, "--fit must be"),
        (args(vec![2e6, 1e6], "auto", 1e6), None, "--reference-p-max"),
        (
            args(vec![1e6], "auto", 40e6),
            Some(vec![(2e6, 0.2), (3e6, 0.19)]),
            "above sigma3",
        ),
    ] {
        let e = envelope_options(&a, h).unwrap_err();
        assert_eq!(super::super::exit_code(&e), 2, "{e}");
        assert!(e.to_string().contains(want), "{e}");
    }
}
