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

use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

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
    /// xor, where a blend is three micro-operations and three cycles on Sapphire Rapids
    /// (`scripts/blend-cost.c`). The same bits as `select(mask, yes, no)`.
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

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> f64 {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn with_lane(self, _: usize, x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, other: f64) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: f64) -> bool {
        self <= other
    }
    #[inline(always)]
    fn gt(self, other: f64) -> bool {
        self > other
    }
    #[inline(always)]
    fn ge(self, other: f64) -> bool {
        self >= other
    }
    #[inline(always)]
    fn select(mask: bool, yes: f64, no: f64) -> f64 {
        if mask { yes } else { no }
    }

    #[inline(always)]
    fn mask_of(x: f64) -> bool {
        x.to_bits() != 0
    }

    #[inline(always)]
    fn bits(mask: bool) -> u32 {
        u32::from(mask)
    }
}

/// SLEEF's `xacos` coefficients: POLY4 (c₃..c₀) of the high, middle and low terms.
#[allow(
    clippy::excessive_precision,
    reason = "SLEEF's coefficients, as published"
)]
const ACOS: [f64; 12] = [
    0.316_158_765_065_393_462_8e-1,
    -0.158_191_824_332_999_664_3e-1,
    0.192_904_547_726_791_067_4e-1,
    0.660_607_747_627_717_061_0e-2,
    0.121_536_052_557_737_733_1e-1,
    0.138_871_518_450_160_921_8e-1,
    0.173_595_699_122_361_460_4e-1,
    0.223_717_618_193_204_834_1e-1,
    0.303_819_592_803_813_223_7e-1,
    0.446_428_568_137_710_243_8e-1,
    0.750_000_000_037_858_161_1e-1,
    0.166_666_666_666_649_754_3,
];

/// The constants of `acos`, `asin` and [`angle_of`] as lanes: their coefficients, then ½, 1,
/// 2, 4, √½, π/4, π/2 and π.
///
/// The kernel keeps one table in memory and hands the functions a reference the compiler
/// cannot see through ([`Constants::opaque`]): each coefficient is then an operand read from
/// memory inside the multiply or add that uses it, where a constant the compiler knows is
/// loaded into a register of its own first (a broadcast: one more instruction and one more
/// register each, some 20 a step on AVX2). Same values, same bits.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Constants<V> {
    acos: [V; 12],
    half: V,
    one: V,
    two: V,
    four: V,
    frac_1_sqrt_2: V,
    frac_pi_4: V,
    frac_pi_2: V,
    pi: V,
}

impl<V: Real> Constants<V> {
    /// The table.
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Constants {
            acos: ACOS.map(V::splat),
            half: V::splat(0.5),
            one: V::splat(1.0),
            two: V::splat(2.0),
            four: V::splat(4.0),
            frac_1_sqrt_2: V::splat(std::f64::consts::FRAC_1_SQRT_2),
            frac_pi_4: V::splat(std::f64::consts::FRAC_PI_4),
            frac_pi_2: V::splat(std::f64::consts::FRAC_PI_2),
            pi: V::splat(std::f64::consts::PI),
        }
    }

    /// 1, read from the table: a value the optimiser does not know to be 1 (see the type).
    #[inline(always)]
    pub(crate) fn one(&self) -> V {
        self.one
    }

    /// `self`, behind a reference whose target the optimiser does not know (see the type).
    #[inline(always)]
    pub(crate) fn opaque(&self) -> &Self {
        std::hint::black_box(self)
    }
}

/// [`acos_with`] on a table of its own: the form the tests call.
#[cfg(test)]
#[inline(always)]
pub(crate) fn acos<V: Real>(d: V) -> V {
    acos_signed(d, true, &Constants::new())
}

/// arccos on [−1, 1], within 3.5 ulp (SLEEF's `xacos` kernel with separate multiply and add):
/// acos d = π/2 − asin d for |d| < ½, else 2·asin √((1 − |d|)/2), asin by a degree-11
/// polynomial in x² (Estrin's scheme, short dependency chains). NaN outside [−1, 1]. Its
/// constants come from `k`.
#[inline(always)]
pub(crate) fn acos_with<V: Real>(d: V, k: &Constants<V>) -> V {
    acos_signed(d, true, k)
}

