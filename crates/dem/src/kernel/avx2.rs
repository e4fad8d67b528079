//! The AVX2 force pass: four pairs per group, gathered from the packed
//! bodies by 4×4 transposes, the pair physics ([`super::pair`]) on
//! [`F64x4`] lanes, the forces scattered with one vector add per disk. A
//! group of four that holds a rare pair keeps its lanes' results and goes
//! through [`portable::scatter`], which does its rare pairs by the scalar
//! law in pair order; the tail goes through [`portable::range`]. So forces
//! reach `acc` in pair order either way and the bits match the portable
//! path. The gather phase and
//! the scatter transposes also serve the AVX-512 pass.

use super::lane::{F64x4, Lane, Mask};
use super::{BLOCK, Block, Body, Consts, Gathered, PairsMut, pair, portable};
use crate::contacts::PairState;
use crate::laws::{ContactLaw, LanePair};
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

/// Checks the lengths of the pair arrays and that every pair index is
/// below the number of bodies (the SIMD passes index unchecked). Inlined
/// into the SIMD passes, so that the max vectorises with their target
/// features (out of line, it is a scalar loop: 6 % of a step).
#[inline(always)]
pub(super) fn check(body: &[Body], acc: &[[f64; 4]], pairs: &PairsMut<'_>) {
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
            && pairs.bond.len() == np
    );
    // (A max, not `all`, so that the check vectorises.)
    let top = pairs.i.iter().chain(pairs.j).fold(0u32, |a, &x| a.max(x));
    assert!(
        np == 0 || (top as usize) < n,
        "pair indices within the bodies"
    );
}

/// Gathers pairs `base..end` (a multiple of four, after [`check`]) into
/// the block: branch vectors, relative velocities, total spins, radii.
#[inline(always)]
pub(super) unsafe fn gather(
    block: &mut Block,
    body: &[Body],
    pairs: &PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
    base: usize,
    end: usize,
) {
    let set = |v: f64| unsafe { _mm256_set1_pd(v) };
    let (h00, h01, h10, h11) = (set(h[0]), set(h[1]), set(h[2]), set(h[3]));
    let spin = set(c.spin);
    let kperm = unsafe { _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7) };
    let (pi, pj, pk) = (pairs.i, pairs.j, pairs.k);
    let bp = body.as_ptr();
    let mut p = base;
    while p < end {
        // SAFETY: p + 3 < np, every array has np entries and every pair
        // index is < n (checked), o + 3 < BLOCK.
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
            let o = p - base;
            let st = |a: &mut [f64; BLOCK], v| _mm256_storeu_pd(a.as_mut_ptr().add(o), v);
            st(&mut block.lx, lx);
            st(&mut block.ly, ly);
            st(&mut block.dvx, _mm256_sub_pd(vxj, vxi));
            st(&mut block.dvy, _mm256_sub_pd(vyj, vyi));
            st(&mut block.wi, _mm256_add_pd(wi, spin));
            st(&mut block.wj, _mm256_add_pd(wj, spin));
            st(&mut block.ri, ri);
            st(&mut block.rj, rj);
        }
        p += 4;
    }
}

/// Per pair of a group of four, the rows (f_x, f_y, t_i, t_j): disk i
/// loses (f_x, f_y, t_i), disk j gains (f_x, f_y, t_j).
#[inline(always)]
pub(super) unsafe fn rows4(fx: __m256d, fy: __m256d, ti: __m256d, tj: __m256d) -> [__m256d; 4] {
    // SAFETY: register operations only (AVX).
    unsafe {
        let u0 = _mm256_unpacklo_pd(fx, fy);
        let u1 = _mm256_unpackhi_pd(fx, fy);
        let u2 = _mm256_unpacklo_pd(ti, tj);
        let u3 = _mm256_unpackhi_pd(ti, tj);
        [
            _mm256_permute2f128_pd::<0x20>(u0, u2),
            _mm256_permute2f128_pd::<0x20>(u1, u3),
            _mm256_permute2f128_pd::<0x31>(u0, u2),
            _mm256_permute2f128_pd::<0x31>(u1, u3),
        ]
    }
}

