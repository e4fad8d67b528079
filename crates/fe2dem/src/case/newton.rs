//! The `[newton]` table of a case file: the solver's and the cells'
//! evaluation settings, their checks (errors name the key and its line) and
//! their translation to `fem::NewtonSettings` and `multiscale::CellOptions`.

use super::key_err;
use serde::{Deserialize, Serialize};

/// Smallest Newton tolerance: a ratio below it is below double precision.
pub const MIN_TOLERANCE: f64 = 1e-14;
/// Most Newton iterations per (sub-)step.
pub const MAX_ITERATIONS: usize = 1000;
/// Deepest step cutting (the smallest sub-step is 2^−20 of a step).
pub const MAX_CUTS: usize = 20;

/// `[newton]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonTable {
    /// `criterion`: "displacement" (‖δu‖/‖Δu‖, the original's), "force", "both"
    /// (each below its tolerance) or "either" (one of them below its tolerance).
    pub criterion: CriterionKind,
    /// `tolerance` of the displacement ratio (default 1e-2, the original's).
    pub tolerance: f64,
    /// `force_tolerance` of the force ratio (default 1e-2).
    pub force_tolerance: f64,
    /// `max_iterations` per (sub-)step before it is cut, with holds off or
    /// when they cannot start (default 40: without holds the steps in which
    /// a band forms take 15–30; `docs/newton_study.md`). With holds on, the
    /// undamped iteration stops at `hold_after`.
    pub max_iterations: usize,
    /// `max_cuts`: the smallest sub-step is 2^−max_cuts of a step (default 4).
    pub max_cuts: usize,
    /// `aitken`: Aitken relaxation of the Newton corrections (default true:
    /// the cells' affine tangent is several times stiffer than the cells
    /// after yield, and the plain iteration then crawls).
    pub aitken: bool,
    /// `accept_unconverged`: at the smallest sub-step, accept an iterate that
    /// did not converge instead of stopping (as the original code goes on
    /// after its iteration limit). Default false. Each acceptance is a
    /// warning in run.log and counted in global.csv's `unconverged` column.
    pub accept_unconverged: bool,
    /// `tangent`: the tangent the Newton iterations assemble (see
    /// `docs/model.md`, "Cell tangents"):
    /// - "relaxed" (default): each cell's contact network with its disks'
    ///   fluctuations condensed out (the quasi-static stiffness);
    /// - "affine" (alias "material", the original code's): every contact at
    ///   k_n and k_t, no disk relaxes;
    /// - "blend": (1 − blend_weight)·relaxed + blend_weight·affine;
    /// - "fd": finite differences of each cell's own response (3 extra cell
    ///   evaluations per Gauss point, once per sub-step attempt or every
    ///   iteration, `tangent_every`);
    /// - "secant": Broyden updates per Gauss point over the affine tangent.
    pub tangent: TangentKind,
    /// `sliding`: tangential stiffness of sliding contacts in the relaxed
    /// tangent: "free" (none; symmetric) or "coulomb" (the consistent slider
    /// dF_s = ±tan φ dF_n; unsymmetric). Default "free".
    pub sliding: SlidingKind,
    /// `blend_weight`: weight of the affine tangent in "blend", in [0, 1]
    /// (default 0.15).
    pub blend_weight: f64,
    /// `fd_perturbation`: the finite-difference step as a fraction of the
    /// Gauss point's max|∇Δu_ij|, in (1e-6, 1] (default 0.1).
    pub fd_perturbation: f64,
    /// `tangent_every`: "iteration" (the relaxed, blend or FD tangent is
    /// recomputed at every evaluation; the default of sessions 9-19: past
    /// the peak it leaves 4 demo steps above 1e-2 against 9 for "attempt"),
    /// "attempt" (the tangent of the first iteration of a sub-step is
    /// reused by its later iterations: cheaper per iteration) or
    /// "on_change" (as "iteration", but a cell whose contacts changed by at
    /// most `hold_tangent_tolerance` since its last tangent of the sub-step
    /// keeps that one; the default since session 20; with tangent = "fd",
    /// which has no contact rules to compare, it is "iteration").
    pub tangent_every: FdEvery,
    /// `step_rule`: DEM steps per cell evaluation: "per_iteration"
    /// (n = max(⌊steps_per_strain·max|∇Δu|⌋, 2) from every iterate) or
    /// "per_attempt" (n fixed per cell from the first iteration of a sub-step;
    /// re-fixed only where the increment has more than doubled). Default
    /// "per_attempt".
    pub step_rule: StepRuleKind,
    /// `settle_ratio`: when a (sub-)step converges, every cell goes on
    /// stepping with its shape held until its unbalanced-force ratio is at
    /// most this (checked every 10 steps), so that the next step starts from
    /// cells near static equilibrium (`docs/model.md`, "Coupling"). 0 turns
    /// it off; otherwise in (0, 1).
    pub settle_ratio: f64,
    /// `settle_max_steps`: at most this many settling steps per cell and
    /// converged (sub-)step (default 5000), in [10, 1e7].
    pub settle_max_steps: u64,
    /// `line_search`: backtrack when a full correction increases ‖R‖ (at
    /// most 2 extra evaluations). Default false.
    pub line_search: bool,
    /// `hold_damping`: η of the damped holds, the fallback of a sub-step
    /// that does not converge (`docs/model.md`, "Damped holds"): it is
    /// taken as pseudo-steps damped by η times the committed stiffness until
    /// an iterate is in equilibrium. 0 turns it off; otherwise in
    /// [1e-3, 1e3]. Default 0.5.
    pub hold_damping: f64,
    /// `max_holds`: most holds (pseudo-steps at a held boundary) per damped
    /// sub-step before the step fails, in 1..=10000. Default 300.
    pub max_holds: usize,
    /// `hold_steps`: least DEM steps of each cell evaluation in a hold, in
    /// 2..=1000000. Default 2.
    pub hold_steps: u64,
    /// `hold_iterations`: Newton iterations of each damped pseudo-step
    /// before it is committed as it is, in 1..=1000 (and at most
    /// `max_iterations`). Default 5.
    pub hold_iterations: usize,
    /// `hold_after`: undamped Newton iterations of a sub-step before the
    /// damped holds take it over, in 1..=1000 (at most `max_iterations`,
    /// which stays the limit with holds off or when they cannot start).
    /// Default 5.
    pub hold_after: usize,
    /// `hold_stall`: the undamped iteration is handed to the holds sooner,
    /// from its second iteration on, when an iterate's force ratio is above
    /// this fraction of the one before; in [0, 1], 0 off (default).
    pub hold_stall: f64,
    /// `hold_tangent`: how often a damped hold recomputes the relaxed or
    /// blend tangent: "evaluation" (as `tangent_every` says), "pseudo_step"
    /// (once per pseudo-step), "on_change" (once per pseudo-step where a
    /// contact's stiffness changed since the cell's last tangent in the
    /// sub-step, else that one; default since session 19) or "kept" (the
    /// one the first pseudo-step ended with, through all the holds).
    pub hold_tangent: HoldTangentKind,
    /// `hold_tangent_tolerance`: with "on_change", the share of a cell's
    /// contacts whose stiffness may have changed since its last tangent
    /// before a hold recomputes it (a contact that changed its rule counts
    /// 1/N, one that opened or closed 1/(2N)), in [0, 1); 0: only where
    /// none has. Default 0.01 (since session 20).
    pub hold_tangent_tolerance: f64,
    /// `hold_start`: the first pseudo-step of the holds: "undamped_any"
    /// (the undamped attempt's last iterate, committed as it is whenever its
    /// force ratio is finite, the first hold after it at η₀; default since
    /// session 19), "undamped" (that iterate only where its ratio is no
    /// larger than its first iterate's; the session-18 default) or "damped"
    /// (a damped solve of the whole sub-step, as before session 18).
    pub hold_start: HoldStartKind,
    /// `secant_floor`: the secant stiffness along a probed direction is kept
    /// at or above this fraction of the base tangent's (default 0.05;
    /// negative values let the secant follow a softening cell).
    pub secant_floor: f64,
    /// `secant_base`: the cell tangent the secant updates start from and
    /// floor against: "affine" (default) or "relaxed".
    pub secant_base: SecantBase,
    /// `secant_min_step`: a probe shorter than this fraction of |∇Δu| does not
    /// update the secant (default 0.1: shorter ones measure DEM noise).
    pub secant_min_step: f64,
}

