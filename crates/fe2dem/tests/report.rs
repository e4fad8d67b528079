//! `fe2dem report` on small synthetic run folders (the layout `fe2dem run`
//! writes): every figure is produced with its expected size, regenerating
//! gives identical bytes, `--compare` overlays two runs, few steps and
//! missing files are reported, bad files are named.

#[allow(dead_code)]
#[path = "../src/report/analysis.rs"]
mod analysis;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fe2dem"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fe2dem-report-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../dem/tests/data/yade-rve-A")
        .join(name)
}

const GAUSS_COLS: &str = "x,y,c0x,c0y,c1x,c1y,c2x,c2y,c3x,c3y,eps_v,eps_q,gamma,eps_xx,eps_yy,eps_xy,sigma_xx,sigma_yy,sigma_xy,p,q,porosity,coordination,fabric_c,fabric_t,theta,debond_step,debond_total,cn,unbalanced";

const SIGMA3: f64 = 10e6;
const BAND_TILT: f64 = 30.0;
const STEPS: usize = 60;
const DE: f64 = 1e-3;

/// The synthetic global curve: linear rise to a first peak at ε1 = 1.8 %,
/// a drop and a plateau to 3 %, a second rise to a second peak at 4.5 %,
/// softening; a debonding burst at 1.9 %; accelerated compaction from
/// ε1 = 1.2 % (p = 20 MPa).
fn q_of(e: f64) -> f64 {
    let q = if e <= 0.018 {
        e / 0.018 * 30.0
    } else if e <= 0.020 {
        30.0 - (e - 0.018) / 0.002 * 3.0
    } else if e <= 0.030 {
        27.0 + if ((e * 1000.0).round() as i64) % 3 == 0 {
            0.3
        } else {
            0.0
        }
    } else if e <= 0.045 {
        27.0 + (e - 0.030) / 0.015 * 13.0
    } else {
        40.0 - (e - 0.045) / 0.015 * 5.0
    };
    q * 1e6
}

fn n_of(e: f64) -> f64 {
    let s = (e * 1000.0).round();
    if (s - 19.0).abs() < 0.5 {
        400.0
    } else if e > 0.018 && e < 0.030 {
        20.0 + if (s as i64) % 4 == 0 { 60.0 } else { 0.0 }
    } else {
        (e * 100.0).floor()
    }
}

fn porosity_of(e: f64, p: f64) -> f64 {
    let extra = if e > 0.012 { 0.5 * (e - 0.012) } else { 0.0 };
    0.38 - 1e-3 * (p - SIGMA3) / 1e6 - extra
}

