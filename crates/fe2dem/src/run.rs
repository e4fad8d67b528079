//! `fe2dem run` and `fe2dem demo`: the coupled multiscale run with its
//! outputs (`docs/cases.md`, "Outputs"), checkpoints and resume.
//!
//! Output folder: `case.toml` (the case as run, every default resolved,
//! with the code version), `run.log` (convergence tables), `global.csv`,
//! `timings.csv`, `gauss/step_NNNN.csv` and `fields/step_NNNN.vtu` +
//! `fields.pvd` every `output.every` steps, `history/gp_G.csv` for the
//! chosen Gauss points, `cells/gp_G_step_NNNN.pack` snapshots, and
//! `checkpoint.bin` (magic, version, zstd(postcard(state))) every
//! `output.checkpoint_every` steps. Files compared between runs (CSV, VTU)
//! carry no wall time, date or host.

use crate::case::Case;
use crate::commands::{BadInput, load_packing};
use crate::output::vtk;
use anyhow::{Context, bail};
use dem::Rve;
use fem::FemState;
use multiscale::{BiaxialConfig, BiaxialRun, DemState, GaussPointOutput, StepRow};
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The built-in demo case (a reduced Case I).
pub const DEMO_CASE: &str = include_str!("../../../cases/demo.toml");

/// The checkpoint frame (magic, version, length, checksum; see
/// [`dem::frame`]). Version 1 files (no checksum) are still read.
const CHECKPOINT_FRAME: dem::frame::FrameSpec = dem::frame::FrameSpec {
    magic: b"FE2DEMCK",
    version: 2,
    what: "fe2dem checkpoint",
};

/// Everything needed to continue a run.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    /// The case as TOML (postcard cannot encode the internally tagged
    /// heterogeneity enum; TOML round-trips it).
    case_toml: String,
    fem: FemState,
    dem: DemState,
    rows: Vec<StepRow>,
    /// CSV lines of every history file so far.
    histories: Vec<Vec<String>>,
    /// (ε1, file) of the VTU series so far.
    pvd: Vec<(f64, String)>,
}

fn save_checkpoint(path: &Path, ck: &Checkpoint) -> anyhow::Result<()> {
    let raw = postcard::to_allocvec(ck).context("encoding the checkpoint")?;
    // Level 1: a Case I checkpoint holds ~100 MB of cell state, written every step.
    let bytes = dem::frame::encode(&CHECKPOINT_FRAME, &raw, 1);
    let tmp = path.with_extension("bin.tmp");
    let written = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(anyhow::Error::new(e).context(format!("writing {}", tmp.display())));
    }
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn load_checkpoint(path: &Path) -> anyhow::Result<Checkpoint> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let cap = crate::limits::available_memory().unwrap_or(u64::MAX) / 2;
    let d = dem::frame::decode(&CHECKPOINT_FRAME, &bytes, cap)
        .map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
    if !d.checked {
        eprintln!(
            "warning: {}: a version-{} checkpoint without a checksum, read unchecked",
            path.display(),
            d.version
        );
    }
    postcard::from_bytes(&d.payload)
        .map_err(|e| BadInput(format!("{}: corrupt checkpoint: {e}", path.display())).into())
}

/// The per-Gauss-point quantities written to `gauss/*.csv`, histories and VTU.
pub const GAUSS_COLUMNS: [&str; 20] = [
    "eps_v",
    "eps_q",
    "gamma",
    "eps_xx",
    "eps_yy",
    "eps_xy",
    "sigma_xx",
    "sigma_yy",
    "sigma_xy",
    "p",
    "q",
    "porosity",
    "coordination",
    "fabric_c",
    "fabric_t",
    "theta",
    "debond_step",
    "debond_total",
    "cn",
    "unbalanced",
];

/// Gauss-point quantities (compression positive): ε_v = tr ε, ε_q = √(2 e:e)
/// with e = ε − ½ tr ε I (2D deviator), γ = 2|ε_xy|, p = ½ tr σ,
/// q = σ1 − σ3 (principal difference).
pub fn gauss_values(o: &GaussPointOutput) -> [f64; 20] {
    let e = o.strain;
    let s = o.stress;
    let ev = e[(0, 0)] + e[(1, 1)];
    let dev = e - Matrix2::identity() * (0.5 * ev);
    let eq = (2.0 * dev.iter().map(|v| v * v).sum::<f64>()).sqrt();
    let p = 0.5 * (s[(0, 0)] + s[(1, 1)]);
    let q = 2.0 * (0.25 * (s[(0, 0)] - s[(1, 1)]).powi(2) + s[(0, 1)].powi(2)).sqrt();
    [
        ev,
        eq,
        2.0 * e[(0, 1)].abs(),
        e[(0, 0)],
        e[(1, 1)],
        e[(0, 1)],
        s[(0, 0)],
        s[(1, 1)],
        s[(0, 1)],
        p,
        q,
        o.porosity,
        o.coordination,
        o.fabric_compressive,
        o.fabric_tensile,
        o.mean_rotation,
        o.debond_load_step.total() as f64,
        o.debond_total.total() as f64,
        o.normal_cohesion,
        o.unbalanced,
    ]
}

