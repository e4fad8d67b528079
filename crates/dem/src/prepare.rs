//! RVE preparation with dual porosity (`docs/model.md`, "Cell preparation
//! with dual porosity"; paper §2.1.2), and the
//! particle removal it needs.
//!
//! The recipe, every knob a field of [`Recipe`]:
//!
//! 1. **Cloud.** `particles` disks in a square periodic cell sized so that
//!    the disks cover `initial_solid_fraction` of it; a fraction
//!    `large_fraction` of them (rounded) are placeholders of radius
//!    `large_radius`, the others have radii U[`rmin`, `rmax`]. Disks are
//!    placed one by one (placeholders first) at uniform random positions,
//!    rejecting overlaps (periodic minimum image). The generator is
//!    `rand_pcg::Pcg64` (PCG XSL-RR 128/64) seeded with
//!    `SeedableRng::seed_from_u64(seed)`: a seed gives the same cell on
//!    every machine.
//! 2. **Compaction.** Friction angle `compaction_friction`, damping
//!    `damping`; isotropic stress servo ([`crate::control`]) to
//!    `pre_fraction` · `pressure` until the stress error is below
//!    `servo.tol_stress` and the unbalanced ratio below
//!    `servo.tol_unbalanced`. The friction angle is then restored to the
//!    material's (Table 1: 30°).
//! 3. **Cement, remove.** Bond every contact ([`Rve::cement`]); remove the
//!    placeholders, then the rattlers (disks with ≤ 1 contact) repeatedly
//!    until none is left ([`Rve::remove_rattlers`]).
//! 4. **Final pressure.** Servo to `pressure`; cement again (bond every
//!    contact present, restart the break counters) and remove any rattler
//!    left, so the saved cell is intact and rattler-free.
//!
//! Table 1 values (E_c, ν_c, φ, C, ρ, t) come from `material` and are not
//! recipe knobs. The saved cell keeps `damping` in its DEM settings.

use crate::cell::PeriodicCell;
use crate::contacts::Pairs;
use crate::control::{self, ControlError, ServoReport, ServoSettings};
use crate::homogenize::{self, Summary};
use crate::material::{DemSettings, Material};
use crate::neighbor::Verlet;
use crate::particles::Particles;
use crate::rve::{Rve, Stepper};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::fmt;

impl Rve {
    /// Remove the disks with `keep[i] == false`, keeping every remaining
    /// pair with its contact state (shear history, bond) under the new
    /// indices. The neighbour list is rebuilt at the next step and the
    /// automatic time step recomputed. Returns the old → new index map
    /// (`u32::MAX` for removed disks).
    pub fn remove_particles(&mut self, keep: &[bool]) -> Vec<u32> {
        assert_eq!(keep.len(), self.len(), "one flag per disk");
        let map = self.parts.retain(keep);
        let old = std::mem::take(&mut self.pairs);
        let mut pairs = Pairs::default();
        for p in 0..old.len() {
            let (i, j) = (map[old.i[p] as usize], map[old.j[p] as usize]);
            if i == u32::MAX || j == u32::MAX {
                continue;
            }
            // The map is increasing, so i < j and the key order are kept.
            pairs.push_open(i, j, old.k[p], old.kn[p], old.kt[p]);
            let q = pairs.len() - 1;
            pairs.copy_state_from(q, &old, p);
        }
        self.pairs = pairs;
        self.verlet = Verlet::new(self.verlet.skin);
        self.dt = self.auto_dt();
        map
    }

    /// Remove rattlers (disks with ≤ 1 force-carrying contact) repeatedly
    /// until none is left. Returns the number removed.
    pub fn remove_rattlers(&mut self) -> usize {
        let mut removed = 0;
        loop {
            let cpp = homogenize::contacts_per_particle(self);
            let keep: Vec<bool> = cpp.iter().map(|&c| c > 1).collect();
            let n = keep.iter().filter(|k| !**k).count();
            if n == 0 || n == self.len() {
                return removed;
            }
            self.remove_particles(&keep);
            removed += n;
        }
    }
}

