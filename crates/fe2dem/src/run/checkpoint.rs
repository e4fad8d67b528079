//! `checkpoint.bin`: the run's whole state in the checksummed frame
//! (`FE2DEMCK`, [`dem::frame`]) around zstd(postcard); README, "File
//! formats".

use super::cells::Cells;
use crate::case::Case;
use crate::error::BadInput;
use anyhow::Context;
use dem::BondBreaks;
use fem::FemState;
use multiscale::{BiaxialRun, DemState, StepRow};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::Path;

/// The checkpoint frame (magic, version, length, checksum; see
/// [`dem::frame`]). Version 4: each row counts its damped holds
/// ([`StepRow::holds`]). Version 3 (the same without that count) is read,
/// its rows with 0 holds. Version 3 introduced the cells' contact law and
/// the pairs' law state (`.pack` version 3); version 2 checkpoints, whose
/// cells have the earlier layout, are refused by their version (restart
/// the run); version 1 files (no checksum) are still framed.
const CHECKPOINT_FRAME: dem::frame::FrameSpec = dem::frame::FrameSpec {
    magic: b"FE2DEMCK",
    version: 4,
    what: "fe2dem checkpoint",
};

/// The earlier layout that is still read.
const ROWS_WITHOUT_HOLDS: u32 = 3;

/// Everything needed to continue a run (`R`: the row layout, the current
/// one but for reading version 3).
#[derive(Serialize, Deserialize)]
pub(crate) struct Checkpoint<R = StepRow> {
    /// The case as TOML (postcard cannot encode the internally tagged
    /// heterogeneity enum; TOML round-trips it).
    pub case_toml: String,
    pub fem: FemState,
    pub dem: DemState,
    pub rows: Vec<R>,
    /// CSV lines of every history file so far.
    pub histories: Vec<Vec<String>>,
    /// (ε1, file) of the VTU series so far.
    pub pvd: Vec<(f64, String)>,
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

pub(crate) fn load_checkpoint(path: &Path) -> anyhow::Result<Checkpoint> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let cap = crate::limits::available_memory().unwrap_or(u64::MAX) / 2;
    let d = dem::frame::decode_accepting(&CHECKPOINT_FRAME, &[ROWS_WITHOUT_HOLDS], &bytes, cap)
        .map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
    if !d.checked {
        eprintln!(
            "warning: {}: a version-{} checkpoint without a checksum, read unchecked",
            path.display(),
            d.version
        );
    }
    let corrupt =
        |e: postcard::Error| BadInput(format!("{}: corrupt checkpoint: {e}", path.display()));
    if d.version == ROWS_WITHOUT_HOLDS {
        let old: Checkpoint<StepRowV3> = postcard::from_bytes(&d.payload).map_err(corrupt)?;
        return Ok(Checkpoint {
            case_toml: old.case_toml,
            fem: old.fem,
            dem: old.dem,
            rows: old.rows.into_iter().map(StepRow::from).collect(),
            histories: old.histories,
            pvd: old.pvd,
        });
    }
    Ok(postcard::from_bytes(&d.payload).map_err(corrupt)?)
}

/// A version-3 row: [`StepRow`] without `holds`, field for field (postcard
/// is not self-describing, so the layout is spelled out).
#[derive(Serialize, Deserialize)]
pub(crate) struct StepRowV3 {
    step: usize,
    eps1: f64,
    sigma1: f64,
    sigma3: f64,
    q: f64,
    eps3: f64,
    eps_v: f64,
    mean_porosity: f64,
    debond_step: BondBreaks,
    debond_total: BondBreaks,
    newton_iterations: usize,
    cuts: usize,
    unconverged: usize,
    force_ratio: f64,
    cell_evaluations: u64,
    dem_steps: u64,
}

impl From<StepRowV3> for StepRow {
    fn from(r: StepRowV3) -> Self {
        StepRow {
            step: r.step,
            eps1: r.eps1,
            sigma1: r.sigma1,
            sigma3: r.sigma3,
            q: r.q,
            eps3: r.eps3,
            eps_v: r.eps_v,
            mean_porosity: r.mean_porosity,
            debond_step: r.debond_step,
            debond_total: r.debond_total,
            newton_iterations: r.newton_iterations,
            cuts: r.cuts,
            unconverged: r.unconverged,
            force_ratio: r.force_ratio,
            cell_evaluations: r.cell_evaluations,
            dem_steps: r.dem_steps,
            holds: 0,
        }
    }
}

/// The checkpoint of `run` (the case, both states, the rows and the history
/// and VTU series so far), copied out of the run.
fn checkpoint_of<M: Cells>(
    case: &Case,
    run: &BiaxialRun<M>,
    histories: &[Vec<String>],
    pvd: &[(f64, String)],
) -> Checkpoint {
    Checkpoint {
        case_toml: case.to_toml(),
        fem: run.solver.state.clone(),
        dem: run.material.state().into_owned(),
        rows: run.rows.clone(),
        histories: histories.to_vec(),
        pvd: pvd.to_vec(),
    }
}

