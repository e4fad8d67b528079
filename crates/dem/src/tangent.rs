//! Cell tangents: the stiffness of the cell's contact network, affine or
//! relaxed (`docs/model.md`, "Cell tangents").
//!
//! Both relate the tension-positive stress rate to the displacement-gradient
//! rate, dσ_ij = D\[(2i+j, 2k+l)\] dG_kl (4×4, a = 2i + j), and both leave out
//! the geometric (σ-dependent) term (see [`crate::homogenize::geometric_term`]
//! for why).
//!
//! - **Affine** ([`crate::homogenize::tangent`]): every disk follows the
//!   mean deformation, every force-carrying contact counts at k_n and k_t.
//!   An upper bound.
//! - **Relaxed** ([`RelaxedTangent`]): the quasi-static stiffness of the
//!   contact network with the disks' fluctuation dofs (x, y, θ per disk)
//!   condensed out, D = (K_aa − K_af K_ff⁻¹ K_fa)/V. Per contact the relative
//!   displacement of j's contact point with respect to i's is
//!   Δ = E l + ũ_j − ũ_i − (a_i θ_i + a_j θ_j) t, a = r − δ/2 the lever arms
//!   (they sum to |l|, so a rigid rotation of the cell with the disks turning
//!   with it moves no contact), and the force on j changes by −K_c Δ with
//!   K_c chosen by the contact's state at the end of the trial increment:
//!   - bonded, or frictional and sticking (|F_s| < F_n tan φ): k_n n⊗n + k_t t⊗t;
//!   - frictional and sliding (|F_s| = F_n tan φ): k_n n⊗n plus either nothing
//!     tangentially ([`SlidingRule::Free`], symmetric) or the consistent
//!     slider ±tan φ k_n t⊗n, which keeps the force on the Coulomb line
//!     ([`SlidingRule::Coulomb`], unsymmetric);
//!   - open: nothing.
//!
//!   The cell's rigid translation is fixed by a spring to ground on the disk
//!   with most contacts (exact: a uniform fluctuation loads no contact), and
//!   every fluctuation dof has a spring of [`REGULARISATION`]·k̄ to ground so
//!   that rattlers and floating clusters leave K_ff non-singular; it changes
//!   D by O(REGULARISATION/λ_min(K_ff)/k̄), measured < 1e-6 relative on the
//!   reference cell. Symmetric rules factorise by sparse Cholesky, the
//!   Coulomb slider by sparse LU (faer). The symbolic analysis is kept while
//!   the cell's pair list is unchanged; the numeric workspace is reused, so
//!   after the first call on a cell nothing is allocated unless its pair list
//!   has changed.

use crate::contacts::PairState;
use crate::homogenize::volume;
use crate::rve::Rve;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};

use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use nalgebra::{Matrix3, Matrix4};

/// Spring to ground on every fluctuation dof, as a fraction of the mean
/// contact stiffness k̄ (k̄ r̄² for rotations).
pub const REGULARISATION: f64 = 1e-9;

/// Relative margin of the Coulomb test: a frictional contact with
/// |F_s| ≥ (1 − SLIDING_MARGIN) F_n tan φ is sliding (the law clamps it to
/// the limit exactly; the margin only absorbs round-off).
pub const SLIDING_MARGIN: f64 = 1e-9;

/// Tangential stiffness of a sliding contact in the relaxed tangent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum SlidingRule {
    /// No tangential stiffness (symmetric: Cholesky).
    #[default]
    Free,
    /// The consistent slider dF_s = ±tan φ dF_n (unsymmetric: LU).
    Coulomb,
}

/// How a contact enters the relaxed tangent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactStiffness {
    /// Carries nothing.
    None,
    /// k_n n⊗n + k_t t⊗t.
    Stick { kn: f64, kt: f64 },
    /// k_n n⊗n + s tan φ k_n t⊗n (s = sign F_s; 0 for the free rule).
    Slide { kn: f64, slope: f64 },
}

