//! Cell controllers (`docs/model.md`, "Stress servo and mixed control"): a
//! stress servo on chosen normal components of σ with a bounded strain rate (after YADE's `PeriTriaxController`), and
//! mixed control (a constant strain rate on one axis, a constant stress on
//! the other) for drained biaxial tests.
//!
//! Each axis a ∈ {x, y} of the cell is either *stress controlled* (target
//! σ*_a, compression positive) or *rate controlled* (L_aa given). Every
//! `interval` steps the controller evaluates σ (compression positive) and
//! sets the diagonal of L for the next interval from the affine stiffness of
//! the cell, D = [`homogenize::tangent`] (normal block D_ab = D_aa,bb,
//! tension positive, refreshed every [`ServoSettings::tangent_every`]
//! updates). With τ = interval·dt it asks for the strain increments Δε_a
//! (a stress controlled) that would remove the fraction `gain` of the error
//! e_a = σ*_a − σ_a if the cell responded affinely, the known increments of
//! the rate-controlled axes fed forward:
//!
//! Σ_{b stress} D_ab Δε_b = −gain · e_a − Σ_{b rate} D_ab L_bb τ,
//!
//! and sets L_aa = Δε_a / τ, bounded by |L_aa| ≤ `max_rate`. A cell without
//! contacts (D_aa = 0) is compressed (or expanded) at `max_rate`. The affine
//! stiffness is an upper bound of the relaxed one, so the correction is
//! conservative: the servo approaches its target from one side instead of
//! overshooting. Off-diagonal L is zero (shear is not controlled, as in
//! YADE) unless [`ServoSettings::relax_shear`] is set: then the shear stress
//! is driven to zero as well, by a symmetric shear rate L_xy = L_yx = l
//! (no spin) with Δσ_xy = −(D_xy,xy + D_xy,yx) l τ asked to remove the
//! fraction `gain` of σ_xy per update (bounded by `max_rate`), and the
//! convergence test also asks |σ_xy| / max(|σ*|, `stress_floor`) <
//! `tol_stress`, σ* the largest |target|. A prepared cell otherwise keeps
//! the shear stress its random packing happened to lock in (8 % of p
//! measured on a type-A cell).
//!
//! A servo run converges when the largest relative stress error of the
//! stress-controlled axes, |e_a| / max(|σ*_a|, `stress_floor`), is below
//! `tol_stress` **and** the unbalanced-force ratio is below
//! `tol_unbalanced`; it fails with [`ControlError::NotConverged`] (the cell
//! keeps the state reached, which the error reports) when `max_steps` steps
//! pass first, and with [`ControlError::Unstable`] when the stress stops
//! being finite.

use crate::homogenize;
use crate::rve::{Rve, Stepper};
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};
use std::fmt;

/// How one axis of the cell is driven.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Axis {
    /// Drive σ_aa (compression positive, Pa) to this target.
    Stress(f64),
    /// Impose L_aa (1/s; negative shortens the cell).
    Rate(f64),
}

/// Servo settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoSettings {
    /// Fraction of the affine-predicted correction asked for per update (0, 1].
    pub gain: f64,
    /// Bound on |L_aa| of the stress-controlled axes (1/s).
    pub max_rate: f64,
    /// DEM steps between stress evaluations.
    pub interval: u64,
    /// Updates between refreshes of the stiffness estimate.
    pub tangent_every: u64,
    /// Convergence: largest relative stress error.
    pub tol_stress: f64,
    /// Convergence: unbalanced-force ratio.
    pub tol_unbalanced: f64,
    /// Step budget of one servo run.
    pub max_steps: u64,
    /// Stress scale of the relative error for targets near zero (Pa).
    pub stress_floor: f64,
    /// Integral action: the error summed over the updates, times this,
    /// is added to the error (0 = proportional only). Removes the lag of
    /// mixed control under a constant axial rate; bounded to ±`target`/10.
    pub integral: f64,
    /// Drive σ_xy to zero too (see the module documentation). Off by
    /// default, as in YADE's `PeriTriaxController`.
    #[serde(default)]
    pub relax_shear: bool,
}

