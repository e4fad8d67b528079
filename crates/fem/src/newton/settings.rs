//! The Newton driver's settings: the convergence criterion, the iteration
//! and cutting limits, the relaxation and the tangent it assembles.

use serde::{Deserialize, Serialize};

/// Convergence criterion of the Newton iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Criterion {
    /// ‖δu‖/‖Δu‖ < tol (the original code's test).
    Displacement {
        /// Tolerance (1e-2 in the original).
        tol: f64,
    },
    /// ‖R_free‖/max(‖f_int‖, ‖f_ext‖) < tol.
    Force {
        /// Tolerance.
        tol: f64,
    },
    /// Both ratios below their tolerances.
    Both {
        /// Displacement-ratio tolerance.
        displacement: f64,
        /// Force-ratio tolerance.
        force: f64,
    },
    /// One of the ratios below its tolerance: converged in the force sense
    /// or in the original code's displacement sense. With a tangent much
    /// stiffer than the material the displacement ratio understates the
    /// remaining error; the force ratio reached is recorded in every
    /// [`IterationRecord`] (and the run's global.csv).
    Either {
        /// Displacement-ratio tolerance.
        displacement: f64,
        /// Force-ratio tolerance.
        force: f64,
    },
}

impl Default for Criterion {
    /// Equilibrium: ‖R‖/‖f‖ < 1e-2.
    fn default() -> Self {
        Criterion::Force { tol: 1e-2 }
    }
}

impl Criterion {
    /// Whether the ratios satisfy the criterion.
    pub fn met(&self, displacement_ratio: f64, force_ratio: f64) -> bool {
        match *self {
            Criterion::Displacement { tol } => displacement_ratio < tol,
            Criterion::Force { tol } => force_ratio < tol,
            Criterion::Both {
                displacement,
                force,
            } => displacement_ratio < displacement && force_ratio < force,
            Criterion::Either {
                displacement,
                force,
            } => displacement_ratio < displacement || force_ratio < force,
        }
    }
}

/// Settings of the Newton driver.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NewtonSettings {
    /// Convergence criterion.
    pub criterion: Criterion,
    /// Iterations per (sub-)step before it counts as not converged.
    pub max_iterations: usize,
    /// Deepest halving: the smallest sub-step is 2^−max_cuts of a step.
    pub max_cuts: usize,
    /// Double the sub-step size after each converged sub-step.
    pub grow_back: bool,
    /// A force ratio above this (or non-finite) counts as divergence.
    pub divergence_limit: f64,
    /// Include the load stiffness of the follower pressure (unsymmetric).
    /// Without it Newton converges only linearly under pressure.
    pub load_stiffness: bool,
    /// Aitken's dynamic relaxation of the corrections (Irons–Tuck form):
    /// from the second iteration on, Δu += ω_k δu_k with
    /// ω_k = −ω_{k−1} δu_{k−1}·(δu_k − δu_{k−1}) / |δu_k − δu_{k−1}|²
    /// (free dofs only), clamped to [0.1, 10]. With a tangent much stiffer
    /// than the material (the DEM cells' affine tangent after yield) the
    /// plain iteration contracts by only ~0.9 per step; the relaxation
    /// extrapolates along the slow mode. Off: plain (quasi-)Newton. The
    /// displacement ratio of the convergence test is taken on the Newton
    /// correction before relaxation (ω < 1 must not make a step look
    /// converged).
    #[serde(default)]
    pub aitken: bool,
    /// Accept the last iterate of a sub-step that did not converge at the
    /// smallest sub-step size (2^−max_cuts) instead of failing — as the
    /// original code continues after its iteration limit. Never silent: each
    /// acceptance is logged as a warning and counted in
    /// [`StepReport::unconverged`]. Off by default.
    #[serde(default)]
    pub accept_unconverged: bool,
    /// Which tangent the iterations assemble (see [`Tangent`]).
    #[serde(default)]
    pub tangent: Tangent,
    /// Backtracking on the residual, used only when the full correction
    /// increases the force ratio: Δu ← Δu_prev + α δu with α from a
    /// quadratic model of ‖R(α)‖² (‖R(0)‖² and its slope −2‖R(0)‖² for a
    /// Newton direction, ‖R(1)‖²), clamped to [0.1, 0.5]; if that is still
    /// above ‖R(0)‖, once more with α/2. At most two extra evaluations; the
    /// last one is kept (the next iteration goes on from it).
    #[serde(default)]
    pub line_search: bool,
    /// Damped holds, the fallback of a sub-step that does not converge
    /// (see [`Holds`]; on by default, `damping = 0` turns them off).
    #[serde(default)]
    pub holds: Holds,
}