/// The stiffness rule of pair `p` of `rve` at its current state.
pub fn contact_stiffness(rve: &Rve, p: usize, rule: SlidingRule) -> ContactStiffness {
    let pr = &rve.pairs;
    let (kn, kt) = (pr.kn[p], pr.kt[p]);
    match pr.state[p] {
        PairState::Open => ContactStiffness::None,
        PairState::Bonded => {
            let (kn, kt, _) = crate::laws::tangent_stiffness(rve, p);
            ContactStiffness::Stick { kn, kt }
        }
        PairState::Frictional => {
            let tan_phi = rve.material.tan_phi();
            let (f_n, f_s) = (pr.fn_[p], pr.fs[p]);
            let limit = f_n * tan_phi;
            if f_s.abs() >= (1.0 - SLIDING_MARGIN) * limit {
                let slope = match rule {
                    SlidingRule::Free => 0.0,
                    // F_s = s F_n tan φ on the line: dF_s = s tan φ dF_n.
                    SlidingRule::Coulomb => f_s.signum() * tan_phi,
                };
                ContactStiffness::Slide { kn, slope }
            } else {
                ContactStiffness::Stick { kn, kt }
            }
        }
    }
}

/// The stiffness rule of every contact of `rve` as the relaxed tangent
/// takes it, written to `key` (cleared first): the disk count, then per
/// active pair that carries stiffness its disks and the exact k_n, k_t or
/// slope it enters with, these triples in ascending order. Two states of
/// one cell with equal keys have the same K_ff up to the contact geometry
/// (branch vectors and normals), which a hold barely moves;
/// [`stiffness_change`] measures how far two keys differ.
pub fn stiffness_key(rve: &Rve, rule: SlidingRule, key: &mut Vec<u64>) {
    key.clear();
    key.push(rve.len() as u64);
    for p in rve.pairs.active() {
        let ij = (u64::from(rve.pairs.i[p]) << 32) | u64::from(rve.pairs.j[p]);
        let (a, b) = match contact_stiffness(rve, p, rule) {
            // Carries nothing, and K_ff holds nothing of it.
            ContactStiffness::None => continue,
            ContactStiffness::Stick { kn, kt } => (kn.to_bits(), kt.to_bits()),
            // The sign bit of a slope of 0 is set apart from a stick's k_t.
            ContactStiffness::Slide { kn, slope } => (kn.to_bits(), !slope.to_bits()),
        };
        key.extend_from_slice(&[ij, a, b]);
    }
    let (triples, _) = key[1..].as_chunks_mut::<3>();
    triples.sort_unstable();
}

/// The share of contacts whose stiffness differs between two keys of
/// [`stiffness_key`]: |A △ B| / (|A| + |B|) over their (pair, stiffness)
/// triples, so a contact that changed its rule counts 1/N, one that closed
/// or opened 1/(2N). 0 for equal keys, 1 for keys of different disk counts
/// (or no contacts in either).
pub fn stiffness_change(a: &[u64], b: &[u64]) -> f64 {
    if a.first() != b.first() || a.is_empty() {
        return 1.0;
    }
    let (ta, _) = a[1..].as_chunks::<3>();
    let (tb, _) = b[1..].as_chunks::<3>();
    if ta.is_empty() && tb.is_empty() {
        return 0.0;
    }
    let (mut x, mut y, mut common) = (0, 0, 0usize);
    while x < ta.len() && y < tb.len() {
        match ta[x].cmp(&tb[y]) {
            std::cmp::Ordering::Less => x += 1,
            std::cmp::Ordering::Greater => y += 1,
            std::cmp::Ordering::Equal => {
                common += 1;
                x += 1;
                y += 1;
            }
        }
    }
    let total = ta.len() + tb.len();
    (total - 2 * common) as f64 / total as f64
}

impl ContactStiffness {
    /// K_c in the global frame (row-major 2×2) for normal n (t = n turned +90°):
    /// −dF = K_c Δ.
    fn matrix(self, n: [f64; 2]) -> [[f64; 2]; 2] {
        let t = [-n[1], n[0]];
        let mut k = [[0.0; 2]; 2];
        let mut add = |c: f64, a: [f64; 2], b: [f64; 2]| {
            for r in 0..2 {
                for s in 0..2 {
                    k[r][s] += c * a[r] * b[s];
                }
            }
        };
        match self {
            ContactStiffness::None => {}
            ContactStiffness::Stick { kn, kt } => {
                add(kn, n, n);
                add(kt, t, t);
            }
            ContactStiffness::Slide { kn, slope } => {
                add(kn, n, n);
                // dF_s = slope dF_n = −slope k_n Δ_n: the t row gains slope k_n n.
                if slope != 0.0 {
                    add(slope * kn, t, n);
                }
            }
        }
        k
    }
}