impl Default for ServoSettings {
    fn default() -> Self {
        ServoSettings {
            gain: 0.3,
            max_rate: 1.0,
            interval: 10,
            tangent_every: 10,
            tol_stress: 1e-3,
            tol_unbalanced: 1e-3,
            max_steps: 5_000_000,
            stress_floor: 1e4,
            integral: 0.0,
            relax_shear: false,
        }
    }
}

impl ServoSettings {
    /// Check the ranges; returns the reason on failure.
    pub fn validate(&self) -> Result<(), String> {
        let s = self;
        if !(s.gain > 0.0 && s.gain <= 1.0) {
            return Err(format!("servo gain must be in (0, 1], found {}", s.gain));
        }
        if !(s.max_rate > 0.0 && s.max_rate.is_finite()) {
            return Err(format!(
                "the maximum strain rate must be > 0, found {}",
                s.max_rate
            ));
        }
        if s.interval == 0 || s.tangent_every == 0 {
            return Err("the servo interval must be at least one step".into());
        }
        if !(s.tol_stress > 0.0 && s.tol_unbalanced > 0.0) {
            return Err(format!(
                "tolerances must be > 0, found stress {} and unbalanced {}",
                s.tol_stress, s.tol_unbalanced
            ));
        }
        if !(s.integral >= 0.0 && s.integral <= 1.0) {
            return Err(format!(
                "the integral gain must be in [0, 1], found {}",
                s.integral
            ));
        }
        if s.max_steps == 0 {
            return Err("the step budget must be at least one step".into());
        }
        Ok(())
    }
}

/// What a converged servo run reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoReport {
    /// DEM steps taken.
    pub steps: u64,
    /// Stress at convergence (compression positive, Pa).
    pub stress: Matrix2<f64>,
    /// Largest relative stress error at convergence.
    pub stress_error: f64,
    /// Unbalanced-force ratio at convergence.
    pub unbalanced: f64,
}

/// Why a servo run stopped without converging. The cell keeps the state reached.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlError {
    /// The step budget ran out first.
    NotConverged {
        /// Steps taken.
        steps: u64,
        /// Targets per axis (None for a rate-controlled axis).
        targets: [Option<f64>; 2],
        /// Stress reached (compression positive, Pa).
        stress: Matrix2<f64>,
        /// Largest relative stress error reached.
        stress_error: f64,
        /// Unbalanced-force ratio reached.
        unbalanced: f64,
        /// Porosity reached.
        porosity: f64,
    },
    /// The state became non-finite (e.g. the time step is too large).
    Unstable {
        /// Steps taken.
        steps: u64,
    },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::NotConverged {
                steps,
                targets,
                stress,
                stress_error,
                unbalanced,
                porosity,
            } => {
                let t = |o: &Option<f64>| match o {
                    Some(v) => format!("{v:.4e} Pa"),
                    None => "free".into(),
                };
                write!(
                    f,
                    "the stress servo did not converge within {steps} steps (targets σxx {}, σyy {}); \
                     closest state reached: σxx = {:.4e} Pa, σyy = {:.4e} Pa, σxy = {:.3e} Pa \
                     (relative stress error {:.2e}), unbalanced-force ratio {:.2e}, porosity {:.4}",
                    t(&targets[0]),
                    t(&targets[1]),
                    stress[(0, 0)],
                    stress[(1, 1)],
                    stress[(0, 1)],
                    stress_error,
                    unbalanced,
                    porosity
                )
            }
            ControlError::Unstable { steps } => write!(
                f,
                "the cell became unstable (non-finite stress) after {steps} servo steps; \
                 reduce the time step (dt_safety) or the strain rate"
            ),
        }
    }
}

impl std::error::Error for ControlError {}

