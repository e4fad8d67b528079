//! Broad phase: a Verlet pair list with a skin, built from a cell list in
//! reduced coordinates so that it is correct in sheared cells and across
//! periodic images. Cost O(N) per build; builds are rare (see
//! [`Verlet::needs_rebuild`]).

use crate::cell::PeriodicCell;
use crate::contacts::{PairState, Pairs, canonical, pair_key};
use crate::laws::pair_stiffness;
use crate::material::Material;
use crate::particles::Particles;
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// Most neighbour bins along one axis of the cell.
pub const MAX_BINS_PER_AXIS: usize = 2048;

/// The working arrays of [`Verlet::build`], kept per thread between builds.
#[derive(Default)]
struct BuildScratch {
    wrap: Vec<[i32; 2]>,
    s: Vec<[f64; 2]>,
    old: Vec<(u64, usize, u32, u32, [i32; 2])>,
    start: Vec<usize>,
    fill: Vec<usize>,
    members: Vec<u32>,
    cand: Vec<(u64, u32, u32, [i32; 2])>,
    /// The pair arrays before the build (swapped in and out).
    prev: Pairs,
}

thread_local! {
    static BUILD_SCRATCH: RefCell<BuildScratch> = RefCell::default();
}

/// Verlet-list bookkeeping: where the disks and the cell were at the last build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verlet {
    /// Skin added to r_i + r_j for a pair to enter the list (m).
    pub skin: f64,
    /// Positions at the last build (after wrapping).
    pub pos_ref: Vec<[f64; 2]>,
    /// H⁻¹ at the last build.
    pub h_ref_inv: Matrix2<f64>,
    /// The largest r_i + r_j + skin of any pair (m).
    pub max_cut: f64,
    /// Number of builds so far.
    pub builds: u64,
}

/// The disk test of the skin criterion (see [`Verlet::skin_test`]).
#[derive(Debug, Clone, Copy)]
pub struct SkinTest {
    /// F = H H_ref⁻¹, row-major.
    pub f: [f64; 4],
    /// Squared limit on the non-affine displacement of any disk (m²).
    pub lim2: f64,
}

