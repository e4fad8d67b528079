//! DEM cells as the FEM's batch material (`docs/model.md`, "Coupling"): one
//! periodic bonded-disk
//! cell per Gauss point.
//!
//! Every Gauss point g holds its **committed** cell (the state of the last
//! converged increment, in [`DemState`], plain data) and a **trial** cell
//! (scratch). [`BatchMaterial::evaluate`] restores each trial cell from its
//! committed one ([`Rve::restore_from`]: a copy into the existing buffers, no
//! allocation after the first evaluation), applies the trial increment
//! G = ∇Δu with [`Stepper::apply_increment`] (L = G/(n dt) over
//! n = max(⌊steps_per_strain · max|G_ij|⌋, 2) steps) and returns
//!
//! - σ = −σ_DEM, the homogenised Cauchy stress ([`homogenize::stress`],
//!   compression positive) turned to the FEM's tension-positive convention;
//! - D, the cell tangent chosen by [`CellOptions::tangent`] (see
//!   [`CellTangent`]; `docs/model.md`, "Cell tangents"), given for
//!   tension-positive stress: dσ_ij = D\[(2i+j, 2k+l)\] dG_kl.
//!
//! The number of DEM steps per evaluation follows [`CellOptions::steps`]
//! ([`StepRule`]): recomputed from every iterate's G, or fixed per cell for
//! a whole sub-step attempt ([`BatchMaterial::begin_attempt`] and
//! [`BatchMaterial::commit`] start a new one), so that neighbouring iterates
//! are not one DEM step apart.
//!
//! An exactly zero G leaves the cell as committed (no DEM step, instead of
//! the 2-step minimum): the solver's start-up evaluation at G = 0, and the
//! same evaluation after a restart from a checkpoint, then return the
//! committed stress and tangent bitwise, which is what an uninterrupted
//! run holds as its converged response.
//!
//! [`BatchMaterial::commit`] swaps trial and committed cells (no copy), adds
//! sym G to the accumulated strain and starts a new debonding increment
//! ([`Rve::mark_increment`]).
//!
//! Parallelism and determinism: the cells are solved with rayon, each worker
//! thread using its own [`Stepper`] (thread-local scratch, which holds no
//! state of any cell). A cell's result depends only on its committed state
//! and its G, and is written to its own index, so the output is bitwise
//! identical for any number of threads.

use std::cell::RefCell;

use dem::homogenize;
use dem::tangent::{RelaxedTangent, SlidingRule, TangentCache};
use dem::{BondBreaks, Rve, Stepper};
use fem::material::check_batch;
use fem::{BatchMaterial, MaterialError, MaterialResponse};
use nalgebra::{Matrix2, Matrix4};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use crate::cell_options::{
    CellOptions, CellTangent, HOLD_TANGENT_TOLERANCE, HoldTangent, SETTLE_CHUNK, Settle, StepRule,
};

thread_local! {
    /// Per-thread DEM scratch; allocated once per worker thread.
    static STEPPER: RefCell<Stepper> = RefCell::new(Stepper::new());
    /// Per-thread workspace of the relaxed tangent.
    static RELAXED: RefCell<RelaxedTangent> = RefCell::new(RelaxedTangent::new());
    /// Per-thread cell for the finite-difference probes.
    static PROBE: RefCell<Option<Rve>> = const { RefCell::new(None) };
}

/// Settles `cell` with its shape held (see [`Settle`]); returns the steps
/// taken.
fn settle(cell: &mut Rve, rule: Settle) -> u64 {
    if rule.ratio <= 0.0 {
        return 0;
    }
    let mut done = 0;
    while done < rule.max_steps && homogenize::unbalanced_ratio(cell) > rule.ratio {
        let k = SETTLE_CHUNK.min(rule.max_steps - done);
        STEPPER.with_borrow_mut(|st| st.run(cell, k));
        done += k;
    }
    done
}

