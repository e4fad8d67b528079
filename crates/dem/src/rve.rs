//! One periodic cell of bonded disks (the RVE): its whole state as plain
//! data, and the stepper that advances it.
//!
//! State lives in [`Rve`] (serialisable, cheap to snapshot and restore);
//! scratch (force accumulators, timers) lives in [`Stepper`]. One DEM step:
//!
//! 1. broad phase: rebuild the Verlet list when the skin may be exhausted;
//! 2. forces: for every listed pair, geometry from x_n and H_n, relative
//!    velocity from v_{n−½} (affine part L·l included), the contact law;
//! 3. integration: local non-viscous damping on the fluctuating motion,
//!    v̆ ← v̆ + a dt, x ← x + (L x + v̆) dt, θ ← θ + (ω̆ + ω_L) dt;
//! 4. the cell: H ← (I + L dt) H.

use crate::cell::PeriodicCell;
use crate::contacts::{BondBreaks, PairState, Pairs};
use crate::kernel::integrate::{self, Motion};
use crate::kernel::{self, Block, Body, Simd};
use crate::laws::ParallelBond;
use crate::laws::{ByMaterial, ContactLaw, LawChoice, LawPass, pair_stiffness};
use crate::material::{DemSettings, Law, Material};
use crate::neighbor::Verlet;
use crate::particles::Particles;
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// The complete state of one cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rve {
    /// Cell geometry and imposed velocity gradient.
    pub cell: PeriodicCell,
    /// The disks.
    pub parts: Particles,
    /// Candidate pairs with their contact state.
    pub pairs: Pairs,
    /// Neighbour-list bookkeeping.
    pub verlet: Verlet,
    /// Contact-law parameters.
    pub material: Material,
    /// Integration settings.
    pub dem: DemSettings,
    /// Time step in use (s).
    pub dt: f64,
    /// DEM steps taken since the cell was made.
    pub steps: u64,
    /// Bonds broken since cementation, by mode.
    pub breaks: BondBreaks,
    /// `breaks` at the last [`Rve::mark_increment`] (the start of the current increment).
    pub breaks_mark: BondBreaks,
    /// Bonds made at the last cementation.
    pub bonds_made: u64,
}

/// Most neighbour bins a cell may have (1e7: 80 MB of bin bookkeeping).
pub const MAX_BINS: f64 = 1e7;

/// Default Verlet skin as a fraction of the smallest radius.
pub const SKIN_FRACTION: f64 = 0.25;

impl Rve {
    /// A cell of disks at rest with no contacts yet. Contacts are detected at
    /// the first step (or call [`Rve::detect_contacts`]).
    pub fn new(cell: PeriodicCell, parts: Particles, material: Material, dem: DemSettings) -> Self {
        let rmin = parts.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let mut rve = Rve {
            cell,
            parts,
            pairs: Pairs::default(),
            verlet: Verlet::new(SKIN_FRACTION * rmin),
            material,
            dem,
            dt: 0.0,
            steps: 0,
            breaks: BondBreaks::default(),
            breaks_mark: BondBreaks::default(),
            bonds_made: 0,
        };
        rve.parts.set_density(material.density, material.thickness);
        rve.dt = rve.auto_dt();
        rve
    }

    /// The time step: `dem.dt` if positive, else dt_safety · min √(m/k) with
    /// k the largest normal stiffness a disk can see: the contact's
    /// E_c · 2 r_i r_max/(r_i + r_max), plus under the parallel bond the
    /// bond's k̄_n A.
    pub fn auto_dt(&self) -> f64 {
        if self.dem.dt > 0.0 {
            return self.dem.dt;
        }
        let rmax = self.parts.radius.iter().cloned().fold(0.0, f64::max);
        let mut best = f64::INFINITY;
        for i in 0..self.parts.len() {
            let r = self.parts.radius[i];
            let mut kn = pair_stiffness(&self.material, r, rmax).0;
            if self.material.law == Law::ParallelBond {
                kn += ParallelBond::new(&self.material).section(r, rmax).kn;
            }
            best = best.min((self.parts.mass[i] / kn).sqrt());
        }
        self.dem.dt_safety * best
    }