/// The preparation recipe. See the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    /// Target confining pressure P (Pa).
    pub pressure: f64,
    /// Disks in the cloud, placeholders included.
    pub particles: usize,
    /// Smallest radius of the ordinary disks (m).
    pub rmin: f64,
    /// Largest radius of the ordinary disks (m).
    pub rmax: f64,
    /// Fraction of the disks that are placeholders (macro-pores).
    pub large_fraction: f64,
    /// Radius of the placeholders (m).
    pub large_radius: f64,
    /// Solid fraction of the initial cloud.
    pub initial_solid_fraction: f64,
    /// Friction angle during compaction (degrees).
    pub compaction_friction: f64,
    /// Stage 2 goes to pre_fraction · P.
    pub pre_fraction: f64,
    /// Local damping during preparation (kept in the saved cell).
    pub damping: f64,
    /// Servo settings (tolerances, strain-rate bound, budget per stage).
    pub servo: ServoSettings,
    /// Material (Table 1).
    pub material: Material,
    /// DEM settings (damping is replaced by `damping`).
    pub dem: DemSettings,
    /// Seed of the cloud.
    pub seed: u64,
}

/// The paper's cell types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CellType {
    /// Loose, with macro-pores.
    A,
    /// Dense.
    B,
}

impl Recipe {
    /// The recipe of `kind` at `pressure` with its tuned defaults.
    pub fn new(kind: CellType, pressure: f64, seed: u64) -> Self {
        let base = Recipe {
            pressure,
            particles: 800,
            rmin: 0.004,
            rmax: 0.006,
            large_fraction: 0.02,
            large_radius: 0.015,
            initial_solid_fraction: 0.45,
            compaction_friction: 25.0,
            pre_fraction: 0.9,
            damping: 0.2,
            servo: ServoSettings {
                max_rate: 1.0,
                tol_stress: 1e-3,
                tol_unbalanced: 1e-3,
                max_steps: 3_000_000,
                ..ServoSettings::default()
            },
            material: Material::default(),
            dem: DemSettings::default(),
            seed,
        };
        match kind {
            CellType::A => base,
            CellType::B => Recipe {
                compaction_friction: 27.5,
                large_fraction: 0.0025,
                ..base
            },
        }
    }

    /// The calibrated recipe of `kind` (the measurements over seeds 1–5
    /// are in `cases/README.md`): the recipe of [`Recipe::new`] with the
    /// shear stress relaxed by the servo in every stage (|σ_xy| < 1e-3 p),
    /// and
    ///
    /// - type A: a compaction friction of 22.5° instead of 25°: a denser
    ///   matrix around the same placeholders, which raises the single-cell
    ///   P* (median over seeds 1–5 from 22.6 to 24.6 MPa with the offset
    ///   knee) and keeps particles and contacts within 3 % of Table 2;
    /// - type B: no placeholders (fraction 0 instead of 0.0025) and a
    ///   compaction friction of 32.5° instead of 27.5°. Without the two
    ///   macro-pores the cell is denser (porosity over seeds 1–5 from
    ///   0.280 to 0.274 on average, Table 2: 0.273); the higher friction
    ///   gives back the contacts the denser packing would add (mean 1214,
    ///   Table 2: 1231). The single-cell isotropic P* rises from a median
    ///   of 129 MPa to 142 MPa (to 250 MPa, the offset knee).
    pub fn calibrated(kind: CellType, pressure: f64, seed: u64) -> Self {
        let mut r = Recipe::new(kind, pressure, seed);
        r.servo.relax_shear = true;
        match kind {
            CellType::A => r.compaction_friction = 22.5,
            CellType::B => {
                r.compaction_friction = 32.5;
                r.large_fraction = 0.0;
            }
        }
        r
    }

    /// Check every knob's range; returns the reason on failure.
    pub fn validate(&self) -> Result<(), String> {
        let r = self;
        if !(r.pressure > 0.0 && r.pressure.is_finite()) {
            return Err(format!("the pressure must be > 0 Pa, found {}", r.pressure));
        }
        if r.particles < 4 {
            return Err(format!(
                "at least 4 particles are needed, found {}",
                r.particles
            ));
        }
        if !(r.rmin > 0.0 && r.rmax >= r.rmin && r.rmax.is_finite()) {
            return Err(format!(
                "radii must satisfy 0 < rmin <= rmax, found {} and {}",
                r.rmin, r.rmax
            ));
        }
        if !(0.0..1.0).contains(&r.large_fraction) {
            return Err(format!(
                "the large-disk fraction must be in [0, 1), found {}",
                r.large_fraction
            ));
        }
        if r.large_fraction > 0.0 && !(r.large_radius > 0.0 && r.large_radius.is_finite()) {
            return Err(format!(
                "the large radius must be > 0, found {}",
                r.large_radius
            ));
        }
        if !(r.initial_solid_fraction > 0.0 && r.initial_solid_fraction <= 0.6) {
            return Err(format!(
                "the initial solid fraction must be in (0, 0.6], found {}",
                r.initial_solid_fraction
            ));
        }
        if !(0.0..90.0).contains(&r.compaction_friction) {
            return Err(format!(
                "the compaction friction must be in [0, 90) degrees, found {}",
                r.compaction_friction
            ));
        }
        if !(r.pre_fraction > 0.0 && r.pre_fraction <= 1.0) {
            return Err(format!(
                "the pre-compaction fraction must be in (0, 1], found {}",
                r.pre_fraction
            ));
        }
        if !(0.0..1.0).contains(&r.damping) {
            return Err(format!("damping must be in [0, 1), found {}", r.damping));
        }
        r.servo.validate()?;
        r.material.validate().map_err(|(k, m)| format!("{k} {m}"))?;
        r.dem.validate().map_err(|(k, m)| format!("{k} {m}"))?;
        Ok(())
    }
}

