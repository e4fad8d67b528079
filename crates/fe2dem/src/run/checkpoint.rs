//! `checkpoint.bin`: the run's whole state in the checksummed frame
//! (`FE2DEMCK`, [`dem::frame`]) around zstd(postcard); README, "File
//! formats".

use super::cells::Cells;
use crate::case::Case;
use crate::error::BadInput;
use anyhow::Context;
use fem::FemState;
use multiscale::{BiaxialRun, DemState, StepRow};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::Path;

/// The checkpoint frame (magic, version, length, checksum; see
/// [`dem::frame`]). Version 3: the cells carry the material's contact law
/// and the pairs' law state (`.pack` version 3). Version 2 checkpoints,
/// whose cells have the earlier layout, are refused by their version
/// (restart the run); version 1 files (no checksum) are still framed.
const CHECKPOINT_FRAME: dem::frame::FrameSpec = dem::frame::FrameSpec {
    magic: b"FE2DEMCK",
    version: 3,
    what: "fe2dem checkpoint",
};

/// Everything needed to continue a run.
#[derive(Serialize, Deserialize)]
pub(crate) struct Checkpoint {
    /// The case as TOML (postcard cannot encode the internally tagged
    /// heterogeneity enum; TOML round-trips it).
    pub case_toml: String,
    pub fem: FemState,
    pub dem: DemState,
    pub rows: Vec<StepRow>,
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

/// Writes the checkpoint of `run` (the case, both states, the rows and the
/// history and VTU series so far).
pub(crate) fn write_checkpoint<M: Cells>(
    path: &Path,
    case: &Case,
    run: &BiaxialRun<M>,
    histories: &[Vec<String>],
    pvd: &[(f64, String)],
) -> anyhow::Result<()> {
    let ck = Checkpoint {
        case_toml: case.to_toml(),
        fem: run.solver.state.clone(),
        dem: run.material.state().into_owned(),
        rows: run.rows.clone(),
        histories: histories.to_vec(),
        pvd: pvd.to_vec(),
    };
    save_checkpoint(path, &ck)
}
