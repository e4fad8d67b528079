//! The force pass and the integration of the disks (`docs/model.md`,
//! "Periodic cell and its kinematics", "Contact law", "Damping and
//! integration").
//!
//! The pair physics is written once, against [`lane::Lane`]: [`pair`]
//! takes the gathered kinematics of one pair (`f64`) or of four or eight
//! pairs (AVX2, AVX-512), computes the geometry and the relative motion,
//! asks the law ([`ContactLaw::lanes`]) for the common case, and projects
//! the forces. A pair the common case does not cover — a contact that
//! forms, a bond that breaks, a contact that goes, a NaN — is flagged
//! `rare` and done in pair order by the scalar law
//! ([`ContactLaw::update`]) in [`portable`]'s scatter, the one place the
//! rare events are handled. Every width does the same IEEE operations in
//! the same order (no fused multiply-add), so results do not depend on
//! which path or CPU ran them (`tests/kernel_paths.rs`).
//!
//! - [`portable`]: blocks of [`BLOCK`] pairs, gather → compute → scatter;
//! - `avx2`, `avx512`: the same blocks, gathered by register transposes,
//!   the law four or eight pairs at a time, the forces scattered from
//!   registers in pair order; a group holding a rare pair goes through the
//!   portable scatter (AVX2: with its lanes' results, the rare pairs by the
//!   scalar law; AVX-512: redone by the portable path);
//! - [`integrate`]: the damped central difference, portable and AVX2.

pub mod lane;
pub(crate) mod portable;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
pub(crate) mod integrate;

use crate::contacts::PairState;
use crate::laws::{ContactLaw, LaneKin, LanePair};
use lane::{Lane, Mask};

/// Pairs per block: the block's scratch (≈ 20 arrays) stays in L1. 32
/// measured best for the AVX2 pass on the reference cell (32 and 96 ahead
/// of 64, 128 and 256).
pub const BLOCK: usize = 32;

/// Kinematics of one disk packed for the force pass (one cache line).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct Body {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    /// Fluctuating angular velocity (the affine spin is added per pair).
    pub w: f64,
    pub r: f64,
    /// 1/m and 1/I, for the integration.
    pub inv_m: f64,
    pub inv_i: f64,
}

/// Which kernels a stepper runs; every choice gives the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Simd {
    /// The portable path only.
    Off,
    /// The AVX2 force pass and integration.
    Avx2,
    /// The AVX-512 force pass (eight pairs per group) and the AVX2
    /// integration.
    Avx512,
}

impl Simd {
    /// The kernels a stepper uses by default: AVX2 where the CPU has it.
    /// The AVX-512 pass is not chosen by default: on the reference cell
    /// (Xeon @ 2.0 GHz with AVX-512) it measured 30.9 µs per step against
    /// 27.6 µs for AVX2 (`examples/kernels.rs`, best of 5 × 1000 steps),
    /// the eight-pair groups holding a rare pair twice as often.
    pub fn best() -> Simd {
        if has_avx2() { Simd::Avx2 } else { Simd::Off }
    }

    /// `self`, or the best the CPU runs below it.
    pub fn supported(self) -> Simd {
        match self {
            Simd::Avx512 if has_avx512() => Simd::Avx512,
            Simd::Avx512 | Simd::Avx2 if has_avx2() => Simd::Avx2,
            _ => Simd::Off,
        }
    }
}

/// Whether the CPU runs the AVX2 kernels.
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU runs the AVX-512 force pass (AVX-512F and AVX2).
pub(crate) fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && has_avx2()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Per-block scratch: the gathered kinematics and, per pair, what the
/// compute phase found.
#[derive(Debug)]
pub(crate) struct Block {
    lx: [f64; BLOCK],
    ly: [f64; BLOCK],
    dvx: [f64; BLOCK],
    dvy: [f64; BLOCK],
    wi: [f64; BLOCK],
    wj: [f64; BLOCK],
    ri: [f64; BLOCK],
    rj: [f64; BLOCK],
    // outputs of the compute phase
    rare: [bool; BLOCK],
    bond: [[f64; 4]; BLOCK],
    fnv: [f64; BLOCK],
    fsv: [f64; BLOCK],
    fx: [f64; BLOCK],
    fy: [f64; BLOCK],
    ti: [f64; BLOCK],
    tj: [f64; BLOCK],
}