    /// Update material / DEM settings (recomputes masses, stiffnesses of
    /// listed pairs and dt). Bond strengths already assigned are kept.
    ///
    /// The stored contact forces follow the new stiffnesses: F_n = k_n δ is
    /// scaled by k_n'/k_n and the shear force (the shear spring's stretch
    /// times k_t) by k_t'/k_t, so that the cell's stress is the one of its
    /// geometry under the new material (unchanged stiffnesses leave every
    /// bit as it was).
    pub fn set_material(&mut self, material: Material, dem: DemSettings) {
        self.material = material;
        self.dem = dem;
        self.parts.set_density(material.density, material.thickness);
        for p in 0..self.pairs.len() {
            let (ri, rj) = (
                self.parts.radius[self.pairs.i[p] as usize],
                self.parts.radius[self.pairs.j[p] as usize],
            );
            let (kn, kt) = pair_stiffness(&material, ri, rj);
            let (kn0, kt0) = (self.pairs.kn[p], self.pairs.kt[p]);
            if kn != kn0 {
                self.pairs.fn_[p] = if kn0 != 0.0 {
                    self.pairs.fn_[p] * (kn / kn0)
                } else {
                    kn * self.geometry(p).1.max(0.0)
                };
            }
            if kt != kt0 {
                self.pairs.fs[p] = if kt0 != 0.0 {
                    self.pairs.fs[p] * (kt / kt0)
                } else {
                    0.0
                };
            }
            self.pairs.kn[p] = kn;
            self.pairs.kt[p] = kt;
        }
        self.dt = self.auto_dt();
    }

    /// Rebuild the pair list now and turn every overlapping open pair into a
    /// frictional contact with zero shear force (used on import and before
    /// cementation).
    pub fn detect_contacts(&mut self) {
        self.verlet
            .build(&self.cell, &mut self.parts, &mut self.pairs, &self.material);
        for p in 0..self.pairs.len() {
            if self.pairs.state[p] == PairState::Open && self.geometry(p).1 > 0.0 {
                self.pairs.state[p] = PairState::Frictional;
                self.pairs.fs[p] = 0.0;
                self.pairs.fn_[p] = self.pairs.kn[p] * self.geometry(p).1;
            }
        }
    }

    /// Bond every contact present now (a_n = C_n min(r)², a_t = C_t min(r)²)
    /// and restart the break counters. Returns the number of bonds made.
    pub fn cement(&mut self) -> u64 {
        self.detect_contacts();
        let mut made = 0;
        for p in 0..self.pairs.len() {
            if self.pairs.state[p] != PairState::Open {
                self.bond_pair(p);
                made += 1;
            }
        }
        self.breaks = BondBreaks::default();
        self.breaks_mark = BondBreaks::default();
        self.bonds_made = made;
        made
    }

    /// Make pair `p` bonded with strengths from the current material: the
    /// bonded linear law's a_n = C_n min(r)², a_t = C_t min(r)² (N), or the
    /// parallel bond's σ̄_c, τ̄_c (Pa, scattered per pair). A new parallel
    /// bond starts stress-free over the contact it cements.
    pub fn bond_pair(&mut self, p: usize) {
        let rmin = self.parts.radius[self.pairs.i[p] as usize]
            .min(self.parts.radius[self.pairs.j[p] as usize]);
        let m = &self.material;
        let (an, at) = match m.law {
            Law::BondedLinear => (
                m.normal_cohesion * rmin * rmin,
                m.shear_cohesion * rmin * rmin,
            ),
            Law::ParallelBond => {
                let (z1, z2) = crate::laws::parallel_bond::pair_normals(self.pairs.key(p));
                let c = m.bond_strength_scatter;
                (
                    (m.bond_tensile_strength * (1.0 + c * z1)).max(0.0),
                    (m.bond_shear_strength * (1.0 + c * z2)).max(0.0),
                )
            }
        };
        if self.pairs.state[p] != PairState::Bonded {
            self.pairs.bond[p] = [self.pairs.fs[p], 0.0, 0.0, 0.0];
        }
        self.pairs.state[p] = PairState::Bonded;
        self.pairs.an[p] = an;
        self.pairs.at[p] = at;
    }

