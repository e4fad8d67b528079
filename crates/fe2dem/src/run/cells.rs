//! What the run loop asks of the cells besides the driver's
//! [`RunMaterial`]: progress, timing, the per-Gauss-point outputs, the
//! snapshot cells and the whole state for a checkpoint. [`DemMaterial`]
//! (every cell in this process, on threads) answers from memory; the
//! distributed material of the `mpi` feature (`crate::mpi`) gathers from
//! its ranks what is asked, and only then.

use dem::Rve;
use multiscale::{DemMaterial, DemState, GaussPointOutput, RunMaterial};
use std::borrow::Cow;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;

/// Work and traffic of a distributed material, summed over its evaluations
/// (rank 0's view).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Traffic {
    /// Ranks.
    pub ranks: usize,
    /// Material evaluations (Newton iterations, start-up ones included).
    pub evaluations: u64,
    /// Bytes rank 0 sent and received in the evaluations (∇Δu out; σ, D
    /// and counters back).
    pub evaluation_bytes: u64,
    /// Bytes of every other message (commands, summaries, gathered outputs,
    /// cells and states).
    pub other_bytes: u64,
    /// Σ over evaluations of the largest rank's cell seconds.
    pub max_rank_seconds: f64,
    /// Σ over evaluations of the mean over ranks of the cell seconds.
    pub mean_rank_seconds: f64,
}

impl Traffic {
    /// The change since `before`.
    pub fn since(&self, before: &Traffic) -> Traffic {
        Traffic {
            ranks: self.ranks,
            evaluations: self.evaluations - before.evaluations,
            evaluation_bytes: self.evaluation_bytes - before.evaluation_bytes,
            other_bytes: self.other_bytes - before.other_bytes,
            max_rank_seconds: self.max_rank_seconds - before.max_rank_seconds,
            mean_rank_seconds: self.mean_rank_seconds - before.mean_rank_seconds,
        }
    }

    /// Largest over mean cell seconds per rank, weighted by the time of
    /// each evaluation (1: balanced); 1 when nothing was measured.
    pub fn imbalance(&self) -> f64 {
        if self.mean_rank_seconds > 0.0 {
            self.max_rank_seconds / self.mean_rank_seconds
        } else {
            1.0
        }
    }

    /// One line for run.log.
    pub fn describe(&self) -> String {
        format!(
            "MPI {} ranks: {} evaluations, {:.0} bytes per evaluation (∇Δu out, σ, D back), {} bytes other; cell-seconds imbalance (largest/mean rank) {:.3}",
            self.ranks,
            self.evaluations,
            self.evaluation_bytes as f64 / self.evaluations.max(1) as f64,
            self.other_bytes,
            self.imbalance()
        )
    }
}

/// The cells as the run loop sees them.
pub trait Cells: RunMaterial {
    /// Cells evaluated so far, for the progress ticker (another thread
    /// reads it).
    fn progress_counter(&self) -> Arc<AtomicU64>;
    /// Wall time spent evaluating cells since the material was made (s).
    fn evaluation_seconds(&self) -> f64;
    /// Disks of the cell of Gauss point 0 (for the log).
    fn disks(&self) -> usize;
    /// Results of the Gauss points `points` (committed state), in that order.
    fn outputs_of(&self, points: &[usize]) -> Vec<GaussPointOutput>;
    /// Results of every Gauss point, in Gauss order.
    fn outputs(&self) -> Vec<GaussPointOutput>;
    /// The committed cells of `points`, in that order.
    fn cells_of(&self, points: &[usize]) -> Vec<Cow<'_, Rve>>;
    /// The whole committed state (what a checkpoint holds).
    fn state(&self) -> Cow<'_, DemState>;
    /// Work and traffic of a distributed material; `None` on threads.
    fn traffic(&self) -> Option<Traffic> {
        None
    }
}

impl Cells for DemMaterial {
    fn progress_counter(&self) -> Arc<AtomicU64> {
        DemMaterial::progress_counter(self)
    }

    fn evaluation_seconds(&self) -> f64 {
        DemMaterial::evaluation_seconds(self)
    }

    fn disks(&self) -> usize {
        self.cell(0).len()
    }

    fn outputs_of(&self, points: &[usize]) -> Vec<GaussPointOutput> {
        points.iter().map(|&g| self.output(g)).collect()
    }

    fn outputs(&self) -> Vec<GaussPointOutput> {
        DemMaterial::outputs(self)
    }

    fn cells_of(&self, points: &[usize]) -> Vec<Cow<'_, Rve>> {
        points
            .iter()
            .map(|&g| Cow::Borrowed(self.cell(g)))
            .collect()
    }

    fn state(&self) -> Cow<'_, DemState> {
        Cow::Borrowed(DemMaterial::state(self))
    }
}
