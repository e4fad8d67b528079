//! How the cells are evaluated (`docs/model.md`, "Cell tangents" and
//! "Coupling"): the tangent returned with the stress, the DEM step count
//! rule and the settling of committed cells, with their checks.

use dem::tangent::SlidingRule;
use serde::{Deserialize, Serialize};

/// How the cells' tangent D is computed (`docs/model.md`, "Cell tangents").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum CellTangent {
    /// The affine contact-stiffness tangent ([`homogenize::tangent`]): every
    /// force-carrying contact at k_n and k_t, no disk relaxes. An upper bound.
    Affine,
    /// The quasi-static stiffness of the contact network with the disks'
    /// fluctuations condensed out ([`RelaxedTangent`]), at every evaluation
    /// or once per sub-step attempt (reused by its later iterations: one
    /// sparse factorisation costs about 0.6 of a 100-step cell evaluation
    /// in instructions and 0.9 in time, measured by `fe2dem bench
    /// tangent`; `docs/newton_study.md` section 4).
    Relaxed {
        /// Tangential stiffness of sliding contacts.
        sliding: SlidingRule,
        /// Recompute at every evaluation instead of once per sub-step attempt.
        per_iteration: bool,
    },
    /// (1 − weight)·relaxed + weight·affine: the cell's response over one
    /// increment of a few hundred DEM steps is a transient, stiffer than the
    /// quasi-static network.
    Blend {
        /// Tangential stiffness of sliding contacts in the relaxed part.
        sliding: SlidingRule,
        /// Weight of the affine tangent, in [0, 1].
        weight: f64,
        /// Recompute at every evaluation instead of once per sub-step attempt.
        per_iteration: bool,
    },
    /// The finite difference of the cell's own response: three extra
    /// evaluations at G + h E_k (E_k the unit symmetric directions; the skew
    /// part follows from objectivity), h = `perturbation` · max|G_ij|, with
    /// the same number of DEM steps as the evaluation itself. Computed at the
    /// first evaluation of a sub-step attempt and reused by its later
    /// iterations, or at every evaluation (`per_iteration`). At G = 0 (no
    /// increment to scale by) the relaxed tangent stands in.
    FiniteDifference {
        /// h / max|G_ij|.
        perturbation: f64,
        /// Recompute at every evaluation instead of once per attempt.
        per_iteration: bool,
    },
}

/// The default (the Newton study's choice, `docs/newton_study.md`):
/// relaxed, free sliding, at every evaluation.
impl Default for CellTangent {
    fn default() -> Self {
        CellTangent::Relaxed {
            sliding: SlidingRule::Free,
            per_iteration: true,
        }
    }
}

/// How many DEM steps an evaluation takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepRule {
    /// n = max(⌊steps_per_strain · max|G_ij|⌋, 2) from every iterate's G: the
    /// count jumps by one between neighbouring iterates.
    PerIteration,
    /// n from the first evaluation of a sub-step attempt, kept for the
    /// attempt's later iterations; re-fixed only where the per-iteration rule
    /// would take more than twice as many steps (a cell whose increment has
    /// grown that much would otherwise be strained too fast). The default.
    #[default]
    PerAttempt,
}

/// Settling of the committed cells: when a (sub-)step converges, each cell
/// goes on stepping with its shape held (L = 0) until its unbalanced-force
/// ratio is at most `ratio`, checked every [`SETTLE_CHUNK`] steps, for at
/// most `max_steps` steps. The next step then starts from cells near static
/// equilibrium instead of from a snapshot of their transient
/// (`docs/model.md`, "Coupling"). `ratio = 0` is off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settle {
    /// Target unbalanced-force ratio; 0 turns settling off.
    pub ratio: f64,
    /// Most settling steps per cell and commit.
    pub max_steps: u64,
}

/// Off (ratio 0), with the case file's default step limit.
impl Default for Settle {
    fn default() -> Self {
        Self {
            ratio: 0.0,
            max_steps: 5000,
        }
    }
}

/// Settling checks the unbalanced ratio every this many DEM steps.
pub const SETTLE_CHUNK: u64 = 10;

impl Settle {
    /// Checks the parameters; the reason names the case key.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !(self.ratio.is_finite() && (0.0..1.0).contains(&self.ratio)) {
            return Err((
                "settle_ratio",
                format!("must be 0 (off) or in (0, 1), found {}", self.ratio),
            ));
        }
        if !(SETTLE_CHUNK..=10_000_000).contains(&self.max_steps) {
            return Err((
                "settle_max_steps",
                format!(
                    "must be in [{SETTLE_CHUNK}, 10000000], found {}",
                    self.max_steps
                ),
            ));
        }
        Ok(())
    }
}