/// Failure of the relaxed tangent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TangentError {
    /// The factorisation failed (a singular or indefinite network).
    #[error("relaxed tangent: {0}")]
    Factorisation(String),
}

/// Sparsity of K_ff for one set of disk pairs: 3 dofs per disk, a 3×3
/// block per pair (the active pairs it was made for; open pairs are left
/// out: they would only add fill-in).
///
/// For the symmetric rules (Cholesky) the disks are renumbered once, by an
/// approximate-minimum-degree order of the disk graph (n nodes, where the
/// dof graph has 3n and 9× the entries), and only the lower triangle is
/// stored, in that numbering: the factorisation then needs no ordering of
/// its own and no permutation of the values at each numeric call. The LU of
/// the Coulomb slider keeps the full pattern in the disks' own numbering and
/// faer's ordering.
///
/// A pattern serves any state whose force-carrying contacts it holds: a
/// pair it holds that carries nothing now is a block of zeros (exact: the
/// factorisation only sees more explicit zeros). See [`TangentCache`] for
/// when it is grown and when it must match the cell exactly.
#[derive(Debug)]
struct Pattern {
    /// The pairs it was made for (disk indices), in the order given.
    key_i: Vec<u32>,
    key_j: Vec<u32>,
    n_disks: usize,
    symbolic: SymbolicSparseColMat<usize>,
    /// Per disk: its position in the factorised numbering (dofs 3·slot + r).
    slot: Vec<u32>,
    /// Lower triangle only (Cholesky), or the full pattern (LU).
    lower: bool,
    /// Per disk d, `nbr_slot[nbr_start[d]..nbr_start[d + 1]]`: the slots of
    /// the disks whose blocks sit in d's columns, ascending (the later ones
    /// only in the lower layout; all of them, d included, in the full one).
    /// A block's rank is its position there.
    nbr_start: Vec<u32>,
    nbr_slot: Vec<u32>,
    factor: Factor,
    /// Workspace of one numeric factorisation and a 3-column solve.
    req: faer::dyn_stack::StackReq,
}

/// A contact block that the lower layout does not store (its transpose is).
const UPPER: u32 = u32::MAX;

#[derive(Debug)]
enum Factor {
    Llt(SymbolicCholesky<usize>),
    Lu(SymbolicLu<usize>),
}

impl Pattern {
    /// Whether it was made for exactly the active pairs of `rve`, in their
    /// order (what a pattern made afresh for `rve` would be).
    fn is_exact_for(&self, rve: &Rve, symmetric: bool) -> bool {
        let pr = &rve.pairs;
        self.serves_shape(rve, symmetric)
            && pr.active().count() == self.key_i.len()
            && pr
                .active()
                .zip(self.key_i.iter().zip(&self.key_j))
                .all(|(p, (&i, &j))| pr.i[p] == i && pr.j[p] == j)
    }

    /// The same disks and the same factorisation kind.
    fn serves_shape(&self, rve: &Rve, symmetric: bool) -> bool {
        self.n_disks == rve.len() && matches!(self.factor, Factor::Llt(_)) == symmetric
    }