/// A controller of the cell's two normal axes.
#[derive(Debug, Clone)]
pub struct Controller {
    /// How each axis (x, y) is driven.
    pub axes: [Axis; 2],
    /// Settings.
    pub settings: ServoSettings,
    /// Normal block of the affine stiffness, D_ab = D_aa,bb (Pa).
    stiff: Matrix2<f64>,
    /// Shear stiffness D_xy,xy + D_xy,yx (Pa).
    shear_stiff: f64,
    /// Updates done.
    updates: u64,
    /// Steps since the last update.
    since: u64,
    /// Stress at the last update (compression positive).
    pub last_stress: Matrix2<f64>,
    /// Summed error per axis (integral action).
    sum_err: [f64; 2],
}

impl Controller {
    /// A controller; it evaluates the cell at its first step.
    pub fn new(axes: [Axis; 2], settings: ServoSettings) -> Self {
        Controller {
            axes,
            settings,
            stiff: Matrix2::zeros(),
            shear_stiff: 0.0,
            updates: 0,
            since: 0,
            last_stress: Matrix2::zeros(),
            sum_err: [0.0; 2],
        }
    }

    /// Isotropic stress control at `p` (Pa, compression positive).
    pub fn isotropic(p: f64, settings: ServoSettings) -> Self {
        Self::new([Axis::Stress(p), Axis::Stress(p)], settings)
    }

    /// Targets per axis (None for rate-controlled axes).
    pub fn targets(&self) -> [Option<f64>; 2] {
        self.axes.map(|a| match a {
            Axis::Stress(s) => Some(s),
            Axis::Rate(_) => None,
        })
    }

    /// Largest relative error of the stress-controlled axes for stress `s`.
    pub fn stress_error(&self, s: &Matrix2<f64>) -> f64 {
        let mut e: f64 = 0.0;
        for a in 0..2 {
            if let Axis::Stress(t) = self.axes[a] {
                e = e.max((t - s[(a, a)]).abs() / t.abs().max(self.settings.stress_floor));
            }
        }
        if self.settings.relax_shear {
            let scale = self
                .targets()
                .iter()
                .flatten()
                .fold(self.settings.stress_floor, |m, t| m.max(t.abs()));
            e = e.max(0.5 * (s[(0, 1)] + s[(1, 0)]).abs() / scale);
        }
        e
    }

    /// Evaluate σ and set the diagonal of L for the next interval. Returns σ.
    pub fn update(&mut self, rve: &mut Rve) -> Matrix2<f64> {
        let s = homogenize::stress(rve);
        if self.updates.is_multiple_of(self.settings.tangent_every) {
            let d = homogenize::tangent(rve);
            self.stiff = Matrix2::new(d[(0, 0)], d[(0, 3)], d[(3, 0)], d[(3, 3)]);
            self.shear_stiff = d[(1, 1)] + d[(1, 2)];
        }
        self.updates += 1;
        self.since = 0;
        self.last_stress = s;
        let tau = self.settings.interval as f64 * rve.dt;
        let gain = self.settings.gain;
        let vmax = self.settings.max_rate;
        let d = self.stiff;
        let mut l = [0.0f64; 2];
        let mut ctrl = [false; 2];
        let mut rhs = [0.0f64; 2];
        for a in 0..2 {
            match self.axes[a] {
                Axis::Rate(r) => l[a] = r,
                Axis::Stress(t) => {
                    ctrl[a] = true;
                    let e = t - s[(a, a)];
                    let ki = self.settings.integral;
                    if ki > 0.0 {
                        let cap = 0.1 * t.abs().max(self.settings.stress_floor) / ki;
                        self.sum_err[a] = (self.sum_err[a] + e).clamp(-cap, cap);
                    }
                    rhs[a] = -gain * (e + ki * self.sum_err[a]);
                }
            }
        }
        // Feed forward the rate-controlled axes.
        for a in 0..2 {
            if ctrl[a] {
                for b in 0..2 {
                    if !ctrl[b] {
                        rhs[a] -= d[(a, b)] * l[b] * tau;
                    }
                }
            }
        }
        // No stiffness: move at the bound in the direction of the error.
        let fallback = |rhs: f64| -> f64 {
            if rhs < 0.0 {
                -vmax
            } else if rhs > 0.0 {
                vmax
            } else {
                0.0
            }
        };
        let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
        if ctrl[0] && ctrl[1] && det > 1e-12 * d[(0, 0)] * d[(1, 1)] && d[(0, 0)] > 0.0 {
            let e0 = (d[(1, 1)] * rhs[0] - d[(0, 1)] * rhs[1]) / det;
            let e1 = (d[(0, 0)] * rhs[1] - d[(1, 0)] * rhs[0]) / det;
            l[0] = e0 / tau;
            l[1] = e1 / tau;
        } else {
            for a in 0..2 {
                if ctrl[a] {
                    l[a] = if d[(a, a)] > 0.0 {
                        rhs[a] / (d[(a, a)] * tau)
                    } else {
                        fallback(rhs[a])
                    };
                }
            }
        }
        for a in 0..2 {
            if ctrl[a] {
                l[a] = l[a].clamp(-vmax, vmax);
            }
        }
        let mut lxy = 0.0;
        if self.settings.relax_shear {
            let sxy = 0.5 * (s[(0, 1)] + s[(1, 0)]);
            lxy = if self.shear_stiff > 0.0 {
                gain * sxy / (self.shear_stiff * tau)
            } else {
                0.0
            };
            lxy = lxy.clamp(-vmax, vmax);
        }
        rve.cell.vel_grad = Matrix2::new(l[0], lxy, lxy, l[1]);
        s
    }