fn csv_num(out: &mut String, v: f64) {
    let _ = write!(out, "{v:e}");
}

fn global_csv(rows: &[StepRow]) -> String {
    let mut s = String::from(
        "step,eps1,eps3,eps_v,porosity,sigma1,sigma3,p,q,debonded_total,debonded_step,newton_iterations,debonded_tension_step,debonded_shear_step,cuts,unconverged,force_ratio,cell_evaluations,dem_steps\n",
    );
    for r in rows {
        let _ = write!(s, "{},", r.step);
        for v in [
            r.eps1,
            r.eps3,
            r.eps_v,
            r.mean_porosity,
            r.sigma1,
            r.sigma3,
            0.5 * (r.sigma1 + r.sigma3),
            r.q,
        ] {
            csv_num(&mut s, v);
            s.push(',');
        }
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:e},{},{}",
            r.debond_total.total(),
            r.debond_step.total(),
            r.newton_iterations,
            r.debond_step.tension,
            r.debond_step.shear,
            r.cuts,
            r.unconverged,
            r.force_ratio,
            r.cell_evaluations,
            r.dem_steps
        );
    }
    s
}

fn nearest_gauss(points: &[[f64; 2]], target: [f64; 2]) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (g, x) in points.iter().enumerate() {
        let d = (x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2);
        if d < best.0 {
            best = (d, g);
        }
    }
    best.1
}

/// Options of one run.
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Continue from `out/checkpoint.bin`.
    pub resume: bool,
    /// Directory that relative packing paths are resolved against.
    pub base_dir: PathBuf,
    /// Stop after this many load steps of this invocation (testing kill-and-resume).
    pub max_steps_this_call: Option<usize>,
    /// Clear `out` first if it holds an earlier fe2dem run.
    pub overwrite: bool,
    /// Run past the work limit (never past the memory limit).
    pub force: bool,
    /// The case file as the user named it, for messages (`--resume` hints).
    pub case_source: String,
}

impl RunOptions {
    /// Options for a fresh run of the case at `case_source` into `out`.
    pub fn new(out: PathBuf, case_source: impl Into<String>) -> Self {
        Self {
            out,
            threads: None,
            resume: false,
            base_dir: PathBuf::new(),
            max_steps_this_call: None,
            overwrite: false,
            force: false,
            case_source: case_source.into(),
        }
    }
}

/// True when `dir` holds an fe2dem run (its `case.toml` and `run.log`).
fn is_run_folder(dir: &Path) -> bool {
    dir.join("case.toml").is_file() && dir.join("run.log").is_file()
}

/// Makes `out` ready for a fresh run: absent or empty is fine; a folder
/// holding an fe2dem run is cleared with `overwrite`; anything else is
/// refused (exit 2) naming `--resume`, a new `--out` and `--overwrite`.
fn prepare_out_dir(out: &Path, opts: &RunOptions) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(crate::commands::bad(format!(
            "--out {}: exists and is not a folder",
            out.display()
        )));
    }
    let mut entries = match std::fs::read_dir(out) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(anyhow::Error::new(e).context(format!("reading {}", out.display()))),
    };
    if entries.next().is_none() {
        return Ok(());
    }
    let run = is_run_folder(out);
    if opts.overwrite {
        if !run {
            return Err(crate::commands::bad(format!(
                "--overwrite: {} is not an fe2dem run folder (no case.toml and run.log); it is left as it is: choose another --out",
                out.display()
            )));
        }
        for e in std::fs::read_dir(out)? {
            let p = e?.path();
            let r = if p.is_dir() && !p.is_symlink() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            r.with_context(|| format!("--overwrite: removing {}", p.display()))?;
        }
        return Ok(());
    }
    let what = if !run {
        "holds files that are not an fe2dem run".to_string()
    } else if out.join("checkpoint.bin").is_file() {
        "holds an earlier run (with a checkpoint)".to_string()
    } else {
        "holds an earlier run".to_string()
    };
    Err(crate::commands::bad(format!(
        "--out {}: the folder {what}; a new run does not mix with it: continue it with `--resume`, write to a new `--out`, or clear it with `--overwrite` (only an fe2dem run folder is cleared)",
        out.display()
    )))
}

