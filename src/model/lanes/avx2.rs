//! Four `f64` lanes in one AVX register. Values of this type exist only inside functions
//! compiled with `#[target_feature(enable = "avx2")]`, which are called only after
//! `is_x86_feature_detected!("avx2")`; every method is `#[inline(always)]` so that it is
//! compiled inside them.

use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

use super::Real;

/// Four lanes of `f64`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct F64x4(__m256d);

/// Four lane masks (all bits set or clear).
#[derive(Clone, Copy, Debug)]
pub(crate) struct M64x4(__m256d);

arithmetic!(
    F64x4,
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    _mm256_div_pd
);
binary!(BitAnd, bitand, _mm256_and_pd, M64x4);
binary!(BitOr, bitor, _mm256_or_pd, M64x4);
binary!(BitXor, bitxor, _mm256_xor_pd, M64x4);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

impl Not for M64x4 {
    type Output = M64x4;
    #[inline(always)]
    fn not(self) -> M64x4 {
        // SAFETY: see the module documentation.
        M64x4(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
    }
}

array_casts!(F64x4, __m256d, 4);

impl Real for F64x4 {
    type Mask = M64x4;
    const LANES: usize = 4;

    #[inline(always)]
    fn splat(x: f64) -> F64x4 {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4 {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> F64x4 {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    lanes_and_compares!(F64x4, M64x4, _mm256_cmp_pd);
    #[inline(always)]
    fn select(mask: M64x4, yes: F64x4, no: F64x4) -> F64x4 {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_blendv_pd(no.0, yes.0, mask.0) })
    }
    #[inline(always)]
    fn select_flip(mask: M64x4, _: F64x4, no: F64x4, flip: F64x4) -> F64x4 {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_xor_pd(no.0, _mm256_and_pd(mask.0, flip.0)) })
    }
    #[inline(always)]
    fn mask_of(x: F64x4) -> M64x4 {
        M64x4(x.0)
    }
    #[inline(always)]
    fn bits(mask: M64x4) -> u32 {
        // SAFETY: see the module documentation.
        let bits = unsafe { _mm256_movemask_pd(mask.0) };
        bits.cast_unsigned()
    }
    #[inline(always)]
    fn max_gt(self, other: F64x4) -> F64x4 {
        // SAFETY: see the module documentation. MAXPD is `a > b ? a : b`.
        F64x4(unsafe { _mm256_max_pd(self.0, other.0) })
    }
    #[inline(always)]
    fn min_lt(self, other: F64x4) -> F64x4 {
        // SAFETY: see the module documentation. MINPD is `a < b ? a : b`.
        F64x4(unsafe { _mm256_min_pd(self.0, other.0) })
    }
    #[inline(always)]
    fn keep(mask: M64x4, x: F64x4) -> F64x4 {
        // SAFETY: see the module documentation. A clear mask gives +0.
        F64x4(unsafe { _mm256_and_pd(mask.0, x.0) })
    }
}
