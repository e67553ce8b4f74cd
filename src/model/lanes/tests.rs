//! The maths against libm (within a few ulp) and every lane type against the scalar
//! reference (to the bit).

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
        let u = super::maths::asin_poly(x2, x, &k);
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
            assert!(positive.to_bits() == want.to_bits() || (positive.is_nan() && want.is_nan()));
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

/// `acos`, `asin` and `acos_positive` in AVX2's and AVX-512's lanes give the scalar bits.
#[cfg(target_arch = "x86_64")]
#[test]
fn vector_acos_and_asin_equal_scalar_bits() {
    use super::Real;
    // Each width's lanes over `$chunks` chunks of arguments, where its CPU feature is present.
    macro_rules! width {
        ($feature:tt, $ty:ty, $n:literal, $chunks:literal) => {
            if std::arch::is_x86_feature_detected!($feature) {
                #[target_feature(enable = $feature)]
                fn lanes(x: [f64; $n]) -> ([f64; $n], [f64; $n], [f64; $n]) {
                    let v = <$ty>::from_fn(|i| x[i]);
                    let k = super::Constants::new();
                    let (a, t) = (acos(v), super::asin_with(v, &k));
                    let p = super::acos_positive(<$ty>::from_fn(|i| x[i].abs()), &k, true);
                    (
                        std::array::from_fn(|i| a.lane(i)),
                        std::array::from_fn(|i| t.lane(i)),
                        std::array::from_fn(|i| p.lane(i)),
                    )
                }
                for k in 0..$chunks {
                    let x: [f64; $n] =
                        std::array::from_fn(|i| -1.0 + f64::from(k * $n + i as i32) * 5.0e-5);
                    // SAFETY: the feature was detected above.
                    let (v, t, p) = unsafe { lanes(x) };
                    for i in 0..$n {
                        assert_lane_bits(i, x[i], (v[i], t[i], p[i]));
                    }
                }
            } else {
                eprintln!("skipped: this CPU has no {}", $feature);
            }
        };
    }
    width!("avx2", super::avx2::F64x4, 4, 10_000);
    width!("avx512f", super::avx512::F64x8, 8, 5_000);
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
    // Each width's lanes over every pair, where its CPU feature is present.
    macro_rules! width {
        ($feature:tt, $name:literal, $ty:ty, $n:literal) => {
            if std::arch::is_x86_feature_detected!($feature) {
                #[target_feature(enable = $feature)]
                fn lanes(a: [f64; $n], b: [f64; $n], stored: [f64; $n]) -> [[u64; 5]; $n] {
                    let (x, y) = (<$ty>::from_fn(|i| a[i]), <$ty>::from_fn(|i| b[i]));
                    let (max, min, keep) = (x.max_gt(y), x.min_lt(y), <$ty>::keep(x.gt(y), x));
                    let flip = <$ty>::from_fn(|i| super::flip(a[i], b[i]));
                    let flipped = <$ty>::select_flip(x.gt(y), x, y, flip);
                    let kept = <$ty>::select(<$ty>::mask_of(<$ty>::from_fn(|i| stored[i])), x, y);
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
                for chunk in pairs.chunks_exact($n) {
                    let (a, b): ([f64; $n], [f64; $n]) = (
                        std::array::from_fn(|i| chunk[i].0),
                        std::array::from_fn(|i| chunk[i].1),
                    );
                    // SAFETY: the feature was detected above.
                    let got = unsafe { lanes(a, b, std::array::from_fn(|i| stored(a[i], b[i]))) };
                    for i in 0..$n {
                        let at = (a[i], b[i]);
                        assert_eq!(got[i], scalar(a[i], b[i]), "{} at {at:?}", $name);
                    }
                }
            } else {
                eprintln!("skipped: this CPU has no {}", $feature);
            }
        };
    }
    width!("avx2", "AVX2", super::avx2::F64x4, 4);
    width!("avx512f", "AVX-512", super::avx512::F64x8, 8);
}
