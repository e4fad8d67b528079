//! [`RankMaterial`]: the DEM cells spread over the MPI ranks as the FEM's
//! batch material, on rank 0.
//!
//! Rank r owns the Gauss points of block r ([`blocks`]) and keeps their
//! cells for the whole run in a [`DemMaterial`] of its own (rayon inside
//! the rank); rank 0 owns block 0 and the FEM. An evaluation sends each
//! worker its block of ∇Δu, evaluates block 0 here, and puts the σ and D
//! that come back in Gauss order; the Newton solver then sees the batch of
//! the threaded run, bit for bit (a cell's response depends only on its
//! committed state and its ∇Δu). Every reduction over Gauss points is done
//! here in Gauss order (the mean porosity) or is a sum of integers (the
//! counters, the debonding), so the rows are those of the threaded run.
//!
//! Cells travel only when rank 0 needs them: the cells of the snapshot
//! points, the cells around a singular node, and the whole state for a
//! checkpoint (gathered; the current limit: rank 0 then holds every cell
//! for the time it writes). The Gauss-point tables and fields gather only
//! the per-point summaries ([`GaussPointOutput`]).

use super::blocks::{blocks, cut, join, join_counters};
use super::protocol::{Order, PointError, Reply, receive, send};
use crate::run::cells::{Cells, Traffic};
use dem::Rve;
use fem::material::check_batch;
use fem::{BatchMaterial, MaterialError, MaterialResponse, Mesh};
use multiscale::material::{check_increments, mean_of};
use multiscale::{
    CellOptions, DebondTotals, DemMaterial, DemState, GaussPointOutput, MultiscaleError,
    RunMaterial, WorkCounters,
};
use nalgebra::Matrix2;
use std::borrow::Cow;
use std::cell::Cell;
use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The cells on every rank, seen from rank 0.
pub struct RankMaterial {
    /// Block 0: the cells of this rank.
    local: DemMaterial,
    /// The Gauss points of each rank.
    blocks: Vec<Range<usize>>,
    /// Gauss points in all.
    n: usize,
    /// Every rank's last evaluation succeeded (what `commit` commits).
    trial_ready: bool,
    /// Wall time of the evaluations, messages included (s).
    eval_seconds: f64,
    /// Traffic and balance so far (queries through `&self` count too).
    traffic: Cell<Traffic>,
}

impl RankMaterial {
    fn with_local(local: DemMaterial, blocks: Vec<Range<usize>>, n: usize) -> Self {
        Self {
            local,
            traffic: Cell::new(Traffic {
                ranks: blocks.len(),
                ..Traffic::default()
            }),
            blocks,
            n,
            trial_ready: false,
            eval_seconds: 0.0,
        }
    }

    /// Fresh cells on `ranks` ranks: clones of `template` with the bond
    /// strengths of each Gauss point ([`DemMaterial::from_template`]); the
    /// workers evaluate on `threads` threads each.
    pub fn fresh(
        ranks: usize,
        template: &Rve,
        strengths: &[[f64; 2]],
        options: CellOptions,
        threads: Option<usize>,
    ) -> Self {
        let n = strengths.len();
        let blocks = blocks(n, ranks);
        let mut bytes = 0;
        for (r, b) in blocks.iter().enumerate().skip(1) {
            bytes += send(
                r as i32,
                &Order::Fresh {
                    template,
                    strengths: &strengths[b.clone()],
                    options,
                    threads,
                },
            );
        }
        let mut local = DemMaterial::from_template(template, &strengths[blocks[0].clone()]);
        local.set_options(options);
        let m = Self::with_local(local, blocks, n);
        m.count_other(bytes);
        m
    }

    /// The cells of a checkpointed state on `ranks` ranks: rank 0 cuts it
    /// into blocks and sends each worker its own.
    pub fn from_state(
        ranks: usize,
        state: &DemState,
        options: CellOptions,
        threads: Option<usize>,
    ) -> Self {
        let n = state.len();
        let blocks = blocks(n, ranks);
        let mut bytes = 0;
        for (r, b) in blocks.iter().enumerate().skip(1) {
            let block = cut(state, r, b.clone());
            bytes += send(
                r as i32,
                &Order::Resume {
                    state: &block,
                    options,
                    threads,
                },
            );
        }
        let mut local = DemMaterial::from_state(cut(state, 0, blocks[0].clone()));
        local.set_options(options);
        let m = Self::with_local(local, blocks, n);
        m.count_other(bytes);
        m
    }