    /// A pattern for the pairs `(key_i[k], key_j[k])` of an `n`-disk cell.
    fn new(
        n: usize,
        key_i: Vec<u32>,
        key_j: Vec<u32>,
        symmetric: bool,
    ) -> Result<Self, TangentError> {
        // The disk graph, each list sorted and holding the disk itself.
        let mut lists: Vec<Vec<u32>> = (0..n as u32).map(|d| vec![d]).collect();
        for (&i, &j) in key_i.iter().zip(&key_j) {
            lists[i as usize].push(j);
            lists[j as usize].push(i);
        }
        for l in &mut lists {
            l.sort_unstable();
            l.dedup();
        }
        let slot: Vec<u32> = if symmetric {
            disk_order(&lists)?
        } else {
            (0..n as u32).collect()
        };
        // Per disk, the slots of the neighbours whose blocks sit in its
        // columns, ascending: all of them with the disk itself (full), or
        // the later ones only (lower).
        let mut nbr_start = Vec::with_capacity(n + 1);
        let mut nbr_slot = Vec::new();
        nbr_start.push(0u32);
        for (d, l) in lists.iter().enumerate() {
            let from = nbr_slot.len();
            nbr_slot.extend(
                l.iter()
                    .map(|&b| slot[b as usize])
                    .filter(|&s| !symmetric || s > slot[d]),
            );
            nbr_slot[from..].sort_unstable();
            nbr_start.push(nbr_slot.len() as u32);
        }
        let mut by_slot = vec![0usize; n];
        for (d, &s) in slot.iter().enumerate() {
            by_slot[s as usize] = d;
        }
        let mut col_ptr = Vec::with_capacity(3 * n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for &d in &by_slot {
            let cols = &nbr_slot[nbr_start[d] as usize..nbr_start[d + 1] as usize];
            for c in 0..3 {
                if symmetric {
                    let s = 3 * slot[d] as usize;
                    row_idx.extend((c..3).map(|r| s + r));
                }
                for &b in cols {
                    let s = 3 * b as usize;
                    row_idx.extend((0..3).map(|r| s + r));
                }
                col_ptr.push(row_idx.len());
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(3 * n, 3 * n, col_ptr, None, row_idx);
        let (factor, req) = if symmetric {
            let sym = factorize_symbolic_cholesky(
                // Without an ordering faer reads the pattern as the
                // upper triangle: hand it the transpose of the lower one.
                transpose(&symbolic).as_ref(),
                Side::Upper,
                SymmetricOrdering::Identity,
                CholeskySymbolicParams {
                    // Measured (callgrind, reference cell): 5.9 M
                    // instructions per numeric factorisation supernodal,
                    // 11 M simplicial (faer's automatic choice here).
                    supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                    ..Default::default()
                },
            )
            .map_err(|e| TangentError::Factorisation(format!("symbolic Cholesky: {e:?}")))?;
            let req = sym
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
                .or(sym.solve_in_place_scratch::<f64>(3, Par::Seq));
            (Factor::Llt(sym), req)
        } else {
            let sym = factorize_symbolic_lu(symbolic.as_ref(), Default::default())
                .map_err(|e| TangentError::Factorisation(format!("symbolic LU: {e:?}")))?;
            let req = sym
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default())
                .or(sym.solve_in_place_scratch::<f64>(3, Par::Seq));
            (Factor::Lu(sym), req)
        };
        Ok(Self {
            key_i,
            key_j,
            n_disks: n,
            symbolic,
            slot,
            lower: symmetric,
            nbr_start,
            nbr_slot,
            factor,
            req,
        })
    }

    /// The first dof of disk d in the factorised numbering.
    #[inline]
    fn dof(&self, d: usize) -> usize {
        3 * self.slot[d] as usize
    }

    /// Rank of row disk `rd`'s block in column disk `cd`'s columns:
    /// [`UPPER`] where the lower layout stores the transposed block, None
    /// where the pattern lacks the pair.
    #[inline]
    fn rank(&self, cd: usize, rd: usize) -> Option<u32> {
        let s = self.slot[rd];
        if self.lower && s < self.slot[cd] {
            return Some(UPPER);
        }
        let cols = &self.nbr_slot[self.nbr_start[cd] as usize..self.nbr_start[cd + 1] as usize];
        cols.binary_search(&s).ok().map(|k| k as u32)
    }

    /// Where a contact block sits (row disk `rd`, column disk `cd`, `rank`
    /// of rd in cd's columns, ignored when rd = cd): per column c the index
    /// of its row 0, so that entry (r, c) is at `start[c] + r`, and whether
    /// only the rows r ≥ c are stored (a disk's own block, lower layout).
    /// None where the lower layout stores the transposed block instead.
    #[inline]
    fn block(&self, rd: usize, cd: usize, rank: u32) -> Option<([usize; 3], bool)> {
        let cp = self.symbolic.col_ptr();
        let d0 = self.dof(cd);
        if rd == cd {
            Some(if self.lower {
                // Column c holds rows c..3 of the block first.
                ([cp[d0], cp[d0 + 1] - 1, cp[d0 + 2] - 2], true)
            } else {
                let o = 3 * self.rank(cd, cd).expect("a disk's own block is stored") as usize;
                ([cp[d0] + o, cp[d0 + 1] + o, cp[d0 + 2] + o], false)
            })
        } else if rank == UPPER {
            None
        } else {
            let o = 3 * rank as usize;
            Some(if self.lower {
                (
                    [cp[d0] + 3 + o, cp[d0 + 1] + 2 + o, cp[d0 + 2] + 1 + o],
                    false,
                )
            } else {
                ([cp[d0] + o, cp[d0 + 1] + o, cp[d0 + 2] + o], false)
            })
        }
    }
}

/// The transposed pattern (same size, rows sorted within each column).
fn transpose(a: &SymbolicSparseColMat<usize>) -> SymbolicSparseColMat<usize> {
    let n = a.ncols();
    let mut counts = vec![0usize; a.nrows() + 1];
    for &r in a.row_idx() {
        counts[r + 1] += 1;
    }
    for k in 0..a.nrows() {
        counts[k + 1] += counts[k];
    }
    let col_ptr = counts.clone();
    let mut row_idx = vec![0usize; a.row_idx().len()];
    for j in 0..n {
        for r in a.row_idx_of_col(j) {
            row_idx[counts[r]] = j;
            counts[r] += 1;
        }
    }
    SymbolicSparseColMat::new_checked(n, a.nrows(), col_ptr, None, row_idx)
}

/// An approximate-minimum-degree order of the disk graph (`lists`: each
/// disk's sorted neighbours, itself included): per disk, its position.
fn disk_order(lists: &[Vec<u32>]) -> Result<Vec<u32>, TangentError> {
    let n = lists.len();
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0usize);
    for l in lists {
        row_idx.extend(l.iter().map(|&b| b as usize));
        col_ptr.push(row_idx.len());
    }
    let nnz = row_idx.len();
    let graph = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(n, nnz))
        .map_err(|_| TangentError::Factorisation("out of memory for the disk ordering".into()))?;
    amd::order(
        &mut fwd,
        &mut inv,
        graph.as_ref(),
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| TangentError::Factorisation(format!("disk ordering: {e:?}")))?;
    Ok(inv.iter().map(|&s| s as u32).collect())
}