    /// Scale the strengths of every bond to new cohesions (C_n, C_t) (Pa);
    /// used for heterogeneity.
    pub fn set_cohesion(&mut self, normal: f64, shear: f64) {
        self.material.normal_cohesion = normal;
        self.material.shear_cohesion = shear;
        for p in 0..self.pairs.len() {
            if self.pairs.state[p] == PairState::Bonded {
                self.bond_pair(p);
            }
        }
    }

    /// Branch vector l = x_j + H k − x_i and overlap δ = r_i + r_j − |l| of pair `p`.
    pub fn geometry(&self, p: usize) -> ([f64; 2], f64) {
        let (i, j) = (self.pairs.i[p] as usize, self.pairs.j[p] as usize);
        let sh = self.cell.shift(self.pairs.k[p]);
        let l = [
            self.parts.pos[j][0] + sh[0] - self.parts.pos[i][0],
            self.parts.pos[j][1] + sh[1] - self.parts.pos[i][1],
        ];
        let d = (l[0] * l[0] + l[1] * l[1]).sqrt();
        (l, self.parts.radius[i] + self.parts.radius[j] - d)
    }

    /// Number of disks.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// Insert the open pair (i, j, k) (canonical, i < j) in key order; returns its index.
    pub fn insert_pair(&mut self, i: u32, j: u32, k: [i32; 2]) -> usize {
        let key = crate::contacts::pair_key(i, j, k);
        let at = (0..self.pairs.len())
            .position(|p| self.pairs.key(p) > key)
            .unwrap_or(self.pairs.len());
        let (ri, rj) = (self.parts.radius[i as usize], self.parts.radius[j as usize]);
        let (kn, kt) = pair_stiffness(&self.material, ri, rj);
        self.pairs.insert_open(at, i, j, k, kn, kt);
        at
    }

    /// True for a cell without disks.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// Copy `src` into `self`, reusing allocations (the cheap restore of the
    /// coupled run: every cell is restored at every Newton iteration).
    pub fn restore_from(&mut self, src: &Rve) {
        let Rve {
            cell,
            parts,
            pairs,
            verlet,
            material,
            dem,
            dt,
            steps,
            breaks,
            breaks_mark,
            bonds_made,
        } = src;
        self.cell = *cell;
        self.parts.pos.clone_from(&parts.pos);
        self.parts.vel.clone_from(&parts.vel);
        self.parts.ang_vel.clone_from(&parts.ang_vel);
        self.parts.rot.clone_from(&parts.rot);
        self.parts.radius.clone_from(&parts.radius);
        self.parts.mass.clone_from(&parts.mass);
        self.parts.inertia.clone_from(&parts.inertia);
        self.pairs.i.clone_from(&pairs.i);
        self.pairs.j.clone_from(&pairs.j);
        self.pairs.k.clone_from(&pairs.k);
        self.pairs.kn.clone_from(&pairs.kn);
        self.pairs.kt.clone_from(&pairs.kt);
        self.pairs.state.clone_from(&pairs.state);
        self.pairs.fn_.clone_from(&pairs.fn_);
        self.pairs.fs.clone_from(&pairs.fs);
        self.pairs.an.clone_from(&pairs.an);
        self.pairs.at.clone_from(&pairs.at);
        self.pairs.bond.clone_from(&pairs.bond);
        self.verlet.skin = verlet.skin;
        self.verlet.pos_ref.clone_from(&verlet.pos_ref);
        self.verlet.h_ref_inv = verlet.h_ref_inv;
        self.verlet.max_cut = verlet.max_cut;
        self.verlet.builds = verlet.builds;
        self.material = *material;
        self.dem = *dem;
        self.dt = *dt;
        self.steps = *steps;
        self.breaks = *breaks;
        self.breaks_mark = *breaks_mark;
        self.bonds_made = *bonds_made;
    }

    /// Start a new increment for the per-increment break count.
    pub fn mark_increment(&mut self) {
        self.breaks_mark = self.breaks;
    }

    /// Bonds broken since the last [`Rve::mark_increment`].
    pub fn breaks_in_increment(&self) -> BondBreaks {
        self.breaks - self.breaks_mark
    }