impl Default for Block {
    fn default() -> Self {
        let z = [0.0; BLOCK];
        Block {
            lx: z,
            ly: z,
            dvx: z,
            dvy: z,
            wi: z,
            wj: z,
            ri: z,
            rj: z,
            rare: [false; BLOCK],
            bond: [[0.0; 4]; BLOCK],
            fnv: z,
            fsv: z,
            fx: z,
            fy: z,
            ti: z,
            tj: z,
        }
    }
}

/// Read-only inputs of the force pass.
pub(crate) struct Consts {
    /// L row-major.
    pub l: [f64; 4],
    /// Affine spin ½(L_yx − L_xy).
    pub spin: f64,
    pub dt: f64,
}

/// Mutable views of the pair arrays the pass updates.
pub(crate) struct PairsMut<'a> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub k: &'a [[i32; 2]],
    pub kn: &'a [f64],
    pub kt: &'a [f64],
    pub an: &'a [f64],
    pub at: &'a [f64],
    pub state: &'a mut [PairState],
    pub fnv: &'a mut [f64],
    pub fsv: &'a mut [f64],
    /// The law's own state (read and written only when
    /// [`ContactLaw::BOND_STATE`]).
    pub bond: &'a mut [[f64; 4]],
}

/// The gathered kinematics of one or more pairs: branch vector
/// l = x_j + H k − x_i, ṽ_j − ṽ_i, the total angular velocities ω̃ + ω_L
/// and the radii.
#[derive(Clone, Copy)]
pub(crate) struct Gathered<L: Lane> {
    pub lx: L,
    pub ly: L,
    pub dvx: L,
    pub dvy: L,
    pub wi: L,
    pub wj: L,
    pub ri: L,
    pub rj: L,
}

/// What [`pair`] gives for one or more pairs.
#[derive(Clone, Copy)]
pub(crate) struct PairOut<L: Lane> {
    /// A rare event: the pair is left to the scalar law.
    pub rare: L::M,
    /// The normal and shear force to store (an open pair keeps its values).
    pub fn_store: L,
    pub fs_store: L,
    /// The law's state to store (when [`ContactLaw::BOND_STATE`]).
    pub bond_store: [L; 4],
    /// Force on j (x, y), torque lost by i, torque on j (+0 for an open pair).
    pub fx: L,
    pub fy: L,
    pub ti: L,
    pub tj: L,
}

/// The geometry and relative motion of one or more pairs (`docs/model.md`,
/// "Periodic cell and its kinematics"): with the squared distance |l|²,
/// r_i + r_j and the lever arms a_i, a_j.
#[inline(always)]
pub(crate) fn kinematics<L: Lane>(l: [L; 4], dt: L, g: &Gathered<L>) -> (LaneKin<L>, L, L, L, L) {
    let [l00, l01, l10, l11] = l;
    let d2 = g.lx.mul(g.lx).add(g.ly.mul(g.ly));
    let rs = g.ri.add(g.rj);
    let d = d2.sqrt();
    let inv = L::splat(1.0).div(d);
    let nx = g.lx.mul(inv);
    let ny = g.ly.mul(inv);
    let delta = rs.sub(d);
    let hd = L::splat(0.5).mul(delta);
    let ai = g.ri.sub(hd);
    let aj = g.rj.sub(hd);
    let vx = l00.mul(g.lx).add(l01.mul(g.ly)).add(g.dvx);
    let vy = l10.mul(g.lx).add(l11.mul(g.ly)).add(g.dvy);
    // v_rel · t − a_j ω_j − a_i ω_i with t = (−n_y, n_x), written
    // n_x v_y − n_y v_x.
    let vt = nx
        .mul(vy)
        .sub(ny.mul(vx))
        .sub(aj.mul(g.wj))
        .sub(ai.mul(g.wi));
    let kin = LaneKin {
        delta,
        dut: vt.mul(dt),
        dun: nx.mul(vx).add(ny.mul(vy)).mul(dt).neg(),
        dtheta: g.wj.sub(g.wi).mul(dt),
        nx,
        ny,
        ri: g.ri,
        rj: g.rj,
    };
    (kin, d2, rs, ai, aj)
}