    /// One DEM step, updating L first when an update is due. Returns σ when
    /// it was evaluated at this step.
    pub fn step(&mut self, rve: &mut Rve, stepper: &mut Stepper) -> Option<Matrix2<f64>> {
        let s = if self.updates == 0 || self.since >= self.settings.interval {
            Some(self.update(rve))
        } else {
            None
        };
        stepper.step(rve);
        self.since += 1;
        s
    }

    /// Run until converged (see the module documentation) or the budget is
    /// spent. L is zero afterwards either way.
    pub fn run(
        &mut self,
        rve: &mut Rve,
        stepper: &mut Stepper,
    ) -> Result<ServoReport, ControlError> {
        let mut steps = 0u64;
        let result = loop {
            if self.updates == 0 || self.since >= self.settings.interval {
                let s = self.update(rve);
                if !s.iter().all(|v| v.is_finite()) {
                    break Err(ControlError::Unstable { steps });
                }
                let err = self.stress_error(&s);
                if err < self.settings.tol_stress {
                    let unb = homogenize::unbalanced_ratio(rve);
                    if unb < self.settings.tol_unbalanced {
                        break Ok(ServoReport {
                            steps,
                            stress: s,
                            stress_error: err,
                            unbalanced: unb,
                        });
                    }
                }
                if steps >= self.settings.max_steps {
                    let unb = homogenize::unbalanced_ratio(rve);
                    break Err(ControlError::NotConverged {
                        steps,
                        targets: self.targets(),
                        stress: s,
                        stress_error: err,
                        unbalanced: unb,
                        porosity: homogenize::porosity(rve),
                    });
                }
            }
            stepper.step(rve);
            self.since += 1;
            steps += 1;
        };
        rve.cell.vel_grad = Matrix2::zeros();
        result
    }
}

/// Drive the cell's normal stresses to `targets` (per axis; None leaves the
/// axis at L_aa = 0) with `settings`.
pub fn servo(
    rve: &mut Rve,
    stepper: &mut Stepper,
    targets: [Option<f64>; 2],
    settings: ServoSettings,
) -> Result<ServoReport, ControlError> {
    let axes = targets.map(|t| match t {
        Some(v) => Axis::Stress(v),
        None => Axis::Rate(0.0),
    });
    Controller::new(axes, settings).run(rve, stepper)
}

/// Bring the cell isotropically to pressure `p` (Pa, compression positive).
pub fn isotropic(
    rve: &mut Rve,
    stepper: &mut Stepper,
    p: f64,
    settings: ServoSettings,
) -> Result<ServoReport, ControlError> {
    Controller::isotropic(p, settings).run(rve, stepper)
}
