//! A case with `[elastic]` instead of cells: the same specimen, loading and
//! Newton settings through the same driver ([`BiaxialRun`]) on a
//! hypoelastic plane-strain material.

use super::log::Log;
use super::{RunOptions, RunSummary, config_of};
use crate::case::{Case, ElasticTable};
use crate::output::schema::global_csv;
use anyhow::Context;
use multiscale::BiaxialRun;
use nalgebra::Matrix2;
use std::time::Instant;

/// Runs the elastic check, writing `case.toml`, `run.log` and `global.csv`
/// (no cell fields). For checking a set-up in seconds; no checkpoints.
pub(crate) fn run_elastic(
    case: &Case,
    e: ElasticTable,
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
    let mat = fem::LinearElastic::with_initial_stress(
        mesh.n_gauss_points(),
        e.young,
        e.poisson,
        -s3 * Matrix2::identity(),
    );
    let mut run = BiaxialRun::with_material(config_of(case), mesh, mat)?;
    let t = Instant::now();
    let mut summary = RunSummary::default();
    log.line(&format!(
        "elastic check of case `{}` (E = {:e} Pa, nu = {})",
        case.name, e.young, e.poisson
    ));
    for k in 0..case.steps() {
        run.step()
            .map_err(|err| anyhow::anyhow!("load step {}: {err}", k + 1))?;
        if let Some(rep) = &run.last_report {
            log.quiet(&format!("{rep}"));
        }
    }
    std::fs::write(out.join("global.csv"), global_csv(&run.rows)).context("writing global.csv")?;
    summary.wall_seconds = t.elapsed().as_secs_f64();
    summary.rows = run.rows;
    log.line(&format!(
        "done {} load steps in {:.2} s",
        case.steps(),
        summary.wall_seconds
    ));
    Ok(summary)
}