/// A case name as a single, safe folder name: letters, digits, `-`, `_`
/// and inner `.` kept, anything else (`/`, `..`, spaces) made `_`.
pub fn folder_name(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    while s.starts_with('.') {
        s.replace_range(..1, "_");
    }
    if s.is_empty() {
        s.push_str("case");
    }
    s.truncate(128);
    s
}

/// Load the cell named by the case with the case's `[material]` and
/// `[dem]` (not consolidated yet). An `.xyr` packing is imported with the
/// case's material, so that its contact forces are those of that material.
fn load_template(case: &Case, base: &Path) -> anyhow::Result<Rve> {
    let Some(cell) = &case.cell else {
        return Err(BadInput("the case has no [cell] table".into()).into());
    };
    let spec = &cell.packing;
    let mut rve = if spec == "builtin:yade-rve-A" {
        crate::commands::bench::reference_cell()?
    } else {
        let p = base.join(spec);
        if !p.exists() {
            return Err(BadInput(format!("[cell] packing: {} does not exist", p.display())).into());
        }
        match crate::commands::packing_format(&p)? {
            crate::commands::PackingFormat::Xyr
                if case.material.is_some() || case.dem.is_some() =>
            {
                crate::commands::import_xyr_with(&p, case.material, case.dem)?
            }
            _ => load_packing(&p, None)?,
        }
    };
    let mut mat = rve.material;
    let mut dem_settings = rve.dem;
    if let Some(m) = case.material {
        mat = m;
    }
    if let Some(d) = case.dem {
        dem_settings = d;
    }
    if (mat.thickness - rve.material.thickness).abs() > 1e-12 {
        return Err(BadInput(format!(
            "[material] thickness {} m differs from the packing's {} m",
            mat.thickness, rve.material.thickness
        ))
        .into());
    }
    let cohesion_changed = mat.normal_cohesion != rve.material.normal_cohesion
        || mat.shear_cohesion != rve.material.shear_cohesion;
    rve.set_material(mat, dem_settings);
    if cohesion_changed {
        rve.set_cohesion(mat.normal_cohesion, mat.shear_cohesion);
    }
    rve.check_derived().map_err(|e| {
        BadInput(format!(
            "[cell] packing {spec} with the case's [material] and [dem]: {e}"
        ))
    })?;
    Ok(rve)
}

/// Bring the template cell to σ3 if the case asks.
fn consolidate(case: &Case, rve: &mut Rve, log: &mut Log) -> anyhow::Result<()> {
    if case.cell.as_ref().is_some_and(|c| c.consolidate) {
        let s3 = case.loading.confining_pressure;
        let mut st = dem::Stepper::new();
        let settings = dem::control::ServoSettings {
            tol_unbalanced: 1e-3,
            ..Default::default()
        };
        let t = Instant::now();
        let rep = dem::control::isotropic(rve, &mut st, s3, settings)
            .map_err(|e| anyhow::anyhow!("consolidating the cell to sigma3 = {s3:e} Pa: {e}"))?;
        log.line(&format!(
            "cell consolidated to sigma3 = {s3:e} Pa: {:?} ({:.1} s)",
            rep,
            t.elapsed().as_secs_f64()
        ));
    }
    rve.mark_increment();
    Ok(())
}

/// The run log (`run.log`), also echoed to stderr at `info`.
pub struct Log {
    file: std::fs::File,
    /// The progress bar, if one is shown: terminal lines go above it.
    bar: Option<indicatif::ProgressBar>,
}

impl Log {
    fn open(path: &Path, append: bool) -> anyhow::Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(Self { file, bar: None })
    }

    fn line(&mut self, s: &str) {
        let _ = writeln!(self.file, "{s}");
        match &self.bar {
            Some(b) => b.suspend(|| eprintln!("{s}")),
            None => eprintln!("{s}"),
        }
    }

    fn quiet(&mut self, s: &str) {
        let _ = writeln!(self.file, "{s}");
    }
}

/// What a finished (or stopped) run did, for benchmarks.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Wall time of the load steps of this call (s).
    pub wall_seconds: f64,
    /// Wall time spent in cell evaluations (s).
    pub cell_seconds: f64,
    /// Rows of the load steps done in this call.
    pub rows: Vec<StepRow>,
}

