//! The integration of the disks (`docs/model.md`, "Damping and
//! integration"): explicit central differences on the fluctuating motion
//! with Cundall's local non-viscous damping, per component,
//! a ← a (1 − α sgn(a (ṽ + a dt/2))), then ṽ ← ṽ + a dt,
//! x ← x + (L x + ṽ) dt, θ ← θ + (ω̃ + ω_L) dt. A portable loop and an AVX2
//! one (same operations, same bits); the AVX2 one also zeroes the force
//! rows it reads and makes the disk part of the next step's skin test.

use super::Body;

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

/// The portable integration of the disks: `acc` holds force (x, y) and
/// torque per disk, `rot` the rotations.
pub(crate) fn portable(body: &mut [Body], acc: &[[f64; 4]], rot: &mut [f64], m: &Motion) {
    let dt = m.dt;
    let [l00, l01, l10, l11] = m.l;
    let n = body.len();
    // 1 − α sign(s) for s > 0, s < 0 (bitwise what the formula gives).
    let (f_pos, f_neg) = (1.0 - m.alpha, 1.0 + m.alpha);
    let damp = |a: f64, v: f64| -> f64 {
        let s = a * (v + 0.5 * dt * a);
        let f = if s > 0.0 {
            f_pos
        } else if s < 0.0 {
            f_neg
        } else {
            1.0
        };
        a * f
    };
    let rot = &mut rot[..n];
    let acc = &acc[..n];
    for (i, b) in body.iter_mut().enumerate() {
        let ax = damp(acc[i][0] * b.inv_m, b.vx);
        let ay = damp(acc[i][1] * b.inv_m, b.vy);
        let aw = damp(acc[i][2] * b.inv_i, b.w);
        b.vx += ax * dt;
        b.vy += ay * dt;
        b.w += aw * dt;
        let (x, y) = (b.x, b.y);
        b.x = x + (l00 * x + l01 * y + b.vx) * dt;
        b.y = y + (l10 * x + l11 * y + b.vy) * dt;
        rot[i] += (b.w + m.spin) * dt;
    }
}

/// The integration of [`portable`] (same operations, same bits) with
/// AVX2, one disk per iteration. With `reference` = (F row-major, the
/// positions at the last build) it also returns max |x − F x_ref|² over the
/// new positions (the disk part of the Verlet skin test); 0 otherwise.
/// Leaves the first `body.len()` rows of `acc` zero (each is zeroed once
/// read), ready for the next force pass.
/// Only to be called when [`super::has_avx2`] is true.
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx2(
    body: &mut [Body],
    acc: &mut [[f64; 4]],
    rot: &mut [f64],
    m: &Motion,
    reference: Option<([f64; 4], &[[f64; 2]])>,
) -> f64 {
    assert!(super::has_avx2());
    // SAFETY: the CPU has AVX2 (asserted).
    unsafe { x86::integrate(body, acc, rot, m, reference) }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Body, Motion};
    use std::arch::x86_64::*;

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

    /// See [`super::avx2`].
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