/// Settings of the cells' evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellOptions {
    /// The tangent returned with the stress.
    pub tangent: CellTangent,
    /// The DEM step count rule.
    pub steps: StepRule,
    /// Settling of the cells at each commit (default off).
    pub settle: Settle,
    /// How often a damped hold recomputes the relaxed or blend tangent
    /// (an attempt with `min_steps > 0`, [`fem::BatchMaterial::begin_attempt`]).
    #[serde(default)]
    pub hold_tangent: HoldTangent,
    /// With [`HoldTangent::OnChange`]: the share of a cell's contacts whose
    /// stiffness may have changed since its last tangent
    /// ([`dem::tangent::stiffness_change`]) before a hold recomputes it, in
    /// [0, 1); 0 reuses it only where none has. Default
    /// [`HOLD_TANGENT_TOLERANCE`].
    #[serde(default = "default_hold_tangent_tolerance")]
    pub hold_tangent_tolerance: f64,
    /// Outside the holds too, a relaxed or blend tangent computed at every
    /// evaluation (`per_iteration`) is reused by the attempt's later
    /// iterations where at most `hold_tangent_tolerance` of the cell's
    /// contact stiffnesses changed since (the first evaluation of each
    /// attempt computes its own). On by default since session 20: on Case
    /// I to 2.2 % over heterogeneity seeds 1–4, fewer iterations and a
    /// third less CPU (`docs/newton_study.md` section 20).
    #[serde(default = "default_true")]
    pub tangent_on_change: bool,
}

/// The default `hold_tangent_tolerance` (since session 20): on Case I to
/// 2.2 % over heterogeneity seeds 1–4, the same iterations as 0 (+0.2 %)
/// for 11 % less CPU (`docs/newton_study.md` section 20).
pub const HOLD_TANGENT_TOLERANCE: f64 = 0.01;

fn default_hold_tangent_tolerance() -> f64 {
    HOLD_TANGENT_TOLERANCE
}

fn default_true() -> bool {
    true
}

/// The defaults of every field (and [`HOLD_TANGENT_TOLERANCE`],
/// `tangent_on_change` on).
impl Default for CellOptions {
    fn default() -> Self {
        Self {
            tangent: CellTangent::default(),
            steps: StepRule::default(),
            settle: Settle::default(),
            hold_tangent: HoldTangent::default(),
            hold_tangent_tolerance: HOLD_TANGENT_TOLERANCE,
            tangent_on_change: true,
        }
    }
}

/// The relaxed (or blend) tangent within the damped holds
/// (`docs/model.md`, "Damped holds"). A hold's evaluations take a few DEM
/// steps, and a relaxed tangent costs about 0.6 of a 100-step evaluation in
/// instructions and 0.9 in time (`docs/newton_study.md` section 4), so at
/// every evaluation the tangent is nearly all of a hold's work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum HoldTangent {
    /// As outside the holds (`per_iteration` of [`CellTangent`]). On
    /// Case I to 2.2 % (heterogeneity seeds 1–4) it takes as many
    /// iterations as once per pseudo-step (within 2 %) but 1.6–2.1 times
    /// the CPU (`docs/newton_study.md` section 17).
    Evaluation,
    /// Once per pseudo-step, at its first evaluation: the later
    /// evaluations of a pseudo-step, 2 DEM steps each, reuse its tangent,
    /// so a hold costs little more than its DEM steps
    /// (`docs/newton_study.md` section 17). The default of sessions 14-18.
    PseudoStep,
    /// Kept through the holds: the tangent of the first pseudo-step's
    /// last evaluation (the one its commit left), once per damped sub-step.
    Kept,
    /// As `PseudoStep`, but a cell whose contacts all enter with the same
    /// stiffness as at its last tangent in this sub-step
    /// ([`dem::tangent::stiffness_key`]), or all but a share
    /// [`CellOptions::hold_tangent_tolerance`] of them, reuses that
    /// tangent: only the contact geometry, which a hold barely moves, and
    /// those few contacts are left as they were.
    /// The default since session 19: on Case I, 24 % less CPU on a held
    /// step with the same iterations, and over heterogeneity seeds 1-4 to
    /// 2.2 % 8 % fewer iterations (`docs/newton_study.md` section 19).
    #[default]
    OnChange,
}

impl CellOptions {
    /// Checks the parameters; the reason names the field.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        match self.tangent {
            CellTangent::Blend { weight, .. } if !(0.0..=1.0).contains(&weight) => {
                Err(("blend_weight", format!("must be in [0, 1], found {weight}")))
            }
            CellTangent::FiniteDifference { perturbation, .. }
                if !(perturbation.is_finite() && perturbation > 1e-6 && perturbation <= 1.0) =>
            {
                Err((
                    "fd_perturbation",
                    format!("must be in (1e-6, 1], found {perturbation}"),
                ))
            }
            _ if !(self.hold_tangent_tolerance.is_finite()
                && (0.0..1.0).contains(&self.hold_tangent_tolerance)) =>
            {
                Err((
                    "hold_tangent_tolerance",
                    format!("must be in [0, 1), found {}", self.hold_tangent_tolerance),
                ))
            }
            _ => self.settle.validate(),
        }
    }
}