    /// Number of DEM steps the increment ∇Δu is applied over:
    /// n = max(⌊steps_per_strain · max|∇Δu_ij|⌋, 2).
    pub fn increment_steps(&self, grad_du: &Matrix2<f64>) -> u64 {
        let m = grad_du.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        ((self.dem.steps_per_strain * m).floor() as u64).max(2)
    }

    /// Move every disk and the cell affinely by ∇Δu (x ← (I + ∇Δu) x,
    /// H ← (I + ∇Δu) H) with no dynamics; contact forces are then refreshed
    /// by one force pass with the matching relative displacements. Used to
    /// verify the tangent by finite differences.
    pub fn affine_move<C: LawChoice>(&mut self, grad_du: &Matrix2<f64>, stepper: &mut Stepper<C>) {
        let f = Matrix2::identity() + grad_du;
        let dt = self.dt;
        for x in &mut self.parts.pos {
            let (a, b) = (x[0], x[1]);
            x[0] = f[(0, 0)] * a + f[(0, 1)] * b;
            x[1] = f[(1, 0)] * a + f[(1, 1)] * b;
        }
        self.cell.h = f * self.cell.h;
        let saved_l = self.cell.vel_grad;
        let n = self.parts.len();
        let saved_v = std::mem::replace(&mut self.parts.vel, vec![[0.0; 2]; n]);
        let saved_w = std::mem::replace(&mut self.parts.ang_vel, vec![0.0; n]);
        // The displacement over the move is ∇Δu·l: as a velocity over one dt.
        self.cell.vel_grad = grad_du / dt;
        stepper.forces(self);
        self.cell.vel_grad = saved_l;
        self.parts.vel = saved_v;
        self.parts.ang_vel = saved_w;
    }
}

/// Per-stage wall time of the steps taken with timing on.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageTimes {
    /// Neighbour-list checks and rebuilds.
    pub detection: Duration,
    /// Contact forces.
    pub forces: Duration,
    /// Integration of the disks and the cell.
    pub integration: Duration,
    /// Steps timed.
    pub steps: u64,
}

/// Scratch for stepping cells: packed kinematics, force and torque
/// accumulators, timers. Holds no state of any cell; one per thread.
///
/// The force pass is monomorphised for the contact law that `C` picks:
/// [`ByMaterial`] (the default) picks the law of each cell's material once
/// per force pass; a [`ContactLaw`] type runs that law for every cell.
#[derive(Debug)]
pub struct Stepper<C: LawChoice = ByMaterial> {
    body: Vec<Body>,
    block: Box<Block>,
    /// The kernels in use (detected at construction).
    simd: Simd,
    /// Force (x, y) and torque per disk.
    acc: Vec<[f64; 4]>,
    /// `acc` is all zeros (left so by the AVX2 integration), so the next
    /// force pass need not clear it.
    acc_zero: bool,
    /// Collect per-stage timings (off by default).
    pub timing: bool,
    /// Accumulated stage timings.
    pub times: StageTimes,
    law: std::marker::PhantomData<C>,
}

impl Default for Stepper {
    fn default() -> Self {
        Self::new()
    }
}

impl Stepper {
    /// A stepper with empty scratch, for the law of each cell's material.
    pub fn new() -> Self {
        Self::with_law()
    }

    /// Resultant force on every disk from the contact forces stored now
    /// (normals from the current positions). Used for the unbalanced ratio.
    pub fn resultants(rve: &Rve) -> Vec<[f64; 2]> {
        let mut f = vec![[0.0; 2]; rve.len()];
        for p in rve.pairs.active() {
            let (l, _) = rve.geometry(p);
            let d = (l[0] * l[0] + l[1] * l[1]).sqrt();
            let (nx, ny) = (l[0] / d, l[1] / d);
            let (fx, fy) = kernel::force_on_j(rve.pairs.fn_[p], rve.pairs.fs[p], nx, ny);
            let (i, j) = (rve.pairs.i[p] as usize, rve.pairs.j[p] as usize);
            f[j][0] += fx;
            f[j][1] += fy;
            f[i][0] -= fx;
            f[i][1] -= fy;
        }
        f
    }
}