/// `acos` of a `d` known to be positive (or NaN): the same bits there, without the work
/// for negative arguments (what it returns for d ≤ 0 is unspecified). The kernel's equal
/// links have c = d/2l > 0 in every valid state, and an invalid state's pose is never used.
/// Its constants come from `k`.
///
/// With `skip_far`, where every lane is below ½ a branch skips the far branch's square root
/// and blends (the same bits): the divider is shared with the pose's own square roots and
/// divisions. It paid on the centred kernel (3 % on profile1-like genomes) and cost 7 % on
/// the offset foot's (`scripts/kernel-ab`, AVX2), where the branch splits a larger pose.
#[inline(always)]
pub(crate) fn acos_positive<V: Real>(d: V, k: &Constants<V>, skip_far: bool) -> V {
    if skip_far && V::all(d.lt(k.half)) {
        return k.frac_pi_2 - (d + asin_poly(d * d, d, k));
    }
    acos_signed(d, false, k)
}

/// `acos`, or [`acos_positive`] when not `signed` (a constant where it is called).
#[inline(always)]
fn acos_signed<V: Real>(d: V, signed: bool, k: &Constants<V>) -> V {
    let zero = V::splat(0.0);
    let a = if signed { d.abs() } else { d };
    let (small, x, u) = asin_kernel(d, a, k, true);
    // 2·(x + u) as a sum: the same bits, on an adder rather than a multiplier.
    let far = (x + u) + (x + u);
    if !signed {
        return V::select(small, k.frac_pi_2 - (x + u), far);
    }
    let negative = d.lt(zero);
    let near_zero = k.frac_pi_2 - (V::select(negative, -x, x) + V::select(negative, -u, u));
    let r = V::select(small, near_zero, far);
    V::select(!small & negative, k.pi - r, r)
}

/// arcsin on [−1, 1], within 3.5 ulp (SLEEF's `xasin`, the kernel [`acos_with`] shares, with
/// separate multiply and add): x + x³·P(x²) for |d| < ½, else π/2 − 2·asin √((1 − |d|)/2),
/// with the sign of d (asin(−0) = +0). NaN outside [−1, 1]. Its constants come from `k`.
#[inline(always)]
pub(crate) fn asin_with<V: Real>(d: V, k: &Constants<V>) -> V {
    let a = d.abs();
    let small = a.lt(k.half);
    // Where every lane is below ½ (the offset foot's sin φ nearly always is), the far
    // branch's square root and blends are skipped: the same bits.
    let r = if V::all(small) {
        a + asin_poly(d * d, a, k)
    } else {
        let (small, x, u) = asin_kernel(d, a, k, false);
        V::select(small, x + u, k.frac_pi_2 - ((x + u) + (x + u)))
    };
    V::select(d.lt(V::splat(0.0)), -r, r)
}

/// The angle of a unit vector, atan2(`sin`, `cos`) ∈ [−π, π], for `sin` and `cos` whose
/// squares sum to 1 to rounding (as the kernel's algebraic sines and cosines do), within
/// 4 ulp of libm's `atan2` (what it returns for a NaN is unspecified: the kernel discards an
/// invalid state's pose). No division and no square root: the vector is folded into the
/// first octant, where its angle ω ∈ [0, π/4] is asin of the smaller coordinate `lo`; from
/// ω = π/6 (lo = ½) it is turned back by π/4 first, sin(ω − π/4) = (lo − hi)·√½, so that
/// asin's argument v stays below ½, where SLEEF's asin is v + u, u its polynomial term
/// (and the turned angles, ω ≥ π/6, are large enough that the turn's roundings stay within
/// an ulp or two of them). Unfolding the octant (across the diagonal, the vertical and the
/// horizontal) makes the angle n·π/4 ± (v + u), n a whole number; n, the sign and
/// n·π/4 ± v come from the fold and the signs alone, beside the polynomial, and
/// (n·π/4 ± v) ± u is the one addition after it.
///
/// The polynomial is the kernel's longest chain (`kinematics::offset_equal`), so every
/// operation that can wait beside it does: v², which it needs first, is lo² or, turned,
/// (lo − hi)²/2 = ½ − lo·hi (lo² + hi² = 1 to rounding; v² only feeds the small term u),
/// both without waiting for v.
#[inline(always)]
pub(crate) fn angle_of<V: Real>(sin: V, cos: V, k: &Constants<V>) -> V {
    let zero = V::splat(0.0);
    let (a, b) = (sin.abs(), cos.abs());
    let (lo, hi) = (a.min_lt(b), a.max_gt(b));
    let turn = lo.ge(k.half);
    let v2 = V::select(turn, k.half - lo * hi, lo * lo);
    let v = V::select(turn, (lo - hi) * k.frac_1_sqrt_2, lo);
    // ω = n·π/4 + v + u with n = 1 where turned; π/2 − ω across the diagonal (steep), π −
    // that across the vertical (cos < 0), its negative across the horizontal (sin < 0).
    let (steep, west, south) = (a.gt(b), cos.lt(zero), sin.lt(zero));
    let n = V::keep(turn, k.one);
    let n = V::select(steep, k.two - n, n);
    let n = V::select(west, k.four - n, n);
    let n = V::select(south, -n, n);
    // ±v, and u of ±v: u is odd in v, so its sign follows.
    let v = V::select_flip(steep ^ west ^ south, -v, v, V::splat(-0.0));
    (n * k.frac_pi_4 + v) + asin_poly(v2, v, k)
}