/// The driver's configuration of a case.
fn config_of(case: &Case) -> BiaxialConfig {
    BiaxialConfig {
        width: case.specimen.width,
        height: case.specimen.height,
        nx: case.specimen.nx,
        ny: case.specimen.ny,
        confining_pressure: case.loading.confining_pressure,
        strain_increment: case.loading.strain_per_step,
        steps: case.steps(),
        newton: case.newton_settings(),
        cells: case.cell_options(),
        heterogeneity: case.heterogeneity.clone(),
        hydrostatic_to: case.hydrostatic_to(),
    }
}

/// The noise floor of the residual at the state of a run's checkpoint
/// (`fe2dem bench noise`): `iterations` Newton iterations of the next load
/// step, then R at Δu + ε δu for each ε. `step_rule` overrides the case's
/// DEM step rule.
pub fn noise_probe(
    run_dir: &Path,
    iterations: usize,
    eps: &[f64],
    step_rule: Option<multiscale::StepRule>,
) -> anyhow::Result<(usize, fem::NoiseProbe)> {
    let ck = load_checkpoint(&run_dir.join("checkpoint.bin"))?;
    let case: Case = toml::from_str(&ck.case_toml)
        .map_err(|e| BadInput(format!("the checkpoint's case does not parse: {e}")))?;
    let mut config = config_of(&case);
    if let Some(r) = step_rule {
        config.cells.steps = r;
    }
    let step = ck.fem.step;
    let mut run = BiaxialRun::from_state(config, ck.fem, ck.dem, ck.rows)?;
    Ok((step, run.noise_probe(iterations, eps)?))
}

/// Run a case into `opts.out`.
pub fn run_case(case: Case, opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = opts.threads {
            if n == 0 {
                bail!(BadInput("--threads must be at least 1".into()));
            }
            b = b.num_threads(n);
        }
        b.build()?
    };
    pool.install(|| run_in_pool(case, opts))
}

