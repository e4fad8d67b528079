//! Lanes: the arithmetic the pair physics is written in, once, for one pair
//! (`f64`), four pairs (AVX2, [`F64x4`]) or eight pairs (AVX-512, [`F64x8`]).
//!
//! Every implementation does the same IEEE operation per lane (no fused
//! multiply-add), so a function written against [`Lane`] gives the same
//! bits in every width. `min` and `max` follow the x86 rule
//! (`min(a, b) = if a < b { a } else { b }`, the second operand when either
//! is NaN) in every width, `f64` included; the kernel sends a lane with a
//! NaN to the scalar law, so that the rule never reaches a result.

/// A mask of lanes (the result of a comparison).
pub trait Mask: Copy {
    /// Lanes set in both.
    fn and(self, o: Self) -> Self;
    /// Lanes set in either.
    fn or(self, o: Self) -> Self;
    /// Lanes set in `o` and not in `self`.
    fn andnot(self, o: Self) -> Self;
    /// True when no lane is set.
    fn none(self) -> bool;
}

/// Values of one or more pairs, one per lane.
pub trait Lane: Copy {
    /// The comparison result.
    type M: Mask;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// a + b.
    fn add(self, o: Self) -> Self;
    /// a − b.
    fn sub(self, o: Self) -> Self;
    /// a · b.
    fn mul(self, o: Self) -> Self;
    /// a / b.
    fn div(self, o: Self) -> Self;
    /// √a.
    fn sqrt(self) -> Self;
    /// −a (the sign bit flipped).
    fn neg(self) -> Self;
    /// |a| (the sign bit cleared).
    fn abs(self) -> Self;
    /// `if a < b { a } else { b }`.
    fn min(self, o: Self) -> Self;
    /// `if a > b { a } else { b }`.
    fn max(self, o: Self) -> Self;
    /// a ≤ b (false with a NaN).
    fn le(self, o: Self) -> Self::M;
    /// a ≥ b (false with a NaN).
    fn ge(self, o: Self) -> Self::M;
    /// a or b is NaN.
    fn unord(self, o: Self) -> Self::M;
    /// `t` where `m` is set, else `f`.
    fn select(m: Self::M, t: Self, f: Self) -> Self;
    /// +0 where `m` is set, else `self`.
    fn zero_where(self, m: Self::M) -> Self;
}

impl Mask for bool {
    #[inline(always)]
    fn and(self, o: bool) -> bool {
        self & o
    }
    #[inline(always)]
    fn or(self, o: bool) -> bool {
        self | o
    }
    #[inline(always)]
    fn andnot(self, o: bool) -> bool {
        !self & o
    }
    #[inline(always)]
    fn none(self) -> bool {
        !self
    }
}

impl Lane for f64 {
    type M = bool;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn add(self, o: f64) -> f64 {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: f64) -> f64 {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: f64) -> f64 {
        self * o
    }
    #[inline(always)]
    fn div(self, o: f64) -> f64 {
        self / o
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn neg(self) -> f64 {
        -self
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn min(self, o: f64) -> f64 {
        if self < o { self } else { o }
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        if self > o { self } else { o }
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    fn ge(self, o: f64) -> bool {
        self >= o
    }
    #[inline(always)]
    fn unord(self, o: f64) -> bool {
        self.is_nan() | o.is_nan()
    }
    #[inline(always)]
    fn select(m: bool, t: f64, f: f64) -> f64 {
        if m { t } else { f }
    }
    #[inline(always)]
    fn zero_where(self, m: bool) -> f64 {
        if m { 0.0 } else { self }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{F64x4, F64x8, M8};

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The x86 lanes. Their methods are plain (not `target_feature`)
    //! functions marked `inline(always)`: they are only called from the
    //! kernels compiled with `#[target_feature(enable = "avx2")]` or
    //! `"avx512f"`, into which they inline, and only after the CPU was
    //! found to have the feature.
    use super::{Lane, Mask};
    use std::arch::x86_64::*;

    /// Four f64 lanes in an AVX register.
    #[derive(Clone, Copy)]
    pub(crate) struct F64x4(pub __m256d);

    impl Mask for F64x4 {
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            // SAFETY (all methods): AVX2 is present whenever these run (module doc).
            F64x4(unsafe { _mm256_and_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_or_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn andnot(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_andnot_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn none(self) -> bool {
            unsafe { _mm256_movemask_pd(self.0) == 0 }
        }
    }

    impl Lane for F64x4 {
        type M = F64x4;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            F64x4(unsafe { _mm256_set1_pd(v) })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_add_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_sub_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_mul_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_div_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F64x4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn neg(self) -> Self {
            F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_min_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_max_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn ge(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn unord(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Self, t: Self, f: Self) -> Self {
            F64x4(unsafe { _mm256_blendv_pd(f.0, t.0, m.0) })
        }
        #[inline(always)]
        fn zero_where(self, m: Self) -> Self {
            F64x4(unsafe { _mm256_andnot_pd(m.0, self.0) })
        }
    }

    /// Eight f64 lanes in an AVX-512 register; masks are `__mmask8`.
    #[derive(Clone, Copy)]
    pub(crate) struct F64x8(pub __m512d);

    /// An AVX-512 lane mask.
    #[derive(Clone, Copy)]
    pub(crate) struct M8(pub __mmask8);

    impl Mask for M8 {
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            M8(self.0 & o.0)
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            M8(self.0 | o.0)
        }
        #[inline(always)]
        fn andnot(self, o: Self) -> Self {
            M8(!self.0 & o.0)
        }
        #[inline(always)]
        fn none(self) -> bool {
            self.0 == 0
        }
    }

    impl Lane for F64x8 {
        type M = M8;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            // SAFETY (all methods): AVX-512F is present whenever these run.
            F64x8(unsafe { _mm512_set1_pd(v) })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            F64x8(unsafe { _mm512_add_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            F64x8(unsafe { _mm512_sub_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            F64x8(unsafe { _mm512_mul_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            F64x8(unsafe { _mm512_div_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F64x8(unsafe { _mm512_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn neg(self) -> Self {
            let s = unsafe { _mm512_set1_epi64(i64::MIN) };
            F64x8(unsafe { _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(self.0), s)) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F64x8(unsafe { _mm512_abs_pd(self.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            F64x8(unsafe { _mm512_min_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            F64x8(unsafe { _mm512_max_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> M8 {
            M8(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn ge(self, o: Self) -> M8 {
            M8(unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn unord(self, o: Self) -> M8 {
            M8(unsafe { _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: M8, t: Self, f: Self) -> Self {
            F64x8(unsafe { _mm512_mask_blend_pd(m.0, f.0, t.0) })
        }
        #[inline(always)]
        fn zero_where(self, m: M8) -> Self {
            F64x8(unsafe { _mm512_maskz_mov_pd(!m.0, self.0) })
        }
    }
}
