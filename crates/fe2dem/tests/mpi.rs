//! The distributed run (cargo feature `mpi`): `mpirun -np 2` and `-np 3`
//! give the threaded run's bytes (global.csv, Gauss tables, fields,
//! histories, cell snapshots, checkpoint); a checkpoint moves between rank
//! counts both ways; a failure on rank 0 or on a worker ends every rank.
//!
//! Built without the feature these tests have nothing to run and say so;
//! built with it they need `mpirun` on the PATH (Debian: openmpi-bin) and
//! fail without it. A 2×1 mesh (8 Gauss points) of small lattice cells
//! keeps each run to seconds.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_fe2dem");

/// False (with the reason printed) when the binary has no MPI.
fn mpi_built() -> bool {
    if cfg!(feature = "mpi") {
        true
    } else {
        eprintln!(
            "skipped: fe2dem built without the `mpi` feature (run `cargo test --release -p fe2dem --features mpi`)"
        );
        false
    }
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fe2dem-mpi-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small cemented cell (80 disks) as `.pack` and a 2×1 case of `steps`
/// load steps over it; `newton` is put in the case's `[newton]` table.
fn small_case(dir: &Path, steps: usize, newton: &str) -> PathBuf {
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
nx = 2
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
{newton}
[output]
every = 1
checkpoint_every = 1
history_points = [[0.01, 0.01], [0.045, 0.045]]
snapshot_points = [[0.01, 0.01], [0.045, 0.02]]
snapshot_every = 2
"#,
        axial = steps as f64 * 1e-3
    );
    let p = dir.join("small.toml");
    std::fs::write(&p, case).unwrap();
    p
}

/// Runs `cmd`, killing it past `limit` (a hang fails the test instead of
/// stalling CI).
fn run_with_limit(mut cmd: Command, limit: Duration) -> Output {
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!(
                "starting {cmd:?}: {e} (built with the `mpi` feature, these tests need `mpirun` on the PATH: Debian's openmpi-bin)"
            )
        });
    let t = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "{cmd:?} still running after {limit:?} (a hang); stderr: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `fe2dem run CASE --out OUT ARGS` on `ranks` MPI ranks (0: without
/// mpirun, the threaded run).
fn fe2dem(ranks: usize, case: &Path, out: &Path, args: &[&str]) -> Output {
    let mut cmd = if ranks == 0 {
        Command::new(BIN)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["--allow-run-as-root", "--oversubscribe", "-np"])
            .arg(ranks.to_string())
            .arg(BIN);
        c
    };
    cmd.arg("run")
        .arg(case)
        .arg("--out")
        .arg(out)
        .arg("--no-report")
        .args(args);
    run_with_limit(cmd, Duration::from_secs(300))
}