fn run_in_pool(case: Case, opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let out = &opts.out;
    if let Some(e) = case.elastic.clone() {
        prepare_out_dir(out, opts)?;
        crate::limits::check(&case, None, &opts.case_source, opts.force)?;
        return run_elastic(&case, e, opts);
    }
    let ck_path = out.join("checkpoint.bin");
    let resuming = opts.resume && ck_path.exists();
    if opts.resume && !resuming {
        return Err(BadInput(format!("--resume: no checkpoint at {}", ck_path.display())).into());
    }
    if opts.resume && opts.overwrite {
        return Err(BadInput("--resume and --overwrite exclude each other".into()).into());
    }
    // A fresh run: check the folder, load the cell and check the estimates
    // before anything is written or run.
    let template = if resuming {
        None
    } else {
        prepare_out_dir(out, opts)?;
        let t = load_template(&case, &opts.base_dir)?;
        crate::limits::check(&case, Some(&t), &opts.case_source, opts.force)?;
        let mesh = fem::Mesh::rectangle(
            case.specimen.width,
            case.specimen.height,
            case.specimen.nx,
            case.specimen.ny,
        )?;
        case.heterogeneity
            .strengths(
                &mesh,
                [t.material.normal_cohesion, t.material.shear_cohesion],
            )
            .map_err(|e| BadInput(format!("{}: {e}", opts.case_source)))?;
        Some(t)
    };
    for d in ["", "gauss", "fields", "history", "cells"] {
        std::fs::create_dir_all(out.join(d))
            .with_context(|| format!("creating {}", out.join(d).display()))?;
    }
    let mut log = Log::open(&out.join("run.log"), resuming)?;
    let mut timings = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join("timings.csv"))
        .context("opening timings.csv")?;
    let config = config_of(&case);
    let mut last_checkpoint: Option<usize> = None;
    let (mut run, mut histories, mut pvd) = match template {
        None => {
            let ck = load_checkpoint(&ck_path)?;
            let changed = crate::resume::check_resumable(&ck.case_toml, &case, &opts.case_source)?;
            log.line(&format!(
                "resuming after load step {} from {}",
                ck.fem.step,
                ck_path.display()
            ));
            if !changed.is_empty() {
                log.line(&format!(
                    "resumed with changed keys: {} (case.toml rewritten)",
                    changed.join(", ")
                ));
                write_case_toml(out, &case)?;
            }
            last_checkpoint = Some(ck.fem.step);
            let run = BiaxialRun::from_state(config, ck.fem, ck.dem, ck.rows)?;
            (run, ck.histories, ck.pvd)
        }
        Some(mut template) => {
            write_case_toml(out, &case)?;
            let _ = writeln!(timings, "step,wall_seconds,cell_seconds,cell_share");
            log.line(&format!(
                "fe2dem {} run of case `{}` into {}",
                env!("CARGO_PKG_VERSION"),
                case.name,
                out.display()
            ));
            consolidate(&case, &mut template, &mut log)?;
            let run = BiaxialRun::new(config, &template)?;
            (run, Vec::new(), Vec::new())
        }
    };
    let mesh0 = run.solver.mesh().clone();
    let gps = mesh0.reference_gauss_points();
    let hist_gp: Vec<usize> = case
        .output
        .history_points
        .iter()
        .map(|p| nearest_gauss(&gps, *p))
        .collect();
    let snap_gp: Vec<usize> = case
        .output
        .snapshot_points
        .iter()
        .map(|p| nearest_gauss(&gps, *p))
        .collect();
    if histories.len() != hist_gp.len() {
        histories = vec![Vec::new(); hist_gp.len()];
    }
    let total = case.steps();
    log.quiet(&format!(
        "{} Gauss points ({}x{} Q8), {} disks per cell, {} load steps of {:e}; history points {:?}, snapshots {:?}",
        mesh0.n_gauss_points(),
        case.specimen.nx,
        case.specimen.ny,
        run.material.cell(0).len(),
        total,
        case.loading.strain_per_step,
        hist_gp,
        snap_gp
    ));
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} step {pos}/{len} eta {eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(run.steps_done() as u64);
    log.bar = Some(bar.clone());
    let mut done_now = 0usize;
    let t_run = Instant::now();
    let cell_s0 = run.material.evaluation_seconds();
    let mut summary = RunSummary::default();
    while !run.finished() {
        if opts.max_steps_this_call.is_some_and(|m| done_now >= m) {
            log.line(&format!("stopping after {done_now} load steps as asked"));
            break;
        }
        let t = Instant::now();
        let cell_before = run.material.evaluation_seconds();
        // A ticker shows the Newton iteration and the cells done inside the step.
        let counter = run.material.progress_counter();
        let n_cells = run.material.state().len().max(1) as u64;
        let start = counter.load(std::sync::atomic::Ordering::Relaxed);
        // The ticker waits on a channel, so that it ends as soon as the step
        // does (a plain sleep kept every step waiting up to its period).
        let (stop, ticks) = std::sync::mpsc::channel::<()>();
        let next = run.steps_done() + 1;
        let result = std::thread::scope(|sc| {
            let bar = bar.clone();
            let counter = &counter;
            sc.spawn(move || {
                let period = std::time::Duration::from_millis(200);
                while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                    ticks.recv_timeout(period)
                {
                    let c = counter.load(std::sync::atomic::Ordering::Relaxed) - start;
                    bar.set_message(format!(
                        "load step {next}: Newton iteration {}, cells {}/{n_cells}",
                        c / n_cells + 1,
                        c % n_cells
                    ));
                }
            });
            let r = run.step();
            drop(stop);
            r
        });
        let row = match result {
            Ok(r) => r,
            Err(e) => {
                bar.abandon();
                let msg = format!("run failed at load step {}: {e}", run.steps_done() + 1);
                log.line(&msg);
                log.line(&format!(
                    "outputs and the checkpoint up to load step {} are kept. To go on from there, change only keys that may change on resume — [newton] (e.g. max_iterations, max_cuts, tolerances, accept_unconverged), [output] (except history_points) or loading.axial_strain — and run `fe2dem run {} --out {} --resume`; any other change needs a new --out (why such a step may not converge: README, \"Quick start\", \"Known limit\")",
                    run.steps_done(),
                    opts.case_source,
                    out.display()
                ));
                write_checkpoint(&ck_path, &case, &run, &histories, &pvd)?;
                bail!(msg);
            }
        };
        done_now += 1;
        summary.rows.push(row);
        let wall = t.elapsed().as_secs_f64();
        if let Some(rep) = &run.last_report {
            log.quiet(&format!("{rep}"));
        }
        let step = row.step;
        // Histories: only the chosen Gauss points are homogenised here.
        {
            let mesh = run.solver.mesh();
            let xs = mesh.gauss_points();
            let sub = vtk::gauss_subcells(mesh);
            for (k, &g) in hist_gp.iter().enumerate() {
                let mut line = format!("{step},");
                csv_num(&mut line, row.eps1);
                push_gauss_row(&mut line, xs[g], &sub[g], &run.material.output(g));
                histories[k].push(line);
            }
        }
        let last = run.finished();
        let checkpoint_now = step % case.output.checkpoint_every == 0 || last;
        let written = (|| -> anyhow::Result<()> {
            if step % case.output.every == 0 || last {
                let outputs = run.material.outputs();
                let (vtu_rel, _) = write_fields(out, &run, step, &outputs)?;
                pvd.push((row.eps1, vtu_rel));
                vtk::write_pvd(&out.join("fields.pvd"), &pvd).context("writing fields.pvd")?;
            }
            if step % case.output.snapshot_every == 0 || last {
                for &g in &snap_gp {
                    let p = out
                        .join("cells")
                        .join(format!("gp_{g}_step_{step:04}.pack"));
                    dem::packing::save_pack(run.material.cell(g), &p)?;
                }
            }
            std::fs::write(out.join("global.csv"), global_csv(&run.rows))
                .context("writing global.csv")?;
            write_histories(out, &hist_gp, &histories)?;
            if checkpoint_now {
                write_checkpoint(&ck_path, &case, &run, &histories, &pvd)?;
            }
            Ok(())
        })();
        if let Err(e) = written {
            bar.abandon();
            let msg = output_failure(&e, step, last_checkpoint, opts);
            log.line(&msg);
            bail!(msg);
        }
        if checkpoint_now {
            last_checkpoint = Some(step);
        }
        // The whole step, outputs and checkpoint included, and the part of it
        // spent in the cells (restore + DEM stepping + homogenisation).
        let step_wall = t.elapsed().as_secs_f64();
        let cell_s = run.material.evaluation_seconds() - cell_before;
        let _ = writeln!(
            timings,
            "{step},{step_wall:.3},{cell_s:.3},{:.4}",
            cell_s / step_wall.max(1e-12)
        );
        let msg = format!(
            "eps1 {:.2}% q {:.2} MPa, {} Newton it, {} cells, debonded {}",
            100.0 * row.eps1,
            row.q / 1e6,
            row.newton_iterations,
            row.cell_evaluations,
            row.debond_step.total()
        );
        if row.unconverged > 0 {
            log.line(&format!(
                "WARNING load step {step}: {} sub-step(s) accepted WITHOUT convergence (newton.accept_unconverged, for diagnosis; explained in README, \"Quick start\", the paragraph \"Newton converges when the force ratio ...\")",
                row.unconverged
            ));
        }
        log.quiet(&format!(
            "step {step}: {msg}, {wall:.2} s, {} DEM steps",
            row.dem_steps
        ));
        bar.set_message(msg);
        bar.set_position(step as u64);
    }
    bar.finish_and_clear();
    summary.wall_seconds = t_run.elapsed().as_secs_f64();
    summary.cell_seconds = run.material.evaluation_seconds() - cell_s0;
    log.line(&format!(
        "done {} load steps in this call, {:.1} s wall ({:.1} % in the cells); {} of {} steps complete",
        done_now,
        summary.wall_seconds,
        100.0 * summary.cell_seconds / summary.wall_seconds.max(1e-12),
        run.steps_done(),
        total
    ));
    Ok(summary)
}