/// Cached symbolic analysis of one cell's K_ff (keep one per cell).
///
/// The pattern is reused while it holds every force-carrying contact of the
/// cell: contacts that open leave zero blocks behind, and a contact that
/// closes grows the pattern to the union of the two (remade from the cell's
/// active pairs alone once it holds more than [`PATTERN_SLACK`] times as
/// many). A pattern's ordering, and so the last bits of D, depend on the
/// pairs it was made for; [`TangentCache::start_afresh`] makes the next
/// tangent use a pattern made for exactly the cell's active pairs, so that
/// from there on the bits depend on the cell's states alone (the
/// multiscale material calls it at the start of every sub-step, where a
/// resumed run starts with an empty cache).
#[derive(Debug, Default)]
pub struct TangentCache {
    pattern: Option<Pattern>,
    /// The pattern may hold pairs beyond the cell's active ones.
    grow: bool,
    built: u64,
    computed: u64,
}

/// A grown pattern is remade from the cell's active pairs alone once it
/// holds more than this many times as many pairs (each stale pair is a
/// zero block that only costs fill-in).
pub const PATTERN_SLACK: f64 = 1.25;

impl TangentCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The next tangent takes a pattern made for exactly the cell's active
    /// pairs (the one held, if it is that, or a new one).
    pub fn start_afresh(&mut self) {
        self.grow = false;
    }

    /// Patterns (symbolic analyses) made so far.
    pub fn patterns_built(&self) -> u64 {
        self.built
    }

    /// Tangents computed with this cache so far (factorisations tried).
    pub fn tangents_computed(&self) -> u64 {
        self.computed
    }
}

/// A force-carrying contact placed in the pattern: its pair, stiffness
/// rule, and the ranks of its two off-diagonal blocks ([`Pattern::rank`]:
/// j's in i's columns, i's in j's).
#[derive(Clone, Copy, Debug)]
struct Placed {
    p: usize,
    stiffness: ContactStiffness,
    rank_ij: u32,
    rank_ji: u32,
}

/// Places every force-carrying contact of `rve` in `pat` (into `placed`,
/// cleared first); false at the first one it lacks.
fn place(rve: &Rve, rule: SlidingRule, pat: &Pattern, placed: &mut Vec<Placed>) -> bool {
    placed.clear();
    for p in rve.pairs.active() {
        let stiffness = contact_stiffness(rve, p, rule);
        if stiffness == ContactStiffness::None {
            continue;
        }
        let (i, j) = (rve.pairs.i[p] as usize, rve.pairs.j[p] as usize);
        let (Some(rank_ij), Some(rank_ji)) = (pat.rank(i, j), pat.rank(j, i)) else {
            return false;
        };
        placed.push(Placed {
            p,
            stiffness,
            rank_ij,
            rank_ji,
        });
    }
    true
}

