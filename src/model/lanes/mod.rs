//! Lane-parallel `f64` arithmetic for the stance kernel: the kernel is written once over
//! [`Real`], and runs on plain `f64` (one jump), on [`avx2::F64x4`] (four jumps in lock-step),
//! on [`pair::Pair`]`<F64x4>` (two such groups stepped as one) or on [`avx512::F64x8`].
//!
//! Every operation here is an IEEE-754 operation that rounds the same in a vector lane as in a
//! scalar register (add, sub, mul, div, sqrt, compare, select, sign flips; never a fused
//! multiply-add), so one jump gives the same bits whichever lane width computes it.
//! [`acos_with`], [`asin_with`] and [`angle_of`] (an atan2 of unit vectors) are written
//! from those operations for the same reason: libm's `acos`, `asin` and `atan2` are scalar
//! calls with no vector form.
//!
//! By file: the trait here; `scalar` (the `f64` reference), `avx2`, `avx512` and `pair`
//! (its lane types; `vector`, what the two x86 ones write alike); `maths` (`acos`, `asin`, `angle_of`); `tests` (every lane type against
//! the reference, the maths against libm).

use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

#[cfg(target_arch = "x86_64")]
#[macro_use]
mod vector;
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512;
mod maths;
pub(crate) mod pair;
mod scalar;
#[cfg(test)]
mod tests;

#[cfg(test)]
pub(crate) use maths::acos;
pub(crate) use maths::{Constants, acos_positive, acos_with, angle_of, asin_with};

/// The widest lane type's width.
pub(crate) const MAX_LANES: usize = 8;

/// One or more `f64` lanes.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A per-lane truth value.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + BitXor<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// Number of lanes (at most [`MAX_LANES`]).
    const LANES: usize;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// Lane `i` is `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// `self` with lane `i` replaced by `x`.
    fn with_lane(self, i: usize, x: f64) -> Self;
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// |x| (clears the sign bit).
    fn abs(self) -> Self;
    /// `self < other` (false for NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// `self <= other` (false for NaN).
    fn le(self, other: Self) -> Self::Mask;
    /// `self > other` (false for NaN).
    fn gt(self, other: Self) -> Self::Mask;
    /// `self >= other` (false for NaN).
    fn ge(self, other: Self) -> Self::Mask;
    /// `yes` where `mask` holds, else `no`.
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self;
    /// Bit `i` set where lane `i` of `mask` holds.
    fn bits(mask: Self::Mask) -> u32;
    /// A mask kept as lanes, each [`TRUE_LANE`] or +0 (a per-leg constant): where masks are
    /// vectors, no instruction at all, where a compare would be one a step.
    fn mask_of(x: Self) -> Self::Mask;
    /// [`Real::select`] of two values known ahead, given also `flip`, their bitwise
    /// difference ([`flip`]): where masks are vectors, `no ^ (mask & flip)` — an and and an
    /// xor, where a blend costs more micro-operations on some cores. The same bits as
    /// `select(mask, yes, no)`.
    #[inline(always)]
    fn select_flip(mask: Self::Mask, yes: Self, no: Self, flip: Self) -> Self {
        let _ = flip;
        Self::select(mask, yes, no)
    }
    /// Whether `mask` holds in every lane.
    #[inline(always)]
    fn all(mask: Self::Mask) -> bool {
        Self::bits(mask) == (1 << Self::LANES) - 1
    }
    /// `self > other ? self : other` (so `other` when either is NaN): x86's `max`, one
    /// instruction where a compare and a blend would be two.
    #[inline(always)]
    fn max_gt(self, other: Self) -> Self {
        Self::select(self.gt(other), self, other)
    }
    /// `self < other ? self : other` (so `other` when either is NaN): x86's `min`.
    #[inline(always)]
    fn min_lt(self, other: Self) -> Self {
        Self::select(self.lt(other), self, other)
    }
    /// `x` where `mask` holds, else +0: a bitwise and where lanes are vectors.
    #[inline(always)]
    fn keep(mask: Self::Mask, x: Self) -> Self {
        Self::select(mask, x, Self::splat(0.0))
    }
}

/// A lane of [`Real::mask_of`] that holds: every bit set (a NaN, only ever used bitwise).
pub(crate) const TRUE_LANE: f64 = f64::from_bits(u64::MAX);

/// The bitwise difference `yes ^ no` that [`Real::select_flip`] takes (as an `f64` whose bits
/// are those of the difference: a value only ever used bitwise).
pub(crate) fn flip(yes: f64, no: f64) -> f64 {
    f64::from_bits(yes.to_bits() ^ no.to_bits())
}