/// The message of a failed output write: which file, what is kept (the
/// last complete checkpoint and its step) and how to go on.
fn output_failure(
    e: &anyhow::Error,
    step: usize,
    last_checkpoint: Option<usize>,
    opts: &RunOptions,
) -> String {
    let io = e.chain().find_map(|c| {
        c.downcast_ref::<std::io::Error>().or_else(|| {
            match c.downcast_ref::<dem::error::InputError>() {
                Some(dem::error::InputError::Io { err, .. }) => Some(err),
                _ => None,
            }
        })
    });
    let full = io.is_some_and(|e| e.kind() == std::io::ErrorKind::StorageFull);
    let kept = match last_checkpoint {
        Some(s) => format!(
            "kept: {} after load step {s} (the last complete checkpoint) and the outputs up to it",
            opts.out.join("checkpoint.bin").display()
        ),
        None => "no checkpoint was complete yet; the run must start again".to_string(),
    };
    let how = if last_checkpoint.is_some() {
        format!(
            "; {}continue with `fe2dem run {} --out {} --resume`",
            if full {
                "after freeing space, "
            } else {
                "after fixing the cause, "
            },
            opts.case_source,
            opts.out.display()
        )
    } else {
        String::new()
    };
    format!(
        "load step {step}: writing the outputs failed{}: {e:#}; {kept}{how}",
        if full { " (the disk is full)" } else { "" }
    )
}

fn write_checkpoint(
    path: &Path,
    case: &Case,
    run: &BiaxialRun,
    histories: &[Vec<String>],
    pvd: &[(f64, String)],
) -> anyhow::Result<()> {
    let ck = Checkpoint {
        case_toml: case.to_toml(),
        fem: run.solver.state.clone(),
        dem: run.material.state().clone(),
        rows: run.rows.clone(),
        histories: histories.to_vec(),
        pvd: pvd.to_vec(),
    };
    save_checkpoint(path, &ck)
}

