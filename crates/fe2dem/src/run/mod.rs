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
//!
//! Files: `cells` (what the loop asks of the cells, on threads or on MPI
//! ranks), `checkpoint` (the checkpoint format), `folder` (the output
//! folder's rules, `case.toml`), `template` (the template cell), `log`
//! (`run.log`), `progress` (the progress bar and its ticker), `outputs`
//! (the files written after each load step), `elastic` (the `[elastic]`
//! check through the same driver).

pub mod cells;
pub(crate) mod checkpoint;
mod elastic;
mod folder;
mod log;
mod outputs;
mod progress;
mod template;

pub use folder::folder_name;

use crate::case::Case;
use crate::error::BadInput;
use anyhow::{Context, bail};
use cells::Cells;
use checkpoint::load_checkpoint;
use dem::Rve;
use fem::FemState;
use folder::{is_run_folder, prepare_out_dir, write_case_toml};
use log::Log;
use multiscale::{BiaxialConfig, BiaxialRun, DemState, StepRow};
use outputs::{StepOutputs, output_failure};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The built-in demo case (a reduced Case I).
pub const DEMO_CASE: &str = include_str!("../../../../cases/demo.toml");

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

/// What a finished (or stopped) run did, for benchmarks.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Wall time of the load steps of this call (s).
    pub wall_seconds: f64,
    /// Wall time spent in cell evaluations (s).
    pub cell_seconds: f64,
    /// Rows of the load steps done in this call.
    pub rows: Vec<StepRow>,
    /// Traffic and balance of the ranks in this call (MPI runs only).
    pub traffic: Option<cells::Traffic>,
}

/// The driver's configuration of a case.
pub(crate) fn config_of(case: &Case) -> BiaxialConfig {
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
        hydrostatic_strain: case.hydrostatic_strain(),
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
    run_case_with(case, opts, &mut |_, _| true)
}

/// Called after every load step of a run, its outputs written, with the
/// step's row and the run's number of load steps; `false` stops the run
/// there, with a checkpoint of that step written (as `--resume` continues
/// it). Not called by an `[elastic]` check.
pub type AfterStep<'a> = dyn FnMut(&StepRow, usize) -> bool + Send + 'a;

/// [`run_case`], calling `after_step` after every load step (the Python
/// module's progress callback and Ctrl-C).
pub fn run_case_with(
    case: Case,
    opts: &RunOptions,
    after_step: &mut AfterStep<'_>,
) -> anyhow::Result<RunSummary> {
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
    #[cfg(feature = "mpi")]
    if let Some(cluster) = crate::mpi::Cluster::current() {
        let backend = crate::mpi::Ranks::new(cluster, opts.threads);
        return pool.install(|| run_in_pool(case, opts, &backend, after_step));
    }
    pool.install(|| run_in_pool(case, opts, &Threads, after_step))
}

/// Where the cells of a run live: they are made fresh or from a
/// checkpoint's state.
pub(crate) trait Backend {
    /// The material the run steps with.
    type Material: Cells;
    /// Fresh cells from the template.
    fn fresh(
        &self,
        config: BiaxialConfig,
        template: &Rve,
    ) -> anyhow::Result<BiaxialRun<Self::Material>>;
    /// The cells of a checkpoint.
    fn resume(
        &self,
        config: BiaxialConfig,
        fem: FemState,
        dem: DemState,
        rows: Vec<StepRow>,
    ) -> anyhow::Result<BiaxialRun<Self::Material>>;
}

/// Every cell in this process, on the run's threads.
struct Threads;

impl Backend for Threads {
    type Material = multiscale::DemMaterial;

    fn fresh(&self, config: BiaxialConfig, template: &Rve) -> anyhow::Result<BiaxialRun> {
        Ok(BiaxialRun::new(config, template)?)
    }

    fn resume(
        &self,
        config: BiaxialConfig,
        fem: FemState,
        dem: DemState,
        rows: Vec<StepRow>,
    ) -> anyhow::Result<BiaxialRun> {
        Ok(BiaxialRun::from_state(config, fem, dem, rows)?)
    }
}