/// Tangent of the Newton iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TangentKind {
    /// The cells' affine tangent ("material" is accepted for it).
    #[serde(alias = "material")]
    Affine,
    /// The relaxed (condensed) tangent.
    Relaxed,
    /// Relaxed and affine blended.
    Blend,
    /// Finite differences of the cells' response.
    Fd,
    /// Broyden secant updates per Gauss point.
    Secant,
}

/// Base tangent of the secant updates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SecantBase {
    /// The affine tangent.
    Affine,
    /// The relaxed tangent.
    Relaxed,
}

/// Sliding contacts in the relaxed tangent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SlidingKind {
    /// No tangential stiffness.
    Free,
    /// The consistent Coulomb slider.
    Coulomb,
}

/// `hold_tangent` ([`multiscale::HoldTangent`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldTangentKind {
    /// As outside the holds.
    Evaluation,
    /// Once per pseudo-step.
    PseudoStep,
    /// Kept through the holds.
    Kept,
    /// Once per pseudo-step where the cell's contact stiffnesses changed.
    OnChange,
}

/// `hold_start` ([`fem::HoldStart`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldStartKind {
    /// A damped pseudo-step.
    Damped,
    /// The undamped attempt's last iterate, unless it drifted away.
    Undamped,
    /// The undamped attempt's last iterate whenever finite.
    UndampedAny,
}

