//! `acos`, `asin` and [`angle_of`] (an atan2 of unit vectors) over [`Real`] lanes, built from
//! IEEE operations only, so that a lane of any width gives the scalar bits: libm's `acos`,
//! `asin` and `atan2` are scalar calls with no vector form. Their coefficients are SLEEF's.

use super::Real;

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
/// register each). Same values, same bits.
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
/// divisions. The centred pose takes it; the offset foot's does not, where the branch would
/// split a larger pose.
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
/// Neither choice needs a blend (several micro-operations on some cores) where the caller
/// is `acos`:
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
pub(super) fn asin_poly<V: Real>(x2: V, x: V, k: &Constants<V>) -> V {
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
