//! Eight `f64` lanes in one AVX-512 register, under the same rules as [`avx2`](super::avx2)
//! (`avx512f` instead of `avx2`).

use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

use super::Real;

/// Eight lanes of `f64`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct F64x8(__m512d);

/// Eight lane masks, one bit each.
#[derive(Clone, Copy, Debug)]
pub(crate) struct M64x8(__mmask8);

arithmetic!(
    F64x8,
    _mm512_add_pd,
    _mm512_sub_pd,
    _mm512_mul_pd,
    _mm512_div_pd
);

impl BitAnd for M64x8 {
    type Output = M64x8;
    #[inline(always)]
    fn bitand(self, other: M64x8) -> M64x8 {
        M64x8(self.0 & other.0)
    }
}
impl BitOr for M64x8 {
    type Output = M64x8;
    #[inline(always)]
    fn bitor(self, other: M64x8) -> M64x8 {
        M64x8(self.0 | other.0)
    }
}
impl BitXor for M64x8 {
    type Output = M64x8;
    #[inline(always)]
    fn bitxor(self, other: M64x8) -> M64x8 {
        M64x8(self.0 ^ other.0)
    }
}
impl Not for M64x8 {
    type Output = M64x8;
    #[inline(always)]
    fn not(self) -> M64x8 {
        M64x8(!self.0)
    }
}

impl Neg for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn neg(self) -> F64x8 {
        // SAFETY: see the module documentation.
        F64x8(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        })
    }
}

array_casts!(F64x8, __m512d, 8);

impl Real for F64x8 {
    type Mask = M64x8;
    const LANES: usize = 8;

    #[inline(always)]
    fn splat(x: f64) -> F64x8 {
        // SAFETY: see the module documentation.
        F64x8(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn sqrt(self) -> F64x8 {
        // SAFETY: see the module documentation.
        F64x8(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> F64x8 {
        // SAFETY: see the module documentation.
        F64x8(unsafe { _mm512_abs_pd(self.0) })
    }
    lanes_and_compares!(F64x8, M64x8, _mm512_cmp_pd_mask);
    #[inline(always)]
    fn select(mask: M64x8, yes: F64x8, no: F64x8) -> F64x8 {
        // SAFETY: see the module documentation.
        F64x8(unsafe { _mm512_mask_blend_pd(mask.0, no.0, yes.0) })
    }
    #[inline(always)]
    fn mask_of(x: F64x8) -> M64x8 {
        // SAFETY: see the module documentation.
        M64x8(unsafe {
            let bits = _mm512_castpd_si512(x.0);
            _mm512_test_epi64_mask(bits, bits)
        })
    }
    #[inline(always)]
    fn bits(mask: M64x8) -> u32 {
        u32::from(mask.0)
    }
    #[inline(always)]
    fn max_gt(self, other: F64x8) -> F64x8 {
        // SAFETY: see the module documentation. VMAXPD is `a > b ? a : b`.
        F64x8(unsafe { _mm512_max_pd(self.0, other.0) })
    }
    #[inline(always)]
    fn min_lt(self, other: F64x8) -> F64x8 {
        // SAFETY: see the module documentation. VMINPD is `a < b ? a : b`.
        F64x8(unsafe { _mm512_min_pd(self.0, other.0) })
    }
    #[inline(always)]
    fn keep(mask: M64x8, x: F64x8) -> F64x8 {
        // SAFETY: see the module documentation. Zero-masking gives +0.
        F64x8(unsafe { _mm512_maskz_mov_pd(mask.0, x.0) })
    }
}