/// The pair physics of one or more pairs (the lanes of `L`), the same
/// operations in every width: [`kinematics`], the law's common case, and
/// the projection of the forces onto the disks.
#[inline(always)]
pub(crate) fn pair<L: Lane, W: ContactLaw>(
    law: &W,
    l: [L; 4],
    dt: L,
    g: &Gathered<L>,
    p: &LanePair<L>,
) -> PairOut<L> {
    let (kin, d2, rs, ai, aj) = kinematics(l, dt, g);
    let out = law.lanes(&kin, p);
    // The law's rare lanes among the contacts, and an open pair that
    // overlaps: a contact forms.
    let apart = d2.ge(rs.mul(rs));
    let rare = p.open.andnot(out.rare).or(apart.andnot(p.open));
    let fn_store = L::select(p.open, p.fn0, out.f_n);
    let fs_store = L::select(p.open, p.fs0, out.f_s);
    let (f_n, f_s) = (out.f_n.zero_where(p.open), out.f_s.zero_where(p.open));
    let (fx, fy) = force_on_j(f_n, f_s, kin.nx, kin.ny);
    let (mut ti, mut tj) = (ai.mul(f_s), aj.mul(f_s).neg());
    let mut bond_store = p.bond;
    if W::BOND_STATE {
        // The law's moment on j: +M on j, −M on i.
        let m = out.bond[3].zero_where(p.open);
        ti = ti.add(m);
        tj = tj.add(m);
        bond_store = [0, 1, 2, 3].map(|c| L::select(p.open, p.bond[c], out.bond[c]));
    }
    PairOut {
        rare,
        fn_store,
        fs_store,
        bond_store,
        fx,
        fy,
        ti,
        tj,
    }
}

/// The force on j, f = F_n n + F_s t with t = (−n_y, n_x): the one
/// projection of the contact forces (kernel, stress, resultants).
#[inline(always)]
pub fn force_on_j<L: Lane>(f_n: L, f_s: L, nx: L, ny: L) -> (L, L) {
    (f_n.mul(nx).sub(f_s.mul(ny)), f_n.mul(ny).add(f_s.mul(nx)))
}

/// The whole force pass with law `W`. `h` is H row-major, `acc` receives
/// force (x, y) and torque per disk (lane 3 is scratch, never read);
/// returns the bonds broken (tension, shear).
#[allow(clippy::too_many_arguments)]
pub(crate) fn force_pass<W: ContactLaw>(
    law: &W,
    block: &mut Block,
    body: &[Body],
    acc: &mut [[f64; 4]],
    mut pairs: PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
    simd: Simd,
) -> (u64, u64) {
    let np = pairs.i.len();
    match simd {
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => {
            assert!(has_avx512());
            // SAFETY: the CPU has AVX-512F and AVX2 (asserted).
            unsafe { avx512::force_pass(law, block, body, acc, &mut pairs, h, c) }
        }
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => {
            assert!(has_avx2());
            // SAFETY: the CPU has AVX2 (asserted).
            unsafe { avx2::force_pass(law, block, body, acc, &mut pairs, h, c) }
        }
        _ => portable::range(law, block, body, acc, &mut pairs, h, c, 0, np),
    }
}