/// The pattern for `rve`: the cache's, where it serves, else a new one
/// (the union with the old one where the cache may grow).
fn pattern_for<'c>(
    rve: &Rve,
    rule: SlidingRule,
    symmetric: bool,
    cache: &'c mut TangentCache,
    placed: &mut Vec<Placed>,
) -> Result<&'c Pattern, TangentError> {
    let old = cache
        .pattern
        .take()
        .filter(|p| p.serves_shape(rve, symmetric));
    let serves = old.as_ref().is_some_and(|p| {
        (cache.grow || p.is_exact_for(rve, symmetric)) && place(rve, rule, p, placed)
    });
    let pat = if serves {
        old.expect("it serves")
    } else {
        let pr = &rve.pairs;
        let active = pr.active().count();
        let (mut key_i, mut key_j): (Vec<u32>, Vec<u32>) = match old {
            Some(o) if cache.grow && (o.key_i.len() as f64) <= PATTERN_SLACK * active as f64 => {
                let missing: Vec<usize> = pr
                    .active()
                    .filter(|&p| {
                        let (i, j) = (pr.i[p] as usize, pr.j[p] as usize);
                        o.rank(i, j).is_none() || o.rank(j, i).is_none()
                    })
                    .collect();
                let (mut ki, mut kj) = (o.key_i, o.key_j);
                ki.extend(missing.iter().map(|&p| pr.i[p]));
                kj.extend(missing.iter().map(|&p| pr.j[p]));
                (ki, kj)
            }
            _ => (
                pr.active().map(|p| pr.i[p]).collect(),
                pr.active().map(|p| pr.j[p]).collect(),
            ),
        };
        key_i.shrink_to_fit();
        key_j.shrink_to_fit();
        let pat = Pattern::new(rve.len(), key_i, key_j, symmetric)?;
        cache.built += 1;
        if !place(rve, rule, &pat, placed) {
            return Err(TangentError::Factorisation(
                "a contact missing from the pattern made for it".into(),
            ));
        }
        pat
    };
    cache.grow = true;
    Ok(cache.pattern.insert(pat))
}

/// Numeric workspace of the relaxed tangent (one per thread).
#[derive(Default)]
pub struct RelaxedTangent {
    values: Vec<f64>,
    l_values: Vec<f64>,
    numeric_lu: Option<NumericLu<usize, f64>>,
    mem: Option<(MemBuffer, usize)>,
    rhs: Vec<f64>,
    /// The force-carrying contacts placed in the pattern.
    placed: Vec<Placed>,
    /// Per disk: its force-carrying contacts (to pick the pinned disk).
    contacts_of: Vec<u32>,
    /// Per active pair: n, l, a_i, a_j, K_c (for the stress assembly).
    geo: Vec<ContactGeo>,
}

impl std::fmt::Debug for RelaxedTangent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RelaxedTangent")
            .field("values", &self.values.len())
            .finish_non_exhaustive()
    }
}

#[derive(Clone, Copy, Debug)]
struct ContactGeo {
    p: usize,
    l: [f64; 2],
    t: [f64; 2],
    ai: f64,
    aj: f64,
    k: [[f64; 2]; 2],
}