/// Write a synthetic run folder with an `n`×`n` mesh of a 0.05 m square.
fn synth_run(dir: &Path, name: &str, n: usize, with_cells: bool) -> u32 {
    std::fs::create_dir_all(dir.join("gauss")).unwrap();
    std::fs::create_dir_all(dir.join("history")).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        format!(
            "name = \"{name}\"\ntable2_case = \"I\"\n[specimen]\nwidth = 0.05\nheight = 0.05\nnx = {n}\nny = {n}\n[loading]\nkind = \"biaxial\"\nconfining_pressure = 10e6\nstrain_per_step = 1e-3\naxial_strain = 0.06\n"
        ),
    )
    .unwrap();
    std::fs::write(dir.join("run.log"), "synthetic\n").unwrap();
    let mut g = String::from(
        "step,eps1,eps3,eps_v,porosity,sigma1,sigma3,p,q,debonded_total,debonded_step,newton_iterations,debonded_tension_step,debonded_shear_step,cuts\n",
    );
    let mut total = 0.0;
    for s in 0..=STEPS {
        let e = s as f64 * DE;
        let q = q_of(e);
        let p = SIGMA3 + q / 2.0;
        let n = if s == 0 { 0.0 } else { n_of(e) };
        total += n;
        writeln!(
            g,
            "{s},{e},{},{},{},{},{SIGMA3},{p},{q},{total},{n},3,{},{},0",
            -0.3 * e,
            0.7 * e,
            porosity_of(e, p),
            SIGMA3 + q,
            (n * 0.6).round(),
            n - (n * 0.6).round()
        )
        .unwrap();
    }
    std::fs::write(dir.join("global.csv"), g).unwrap();
    // Gauss points: 2 × 2 sub-cells per element.
    let m = 2 * n;
    let (w, h) = (0.05, 0.05);
    let centre_g = {
        let i = m / 2;
        (i * m + i) as u32
    };
    let row = |gi: usize, e: f64| -> Vec<f64> {
        let (i, j) = (gi % m, gi / m);
        let def = |x: f64, y: f64| [x * (1.0 + 0.3 * e), y * (1.0 - e)];
        let (x0, x1) = (i as f64 * w / m as f64, (i + 1) as f64 * w / m as f64);
        let (y0, y1) = (j as f64 * h / m as f64, (j + 1) as f64 * h / m as f64);
        let c = def(0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let t = BAND_TILT.to_radians();
        let mid = def(0.5 * w, 0.5 * h);
        let d = -t.sin() * (c[0] - mid[0]) + t.cos() * (c[1] - mid[1]);
        let band = (-0.5 * (d / 0.003).powi(2)).exp();
        let amp = e / 0.06;
        let eps_q = 0.02 * amp * (0.1 + band);
        let eps_v = 0.01 * amp * (0.2 + band);
        let mut v = vec![c[0], c[1]];
        for k in [def(x0, y0), def(x1, y0), def(x1, y1), def(x0, y1)] {
            v.extend(k);
        }
        let q = q_of(e) * (1.0 + 0.2 * band);
        let p = SIGMA3 + q / 2.0;
        v.extend([
            eps_v,
            eps_q,
            eps_q * 0.8,
            -0.3 * e,
            e,
            0.4 * eps_q,
            SIGMA3,
            SIGMA3 + q,
            0.0,
            p,
            q,
            0.38 - eps_v,
            4.0 - band,
            0.2 + 0.3 * band * amp,
            0.1 + 0.2 * band * amp,
            0.02 * d / 0.003 * band * amp,
            (10.0 * band * n_of(e) / 400.0).round(),
            (100.0 * band * amp).round(),
            5e9 * (1.0 - 0.5 * band * amp),
            1e-3,
        ]);
        v
    };
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    for s in (0..=STEPS).step_by(5) {
        let e = s as f64 * DE;
        let mut f = format!("g,element,{GAUSS_COLS}\n");
        for gi in 0..m * m {
            let (i, j) = (gi % m, gi / m);
            let el = (j / 2) * n + i / 2;
            writeln!(f, "{gi},{el},{}", join(&row(gi, e))).unwrap();
        }
        std::fs::write(dir.join("gauss").join(format!("step_{s:04}.csv")), f).unwrap();
    }
    for gp in [0, centre_g] {
        let mut f = format!("step,eps1,{GAUSS_COLS}\n");
        for s in 0..=STEPS {
            let e = s as f64 * DE;
            writeln!(f, "{s},{e},{}", join(&row(gp as usize, e))).unwrap();
        }
        std::fs::write(dir.join("history").join(format!("gp_{gp}.csv")), f).unwrap();
    }
    if with_cells {
        std::fs::create_dir_all(dir.join("cells")).unwrap();
        let first = dir
            .join("cells")
            .join(format!("gp_{centre_g}_step_0015.pack"));
        let out = bin()
            .args(["rve", "import", "--material"])
            .arg(reference("material.toml"))
            .arg(reference("packing.xyr"))
            .arg("--out")
            .arg(&first)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        for s in [10, 25] {
            std::fs::copy(
                &first,
                dir.join("cells")
                    .join(format!("gp_{centre_g}_step_{s:04}.pack")),
            )
            .unwrap();
        }
    }
    centre_g
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        b.len() > 24 && &b[1..4] == b"PNG",
        "{} is not a PNG",
        path.display()
    );
    let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
    let h = u32::from_be_bytes([b[20], b[21], b[22], b[23]]);
    (w, h)
}