/// When the relaxed, blend or FD tangent is recomputed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FdEvery {
    /// Once per sub-step attempt.
    Attempt,
    /// At every evaluation.
    Iteration,
    /// At every evaluation, except where at most `hold_tangent_tolerance`
    /// of the cell's contact stiffnesses changed since its last tangent of
    /// the sub-step, which is then reused (relaxed and blend tangents; the
    /// FD tangent is recomputed at every evaluation).
    #[serde(rename = "on_change")]
    OnChange,
}

/// DEM step count rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepRuleKind {
    /// From every iterate.
    PerIteration,
    /// Fixed per sub-step attempt.
    PerAttempt,
}

impl Default for NewtonTable {
    fn default() -> Self {
        Self {
            criterion: CriterionKind::Force,
            tolerance: 1e-2,
            force_tolerance: 1e-2,
            max_iterations: 40,
            max_cuts: 4,
            aitken: true,
            accept_unconverged: false,
            tangent: TangentKind::Relaxed,
            sliding: SlidingKind::Free,
            blend_weight: 0.15,
            fd_perturbation: 0.1,
            tangent_every: FdEvery::OnChange,
            step_rule: StepRuleKind::PerAttempt,
            settle_ratio: 0.0,
            settle_max_steps: 5000,
            line_search: false,
            hold_damping: fem::Holds::default().damping,
            max_holds: fem::Holds::default().max_holds,
            hold_steps: fem::Holds::default().min_steps,
            hold_iterations: fem::Holds::default().iterations,
            hold_after: fem::Holds::default().after,
            hold_stall: fem::Holds::default().stall,
            hold_tangent: HoldTangentKind::OnChange,
            hold_tangent_tolerance: multiscale::HOLD_TANGENT_TOLERANCE,
            hold_start: HoldStartKind::UndampedAny,
            secant_floor: 0.05,
            secant_base: SecantBase::Affine,
            secant_min_step: 0.1,
        }
    }
}

/// Convergence criteria.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CriterionKind {
    /// ‖δu‖/‖Δu‖ < tolerance.
    Displacement,
    /// ‖R‖/‖f‖ < force_tolerance.
    Force,
    /// Both.
    Both,
    /// Either ratio below its tolerance.
    Either,
}