/// The force pass of [`Stepper`], run with the law its choice picks.
struct ForcePass<'a> {
    block: &'a mut Block,
    body: &'a [Body],
    acc: &'a mut [[f64; 4]],
    pairs: kernel::PairsMut<'a>,
    h: [f64; 4],
    consts: kernel::Consts,
    simd: Simd,
}

impl LawPass<(u64, u64)> for ForcePass<'_> {
    fn run<W: ContactLaw>(self, law: &W) -> (u64, u64) {
        kernel::force_pass(
            law,
            self.block,
            self.body,
            self.acc,
            self.pairs,
            self.h,
            &self.consts,
            self.simd,
        )
    }
}

impl<C: LawChoice> Stepper<C> {
    /// A stepper with empty scratch for the law choice `C`.
    pub fn with_law() -> Self {
        Self {
            body: Vec::new(),
            block: Box::default(),
            simd: Simd::best(),
            acc: Vec::new(),
            acc_zero: false,
            timing: false,
            times: StageTimes::default(),
            law: std::marker::PhantomData,
        }
    }

    /// Use (or not) the SIMD kernels (the best the CPU runs); results are
    /// identical either way.
    pub fn set_simd(&mut self, on: bool) {
        self.simd = if on { Simd::best() } else { Simd::Off };
    }

    /// Use the kernels `simd` (or the best the CPU runs below them);
    /// results are identical whichever run.
    pub fn set_kernels(&mut self, simd: Simd) {
        self.simd = simd.supported();
    }

    /// The kernels in use.
    pub fn kernels(&self) -> Simd {
        self.simd
    }
    /// One DEM step of `rve`.
    pub fn step(&mut self, rve: &mut Rve) {
        self.run(rve, 1);
    }

    /// `n` steps of `rve`. The disks' kinematics live in the packed
    /// `body` array during the run and are written back to `rve.parts` at
    /// its end (and around neighbour-list rebuilds).
    pub fn run(&mut self, rve: &mut Rve, n: u64) {
        if n == 0 {
            return;
        }
        self.pack(rve);
        // The skin test of the next step, when the integration made it.
        let mut next_rebuild = None;
        for _ in 0..n {
            let t0 = self.timing.then(Instant::now);
            let rebuild = next_rebuild.take().unwrap_or_else(|| {
                rve.verlet
                    .needs_rebuild_with(&rve.cell, self.body.iter().map(|b| [b.x, b.y]))
            });
            if rebuild {
                self.unpack(rve);
                rve.verlet
                    .build(&rve.cell, &mut rve.parts, &mut rve.pairs, &rve.material);
                self.pack(rve);
            }
            let t1 = self.timing.then(Instant::now);
            self.force_pass(rve);
            let t2 = self.timing.then(Instant::now);
            next_rebuild = self.integrate(rve);
            rve.steps += 1;
            if let (Some(t0), Some(t1), Some(t2)) = (t0, t1, t2) {
                let t3 = Instant::now();
                self.times.detection += t1 - t0;
                self.times.forces += t2 - t1;
                self.times.integration += t3 - t2;
                self.times.steps += 1;
            }
        }
        self.unpack(rve);
    }

    /// Apply the deformation increment ∇Δu (w.r.t. the current configuration,
    /// rotation included) over n = max(⌊steps_per_strain·max|∇Δu_ij|⌋, 2)
    /// steps with L = ∇Δu/(n dt) held constant; L is zero again afterwards.
    /// Returns n.
    pub fn apply_increment(&mut self, rve: &mut Rve, grad_du: &Matrix2<f64>) -> u64 {
        let n = rve.increment_steps(grad_du);
        self.apply_increment_over(rve, grad_du, n);
        n
    }

    /// Apply ∇Δu over exactly `n` steps (at least 1) with L = ∇Δu/(n dt).
    pub fn apply_increment_over(&mut self, rve: &mut Rve, grad_du: &Matrix2<f64>, n: u64) {
        let n = n.max(1);
        rve.cell.vel_grad = grad_du / (n as f64 * rve.dt);
        self.run(rve, n);
        rve.cell.vel_grad = Matrix2::zeros();
    }

