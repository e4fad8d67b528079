//! `fe2dem bench …`: headline figure on the last line as `<name>: <number>`.

use super::load_packing;
use crate::assets::reference_cell;
use clap::Subcommand;
use dem::Stepper;
use nalgebra::Matrix2;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// `fe2dem bench …`
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// DEM stepping speed of one cell (per thread).
    Dem {
        /// Packing (default: the YADE reference type-A cell, built in).
        #[arg(long)]
        packing: Option<PathBuf>,
        /// Material for a `.xyr` packing.
        #[arg(long)]
        material: Option<PathBuf>,
        /// DEM steps per cell.
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
        /// Cells stepped in parallel, one per thread.
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// Noise floor of the residual at a run's checkpointed state: Newton
    /// iterations of the next load step, then ‖R(Δu + ε δu)‖ for each ε.
    Noise {
        /// A run folder holding checkpoint.bin.
        run_dir: PathBuf,
        /// Newton iterations before probing.
        #[arg(long, default_value_t = 4)]
        iterations: usize,
        /// Comma-separated ε values.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "1e-6,1e-5,1e-4,1e-3,1e-2"
        )]
        eps: Vec<f64>,
        /// Override the DEM step rule: per_iteration or per_attempt.
        #[arg(long)]
        step_rule: Option<String>,
    },
    /// Cost of the cell tangents against one cell evaluation (the
    /// reference cell, a 0.1 % axial increment).
    Tangent {
        /// Repetitions of each measurement.
        #[arg(long, default_value_t = 50)]
        repeats: usize,
    },
    /// A coupled run: DEM share of the wall time (default: the demo case, a reduced Case I).
    Run {
        /// Case file (default: the built-in demo case).
        case: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Load steps to time.
        #[arg(long, default_value_t = 5)]
        steps: usize,
    },
    /// One Newton iteration on an N×N Q8 mesh (default 28×28).
    Fem {
        /// Repetitions (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Elements per side (28: the paper's mesh study; 56, 112 for the
        /// cost model of docs/scaling.md).
        #[arg(long, default_value_t = 28)]
        mesh: usize,
    },
}

/// Run a benchmark.
pub fn run(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd {
        BenchCommand::Dem {
            packing,
            material,
            steps,
            threads,
        } => bench_dem(packing, material, steps, threads),
        BenchCommand::Fem { repeats, mesh } => bench_fem(repeats, mesh),
        BenchCommand::Tangent { repeats } => bench_tangent(repeats),
        BenchCommand::Noise {
            run_dir,
            iterations,
            eps,
            step_rule,
        } => bench_noise(&run_dir, iterations, &eps, step_rule.as_deref()),
        BenchCommand::Run {
            case,
            threads,
            steps,
        } => bench_run(case, threads, steps),
    }
}

fn bench_dem(
    packing: Option<std::path::PathBuf>,
    material: Option<std::path::PathBuf>,
    steps: u64,
    threads: usize,
) -> anyhow::Result<()> {
    if threads == 0 || steps == 0 {
        return Err(super::bad("--threads and --steps must be at least 1"));
    }
    let mut base = match &packing {
        Some(p) => load_packing(p, material.as_deref())?,
        None => reference_cell()?,
    };
    base.cell.vel_grad = Matrix2::new(0.0, 0.0, 0.0, -1.0);
    let n = base.len();
    println!(
        "cell: {} disks, {} pairs listed, dt {:.3e} s, L = diag(0, -1) /s, {steps} steps x {threads} cell(s)",
        n,
        base.pairs.len(),
        base.dt
    );

    // Snapshot + restore against 100 steps, on one thread.
    {
        let mut rve = base.clone();
        let mut st = Stepper::new();
        st.run(&mut rve, 200);
        let snap = rve.clone();
        let t = Instant::now();
        st.run(&mut rve, 100);
        let t100 = t.elapsed().as_secs_f64();
        let reps = 200;
        let t = Instant::now();
        let mut copy = snap.clone();
        for _ in 0..reps {
            let s = std::hint::black_box(&snap);
            copy.restore_from(s);
            rve.restore_from(&copy);
        }
        let tsr = t.elapsed().as_secs_f64() / reps as f64;
        println!(
            "snapshot+restore: {:.1} us = {:.2} % of 100 steps ({:.1} us)",
            tsr * 1e6,
            100.0 * tsr / t100,
            t100 * 1e6
        );
    }

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let t = Instant::now();
    let results: Vec<dem::rve::StageTimes> = pool.install(|| {
        (0..threads)
            .into_par_iter()
            .map(|_| {
                let mut rve = base.clone();
                let mut st = Stepper::new();
                st.timing = true;
                st.run(&mut rve, steps);
                st.times
            })
            .collect()
    });
    let wall = t.elapsed().as_secs_f64();
    let tm = results[0];
    let per = |d: std::time::Duration| d.as_secs_f64() / tm.steps as f64 * 1e6;
    println!(
        "per step (thread 0): detection {:.2} us, forces {:.2} us, integration {:.2} us",
        per(tm.detection),
        per(tm.forces),
        per(tm.integration)
    );
    let rate = (n as f64) * (steps as f64) * (threads as f64) / wall;
    println!("wall: {wall:.3} s");
    println!("particle-steps/s: {rate:.3e}");
    Ok(())
}

