//! Two lane groups stepped as one: every operation of [`Real`] on `V` done on both halves,
//! lanes `0..V::LANES` in the first and the rest in the second. It is the same operations
//! on the same values as `V` lane by lane, so the same bits; what changes is that each
//! step has twice the independent work, in the order the kernel writes it, for the
//! out-of-order window to overlap. The kernel uses it where the pose's chain is long (see
//! `kernel::run_avx2`).

use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

use super::Real;

/// Two groups of lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pair<V>(V, V);

/// Their masks.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PairMask<M>(M, M);

macro_rules! both {
    ($ty:ident: $($trait:ident $f:ident),*) => {$(
        impl<V: $trait<Output = V>> $trait for $ty<V> {
            type Output = $ty<V>;
            #[inline(always)]
            fn $f(self, other: Self) -> Self {
                $ty(self.0.$f(other.0), self.1.$f(other.1))
            }
        }
    )*};
}
both!(Pair: Add add, Sub sub, Mul mul, Div div);
both!(PairMask: BitAnd bitand, BitOr bitor, BitXor bitxor);

impl<V: Neg<Output = V>> Neg for Pair<V> {
    type Output = Pair<V>;
    #[inline(always)]
    fn neg(self) -> Self {
        Pair(-self.0, -self.1)
    }
}

impl<M: Not<Output = M>> Not for PairMask<M> {
    type Output = PairMask<M>;
    #[inline(always)]
    fn not(self) -> Self {
        PairMask(!self.0, !self.1)
    }
}

/// `V`'s method on each half: lanes (`$f(self, other…)` → `Pair`), compares (→
/// `PairMask`).
macro_rules! halves {
    ($($f:ident($($arg:ident),*) -> Pair;)*) => {$(
        #[inline(always)]
        fn $f(self $(, $arg: Self)*) -> Self {
            Pair(self.0.$f($($arg.0),*), self.1.$f($($arg.1),*))
        }
    )*};
    ($($f:ident($arg:ident) -> Mask;)*) => {$(
        #[inline(always)]
        fn $f(self, $arg: Self) -> Self::Mask {
            PairMask(self.0.$f($arg.0), self.1.$f($arg.1))
        }
    )*};
}

impl<V: Real> Real for Pair<V> {
    type Mask = PairMask<V::Mask>;
    const LANES: usize = 2 * V::LANES;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Pair(V::splat(x), V::splat(x))
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let first = V::from_fn(&mut f);
        Pair(first, V::from_fn(|i| f(i + V::LANES)))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        if i < V::LANES {
            self.0.lane(i)
        } else {
            self.1.lane(i - V::LANES)
        }
    }
    #[inline(always)]
    fn with_lane(self, i: usize, x: f64) -> Self {
        if i < V::LANES {
            Pair(self.0.with_lane(i, x), self.1)
        } else {
            Pair(self.0, self.1.with_lane(i - V::LANES, x))
        }
    }
    halves! {
        sqrt() -> Pair;
        abs() -> Pair;
        max_gt(other) -> Pair;
        min_lt(other) -> Pair;
    }
    halves! {
        lt(other) -> Mask;
        le(other) -> Mask;
        gt(other) -> Mask;
        ge(other) -> Mask;
    }
    #[inline(always)]
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self {
        Pair(
            V::select(mask.0, yes.0, no.0),
            V::select(mask.1, yes.1, no.1),
        )
    }
    #[inline(always)]
    fn select_flip(mask: Self::Mask, yes: Self, no: Self, flip: Self) -> Self {
        Pair(
            V::select_flip(mask.0, yes.0, no.0, flip.0),
            V::select_flip(mask.1, yes.1, no.1, flip.1),
        )
    }
    #[inline(always)]
    fn keep(mask: Self::Mask, x: Self) -> Self {
        Pair(V::keep(mask.0, x.0), V::keep(mask.1, x.1))
    }
    #[inline(always)]
    fn bits(mask: Self::Mask) -> u32 {
        V::bits(mask.0) | (V::bits(mask.1) << V::LANES)
    }
    #[inline(always)]
    fn all(mask: Self::Mask) -> bool {
        V::all(mask.0) && V::all(mask.1)
    }
    #[inline(always)]
    fn mask_of(x: Self) -> Self::Mask {
        PairMask(V::mask_of(x.0), V::mask_of(x.1))
    }
}