fn ok(o: Output, what: &str) -> Output {
    assert!(
        o.status.success(),
        "{what} failed ({}): {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The files two runs must hold byte for byte: every output but run.log,
/// timings.csv (wall times) and case.toml, and the checkpoint.
fn compared_files(out: &Path) -> Vec<PathBuf> {
    let mut v = vec![
        out.join("global.csv"),
        out.join("fields.pvd"),
        out.join("checkpoint.bin"),
    ];
    for sub in ["gauss", "history", "fields", "cells"] {
        let mut names: Vec<PathBuf> = std::fs::read_dir(out.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        v.extend(names);
    }
    v
}

fn assert_same_bytes(a: &Path, b: &Path) {
    let (fa, fb) = (compared_files(a), compared_files(b));
    let names = |f: &[PathBuf]| -> Vec<_> {
        f.iter()
            .map(|p| p.strip_prefix(p.parent().unwrap()).unwrap().to_owned())
            .collect()
    };
    assert_eq!(
        names(&fa),
        names(&fb),
        "{} against {}",
        a.display(),
        b.display()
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

/// Same bits on 1, 2 and 3 ranks at 1 and 2 threads as on threads alone,
/// and the traffic is in run.log.
#[test]
fn mpi_runs_give_the_threaded_bytes() {
    if !mpi_built() {
        return;
    }
    let d = tmpdir("bits");
    let case = small_case(&d, 3, "");
    ok(
        fe2dem(0, &case, &d.join("threads"), &["--threads", "2"]),
        "threaded run",
    );
    for (ranks, threads) in [(1, "2"), (2, "1"), (3, "1"), (2, "2")] {
        let out = d.join(format!("np{ranks}_t{threads}"));
        let o = ok(
            fe2dem(ranks, &case, &out, &["--threads", threads]),
            "mpirun",
        );
        assert_same_bytes(&d.join("threads"), &out);
        let log = std::fs::read_to_string(out.join("run.log")).unwrap();
        assert_eq!(
            log.contains(&format!("MPI {ranks} ranks")) && log.contains("bytes per evaluation"),
            ranks > 1,
            "run.log's traffic lines (only with several ranks):\n{log}"
        );
        // One voice: the workers print nothing; rank 0 its usual lines once.
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.matches("done 3 load steps").count(), 1, "{err}");
    }
}

/// A checkpoint written on threads resumes on 3 ranks, one written on 3
/// ranks resumes on 2, and one written on 2 ranks on threads: each run
/// ends with the bytes of the uninterrupted threaded run.
#[test]
fn checkpoints_move_between_rank_counts() {
    if !mpi_built() {
        return;
    }
    let d = tmpdir("resume");
    let case = small_case(&d, 3, "");
    ok(fe2dem(0, &case, &d.join("whole"), &[]), "threaded run");
    let stop = ["--stop-after", "1"];
    let resume_stop = ["--resume", "--stop-after", "1"];
    let a = d.join("threads_then_3_then_2");
    ok(fe2dem(0, &case, &a, &stop), "threaded, 1 step");
    ok(fe2dem(3, &case, &a, &resume_stop), "3 ranks, resumed");
    ok(fe2dem(2, &case, &a, &["--resume"]), "2 ranks, resumed");
    assert_same_bytes(&d.join("whole"), &a);
    let b = d.join("2_then_threads");
    ok(
        fe2dem(2, &case, &b, &["--stop-after", "2"]),
        "2 ranks, 2 steps",
    );
    ok(fe2dem(0, &case, &b, &["--resume"]), "threaded, resumed");
    assert_same_bytes(&d.join("whole"), &b);
}

/// A load step that cannot converge fails on rank 0 with the cells on the
/// workers: the message once, exit status 1, every rank ends.
#[test]
fn a_failed_step_on_rank_0_ends_every_rank() {
    if !mpi_built() {
        return;
    }
    let d = tmpdir("fail0");
    let case = small_case(
        &d,
        2,
        "force_tolerance = 1e-14\nmax_iterations = 2\nmax_cuts = 0",
    );
    let case_text = std::fs::read_to_string(&case)
        .unwrap()
        .replace("force_tolerance = 1e-3\n", "");
    std::fs::write(&case, case_text).unwrap();
    let o = fe2dem(2, &case, &d.join("o"), &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("error: run failed at load step 1"), "{err}");
}

/// A worker that fails mid-evaluation (made to panic by
/// `FE2DEM_MPI_FAIL_RANK`) prints its message and ends every rank, rank 0
/// included, instead of leaving it waiting for the answer.
#[test]
fn a_failed_worker_ends_every_rank() {
    if !mpi_built() {
        return;
    }
    let d = tmpdir("fail1");
    let case = small_case(&d, 2, "");
    let mut cmd = Command::new("mpirun");
    cmd.args([
        "--allow-run-as-root",
        "--oversubscribe",
        "-x",
        "FE2DEM_MPI_FAIL_RANK=2",
        "-np",
        "3",
        BIN,
        "run",
    ])
    .arg(&case)
    .arg("--out")
    .arg(d.join("o"))
    .arg("--no-report");
    let o = run_with_limit(cmd, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("rank 2 of 3 failed"), "{err}");
}