    fn workers(&self) -> impl Iterator<Item = (i32, &Range<usize>)> {
        self.blocks
            .iter()
            .enumerate()
            .skip(1)
            .map(|(r, b)| (r as i32, b))
    }

    fn count_other(&self, bytes: u64) {
        let mut t = self.traffic.get();
        t.other_bytes += bytes;
        self.traffic.set(t);
    }

    /// Sends `order` to every worker.
    fn tell_all(&self, order: &Order<'_>) {
        let bytes = self.workers().map(|(r, _)| send(r, order)).sum();
        self.count_other(bytes);
    }

    /// Sends `order` to every worker and collects the replies in rank order.
    fn ask_all(&self, order: &Order<'_>) -> Vec<Reply> {
        let mut bytes = 0;
        for (r, _) in self.workers() {
            bytes += send(r, order);
        }
        let replies = self
            .workers()
            .map(|(r, _)| {
                let (reply, b) = receive::<Reply>(r);
                bytes += b;
                reply
            })
            .collect();
        self.count_other(bytes);
        replies
    }

    /// The rank owning Gauss point g.
    fn owner(&self, g: usize) -> usize {
        self.blocks
            .iter()
            .position(|b| b.contains(&g))
            .unwrap_or_else(|| panic!("Gauss point {g} of {} is on no rank", self.n))
    }

    /// `get(rank, local points)` for the points of each rank, put back in
    /// the order of `points`.
    fn by_owner<T>(
        &self,
        points: &[usize],
        mut get: impl FnMut(usize, &[usize]) -> Vec<T>,
    ) -> Vec<T> {
        let mut per_rank: Vec<Vec<usize>> = vec![Vec::new(); self.blocks.len()];
        for &g in points {
            let r = self.owner(g);
            per_rank[r].push(g - self.blocks[r].start);
        }
        let mut got: Vec<std::vec::IntoIter<T>> = per_rank
            .iter()
            .enumerate()
            .map(|(r, local)| {
                if local.is_empty() {
                    Vec::new().into_iter()
                } else {
                    get(r, local).into_iter()
                }
            })
            .collect();
        points
            .iter()
            .map(|&g| {
                got[self.owner(g)]
                    .next()
                    .expect("a rank answered fewer points than asked")
            })
            .collect()
    }

    /// Asks rank `r` (a worker) for one reply.
    fn ask(&self, r: usize, order: &Order<'_>) -> Reply {
        let mut bytes = send(r as i32, order);
        let (reply, b) = receive::<Reply>(r as i32);
        bytes += b;
        self.count_other(bytes);
        reply
    }

    fn cells_owned(&self, points: &[usize]) -> Vec<Rve> {
        self.by_owner(points, |r, local| {
            if r == 0 {
                local.iter().map(|&g| self.local.cell(g).clone()).collect()
            } else {
                match self.ask(r, &Order::Cells { points: local }) {
                    Reply::Cells(c) => c,
                    other => unexpected(r, "Cells", &other),
                }
            }
        })
    }
}

fn unexpected(r: usize, wanted: &str, got: &Reply) -> ! {
    panic!(
        "rank {r} answered {} where {wanted} was asked",
        match got {
            Reply::Evaluated { .. } => "Evaluated",
            Reply::Counters(_) => "Counters",
            Reply::Porosities(_) => "Porosities",
            Reply::Debonds(_) => "Debonds",
            Reply::Outputs(_) => "Outputs",
            Reply::Cells(_) => "Cells",
        }
    )
}

/// The workers drop their blocks and wait for the next run (or the end).
impl Drop for RankMaterial {
    fn drop(&mut self) {
        self.tell_all(&Order::Release);
    }
}