/// Adds the rows of pairs `p..p + 4` to `acc` (base `ap`), in pair order.
#[inline(always)]
pub(super) unsafe fn scatter4(ap: *mut f64, pi: &[u32], pj: &[u32], p: usize, rows: [__m256d; 4]) {
    // SAFETY: the caller checked that every pair index is < n ≤ acc.len().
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

/// See the module doc. Same contract as [`super::force_pass`].
#[target_feature(enable = "avx2")]
pub(super) unsafe fn force_pass<W: ContactLaw>(
    law: &W,
    block: &mut Block,
    body: &[Body],
    acc: &mut [[f64; 4]],
    pairs: &mut PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
) -> (u64, u64) {
    check(body, acc, pairs);
    let np = pairs.i.len();
    // The read-only arrays as locals (shared borrows that outlive the
    // reborrows of `pairs` below), so that their bases stay in registers.
    let (pi, pj) = (pairs.i, pairs.j);
    let (kn_a, kt_a, an_a, at_a) = (pairs.kn, pairs.kt, pairs.an, pairs.at);
    let set = F64x4::splat;
    let l = c.l.map(set);
    let dt = set(c.dt);
    let code = |s: PairState| _mm256_set1_epi64x(s as i64);
    let (open_code, bonded_code, fric_code) = (
        code(PairState::Open),
        code(PairState::Bonded),
        code(PairState::Frictional),
    );
    let ap = acc.as_mut_ptr() as *mut f64;
    let (mut tension, mut shear) = (0u64, 0u64);
    let groups = np / 4 * 4;
    let mut base = 0;
    while base < groups {
        let end = groups.min(base + BLOCK);
        // Two loops rather than one long one: each iteration's dependency
        // chain stays shorter, so that more iterations are in flight (it
        // matters most when a sibling hyperthread halves the reorder
        // buffer). Phase 1: gather the block.
        // SAFETY: checked above; base..end is within 0..groups.
        unsafe { gather(block, body, pairs, h, c, base, end) };
        // Phase 2: the law, per group of four, and the scatter of its
        // forces (a group with a rare pair through the portable scatter
        // there, so forces still reach `acc` in pair order). The mutable
        // arrays as raw pointers, taken again after each use of `pairs` by
        // the portable path.
        let mut fsp = pairs.fsv.as_mut_ptr();
        let mut fnp = pairs.fnv.as_mut_ptr();
        let mut stp = pairs.state.as_ptr() as *const u8;
        let mut bdp = pairs.bond.as_mut_ptr() as *mut f64;
        let mut p = base;
        while p < end {
            let o = p - base;
            // SAFETY: p + 3 < groups ≤ np (every array has np entries),
            // o + 3 < BLOCK.
            let done = unsafe {
                let lb = |a: &[f64; BLOCK]| F64x4(_mm256_loadu_pd(a.as_ptr().add(o)));
                let g = Gathered {
                    lx: lb(&block.lx),
                    ly: lb(&block.ly),
                    dvx: lb(&block.dvx),
                    dvy: lb(&block.dvy),
                    wi: lb(&block.wi),
                    wj: lb(&block.wj),
                    ri: lb(&block.ri),
                    rj: lb(&block.rj),
                };
                let ld = |a: *const f64| F64x4(_mm256_loadu_pd(a.add(p)));
                let st = _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(
                    (stp.add(p) as *const i32).read_unaligned(),
                ));
                let is = |c| F64x4(_mm256_castsi256_pd(_mm256_cmpeq_epi64(st, c)));
                let pin = LanePair {
                    kn: ld(kn_a.as_ptr()),
                    kt: ld(kt_a.as_ptr()),
                    an: ld(an_a.as_ptr()),
                    at: ld(at_a.as_ptr()),
                    fs0: ld(fsp),
                    fn0: ld(fnp),
                    bond: if W::BOND_STATE {
                        let r = |q: usize| _mm256_loadu_pd(bdp.add(4 * (p + q)));
                        rows4(r(0), r(1), r(2), r(3)).map(F64x4)
                    } else {
                        [F64x4::splat(0.0); 4]
                    },
                    open: is(open_code),
                    bonded: is(bonded_code),
                    frictional: is(fric_code),
                };
                let out = pair(law, l, dt, &g, &pin);
                if out.rare.none() {
                    _mm256_storeu_pd(fsp.add(p), out.fs_store.0);
                    _mm256_storeu_pd(fnp.add(p), out.fn_store.0);
                    if W::BOND_STATE {
                        let [b0, b1, b2, b3] = out.bond_store.map(|v| v.0);
                        for (q, r) in rows4(b0, b1, b2, b3).into_iter().enumerate() {
                            _mm256_storeu_pd(bdp.add(4 * (p + q)), r);
                        }
                    }
                    // An open pair's force is +0, and adding +0 to an
                    // accumulator is exact (a sum that starts at +0 is
                    // never −0).
                    let rows = rows4(out.fx.0, out.fy.0, out.ti.0, out.tj.0);
                    scatter4(ap, pi, pj, p, rows);
                    true
                } else {
                    // The lanes' outputs go to the block, where the
                    // portable scatter takes them (the same bits as the
                    // portable computation of these pairs would give).
                    let sb = |a: &mut [f64; BLOCK], v: F64x4| {
                        _mm256_storeu_pd(a.as_mut_ptr().add(o), v.0)
                    };
                    sb(&mut block.fx, out.fx);
                    sb(&mut block.fy, out.fy);
                    sb(&mut block.ti, out.ti);
                    sb(&mut block.tj, out.tj);
                    sb(&mut block.fsv, out.fs_store);
                    sb(&mut block.fnv, out.fn_store);
                    if W::BOND_STATE {
                        let [b0, b1, b2, b3] = out.bond_store.map(|v| v.0);
                        for (q, r) in rows4(b0, b1, b2, b3).into_iter().enumerate() {
                            _mm256_storeu_pd(block.bond[o + q].as_mut_ptr(), r);
                        }
                    }
                    let bits = _mm256_movemask_pd(out.rare.0);
                    for q in 0..4 {
                        block.rare[o + q] = (bits >> q) & 1 == 1;
                    }
                    false
                }
            };
            if !done {
                // The group in pair order: its rare pairs by the scalar
                // law, the others from the lanes (the groups before are
                // scattered already).
                let (t, s) = portable::scatter(law, block, acc, pairs, c, p, p - base, 4);
                tension += t;
                shear += s;
                fsp = pairs.fsv.as_mut_ptr();
                fnp = pairs.fnv.as_mut_ptr();
                stp = pairs.state.as_ptr() as *const u8;
                bdp = pairs.bond.as_mut_ptr() as *mut f64;
            }
            p += 4;
        }
        base = end;
    }
    let (t, s) = portable::range(law, block, body, acc, pairs, h, c, groups, np);
    (tension + t, shear + s)
}