/// SLEEF's asin kernel of `d` with |d| = `a`: whether |d| < ½, and x and u with
/// asin x = x + u, where x = |d| if so, else √((1 − |d|)/2); u = x³·P(x²), P of degree 11 in
/// x² (Estrin's scheme, short dependency chains).
///
/// Neither choice needs a blend (three micro-operations on recent Intel cores) where the
/// caller is `acos`:
/// - x² = min(d², (1 − |d|)/2), the same value: d² < ¼ ≤ (1 − |d|)/2 as computed where
///   |d| < ½, the reverse where |d| > ½, both ¼ at ½, and NaN (or negative, past 1) where
///   the far branch's value is;
/// - x = √x², where √(d²) = |d| exactly in binary floating point unless d² underflows
///   (|d| < 1.5·10⁻¹⁵⁴). There x + u < 10⁻¹⁵³, and `acos` takes π/2 − (x + u) = π/2 all
///   the same. `asin` returns x + u itself, so for it (`for_acos` false) x is |d| by a blend.
#[inline(always)]
fn asin_kernel<V: Real>(d: V, a: V, k: &Constants<V>, for_acos: bool) -> (V::Mask, V, V) {
    let small = a.lt(k.half);
    let x2 = (d * d).min_lt((k.one - a) * k.half);
    let x = if for_acos {
        x2.sqrt()
    } else {
        V::select(small, a, x2.sqrt())
    };
    (small, x, asin_poly(x2, x, k))
}

/// u = x³·P(x²) of [`asin_kernel`], for x and x² = `x2`.
#[inline(always)]
fn asin_poly<V: Real>(x2: V, x: V, k: &Constants<V>) -> V {
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let x16 = x8 * x8;
    // POLY4(x, x², c3..c0), POLY8(x, x², x⁴, c7..c0), POLY12(x, x², x⁴, x⁸, cb..c0) of SLEEF,
    // evaluated at x = x2.
    let c = &k.acos;
    let high = poly4(x2, x4, [c[0], c[1], c[2], c[3]]);
    let mid = poly4(x2, x4, [c[4], c[5], c[6], c[7]]);
    let low = poly4(x2, x4, [c[8], c[9], c[10], c[11]]);
    let u = x16 * high + (x8 * mid + low);
    u * (x2 * x)
}

/// SLEEF's POLY4: x²·(x·c₃ + c₂) + (x·c₁ + c₀), for x = `x` and x² = `x2`, with separate
/// multiply and add. (Helpers are functions, not closures: a closure is compiled without the
/// vector kernel's target features, and its intrinsics would become calls.)
#[inline(always)]
fn poly4<V: Real>(x: V, x2: V, [c3, c2, c1, c0]: [V; 4]) -> V {
    x2 * (x * c3 + c2) + (x * c1 + c0)
}

