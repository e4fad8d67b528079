//! The AVX-512 force pass: the AVX2 pass with the pair physics on
//! [`F64x8`] lanes, eight pairs per group. The gather phase and the
//! scatter are the AVX2 ones (two groups of four per group of eight, in
//! pair order); a group of eight that holds a rare pair is redone by
//! [`portable::range`], as is the tail. Same bits as every other path.

use super::avx2::{check, gather, rows4, scatter4};
use super::lane::{F64x8, Lane, M8, Mask};
use super::{BLOCK, Block, Body, Consts, Gathered, PairsMut, pair, portable};
use crate::contacts::PairState;
use crate::laws::{ContactLaw, LanePair};
use std::arch::x86_64::*;

/// See the module doc. Same contract as [`super::force_pass`].
#[target_feature(enable = "avx512f,avx2")]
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
    let (pi, pj) = (pairs.i, pairs.j);
    let (kn_a, kt_a, an_a, at_a) = (pairs.kn, pairs.kt, pairs.an, pairs.at);
    let set = F64x8::splat;
    let l = c.l.map(set);
    let dt = set(c.dt);
    let code = |s: PairState| _mm512_set1_epi64(s as i64);
    let (open_code, bonded_code, fric_code) = (
        code(PairState::Open),
        code(PairState::Bonded),
        code(PairState::Frictional),
    );
    let ap = acc.as_mut_ptr() as *mut f64;
    let (mut tension, mut shear) = (0u64, 0u64);
    let groups = np / 8 * 8;
    let mut base = 0;
    while base < groups {
        let end = groups.min(base + BLOCK);
        // SAFETY: checked above; base..end is within 0..groups.
        unsafe { gather(block, body, pairs, h, c, base, end) };
        let mut fsp = pairs.fsv.as_mut_ptr();
        let mut fnp = pairs.fnv.as_mut_ptr();
        let mut stp = pairs.state.as_ptr() as *const u8;
        let mut bdp = pairs.bond.as_mut_ptr() as *mut f64;
        let mut p = base;
        while p < end {
            let o = p - base;
            // SAFETY: p + 7 < groups ≤ np (every array has np entries),
            // o + 7 < BLOCK.
            let done = unsafe {
                let lb = |a: &[f64; BLOCK]| F64x8(_mm512_loadu_pd(a.as_ptr().add(o)));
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
                let ld = |a: *const f64| F64x8(_mm512_loadu_pd(a.add(p)));
                let st = _mm512_cvtepu8_epi64(_mm_loadl_epi64(stp.add(p) as *const __m128i));
                let is = |c| M8(_mm512_cmpeq_epi64_mask(st, c));
                let pin = LanePair {
                    kn: ld(kn_a.as_ptr()),
                    kt: ld(kt_a.as_ptr()),
                    an: ld(an_a.as_ptr()),
                    at: ld(at_a.as_ptr()),
                    fs0: ld(fsp),
                    fn0: ld(fnp),
                    bond: if W::BOND_STATE {
                        let r = |q: usize| _mm256_loadu_pd(bdp.add(4 * (p + q)));
                        let lo = rows4(r(0), r(1), r(2), r(3));
                        let hi = rows4(r(4), r(5), r(6), r(7));
                        [0, 1, 2, 3].map(|c| {
                            F64x8(_mm512_insertf64x4::<1>(
                                _mm512_castpd256_pd512(lo[c]),
                                hi[c],
                            ))
                        })
                    } else {
                        [F64x8::splat(0.0); 4]
                    },
                    open: is(open_code),
                    bonded: is(bonded_code),
                    frictional: is(fric_code),
                };
                let out = pair(law, l, dt, &g, &pin);
                if out.rare.none() {
                    _mm512_storeu_pd(fsp.add(p), out.fs_store.0);
                    _mm512_storeu_pd(fnp.add(p), out.fn_store.0);
                    let lo = |v: F64x8| _mm512_castpd512_pd256(v.0);
                    let hi = |v: F64x8| _mm512_extractf64x4_pd::<1>(v.0);
                    if W::BOND_STATE {
                        let b = out.bond_store;
                        let rows = rows4(lo(b[0]), lo(b[1]), lo(b[2]), lo(b[3]));
                        for (q, r) in rows.into_iter().enumerate() {
                            _mm256_storeu_pd(bdp.add(4 * (p + q)), r);
                        }
                        let rows = rows4(hi(b[0]), hi(b[1]), hi(b[2]), hi(b[3]));
                        for (q, r) in rows.into_iter().enumerate() {
                            _mm256_storeu_pd(bdp.add(4 * (p + 4 + q)), r);
                        }
                    }
                    let rows = rows4(lo(out.fx), lo(out.fy), lo(out.ti), lo(out.tj));
                    scatter4(ap, pi, pj, p, rows);
                    let rows = rows4(hi(out.fx), hi(out.fy), hi(out.ti), hi(out.tj));
                    scatter4(ap, pi, pj, p + 4, rows);
                    true
                } else {
                    false
                }
            };
            if !done {
                let (t, s) = portable::range(law, block, body, acc, pairs, h, c, p, p + 8);
                tension += t;
                shear += s;
                fsp = pairs.fsv.as_mut_ptr();
                fnp = pairs.fnv.as_mut_ptr();
                stp = pairs.state.as_ptr() as *const u8;
                bdp = pairs.bond.as_mut_ptr() as *mut f64;
            }
            p += 8;
        }
        base = end;
    }
    let (t, s) = portable::range(law, block, body, acc, pairs, h, c, groups, np);
    (tension + t, shear + s)
}