fn report(dir: &Path) -> std::process::Output {
    bin().arg("report").arg(dir).output().unwrap()
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// The tilt in the report's band table for `field`, band 1.
fn band_tilt(md: &str, field: &str) -> f64 {
    let line = md
        .lines()
        .find(|l| l.starts_with(&format!("| {field} | 1 |")))
        .unwrap_or_else(|| panic!("no band 1 for {field} in report.md:\n{md}"));
    line.split('|').nth(3).unwrap().trim().parse().unwrap()
}

#[test]
fn every_figure_of_a_tiny_run_and_identical_regeneration() {
    let dir = tmpdir("full");
    let centre = synth_run(&dir, "synthetic-I", 6, true);
    let out = report(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f = dir.join("figures");
    let expect: Vec<(String, (u32, u32))> = vec![
        ("fig06_q_N".into(), (900, 760)),
        ("fig07_map_eps_v".into(), (4 * 380 + 150, 470)),
        ("fig07_map_eps_q".into(), (4 * 380 + 150, 470)),
        ("fig07_map_N".into(), (4 * 380 + 150, 470)),
        ("fig07_map_theta".into(), (4 * 380 + 150, 470)),
        ("fig09_p_porosity".into(), (900, 380)),
        ("bands_eps_q".into(), (530, 470)),
        ("bands_eps_v".into(), (530, 470)),
        ("bands_theta_ccw".into(), (530, 470)),
        ("bands_theta_cw".into(), (530, 470)),
        ("fig17_gamma_eps_v".into(), (1800, 380)),
        ("fig18_paths".into(), (2700, 380)),
        ("fig19_fabric_debond".into(), (2700, 380)),
    ];
    for (name, size) in &expect {
        let png = f.join(format!("{name}.png"));
        assert_eq!(png_size(&png), *size, "{name}");
        assert!(
            std::fs::metadata(&png).unwrap().len() > 5_000,
            "{name} nearly empty"
        );
        let svg = std::fs::read_to_string(f.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.len() > 2_000, "{name}.svg");
    }
    // Cells before and after the burst at step 19 (snapshots 10, 15, 25).
    for s in [15, 25] {
        let d = f.join("cells").join(format!("gp_{centre}_step_{s:04}"));
        assert_eq!(png_size(&d.join("force_chains.png")), (900, 1010));
        assert_eq!(png_size(&d.join("rose_compressive.png")), (700, 760));
        assert_eq!(png_size(&d.join("rose_tensile.png")), (700, 760));
        assert!(d.join("force_chains.svg").exists());
    }
    assert!(
        !f.join("cells")
            .join(format!("gp_{centre}_step_0010"))
            .exists()
    );
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for (name, _) in &expect {
        assert!(
            md.contains(&format!("figures/{name}.png")),
            "{name} not embedded"
        );
    }
    // Stages of the synthetic curve.
    assert!(
        md.contains("| yield (first peak of q) | ε1 = 1.80 %"),
        "{md}"
    );
    assert!(md.contains("N = 400 at ε1 = 1.90 %"), "{md}");
    assert!(
        md.contains("| second rise (end of plateau) | ε1 = 3.0"),
        "{md}"
    );
    assert!(md.contains("| second peak | ε1 = 4.50 %"), "{md}");
    // The band of the synthetic field: tilted 30° on the deformed mesh.
    let t = BAND_TILT;
    let found = band_tilt(&md, "eps_q");
    assert!((found - t).abs() <= 2.0, "tilt {found} vs {t}");
    assert!((band_tilt(&md, "eps_v") - t).abs() <= 2.0);
    // C* near p = 20 MPa, and the Table 2 comparison.
    let cline = md
        .lines()
        .find(|l| l.starts_with("| C* (accelerated"))
        .unwrap();
    let p: f64 = cline
        .split("p = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // The extra compaction starts at p = 20 MPa (ε1 = 1.2 %); the documented
    // threshold (10 % of the linear trend's rise since p0) is first passed
    // at ε1 = 1.44 %, so step 15: p = 22.5 MPa.
    assert!((p - 22.5).abs() <= 1.0, "C* = {p} MPa: {cline}");
    assert!(md.contains("Beside the paper (Table 2, Case I)"));
    // A 6 × 6 mesh is not the paper's Case I.
    assert!(md.contains("A reduced Case I (6 × 6)"), "{md}");
    assert!(!md.contains("The paper's Case I"), "{md}");
    assert!(
        md.contains("| debonding peak | N = 400 at ε1 = 1.90 % |"),
        "{md}"
    );
    assert!(md.contains("| yield ε1 (%) | 1.8 | 1.80 |"), "{md}");
    assert!(md.contains("inside band"), "{md}");
    // report.json: the stages, C*, the band at every output step, the clearest.
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert!(
        (js["stages"]["yield_strain"].as_f64().unwrap() - 0.018).abs() < 1e-9,
        "{js}"
    );
    assert!(js["stages"]["yield_q"].as_f64().unwrap() > 0.0);
    assert!((js["stages"]["n_peak_strain"].as_f64().unwrap() - 0.019).abs() < 1e-9);
    assert_eq!(js["stages"]["n_rising_at_end"], false);
    assert!((js["stages"]["second_peak_strain"].as_f64().unwrap() - 0.045).abs() < 1e-9);
    assert!(js["p_star"].is_null());
    assert!(
        (js["c_star"].as_f64().unwrap() / 1e6 - 22.5).abs() <= 1.0,
        "{js}"
    );
    assert_eq!(
        js["band_fields"],
        serde_json::json!(["eps_q", "eps_v", "theta_ccw", "theta_cw"])
    );
    let bands = js["bands"].as_array().unwrap();
    let steps: std::collections::BTreeSet<u64> =
        bands.iter().map(|b| b["step"].as_u64().unwrap()).collect();
    assert!(
        steps.len() >= 5,
        "bands at every output step with a band: {steps:?}"
    );
    for key in [
        "eps1",
        "field",
        "tilt_deg",
        "angle_to_sigma1_deg",
        "strength",
    ] {
        assert!(bands.iter().all(|b| !b[key].is_null()), "{key}");
        assert!(!js["clearest_band"][key].is_null(), "clearest {key}");
    }
    let ct = js["clearest_band"]["tilt_deg"].as_f64().unwrap();
    assert!((ct - t).abs() <= 2.0, "clearest tilt {ct}");
    // The paper's row of the run's table2_case, for the campaign (Table 2,
    // Case I: 10 MPa, type A, yield at 1.8 %, N peak at 1.9 %).
    assert_eq!(js["paper"]["case"], "I", "{}", js["paper"]);
    assert_eq!(js["paper"]["sigma3_mpa"].as_f64(), Some(10.0));
    assert_eq!(js["paper"]["rve"], "A");
    assert_eq!(js["paper"]["contacts"].as_u64(), Some(1140));
    assert_eq!(js["paper"]["yield_eps1_pct"].as_f64(), Some(1.8));
    assert_eq!(js["paper"]["debond_peak_eps1_pct"].as_f64(), Some(1.9));
    assert!(js["paper"]["c_star_mpa"].is_null());
    assert!(md.contains("figures/fig_paper_map_eps_v.png"), "{md}");
    // The smoothed maps beside the patch ones: PNG only, same size, linked
    // right after their patch map.
    let smooth: Vec<String> = ["eps_v", "eps_q", "N", "theta"]
        .iter()
        .map(|q| format!("fig07_map_{q}"))
        .chain(
            ["eps_v", "eps_q", "N"]
                .iter()
                .map(|q| format!("fig_paper_map_{q}")),
        )
        .collect();
    for name in &smooth {
        let png = f.join(format!("{name}_smooth.png"));
        let (w, h) = png_size(&png);
        assert_eq!(h, 470, "{name}_smooth");
        assert_eq!(png_size(&f.join(format!("{name}.png"))), (w, h), "{name}");
        assert!(
            std::fs::metadata(&png).unwrap().len() > 5_000,
            "{name}_smooth nearly empty"
        );
        assert!(!f.join(format!("{name}_smooth.svg")).exists());
        let patch = md.find(&format!("(figures/{name}.png)")).unwrap();
        let sm = md
            .find(&format!("(figures/{name}_smooth.png)"))
            .unwrap_or_else(|| panic!("{name}_smooth not embedded"));
        assert!(
            sm > patch && !md[patch + name.len() + 14..sm].contains(".png)"),
            "{name}: the smoothed map right after its patch map"
        );
    }
    assert!(md.contains("**Smoothed maps**"), "{md}");
    assert!(!md.contains("smoothed map of"), "{md}");
    // Regenerate: identical bytes.
    let before: Vec<(PathBuf, Vec<u8>)> = files_under(&f)
        .into_iter()
        .chain([dir.join("report.md"), dir.join("report.json")])
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    let out = report(&dir);
    assert!(out.status.success());
    let after = files_under(&f);
    assert_eq!(after.len() + 2, before.len());
    for (p, b) in &before {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} changed", p.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_two_runs() {
    let root = tmpdir("compare");
    let (a, b) = (root.join("mesh14"), root.join("mesh28"));
    synth_run(&a, "case-I", 4, false);
    synth_run(&b, "case-I", 8, false);
    let out_dir = root.join("cmp");
    let out = bin()
        .args(["report", "--compare"])
        .arg(&a)
        .arg(&b)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&out_dir.join("fig23_q_N.png")), (900, 760));
    assert_eq!(png_size(&out_dir.join("fig09_p_porosity.png")), (900, 380));
    for q in ["eps_v", "eps_q", "N"] {
        assert_eq!(
            png_size(&out_dir.join(format!("fig24_map_{q}.png"))),
            (2 * 380 + 150, 470)
        );
        assert!(out_dir.join(format!("fig24_map_{q}.svg")).exists());
    }
    let md = std::fs::read_to_string(out_dir.join("compare.md")).unwrap();
    // Same case name: the folders name the runs.
    assert!(md.contains("| quantity | mesh14 | mesh28 |"), "{md}");
    let svg = std::fs::read_to_string(out_dir.join("fig23_q_N.svg")).unwrap();
    assert!(svg.contains("mesh14") && svg.contains("mesh28"));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn few_steps_and_missing_files_are_reported() {
    let dir = tmpdir("few");
    std::fs::write(
        dir.join("global.csv"),
        "step,eps1,eps3,eps_v,porosity,sigma1,sigma3,p,q,debonded_total,debonded_step,newton_iterations,debonded_tension_step,debonded_shear_step,cuts\n\
         0,0,0,0,0.38,1e7,1e7,1e7,0,0,0,0,0,0,0\n\
         1,0.001,-0.0003,0.0007,0.3799,1.2e7,1e7,1.1e7,2e6,0,0,3,0,0,0\n",
    )
    .unwrap();
    let out = report(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("## Not produced"));
    assert!(md.contains("case.toml: missing"), "{md}");
    assert!(md.contains("no Gauss-point fields"), "{md}");
    assert!(md.contains("no cell snapshots"), "{md}");
    assert!(
        md.contains("| yield (first peak of q) | not found |"),
        "{md}"
    );
    assert_eq!(png_size(&dir.join("figures/fig06_q_N.png")), (900, 760));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_files_are_named() {
    let dir = tmpdir("bad");
    // No global.csv.
    let out = report(&dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("global.csv: missing"), "{err}");
    // A value that is not a number.
    std::fs::write(
        dir.join("global.csv"),
        "step,eps1,eps3,eps_v,porosity,sigma1,sigma3,p,q,debonded_total,debonded_step\n0,0,0,0,0.38,1,1,1,0,0,0\n1,0.001,0,0,0.38,1,1,1,zz,0,0\n",
    )
    .unwrap();
    let out = report(&dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("global.csv line 3") && err.contains("`q`"),
        "{err}"
    );
    // A truncated Gauss file is named in report.md, the rest still produced.
    std::fs::write(
        dir.join("global.csv"),
        "step,eps1,eps3,eps_v,porosity,sigma1,sigma3,p,q,debonded_total,debonded_step\n0,0,0,0,0.38,1,1,1,0,0,0\n1,0.001,0,0,0.38,1,1,1,1,0,0\n",
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("gauss")).unwrap();
    std::fs::write(dir.join("gauss/step_0001.csv"), "g,element,x\n0,0\n").unwrap();
    std::fs::write(dir.join("case.toml"), "name = [oops\n").unwrap();
    let out = report(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("step_0001.csv line 2"), "{md}");
    assert!(md.contains("case.toml: not valid TOML"), "{md}");
    // Not a folder.
    let out = report(&dir.join("nope"));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a run folder"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run cut while debonding still rises (the demo to 3 %): its last step
/// breaks the most bonds, which the report must not call a peak.
#[test]
fn debonding_rising_at_the_end_is_no_peak() {
    let dir = tmpdir("rising");
    synth_run(&dir, "synthetic-cut", 4, false);
    let g = std::fs::read_to_string(dir.join("global.csv")).unwrap();
    let mut lines: Vec<String> = g.lines().take(1 + 31).map(String::from).collect();
    // Step 30 breaks 500 bonds, more than the burst of step 19 (400).
    let last = lines.last_mut().unwrap();
    let mut cols: Vec<String> = last.split(',').map(String::from).collect();
    cols[10] = "500".into();
    *last = cols.join(",");
    std::fs::write(dir.join("global.csv"), lines.join("\n") + "\n").unwrap();
    for s in (35..=STEPS).step_by(5) {
        let _ = std::fs::remove_file(dir.join("gauss").join(format!("step_{s:04}.csv")));
    }
    let out = report(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("A reduced Case I (4 × 4)"), "{md}");
    assert!(
        md.contains(
            "| debonding peak | none: debonding still rising at the end of the run (ε1 = 3.00 %, N = 500 in its last step) |"
        ),
        "{md}"
    );
    assert!(
        md.contains("| debonding peak ε1 (%) | 1.9 | – (still rising at the end of the run) |"),
        "{md}"
    );
    let svg = std::fs::read_to_string(dir.join("figures/fig06_q_N.svg")).unwrap();
    assert!(!svg.contains("N peak"), "fig06 marks no debonding peak");
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert!(js["stages"]["n_peak_strain"].is_null(), "{js}");
    assert_eq!(js["stages"]["n_rising_at_end"], true);
    assert!((js["stages"]["n_max_strain"].as_f64().unwrap() - 0.030).abs() < 1e-9);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stage_and_onset_criteria() {
    let e: Vec<f64> = (0..=STEPS).map(|s| s as f64 * DE).collect();
    let q: Vec<f64> = e.iter().map(|v| q_of(*v)).collect();
    let n: Vec<f64> = e.iter().map(|v| n_of(*v)).collect();
    let st = analysis::detect_stages(&e, &q, &n);
    assert_eq!(st.yield_at, Some(18));
    assert_eq!(st.debond_peak_at, Some(19));
    assert_eq!(st.second_peak_at, Some(45));
    let r = st.second_rise_at.unwrap();
    assert!((29..=31).contains(&r), "second rise at {r}");
    // A curve that only bends over: yield by stiffness loss.
    let q2: Vec<f64> = e.iter().map(|v| (v / 0.01).tanh() * 1e7).collect();
    let st2 = analysis::detect_stages(&e, &q2, &[]);
    assert!(
        st2.yield_at.is_some_and(|i| (8..=20).contains(&i)),
        "{st2:?}"
    );
    assert_eq!(st2.second_peak_at, None);
    // Onset: linear until p = 20, then faster.
    let p: Vec<f64> = (0..40).map(|i| 10.0 + i as f64 * 0.5).collect();
    let d: Vec<f64> = p
        .iter()
        .map(|p| 1e-3 * (p - 10.0) + if *p > 20.0 { 5e-3 * (p - 20.0) } else { 0.0 })
        .collect();
    let i = analysis::compaction_onset(&p, &d, 0.1).unwrap();
    assert!((p[i] - 20.0).abs() <= 1.0, "onset at p = {}", p[i]);
    let lin: Vec<f64> = p.iter().map(|p| 1e-3 * (p - 10.0)).collect();
    assert_eq!(analysis::compaction_onset(&p, &lin, 0.1), None);
}