impl NewtonTable {
    /// Checks every key's range; errors name the key and its line in `text`.
    pub(super) fn validate(&self, text: &str, source: &str) -> anyhow::Result<()> {
        let n = self;
        if !(n.tolerance.is_finite() && n.tolerance > 0.0 && n.tolerance < 1.0) {
            return Err(key_err(
                text,
                source,
                "newton",
                "tolerance",
                format!("must be in (0, 1), found {:?}", n.tolerance),
            ));
        }
        if !(n.force_tolerance.is_finite() && n.force_tolerance > 0.0 && n.force_tolerance < 1.0) {
            return Err(key_err(
                text,
                source,
                "newton",
                "force_tolerance",
                format!("must be in (0, 1), found {:?}", n.force_tolerance),
            ));
        }
        if !(n.secant_floor.is_finite() && (-1.0..=1.0).contains(&n.secant_floor)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "secant_floor",
                format!("must be in [-1, 1], found {:?}", n.secant_floor),
            ));
        }
        if !(n.secant_min_step.is_finite() && (0.0..1.0).contains(&n.secant_min_step)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "secant_min_step",
                format!("must be in [0, 1), found {:?}", n.secant_min_step),
            ));
        }
        if !(n.blend_weight.is_finite() && (0.0..=1.0).contains(&n.blend_weight)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "blend_weight",
                format!("must be in [0, 1], found {}", n.blend_weight),
            ));
        }
        if !(n.hold_damping == 0.0
            || (n.hold_damping.is_finite() && (1e-3..=1e3).contains(&n.hold_damping)))
        {
            return Err(key_err(
                text,
                source,
                "newton",
                "hold_damping",
                format!(
                    "must be 0 (off) or in [1e-3, 1e3], found {:?}",
                    n.hold_damping
                ),
            ));
        }
        in_range(text, source, "max_holds", n.max_holds, 1, 10_000)?;
        in_range(text, source, "hold_steps", n.hold_steps, 2, 1_000_000)?;
        in_range(
            text,
            source,
            "hold_iterations",
            n.hold_iterations,
            1,
            MAX_ITERATIONS,
        )?;
        in_range(text, source, "hold_after", n.hold_after, 1, MAX_ITERATIONS)?;
        if !(n.hold_stall.is_finite() && (0.0..=1.0).contains(&n.hold_stall)) {
            return Err(key_err(
                text,
                source,
                "newton",
                "hold_stall",
                format!("must be in [0, 1] (0: off), found {}", n.hold_stall),
            ));
        }
        if let Err((key, reason)) = self.cell_options().validate() {
            return Err(key_err(text, source, "newton", key, reason));
        }
        if n.tolerance < MIN_TOLERANCE {
            return Err(key_err(
                text,
                source,
                "newton",
                "tolerance",
                format!(
                    "must be at least {MIN_TOLERANCE:e} (a ratio below double precision), found {:?}",
                    n.tolerance
                ),
            ));
        }
        if n.force_tolerance < MIN_TOLERANCE {
            return Err(key_err(
                text,
                source,
                "newton",
                "force_tolerance",
                format!(
                    "must be at least {MIN_TOLERANCE:e} (a ratio below double precision), found {:?}",
                    n.force_tolerance
                ),
            ));
        }
        if n.max_iterations == 0 || n.max_iterations > MAX_ITERATIONS {
            return Err(key_err(
                text,
                source,
                "newton",
                "max_iterations",
                format!(
                    "must be in 1..={MAX_ITERATIONS}, found {}",
                    n.max_iterations
                ),
            ));
        }
        if n.max_cuts > MAX_CUTS {
            return Err(key_err(
                text,
                source,
                "newton",
                "max_cuts",
                format!(
                    "must be in 0..={MAX_CUTS} (the smallest sub-step is 2^-max_cuts of a step), found {}",
                    n.max_cuts
                ),
            ));
        }
        Ok(())
    }

    /// The Newton settings for the FEM solver.
    pub fn settings(&self) -> fem::NewtonSettings {
        let n = self;
        let criterion = match n.criterion {
            CriterionKind::Displacement => fem::Criterion::Displacement { tol: n.tolerance },
            CriterionKind::Force => fem::Criterion::Force {
                tol: n.force_tolerance,
            },
            CriterionKind::Both => fem::Criterion::Both {
                displacement: n.tolerance,
                force: n.force_tolerance,
            },
            CriterionKind::Either => fem::Criterion::Either {
                displacement: n.tolerance,
                force: n.force_tolerance,
            },
        };
        fem::NewtonSettings {
            criterion,
            max_iterations: n.max_iterations,
            max_cuts: n.max_cuts,
            aitken: n.aitken,
            accept_unconverged: n.accept_unconverged,
            tangent: match n.tangent {
                TangentKind::Secant => fem::Tangent::Secant {
                    floor: n.secant_floor,
                    min_step: n.secant_min_step,
                },
                _ => fem::Tangent::Material,
            },
            line_search: n.line_search,
            holds: fem::Holds {
                damping: n.hold_damping,
                max_holds: n.max_holds,
                min_steps: n.hold_steps,
                iterations: n.hold_iterations,
                after: n.hold_after,
                stall: n.hold_stall,
                start: match n.hold_start {
                    HoldStartKind::Damped => fem::HoldStart::Damped,
                    HoldStartKind::Undamped => fem::HoldStart::Undamped,
                    HoldStartKind::UndampedAny => fem::HoldStart::UndampedAny,
                },
            },
            ..Default::default()
        }
    }

    /// How the cells are evaluated (tangent and DEM step rule).
    pub fn cell_options(&self) -> multiscale::CellOptions {
        use multiscale::{CellTangent, StepRule};
        let n = self;
        let sliding = match n.sliding {
            SlidingKind::Free => dem::tangent::SlidingRule::Free,
            SlidingKind::Coulomb => dem::tangent::SlidingRule::Coulomb,
        };
        multiscale::CellOptions {
            tangent: match n.tangent {
                TangentKind::Affine => CellTangent::Affine,
                TangentKind::Secant if n.secant_base == SecantBase::Affine => CellTangent::Affine,
                TangentKind::Secant => CellTangent::Relaxed {
                    sliding,
                    per_iteration: n.tangent_every != FdEvery::Attempt,
                },
                TangentKind::Relaxed => CellTangent::Relaxed {
                    sliding,
                    per_iteration: n.tangent_every != FdEvery::Attempt,
                },
                TangentKind::Blend => CellTangent::Blend {
                    sliding,
                    weight: n.blend_weight,
                    per_iteration: n.tangent_every != FdEvery::Attempt,
                },
                TangentKind::Fd => CellTangent::FiniteDifference {
                    perturbation: n.fd_perturbation,
                    per_iteration: n.tangent_every != FdEvery::Attempt,
                },
            },
            steps: match n.step_rule {
                StepRuleKind::PerIteration => StepRule::PerIteration,
                StepRuleKind::PerAttempt => StepRule::PerAttempt,
            },
            settle: multiscale::Settle {
                ratio: n.settle_ratio,
                max_steps: n.settle_max_steps,
            },
            hold_tangent: match n.hold_tangent {
                HoldTangentKind::Evaluation => multiscale::HoldTangent::Evaluation,
                HoldTangentKind::PseudoStep => multiscale::HoldTangent::PseudoStep,
                HoldTangentKind::Kept => multiscale::HoldTangent::Kept,
                HoldTangentKind::OnChange => multiscale::HoldTangent::OnChange,
            },
            hold_tangent_tolerance: n.hold_tangent_tolerance,
            tangent_on_change: n.tangent_every == FdEvery::OnChange,
        }
    }
}

/// An integer key within lo..=hi, or the error naming it and its line.
fn in_range<T: PartialOrd + std::fmt::Display>(
    text: &str,
    source: &str,
    key: &str,
    value: T,
    lo: T,
    hi: T,
) -> anyhow::Result<()> {
    if lo <= value && value <= hi {
        return Ok(());
    }
    Err(key_err(
        text,
        source,
        "newton",
        key,
        format!("must be in {lo}..={hi}, found {value}"),
    ))
}