/// Record of one preparation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrepReport {
    /// Disks in the cloud.
    pub cloud: usize,
    /// Side of the initial square cell (m).
    pub initial_side: f64,
    /// Steps of the compaction (stage 2).
    pub compaction_steps: u64,
    /// Porosity after compaction, placeholders included.
    pub compaction_porosity: f64,
    /// Bonds made at the first cementation.
    pub first_bonds: u64,
    /// Placeholders removed.
    pub large_removed: usize,
    /// Rattlers removed (all stages).
    pub rattlers_removed: usize,
    /// Steps of the final compression (stage 4).
    pub final_steps: u64,
    /// Bonds broken during stage 4 (before the second cementation).
    pub broken_in_final: u64,
    /// The cell as saved.
    pub summary: Summary,
}

/// Why a preparation failed.
#[derive(Debug, Clone, PartialEq)]
pub enum PrepError {
    /// The recipe is invalid.
    Recipe(String),
    /// The cloud could not be placed.
    Cloud(String),
    /// A servo stage did not converge (its state is described).
    Stage {
        /// Which stage.
        stage: &'static str,
        /// The servo's failure.
        err: ControlError,
    },
}

impl fmt::Display for PrepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PrepError::Recipe(m) => write!(f, "invalid recipe: {m}"),
            PrepError::Cloud(m) => write!(f, "cannot build the initial cloud: {m}"),
            PrepError::Stage { stage, err } => write!(f, "{stage}: {err}"),
        }
    }
}

impl std::error::Error for PrepError {}

/// Stage 1: the random cloud of the recipe, at rest, no contacts.
pub fn random_cloud(r: &Recipe) -> Result<Rve, PrepError> {
    let mut rng = Pcg64::seed_from_u64(r.seed);
    let n_large = (r.large_fraction * r.particles as f64).round() as usize;
    let mut radius = Vec::with_capacity(r.particles);
    for i in 0..r.particles {
        if i < n_large {
            radius.push(r.large_radius);
        } else if r.rmax > r.rmin {
            radius.push(rng.random_range(r.rmin..r.rmax));
        } else {
            radius.push(r.rmin);
        }
    }
    let solid: f64 = radius.iter().map(|x| std::f64::consts::PI * x * x).sum();
    let side = (solid / r.initial_solid_fraction).sqrt();
    let rbig = radius.iter().cloned().fold(0.0, f64::max);
    if 2.0 * rbig >= 0.5 * side {
        return Err(PrepError::Cloud(format!(
            "the cell ({side:.4} m) is too small for disks of radius {rbig} m: use more particles"
        )));
    }
    // Cell list for the overlap test (bins at least one largest diameter).
    let nb = ((side / (2.0 * rbig)).floor() as usize).max(1);
    let bin = |x: f64| (((x / side) * nb as f64) as usize).min(nb - 1);
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); nb * nb];
    let mut pos: Vec<[f64; 2]> = Vec::with_capacity(r.particles);
    const TRIES: usize = 100_000;
    for (i, &ri) in radius.iter().enumerate() {
        let mut placed = false;
        for _ in 0..TRIES {
            let x = [rng.random::<f64>() * side, rng.random::<f64>() * side];
            let (bx, by) = (bin(x[0]) as i64, bin(x[1]) as i64);
            let mut free = true;
            'search: for oy in -1..=1i64 {
                for ox in -1..=1i64 {
                    let b = (by + oy).rem_euclid(nb as i64) as usize * nb
                        + (bx + ox).rem_euclid(nb as i64) as usize;
                    for &j in &bins[b] {
                        let mut dx = pos[j][0] - x[0];
                        let mut dy = pos[j][1] - x[1];
                        dx -= side * (dx / side).round();
                        dy -= side * (dy / side).round();
                        let c = ri + radius[j];
                        if dx * dx + dy * dy < c * c {
                            free = false;
                            break 'search;
                        }
                    }
                }
                if nb < 3 {
                    break;
                }
            }
            if nb < 3 && free {
                // Too few bins for the 3×3 search: check every disk.
                for j in 0..pos.len() {
                    let mut dx = pos[j][0] - x[0];
                    let mut dy = pos[j][1] - x[1];
                    dx -= side * (dx / side).round();
                    dy -= side * (dy / side).round();
                    let c = ri + radius[j];
                    if dx * dx + dy * dy < c * c {
                        free = false;
                        break;
                    }
                }
            }
            if free {
                bins[bin(x[1]) * nb + bin(x[0])].push(i);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(PrepError::Cloud(format!(
                "no free place for disk {i} after {TRIES} tries: lower the initial solid fraction ({})",
                r.initial_solid_fraction
            )));
        }
    }
    let dem = DemSettings {
        damping: r.damping,
        ..r.dem
    };
    let parts = Particles::new(pos, radius, r.material.density, r.material.thickness);
    Ok(Rve::new(
        PeriodicCell::rectangle(side, side),
        parts,
        r.material,
        dem,
    ))
}