/// Runs the case inside the run's thread pool.
fn run_in_pool<B: Backend>(
    case: Case,
    opts: &RunOptions,
    backend: &B,
    after_step: &mut AfterStep<'_>,
) -> anyhow::Result<RunSummary> {
    let out = &opts.out;
    if let Some(e) = case.elastic.clone() {
        prepare_out_dir(out, opts)?;
        crate::limits::check(&case, None, &opts.case_source, opts.force)?;
        return elastic::run_elastic(&case, e, opts);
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
        Some(fresh_template(&case, opts)?)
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
    let started = match template {
        None => resume(&case, opts, &ck_path, &mut log, backend)?,
        Some(mut template) => {
            write_case_toml(out, &case)?;
            let _ = writeln!(timings, "step,wall_seconds,cell_seconds,cell_share");
            log.line(&format!(
                "fe2dem {} run of case `{}` into {}",
                env!("CARGO_PKG_VERSION"),
                case.name,
                out.display()
            ));
            template::consolidate(&case, &mut template, &mut log)?;
            let run = backend.fresh(config_of(&case), &template)?;
            Started {
                run,
                histories: Vec::new(),
                pvd: Vec::new(),
                last_checkpoint: None,
            }
        }
    };
    let Started {
        mut run,
        histories,
        pvd,
        last_checkpoint,
    } = started;
    let mesh0 = run.solver.mesh().clone();
    let gps = mesh0.reference_gauss_points();
    let points =
        |ps: &[[f64; 2]]| -> Vec<usize> { ps.iter().map(|p| nearest_gauss(&gps, *p)).collect() };
    let mut files = StepOutputs {
        out,
        ck_path: &ck_path,
        case: &case,
        hist_gp: points(&case.output.history_points),
        snap_gp: points(&case.output.snapshot_points),
        histories,
        pvd,
        pending: None,
    };
    if files.histories.len() != files.hist_gp.len() {
        files.histories = vec![Vec::new(); files.hist_gp.len()];
    }
    let total = case.steps();
    log.quiet(&format!(
        "{} Gauss points ({}x{} Q8), {} disks per cell, {} load steps of {:e}; history points {:?}, snapshots {:?}",
        mesh0.n_gauss_points(),
        case.specimen.nx,
        case.specimen.ny,
        run.material.disks(),
        total,
        case.loading.strain_per_step,
        files.hist_gp,
        files.snap_gp
    ));
    let mut stepping = Stepping {
        opts,
        log,
        timings,
        bar: progress::bar(total, run.steps_done()),
        last_checkpoint,
        done_now: 0,
    };
    stepping.log.bar = Some(stepping.bar.clone());
    let t_run = Instant::now();
    let cell_s0 = run.material.evaluation_seconds();
    let traffic0 = run.material.traffic();
    let mut summary = RunSummary::default();
    while !run.finished() {
        if opts
            .max_steps_this_call
            .is_some_and(|m| stepping.done_now >= m)
        {
            let msg = format!("stopping after {} load steps as asked", stepping.done_now);
            stepping.log.line(&msg);
            break;
        }
        let row = stepping.load_step(&mut run, &mut files)?;
        let go_on = after_step(&row, total);
        let step = row.step;
        summary.rows.push(row);
        if !go_on && !run.finished() {
            stepping.settle(&mut files)?;
            if stepping.last_checkpoint != Some(step) {
                files.checkpoint(&run)?;
                stepping.last_checkpoint = Some(step);
            }
            stepping.log.line(&format!(
                "stopped after load step {step} as the caller asked; the checkpoint of step {step} is kept (continue with --resume)"
            ));
            break;
        }
    }
    stepping.settle(&mut files)?;
    let Stepping {
        mut log,
        bar,
        done_now,
        ..
    } = stepping;
    bar.finish_and_clear();
    summary.wall_seconds = t_run.elapsed().as_secs_f64();
    summary.cell_seconds = run.material.evaluation_seconds() - cell_s0;
    if let (Some(b), Some(a)) = (traffic0, run.material.traffic()) {
        let t = a.since(&b);
        log.line(&format!("this call: {}", t.describe()));
        summary.traffic = Some(t);
    }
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

/// Checks the folder, loads the template cell and checks the estimates
/// and the strength field of a fresh run, before anything is written.
fn fresh_template(case: &Case, opts: &RunOptions) -> anyhow::Result<Rve> {
    prepare_out_dir(&opts.out, opts)?;
    let t = template::load_template(case, &opts.base_dir)?;
    crate::limits::check(case, Some(&t), &opts.case_source, opts.force)?;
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
    Ok(t)
}

/// A run ready to step: the driver and the series written so far.
struct Started<M> {
    run: BiaxialRun<M>,
    histories: Vec<Vec<String>>,
    pvd: Vec<(f64, String)>,
    /// The step of the last complete checkpoint.
    last_checkpoint: Option<usize>,
}

/// The run of a checkpoint, the case checked against the checkpoint's.
fn resume<B: Backend>(
    case: &Case,
    opts: &RunOptions,
    ck_path: &Path,
    log: &mut Log,
    backend: &B,
) -> anyhow::Result<Started<B::Material>> {
    let ck = load_checkpoint(ck_path)?;
    let changed = crate::resume::check_resumable(&ck.case_toml, case, &opts.case_source)?;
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
        write_case_toml(&opts.out, case)?;
    }
    let last_checkpoint = Some(ck.fem.step);
    let run = backend.resume(config_of(case), ck.fem, ck.dem, ck.rows)?;
    Ok(Started {
        run,
        histories: ck.histories,
        pvd: ck.pvd,
        last_checkpoint,
    })
}

/// What the step loop carries from one load step to the next.
struct Stepping<'a> {
    opts: &'a RunOptions,
    log: Log,
    timings: std::fs::File,
    bar: indicatif::ProgressBar,
    /// The step of the last complete checkpoint.
    last_checkpoint: Option<usize>,
    /// Load steps done in this call.
    done_now: usize,
}

