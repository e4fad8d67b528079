//! The hardening review as regression tests: each reproducer it listed
//! (damaged files, values that used to panic or hang, wrong accepts,
//! reused output folders, exit codes, a full disk, resuming an edited case)
//! is a named test here or in `dem/tests/hardening.rs`. Runs use a 1×1 mesh
//! of small lattice cells, a few seconds each; refusals must come within a
//! second or two.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fe2dem"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fe2dem-hard-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small_cell() -> dem::Rve {
    multiscale::lattice_cell(
        &multiscale::LatticeCell::default(),
        dem::Material::default(),
        dem::DemSettings {
            damping: 0.2,
            ..Default::default()
        },
    )
}

const CASE: &str = r#"name = "small"
[specimen]
width = 0.05
height = 0.05
nx = 1
ny = 1
[loading]
kind = "biaxial"
confining_pressure = 10e6
strain_per_step = 1e-3
axial_strain = 2e-3
[cell]
packing = "cell.pack"
consolidate = true
[newton]
criterion = "force"
force_tolerance = 1e-3
[output]
history_points = [[0.01, 0.01]]
snapshot_points = [[0.01, 0.01]]
"#;

/// Writes the small cell and `CASE` with `from` → `to` (and `extra`
/// appended) into `dir`; returns the case path.
fn case_in(dir: &Path, edits: &[(&str, &str)], extra: &str) -> PathBuf {
    dem::packing::save_pack(&small_cell(), &dir.join("cell.pack")).unwrap();
    let mut text = CASE.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    text.push_str(extra);
    let p = dir.join("case.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&std::ffi::OsStr]) -> (Output, Duration) {
    let t = Instant::now();
    let o = bin().args(args).output().unwrap();
    (o, t.elapsed())
}

fn fe2dem_run(case: &Path, out: &Path, extra: &[&str]) -> (Output, Duration) {
    let mut a: Vec<&std::ffi::OsStr> = vec!["run".as_ref(), case.as_ref(), "--out".as_ref()];
    a.push(out.as_ref());
    a.push("--no-report".as_ref());
    for e in extra {
        a.push(e.as_ref());
    }
    run(&a)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 2, quickly, with every `needles` in the message.
fn assert_refused(o: &Output, took: Duration, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(took < Duration::from_secs(3), "took {took:?}: {err}");
}

fn refused_edit(tag: &str, edits: &[(&str, &str)], extra: &str, needles: &[&str]) {
    let d = tmpdir(tag);
    let case = case_in(&d, edits, extra);
    let (o, t) = fe2dem_run(&case, &d.join("o"), &[]);
    assert_refused(&o, t, needles);
    assert!(!d.join("o").exists(), "a refused run wrote its folder");
}

// ---- Item 1: silent corruption ----------------------------------------

/// One bit flipped in the middle of a checkpoint resumed with exit 0 (and
/// q 10 % off later). Now exit 2 naming the file.
#[test]
fn checkpoint_bit_flip_is_refused_on_resume() {
    let d = tmpdir("ckflip");
    let case = case_in(&d, &[], "");
    let out = d.join("o");
    let (o, _) = fe2dem_run(&case, &out, &["--stop-after", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ck = out.join("checkpoint.bin");
    let mut b = std::fs::read(&ck).unwrap();
    let mid = b.len() / 2;
    b[mid] ^= 0x10;
    std::fs::write(&ck, b).unwrap();
    let (o, t) = fe2dem_run(&case, &out, &["--resume"]);
    assert_refused(&o, t, &["checkpoint.bin", "checksum mismatch"]);
}

/// A checkpoint of version 2 (its cells in the layout before the contact
/// law became a material key) cannot be decoded as the current cells: the
/// resume is refused by its version, exit 2 naming the file, not as
/// "corrupt" data or a panic.
#[test]
fn version_2_checkpoint_is_refused_by_its_version() {
    let d = tmpdir("ckv2");
    let case = case_in(&d, &[], "");
    let out = d.join("o");
    let (o, _) = fe2dem_run(&case, &out, &["--stop-after", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ck = out.join("checkpoint.bin");
    let b = std::fs::read(&ck).unwrap();
    assert_eq!(&b[8..12], &4u32.to_le_bytes());
    let spec = |version| dem::frame::FrameSpec {
        magic: b"FE2DEMCK",
        version,
        what: "fe2dem checkpoint",
    };
    let payload = dem::frame::decode(&spec(4), &b, 1 << 32).unwrap().payload;
    std::fs::write(&ck, dem::frame::encode(&spec(2), &payload, 1)).unwrap();
    let (o, t) = fe2dem_run(&case, &out, &["--resume"]);
    assert_refused(&o, t, &["checkpoint.bin", "unsupported version 2"]);
}

/// A flipped bit in a `.pack` named in `[cell]` or given to `rve info` is
/// exit 2 naming the file (it used to give a changed stress, exit 0).
#[test]
fn pack_bit_flip_is_exit_2_naming_the_file() {
    let d = tmpdir("packflip");
    let p = d.join("cell.pack");
    dem::packing::save_pack(&small_cell(), &p).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    let mid = b.len() / 2;
    b[mid] ^= 1;
    std::fs::write(&p, b).unwrap();
    let (o, t) = run(&["rve".as_ref(), "info".as_ref(), p.as_os_str()]);
    assert_refused(&o, t, &["cell.pack", "checksum mismatch"]);
}

/// A version-1 `.pack` (no checksum) is read, saying so once on stderr.
#[test]
fn version_1_pack_is_read_with_one_warning() {
    let d = tmpdir("v1");
    // A version-1 payload has the version-2 layout (before the contact law
    // became a material key): a shipped cell's.
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/cells/frictional_400.pack"
    );
    let b = std::fs::read(shipped).unwrap();
    assert_eq!(&b[8..12], &2u32.to_le_bytes(), "{shipped}");
    let raw = dem::frame::decode_accepting(&dem::packing::PACK_FRAME, &[2], &b, 1 << 30)
        .unwrap()
        .payload;
    let mut v1 = b"FE2DEMPK".to_vec();
    v1.extend_from_slice(&1u32.to_le_bytes());
    v1.extend_from_slice(&zstd::encode_all(&raw[..], 3).unwrap());
    let p = d.join("old.pack");
    std::fs::write(&p, &v1).unwrap();
    let (o, _) = run(&["rve".as_ref(), "info".as_ref(), p.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("without a checksum").count(), 1);
    assert!(stderr(&o).contains("fe2dem rve upgrade"));
    let (o, _) = run(&["rve".as_ref(), "upgrade".as_ref(), p.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (o, _) = run(&["rve".as_ref(), "info".as_ref(), p.as_os_str()]);
    assert!(o.status.success() && !stderr(&o).contains("checksum"));
}

// ---- Item 2: values that passed validation, then panicked or hung -----

#[test]
fn heterogeneity_modes_9e18_is_refused() {
    refused_edit(
        "modes",
        &[],
        "[heterogeneity]\nkind = \"correlated\"\ncv = 0.05\nseed = 1\ncorrelation_length = 0.01\nmodes = 9000000000000000000\n",
        &["heterogeneity.modes", "line 26"],
    );
}

#[test]
fn hydrostatic_steps_9e18_is_refused() {
    refused_edit(
        "hsteps",
        &[(
            "kind = \"biaxial\"",
            "kind = \"hydrostatic\"\nfinal_pressure = 14e6\nsteps = 9000000000000000000",
        )],
        "",
        &["loading.steps", "line 10"],
    );
}

/// The keys of hydrostatic strain control (`control`, `final_strain`):
/// a key that does not apply to the case's loading, an unknown or
/// impossible value, a run of zero steps or too many: each refused with
/// exit 2, the key and its line (the `[loading]` line when a needed key is
/// missing).
#[test]
fn hydrostatic_strain_keys_are_refused_naming_the_key_and_line() {
    let strain = "kind = \"hydrostatic\"\ncontrol = \"strain\"";
    for (tag, kind, edit, needles) in [
        (
            "control_biaxial",
            "kind = \"biaxial\"\ncontrol = \"strain\"".to_string(),
            None,
            vec!["loading.control", "line 9", "hydrostatic"],
        ),
        (
            "control_pressure_biaxial",
            "kind = \"biaxial\"\ncontrol = \"pressure\"".to_string(),
            None,
            vec!["loading.control", "line 9"],
        ),
        (
            "control_unknown",
            "kind = \"hydrostatic\"\ncontrol = \"force\"\nfinal_strain = 2e-3".to_string(),
            None,
            vec!["loading.control", "line 9", "force"],
        ),
        (
            "final_strain_negative",
            format!("{strain}\nfinal_strain = -0.01"),
            None,
            vec!["loading.final_strain", "line 10"],
        ),
        (
            "final_strain_missing",
            strain.to_string(),
            None,
            vec!["loading.final_strain", "line 7"],
        ),
        (
            // Less than one step of 1e-3: zero load steps.
            "final_strain_zero_steps",
            format!("{strain}\nfinal_strain = 1e-4"),
            None,
            vec!["loading.final_strain", "line 10"],
        ),
        (
            "final_strain_nan",
            format!("{strain}\nfinal_strain = nan"),
            None,
            vec!["loading.final_strain", "line 10"],
        ),
        (
            "strain_steps",
            format!("{strain}\nfinal_strain = 2e-3\nsteps = 4"),
            None,
            vec!["loading.steps", "line 11"],
        ),
        (
            "strain_final_pressure",
            format!("{strain}\nfinal_strain = 2e-3\nfinal_pressure = 14e6"),
            None,
            vec!["loading.final_pressure", "line 11"],
        ),
        (
            "pressure_final_strain",
            "kind = \"hydrostatic\"\nfinal_pressure = 14e6\nsteps = 2\nfinal_strain = 2e-3"
                .to_string(),
            None,
            vec!["loading.final_strain", "line 11"],
        ),
        (
            "biaxial_final_strain",
            "kind = \"biaxial\"\nfinal_strain = 0.01".to_string(),
            None,
            vec!["loading.final_strain", "line 9"],
        ),
        (
            "strain_negative_step",
            format!("{strain}\nfinal_strain = 2e-3"),
            Some(("strain_per_step = 1e-3", "strain_per_step = -1e-3")),
            vec!["loading.strain_per_step", "line 12"],
        ),
        (
            // 4e5 load steps.
            "strain_too_many_steps",
            format!("{strain}\nfinal_strain = 0.4"),
            Some(("strain_per_step = 1e-3", "strain_per_step = 1e-6")),
            vec!["loading.strain_per_step", "load steps"],
        ),
    ] {
        let mut edits = vec![("kind = \"biaxial\"", kind.as_str())];
        edits.extend(edit);
        refused_edit(tag, &edits, "", &needles);
    }
}

/// `nx = ny = 1000` aborted after 8.6 s; now the memory estimate refuses it.
#[test]
fn mesh_1000_by_1000_is_refused_by_the_memory_estimate() {
    refused_edit(
        "nx1000",
        &[("nx = 1\nny = 1", "nx = 1000\nny = 1000")],
        "",
        &["specimen.nx", "GB", "memory available"],
    );
}

#[test]
fn steps_per_strain_1e18_is_refused() {
    refused_edit(
        "spe",
        &[],
        "[dem]\nsteps_per_strain = 1e18\n",
        &["dem.steps_per_strain", "1e18"],
    );
}

#[test]
fn strain_per_step_1e_300_is_refused() {
    refused_edit(
        "sps",
        &[("strain_per_step = 1e-3", "strain_per_step = 1e-300")],
        "",
        &["loading.strain_per_step", "load steps"],
    );
}

/// `force_tolerance = 1e-300`, `max_cuts = 2000` and `accept_unconverged`
/// accepted zero-size sub-steps forever.
#[test]
fn zero_size_substeps_cannot_be_asked_for() {
    refused_edit(
        "ftol",
        &[("force_tolerance = 1e-3", "force_tolerance = 1e-300")],
        "",
        &["newton.force_tolerance"],
    );
    refused_edit(
        "cuts",
        &[(
            "force_tolerance = 1e-3",
            "force_tolerance = 1e-3\nmax_cuts = 2000\naccept_unconverged = true",
        )],
        "",
        &["newton.max_cuts", "0..=20"],
    );
}

#[test]
fn max_cuts_4294967296_is_refused() {
    refused_edit(
        "cuts32",
        &[(
            "force_tolerance = 1e-3",
            "force_tolerance = 1e-3\nmax_cuts = 4294967296",
        )],
        "",
        &["newton.max_cuts"],
    );
}

/// The work estimate (particle-steps) refuses a run beyond 1e15 unless
/// `--force`; `--force` then passes the check (the run is stopped before
/// its first step).
#[test]
fn work_limit_needs_force() {
    let d = tmpdir("work");
    let case = case_in(
        &d,
        &[
            ("nx = 1\nny = 1", "nx = 20\nny = 20"),
            ("strain_per_step = 1e-3", "strain_per_step = 0.04"),
            ("axial_strain = 2e-3", "axial_strain = 0.48"),
        ],
        "[dem]\ndamping = 0.2\nsteps_per_strain = 1e12\n",
    );
    let (o, t) = fe2dem_run(&case, &d.join("o"), &[]);
    assert_refused(
        &o,
        t,
        &["particle-steps", "--force", "dem.steps_per_strain"],
    );
    let (o, _) = fe2dem_run(
        &case,
        &d.join("o"),
        &["--force", "--stop-after", "0", "--threads", "2"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

// ---- Item 3: wrong accepts ---------------------------------------------

/// A `.xyr` with a disk line duplicated gave `stress NaN NaN NaN`, and
/// `rve import` wrote a NaN `.pack`.
#[test]
fn xyr_with_duplicated_disk_is_refused_by_import() {
    let d = tmpdir("dupdisk");
    let mut x = dem::packing::rve_to_xyr(&small_cell(), vec![]);
    x.disks.push(x.disks[3]);
    let p = d.join("dup.xyr");
    std::fs::write(&p, dem::io::write_xyr(&x)).unwrap();
    let out = d.join("dup.pack");
    let (o, t) = run(&[
        "rve".as_ref(),
        "import".as_ref(),
        p.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_refused(&o, t, &["dup.xyr", "coincides with disk 3 on line 7"]);
    assert!(!out.exists());
}

/// `contact_modulus = 1e308` gave a NaN stress.
#[test]
fn contact_modulus_1e308_is_refused() {
    let d = tmpdir("modulus");
    let x = dem::packing::rve_to_xyr(&small_cell(), vec![]);
    let p = d.join("c.xyr");
    std::fs::write(&p, dem::io::write_xyr(&x)).unwrap();
    let m = d.join("m.toml");
    std::fs::write(&m, "[material]\ncontact_modulus = 1e308\n").unwrap();
    let (o, t) = run(&[
        "rve".as_ref(),
        "info".as_ref(),
        p.as_os_str(),
        "--material".as_ref(),
        m.as_os_str(),
    ]);
    assert_refused(&o, t, &["c.xyr", "contact_modulus = 1e308"]);
}

/// History and snapshot points 9e18 m outside the specimen snapped to the
/// nearest Gauss point.
#[test]
fn points_outside_the_specimen_are_refused() {
    refused_edit(
        "hist",
        &[(
            "history_points = [[0.01, 0.01]]",
            "history_points = [[9e18, 0.01]]",
        )],
        "",
        &["output.history_points", "outside the specimen", "line 19"],
    );
    refused_edit(
        "snap",
        &[(
            "snapshot_points = [[0.01, 0.01]]",
            "snapshot_points = [[0.01, -1.0]]",
        )],
        "",
        &["output.snapshot_points", "outside the specimen"],
    );
}

// ---- Item 4: a case [material] different from the packing's -----------

/// An `.xyr` packing in `[cell]` with a `[material]` of another contact
/// modulus exited 1 after 14 s ("singular tangent"): the cell was imported
/// at the default modulus and its contact forces kept. It now starts at
/// the case's material and runs; σ3 is held at the confining pressure.
#[test]
fn xyr_cell_with_case_material_runs() {
    let d = tmpdir("xyrmat");
    let x = dem::packing::rve_to_xyr(&small_cell(), vec![]);
    std::fs::write(d.join("cell.xyr"), dem::io::write_xyr(&x)).unwrap();
    let case = case_in(
        &d,
        &[
            ("packing = \"cell.pack\"", "packing = \"cell.xyr\""),
            ("confining_pressure = 10e6", "confining_pressure = 1e5"),
            ("axial_strain = 2e-3", "axial_strain = 1e-3"),
        ],
        "[material]\ncontact_modulus = 1e9\n[dem]\ndamping = 0.2\n",
    );
    let out = d.join("o");
    let (o, _) = fe2dem_run(&case, &out, &["--threads", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = std::fs::read_to_string(out.join("global.csv")).unwrap();
    let row: Vec<f64> = g
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|t| t.parse().unwrap())
        .collect();
    let sigma3 = row[6];
    assert!((sigma3 - 1e5).abs() < 0.05 * 1e5, "sigma3 {sigma3}");
}

/// The root of the failure above: a `.pack` given another material
/// (`--material`, or a case's `[material]`) kept its contact forces, so its
/// stress was that of the old modulus. With E_c 100 times smaller the
/// stress is now 100 times smaller.
#[test]
fn pack_with_softer_material_has_the_softer_stress() {
    let d = tmpdir("soft");
    let p = d.join("cell.pack");
    dem::packing::save_pack(&small_cell(), &p).unwrap();
    let m = d.join("m.toml");
    std::fs::write(
        &m,
        "[material]\ncontact_modulus = 0.88e9\n[dem]\ndamping = 0.2\n",
    )
    .unwrap();
    let sxx = |extra: &[&std::ffi::OsStr]| -> f64 {
        let mut a: Vec<&std::ffi::OsStr> = vec![
            "rve".as_ref(),
            "info".as_ref(),
            "--json".as_ref(),
            p.as_os_str(),
        ];
        a.extend_from_slice(extra);
        let (o, _) = run(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["stress"][0][0].as_f64().unwrap()
    };
    let stiff = sxx(&[]);
    let soft = sxx(&["--material".as_ref(), m.as_os_str()]);
    assert!((soft / stiff - 0.01).abs() < 1e-9, "{stiff} {soft}");
}

// ---- Item 5: a reused output folder -----------------------------------

/// Running into a folder that holds a finished run exited 0 and mixed the
/// runs (stale files, a second `timings.csv` header). Now it is refused
/// naming `--resume`, `--out` and `--overwrite`; `--overwrite` clears it.
#[test]
fn reused_output_folder_is_refused_then_overwritten() {
    let d = tmpdir("reuse");
    let case = case_in(&d, &[("axial_strain = 2e-3", "axial_strain = 1e-3")], "");
    let out = d.join("o");
    let (o, _) = fe2dem_run(&case, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(out.join("gauss").join("stale.csv"), "x").unwrap();
    let (o, t) = fe2dem_run(&case, &out, &[]);
    assert_refused(&o, t, &["--resume", "--out", "--overwrite"]);
    let (o, _) = fe2dem_run(&case, &out, &["--overwrite"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("gauss").join("stale.csv").exists());
    let timings = std::fs::read_to_string(out.join("timings.csv")).unwrap();
    assert_eq!(timings.matches("step,").count(), 1, "{timings}");
}

/// `--overwrite` never clears a folder that is not an fe2dem run.
#[test]
fn overwrite_leaves_a_foreign_folder_alone() {
    let d = tmpdir("foreign");
    let case = case_in(&d, &[], "");
    let out = d.join("mine");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("thesis.tex"), "precious").unwrap();
    let (o, t) = fe2dem_run(&case, &out, &["--overwrite"]);
    assert_refused(&o, t, &["not an fe2dem run folder"]);
    assert_eq!(
        std::fs::read_to_string(out.join("thesis.tex")).unwrap(),
        "precious"
    );
}

/// `name = "../../x"` wrote outside `runs/`: the default folder is now a
/// single sanitised name under `runs/`.
#[test]
fn case_name_cannot_leave_runs() {
    let d = tmpdir("name");
    let work = d.join("a").join("b");
    std::fs::create_dir_all(&work).unwrap();
    let case = case_in(
        &work,
        &[
            ("name = \"small\"", "name = \"../../x\""),
            ("axial_strain = 2e-3", "axial_strain = 1e-3"),
        ],
        "",
    );
    let o = bin()
        .current_dir(&work)
        .args(["run", "case.toml", "--no-report"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!d.join("x").exists() && !d.join("a").join("x").exists());
    let runs: Vec<_> = std::fs::read_dir(work.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(runs.len(), 1);
    assert!(!runs[0].contains('/'), "{runs:?}");
    let _ = case;
}

// ---- Item 6: exit codes and messages ----------------------------------

#[test]
fn non_utf8_case_material_and_xyr_are_exit_2_with_one_cause() {
    let d = tmpdir("utf8");
    let bad = b"# fe2dem packing text v1\ncell 1 0 0 1\n\xff\xfe\n".to_vec();
    for (name, args) in [("c.toml", vec!["run"]), ("p.xyr", vec!["rve", "info"])] {
        let p = d.join(name);
        std::fs::write(&p, &bad).unwrap();
        let mut a: Vec<&std::ffi::OsStr> = args.iter().map(|s| s.as_ref()).collect();
        a.push(p.as_os_str());
        let (o, t) = run(&a);
        assert_refused(&o, t, &[&format!("{name}:3: not UTF-8")]);
        assert_eq!(stderr(&o).matches("not UTF-8").count(), 1, "{}", stderr(&o));
    }
    let x = d.join("ok.xyr");
    std::fs::write(
        &x,
        dem::io::write_xyr(&dem::packing::rve_to_xyr(&small_cell(), vec![])),
    )
    .unwrap();
    let m = d.join("m.toml");
    std::fs::write(&m, b"[material]\n\xff = 1\n").unwrap();
    let (o, t) = run(&[
        "rve".as_ref(),
        "info".as_ref(),
        x.as_os_str(),
        "--material".as_ref(),
        m.as_os_str(),
    ]);
    assert_refused(&o, t, &["m.toml:2: not UTF-8"]);
}

#[test]
fn packing_path_that_is_a_directory_is_exit_2_said_once() {
    let d = tmpdir("isdir");
    let (o, t) = run(&["rve".as_ref(), "info".as_ref(), d.as_os_str()]);
    assert_refused(&o, t, &["is a directory"]);
    assert_eq!(stderr(&o).matches("directory").count(), 1, "{}", stderr(&o));
}

/// A c_v too large for a positive strength exited 1 naming no key.
#[test]
fn cv_too_large_is_exit_2_naming_the_key() {
    refused_edit(
        "cvbig",
        &[("nx = 1\nny = 1", "nx = 4\nny = 4")],
        "[heterogeneity]\nkind = \"gaussian\"\ncv = 50.0\nseed = 3\n",
        &["heterogeneity.cv", "lower c_v"],
    );
}

/// A `cv` error pointed at the `kind` line.
#[test]
fn cv_error_points_at_the_cv_line() {
    refused_edit(
        "cvline",
        &[],
        "[heterogeneity]\nkind = \"gaussian\"\nseed = 3\ncv = -1.0\n",
        &["heterogeneity.cv", "line 24"],
    );
}

/// `width = -1e308` printed a 309-digit number.
#[test]
fn huge_numbers_are_printed_short() {
    let d = tmpdir("width");
    let case = case_in(&d, &[("width = 0.05", "width = -1e308")], "");
    let (o, t) = fe2dem_run(&case, &d.join("o"), &[]);
    assert_refused(&o, t, &["specimen.width", "-1e308"]);
    assert!(stderr(&o).len() < 300, "{}", stderr(&o));
}

/// `rve envelope` showed `--sigma3` as optional.
#[test]
fn envelope_sigma3_is_required() {
    let o = bin().args(["rve", "envelope", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(help.contains("--sigma3 <SIGMA3>"), "{help}");
    let usage = help.lines().find(|l| l.contains("Usage")).unwrap();
    assert!(
        usage.contains("--sigma3") && !usage.contains("[--sigma3"),
        "{usage}"
    );
    let o = bin()
        .args(["rve", "envelope", "--packing", "x.pack", "--out", "o"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--sigma3"), "{}", stderr(&o));
}

/// An `.xyr` named `.txt` was read as a `.pack`; a BOM was refused.
#[test]
fn packing_format_is_told_by_content_and_a_bom_is_accepted() {
    let d = tmpdir("fmt");
    let text = dem::io::write_xyr(&dem::packing::rve_to_xyr(&small_cell(), vec![]));
    let p = d.join("cell.txt");
    std::fs::write(&p, format!("\u{feff}{text}")).unwrap();
    let (o, _) = run(&["rve".as_ref(), "info".as_ref(), p.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let q = d.join("random.pack");
    std::fs::write(&q, "hello").unwrap();
    let (o, t) = run(&["rve".as_ref(), "info".as_ref(), q.as_os_str()]);
    assert_refused(&o, t, &["random.pack", "neither a .pack file"]);
}

/// The same step was "load step 16" in the Newton table and "step 17" on
/// the step line; a failure read "run failed at load step 1: load step 0".
#[test]
fn step_numbers_agree_in_run_log() {
    let d = tmpdir("steps");
    let case = case_in(&d, &[], "");
    let out = d.join("o");
    let (o, _) = fe2dem_run(&case, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = std::fs::read_to_string(out.join("run.log")).unwrap();
    assert!(
        log.contains("load step 1:") && log.contains("step 1:"),
        "{log}"
    );
    assert!(
        log.contains("load step 2:") && log.contains("step 2:"),
        "{log}"
    );
    assert!(!log.contains("load step 0"), "{log}");
}

// ---- Item 7: a full disk ------------------------------------------------

/// Runs `case` into `out` for one step, puts `/dev/full` behind the
/// checkpoint's temporary file and resumes: the resume must exit 1 naming
/// `needles` on stderr and leave no temporary file.
#[cfg(target_os = "linux")]
fn resume_onto_a_full_disk(case: &Path, out: &Path, needles: &[&str]) {
    let (o, _) = fe2dem_run(case, out, &["--stop-after", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let tmp = out.join("checkpoint.bin.tmp");
    std::os::unix::fs::symlink("/dev/full", &tmp).unwrap();
    let (o, _) = fe2dem_run(case, out, &["--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in {err}");
    }
    assert!(
        std::fs::symlink_metadata(&tmp).is_err(),
        "the .tmp was left"
    );
}

/// "No space left on device" gave exit 1 and nothing else. The message
/// (terminal and run.log) now names the file, what was kept and how to
/// resume, and the partial `.tmp` is removed. The full disk is `/dev/full`
/// behind the checkpoint's temporary file.
#[test]
#[cfg(target_os = "linux")]
fn full_disk_says_what_was_kept_and_how_to_resume() {
    let d = tmpdir("full");
    let case = case_in(&d, &[], "");
    let out = d.join("o");
    resume_onto_a_full_disk(
        &case,
        &out,
        &[
            "checkpoint.bin.tmp",
            "the disk is full",
            "after load step 1",
            "--resume",
        ],
    );
    let log = std::fs::read_to_string(out.join("run.log")).unwrap();
    assert!(log.contains("the disk is full"), "{log}");
    // Space freed: the resume finishes the run.
    let (o, _) = fe2dem_run(&case, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The checkpoint of a step is written while the next step runs. One that
/// fails there is found when the next checkpoint is due: the run stops
/// naming the step the failed one held and the one kept, and the resume
/// from that one gives the uninterrupted run's `global.csv`.
#[test]
#[cfg(target_os = "linux")]
fn a_checkpoint_failing_behind_the_next_step_names_its_step_and_the_kept_one() {
    let d = tmpdir("full_behind");
    let case = case_in(&d, &[("axial_strain = 2e-3", "axial_strain = 4e-3")], "");
    let whole = d.join("whole");
    let (o, _) = fe2dem_run(&case, &whole, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = d.join("o");
    resume_onto_a_full_disk(
        &case,
        &out,
        &[
            "load step 2: writing the outputs failed (the disk is full)",
            "after load step 1 (the last complete checkpoint)",
        ],
    );
    // It stopped when step 3's checkpoint was due, before step 4 ran.
    let g = std::fs::read_to_string(out.join("global.csv")).unwrap();
    assert_eq!(g.lines().count(), 4, "{g}");
    let (o, _) = fe2dem_run(&case, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("global.csv")).unwrap(),
        std::fs::read_to_string(whole.join("global.csv")).unwrap()
    );
}

// ---- Item 8: resuming an edited case -----------------------------------

/// "Resume from the checkpoint after fixing the case" could not be
/// followed: `--resume` refused any edit. [newton], [output] and the final
/// strain may now change; other keys are refused by name.
#[test]
fn resume_accepts_newton_edits_and_names_other_changes() {
    let d = tmpdir("edit");
    let case = case_in(&d, &[], "");
    let out = d.join("o");
    let (o, _) = fe2dem_run(&case, &out, &["--stop-after", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&case).unwrap();
    std::fs::write(
        &case,
        text.replace("confining_pressure = 10e6", "confining_pressure = 11e6"),
    )
    .unwrap();
    let (o, t) = fe2dem_run(&case, &out, &["--resume"]);
    assert_refused(&o, t, &["`loading.confining_pressure`", "[newton]"]);
    std::fs::write(
        &case,
        text.replace(
            "force_tolerance = 1e-3",
            "force_tolerance = 2e-3\nmax_iterations = 30",
        )
        .replace("axial_strain = 2e-3", "axial_strain = 3e-3"),
    )
    .unwrap();
    let (o, _) = fe2dem_run(&case, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = std::fs::read_to_string(out.join("global.csv")).unwrap();
    assert_eq!(g.lines().count(), 4, "{g}");
    let log = std::fs::read_to_string(out.join("run.log")).unwrap();
    assert!(log.contains("newton.force_tolerance"), "{log}");
}

#[test]
fn settle_keys_out_of_range_are_refused_naming_the_key() {
    refused_edit(
        "settle_ratio",
        &[(
            "force_tolerance = 1e-3",
            "force_tolerance = 1e-3\nsettle_ratio = 1.5",
        )],
        "",
        &["newton.settle_ratio", "(0, 1)"],
    );
    refused_edit(
        "settle_steps",
        &[(
            "force_tolerance = 1e-3",
            "force_tolerance = 1e-3\nsettle_ratio = 0.01\nsettle_max_steps = 3",
        )],
        "",
        &["newton.settle_max_steps"],
    );
}

#[test]
fn hold_keys_out_of_range_are_refused_naming_the_key_and_line() {
    for (tag, line, needle) in [
        // Each inserted on line 18 of the case, after force_tolerance.
        ("hold_damping", "hold_damping = 1e-9", "newton.hold_damping"),
        (
            "hold_damping_neg",
            "hold_damping = -1.0",
            "newton.hold_damping",
        ),
        ("max_holds", "max_holds = 0", "newton.max_holds"),
        ("hold_steps", "hold_steps = 1", "newton.hold_steps"),
        (
            "hold_iterations",
            "hold_iterations = 0",
            "newton.hold_iterations",
        ),
        ("hold_after", "hold_after = 0", "newton.hold_after"),
        ("hold_after_big", "hold_after = 1001", "newton.hold_after"),
        (
            "hold_tangent",
            "hold_tangent = \"sometimes\"",
            "newton.hold_tangent",
        ),
        ("hold_stall", "hold_stall = 1.5", "newton.hold_stall"),
        ("hold_stall_neg", "hold_stall = -0.1", "newton.hold_stall"),
        ("hold_stall_nan", "hold_stall = nan", "newton.hold_stall"),
        (
            "hold_tangent_tolerance",
            "hold_tangent_tolerance = 1.0",
            "newton.hold_tangent_tolerance",
        ),
        (
            "hold_tangent_tolerance_neg",
            "hold_tangent_tolerance = -0.01",
            "newton.hold_tangent_tolerance",
        ),
        (
            "hold_start",
            "hold_start = \"undamped_all\"",
            "newton.hold_start",
        ),
    ] {
        refused_edit(
            tag,
            &[(
                "force_tolerance = 1e-3",
                &format!("force_tolerance = 1e-3\n{line}"),
            )],
            "",
            &[needle, "line 18"],
        );
    }
}