impl Verlet {
    /// A list that must be built before use.
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            pos_ref: Vec::new(),
            h_ref_inv: Matrix2::identity(),
            max_cut: 0.0,
            builds: 0,
        }
    }

    /// True when some pair may have come within r_i + r_j of touching since
    /// the last build. With F = H H_ref⁻¹ the affine map since the build and
    /// d_i = x_i − F x_i,ref the non-affine displacement, every branch changed
    /// by at most 2 max|d| + ‖F − I‖ max|l|; the list is safe while that stays
    /// below the skin.
    pub fn needs_rebuild(&self, cell: &PeriodicCell, pos: &[[f64; 2]]) -> bool {
        self.pos_ref.len() != pos.len() || self.needs_rebuild_with(cell, pos.iter().copied())
    }

    /// [`Verlet::needs_rebuild`] over positions given by an iterator (in
    /// disk order, as many as at the last build).
    pub fn needs_rebuild_with(
        &self,
        cell: &PeriodicCell,
        pos: impl Iterator<Item = [f64; 2]>,
    ) -> bool {
        let Some(t) = self.skin_test(cell) else {
            return true;
        };
        let [f00, f01, f10, f11] = t.f;
        let mut max2 = 0.0f64;
        let mut count = 0usize;
        for (x, x0) in pos.zip(&self.pos_ref) {
            let dx = x[0] - (f00 * x0[0] + f01 * x0[1]);
            let dy = x[1] - (f10 * x0[0] + f11 * x0[1]);
            max2 = max2.max(dx * dx + dy * dy);
            count += 1;
        }
        count != self.pos_ref.len() || max2 >= t.lim2
    }

    /// The per-disk part of [`Verlet::needs_rebuild`] for the cell `cell`:
    /// the list must be rebuilt when some disk has max|x − F x_ref|² ≥ `lim2`
    /// (F = H H_ref⁻¹). `None` when it must be rebuilt whatever the disks do.
    pub fn skin_test(&self, cell: &PeriodicCell) -> Option<SkinTest> {
        if self.pos_ref.is_empty() {
            return None;
        }
        let f = cell.h * self.h_ref_inv;
        let g = f - Matrix2::identity();
        let affine = g.norm() * self.max_cut;
        let budget = self.skin - affine;
        if budget <= 0.0 {
            return None;
        }
        Some(SkinTest {
            f: [f[(0, 0)], f[(0, 1)], f[(1, 0)], f[(1, 1)]],
            lim2: (0.5 * budget) * (0.5 * budget),
        })
    }

    /// Wrap disks into the cell, rebuild the candidate list and carry the
    /// state of every existing contact over (a bonded pair stretched beyond
    /// the cut-off stays listed).
    ///
    /// The working arrays (and the previous pair arrays) live in a
    /// per-thread scratch, so that a build allocates nothing once the
    /// thread has built a list as large; the result does not depend on it.
    pub fn build(
        &mut self,
        cell: &PeriodicCell,
        parts: &mut Particles,
        pairs: &mut Pairs,
        material: &Material,
    ) {
        BUILD_SCRATCH.with_borrow_mut(|sc| self.build_in(sc, cell, parts, pairs, material));
    }

    fn build_in(
        &mut self,
        sc: &mut BuildScratch,
        cell: &PeriodicCell,
        parts: &mut Particles,
        pairs: &mut Pairs,
        material: &Material,
    ) {
        let n = parts.len();
        let hinv = cell.h_inv();
        let BuildScratch {
            wrap,
            s,
            old,
            start,
            fill,
            members,
            cand,
            prev,
        } = sc;
        // 1. Wrap into [0,1)² in reduced coordinates, fixing the images of existing pairs.
        wrap.clear();
        wrap.resize(n, [0i32; 2]);
        s.clear();
        s.resize(n, [0.0f64; 2]);
        for i in 0..n {
            let x = Vector2::new(parts.pos[i][0], parts.pos[i][1]);
            let mut si = hinv * x;
            let m = [si[0].floor() as i32, si[1].floor() as i32];
            if m != [0, 0] {
                let xs = x - cell.shift(m);
                parts.pos[i] = [xs[0], xs[1]];
                si = hinv * xs;
                wrap[i] = m;
            }
            s[i] = [si[0].clamp(0.0, 1.0 - 1e-15), si[1].clamp(0.0, 1.0 - 1e-15)];
        }
        // Existing contacts, re-imaged and re-keyed.
        old.clear();
        for p in pairs.active() {
            let (i, j) = (pairs.i[p], pairs.j[p]);
            let (mi, mj) = (wrap[i as usize], wrap[j as usize]);
            let k = [pairs.k[p][0] - mi[0] + mj[0], pairs.k[p][1] - mi[1] + mj[1]];
            old.push((pair_key(i, j, k), p, i, j, k));
        }
        old.sort_unstable_by_key(|o| o.0);

        // 2. Bins in reduced coordinates, at least one cut-off tall in real space.
        let rmax = parts.radius.iter().cloned().fold(0.0, f64::max);
        let cut = 2.0 * rmax + self.skin;
        let heights = cell.perpendicular_heights();
        // At most MAX_BINS_PER_AXIS per axis (wider bins than the cut-off
        // stay correct), so that a cell grown huge cannot exhaust memory.
        let nb = [
            ((heights[0] / cut).floor() as usize).clamp(1, MAX_BINS_PER_AXIS),
            ((heights[1] / cut).floor() as usize).clamp(1, MAX_BINS_PER_AXIS),
        ];
        let nbins = nb[0] * nb[1];
        let bin_of = |si: [f64; 2]| -> (usize, usize) {
            (
                ((si[0] * nb[0] as f64) as usize).min(nb[0] - 1),
                ((si[1] * nb[1] as f64) as usize).min(nb[1] - 1),
            )
        };
        start.clear();
        start.resize(nbins + 1, 0usize);
        for si in s.iter() {
            let (bx, by) = bin_of(*si);
            start[by * nb[0] + bx + 1] += 1;
        }
        for b in 0..nbins {
            start[b + 1] += start[b];
        }
        fill.clone_from(start);
        members.clear();
        members.resize(n, 0u32);
        for (i, si) in s.iter().enumerate() {
            let (bx, by) = bin_of(*si);
            let b = by * nb[0] + bx;
            members[fill[b]] = i as u32;
            fill[b] += 1;
        }

        // 3. Candidate pairs within r_i + r_j + skin, canonical, as keys.
        cand.clear();
        cand.reserve(4 * n);
        for (i, si) in s.iter().enumerate() {
            let (bx, by) = bin_of(*si);
            let xi = parts.pos[i];
            let ri = parts.radius[i];
            for oy in -1i64..=1 {
                for ox in -1i64..=1 {
                    // The neighbour bin and its image: g ∈ [−1, nb], so the
                    // Euclidean quotient is −1, 0 or 1 (no integer division).
                    let wrap_bin = |g: i64, nb: usize| -> (i32, usize) {
                        if g < 0 {
                            (-1, (g + nb as i64) as usize)
                        } else if g >= nb as i64 {
                            (1, (g - nb as i64) as usize)
                        } else {
                            (0, g as usize)
                        }
                    };
                    let (kx, gx) = wrap_bin(bx as i64 + ox, nb[0]);
                    let (ky, gy) = wrap_bin(by as i64 + oy, nb[1]);
                    let b = gy * nb[0] + gx;
                    let k = [kx, ky];
                    let sh = cell.shift(k);
                    for &j in &members[start[b]..start[b + 1]] {
                        let ju = j as usize;
                        if ju <= i {
                            continue;
                        }
                        let lx = parts.pos[ju][0] + sh[0] - xi[0];
                        let ly = parts.pos[ju][1] + sh[1] - xi[1];
                        let c = ri + parts.radius[ju] + self.skin;
                        if lx * lx + ly * ly < c * c {
                            let (a, bb, kk) = canonical(i as u32, j, k);
                            cand.push((pair_key(a, bb, kk), a, bb, kk));
                        }
                    }
                }
            }
        }
        cand.sort_unstable_by_key(|c| c.0);
        cand.dedup_by_key(|c| c.0);

        // 4. Merge candidates with the existing contacts.
        std::mem::swap(pairs, prev);
        pairs.clear();
        let prev = &*prev;
        let stiffness_of = |a: u32, b: u32| {
            pair_stiffness(material, parts.radius[a as usize], parts.radius[b as usize])
        };
        let (mut ci, mut oi) = (0usize, 0usize);
        let mut max_cut = 0.0f64;
        while ci < cand.len() || oi < old.len() {
            let take_old = oi < old.len() && (ci >= cand.len() || old[oi].0 <= cand[ci].0);
            let (a, b, k) = if take_old {
                (old[oi].2, old[oi].3, old[oi].4)
            } else {
                (cand[ci].1, cand[ci].2, cand[ci].3)
            };
            let (kn, kt) = stiffness_of(a, b);
            pairs.push_open(a, b, k, kn, kt);
            max_cut = max_cut.max(parts.radius[a as usize] + parts.radius[b as usize] + self.skin);
            let p = pairs.len() - 1;
            if take_old {
                pairs.copy_state_from(p, prev, old[oi].1);
                if ci < cand.len() && cand[ci].0 == old[oi].0 {
                    ci += 1;
                }
                oi += 1;
            } else {
                ci += 1;
            }
        }
        // A bonded pair stretched beyond the cut-off widens the affine budget.
        for p in pairs.active() {
            if pairs.state[p] != PairState::Open {
                let sh = cell.shift(pairs.k[p]);
                let (i, j) = (pairs.i[p] as usize, pairs.j[p] as usize);
                let l = ((parts.pos[j][0] + sh[0] - parts.pos[i][0]).powi(2)
                    + (parts.pos[j][1] + sh[1] - parts.pos[i][1]).powi(2))
                .sqrt();
                max_cut = max_cut.max(l + self.skin);
            }
        }
        self.pos_ref.clear();
        self.pos_ref.extend_from_slice(&parts.pos);
        self.h_ref_inv = cell.h_inv();
        self.max_cut = max_cut;
        self.builds += 1;
    }
}