/// Four `f64` lanes in one AVX register. Values of this type exist only inside functions
/// compiled with `#[target_feature(enable = "avx2")]`, which are called only after
/// `is_x86_feature_detected!("avx2")`; every method is `#[inline(always)]` so that it is
/// compiled inside them.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

    use super::Real;

    /// Four lanes of `f64`.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x4(__m256d);

    /// Four lane masks (all bits set or clear).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct M64x4(__m256d);

    macro_rules! binary {
        ($trait:ident, $method:ident, $intrinsic:ident, $ty:ident) => {
            impl $trait for $ty {
                type Output = $ty;
                #[inline(always)]
                fn $method(self, other: $ty) -> $ty {
                    // SAFETY: see the module documentation (AVX is available).
                    $ty(unsafe { $intrinsic(self.0, other.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm256_add_pd, F64x4);
    binary!(Sub, sub, _mm256_sub_pd, F64x4);
    binary!(Mul, mul, _mm256_mul_pd, F64x4);
    binary!(Div, div, _mm256_div_pd, F64x4);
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

    impl F64x4 {
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            // SAFETY: a __m256d is four f64. A bit cast, no instruction: the kernel's cold
            // paths run this outside its target features.
            unsafe { std::mem::transmute::<__m256d, [f64; 4]>(self.0) }
        }
        #[inline(always)]
        fn from_array(lanes: [f64; 4]) -> F64x4 {
            // SAFETY: as in `to_array`.
            F64x4(unsafe { std::mem::transmute::<[f64; 4], __m256d>(lanes) })
        }
    }

    impl Real for F64x4 {
        type Mask = M64x4;
        const LANES: usize = 4;

        #[inline(always)]
        fn splat(x: f64) -> F64x4 {
            // SAFETY: see the module documentation.
            F64x4(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn from_fn(f: impl FnMut(usize) -> f64) -> F64x4 {
            F64x4::from_array(std::array::from_fn(f))
        }
        #[inline(always)]
        fn lane(self, i: usize) -> f64 {
            self.to_array()[i]
        }
        #[inline(always)]
        fn with_lane(self, i: usize, x: f64) -> F64x4 {
            let mut lanes = self.to_array();
            lanes[i] = x;
            F64x4::from_array(lanes)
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
        #[inline(always)]
        fn lt(self, other: F64x4) -> M64x4 {
            // SAFETY: see the module documentation.
            M64x4(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn le(self, other: F64x4) -> M64x4 {
            // SAFETY: see the module documentation.
            M64x4(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn gt(self, other: F64x4) -> M64x4 {
            // SAFETY: see the module documentation.
            M64x4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn ge(self, other: F64x4) -> M64x4 {
            // SAFETY: see the module documentation.
            M64x4(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, other.0) })
        }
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
}

/// Eight `f64` lanes in one AVX-512 register, under the same rules as [`avx2`]
/// (`avx512f` instead of `avx2`).
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

    use super::Real;

    /// Eight lanes of `f64`.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x8(__m512d);

    /// Eight lane masks, one bit each.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct M64x8(__mmask8);

    macro_rules! binary {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for F64x8 {
                type Output = F64x8;
                #[inline(always)]
                fn $method(self, other: F64x8) -> F64x8 {
                    // SAFETY: see the module documentation (AVX-512F is available).
                    F64x8(unsafe { $intrinsic(self.0, other.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm512_add_pd);
    binary!(Sub, sub, _mm512_sub_pd);
    binary!(Mul, mul, _mm512_mul_pd);
    binary!(Div, div, _mm512_div_pd);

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

    impl F64x8 {
        #[inline(always)]
        fn to_array(self) -> [f64; 8] {
            // SAFETY: a __m512d is eight f64 (a bit cast, as in `avx2`).
            unsafe { std::mem::transmute::<__m512d, [f64; 8]>(self.0) }
        }
        #[inline(always)]
        fn from_array(lanes: [f64; 8]) -> F64x8 {
            // SAFETY: as in `to_array`.
            F64x8(unsafe { std::mem::transmute::<[f64; 8], __m512d>(lanes) })
        }
    }

    impl Real for F64x8 {
        type Mask = M64x8;
        const LANES: usize = 8;

        #[inline(always)]
        fn splat(x: f64) -> F64x8 {
            // SAFETY: see the module documentation.
            F64x8(unsafe { _mm512_set1_pd(x) })
        }
        #[inline(always)]
        fn from_fn(f: impl FnMut(usize) -> f64) -> F64x8 {
            F64x8::from_array(std::array::from_fn(f))
        }
        #[inline(always)]
        fn lane(self, i: usize) -> f64 {
            self.to_array()[i]
        }
        #[inline(always)]
        fn with_lane(self, i: usize, x: f64) -> F64x8 {
            let mut lanes = self.to_array();
            lanes[i] = x;
            F64x8::from_array(lanes)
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
        #[inline(always)]
        fn lt(self, other: F64x8) -> M64x8 {
            // SAFETY: see the module documentation.
            M64x8(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn le(self, other: F64x8) -> M64x8 {
            // SAFETY: see the module documentation.
            M64x8(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn gt(self, other: F64x8) -> M64x8 {
            // SAFETY: see the module documentation.
            M64x8(unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn ge(self, other: F64x8) -> M64x8 {
            // SAFETY: see the module documentation.
            M64x8(unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, other.0) })
        }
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
}

/// Two lane groups stepped as one: every operation of [`Real`] on `V` done on both halves,
/// lanes `0..V::LANES` in the first and the rest in the second. It is the same operations
/// on the same values as `V` lane by lane, so the same bits; what changes is that each
/// step has twice the independent work, in the order the kernel writes it, for the
/// out-of-order window to overlap. The kernel uses it where that measured faster (see
/// `kernel::run_avx2`).
pub(crate) mod pair {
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
}

#[cfg(test)]
mod tests {
    use super::acos;

    /// Distance in units in the last place between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn acos_is_within_a_few_ulp_of_libm() {
        let mut worst = (0, 0.0);
        let n = 200_000;
        for k in 0..=n {
            let d = -1.0 + 2.0 * f64::from(k) / f64::from(n);
            let e = ulps(acos(d), d.acos());
            if e > worst.0 {
                worst = (e, d);
            }
        }
        assert!(worst.0 <= 4, "acos off by {} ulp at {}", worst.0, worst.1);
        assert_eq!(acos(1.0), 0.0);
        assert_eq!(acos(-1.0), std::f64::consts::PI);
        assert!(acos(1.5).is_nan() && acos(f64::NAN).is_nan());
    }

    #[test]
    fn asin_is_within_a_few_ulp_of_libm() {
        let k = super::Constants::new();
        let mut worst = (0, 0.0);
        let n = 200_000;
        for i in 0..=n {
            let d = -1.0 + 2.0 * f64::from(i) / f64::from(n);
            for d in [d, d * 1e-3, d * 1e-9] {
                let e = ulps(super::asin_with(d, &k), d.asin());
                if e > worst.0 {
                    worst = (e, d);
                }
            }
        }
        assert!(worst.0 <= 4, "asin off by {} ulp at {}", worst.0, worst.1);
        assert_eq!(super::asin_with(0.0, &k).to_bits(), 0);
        assert_eq!(super::asin_with(1.0, &k), std::f64::consts::FRAC_PI_2);
        assert_eq!(super::asin_with(-1.0, &k), -std::f64::consts::FRAC_PI_2);
        assert!(super::asin_with(1.5, &k).is_nan() && super::asin_with(f64::NAN, &k).is_nan());
    }

    /// Unit vectors (libm's sine and cosine of an angle) around the whole turn: a dense grid,
    /// the octants' edges and the turn at ω = π/6 with their neighbours, and angles near
    /// each axis down to 10⁻³⁰⁰.
    fn unit_vectors() -> Vec<(f64, f64)> {
        use std::f64::consts::PI;
        let n = 400_000;
        let mut angles: Vec<f64> = (0..=n)
            .map(|i| -PI + 2.0 * PI * f64::from(i) / f64::from(n))
            .collect();
        for k in -12..=12 {
            for edge in [f64::from(k) * PI / 4.0, f64::from(k) * PI / 6.0] {
                let (mut up, mut down) = (edge, edge);
                for _ in 0..200 {
                    angles.extend([up, down]);
                    (up, down) = (up.next_up(), down.next_down());
                }
            }
        }
        for axis in [0.0, PI / 2.0, PI, -PI / 2.0] {
            let mut tiny = 0.1;
            while tiny > 1e-300 {
                angles.extend([axis + tiny, axis - tiny]);
                tiny /= 7.0;
            }
        }
        angles
            .into_iter()
            .filter(|a| a.abs() <= PI)
            .map(|a| (a.sin(), a.cos()))
            .collect()
    }

    #[test]
    fn angle_of_is_within_a_few_ulp_of_libm_atan2() {
        let k = super::Constants::new();
        let mut worst = (0, 0.0, 0.0);
        for (sin, cos) in unit_vectors() {
            let (got, want) = (super::angle_of(sin, cos, &k), sin.atan2(cos));
            let e = if got.signum() == want.signum() {
                ulps(got, want)
            } else {
                u64::from(got != 0.0 || want != 0.0) * u64::MAX
            };
            if e > worst.0 {
                worst = (e, sin, cos);
            }
        }
        assert!(
            worst.0 <= 4,
            "angle_of off by {} ulp at ({:e}, {:e})",
            worst.0,
            worst.1,
            worst.2
        );
        assert_eq!(super::angle_of(0.0, 1.0, &k).to_bits(), 0);
        assert_eq!(super::angle_of(1.0, 0.0, &k), std::f64::consts::FRAC_PI_2);
        assert_eq!(super::angle_of(-1.0, 0.0, &k), -std::f64::consts::FRAC_PI_2);
        assert_eq!(super::angle_of(0.0, -1.0, &k), std::f64::consts::PI);
    }

    /// Angles of a chunk of unit vectors, one width's lanes at a time.
    type Angles<'a> = &'a dyn Fn(&[(f64, f64)]) -> Vec<f64>;

    /// `angle_of` in AVX2's and AVX-512's lanes gives the scalar bits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn angle_of_lanes_equal_scalar_bits() {
        use super::Real;
        let k = super::Constants::new();
        let cases = unit_vectors();
        let check = |width: &str, lanes: usize, angles: Angles| {
            for chunk in cases.chunks_exact(lanes) {
                for (got, &(sin, cos)) in angles(chunk).into_iter().zip(chunk) {
                    assert_eq!(
                        got.to_bits(),
                        super::angle_of(sin, cos, &k).to_bits(),
                        "{width} at ({sin:e}, {cos:e})"
                    );
                }
            }
        };
        // Each width's lanes over a chunk, where its CPU feature is present.
        macro_rules! width {
            ($feature:tt, $name:literal, $ty:ty, $n:literal) => {
                if std::arch::is_x86_feature_detected!($feature) {
                    #[target_feature(enable = $feature)]
                    fn lanes(chunk: &[(f64, f64)]) -> Vec<f64> {
                        let sin = <$ty>::from_fn(|i| chunk[i].0);
                        let cos = <$ty>::from_fn(|i| chunk[i].1);
                        let angle = super::angle_of(sin, cos, &super::Constants::new());
                        (0..$n).map(|i| angle.lane(i)).collect()
                    }
                    // SAFETY: the feature was detected above.
                    check($name, $n, &|chunk| unsafe { lanes(chunk) });
                } else {
                    eprintln!("skipped: this CPU has no {}", $feature);
                }
            };
        }
        width!("avx2", "AVX2", super::avx2::F64x4, 4);
        width!("avx512f", "AVX-512", super::avx512::F64x8, 8);
    }

    /// The blend-free x² and x of `asin_kernel` (for `acos`) give `acos` the bits of SLEEF's
    /// blended form: a dense grid, every value within a few ulp of ½ and of 1, tiny
    /// arguments down to the subnormals (where √(d²) ≠ |d|), the infinities and NaN.
    #[test]
    fn acos_without_blends_is_the_blended_acos() {
        let k = super::Constants::new();
        // SLEEF's form: both choices by a select.
        let blended = |d: f64| {
            let a = d.abs();
            let small = a < 0.5;
            let x2 = if small { d * d } else { (1.0 - a) * 0.5 };
            let x = if small { a } else { x2.sqrt() };
            let u = super::asin_poly(x2, x, &k);
            let r = if small {
                std::f64::consts::FRAC_PI_2
                    - (if d < 0.0 { -x } else { x } + if d < 0.0 { -u } else { u })
            } else {
                (x + u) * 2.0
            };
            if !small && d < 0.0 {
                std::f64::consts::PI - r
            } else {
                r
            }
        };
        let mut cases = vec![f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 0.0, -0.0];
        for edge in [0.5, 1.0] {
            let (mut up, mut down) = (edge, edge);
            for _ in 0..1000 {
                cases.extend([up, down]);
                (up, down) = (up.next_up(), down.next_down());
            }
        }
        let n = 400_000;
        cases.extend((0..=n).map(|i| -1.0 + 2.0 * f64::from(i) / f64::from(n)));
        let mut tiny = 0.25;
        while tiny > 0.0 {
            cases.push(tiny);
            tiny /= 3.0;
        }
        for d in cases.iter().flat_map(|&d| [d, -d]) {
            let (got, want) = (acos(d), blended(d));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "acos({d:e}) = {got:e}, blended {want:e}"
            );
            if d >= 0.0 {
                let positive = super::acos_positive(d, &k, false);
                assert!(
                    positive.to_bits() == want.to_bits() || (positive.is_nan() && want.is_nan())
                );
            }
        }
    }

    #[test]
    fn acos_positive_is_acos_for_positive_arguments() {
        let n = 200_000;
        for k in 1..=n {
            let d = f64::from(k) / f64::from(n);
            for d in [d, d.next_down(), d * 1e-7] {
                for skip_far in [false, true] {
                    assert_eq!(
                        super::acos_positive(d, &super::Constants::new(), skip_far).to_bits(),
                        acos(d).to_bits(),
                        "at {d}, skip_far {skip_far}"
                    );
                }
            }
        }
        for skip_far in [false, true] {
            assert!(super::acos_positive(f64::NAN, &super::Constants::new(), skip_far).is_nan());
        }
    }

    /// Lane `i` of a vector `acos`, `asin` and `acos_positive` (of |x|, with `skip_far`) at
    /// `x`, against the scalar functions' bits.
    fn assert_lane_bits(i: usize, x: f64, (acos_x, asin_x, positive): (f64, f64, f64)) {
        let k = super::Constants::new();
        assert_eq!(acos_x.to_bits(), acos(x).to_bits(), "lane {i} at {x}");
        assert_eq!(
            positive.to_bits(),
            acos(x.abs()).to_bits(),
            "acos_positive lane {i} at {x}"
        );
        assert_eq!(
            asin_x.to_bits(),
            super::asin_with(x, &k).to_bits(),
            "asin lane {i} at {x}"
        );
    }

    #[test]
    fn avx512_lanes_equal_scalar_bits() {
        use super::Real;
        use super::avx512::F64x8;
        if !std::arch::is_x86_feature_detected!("avx512f") {
            eprintln!("skipped: this CPU has no avx512f");
            return;
        }
        #[target_feature(enable = "avx512f")]
        fn lanes(x: [f64; 8]) -> ([f64; 8], [f64; 8], [f64; 8]) {
            let v = F64x8::from_fn(|i| x[i]);
            let k = super::Constants::new();
            let (a, t) = (acos(v), super::asin_with(v, &k));
            let p = super::acos_positive(F64x8::from_fn(|i| x[i].abs()), &k, true);
            (
                std::array::from_fn(|i| a.lane(i)),
                std::array::from_fn(|i| t.lane(i)),
                std::array::from_fn(|i| p.lane(i)),
            )
        }
        for k in 0..5_000 {
            let x: [f64; 8] = std::array::from_fn(|i| -1.0 + f64::from(k * 8 + i as i32) * 5.0e-5);
            // SAFETY: AVX-512F was detected above.
            let (v, t, p) = unsafe { lanes(x) };
            for i in 0..8 {
                assert_lane_bits(i, x[i], (v[i], t[i], p[i]));
            }
        }
    }

    /// `max_gt`, `min_lt`, `keep`, `select_flip` and a select on a `mask_of` lane give the
    /// scalar forms' bits on AVX2 and AVX-512 for every pair of special values (NaN, ±0, ±∞,
    /// ordinary numbers); the last two are `select`'s.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_min_max_keep_and_selects_equal_scalar_bits() {
        use super::Real;
        let special = [
            f64::NAN,
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1.5,
            -2.0,
            1e-310,
        ];
        let pairs: Vec<(f64, f64)> = special
            .iter()
            .flat_map(|&a| special.iter().map(move |&b| (a, b)))
            .collect();
        // The mask `a > b`, kept as a lane for `mask_of`.
        let stored = |a: f64, b: f64| if a > b { super::TRUE_LANE } else { 0.0 };
        let scalar = |a: f64, b: f64| {
            let chosen = if a > b { a } else { b };
            assert_eq!(
                f64::select_flip(a > b, a, b, super::flip(a, b)).to_bits(),
                chosen.to_bits()
            );
            assert_eq!(
                f64::select(f64::mask_of(stored(a, b)), a, b).to_bits(),
                chosen.to_bits()
            );
            [
                a.max_gt(b).to_bits(),
                a.min_lt(b).to_bits(),
                f64::keep(a > b, a).to_bits(),
                chosen.to_bits(),
                chosen.to_bits(),
            ]
        };
        if std::arch::is_x86_feature_detected!("avx2") {
            use super::avx2::F64x4;
            #[target_feature(enable = "avx2")]
            fn four(a: [f64; 4], b: [f64; 4], stored: [f64; 4]) -> [[u64; 5]; 4] {
                let (x, y) = (F64x4::from_fn(|i| a[i]), F64x4::from_fn(|i| b[i]));
                let (max, min, keep) = (x.max_gt(y), x.min_lt(y), F64x4::keep(x.gt(y), x));
                let flip = F64x4::from_fn(|i| super::flip(a[i], b[i]));
                let flipped = F64x4::select_flip(x.gt(y), x, y, flip);
                let kept = F64x4::select(F64x4::mask_of(F64x4::from_fn(|i| stored[i])), x, y);
                std::array::from_fn(|i| {
                    [
                        max.lane(i).to_bits(),
                        min.lane(i).to_bits(),
                        keep.lane(i).to_bits(),
                        flipped.lane(i).to_bits(),
                        kept.lane(i).to_bits(),
                    ]
                })
            }
            for chunk in pairs.chunks_exact(4) {
                let (a, b): ([f64; 4], [f64; 4]) = (
                    std::array::from_fn(|i| chunk[i].0),
                    std::array::from_fn(|i| chunk[i].1),
                );
                // SAFETY: AVX2 was detected above.
                let got = unsafe { four(a, b, std::array::from_fn(|i| stored(a[i], b[i]))) };
                for i in 0..4 {
                    assert_eq!(got[i], scalar(a[i], b[i]), "AVX2 at ({}, {})", a[i], b[i]);
                }
            }
        } else {
            eprintln!("skipped: this CPU has no avx2");
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            use super::avx512::F64x8;
            #[target_feature(enable = "avx512f")]
            fn eight(a: [f64; 8], b: [f64; 8], stored: [f64; 8]) -> [[u64; 5]; 8] {
                let (x, y) = (F64x8::from_fn(|i| a[i]), F64x8::from_fn(|i| b[i]));
                let (max, min, keep) = (x.max_gt(y), x.min_lt(y), F64x8::keep(x.gt(y), x));
                let flip = F64x8::from_fn(|i| super::flip(a[i], b[i]));
                let flipped = F64x8::select_flip(x.gt(y), x, y, flip);
                let kept = F64x8::select(F64x8::mask_of(F64x8::from_fn(|i| stored[i])), x, y);
                std::array::from_fn(|i| {
                    [
                        max.lane(i).to_bits(),
                        min.lane(i).to_bits(),
                        keep.lane(i).to_bits(),
                        flipped.lane(i).to_bits(),
                        kept.lane(i).to_bits(),
                    ]
                })
            }
            for chunk in pairs.chunks_exact(8) {
                let (a, b) = (
                    std::array::from_fn(|i| chunk[i].0),
                    std::array::from_fn(|i| chunk[i].1),
                );
                // SAFETY: AVX-512F was detected above.
                let got = unsafe { eight(a, b, std::array::from_fn(|i| stored(a[i], b[i]))) };
                for i in 0..8 {
                    assert_eq!(
                        got[i],
                        scalar(a[i], b[i]),
                        "AVX-512 at ({}, {})",
                        a[i],
                        b[i]
                    );
                }
            }
        } else {
            eprintln!("skipped: this CPU has no avx512f");
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_equal_scalar_bits() {
        use super::Real;
        use super::avx2::F64x4;
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no avx2");
            return;
        }
        #[target_feature(enable = "avx2")]
        fn lanes(x: [f64; 4]) -> ([f64; 4], [f64; 4], [f64; 4]) {
            let v = F64x4::from_fn(|i| x[i]);
            let k = super::Constants::new();
            let (a, t) = (acos(v), super::asin_with(v, &k));
            let p = super::acos_positive(F64x4::from_fn(|i| x[i].abs()), &k, true);
            (
                std::array::from_fn(|i| a.lane(i)),
                std::array::from_fn(|i| t.lane(i)),
                std::array::from_fn(|i| p.lane(i)),
            )
        }
        for k in 0..10_000 {
            let x: [f64; 4] = std::array::from_fn(|i| -1.0 + f64::from(k * 4 + i as i32) * 5.0e-5);
            // SAFETY: AVX2 was detected above.
            let (v, t, p) = unsafe { lanes(x) };
            for i in 0..4 {
                assert_lane_bits(i, x[i], (v[i], t[i], p[i]));
            }
        }
    }
}