impl BatchMaterial for RankMaterial {
    fn len(&self) -> usize {
        self.n
    }

    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        check_batch(self.n, grad_du, out)?;
        // The whole batch's check, as on threads (its error names the
        // first such Gauss point of all, and no cell moves).
        check_increments(grad_du)?;
        let t0 = Instant::now();
        self.trial_ready = false;
        let mut bytes = 0;
        for (r, b) in self.workers() {
            bytes += send(
                r,
                &Order::Evaluate {
                    grad: &grad_du[b.clone()],
                },
            );
        }
        let b0 = self.blocks[0].clone();
        let s0 = self.local.evaluation_seconds();
        let mut error = self
            .local
            .evaluate(&grad_du[b0.clone()], &mut out[b0])
            .err();
        let mut seconds = vec![self.local.evaluation_seconds() - s0];
        let workers: Vec<(i32, Range<usize>)> =
            self.workers().map(|(r, b)| (r, b.clone())).collect();
        for (r, b) in workers {
            let (reply, n) = receive::<Reply>(r);
            bytes += n;
            match reply {
                Reply::Evaluated {
                    out: o,
                    error: e,
                    seconds: s,
                } => {
                    out[b.clone()].copy_from_slice(&o);
                    seconds.push(s);
                    // Blocks are in Gauss order: the first error of the
                    // lowest rank is the first of the batch.
                    if error.is_none() {
                        error = e.map(|e| e.global(b.start));
                    }
                }
                other => unexpected(r as usize, "Evaluated", &other),
            }
        }
        self.eval_seconds += t0.elapsed().as_secs_f64();
        self.local
            .progress_counter()
            .fetch_add((self.n - self.blocks[0].len()) as u64, Ordering::Relaxed);
        let mut t = self.traffic.get();
        t.evaluations += 1;
        t.evaluation_bytes += bytes;
        t.max_rank_seconds += seconds.iter().cloned().fold(0.0, f64::max);
        t.mean_rank_seconds += seconds.iter().sum::<f64>() / seconds.len() as f64;
        self.traffic.set(t);
        match error {
            Some(e) => Err(e),
            None => {
                self.trial_ready = true;
                Ok(())
            }
        }
    }

    fn commit(&mut self) {
        if !self.trial_ready {
            return;
        }
        self.trial_ready = false;
        self.tell_all(&Order::Commit);
        self.local.commit();
    }

    fn begin_attempt(&mut self, min_steps: u64) {
        self.tell_all(&Order::BeginAttempt { min_steps });
        self.local.begin_attempt(min_steps);
    }
}

impl RunMaterial for RankMaterial {
    fn mark_load_step(&mut self) {
        self.tell_all(&Order::MarkLoadStep);
        self.local.mark_load_step();
    }

    fn counters(&self) -> WorkCounters {
        let mut all = vec![self.local.counters()];
        for (k, reply) in self.ask_all(&Order::Counters).into_iter().enumerate() {
            match reply {
                Reply::Counters(c) => all.push(c),
                other => unexpected(k + 1, "Counters", &other),
            }
        }
        join_counters(&all)
    }

    fn mean_porosity(&self) -> f64 {
        let mut all = self.local.porosities();
        for (k, reply) in self.ask_all(&Order::Porosities).into_iter().enumerate() {
            match reply {
                Reply::Porosities(p) => all.extend(p),
                other => unexpected(k + 1, "Porosities", &other),
            }
        }
        mean_of(&all)
    }

    fn debond_totals(&self) -> DebondTotals {
        let mut t = self.local.debond_totals();
        for (k, reply) in self.ask_all(&Order::Debonds).into_iter().enumerate() {
            match reply {
                Reply::Debonds(d) => t = t.merged(d),
                other => unexpected(k + 1, "Debonds", &other),
            }
        }
        t
    }

    fn singular(
        &self,
        mesh: &Mesh,
        node: usize,
        component: usize,
        value: f64,
    ) -> Option<MultiscaleError> {
        Some(multiscale::singular_cells(
            mesh,
            node,
            component,
            value,
            |gs| self.cells_owned(gs),
        ))
    }
}

impl Cells for RankMaterial {
    fn progress_counter(&self) -> Arc<AtomicU64> {
        self.local.progress_counter()
    }

    fn evaluation_seconds(&self) -> f64 {
        self.eval_seconds
    }