    /// Pack the disks' kinematics for the force pass and integration.
    fn pack(&mut self, rve: &Rve) {
        let p = &rve.parts;
        self.body.clear();
        self.body.extend((0..p.len()).map(|i| Body {
            x: p.pos[i][0],
            y: p.pos[i][1],
            vx: p.vel[i][0],
            vy: p.vel[i][1],
            w: p.ang_vel[i],
            r: p.radius[i],
            inv_m: 1.0 / p.mass[i],
            inv_i: 1.0 / p.inertia[i],
        }));
    }

    /// Write the packed kinematics back to the cell's particle arrays.
    fn unpack(&self, rve: &mut Rve) {
        let p = &mut rve.parts;
        for (i, b) in self.body.iter().enumerate() {
            p.pos[i] = [b.x, b.y];
            p.vel[i] = [b.vx, b.vy];
            p.ang_vel[i] = b.w;
        }
    }

    /// The force pass: updates every listed pair's contact (creating,
    /// updating, breaking, removing) and accumulates forces and torques
    /// (the bonded linear law; see [`crate::kernel`]).
    pub fn forces(&mut self, rve: &mut Rve) {
        self.pack(rve);
        self.force_pass(rve);
    }

    fn force_pass(&mut self, rve: &mut Rve) {
        let n = rve.parts.len();
        if !(self.acc_zero && self.acc.len() == n) {
            self.acc.clear();
            self.acc.resize(n, [0.0; 4]);
        }
        self.acc_zero = false;
        let h = rve.cell.h;
        let lg = rve.cell.vel_grad;
        let pairs = &mut rve.pairs;
        let pass = ForcePass {
            block: &mut self.block,
            body: &self.body,
            acc: &mut self.acc,
            pairs: kernel::PairsMut {
                i: &pairs.i,
                j: &pairs.j,
                k: &pairs.k,
                kn: &pairs.kn,
                kt: &pairs.kt,
                an: &pairs.an,
                at: &pairs.at,
                state: &mut pairs.state,
                fnv: &mut pairs.fn_,
                fsv: &mut pairs.fs,
                bond: &mut pairs.bond,
            },
            h: [h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]],
            consts: kernel::Consts {
                l: [lg[(0, 0)], lg[(0, 1)], lg[(1, 0)], lg[(1, 1)]],
                spin: rve.cell.spin(),
                dt: rve.dt,
            },
            simd: self.simd,
        };
        let (tension, shear) = C::with_law(&rve.material, pass);
        rve.breaks.tension += tension;
        rve.breaks.shear += shear;
    }

    /// Central-difference integration with Cundall's local non-viscous
    /// damping on the fluctuating motion ([`crate::kernel::integrate`]),
    /// then the cell. The AVX2 path also makes the disk part of the next
    /// step's Verlet skin test on the new positions and returns its verdict
    /// (`None`: the caller tests).
    fn integrate(&mut self, rve: &mut Rve) -> Option<bool> {
        let dt = rve.dt;
        let lg = rve.cell.vel_grad;
        let motion = Motion {
            dt,
            alpha: rve.dem.damping,
            l: [lg[(0, 0)], lg[(0, 1)], lg[(1, 0)], lg[(1, 1)]],
            spin: rve.cell.spin(),
        };
        let n = self.body.len();
        #[cfg(target_arch = "x86_64")]
        if self.simd != Simd::Off {
            // The cell first (the disks' update reads L, not H), so that the
            // skin test sees the cell of the next step.
            rve.cell.advance(dt);
            let test = rve.verlet.skin_test(&rve.cell);
            let reference = match test {
                Some(t) if rve.verlet.pos_ref.len() == n => Some((t.f, &rve.verlet.pos_ref[..])),
                _ => None,
            };
            let checked = reference.is_some();
            let max2 = integrate::avx2(
                &mut self.body,
                &mut self.acc,
                &mut rve.parts.rot,
                &motion,
                reference,
            );
            self.acc_zero = self.acc.len() == n;
            return Some(match test {
                Some(t) if checked => max2 >= t.lim2,
                _ => true,
            });
        }
        integrate::portable(&mut self.body, &self.acc, &mut rve.parts.rot, &motion);
        rve.cell.advance(dt);
        None
    }
}