fn push_gauss_row(line: &mut String, x: [f64; 2], corners: &[[f64; 2]; 4], o: &GaussPointOutput) {
    for v in [x[0], x[1]] {
        line.push(',');
        csv_num(line, v);
    }
    for c in corners {
        for v in c {
            line.push(',');
            csv_num(line, *v);
        }
    }
    for v in gauss_values(o) {
        line.push(',');
        csv_num(line, v);
    }
}

fn gauss_header(prefix: &str) -> String {
    let mut h = String::from(prefix);
    h.push_str("x,y,c0x,c0y,c1x,c1y,c2x,c2y,c3x,c3y");
    for c in GAUSS_COLUMNS {
        h.push(',');
        h.push_str(c);
    }
    h.push('\n');
    h
}

fn write_histories(out: &Path, gps: &[usize], histories: &[Vec<String>]) -> anyhow::Result<()> {
    for (k, &g) in gps.iter().enumerate() {
        let mut s = gauss_header("step,eps1,");
        for l in &histories[k] {
            s.push_str(l);
            s.push('\n');
        }
        let p = out.join("history").join(format!("gp_{g}.csv"));
        std::fs::write(&p, s).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

fn write_fields(
    out: &Path,
    run: &BiaxialRun,
    step: usize,
    outputs: &[GaussPointOutput],
) -> anyhow::Result<(String, PathBuf)> {
    let mesh = run.solver.mesh();
    let xs = mesh.gauss_points();
    let cells = vtk::gauss_subcells(mesh);
    let ge = mesh.gauss_per_element();
    let mut s = gauss_header("g,element,");
    let values: Vec<[f64; 20]> = outputs.iter().map(gauss_values).collect();
    for (g, v) in values.iter().enumerate() {
        let _ = write!(s, "{g},{}", g / ge);
        for c in xs[g]
            .iter()
            .chain(cells[g].iter().flatten())
            .chain(v.iter())
        {
            s.push(',');
            csv_num(&mut s, *c);
        }
        s.push('\n');
    }
    let csv_path = out.join("gauss").join(format!("step_{step:04}.csv"));
    std::fs::write(&csv_path, s).with_context(|| format!("writing {}", csv_path.display()))?;
    let mut fields: Vec<vtk::Field<'_>> = GAUSS_COLUMNS
        .iter()
        .enumerate()
        .map(|(k, name)| vtk::Field {
            name,
            values: values.iter().map(|v| v[k]).collect(),
        })
        .collect();
    type Count = fn(&GaussPointOutput) -> u64;
    let by_mode: [(&str, Count); 4] = [
        ("debond_step_tension", |o| o.debond_load_step.tension),
        ("debond_step_shear", |o| o.debond_load_step.shear),
        ("debond_total_tension", |o| o.debond_total.tension),
        ("debond_total_shear", |o| o.debond_total.shear),
    ];
    for (name, count) in by_mode {
        fields.push(vtk::Field {
            name,
            values: outputs.iter().map(|o| count(o) as f64).collect(),
        });
    }
    let rel = format!("fields/step_{step:04}.vtu");
    let vtu = out.join(&rel);
    vtk::write_vtu(&vtu, mesh, &run.solver.state.displacement, &fields)
        .with_context(|| format!("writing {}", vtu.display()))?;
    Ok((rel, vtu))
}

/// Writes `case.toml`: the case as run, every default resolved.
fn write_case_toml(out: &Path, case: &Case) -> anyhow::Result<()> {
    let mut header = format!(
        "# fe2dem {} — the case as run (every default resolved)\n",
        env!("CARGO_PKG_VERSION")
    );
    header.push_str(&case.to_toml());
    std::fs::write(out.join("case.toml"), header).context("writing case.toml")
}

/// What `fe2dem run` was asked.
pub struct RunArgs {
    /// The case file.
    pub case: PathBuf,
    /// `--out` (default `runs/<name>`, the name made a safe folder name).
    pub out: Option<PathBuf>,
    /// `--threads`.
    pub threads: Option<usize>,
    /// `--resume`.
    pub resume: bool,
    /// `--stop-after`.
    pub stop_after: Option<usize>,
    /// Write the report at the end.
    pub report: bool,
    /// `--overwrite`.
    pub overwrite: bool,
    /// `--force`.
    pub force: bool,
}

/// `fe2dem run CASE [--out DIR] [--threads N] [--resume] [--overwrite] [--force]`.
pub fn run_command(a: RunArgs) -> anyhow::Result<()> {
    let case_path = a.case.as_path();
    let case = Case::load(case_path)?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(folder_name(&case.name)));
    let base_dir = case_path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let out_dir = out.clone();
    run_case(
        case,
        &RunOptions {
            out,
            threads: a.threads,
            resume: a.resume,
            base_dir,
            max_steps_this_call: a.stop_after,
            overwrite: a.overwrite,
            force: a.force,
            case_source: case_path.display().to_string(),
        },
    )?;
    if a.report && a.stop_after.is_none() {
        write_report(&out_dir)?;
    }
    Ok(())
}

/// The report at the end of a run: figures and report.md.
fn write_report(out: &Path) -> anyhow::Result<()> {
    let s = crate::report::write_report(out)?;
    eprintln!("report: {}", s.report_md.display());
    Ok(())
}

/// `fe2dem demo [--out DIR]`: the built-in default case.
pub fn demo(out: &Path, report: bool) -> anyhow::Result<()> {
    let case = Case::parse(DEMO_CASE, "built-in demo case", "demo")?;
    // The demo clears its own earlier run (only an fe2dem run folder).
    let mut opts = RunOptions::new(out.to_path_buf(), "the built-in demo case");
    opts.overwrite = is_run_folder(out);
    if opts.overwrite {
        eprintln!("clearing the earlier demo run in {}", out.display());
    }
    run_case(case, &opts)?;
    if report {
        write_report(out)?;
    }
    println!(
        "demo written to {} (global.csv, fields.pvd, history/, cells/)",
        out.display()
    );
    Ok(())
}

/// A case with `[elastic]` instead of cells: the same specimen, loading and
/// Newton settings on a hypoelastic plane-strain material, writing
/// `case.toml`, `run.log` and `global.csv` (no cell fields). For checking a
/// set-up in seconds; no checkpoints.
fn run_elastic(
    case: &Case,
    e: crate::case::ElasticTable,
    opts: &RunOptions,
) -> anyhow::Result<RunSummary> {
    let out = &opts.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut log = Log::open(&out.join("run.log"), false)?;
    std::fs::write(
        out.join("case.toml"),
        format!(
            "# fe2dem {} (elastic check)\n{}",
            env!("CARGO_PKG_VERSION"),
            case.to_toml()
        ),
    )
    .context("writing case.toml")?;
    let mesh = fem::Mesh::rectangle(
        case.specimen.width,
        case.specimen.height,
        case.specimen.nx,
        case.specimen.ny,
    )?;
    let s3 = case.loading.confining_pressure;
    let mut mat = fem::LinearElastic::with_initial_stress(
        mesh.n_gauss_points(),
        e.young,
        e.poisson,
        -s3 * Matrix2::identity(),
    );
    let loads: Vec<fem::LoadStep> = match case.hydrostatic_to() {
        Some(p1) => fem::Hydrostatic::ramp(s3, p1, case.steps())
            .iter()
            .map(|h| fem::LoadStep::hydrostatic(&mesh, h))
            .collect(),
        None => vec![fem::LoadStep::biaxial(
            &mesh,
            &fem::Biaxial::from_strain_increment(&mesh, s3, case.loading.strain_per_step),
        )],
    };
    let mut solver = fem::Solver::new(mesh, case.newton_settings())?;
    let t = Instant::now();
    let mut summary = RunSummary::default();
    log.line(&format!(
        "elastic check of case `{}` (E = {:e} Pa, nu = {})",
        case.name, e.young, e.poisson
    ));
    let mut rows = Vec::new();
    for k in 0..case.steps() {
        let load = &loads[k.min(loads.len() - 1)];
        let rep = solver
            .step(load, &mut mat)
            .map_err(|err| anyhow::anyhow!("load step {}: {err}", k + 1))?;
        log.quiet(&format!("{rep}"));
        let r = rep.response;
        rows.push(StepRow {
            step: k + 1,
            eps1: r.eps1,
            sigma1: r.sigma1,
            sigma3: r.sigma3,
            q: r.sigma1 - r.sigma3,
            eps3: r.eps3,
            eps_v: r.eps_v,
            mean_porosity: 0.0,
            debond_step: Default::default(),
            debond_total: Default::default(),
            newton_iterations: rep.iterations,
            cuts: rep.cuts,
            unconverged: rep.unconverged,
            force_ratio: rep.accepted_force_ratio(),
            cell_evaluations: 0,
            dem_steps: 0,
        });
    }
    std::fs::write(out.join("global.csv"), global_csv(&rows)).context("writing global.csv")?;
    summary.wall_seconds = t.elapsed().as_secs_f64();
    summary.rows = rows;
    log.line(&format!(
        "done {} load steps in {:.2} s",
        case.steps(),
        summary.wall_seconds
    ));
    Ok(summary)
}