impl RelaxedTangent {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// The relaxed tangent of `rve` at its current state. `cache` holds the
    /// symbolic analysis of this cell's pattern (pass the same cache for the
    /// same cell).
    // Index loops mirror the matrix algebra (B_fᵀ K_c B_f, K_c B_a) here.
    #[allow(clippy::needless_range_loop)]
    pub fn compute(
        &mut self,
        rve: &Rve,
        rule: SlidingRule,
        cache: &mut TangentCache,
    ) -> Result<Matrix4<f64>, TangentError> {
        let n = rve.len();
        if n == 0 {
            return Ok(Matrix4::zeros());
        }
        let symmetric = rule == SlidingRule::Free;
        cache.computed += 1;
        let pat = pattern_for(rve, rule, symmetric, cache, &mut self.placed)?;
        let ndof = 3 * n;
        self.values.clear();
        self.values.resize(pat.symbolic.row_idx().len(), 0.0);
        self.rhs.clear();
        self.rhs.resize(3 * ndof, 0.0);
        self.geo.clear();

        // Contacts: K_ff += B_fᵀ K_c B_f, rhs = −K_fa = −B_fᵀ K_c B_a.
        self.contacts_of.clear();
        self.contacts_of.resize(n, 0);
        let contacts_of = &mut self.contacts_of;
        let (mut ksum, mut nk, mut r2sum) = (0.0, 0usize, 0.0);
        for &Placed {
            p,
            stiffness,
            rank_ij,
            rank_ji,
        } in &self.placed
        {
            let (l, delta) = rve.geometry(p);
            let len = (l[0] * l[0] + l[1] * l[1]).sqrt();
            let nrm = [l[0] / len, l[1] / len];
            let t = [-nrm[1], nrm[0]];
            let (i, j) = (rve.pairs.i[p] as usize, rve.pairs.j[p] as usize);
            let ai = rve.parts.radius[i] - 0.5 * delta;
            let aj = rve.parts.radius[j] - 0.5 * delta;
            let k = stiffness.matrix(nrm);
            let kbend = crate::laws::tangent_stiffness(rve, p).2;
            ksum += rve.pairs.kn[p];
            nk += 1;
            contacts_of[i] += 1;
            contacts_of[j] += 1;
            self.geo.push(ContactGeo { p, l, t, ai, aj, k });
            // B_f (2×6) over (u_i, v_i, θ_i, u_j, v_j, θ_j).
            let bf = [
                [-1.0, 0.0, -ai * t[0], 1.0, 0.0, -aj * t[0]],
                [0.0, -1.0, -ai * t[1], 0.0, 1.0, -aj * t[1]],
            ];
            // K_c B_f (2×6).
            let mut kb = [[0.0; 6]; 2];
            for r in 0..2 {
                for c in 0..6 {
                    kb[r][c] = k[r][0] * bf[0][c] + k[r][1] * bf[1][c];
                }
            }
            // Blocks: (row disk, col disk, rank of row disk in col's list).
            let disks = [i, j];
            for (cb, &cd) in disks.iter().enumerate() {
                for (rb, &rd) in disks.iter().enumerate() {
                    let rank = if cd == i { rank_ij } else { rank_ji };
                    let Some((start, tri)) = pat.block(rd, cd, rank) else {
                        continue;
                    };
                    for c in 0..3 {
                        for r in if tri { c } else { 0 }..3 {
                            // (B_fᵀ K_c B_f)[3rb + r][3cb + c]
                            let v = bf[0][3 * rb + r] * kb[0][3 * cb + c]
                                + bf[1][3 * rb + r] * kb[1][3 * cb + c];
                            self.values[start[c] + r] += v;
                        }
                    }
                    // A bond's bending stiffness on θ_j − θ_i (parallel bond).
                    if kbend != 0.0 {
                        let sign = if rb == cb { 1.0 } else { -1.0 };
                        self.values[start[2] + 2] += sign * kbend;
                    }
                }
            }
            // K_c B_a for E = (E_xx, E_yy, E_xy): Δ = [E_xx l_x + E_xy l_y, E_xy l_x + E_yy l_y].
            let ba = [[l[0], 0.0, l[1]], [0.0, l[1], l[0]]];
            for e in 0..3 {
                let kba = [
                    k[0][0] * ba[0][e] + k[0][1] * ba[1][e],
                    k[1][0] * ba[0][e] + k[1][1] * ba[1][e],
                ];
                for (rb, &rd) in disks.iter().enumerate() {
                    for r in 0..3 {
                        let v = bf[0][3 * rb + r] * kba[0] + bf[1][3 * rb + r] * kba[1];
                        self.rhs[e * ndof + pat.dof(rd) + r] -= v;
                    }
                }
            }
        }
        for &rr in &rve.parts.radius {
            r2sum += rr * rr;
        }
        if nk == 0 {
            return Ok(Matrix4::zeros());
        }
        let kbar = ksum / nk as f64;
        let r2bar = r2sum / n as f64;
        // Pin the disk with most contacts (rigid translation) and regularise.
        let pin = (0..n)
            .max_by_key(|&d| (contacts_of[d], std::cmp::Reverse(d)))
            .unwrap_or(0);
        for d in 0..n {
            let (diag, _) = pat.block(d, d, 0).expect("a disk's own block is stored");
            for c in 0..3 {
                let reg = if c == 2 { kbar * r2bar } else { kbar };
                let mut v = REGULARISATION * reg;
                if d == pin && c < 2 {
                    v += kbar;
                }
                self.values[diag[c] + c] += v;
            }
        }

        // Factorise and solve the three right-hand sides.
        let a = SparseColMatRef::new(pat.symbolic.as_ref(), &self.values);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.rhs, ndof, 3);
        match &pat.factor {
            Factor::Llt(sym) => {
                let mem = ensure_mem(&mut self.mem, pat.req)?;
                self.l_values.resize(sym.len_val(), 0.0);
                let llt = sym
                    .factorize_numeric_llt(
                        &mut self.l_values,
                        a,
                        Side::Lower,
                        LltRegularization::default(),
                        Par::Seq,
                        MemStack::new(mem),
                        Default::default(),
                    )
                    .map_err(|e| TangentError::Factorisation(format!("Cholesky: {e:?}")))?;
                llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(mem));
            }
            Factor::Lu(sym) => {
                let mem = ensure_mem(&mut self.mem, pat.req)?;
                let numeric = self.numeric_lu.get_or_insert_with(NumericLu::new);
                sym.factorize_numeric_lu(
                    numeric,
                    a,
                    Par::Seq,
                    MemStack::new(mem),
                    Default::default(),
                )
                .map_err(|e| TangentError::Factorisation(format!("LU: {e:?}")))?;
                let lu = LuRef::new_unchecked(sym, numeric);
                lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(mem));
            }
        }
        if self.rhs.iter().any(|v| !v.is_finite()) {
            return Err(TangentError::Factorisation(
                "non-finite fluctuation (singular contact network)".into(),
            ));
        }

        // Stress change per unit E: dσ = (1/V) sym Σ K_c Δ ⊗ l.
        let mut c3 = Matrix3::zeros(); // rows (σxx, σyy, σxy), columns (E_xx, E_yy, E_xy)
        for g in &self.geo {
            let (i, j) = (rve.pairs.i[g.p] as usize, rve.pairs.j[g.p] as usize);
            let l = g.l;
            for e in 0..3 {
                let x = &self.rhs[e * ndof..(e + 1) * ndof];
                let (di, dj) = (pat.dof(i), pat.dof(j));
                let (ui, uj) = (&x[di..di + 3], &x[dj..dj + 3]);
                let rot = g.ai * ui[2] + g.aj * uj[2];
                let mut d = [uj[0] - ui[0] - rot * g.t[0], uj[1] - ui[1] - rot * g.t[1]];
                match e {
                    0 => d[0] += l[0],
                    1 => d[1] += l[1],
                    _ => {
                        d[0] += l[1];
                        d[1] += l[0];
                    }
                }
                let f = [
                    g.k[0][0] * d[0] + g.k[0][1] * d[1],
                    g.k[1][0] * d[0] + g.k[1][1] * d[1],
                ];
                c3[(0, e)] += f[0] * l[0];
                c3[(1, e)] += f[1] * l[1];
                c3[(2, e)] += 0.5 * (f[0] * l[1] + f[1] * l[0]);
            }
        }
        let c3 = c3 / volume(rve);
        Ok(expand(&c3))
    }
}

