//! Bounds on what a run may ask for, checked before anything is allocated
//! or run (README, "Limits").
//!
//! Hard limits (a case beyond them is bad input, exit 2):
//! - at most [`MAX_LOAD_STEPS`] load steps;
//! - the estimated memory below what the machine has available now.
//!
//! The work limit ([`MAX_PARTICLE_STEPS`] particle-steps) is refused too,
//! unless `--force` is given.
//!
//! Memory estimate: every Gauss point holds a committed and a trial cell,
//! and a checkpoint serialises all committed cells once more, so
//! 3 × n_gauss × (cell bytes); a cell's bytes are its serialised size
//! × 1.25 (vector slack). The FEM side is 4 kB per degree of freedom (the
//! sparse LU factors with their fill, the assembly, the state).
//!
//! Work estimate (a lower bound: one Newton iteration per load step, no
//! cuts): n_gauss × disks per cell × load steps × DEM steps per evaluation,
//! with max(⌊steps_per_strain · Δε⌋, 2) DEM steps per evaluation, Δε the
//! strain per step (biaxial, and hydrostatic under strain control, whose
//! gradient per step is Δε on each axis), or 2 (a hydrostatic pressure
//! ramp, whose strain per step is not known beforehand).

use crate::case::{Case, LoadingKind};
use dem::Rve;

/// Most load steps of a run.
pub const MAX_LOAD_STEPS: usize = 100_000;

/// Most particle-steps (disk × DEM step, summed over all cells) a run may
/// be estimated at without `--force`: at 5e7 particle-steps/s per core,
/// about 230 core-days.
pub const MAX_PARTICLE_STEPS: f64 = 1e15;

/// Bytes per FEM degree of freedom in the memory estimate.
pub const FEM_BYTES_PER_DOF: f64 = 4096.0;

/// The memory the system reports as available (`MemAvailable` of
/// /proc/meminfo), in bytes; `None` where it cannot be read.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// What a run is estimated to need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Gauss points (= cells).
    pub gauss_points: usize,
    /// Degrees of freedom of the mesh.
    pub dofs: usize,
    /// Bytes of one cell.
    pub cell_bytes: f64,
    /// Bytes in all.
    pub memory_bytes: f64,
    /// Particle-steps (lower bound).
    pub particle_steps: f64,
}

/// The estimate for `case` with `cell` at every Gauss point (`None`: an
/// `[elastic]` case).
pub fn estimate(case: &Case, cell: Option<&Rve>) -> Estimate {
    let s = &case.specimen;
    let (nx, ny) = (s.nx as f64, s.ny as f64);
    let gauss = 4.0 * nx * ny;
    let nodes = (2.0 * nx + 1.0) * (2.0 * ny + 1.0) - nx * ny;
    let dofs = 2.0 * nodes;
    let fem = dofs * FEM_BYTES_PER_DOF;
    let (cell_bytes, disks, spe) = match cell {
        Some(c) => {
            let raw = postcard::to_allocvec(c).map(|v| v.len()).unwrap_or(0) as f64;
            let d = case.dem.unwrap_or(c.dem);
            (1.25 * raw, c.len() as f64, d.steps_per_strain)
        }
        None => (0.0, 0.0, 0.0),
    };
    let per_eval = if case.loading.kind == LoadingKind::Hydrostatic && !case.hydrostatic_strain() {
        2.0
    } else {
        (spe * case.loading.strain_per_step).floor().max(2.0)
    };
    let load_steps = load_steps_f64(case);
    Estimate {
        gauss_points: gauss as usize,
        dofs: dofs as usize,
        cell_bytes,
        memory_bytes: fem + 3.0 * gauss * cell_bytes,
        particle_steps: gauss * disks * load_steps * per_eval,
    }
}

/// Load steps as a real number (no overflow for absurd inputs).
pub fn load_steps_f64(case: &Case) -> f64 {
    let l = &case.loading;
    let by_strain = |total: f64| (total / l.strain_per_step).round().max(1.0);
    match l.kind {
        LoadingKind::Hydrostatic if case.hydrostatic_strain() => {
            by_strain(l.final_strain.unwrap_or(0.0))
        }
        LoadingKind::Hydrostatic => l.steps.max(1) as f64,
        LoadingKind::Biaxial => by_strain(l.axial_strain),
    }
}