/// Per Gauss point scratch of the current sub-step attempt.
#[derive(Debug, Default)]
struct PointScratch {
    /// DEM steps fixed for the attempt (0: not yet).
    fixed_steps: u64,
    /// Least DEM steps of each evaluation in this attempt (a damped hold's
    /// duration, [`BatchMaterial::begin_attempt`]; 0: the rule alone).
    min_steps: u64,
    /// Tangent of the attempt (relaxed, blend or FD), reused by its later
    /// iterations.
    fd: Option<Matrix4<f64>>,
    /// Symbolic analysis of the relaxed tangent for this cell.
    cache: TangentCache,
    /// Extra cell evaluations of the last evaluation (FD probes).
    extra: u64,
    /// The relaxed tangent failed and the affine one stood in.
    fallback: bool,
    /// The tangent of this attempt is computed once (a damped hold,
    /// [`HoldTangent`]), whatever `per_iteration` says.
    once: bool,
    /// [`HoldTangent::OnChange`] in a hold: the last relaxed tangent of
    /// this sub-step and the stiffness key it was computed at (cleared by
    /// every attempt that is not a hold).
    on_change: bool,
    last: Option<Matrix4<f64>>,
    last_key: Vec<u64>,
    key: Vec<u64>,
    /// The last evaluation reused `last`.
    reused: bool,
}

impl PointScratch {
    /// Forgets what the last attempt fixed (the symbolic cache stays, and
    /// the tangent too with `keep_tangent`).
    fn reset(&mut self, keep_tangent: bool) {
        self.fixed_steps = 0;
        self.min_steps = 0;
        if !keep_tangent {
            self.fd = None;
        }
        self.once = false;
    }
}

/// (σxx, σyy, σxy) of a tension-positive stress.
fn voigt(s: &Matrix2<f64>) -> [f64; 3] {
    [s[(0, 0)], s[(1, 1)], 0.5 * (s[(0, 1)] + s[(1, 0)])]
}

/// The 4×4 tangent of columns dσ/dE_k (E = (E_xx, E_yy, E_xy), E = sym G).
fn tangent_from_columns(cols: &[[f64; 3]; 3]) -> Matrix4<f64> {
    let v = [0usize, 2, 2, 1];
    let col_factor = [1.0, 0.5, 0.5, 1.0];
    let mut d = Matrix4::zeros();
    for a in 0..4 {
        for b in 0..4 {
            d[(a, b)] = cols[v[b]][v[a]] * col_factor[b];
        }
    }
    d
}

/// The relaxed tangent of `cell`, or the affine one (with `fallback` set)
/// where the network cannot be factorised.
fn relaxed_or_affine(
    cell: &Rve,
    sliding: SlidingRule,
    cache: &mut TangentCache,
    fallback: &mut bool,
) -> Matrix4<f64> {
    match RELAXED.with_borrow_mut(|r| r.compute(cell, sliding, cache)) {
        Ok(d) => d,
        Err(_) => {
            *fallback = true;
            homogenize::tangent(cell)
        }
    }
}

/// The relaxed tangent of `cell`, or, in a hold with
/// [`HoldTangent::OnChange`], the point's last one where every contact
/// enters with the stiffness it had then.
fn relaxed_on_change(
    cell: &Rve,
    sliding: SlidingRule,
    tolerance: f64,
    point: &mut PointScratch,
    fallback: &mut bool,
) -> Matrix4<f64> {
    if !point.on_change {
        return relaxed_or_affine(cell, sliding, &mut point.cache, fallback);
    }
    dem::tangent::stiffness_key(cell, sliding, &mut point.key);
    if let Some(d) = point.last
        && (point.key == point.last_key
            || dem::tangent::stiffness_change(&point.key, &point.last_key) <= tolerance)
    {
        point.reused = true;
        return d;
    }
    let d = relaxed_or_affine(cell, sliding, &mut point.cache, fallback);
    // A fallback (affine) tangent is not kept: the next hold tries again.
    point.last = (!*fallback).then_some(d);
    std::mem::swap(&mut point.key, &mut point.last_key);
    d
}

/// Largest |∇Δu_ij| a cell is evaluated at: beyond it the material
/// reports a failure and the Newton driver cuts the step.
pub const MAX_INCREMENT: f64 = 0.05;