fn ensure_mem(
    slot: &mut Option<(MemBuffer, usize)>,
    req: faer::dyn_stack::StackReq,
) -> Result<&mut MemBuffer, TangentError> {
    let bytes = req.unaligned_bytes_required();
    let big_enough = slot.as_ref().is_some_and(|(_, b)| *b >= bytes);
    if !big_enough {
        let m = MemBuffer::try_new(req).map_err(|_| {
            TangentError::Factorisation("out of memory for the factorisation workspace".into())
        })?;
        *slot = Some((m, bytes));
    }
    Ok(&mut slot.as_mut().expect("just set").0)
}

/// The 4×4 tangent (a = 2i + j) of a 3×3 one over (xx, yy, xy) stresses and
/// (E_xx, E_yy, E_xy) strains, E = sym G: G_xy and G_yx each carry half of E_xy.
fn expand(c3: &Matrix3<f64>) -> Matrix4<f64> {
    // Flattened index → (voigt index, factor on the G column).
    let v = [0usize, 2, 2, 1];
    let col_factor = [1.0, 0.5, 0.5, 1.0];
    let mut d = Matrix4::zeros();
    for a in 0..4 {
        for b in 0..4 {
            d[(a, b)] = c3[(v[a], v[b])] * col_factor[b];
        }
    }
    d
}