/// Checks the estimate against the available memory (never overridden) and
/// the work limit (overridden by `force`). `source` names the case file.
pub fn check(case: &Case, cell: Option<&Rve>, source: &str, force: bool) -> anyhow::Result<()> {
    let e = estimate(case, cell);
    let gb = |b: f64| format!("{:.3} GB", b / 1e9);
    if let Some(avail) = available_memory()
        && e.memory_bytes > avail as f64
    {
        return Err(crate::commands::bad(format!(
            "{source}: keys `specimen.nx`, `specimen.ny` ({} x {} elements): the run needs an estimated {} ({} Gauss points x 3 cells of {:.0} kB, plus {} for the FEM's {} dofs), above the {} of memory available; use a coarser mesh or a smaller cell",
            case.specimen.nx,
            case.specimen.ny,
            gb(e.memory_bytes),
            e.gauss_points,
            e.cell_bytes / 1e3,
            gb(e.dofs as f64 * FEM_BYTES_PER_DOF),
            e.dofs,
            gb(avail as f64)
        )));
    }
    if e.particle_steps > MAX_PARTICLE_STEPS && !force {
        let spe = case
            .dem
            .map(|d| d.steps_per_strain)
            .or(cell.map(|c| c.dem.steps_per_strain))
            .unwrap_or(0.0);
        return Err(crate::commands::bad(format!(
            "{source}: the run is estimated at {:.3e} particle-steps or more ({} Gauss points x {} disks x {} load steps x DEM steps per evaluation, from `dem.steps_per_strain` = {spe:e} and `loading.strain_per_step` = {:e}), above the limit of {MAX_PARTICLE_STEPS:e} (README, \"Limits\"); `--force` runs it anyway",
            e.particle_steps,
            e.gauss_points,
            cell.map(|c| c.len()).unwrap_or(0),
            load_steps_f64(case),
            case.loading.strain_per_step
        )));
    }
    Ok(())
}

#[cfg(test)]
mod fuzz {
    //! The case-file reader under mutated input: no panic, no hang (every
    //! case parses and is estimated in microseconds), and an error is always
    //! exit status 2.

    use super::*;
    use proptest::prelude::*;

    const CASE: &str = r#"name = "fuzz"
[specimen]
width = 0.05
height = 0.05
nx = 4
ny = 4
[loading]
kind = "biaxial"
confining_pressure = 10e6
strain_per_step = 1e-3
axial_strain = 0.03
steps = 4
final_pressure = 2e7
[cell]
packing = "builtin:yade-rve-A"
consolidate = false
[heterogeneity]
kind = "correlated"
cv = 0.05
seed = 7
correlation_length = 0.01
modes = 16
[newton]
criterion = "either"
tolerance = 1e-2
force_tolerance = 1e-2
max_iterations = 6
max_cuts = 0
accept_unconverged = true
[dem]
steps_per_strain = 1e5
damping = 0.1
[output]
every = 5
history_points = [[0.025, 0.025]]
snapshot_points = [[0.025, 0.025]]
"#;

    fn value() -> impl Strategy<Value = String> {
        prop_oneof![
            Just("9000000000000000000".to_string()),
            Just("4294967296".to_string()),
            Just("-1".to_string()),
            Just("0".to_string()),
            Just("1e308".to_string()),
            Just("-1e308".to_string()),
            Just("1e-300".to_string()),
            Just("nan".to_string()),
            Just("inf".to_string()),
            Just("\"hydrostatic\"".to_string()),
            Just("\"../../x\"".to_string()),
            Just("[[9e18, 0.0]]".to_string()),
            Just("true".to_string()),
            "[-+.0-9e]{1,10}",
            "\\PC{0,12}",
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

        /// Replace the value of one or two keys, or garble one line.
        #[test]
        fn fuzz_case_toml(edits in prop::collection::vec((0usize..64, value(), any::<bool>()), 1..3)) {
            let mut lines: Vec<String> = CASE.lines().map(str::to_string).collect();
            for (at, v, garble) in edits {
                let k = at % lines.len();
                if garble {
                    lines[k] = v;
                } else if let Some((key, _)) = lines[k].split_once(" = ") {
                    lines[k] = format!("{key} = {v}");
                }
            }
            let text = lines.join("\n");
            let t = std::time::Instant::now();
            match Case::parse(&text, "fuzz.toml", "fuzz") {
                Ok(case) => {
                    prop_assert!(case.steps() <= MAX_LOAD_STEPS);
                    let e = estimate(&case, None);
                    prop_assert!(e.memory_bytes >= 0.0);
                    let _ = case.to_toml();
                    let _ = crate::run::folder_name(&case.name);
                }
                Err(e) => prop_assert_eq!(crate::commands::exit_code(&e), 2, "{:#}", e),
            }
            prop_assert!(t.elapsed().as_secs_f64() < 1.0);
        }
    }
}