/// Refuses a batch holding a trial increment beyond [`MAX_INCREMENT`] (or a
/// NaN): that is a diverged iterate, not a load step (whose increments are
/// ~1e-3), and the cells would otherwise be run for max|G|·steps_per_strain
/// DEM steps. The error names the first such Gauss point of the batch.
pub fn check_increments(grad_du: &[Matrix2<f64>]) -> Result<(), MaterialError> {
    match grad_du
        .iter()
        .map(|m| m.iter().fold(0.0f64, |a, v| a.max(v.abs())))
        .enumerate()
        .find(|(_, m)| m.is_nan() || *m > MAX_INCREMENT)
    {
        Some((g, m)) => Err(MaterialError::Failed {
            gauss_point: g,
            reason: format!(
                "trial increment max|∇Δu| = {m:.3e} exceeds {MAX_INCREMENT} (a diverged Newton iterate)"
            ),
        }),
        None => Ok(()),
    }
}

/// Symmetric part of a 2×2 matrix.
fn sym(g: &Matrix2<f64>) -> Matrix2<f64> {
    0.5 * (g + g.transpose())
}

/// Counters of the work done by the cells.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct WorkCounters {
    /// Cell evaluations (one per Gauss point per material evaluation).
    pub cell_evaluations: u64,
    /// DEM steps over all cell evaluations.
    pub dem_steps: u64,
    /// Commits (converged increments, sub-steps included).
    pub commits: u64,
    /// Relaxed tangents that could not be factorised (the affine one stood in).
    #[serde(default)]
    pub tangent_fallbacks: u64,
    /// Evaluations whose step count was re-fixed within an attempt
    /// ([`StepRule::PerAttempt`]).
    #[serde(default)]
    pub step_refixes: u64,
}

/// The committed state of every Gauss point: everything a checkpoint of the
/// material needs (plain data, serde).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemState {
    /// The committed cell of each Gauss point.
    pub cells: Vec<Rve>,
    /// Accumulated strain Σ sym(∇Δu) over the committed increments
    /// (FEM convention, **tension positive**).
    pub strain: Vec<Matrix2<f64>>,
    /// ∇Δu of the last committed increment.
    pub last_increment: Vec<Matrix2<f64>>,
    /// DEM steps taken by the last committed increment.
    pub last_steps: Vec<u64>,
    /// Bonds broken in the last committed increment, by mode.
    pub increment_breaks: Vec<BondBreaks>,
    /// Cumulative breaks at the last [`DemMaterial::mark_load_step`].
    pub load_step_mark: Vec<BondBreaks>,
    /// Work counters.
    pub counters: WorkCounters,
}

impl DemState {
    /// The state of freshly prepared cells: zero strain, per-increment and
    /// per-load-step debonding counts starting now.
    pub fn new(mut cells: Vec<Rve>) -> Self {
        let n = cells.len();
        for c in &mut cells {
            c.mark_increment();
        }
        let load_step_mark = cells.iter().map(|c| c.breaks).collect();
        Self {
            cells,
            strain: vec![Matrix2::zeros(); n],
            last_increment: vec![Matrix2::zeros(); n],
            last_steps: vec![0; n],
            increment_breaks: vec![BondBreaks::default(); n],
            load_step_mark,
            counters: WorkCounters::default(),
        }
    }

    /// Number of Gauss points.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when there is no cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Checks that every per-point array has one entry per cell.
    pub fn check(&self) -> Result<(), String> {
        let n = self.cells.len();
        let lens = [
            ("strain", self.strain.len()),
            ("last_increment", self.last_increment.len()),
            ("last_steps", self.last_steps.len()),
            ("increment_breaks", self.increment_breaks.len()),
            ("load_step_mark", self.load_step_mark.len()),
        ];
        for (name, l) in lens {
            if l != n {
                return Err(format!("{name} has {l} entries for {n} cells"));
            }
        }
        for (g, c) in self.cells.iter().enumerate() {
            c.check_consistency()
                .map_err(|e| format!("cell {g}: {e}"))?;
        }
        Ok(())
    }
}

