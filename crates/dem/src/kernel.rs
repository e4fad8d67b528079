//! The force pass in blocks: gather → compute → scatter.
//!
//! The common case of the bonded linear law (an intact bond that does not
//! break, a frictional contact that stays, a pair that stays apart) is
//! branch-free arithmetic on per-pair arrays, which the compiler vectorises
//! (with AVX2 where the CPU has it, chosen at run time). Everything else —
//! a contact that forms, a bond that breaks — is flagged and done by the
//! scalar law ([`crate::laws::ContactLaw::update`]) in the scatter phase.
//! Both paths do the same IEEE operations in the same order (no fused
//! multiply-add), so results do not depend on which path or CPU ran them.

use crate::contacts::PairState;
use crate::laws::{BondedLinear, ContactLaw, Event, Kinematics, PairForce};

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

/// Outcome codes of the compute phase.
const NOTHING: u8 = 0;
const FORCE: u8 = 1;
const SCALAR: u8 = 2;
const REMOVE: u8 = 3;

/// Per-block scratch.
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
    st: [u8; BLOCK],
    // outputs
    delta: [f64; BLOCK],
    dut: [f64; BLOCK],
    nx: [f64; BLOCK],
    ny: [f64; BLOCK],
    fnv: [f64; BLOCK],
    fsv: [f64; BLOCK],
    code: [u8; BLOCK],
}

impl Default for Block {
    fn default() -> Self {
        Block {
            lx: [0.0; BLOCK],
            ly: [0.0; BLOCK],
            dvx: [0.0; BLOCK],
            dvy: [0.0; BLOCK],
            wi: [0.0; BLOCK],
            wj: [0.0; BLOCK],
            ri: [0.0; BLOCK],
            rj: [0.0; BLOCK],
            st: [0; BLOCK],
            delta: [0.0; BLOCK],
            dut: [0.0; BLOCK],
            nx: [0.0; BLOCK],
            ny: [0.0; BLOCK],
            fnv: [0.0; BLOCK],
            fsv: [0.0; BLOCK],
            code: [0; BLOCK],
        }
    }
}

/// Read-only inputs of the compute phase for one block.
pub(crate) struct Consts {
    pub l: [f64; 4],
    /// Affine spin ½(L_yx − L_xy).
    pub spin: f64,
    pub dt: f64,
    pub tan_phi: f64,
}

/// The block's slices of the pair arrays read by the compute phase.
#[derive(Clone, Copy)]
struct PairIn<'a> {
    kn: &'a [f64],
    kt: &'a [f64],
    an: &'a [f64],
    at: &'a [f64],
    fs0: &'a [f64],
}

/// Compute phase over `m` pairs of a block.
#[inline(always)]
fn compute_body(b: &mut Block, m: usize, c: &Consts, pin: PairIn<'_>) {
    let PairIn {
        kn,
        kt,
        an,
        at,
        fs0,
    } = pin;
    let [l00, l01, l10, l11] = c.l;
    let (dt, tan_phi) = (c.dt, c.tan_phi);
    let (kn, kt, an, at, fs0) = (&kn[..m], &kt[..m], &an[..m], &at[..m], &fs0[..m]);
    for q in 0..m {
        let lx = b.lx[q];
        let ly = b.ly[q];
        let d2 = lx * lx + ly * ly;
        let rs = b.ri[q] + b.rj[q];
        let d = d2.sqrt();
        let inv = 1.0 / d;
        let nx = lx * inv;
        let ny = ly * inv;
        let delta = rs - d;
        let ai = b.ri[q] - 0.5 * delta;
        let aj = b.rj[q] - 0.5 * delta;
        let vx = l00 * lx + l01 * ly + b.dvx[q];
        let vy = l10 * lx + l11 * ly + b.dvy[q];
        let vt = -ny * vx + nx * vy - aj * b.wj[q] - ai * b.wi[q];
        let dut = vt * dt;
        let f_n = kn[q] * delta;
        let trial = fs0[q] - kt[q] * dut;
        let fmax = f_n * tan_phi;
        let fric = trial.min(fmax).max(-fmax);
        let limit = (at[q] + f_n * tan_phi).max(0.0);
        let st = b.st[q];
        let open = st == PairState::Open as u8;
        let bonded = st == PairState::Bonded as u8;
        let apart = d2 >= rs * rs;
        // The law's break tests negated (NaN-free inputs): −F_n ≤ a_n and |F_t| ≤ limit.
        let bond_ok = -f_n <= an[q] && trial.abs() <= limit;
        let code = if open {
            if apart { NOTHING } else { SCALAR }
        } else if bonded {
            if bond_ok { FORCE } else { SCALAR }
        } else if delta <= 0.0 {
            REMOVE
        } else {
            FORCE
        };
        b.code[q] = code;
        b.delta[q] = delta;
        b.dut[q] = dut;
        b.nx[q] = nx;
        b.ny[q] = ny;
        b.fnv[q] = f_n;
        b.fsv[q] = if bonded { trial } else { fric };
    }
}