/// Damped holds: when a displacement-controlled sub-step does not converge,
/// the driver takes it instead as a short pseudo-time history in which the
/// specimen may move only against a damping force −η K_c v, K_c the
/// stiffness assembled at the last committed state and v the increment of
/// the pseudo-step (stiffness-proportional, so a rigid motion is not
/// damped). The first pseudo-step applies the sub-step's prescribed
/// increment; each later one (a hold) keeps the boundary where it is and
/// lets the material relax for at least `min_steps` inner steps. Every
/// pseudo-step is solved by Newton on the damped residual R − η K_c v and
/// committed; the sub-step ends, in equilibrium, as soon as an iterate's
/// undamped residual meets the criterion. A pseudo-step is not an
/// equilibrium state and is reported apart ([`super::StepReport::holds`]).
/// The damping decides the pseudo-time path, not the end state's balance:
/// the end state meets the same force test as any converged step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Holds {
    /// η, the damping as a multiple of the committed stiffness; 0 is off.
    pub damping: f64,
    /// Most holds after the first pseudo-step before the step fails.
    pub max_holds: usize,
    /// Least inner (DEM) steps of each evaluation in a hold.
    pub min_steps: u64,
    /// Newton iterations of a pseudo-step before it is committed as it is
    /// (sooner if its damped residual meets the criterion). A pseudo-step
    /// is a point on the way, not a result: committing it unconverged only
    /// changes the pseudo-time path, and the sub-step still ends only at an
    /// iterate in equilibrium.
    pub iterations: usize,
    /// Undamped iterations of a sub-step before it is handed to the holds
    /// (with holds off, or when they cannot start, the sub-step has
    /// `max_iterations` before it is halved). Past the peak the undamped
    /// iteration rarely recovers once it stalls, and each of its
    /// evaluations runs the whole increment's DEM steps.
    #[serde(default = "default_hold_after")]
    pub after: usize,
    /// Stall test of the undamped iteration: from its second iteration on,
    /// it is handed to the holds as soon as an iterate's force ratio is
    /// above `stall` times the one before (0: off, `after` alone decides).
    #[serde(default)]
    pub stall: f64,
    /// What the first pseudo-step is: a damped Newton solve of the whole
    /// sub-step, or the undamped attempt's last iterate committed as it is.
    #[serde(default)]
    pub start: HoldStart,
}

/// The first pseudo-step of the damped holds ([`Holds::start`]). The
/// default of [`Holds`] is `UndampedAny`; settings serialised before the
/// field existed read back as `Damped`, the scheme they ran with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum HoldStart {
    /// A damped pseudo-step over the sub-step's boundary increment, from the
    /// committed state (up to `iterations` more evaluations of the whole
    /// increment's DEM steps).
    #[default]
    Damped,
    /// The undamped attempt's last iterate, committed as it is, when its
    /// force ratio is finite and no larger than its first iterate's; else
    /// as `Damped`. It saves the damped first pseudo-step's evaluations.
    Undamped,
    /// The undamped attempt's last iterate, committed whenever its force
    /// ratio is finite, drifted or not; the first hold after it runs at
    /// η₀, since a drifted iterate's ratio is no reference for adapting η.
    UndampedAny,
}

fn default_hold_after() -> usize {
    Holds::default().after
}

/// On, with η₀ = 0.5, 5 undamped iterations before the holds and 5
/// iterations per pseudo-step: the study of `docs/newton_study.md`
/// sections 9 and 10 (the demo, Case I's band steps, and Case I in full).
impl Default for Holds {
    fn default() -> Self {
        Self {
            damping: 0.5,
            // 100 stopped one campaign step two holds short of balance
            // (Case V with the seed-4 cell, step 29: 1.35e-2 after 100,
            // balanced at 8.1e-3 after 102); of the campaign's other kept
            // steps one took 91 (Case X's step 2, its cells collapsing under
            // σ3) and none other more than 39 (docs/newton_study.md section
            // 12). The limit only decides how long a stalled step runs
            // before it fails.
            max_holds: 300,
            min_steps: 2,
            // One iteration per hold stalls at 3-5 % on the demo's step 20:
            // the relaxed tangent is too soft for a 2-step hold's response;
            // 5 (with 5 undamped before) takes Case I's band step in 134
            // iterations and 2.6 M DEM steps against 182 and 4.4 M with 10
            // (and 15) (docs/newton_study.md section 9).
            iterations: 5,
            after: 5,
            stall: 0.0,
            // Case I to 2.2 % over heterogeneity seeds 1-4: the undamped
            // start took 10 % fewer DEM steps than the damped one (section
            // 18 of docs/newton_study.md), and keeping its iterate whenever
            // finite 11 % fewer again (fewer on every seed), with 4 % fewer
            // iterations; Case I in full 13 % fewer DEM steps and 15 % fewer
            // iterations, every step balanced (section 19).
            start: HoldStart::UndampedAny,
        }
    }
}

impl Holds {
    /// Whether the fallback is on.
    pub fn enabled(&self) -> bool {
        self.damping > 0.0
    }
}

/// The tangent the Newton iterations assemble.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Tangent {
    /// The material's own tangent at every iteration (for the DEM cells the
    /// affine contact-stiffness tangent, as the original code).
    #[default]
    Material,
    /// Per Gauss point Broyden (secant) updates of the tangent within a
    /// sub-step: after each evaluation, with s = G_k − G_{k−1} and
    /// y = σ_k − σ_{k−1} (k = 0 the committed state), D ← D + (y − D s) sᵀ/(sᵀs),
    /// so that D reproduces the material's observed response along the
    /// direction just probed and keeps its stiffness in the others. Every
    /// sub-step starts from the committed state's stored tangent. An update is
    /// skipped where |s| < `min_step`·|G_k| (a small s measures the material's
    /// noise, not its stiffness), and the stiffness along s is floored at
    /// `floor` times the material's own along s (a negative or vanishing
    /// secant of a softening or noisy cell would make K indefinite or
    /// singular). Needs no extra material evaluations.
    Secant {
        /// Floor of sᵀDs/sᵀs as a fraction of the material tangent's.
        floor: f64,
        /// Smallest |s|/|G_k| that updates D.
        min_step: f64,
    },
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            criterion: Criterion::default(),
            max_iterations: 25,
            max_cuts: 6,
            grow_back: true,
            divergence_limit: 1e6,
            load_stiffness: true,
            aitken: false,
            accept_unconverged: false,
            tangent: Tangent::Material,
            line_search: false,
            holds: Holds::default(),
        }
    }
}
