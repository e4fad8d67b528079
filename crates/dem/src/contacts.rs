//! The persistent pair list: every candidate pair of the broad phase, with the
//! state of the contact it may carry (shear history, bond).
//!
//! Pairs are kept in a canonical form (i < j, image k of j) sorted by
//! [`pair_key`]; the contact state travels with the pair across neighbour
//! rebuilds. One array per field so that the force loop streams through them.

use serde::{Deserialize, Serialize};

/// What a pair currently carries.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PairState {
    /// Not touching: no force, no history.
    Open = 0,
    /// An unbonded (frictional) contact; exists while δ > 0.
    Frictional = 1,
    /// A bonded contact; may carry tension until it breaks.
    Bonded = 2,
}

/// Candidate pairs and their contact state.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Pairs {
    /// First disk (i < j).
    pub i: Vec<u32>,
    /// Second disk.
    pub j: Vec<u32>,
    /// Periodic image of j: branch l = x_j + H k − x_i.
    pub k: Vec<[i32; 2]>,
    /// Normal stiffness k_n = E_c 2 r_i r_j/(r_i + r_j) (N/m), Eq. (1).
    pub kn: Vec<f64>,
    /// Tangential stiffness k_t = ν_c k_n (N/m), Eq. (2).
    pub kt: Vec<f64>,
    /// Contact state.
    pub state: Vec<PairState>,
    /// Normal force F_n = k_n δ (N), compression positive, from the last force pass.
    pub fn_: Vec<f64>,
    /// Shear force on j along t = n turned by +90° (N); rotates with the contact frame.
    pub fs: Vec<f64>,
    /// Tensile bond strength a_n = C_n min(r_i, r_j)² (N), Eq. (3); 0 if never bonded.
    pub an: Vec<f64>,
    /// Shear bond strength a_t = C_t min(r_i, r_j)² (N), Eq. (4).
    pub at: Vec<f64>,
    /// The law's own state of the pair, four values, the last the moment
    /// on j (N m) that the kernel applies (+M on j, −M on i): the parallel
    /// bond's (F_s^c, F̄_n, F̄_s, M̄) (`docs/model.md`, "Parallel bond");
    /// zeros under the bonded linear law.
    pub bond: Vec<[f64; 4]>,
}

/// Sort key of a canonical pair: (i, j, k) packed so that equal pairs compare equal.
#[inline]
pub fn pair_key(i: u32, j: u32, k: [i32; 2]) -> u64 {
    debug_assert!(i < (1 << 24) && j < (1 << 24));
    debug_assert!(k[0].abs() < 128 && k[1].abs() < 128);
    ((i as u64) << 40) | ((j as u64) << 16) | (((k[0] + 128) as u64) << 8) | ((k[1] + 128) as u64)
}

/// The canonical form of a pair: i < j (swapping reverses the image).
#[inline]
pub fn canonical(i: u32, j: u32, k: [i32; 2]) -> (u32, u32, [i32; 2]) {
    if i < j {
        (i, j, k)
    } else {
        (j, i, [-k[0], -k[1]])
    }
}

impl Pairs {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.i.len()
    }

    /// True when the list is empty.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Remove every pair.
    pub fn clear(&mut self) {
        self.i.clear();
        self.j.clear();
        self.k.clear();
        self.kn.clear();
        self.kt.clear();
        self.state.clear();
        self.fn_.clear();
        self.fs.clear();
        self.an.clear();
        self.at.clear();
        self.bond.clear();
    }

    /// Append an open pair with stiffnesses `kn`, `kt`.
    pub fn push_open(&mut self, i: u32, j: u32, k: [i32; 2], kn: f64, kt: f64) {
        self.i.push(i);
        self.j.push(j);
        self.k.push(k);
        self.kn.push(kn);
        self.kt.push(kt);
        self.state.push(PairState::Open);
        self.fn_.push(0.0);
        self.fs.push(0.0);
        self.an.push(0.0);
        self.at.push(0.0);
        self.bond.push([0.0; 4]);
    }

    /// Insert an open pair at position `at` (the caller keeps the key order).
    pub fn insert_open(&mut self, at: usize, i: u32, j: u32, k: [i32; 2], kn: f64, kt: f64) {
        self.i.insert(at, i);
        self.j.insert(at, j);
        self.k.insert(at, k);
        self.kn.insert(at, kn);
        self.kt.insert(at, kt);
        self.state.insert(at, PairState::Open);
        self.fn_.insert(at, 0.0);
        self.fs.insert(at, 0.0);
        self.an.insert(at, 0.0);
        self.at.insert(at, 0.0);
        self.bond.insert(at, [0.0; 4]);
    }

    /// Key of pair `p`.
    pub fn key(&self, p: usize) -> u64 {
        pair_key(self.i[p], self.j[p], self.k[p])
    }

    /// Index of the pair (i, j, k) in any orientation, by binary search
    /// (the list is sorted by key).
    pub fn find(&self, i: u32, j: u32, k: [i32; 2]) -> Option<usize> {
        let (a, b, kk) = canonical(i, j, k);
        let key = pair_key(a, b, kk);
        let (mut lo, mut hi) = (0usize, self.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            let km = self.key(mid);
            if km == key {
                return Some(mid);
            }
            if km < key { lo = mid + 1 } else { hi = mid }
        }
        None
    }

    /// Copy the contact state (not the identity or stiffness) of `src[q]` into pair `p`.
    pub fn copy_state_from(&mut self, p: usize, src: &Pairs, q: usize) {
        self.state[p] = src.state[q];
        self.fn_[p] = src.fn_[q];
        self.fs[p] = src.fs[q];
        self.an[p] = src.an[q];
        self.at[p] = src.at[q];
        self.bond[p] = src.bond[q];
    }

    /// Pairs that currently carry a contact (frictional or bonded).
    pub fn active(&self) -> impl Iterator<Item = usize> + '_ {
        self.state
            .iter()
            .enumerate()
            .filter(|(_, s)| **s != PairState::Open)
            .map(|(p, _)| p)
    }

    /// Number of pairs in state `s`.
    pub fn count(&self, s: PairState) -> usize {
        self.state.iter().filter(|x| **x == s).count()
    }
}

/// Counts of broken bonds by mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BondBreaks {
    /// Bonds broken in tension (−F_n > a_n).
    pub tension: u64,
    /// Bonds broken in shear (|F_t| > a_t + F_n tan φ).
    pub shear: u64,
}

impl BondBreaks {
    /// Total of both modes.
    pub fn total(&self) -> u64 {
        self.tension + self.shear
    }
}

impl std::ops::Sub for BondBreaks {
    type Output = BondBreaks;
    fn sub(self, o: BondBreaks) -> BondBreaks {
        BondBreaks {
            tension: self.tension - o.tension,
            shear: self.shear - o.shear,
        }
    }
}