fn compute_base(b: &mut Block, m: usize, c: &Consts, pin: PairIn<'_>) {
    compute_body(b, m, c, pin)
}

/// Whether the CPU runs the AVX2 compute phase (detected once).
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
}

/// The whole force pass. `h` is H row-major, `acc` receives force (x, y)
/// and torque per disk (lane 3 is scratch, never read); returns the bonds
/// broken (tension, shear).
pub(crate) fn force_pass(
    block: &mut Block,
    body: &[Body],
    acc: &mut [[f64; 4]],
    mut pairs: PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
    avx2: bool,
) -> (u64, u64) {
    let np = pairs.i.len();
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is true only when the CPU reports AVX2 (has_avx2).
        return unsafe { simd::force_pass(block, body, acc, &mut pairs, h, c) };
    }
    let _ = avx2;
    portable_range(block, body, acc, &mut pairs, h, c, 0, np)
}

/// The portable force pass over pairs `lo..hi`, in blocks (gather, compute,
/// scatter). Also serves the AVX2 pass for the pairs it leaves to the
/// scalar law and for the tail.
#[allow(clippy::too_many_arguments)]
fn portable_range(
    block: &mut Block,
    body: &[Body],
    acc: &mut [[f64; 4]],
    pairs: &mut PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
    lo: usize,
    hi: usize,
) -> (u64, u64) {
    let [h00, h01, h10, h11] = h;
    let law = BondedLinear { tan_phi: c.tan_phi };
    let PairsMut {
        i: pi,
        j: pj,
        k: pk,
        kn,
        kt,
        an,
        at,
        state,
        fnv,
        fsv,
    } = pairs;
    let (pi, pj, pk, kn, kt, an, at) = (*pi, *pj, *pk, *kn, *kt, *an, *at);
    let (mut tension, mut shear) = (0u64, 0u64);
    let mut base = lo;
    while base < hi {
        let m = BLOCK.min(hi - base);
        // Gather.
        for q in 0..m {
            let p = base + q;
            let (i, j) = (pi[p] as usize, pj[p] as usize);
            let (bi, bj) = (&body[i], &body[j]);
            let (kx, ky) = (pk[p][0] as f64, pk[p][1] as f64);
            block.lx[q] = bj.x + h00 * kx + h01 * ky - bi.x;
            block.ly[q] = bj.y + h10 * kx + h11 * ky - bi.y;
            block.dvx[q] = bj.vx - bi.vx;
            block.dvy[q] = bj.vy - bi.vy;
            block.wi[q] = bi.w + c.spin;
            block.wj[q] = bj.w + c.spin;
            block.ri[q] = bi.r;
            block.rj[q] = bj.r;
            block.st[q] = state[p] as u8;
        }
        // Compute.
        let r = base..base + m;
        let pin = PairIn {
            kn: &kn[r.clone()],
            kt: &kt[r.clone()],
            an: &an[r.clone()],
            at: &at[r.clone()],
            fs0: &fsv[r],
        };
        compute_base(block, m, c, pin);
        // Scatter (and the rare cases, by the scalar law).
        for q in 0..m {
            let p = base + q;
            let (f_n, f_s) = match block.code[q] {
                NOTHING => continue,
                REMOVE => {
                    state[p] = PairState::Open;
                    fsv[p] = 0.0;
                    fnv[p] = 0.0;
                    continue;
                }
                FORCE => {
                    fsv[p] = block.fsv[q];
                    fnv[p] = block.fnv[q];
                    (block.fnv[q], block.fsv[q])
                }
                _ => {
                    if state[p] == PairState::Open {
                        // A new contact: frictional, no shear history.
                        state[p] = PairState::Frictional;
                        fsv[p] = 0.0;
                    }
                    let kin = Kinematics {
                        delta: block.delta[q],
                        dut: block.dut[q],
                    };
                    let (f_n, ev) = law.update(
                        kin,
                        PairForce {
                            kn: kn[p],
                            kt: kt[p],
                            an: an[p],
                            at: at[p],
                            state: &mut state[p],
                            fs: &mut fsv[p],
                        },
                    );
                    match ev {
                        Event::BrokeTension => tension += 1,
                        Event::BrokeShear => shear += 1,
                        Event::None => {}
                    }
                    if state[p] == PairState::Open {
                        fnv[p] = 0.0;
                        continue;
                    }
                    fnv[p] = f_n;
                    (f_n, fsv[p])
                }
            };
            let (nx, ny) = (block.nx[q], block.ny[q]);
            let delta = block.delta[q];
            let (i, j) = (pi[p] as usize, pj[p] as usize);
            let ai = body[i].r - 0.5 * delta;
            let aj = body[j].r - 0.5 * delta;
            // Force on j: F_n n + F_s t with t = (−n_y, n_x).
            let fx = f_n * nx - f_s * ny;
            let fy = f_n * ny + f_s * nx;
            let ci = &mut acc[i];
            ci[0] -= fx;
            ci[1] -= fy;
            ci[2] -= ai * f_s;
            let cj = &mut acc[j];
            cj[0] += fx;
            cj[1] += fy;
            cj[2] -= aj * f_s;
        }
        base += m;
    }
    (tension, shear)
}