    fn disks(&self) -> usize {
        self.cells_owned(&[0]).first().map_or(0, Rve::len)
    }

    fn outputs_of(&self, points: &[usize]) -> Vec<GaussPointOutput> {
        self.by_owner(points, |r, local| {
            if r == 0 {
                local.iter().map(|&g| self.local.output(g)).collect()
            } else {
                match self.ask(
                    r,
                    &Order::Outputs {
                        points: Some(local),
                    },
                ) {
                    Reply::Outputs(o) => o,
                    other => unexpected(r, "Outputs", &other),
                }
            }
        })
    }

    fn outputs(&self) -> Vec<GaussPointOutput> {
        let mut bytes = 0;
        for (r, _) in self.workers() {
            bytes += send(r, &Order::Outputs { points: None });
        }
        // Block 0's outputs are computed while the workers compute theirs.
        let mut all = self.local.outputs();
        for (r, _) in self.workers() {
            let (reply, b) = receive::<Reply>(r);
            bytes += b;
            match reply {
                Reply::Outputs(o) => all.extend(o),
                other => unexpected(r as usize, "Outputs", &other),
            }
        }
        self.count_other(bytes);
        all
    }

    fn cells_of(&self, points: &[usize]) -> Vec<Cow<'_, Rve>> {
        self.cells_owned(points)
            .into_iter()
            .map(Cow::Owned)
            .collect()
    }

    fn state(&self) -> Cow<'_, DemState> {
        let mut bytes = 0;
        for (r, _) in self.workers() {
            bytes += send(r, &Order::State);
        }
        let mut parts = vec![self.local.state().clone()];
        for (r, _) in self.workers() {
            let (s, b) = receive::<DemState>(r);
            bytes += b;
            parts.push(s);
        }
        self.count_other(bytes);
        Cow::Owned(join(parts))
    }

    fn traffic(&self) -> Option<Traffic> {
        Some(self.traffic.get())
    }
}

/// A worker's side: serves rank 0's orders on its block until released.
/// Returns whether rank 0 asked the worker to stop.
pub(crate) fn serve_block(mut m: DemMaterial) -> bool {
    use super::protocol::Command;
    // The tests' way to fail a worker mid-evaluation (the abort path).
    let me = mpi::topology::Communicator::rank(&mpi::topology::SimpleCommunicator::world());
    let fail = std::env::var("FE2DEM_MPI_FAIL_RANK").is_ok_and(|r| r == me.to_string());
    loop {
        let (cmd, _) = receive::<Command>(0);
        match cmd {
            Command::Evaluate { grad } => {
                assert!(!fail, "rank {me}: failing as FE2DEM_MPI_FAIL_RANK asks");
                let mut out = vec![MaterialResponse::zeros(); grad.len()];
                let s0 = m.evaluation_seconds();
                let error = m.evaluate(&grad, &mut out).err().map(PointError::of);
                let seconds = m.evaluation_seconds() - s0;
                send(
                    0,
                    &Reply::Evaluated {
                        out,
                        error,
                        seconds,
                    },
                );
            }
            Command::BeginAttempt { min_steps } => m.begin_attempt(min_steps),
            Command::Commit => m.commit(),
            Command::MarkLoadStep => m.mark_load_step(),
            Command::Counters => {
                send(0, &Reply::Counters(m.counters()));
            }
            Command::Porosities => {
                send(0, &Reply::Porosities(m.porosities()));
            }
            Command::Debonds => {
                send(0, &Reply::Debonds(m.debond_totals()));
            }
            Command::Outputs { points } => {
                let o = match points {
                    Some(ps) => ps.iter().map(|&g| m.output(g)).collect(),
                    None => m.outputs(),
                };
                send(0, &Reply::Outputs(o));
            }
            Command::Cells { points } => {
                let c = points.iter().map(|&g| m.cell(g).clone()).collect();
                send(0, &Reply::Cells(c));
            }
            // The block's state goes as it is (no copy first); rank 0
            // reads it as a `DemState`.
            Command::State => {
                send(0, m.state());
            }
            Command::Release => return false,
            Command::Stop => return true,
            Command::Fresh { .. } | Command::Resume { .. } => {
                panic!("new cells ordered while a block is held")
            }
        }
    }
}
