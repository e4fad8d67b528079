//! The files a run writes after each load step: the history lines, the
//! Gauss-point table and VTU of an output step, the cell snapshots,
//! `global.csv` and the checkpoint; and the message when writing fails.

use super::RunOptions;
use super::cells::Cells;
use super::checkpoint::{PendingCheckpoint, spawn_checkpoint, write_checkpoint};
use crate::case::Case;
use crate::output::csv::push_num;
use crate::output::schema::{
    GAUSS_COLUMNS, gauss_header, gauss_values, global_csv, push_gauss_row,
};
use crate::output::vtk;
use anyhow::Context;
use multiscale::{BiaxialRun, GaussPointOutput, StepRow};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The Gauss points of the history files and the cell snapshots, and the
/// series written so far (kept in the checkpoint).
pub(crate) struct StepOutputs<'a> {
    pub out: &'a Path,
    pub ck_path: &'a Path,
    pub case: &'a Case,
    /// Gauss points with a `history/gp_G.csv`.
    pub hist_gp: Vec<usize>,
    /// Gauss points whose cells are saved.
    pub snap_gp: Vec<usize>,
    /// The lines of each history file.
    pub histories: Vec<Vec<String>>,
    /// (ε1, file) of the VTU series.
    pub pvd: Vec<(f64, String)>,
    /// The checkpoint being written behind the next load step, if any.
    pub pending: Option<PendingCheckpoint>,
}

/// A checkpoint that could not be written, with the load step it held.
pub(crate) struct CheckpointFailed {
    pub step: usize,
    pub error: anyhow::Error,
}

impl StepOutputs<'_> {
    /// Appends the history lines of load step `row.step` (only the chosen
    /// Gauss points are homogenised here).
    pub(crate) fn record_histories<M: Cells>(&mut self, run: &BiaxialRun<M>, row: &StepRow) {
        let step = row.step;
        let mesh = run.solver.mesh();
        let xs = mesh.gauss_points();
        let sub = vtk::gauss_subcells(mesh);
        let outputs = run.material.outputs_of(&self.hist_gp);
        for (k, (&g, o)) in self.hist_gp.iter().zip(&outputs).enumerate() {
            let mut line = format!("{step},");
            push_num(&mut line, row.eps1);
            push_gauss_row(&mut line, xs[g], &sub[g], o);
            self.histories[k].push(line);
        }
    }

    /// Writes the files of load step `step` (`last`: the run's last); the
    /// checkpoint is [`Self::checkpoint_behind`]'s.
    pub(crate) fn write<M: Cells>(
        &mut self,
        run: &BiaxialRun<M>,
        step: usize,
        eps1: f64,
        last: bool,
    ) -> anyhow::Result<()> {
        let (out, output) = (self.out, &self.case.output);
        if step.is_multiple_of(output.every) || last {
            let outputs = run.material.outputs();
            let (vtu_rel, _) = write_fields(out, run, step, &outputs)?;
            self.pvd.push((eps1, vtu_rel));
            vtk::write_pvd(&out.join("fields.pvd"), &self.pvd).context("writing fields.pvd")?;
        }
        if step.is_multiple_of(output.snapshot_every) || last {
            let cells = run.material.cells_of(&self.snap_gp);
            for (&g, cell) in self.snap_gp.iter().zip(&cells) {
                let p = out
                    .join("cells")
                    .join(format!("gp_{g}_step_{step:04}.pack"));
                dem::packing::save_pack(cell, &p)?;
            }
        }
        std::fs::write(out.join("global.csv"), global_csv(&run.rows))
            .context("writing global.csv")?;
        write_histories(out, &self.hist_gp, &self.histories)?;
        Ok(())
    }

    /// Waits for the checkpoint being written, if any: the step it holds
    /// once it is complete on disk.
    pub(crate) fn settle(&mut self) -> Result<Option<usize>, CheckpointFailed> {
        match self.pending.take() {
            None => Ok(None),
            Some(p) => {
                let step = p.step();
                p.wait()
                    .map(Some)
                    .map_err(|error| CheckpointFailed { step, error })
            }
        }
    }

    /// Starts the checkpoint of load step `step` on its own thread (the one
    /// before it settled first, [`Self::settle`]); `Some(step)` where it
    /// had to be written in line and is complete already.
    pub(crate) fn checkpoint_behind<M: Cells>(
        &mut self,
        run: &BiaxialRun<M>,
        step: usize,
    ) -> anyhow::Result<Option<usize>> {
        debug_assert!(
            self.pending.is_none(),
            "a checkpoint is still being written"
        );
        Ok(
            match spawn_checkpoint(
                self.ck_path,
                step,
                self.case,
                run,
                &self.histories,
                &self.pvd,
            )? {
                Some(p) => {
                    self.pending = Some(p);
                    None
                }
                None => Some(step),
            },
        )
    }

    /// Writes the checkpoint now, after the one being written, if any.
    pub(crate) fn checkpoint<M: Cells>(&mut self, run: &BiaxialRun<M>) -> anyhow::Result<()> {
        self.settle().map_err(|f| f.error)?;
        write_checkpoint(self.ck_path, self.case, run, &self.histories, &self.pvd)
    }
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

fn write_fields<M: Cells>(
    out: &Path,
    run: &BiaxialRun<M>,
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
            push_num(&mut s, *c);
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

/// The message of a failed output write: which file, what is kept (the
/// last complete checkpoint and its step) and how to go on.
pub(crate) fn output_failure(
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