/// Per-Gauss-point results for output. **Compression positive** (as every
/// output of fe2dem).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaussPointOutput {
    /// Cauchy stress of the committed cell (Pa), compression positive.
    pub stress: Matrix2<f64>,
    /// Accumulated strain −Σ sym(∇Δu), compression positive.
    pub strain: Matrix2<f64>,
    /// Mean particle rotation θ̄ (rad, CCW positive, total).
    pub mean_rotation: f64,
    /// Area porosity 1 − Σπr²/A.
    pub porosity: f64,
    /// Force-carrying contacts.
    pub contacts: usize,
    /// Coordination number 2 N_c / N_p.
    pub coordination: f64,
    /// Fabric anisotropy F_a of the compressive contacts (paper Eqs. 7–10).
    pub fabric_compressive: f64,
    /// Fabric anisotropy F_a of the tensile contacts.
    pub fabric_tensile: f64,
    /// Bonds broken in the last committed increment, by mode.
    pub debond_increment: BondBreaks,
    /// Bonds broken since the last [`DemMaterial::mark_load_step`], by mode.
    pub debond_load_step: BondBreaks,
    /// Bonds broken since cementation, by mode.
    pub debond_total: BondBreaks,
    /// Normal bond strength C_n of the cell (Pa).
    pub normal_cohesion: f64,
    /// Shear bond strength C_t of the cell (Pa).
    pub shear_cohesion: f64,
    /// Unbalanced-force ratio of the committed cell.
    pub unbalanced: f64,
    /// DEM steps of the last committed increment.
    pub dem_steps: u64,
}

/// Debonding summed over all Gauss points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DebondTotals {
    /// In the last committed increment.
    pub increment: BondBreaks,
    /// Since the last [`DemMaterial::mark_load_step`].
    pub load_step: BondBreaks,
    /// Since cementation.
    pub total: BondBreaks,
}

impl DebondTotals {
    /// The totals of two sets of Gauss points together.
    pub fn merged(self, o: DebondTotals) -> DebondTotals {
        DebondTotals {
            increment: add(self.increment, o.increment),
            load_step: add(self.load_step, o.load_step),
            total: add(self.total, o.total),
        }
    }
}