/// Run the whole recipe. `log` receives one line per stage.
pub fn prepare(r: &Recipe, log: &mut dyn FnMut(&str)) -> Result<(Rve, PrepReport), PrepError> {
    r.validate().map_err(PrepError::Recipe)?;
    let mut rve = random_cloud(r)?;
    let cloud = rve.len();
    let initial_side = rve.cell.h[(0, 0)];
    log(&format!(
        "cloud: {cloud} disks in a {initial_side:.4} m square cell (seed {})",
        r.seed
    ));
    let mut stepper = Stepper::new();
    // Stage 2: compaction with the compaction friction.
    let mut mat = r.material;
    mat.friction_angle = r.compaction_friction;
    let dem = rve.dem;
    rve.set_material(mat, dem);
    let p_pre = r.pre_fraction * r.pressure;
    let rep = stage(
        &mut rve,
        &mut stepper,
        p_pre,
        r.servo,
        "compaction to 0.9 P",
    )?;
    let compaction_steps = rep.steps;
    let compaction_porosity = homogenize::porosity(&rve);
    log(&format!(
        "compaction (friction {}°) to {:.4e} Pa: {} steps, porosity {:.4}, unbalanced {:.2e}",
        r.compaction_friction, p_pre, rep.steps, compaction_porosity, rep.unbalanced
    ));
    rve.set_material(r.material, dem);
    // Stage 3: cement, remove placeholders and rattlers.
    let first_bonds = rve.cement();
    let keep: Vec<bool> = (0..rve.len())
        .map(|i| r.large_fraction == 0.0 || rve.parts.radius[i] != r.large_radius)
        .collect();
    let large_removed = keep.iter().filter(|k| !**k).count();
    if large_removed > 0 {
        rve.remove_particles(&keep);
    }
    let mut rattlers_removed = rve.remove_rattlers();
    log(&format!(
        "cemented {first_bonds} contacts; removed {large_removed} placeholders and {rattlers_removed} rattlers"
    ));
    // Stage 4: final pressure, cement again.
    let rep = stage(
        &mut rve,
        &mut stepper,
        r.pressure,
        r.servo,
        "compression to P",
    )?;
    let broken_in_final = rve.breaks.total();
    rve.cement();
    let more = rve.remove_rattlers();
    rattlers_removed += more;
    let final_steps = rep.steps;
    rve.cell.vel_grad = nalgebra::Matrix2::zeros();
    let summary = homogenize::summary(&rve);
    log(&format!(
        "compression to {:.4e} Pa: {} steps, {} bonds broken, then cemented again; {} more rattlers removed",
        r.pressure, final_steps, broken_in_final, more
    ));
    Ok((
        rve,
        PrepReport {
            cloud,
            initial_side,
            compaction_steps,
            compaction_porosity,
            first_bonds,
            large_removed,
            rattlers_removed,
            final_steps,
            broken_in_final,
            summary,
        },
    ))
}

fn stage(
    rve: &mut Rve,
    stepper: &mut Stepper,
    p: f64,
    s: ServoSettings,
    name: &'static str,
) -> Result<ServoReport, PrepError> {
    control::isotropic(rve, stepper, p, s).map_err(|err| PrepError::Stage { stage: name, err })
}