/// Constants of the integration of the disks.
pub(crate) struct Motion {
    pub dt: f64,
    /// Local damping α.
    pub alpha: f64,
    /// L row-major.
    pub l: [f64; 4],
    /// Affine spin.
    pub spin: f64,
}

/// The integration of `Stepper::integrate` (same operations, same bits)
/// with AVX2, one disk per iteration. With `reference` = (F row-major, the
/// positions at the last build) it also returns max |x − F x_ref|² over the
/// new positions (the disk part of the Verlet skin test); 0 otherwise.
/// Leaves the first `body.len()` rows of `acc` zero (each is zeroed once
/// read), ready for the next force pass.
/// Only to be called when [`has_avx2`] is true.
#[cfg(target_arch = "x86_64")]
pub(crate) fn integrate_avx2(
    body: &mut [Body],
    acc: &mut [[f64; 4]],
    rot: &mut [f64],
    m: &Motion,
    reference: Option<([f64; 4], &[[f64; 2]])>,
) -> f64 {
    assert!(has_avx2());
    // SAFETY: the CPU has AVX2 (asserted).
    unsafe { simd::integrate(body, acc, rot, m, reference) }
}

/// The AVX2 force pass: four pairs per iteration, gathered from the packed
/// bodies by 4×4 transposes, computed in registers with the operations of
/// [`compute_body`] in the same order, scattered with one vector add per
/// disk. A group of four that holds a pair for the scalar law (a contact
/// that forms, a bond that breaks, a contact that goes) is redone, in pair
/// order, by [`portable_range`], as is the tail; so forces reach `acc` in
/// pair order either way and the bits match the portable path.
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{Body, Consts, Motion, PairsMut, portable_range};
    use std::arch::x86_64::*;

    /// Rows (x, y, vx, vy) of four bodies → the four fields over the bodies.
    #[inline(always)]
    unsafe fn gather4(b: *const Body, ix: [usize; 4]) -> [__m256d; 6] {
        // SAFETY: the caller guarantees every index is in bounds of the body
        // array; `Body` is 64-byte aligned with (x, y, vx, vy) at offset 0
        // and (w, r) at offset 32.
        unsafe {
            let row = |q: usize| _mm256_load_pd(b.add(ix[q]) as *const f64);
            let wr = |q: usize| _mm_load_pd((b.add(ix[q]) as *const f64).add(4));
            let (a0, a1, a2, a3) = (row(0), row(1), row(2), row(3));
            let t0 = _mm256_unpacklo_pd(a0, a1);
            let t1 = _mm256_unpackhi_pd(a0, a1);
            let t2 = _mm256_unpacklo_pd(a2, a3);
            let t3 = _mm256_unpackhi_pd(a2, a3);
            let w02 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(wr(0)), wr(2));
            let w13 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(wr(1)), wr(3));
            [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
                _mm256_unpacklo_pd(w02, w13),
                _mm256_unpackhi_pd(w02, w13),
            ]
        }
    }

    /// See the module doc. Same contract as [`super::force_pass`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn force_pass(
        block: &mut super::Block,
        body: &[Body],
        acc: &mut [[f64; 4]],
        pairs: &mut PairsMut<'_>,
        h: [f64; 4],
        c: &Consts,
    ) -> (u64, u64) {
        let np = pairs.i.len();
        let n = body.len();
        assert!(acc.len() >= n);
        assert!(
            pairs.j.len() == np
                && pairs.k.len() == np
                && pairs.kn.len() == np
                && pairs.kt.len() == np
                && pairs.an.len() == np
                && pairs.at.len() == np
                && pairs.state.len() == np
                && pairs.fnv.len() == np
                && pairs.fsv.len() == np
        );
        // (A max, not `all`, so that the check vectorises.)
        let top = pairs.i.iter().chain(pairs.j).fold(0u32, |a, &x| a.max(x));
        // The read-only arrays as locals (shared borrows that outlive the
        // reborrows of `pairs` below), so that their bases stay in registers.
        let (pi, pj, pk) = (pairs.i, pairs.j, pairs.k);
        let (kn_a, kt_a, an_a, at_a) = (pairs.kn, pairs.kt, pairs.an, pairs.at);
        assert!(
            np == 0 || (top as usize) < n,
            "pair indices within the bodies"
        );
        let set = |v: f64| _mm256_set1_pd(v);
        let (h00, h01, h10, h11) = (set(h[0]), set(h[1]), set(h[2]), set(h[3]));
        let (l00, l01, l10, l11) = (set(c.l[0]), set(c.l[1]), set(c.l[2]), set(c.l[3]));
        let (spin, dt, tan_phi) = (set(c.spin), set(c.dt), set(c.tan_phi));
        let (half, one, zero) = (set(0.5), set(1.0), _mm256_setzero_pd());
        let sign = set(-0.0);
        let kperm = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
        let open_code = _mm256_setzero_si256();
        let bonded_code = _mm256_set1_epi64x(crate::contacts::PairState::Bonded as i64);
        let fric_code = _mm256_set1_epi64x(crate::contacts::PairState::Frictional as i64);
        let bp = body.as_ptr();
        let ap = acc.as_mut_ptr() as *mut f64;
        let (mut tension, mut shear) = (0u64, 0u64);
        let groups = np / 4 * 4;
        let mut base = 0;
        while base < groups {
            let end = groups.min(base + super::BLOCK);
            // Two loops rather than one long one: each iteration's
            // dependency chain stays shorter, so that more iterations are in
            // flight (it matters most when a sibling hyperthread halves the
            // reorder buffer).
            // Phase 1: gather the block's branch vectors and velocities.
            let mut p = base;
            while p < end {
                // SAFETY: p + 3 < np, every array has np entries (asserted),
                // every pair index is < n (asserted), o + 3 < BLOCK.
                unsafe {
                    let ii = [0, 1, 2, 3].map(|q| *pi.get_unchecked(p + q) as usize);
                    let jj = [0, 1, 2, 3].map(|q| *pj.get_unchecked(p + q) as usize);
                    let [xi, yi, vxi, vyi, wi, ri] = gather4(bp, ii);
                    let [xj, yj, vxj, vyj, wj, rj] = gather4(bp, jj);
                    let kv = _mm256_permutevar8x32_epi32(
                        _mm256_loadu_si256(pk.as_ptr().add(p) as *const __m256i),
                        kperm,
                    );
                    let kx = _mm256_cvtepi32_pd(_mm256_castsi256_si128(kv));
                    let ky = _mm256_cvtepi32_pd(_mm256_extracti128_si256::<1>(kv));
                    let lx = _mm256_sub_pd(
                        _mm256_add_pd(
                            _mm256_add_pd(xj, _mm256_mul_pd(h00, kx)),
                            _mm256_mul_pd(h01, ky),
                        ),
                        xi,
                    );
                    let ly = _mm256_sub_pd(
                        _mm256_add_pd(
                            _mm256_add_pd(yj, _mm256_mul_pd(h10, kx)),
                            _mm256_mul_pd(h11, ky),
                        ),
                        yi,
                    );
                    let dvx = _mm256_sub_pd(vxj, vxi);
                    let dvy = _mm256_sub_pd(vyj, vyi);
                    let wi = _mm256_add_pd(wi, spin);
                    let wj = _mm256_add_pd(wj, spin);

                    let o = p - base;
                    let st =
                        |a: &mut [f64; super::BLOCK], v| _mm256_storeu_pd(a.as_mut_ptr().add(o), v);
                    st(&mut block.lx, lx);
                    st(&mut block.ly, ly);
                    st(&mut block.dvx, dvx);
                    st(&mut block.dvy, dvy);
                    st(&mut block.wi, wi);
                    st(&mut block.wj, wj);
                    st(&mut block.ri, ri);
                    st(&mut block.rj, rj);
                }
                p += 4;
            }
            // Phase 2: the law, per group of four, and the scatter of its
            // forces (a group with a rare pair is redone by the portable
            // path there, so forces still reach `acc` in pair order).
            // The mutable arrays as raw pointers, taken again after each use
            // of `pairs` by the portable path.
            let mut fsp = pairs.fsv.as_mut_ptr();
            let mut fnp = pairs.fnv.as_mut_ptr();
            let mut stp = pairs.state.as_ptr() as *const u8;
            let mut p = base;
            while p < end {
                let o = p - base;
                // SAFETY: as in phase 1.
                let (rare, rows) = unsafe {
                    let lb = |a: &[f64; super::BLOCK]| _mm256_loadu_pd(a.as_ptr().add(o));
                    let (lx, ly, dvx, dvy) =
                        (lb(&block.lx), lb(&block.ly), lb(&block.dvx), lb(&block.dvy));
                    let (wi, wj, ri, rj) =
                        (lb(&block.wi), lb(&block.wj), lb(&block.ri), lb(&block.rj));
                    let ld = |a: &[f64]| _mm256_loadu_pd(a.as_ptr().add(p));
                    let (kn, kt, an, at) = (ld(kn_a), ld(kt_a), ld(an_a), ld(at_a));
                    let fs0 = _mm256_loadu_pd(fsp.add(p));
                    let fn0 = _mm256_loadu_pd(fnp.add(p));
                    let st = _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(
                        (stp.add(p) as *const i32).read_unaligned(),
                    ));

                    let d2 = _mm256_add_pd(_mm256_mul_pd(lx, lx), _mm256_mul_pd(ly, ly));
                    let rs = _mm256_add_pd(ri, rj);
                    let d = _mm256_sqrt_pd(d2);
                    let inv = _mm256_div_pd(one, d);
                    let nx = _mm256_mul_pd(lx, inv);
                    let ny = _mm256_mul_pd(ly, inv);
                    let delta = _mm256_sub_pd(rs, d);
                    let hd = _mm256_mul_pd(half, delta);
                    let ai = _mm256_sub_pd(ri, hd);
                    let aj = _mm256_sub_pd(rj, hd);
                    let vx = _mm256_add_pd(
                        _mm256_add_pd(_mm256_mul_pd(l00, lx), _mm256_mul_pd(l01, ly)),
                        dvx,
                    );
                    let vy = _mm256_add_pd(
                        _mm256_add_pd(_mm256_mul_pd(l10, lx), _mm256_mul_pd(l11, ly)),
                        dvy,
                    );
                    let vt = _mm256_sub_pd(
                        _mm256_sub_pd(
                            // −n_y v_x + n_x v_y, as n_x v_y − n_y v_x: the same
                            // bits (b + (−c) is b − c, and −(n_y v_x) rounds as
                            // n_y v_x).
                            _mm256_sub_pd(_mm256_mul_pd(nx, vy), _mm256_mul_pd(ny, vx)),
                            _mm256_mul_pd(aj, wj),
                        ),
                        _mm256_mul_pd(ai, wi),
                    );
                    let dut = _mm256_mul_pd(vt, dt);
                    let f_n = _mm256_mul_pd(kn, delta);
                    let trial = _mm256_sub_pd(fs0, _mm256_mul_pd(kt, dut));
                    let fmax = _mm256_mul_pd(f_n, tan_phi);
                    // `trial.min(fmax).max(-fmax)` and `(at + f_n tan φ).max(0)`
                    // as plain min/max: they agree with Rust's min/max
                    // unless an operand is NaN, and a group with a NaN there
                    // goes to the scalar law (`nan` below; a NaN limit fails
                    // `bond_ok`).
                    let fric = _mm256_max_pd(_mm256_xor_pd(fmax, sign), _mm256_min_pd(fmax, trial));
                    let limit = _mm256_max_pd(zero, _mm256_add_pd(at, _mm256_mul_pd(f_n, tan_phi)));
                    let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(trial, fmax);

                    let open = _mm256_castsi256_pd(_mm256_cmpeq_epi64(st, open_code));
                    let bonded = _mm256_castsi256_pd(_mm256_cmpeq_epi64(st, bonded_code));
                    let fric_st = _mm256_castsi256_pd(_mm256_cmpeq_epi64(st, fric_code));
                    let apart = _mm256_cmp_pd::<_CMP_GE_OQ>(d2, _mm256_mul_pd(rs, rs));
                    let bond_ok = _mm256_and_pd(
                        _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_xor_pd(f_n, sign), an),
                        _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_andnot_pd(sign, trial), limit),
                    );
                    let gone = _mm256_cmp_pd::<_CMP_LE_OQ>(delta, zero);
                    let rare = _mm256_or_pd(
                        _mm256_or_pd(
                            _mm256_andnot_pd(apart, open),
                            _mm256_andnot_pd(bond_ok, bonded),
                        ),
                        _mm256_or_pd(_mm256_and_pd(fric_st, gone), nan),
                    );
                    let rare = _mm256_movemask_pd(rare);
                    if rare == 0 {
                        // Without a rare pair, every pair not open has a force
                        // (an intact bond or a contact that stays) and an open
                        // one none: its force is masked to ±0, and adding ±0 to
                        // an accumulator is exact (a sum that starts at +0 is
                        // never −0).
                        let f_s = _mm256_blendv_pd(fric, trial, bonded);
                        _mm256_storeu_pd(fsp.add(p), _mm256_blendv_pd(f_s, fs0, open));
                        _mm256_storeu_pd(fnp.add(p), _mm256_blendv_pd(f_n, fn0, open));
                        let (f_n, f_s) = (_mm256_andnot_pd(open, f_n), _mm256_andnot_pd(open, f_s));
                        // Force on j: F_n n + F_s t with t = (−n_y, n_x).
                        let fx = _mm256_sub_pd(_mm256_mul_pd(f_n, nx), _mm256_mul_pd(f_s, ny));
                        let fy = _mm256_add_pd(_mm256_mul_pd(f_n, ny), _mm256_mul_pd(f_s, nx));
                        let ti = _mm256_mul_pd(ai, f_s);
                        let tjn = _mm256_xor_pd(_mm256_mul_pd(aj, f_s), sign);
                        // Per pair (fx, fy, ti, −tj): i loses (fx, fy, ti), j gains (fx, fy, −tj).
                        let u0 = _mm256_unpacklo_pd(fx, fy);
                        let u1 = _mm256_unpackhi_pd(fx, fy);
                        let u2 = _mm256_unpacklo_pd(ti, tjn);
                        let u3 = _mm256_unpackhi_pd(ti, tjn);
                        let rows = [
                            _mm256_permute2f128_pd::<0x20>(u0, u2),
                            _mm256_permute2f128_pd::<0x20>(u1, u3),
                            _mm256_permute2f128_pd::<0x31>(u0, u2),
                            _mm256_permute2f128_pd::<0x31>(u1, u3),
                        ];
                        (rare, rows)
                    } else {
                        (rare, [zero; 4])
                    }
                };
                if rare != 0 {
                    // Redone by the portable path, in pair order (the groups
                    // before are scattered already; it reuses only the block
                    // scratch of the groups done).
                    let (t, s) = portable_range(block, body, acc, pairs, h, c, p, p + 4);
                    tension += t;
                    shear += s;
                    fsp = pairs.fsv.as_mut_ptr();
                    fnp = pairs.fnv.as_mut_ptr();
                    stp = pairs.state.as_ptr() as *const u8;
                } else {
                    // Scatter. SAFETY: indices < n ≤ acc.len() (asserted above).
                    unsafe {
                        for (q, r) in rows.into_iter().enumerate() {
                            let ci = ap.add(4 * *pi.get_unchecked(p + q) as usize);
                            _mm256_storeu_pd(ci, _mm256_sub_pd(_mm256_loadu_pd(ci), r));
                            let cj = ap.add(4 * *pj.get_unchecked(p + q) as usize);
                            let g = _mm256_permute4x64_pd::<0b11_11_01_00>(r);
                            _mm256_storeu_pd(cj, _mm256_add_pd(_mm256_loadu_pd(cj), g));
                        }
                    }
                }
                p += 4;
            }
            base = end;
        }
        let (t, s) = portable_range(block, body, acc, pairs, h, c, groups, np);
        (tension + t, shear + s)
    }

    /// The velocities of one disk of [`integrate`] (first loop): damped
    /// accelerations, then v ← v + a dt for (vx, vy) and w.
    #[inline(always)]
    unsafe fn kick_disk(b: *mut f64, f: *mut f64, k: &MotionConsts) {
        // SAFETY: `b` points at an aligned `Body` and `f` at its force row
        // (the caller checks the bounds).
        unsafe {
            // (1/m, 1/m, 1/I, 1/I) from two broadcasts (loads, no shuffle);
            // lane 3 is masked off below.
            let im = _mm256_blend_pd::<0b1100>(
                _mm256_broadcast_sd(&*b.add(6)),
                _mm256_broadcast_sd(&*b.add(7)),
            );
            let a = _mm256_and_pd(_mm256_mul_pd(_mm256_loadu_pd(f), im), k.keep3);
            // The row is consumed: zero it for the next force pass.
            _mm256_storeu_pd(f, k.zero);
            // (vx, vy, w, r), one load within the body's cache line: r gains
            // 0·dt and stays.
            let v = _mm256_loadu_pd(b.add(2));
            let s = _mm256_mul_pd(a, _mm256_add_pd(v, _mm256_mul_pd(k.hdt, a)));
            let neg = _mm256_cmp_pd::<_CMP_LT_OQ>(s, k.zero);
            let pos = _mm256_cmp_pd::<_CMP_GT_OQ>(s, k.zero);
            let fac = _mm256_blendv_pd(_mm256_blendv_pd(k.one, k.f_neg, neg), k.f_pos, pos);
            let a = _mm256_mul_pd(a, fac);
            let v = _mm256_add_pd(v, _mm256_mul_pd(a, k.dt));
            _mm256_storeu_pd(b.add(2), v);
        }
    }

    /// The position and rotation of one disk of [`integrate`] (second
    /// loop, after [`kick_disk`]): returns the new (x, y).
    #[inline(always)]
    unsafe fn drift_disk(b: *mut f64, rot: *mut f64, k: &MotionConsts) -> __m128d {
        // SAFETY: `b` points at an aligned `Body` and `rot` at its rotation
        // (the caller checks the bounds).
        unsafe {
            let xy = _mm_load_pd(b);
            let vxy = _mm_load_pd(b.add(2));
            let lx = _mm_add_pd(
                _mm_mul_pd(k.lc0, _mm_movedup_pd(xy)),
                _mm_mul_pd(k.lc1, _mm_unpackhi_pd(xy, xy)),
            );
            let xy = _mm_add_pd(xy, _mm_mul_pd(_mm_add_pd(lx, vxy), k.dt2));
            _mm_store_pd(b, xy);
            *rot += (*b.add(4) + k.spin) * k.dts;
            xy
        }
    }

    /// [`drift_disk`] for two consecutive disks at once (`b` at the first
    /// `Body`, `rot` at its rotation): the same operations, lane-wise;
    /// returns (x₀, y₀, x₁, y₁).
    #[inline(always)]
    unsafe fn drift_two(b: *mut f64, rot: *mut f64, k: &MotionConsts) -> __m256d {
        // SAFETY: `b` points at two consecutive aligned bodies and `rot` at
        // their two rotations (the caller checks the bounds).
        unsafe {
            let two = |o: usize| {
                _mm256_insertf128_pd::<1>(
                    _mm256_castpd128_pd256(_mm_load_pd(b.add(o))),
                    _mm_load_pd(b.add(8 + o)),
                )
            };
            let (xy, vxy) = (two(0), two(2));
            let lx = _mm256_add_pd(
                _mm256_mul_pd(k.lc0w, _mm256_movedup_pd(xy)),
                _mm256_mul_pd(k.lc1w, _mm256_unpackhi_pd(xy, xy)),
            );
            let xy = _mm256_add_pd(xy, _mm256_mul_pd(_mm256_add_pd(lx, vxy), k.dt));
            _mm_store_pd(b, _mm256_castpd256_pd128(xy));
            _mm_store_pd(b.add(8), _mm256_extractf128_pd::<1>(xy));
            let w = _mm_loadh_pd(_mm_load_sd(b.add(4)), b.add(12));
            let r = _mm_loadu_pd(rot);
            let w = _mm_mul_pd(_mm_add_pd(w, _mm_set1_pd(k.spin)), _mm_set1_pd(k.dts));
            _mm_storeu_pd(rot, _mm_add_pd(r, w));
            xy
        }
    }

    struct MotionConsts {
        dt: __m256d,
        hdt: __m256d,
        f_pos: __m256d,
        f_neg: __m256d,
        one: __m256d,
        zero: __m256d,
        keep3: __m256d,
        lc0: __m128d,
        lc1: __m128d,
        lc0w: __m256d,
        lc1w: __m256d,
        dt2: __m128d,
        spin: f64,
        dts: f64,
    }

    /// See [`super::integrate_avx2`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn integrate(
        body: &mut [Body],
        acc: &mut [[f64; 4]],
        rot: &mut [f64],
        m: &Motion,
        reference: Option<([f64; 4], &[[f64; 2]])>,
    ) -> f64 {
        let n = body.len();
        assert!(acc.len() >= n && rot.len() >= n);
        let dt = m.dt;
        let k = MotionConsts {
            dt: _mm256_set1_pd(dt),
            hdt: _mm256_set1_pd(0.5 * dt),
            f_pos: _mm256_set1_pd(1.0 - m.alpha),
            f_neg: _mm256_set1_pd(1.0 + m.alpha),
            one: _mm256_set1_pd(1.0),
            zero: _mm256_setzero_pd(),
            keep3: _mm256_castsi256_pd(_mm256_setr_epi64x(-1, -1, -1, 0)),
            lc0: _mm_setr_pd(m.l[0], m.l[2]),
            lc1: _mm_setr_pd(m.l[1], m.l[3]),
            lc0w: _mm256_setr_pd(m.l[0], m.l[2], m.l[0], m.l[2]),
            lc1w: _mm256_setr_pd(m.l[1], m.l[3], m.l[1], m.l[3]),
            dt2: _mm_set1_pd(dt),
            spin: m.spin,
            dts: dt,
        };
        let bp = body.as_mut_ptr() as *mut f64;
        let (fp, rp) = (acc.as_mut_ptr() as *mut f64, rot.as_mut_ptr());
        // Two short loops (velocities, then positions and the skin test)
        // rather than one long one: each iteration's dependency chain is
        // shorter, so more disks are in flight.
        let kick_all = |bp: *mut f64, fp: *mut f64, n: usize, k: &MotionConsts| {
            for i in 0..n {
                // SAFETY: i < n ≤ body.len(), acc.len() (asserted).
                unsafe { kick_disk(bp.add(8 * i), fp.add(4 * i), k) };
            }
        };
        kick_all(bp, fp, n, &k);
        // The positions two disks at a time (the last one alone when n is odd).
        let pairs = n / 2;
        match reference {
            None => {
                for i in 0..pairs {
                    // SAFETY: 2i + 1 < n ≤ rot.len() (asserted).
                    unsafe { drift_two(bp.add(16 * i), rp.add(2 * i), &k) };
                }
                if n % 2 == 1 {
                    // SAFETY: n − 1 < n ≤ rot.len() (asserted).
                    unsafe { drift_disk(bp.add(8 * (n - 1)), rp.add(n - 1), &k) };
                }
                0.0
            }
            Some((f, x0)) => {
                assert!(x0.len() >= n);
                let (fc0, fc1) = (_mm_setr_pd(f[0], f[2]), _mm_setr_pd(f[1], f[3]));
                let (fc0w, fc1w) = (
                    _mm256_setr_pd(f[0], f[2], f[0], f[2]),
                    _mm256_setr_pd(f[1], f[3], f[1], f[3]),
                );
                // |x − F x_ref|² of disk 2i in lane 0, of 2i + 1 in lane 2 (lanes
                // 1, 3 are scratch). The maximum of the values that are not NaN
                // does not depend on the order they come in (vmaxpd keeps the
                // running maximum where the new value is NaN, as f64::max).
                let mut m2 = _mm256_setzero_pd();
                for i in 0..pairs {
                    // SAFETY: 2i + 1 < n ≤ rot.len(), x0.len() (asserted).
                    unsafe {
                        let xy = drift_two(bp.add(16 * i), rp.add(2 * i), &k);
                        let r = _mm256_loadu_pd(x0.as_ptr().add(2 * i) as *const f64);
                        let fx = _mm256_add_pd(
                            _mm256_mul_pd(fc0w, _mm256_movedup_pd(r)),
                            _mm256_mul_pd(fc1w, _mm256_unpackhi_pd(r, r)),
                        );
                        let d = _mm256_sub_pd(xy, fx);
                        let sq = _mm256_mul_pd(d, d);
                        let s = _mm256_add_pd(sq, _mm256_unpackhi_pd(sq, sq));
                        m2 = _mm256_max_pd(s, m2);
                    }
                }
                let mut max2 =
                    _mm_max_sd(_mm256_extractf128_pd::<1>(m2), _mm256_castpd256_pd128(m2));
                if n % 2 == 1 {
                    let i = n - 1;
                    // SAFETY: i < n ≤ rot.len(), x0.len() (asserted).
                    unsafe {
                        let xy = drift_disk(bp.add(8 * i), rp.add(i), &k);
                        let r = _mm_loadu_pd(x0.as_ptr().add(i) as *const f64);
                        let fx = _mm_add_pd(
                            _mm_mul_pd(fc0, _mm_movedup_pd(r)),
                            _mm_mul_pd(fc1, _mm_unpackhi_pd(r, r)),
                        );
                        let d = _mm_sub_pd(xy, fx);
                        let sq = _mm_mul_pd(d, d);
                        let s = _mm_add_sd(sq, _mm_unpackhi_pd(sq, sq));
                        // f64::max(max2, s): max2 if s is NaN.
                        max2 = _mm_max_sd(s, max2);
                    }
                }
                _mm_cvtsd_f64(max2)
            }
        }
    }
}