impl Stepping<'_> {
    /// Waits for the checkpoint being written, if any, and counts it as the
    /// last complete one; a failed one ends the run with what was kept.
    fn settle(&mut self, files: &mut StepOutputs) -> anyhow::Result<()> {
        match files.settle() {
            Ok(done) => {
                self.last_checkpoint = done.or(self.last_checkpoint);
                Ok(())
            }
            Err(f) => Err(self.output_failed(&f.error, f.step)),
        }
    }

    /// Writing the outputs of load step `step` failed: the message (in
    /// run.log too) with what was kept and how to go on.
    fn output_failed(&mut self, e: &anyhow::Error, step: usize) -> anyhow::Error {
        self.bar.abandon();
        let msg = output_failure(e, step, self.last_checkpoint, self.opts);
        self.log.line(&msg);
        anyhow::anyhow!(msg)
    }

    /// One load step with its outputs, timings and log lines; returns its row.
    fn load_step<M: Cells>(
        &mut self,
        run: &mut BiaxialRun<M>,
        files: &mut StepOutputs,
    ) -> anyhow::Result<StepRow> {
        let t = Instant::now();
        let cell_before = run.material.evaluation_seconds();
        // A ticker shows the Newton iteration and the cells done inside the step.
        let counter = run.material.progress_counter();
        let n_cells = run.material.len().max(1) as u64;
        let traffic_before = run.material.traffic();
        let next = run.steps_done() + 1;
        let result = progress::with_ticker(&self.bar, &counter, n_cells, next, || run.step());
        let row = match result {
            Ok(r) => r,
            Err(e) => {
                self.bar.abandon();
                let msg = format!("run failed at load step {}: {e}", run.steps_done() + 1);
                self.log.line(&msg);
                self.log.line(&format!(
                    "outputs and the checkpoint up to load step {} are kept. To go on from there, change only keys that may change on resume — [newton] (e.g. max_iterations, max_cuts, tolerances, accept_unconverged), [output] (except history_points) or loading.axial_strain / loading.final_strain — and run `fe2dem run {} --out {} --resume`; any other change needs a new --out (why such a step may not converge: README, \"Quick start\", \"Known limit\")",
                    run.steps_done(),
                    self.opts.case_source,
                    self.opts.out.display()
                ));
                self.settle(files)?;
                files.checkpoint(run)?;
                bail!(msg);
            }
        };
        self.done_now += 1;
        let wall = t.elapsed().as_secs_f64();
        if let Some(rep) = &run.last_report {
            self.log.quiet(&format!("{rep}"));
        }
        let step = row.step;
        files.record_histories(run, &row);
        let last = run.finished();
        let checkpoint_now = step % files.case.output.checkpoint_every == 0 || last;
        if let Err(e) = files.write(run, step, row.eps1, last) {
            self.settle(files)?;
            return Err(self.output_failed(&e, step));
        }
        if checkpoint_now {
            // The one before is complete before the next one starts.
            self.settle(files)?;
            match files.checkpoint_behind(run, step) {
                Ok(done) => self.last_checkpoint = done.or(self.last_checkpoint),
                Err(e) => return Err(self.output_failed(&e, step)),
            }
        }
        // The whole step and its outputs, with any wait for the checkpoint
        // of the step before (this step's is written behind the next one),
        // and the part of it spent in the cells (restore + DEM stepping +
        // homogenisation).
        let step_wall = t.elapsed().as_secs_f64();
        let cell_s = run.material.evaluation_seconds() - cell_before;
        let _ = writeln!(
            self.timings,
            "{step},{step_wall:.3},{cell_s:.3},{:.4}",
            cell_s / step_wall.max(1e-12)
        );
        let mut msg = format!(
            "eps1 {:.2}% q {:.2} MPa, {} Newton it, {} cells, debonded {}",
            100.0 * row.eps1,
            row.q / 1e6,
            row.newton_iterations,
            row.cell_evaluations,
            row.debond_step.total()
        );
        if row.holds > 0 {
            msg.push_str(&format!(", {} damped holds", row.holds));
        }
        if row.unconverged > 0 {
            self.log.line(&format!(
                "WARNING load step {step}: {} sub-step(s) accepted WITHOUT convergence (newton.accept_unconverged, for diagnosis; explained in README, \"Quick start\", the paragraph \"Newton converges when the force ratio ...\")",
                row.unconverged
            ));
        }
        self.log.quiet(&format!(
            "step {step}: {msg}, {wall:.2} s, {} DEM steps",
            row.dem_steps
        ));
        if let (Some(b), Some(a)) = (traffic_before, run.material.traffic()) {
            self.log
                .quiet(&format!("step {step}: {}", a.since(&b).describe()));
        }
        self.bar.set_message(msg);
        self.bar.set_position(step as u64);
        Ok(row)
    }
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