/// The mean of per-Gauss-point values, summed in Gauss order (the same bits
/// wherever the values were computed); 0 of none.
pub fn mean_of(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

fn add(a: BondBreaks, b: BondBreaks) -> BondBreaks {
    BondBreaks {
        tension: a.tension + b.tension,
        shear: a.shear + b.shear,
    }
}

/// The DEM batch material: committed state plus trial scratch.
#[derive(Debug)]
pub struct DemMaterial {
    state: DemState,
    /// Trial cells (scratch; empty until the first evaluation).
    trial: Vec<Rve>,
    /// G of the last evaluation.
    trial_grad: Vec<Matrix2<f64>>,
    /// DEM steps of the last evaluation.
    trial_steps: Vec<u64>,
    /// Whether `trial` holds an evaluation not yet committed.
    trial_ready: bool,
    /// Evaluation settings.
    options: CellOptions,
    /// Per-point scratch of the current attempt.
    points: Vec<PointScratch>,
    /// Wall time spent in `evaluate` (s); not part of the state.
    eval_seconds: f64,
    /// Hold tangents reused (`HoldTangent::OnChange`); not part of the state.
    tangents_reused: u64,
    /// Relaxed tangents computed, and their patterns (symbolic analyses)
    /// made, by the points' caches so far; not part of the state.
    tangents_computed: u64,
    patterns_built: u64,
    /// Cells evaluated so far, counted as they finish (for a live progress
    /// display from another thread; not part of the state).
    progress: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl DemMaterial {
    /// A material of the given committed cells (one per Gauss point, in the
    /// mesh's Gauss order).
    pub fn new(cells: Vec<Rve>) -> Self {
        Self::from_state(DemState::new(cells))
    }

    /// `n` clones of `template` with bond strengths `strengths[g]` =
    /// (C_n, C_t) (Pa) applied to every intact bond
    /// ([`Rve::set_cohesion`]).
    pub fn from_template(template: &Rve, strengths: &[[f64; 2]]) -> Self {
        let cells = strengths
            .iter()
            .map(|&[cn, ct]| {
                let mut c = template.clone();
                c.set_cohesion(cn, ct);
                c
            })
            .collect();
        Self::new(cells)
    }

    /// Resume from a checkpointed state (check it with [`DemState::check`]).
    pub fn from_state(state: DemState) -> Self {
        let n = state.len();
        Self {
            state,
            trial: Vec::new(),
            trial_grad: vec![Matrix2::zeros(); n],
            trial_steps: vec![0; n],
            trial_ready: false,
            options: CellOptions::default(),
            points: (0..n).map(|_| PointScratch::default()).collect(),
            eval_seconds: 0.0,
            tangents_reused: 0,
            tangents_computed: 0,
            patterns_built: 0,
            progress: Default::default(),
        }
    }

    /// Sets how the cells are evaluated (tangent, step rule).
    pub fn set_options(&mut self, options: CellOptions) {
        self.options = options;
        self.reset_attempt();
    }

    /// The evaluation settings.
    pub fn options(&self) -> CellOptions {
        self.options
    }

    fn reset_attempt(&mut self) {
        for p in &mut self.points {
            p.reset(false);
            p.last = None;
            p.cache.start_afresh();
        }
    }

    /// Relaxed tangents of the holds taken over from the cell's last one
    /// ([`HoldTangent::OnChange`]) since this material was made (not part of
    /// the checkpointed counters).
    pub fn tangents_reused(&self) -> u64 {
        self.tangents_reused
    }

    /// Wall time spent evaluating cells (restore, DEM steps,
    /// homogenisation) since this material was made (s).
    pub fn evaluation_seconds(&self) -> f64 {
        self.eval_seconds
    }

    /// A shared counter of the cells evaluated so far, incremented as each
    /// cell finishes (read it from another thread for progress).
    pub fn progress_counter(&self) -> std::sync::Arc<std::sync::atomic::AtomicU64> {
        self.progress.clone()
    }

    /// The committed state (serialise it to checkpoint).
    pub fn state(&self) -> &DemState {
        &self.state
    }

    /// The committed state, consuming the material.
    pub fn into_state(self) -> DemState {
        self.state
    }

    /// The committed cell of Gauss point g.
    pub fn cell(&self, g: usize) -> &Rve {
        &self.state.cells[g]
    }

    /// Work counters.
    pub fn counters(&self) -> WorkCounters {
        self.state.counters
    }

    /// DEM steps of each cell in the last evaluation.
    pub fn last_evaluation_steps(&self) -> &[u64] {
        &self.trial_steps
    }

    /// Start counting the debonding of a new load step (the FEM may commit
    /// several sub-steps per load step).
    pub fn mark_load_step(&mut self) {
        for (m, c) in self.state.load_step_mark.iter_mut().zip(&self.state.cells) {
            *m = c.breaks;
        }
    }

    /// Committed stress of every Gauss point, **compression positive**.
    pub fn stresses(&self) -> Vec<Matrix2<f64>> {
        self.state
            .cells
            .par_iter()
            .map(homogenize::stress)
            .collect()
    }

    /// Mean porosity of the committed cells: [`mean_of`] their porosities.
    pub fn mean_porosity(&self) -> f64 {
        mean_of(&self.porosities())
    }

    /// Porosity of each committed cell, in Gauss order.
    pub fn porosities(&self) -> Vec<f64> {
        self.state.cells.iter().map(homogenize::porosity).collect()
    }

    /// Debonding summed over the Gauss points.
    pub fn debond_totals(&self) -> DebondTotals {
        let mut t = DebondTotals::default();
        for (g, c) in self.state.cells.iter().enumerate() {
            t.increment = add(t.increment, self.state.increment_breaks[g]);
            t.load_step = add(t.load_step, c.breaks - self.state.load_step_mark[g]);
            t.total = add(t.total, c.breaks);
        }
        t
    }

    /// Results of Gauss point g (committed state).
    pub fn output(&self, g: usize) -> GaussPointOutput {
        let s = &self.state;
        let c = &s.cells[g];
        let contacts = c.pairs.active().count();
        let (fc, ft) = homogenize::fabrics(c);
        GaussPointOutput {
            stress: homogenize::stress(c),
            strain: -s.strain[g],
            mean_rotation: homogenize::mean_rotation(c),
            porosity: homogenize::porosity(c),
            contacts,
            coordination: if c.is_empty() {
                0.0
            } else {
                2.0 * contacts as f64 / c.len() as f64
            },
            fabric_compressive: fc.anisotropy,
            fabric_tensile: ft.anisotropy,
            debond_increment: s.increment_breaks[g],
            debond_load_step: c.breaks - s.load_step_mark[g],
            debond_total: c.breaks,
            normal_cohesion: c.material.normal_cohesion,
            shear_cohesion: c.material.shear_cohesion,
            unbalanced: homogenize::unbalanced_ratio(c),
            dem_steps: s.last_steps[g],
        }
    }

    /// Results of every Gauss point, in Gauss order (computed in parallel).
    pub fn outputs(&self) -> Vec<GaussPointOutput> {
        (0..self.state.len())
            .into_par_iter()
            .map(|g| self.output(g))
            .collect()
    }
}

impl BatchMaterial for DemMaterial {
    fn len(&self) -> usize {
        self.state.len()
    }

    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        let n = self.state.len();
        check_batch(n, grad_du, out)?;
        check_increments(grad_du)?;
        let t0 = std::time::Instant::now();
        self.trial_ready = false;
        if self.trial.len() != n {
            // First evaluation: allocate the trial cells once.
            self.trial = self.state.cells.clone();
        }
        let committed = &self.state.cells[..];
        let progress = &*self.progress;
        let options = self.options;
        self.trial
            .par_iter_mut()
            .zip(self.trial_steps.par_iter_mut())
            .zip(self.points.par_iter_mut())
            .zip(out.par_iter_mut())
            .enumerate()
            .for_each(|(g, (((trial, steps), point), out))| {
                *out = evaluate_point(&committed[g], trial, &grad_du[g], options, point, steps);
                progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            });
        self.trial_grad.copy_from_slice(grad_du);
        self.eval_seconds += t0.elapsed().as_secs_f64();
        let c = &mut self.state.counters;
        c.cell_evaluations += n as u64 + self.points.iter().map(|p| p.extra).sum::<u64>();
        let steps = self.trial_steps.iter().sum::<u64>();
        c.dem_steps += steps;
        // Where the DEM work goes (undamped iterations, pseudo-steps,
        // holds): read beside the solver's iteration lines at -vv.
        let (computed, built) = self.points.iter().fold((0, 0), |(c, b), p| {
            (
                c + p.cache.tangents_computed(),
                b + p.cache.patterns_built(),
            )
        });
        tracing::debug!(
            "    cell evaluation: {steps} DEM steps, at most {} per cell, least {} (hold); {} tangents reused; {} computed, {} patterns built",
            self.trial_steps.iter().max().copied().unwrap_or(0),
            self.points.first().map_or(0, |p| p.min_steps),
            self.points.iter().filter(|p| p.reused).count(),
            computed - self.tangents_computed,
            built - self.patterns_built
        );
        (self.tangents_computed, self.patterns_built) = (computed, built);
        for p in &mut self.points {
            c.tangent_fallbacks += p.fallback as u64;
            p.fallback = false;
            self.tangents_reused += p.reused as u64;
            p.reused = false;
        }
        if let Some((g, what)) = out
            .iter()
            .enumerate()
            .find_map(|(g, r)| r.non_finite_part().map(|w| (g, w)))
        {
            return Err(MaterialError::NonFinite {
                gauss_point: g,
                what,
            });
        }
        self.trial_ready = true;
        Ok(())
    }

    fn begin_attempt(&mut self, min_steps: u64) {
        let hold = min_steps > 0;
        let rule = self.options.hold_tangent;
        for p in &mut self.points {
            p.reset(hold && rule == HoldTangent::Kept);
            p.min_steps = min_steps;
            p.once = hold && rule != HoldTangent::Evaluation;
            p.on_change = if hold {
                rule == HoldTangent::OnChange
            } else {
                self.options.tangent_on_change
            };
            if !hold {
                p.last = None;
                // A sub-step's tangents depend on its cells alone (and a
                // resumed run, whose caches start empty, repeats them).
                p.cache.start_afresh();
            }
        }
    }

    fn commit(&mut self) {
        if !self.trial_ready {
            return;
        }
        self.trial_ready = false;
        // A kept hold tangent survives the pseudo-step's commit; every other
        // attempt starts afresh (begin_attempt).
        let keep = self.options.hold_tangent == HoldTangent::Kept;
        for p in &mut self.points {
            p.reset(keep);
        }
        std::mem::swap(&mut self.trial, &mut self.state.cells);
        let rule = self.options.settle;
        if rule.ratio > 0.0 {
            let settled: u64 = self
                .state
                .cells
                .par_iter_mut()
                .zip(self.trial_steps.par_iter_mut())
                .map(|(c, n)| {
                    let k = settle(c, rule);
                    *n += k;
                    k
                })
                .sum();
            self.state.counters.dem_steps += settled;
        }
        let s = &mut self.state;
        for g in 0..s.cells.len() {
            let grad = self.trial_grad[g];
            s.strain[g] += sym(&grad);
            s.last_increment[g] = grad;
            s.last_steps[g] = self.trial_steps[g];
            s.increment_breaks[g] = s.cells[g].breaks_in_increment();
            s.cells[g].mark_increment();
        }
        s.counters.commits += 1;
    }
}

/// One Gauss point's evaluation: restore, deform by G, homogenise, tangent.
/// `steps` receives the DEM steps of the evaluation itself; the FD probes'
/// count goes to `point.extra` as evaluations.
fn evaluate_point(
    committed: &Rve,
    trial: &mut Rve,
    grad: &Matrix2<f64>,
    options: CellOptions,
    point: &mut PointScratch,
    steps: &mut u64,
) -> MaterialResponse {
    point.extra = 0;
    trial.restore_from(committed);
    let zero = *grad == Matrix2::zeros();
    *steps = if zero {
        0
    } else {
        let rule = trial.increment_steps(grad);
        let n = match options.steps {
            StepRule::PerIteration => rule,
            StepRule::PerAttempt => {
                if point.fixed_steps == 0 || rule > 2 * point.fixed_steps {
                    point.fixed_steps = rule;
                }
                point.fixed_steps
            }
        }
        .max(point.min_steps);
        STEPPER.with_borrow_mut(|st| st.apply_increment_over(trial, grad, n));
        n
    };
    let stress = -homogenize::stress(trial);
    let mut fallback = false;
    let tangent = match options.tangent {
        CellTangent::Affine => homogenize::tangent(trial),
        CellTangent::Relaxed {
            sliding,
            per_iteration,
        } => match (point.fd, (per_iteration && !point.once) || zero) {
            (Some(d), false) => d,
            _ => {
                let d = relaxed_on_change(
                    trial,
                    sliding,
                    options.hold_tangent_tolerance,
                    point,
                    &mut fallback,
                );
                point.fd = (!zero).then_some(d);
                d
            }
        },
        CellTangent::Blend {
            sliding,
            weight,
            per_iteration,
        } => match (point.fd, (per_iteration && !point.once) || zero) {
            (Some(d), false) => d,
            _ => {
                let r = relaxed_on_change(
                    trial,
                    sliding,
                    options.hold_tangent_tolerance,
                    point,
                    &mut fallback,
                );
                let d = r * (1.0 - weight) + homogenize::tangent(trial) * weight;
                point.fd = (!zero).then_some(d);
                d
            }
        },
        CellTangent::FiniteDifference {
            perturbation,
            per_iteration,
        } => {
            if zero {
                relaxed_or_affine(trial, SlidingRule::Free, &mut point.cache, &mut fallback)
            } else if let (Some(d), false) = (point.fd, per_iteration) {
                d
            } else {
                let d = finite_difference(committed, grad, &stress, perturbation, *steps);
                point.extra = 3;
                point.fd = Some(d);
                d
            }
        }
    };
    point.fallback = fallback;
    MaterialResponse { stress, tangent }
}

/// D from three forward differences of the cell's response at G + h E_k,
/// each over `n` DEM steps from the committed state.
fn finite_difference(
    committed: &Rve,
    grad: &Matrix2<f64>,
    stress: &Matrix2<f64>,
    perturbation: f64,
    n: u64,
) -> Matrix4<f64> {
    let scale = grad.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let h = perturbation * scale;
    let base = voigt(stress);
    let dirs = [
        Matrix2::new(1.0, 0.0, 0.0, 0.0),
        Matrix2::new(0.0, 0.0, 0.0, 1.0),
        Matrix2::new(0.0, 1.0, 1.0, 0.0),
    ];
    let mut cols = [[0.0; 3]; 3];
    PROBE.with_borrow_mut(|probe| {
        let cell = probe.get_or_insert_with(|| committed.clone());
        for (k, e) in dirs.iter().enumerate() {
            cell.restore_from(committed);
            let g = grad + e * h;
            STEPPER.with_borrow_mut(|st| st.apply_increment_over(cell, &g, n));
            let s = voigt(&-homogenize::stress(cell));
            for r in 0..3 {
                cols[k][r] = (s[r] - base[r]) / h;
            }
        }
    });
    tangent_from_columns(&cols)
}