/// Writes the checkpoint of `run` now.
pub(crate) fn write_checkpoint<M: Cells>(
    path: &Path,
    case: &Case,
    run: &BiaxialRun<M>,
    histories: &[Vec<String>],
    pvd: &[(f64, String)],
) -> anyhow::Result<()> {
    save_checkpoint(path, &checkpoint_of(case, run, histories, pvd))
}

/// A checkpoint being encoded, compressed and written (with its fsync) on a
/// thread of its own while the next load step runs: a Case I checkpoint is
/// ~130 MB of postcard, which took 1–2 s of every step's wall time when it
/// was written in line. The state is copied out first, so the thread shares
/// nothing with the run and the file's bytes are those an in-line write
/// gives. The file is complete only once [`PendingCheckpoint::wait`] says
/// so; until then `checkpoint.bin` is the one before (the write goes to a
/// `.tmp` and is renamed).
pub(crate) struct PendingCheckpoint {
    step: usize,
    handle: std::thread::JoinHandle<anyhow::Result<()>>,
}

/// Starts writing the checkpoint of `run` after load step `step`. Where no
/// thread can be started it is written before this returns.
pub(crate) fn spawn_checkpoint<M: Cells>(
    path: &Path,
    step: usize,
    case: &Case,
    run: &BiaxialRun<M>,
    histories: &[Vec<String>],
    pvd: &[(f64, String)],
) -> anyhow::Result<Option<PendingCheckpoint>> {
    let ck = checkpoint_of(case, run, histories, pvd);
    let owned = path.to_path_buf();
    let spawned = std::thread::Builder::new()
        .name(format!("checkpoint {step}"))
        .spawn(move || save_checkpoint(&owned, &ck));
    match spawned {
        Ok(handle) => Ok(Some(PendingCheckpoint { step, handle })),
        // The copy went with the thread that did not start: copy again.
        Err(_) => {
            write_checkpoint(path, case, run, histories, pvd)?;
            Ok(None)
        }
    }
}

impl PendingCheckpoint {
    /// The load step it holds.
    pub(crate) fn step(&self) -> usize {
        self.step
    }

    /// Waits until the file is written: its step, or why it failed.
    pub(crate) fn wait(self) -> anyhow::Result<usize> {
        match self.handle.join() {
            Ok(r) => r.map(|()| self.step),
            Err(_) => Err(anyhow::anyhow!(
                "the thread writing the checkpoint of load step {} stopped",
                self.step
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row3(step: usize) -> StepRowV3 {
        StepRowV3 {
            step,
            eps1: 1e-3 * step as f64,
            sigma1: 1.1e7,
            sigma3: 1e7,
            q: 1e6,
            eps3: -1e-4,
            eps_v: 9e-4,
            mean_porosity: 0.38,
            debond_step: BondBreaks {
                tension: 1,
                shear: 2,
            },
            debond_total: BondBreaks {
                tension: 3,
                shear: 4,
            },
            newton_iterations: 5,
            cuts: 1,
            unconverged: 0,
            force_ratio: 3e-3,
            cell_evaluations: 64,
            dem_steps: 6400,
        }
    }

    fn checkpoint<R>(rows: Vec<R>) -> Checkpoint<R> {
        let mesh = fem::Mesh::rectangle(0.05, 0.05, 1, 1).unwrap();
        Checkpoint {
            case_toml: "name = \"t\"".into(),
            fem: fem::Solver::new(mesh, fem::NewtonSettings::default())
                .unwrap()
                .state,
            dem: DemState::new(Vec::new()),
            rows,
            histories: vec![vec!["a,b".into()]],
            pvd: vec![(1e-3, "f.vtu".into())],
        }
    }

    /// A version-3 checkpoint (rows without `holds`) is read, its rows
    /// field for field with 0 holds; a version-4 one keeps its holds.
    #[test]
    fn version_3_rows_are_read_with_zero_holds_and_version_4_keeps_them() {
        let dir = std::env::temp_dir().join(format!("fe2dem-ck-v3-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let v3 = dir.join("v3.bin");
        let raw = postcard::to_allocvec(&checkpoint(vec![row3(1), row3(2)])).unwrap();
        let spec3 = dem::frame::FrameSpec {
            version: ROWS_WITHOUT_HOLDS,
            ..CHECKPOINT_FRAME
        };
        std::fs::write(&v3, dem::frame::encode(&spec3, &raw, 1)).unwrap();
        let ck = load_checkpoint(&v3).unwrap();
        assert_eq!(ck.rows.len(), 2);
        assert_eq!(ck.rows[1], StepRow::from(row3(2)));
        assert_eq!(ck.rows[1].step, 2);
        assert_eq!(ck.rows[1].dem_steps, 6400);
        assert_eq!(ck.rows[1].debond_total.shear, 4);
        assert_eq!(ck.rows[1].holds, 0);
        assert_eq!(ck.pvd, vec![(1e-3, "f.vtu".to_string())]);

        let mut rows = ck.rows;
        rows[1].holds = 7;
        let v4 = dir.join("v4.bin");
        save_checkpoint(&v4, &checkpoint(rows.clone())).unwrap();
        assert_eq!(&std::fs::read(&v4).unwrap()[8..12], &4u32.to_le_bytes());
        assert_eq!(load_checkpoint(&v4).unwrap().rows, rows);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