fn bench_fem(repeats: usize, mesh: usize) -> anyhow::Result<()> {
    if !(1..=1000).contains(&mesh) {
        return Err(super::bad("--mesh must be in [1, 1000]"));
    }
    let r = fem::bench::bench_newton_iteration(mesh, mesh, repeats.max(1));
    println!(
        "mesh: {mesh} x {mesh} Q8, {} dofs, elastic tangent at every Gauss point, one thread",
        r.dofs
    );
    println!("symbolic factorisation (once): {:.3} ms", r.symbolic_ms);
    println!(
        "per iteration (median of {}): assemble {:.3} ms, factorise {:.3} ms, solve {:.3} ms",
        repeats.max(1),
        r.assemble_ms,
        r.factorise_ms,
        r.solve_ms
    );
    println!("newton-iteration-ms: {:.3}", r.total_ms);
    Ok(())
}

fn bench_run(
    case: Option<std::path::PathBuf>,
    threads: Option<usize>,
    steps: usize,
) -> anyhow::Result<()> {
    use crate::case::Case;
    use crate::run::{DEMO_CASE, RunOptions, run_case};
    let source = case
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "the built-in demo case".into());
    let (case, base_dir) = match &case {
        Some(p) => (
            Case::load(p)?,
            p.parent()
                .map(std::path::Path::to_path_buf)
                .unwrap_or_default(),
        ),
        None => (
            Case::parse(DEMO_CASE, "built-in demo case", "demo")?,
            std::path::PathBuf::new(),
        ),
    };
    let out = std::env::temp_dir().join(format!("fe2dem-bench-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let n_cells = case.specimen.nx * case.specimen.ny * 4;
    println!(
        "case `{}`: {}x{} Q8 ({} cells), {} load steps of {:e}, threads {}",
        case.name,
        case.specimen.nx,
        case.specimen.ny,
        n_cells,
        steps,
        case.loading.strain_per_step,
        threads
            .map(|t| t.to_string())
            .unwrap_or_else(|| "all".into())
    );
    let s = run_case(
        case,
        &RunOptions {
            threads,
            base_dir,
            max_steps_this_call: Some(steps),
            ..RunOptions::new(out.clone(), source)
        },
    )?;
    println!("step  newton  cell-evals  dem-steps");
    for r in &s.rows {
        println!(
            "{:4}  {:6}  {:10}  {:9}",
            r.step, r.newton_iterations, r.cell_evaluations, r.dem_steps
        );
    }
    let dem_steps: u64 = s.rows.iter().map(|r| r.dem_steps).sum();
    println!(
        "cell evaluations: {:.1} s of {:.1} s wall = {:.1} % (the rest: FEM assembly, solve, output)",
        s.cell_seconds,
        s.wall_seconds,
        100.0 * s.cell_seconds / s.wall_seconds.max(1e-12)
    );
    println!(
        "DEM steps per second (all cells, all threads): {:.3e}",
        dem_steps as f64 / s.cell_seconds.max(1e-12)
    );
    if let Some(t) = &s.traffic {
        println!(
            "ranks: {}; per evaluation {:.0} bytes (∇Δu out, σ, D back) over {} evaluations, {} bytes other",
            t.ranks,
            t.evaluation_bytes as f64 / t.evaluations.max(1) as f64,
            t.evaluations,
            t.other_bytes
        );
        println!(
            "imbalance (largest over mean cell seconds per rank, per evaluation, time-weighted): {:.3}",
            t.imbalance()
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    println!("wall-seconds: {:.3}", s.wall_seconds);
    Ok(())
}

fn bench_noise(
    run_dir: &std::path::Path,
    iterations: usize,
    eps: &[f64],
    step_rule: Option<&str>,
) -> anyhow::Result<()> {
    let rule = match step_rule {
        None => None,
        Some("per_iteration") => Some(multiscale::StepRule::PerIteration),
        Some("per_attempt") => Some(multiscale::StepRule::PerAttempt),
        Some(other) => {
            return Err(super::bad(format!(
                "--step-rule: expected per_iteration or per_attempt, found {other}"
            )));
        }
    };
    if eps.iter().any(|e| !(e.is_finite() && *e > 0.0 && *e < 1.0)) || eps.is_empty() {
        return Err(super::bad("--eps: values must be in (0, 1)"));
    }
    let (step, probe) = crate::run::noise_probe(run_dir, iterations, eps, rule)?;
    println!(
        "state after load step {step}; force ratio after each of {} iterations: {}",
        probe.iterations.len(),
        probe
            .iterations
            .iter()
            .map(|r| format!("{r:.3e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("|R(u)|/|f| = {:.4e}", probe.force_ratio);
    println!("eps        |R(u+eps du)|/|f|   |R(u+eps du)-R(u)|/|f|   change/(eps |R(u)|/|f|)");
    for r in &probe.rows {
        println!(
            "{:.1e}    {:.4e}          {:.4e}               {:.3e}",
            r.eps,
            r.force_ratio,
            r.change,
            r.change / (r.eps * probe.force_ratio).max(1e-300)
        );
    }
    // What a smooth response cannot explain: the change beyond twice the
    // linear prediction ε‖R‖, largest over ε.
    let floor = probe
        .rows
        .iter()
        .map(|r| (r.change - 2.0 * r.eps * probe.force_ratio).max(0.0))
        .fold(0.0, f64::max);
    println!("noise-floor: {floor:.4e}");
    Ok(())
}

fn bench_tangent(repeats: usize) -> anyhow::Result<()> {
    use dem::tangent::{RelaxedTangent, SlidingRule, TangentCache};
    if repeats == 0 {
        return Err(super::bad("--repeats must be at least 1"));
    }
    let committed = reference_cell()?;
    let grad = Matrix2::new(0.0, 0.0, 0.0, -1e-3);
    let mut trial = committed.clone();
    let mut st = Stepper::new();
    let time = |f: &mut dyn FnMut()| {
        f();
        let t0 = Instant::now();
        for _ in 0..repeats {
            f();
        }
        t0.elapsed().as_secs_f64() / repeats as f64 * 1e6
    };
    let mut n = 0;
    let eval_us = time(&mut || {
        trial.restore_from(&committed);
        n = st.apply_increment(&mut trial, &grad);
    });
    let mut d = nalgebra::Matrix4::zeros();
    let affine_us = time(&mut || d = dem::homogenize::tangent(&trial));
    let mut ws = RelaxedTangent::new();
    let mut cache = TangentCache::new();
    let mut fail = None;
    let mut relaxed = |rule: SlidingRule, cache: &mut TangentCache, fresh: bool| {
        let mut fresh_cache = TangentCache::new();
        let c = if fresh { &mut fresh_cache } else { cache };
        if let Err(e) = ws.compute(&trial, rule, c) {
            fail = Some(e);
        }
    };
    let free_us = time(&mut || relaxed(SlidingRule::Free, &mut cache, false));
    let free_cold_us = time(&mut || relaxed(SlidingRule::Free, &mut cache, true));
    let mut cache_c = TangentCache::new();
    let coulomb_us = time(&mut || relaxed(SlidingRule::Coulomb, &mut cache_c, false));
    if let Some(e) = fail {
        return Err(anyhow::anyhow!("{e}"));
    }
    println!(
        "reference cell ({} disks), one evaluation = restore + {n} DEM steps: {eval_us:.0} us",
        committed.len()
    );
    println!(
        "affine tangent: {affine_us:.1} us ({:.2} % of an evaluation)",
        100.0 * affine_us / eval_us
    );
    println!(
        "relaxed, free sliding, symbolic analysis reused: {free_us:.0} us ({:.1} %)",
        100.0 * free_us / eval_us
    );
    println!(
        "relaxed, free sliding, symbolic analysis each call: {free_cold_us:.0} us ({:.1} %)",
        100.0 * free_cold_us / eval_us
    );
    println!(
        "relaxed, Coulomb slider (LU), symbolic reused: {coulomb_us:.0} us ({:.1} %)",
        100.0 * coulomb_us / eval_us
    );
    println!("relaxed-tangent-share: {:.4}", free_us / eval_us);
    Ok(())
}
