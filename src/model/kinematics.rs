//! Stance kinematics of the two-link leg (`docs/model.md`, "Kinematics"): foot fixed at (x_f, 0), hip at
//! (0, y), angles from the vertical, the knee bent so that θ_t > θ_s.

use super::lanes::{self, Real};
use super::params::{C_COLLAPSE, C_EXTENDED, L};

/// Why a state is outside the leg's valid configuration space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Invalid {
    /// c ≥ 1 − 10⁻⁴: the leg is fully extended.
    Extended,
    /// c ≤ 10⁻³ or y ≤ 0 (or a non-finite state): the leg has collapsed.
    Collapsed,
}

/// The leg's configuration at one hip height, with the inverse-Jacobian-transpose terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Thigh angle θ_t, rad.
    pub theta_t: f64,
    /// Shank angle θ_s, rad.
    pub theta_s: f64,
    /// Interior knee angle Ψ = π − (θ_t − θ_s), rad.
    pub psi: f64,
    /// α = ∂θ_t/∂y (Eq. 6), 1/m.
    pub alpha: f64,
    /// β = ∂θ_s/∂y (Eq. 7), 1/m.
    pub beta: f64,
    /// α' = dα/dy, 1/m².
    pub alpha_prime: f64,
    /// f_x = fx_t·τ_t + fx_s·τ_s: the horizontal row of J⁻ᵀ, 1/m.
    pub fx_t: f64,
    /// See `fx_t`.
    pub fx_s: f64,
}

impl Pose {
    /// Vertical ground force of joint torques τ_t, τ_s (Eq. 5), N.
    #[inline(always)]
    pub fn f_y(&self, tau_t: f64, tau_s: f64) -> f64 {
        self.alpha * tau_t + self.beta * tau_s
    }

    /// Horizontal ground force of joint torques τ_t, τ_s, N.
    #[inline(always)]
    pub fn f_x(&self, tau_t: f64, tau_s: f64) -> f64 {
        self.fx_t * tau_t + self.fx_s * tau_s
    }
}

/// `collapse` and `extended` are the thresholds of `fold` and `reach`: [`C_COLLAPSE`] and
/// [`C_EXTENDED`], or their squares where the pose gives c² ([`offset_equal`]).
#[inline(always)]
fn classify(y: f64, reach: f64, fold: f64, collapse: f64, extended: f64) -> Result<(), Invalid> {
    // Written so that a NaN state counts as collapsed.
    if !(y > 0.0 && fold > collapse) {
        Err(Invalid::Collapsed)
    } else if reach >= extended {
        Err(Invalid::Extended)
    } else {
        Ok(())
    }
}

/// A [`Pose`] over lanes, not yet classified (an invalid state gives meaningless or NaN
/// numbers, and the kernel's masks discard them). With d = √(x_f² + y²):
/// `reach` = d/(l_t + l_s) (extended at ≥ 1 − 10⁻⁴) and `fold` = (d − |l_t − l_s|)/(l_t + l_s)
/// (collapsed at ≤ 10⁻³); for equal links both are the paper's c = d/2l.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PoseV<V> {
    pub(crate) reach: V,
    pub(crate) fold: V,
    pub(crate) theta_t: V,
    pub(crate) theta_s: V,
    pub(crate) psi: V,
    pub(crate) alpha: V,
    pub(crate) beta: V,
    pub(crate) alpha_prime: V,
    pub(crate) fx_t: V,
    pub(crate) fx_s: V,
    /// sin θ_t and cos θ_t.
    pub(crate) sin_t: V,
    pub(crate) cos_t: V,
}

impl PoseV<f64> {
    fn classified(self, y: f64) -> Result<Pose, Invalid> {
        self.classified_by(y, C_COLLAPSE, C_EXTENDED)
    }

    fn classified_by(self, y: f64, collapse: f64, extended: f64) -> Result<Pose, Invalid> {
        classify(y, self.reach, self.fold, collapse, extended)?;
        Ok(Pose {
            theta_t: self.theta_t,
            theta_s: self.theta_s,
            psi: self.psi,
            alpha: self.alpha,
            beta: self.beta,
            alpha_prime: self.alpha_prime,
            fx_t: self.fx_t,
            fx_s: self.fx_s,
        })
    }
}

/// The unclassified pose of equal links `l` for any foot position (libm's trigonometry, one
/// lane).
#[inline(always)]
pub(crate) fn general(l: f64, x_f: f64, y: f64) -> PoseV<f64> {
    let d = x_f.hypot(y);
    let c = d / (2.0 * l);
    let gamma = c.acos();
    let phi = (-x_f).atan2(y);
    let theta_t = phi + gamma;
    let theta_s = phi - gamma;
    let (sin_t, cos_t) = theta_t.sin_cos();
    let (sin_s, cos_s) = theta_s.sin_cos();
    let (sin_d, cos_d) = (theta_t - theta_s).sin_cos();
    let l_s = l * sin_d;
    let alpha = -cos_s / l_s;
    let beta = cos_t / l_s;
    PoseV {
        reach: c,
        fold: c,
        theta_t,
        theta_s,
        psi: std::f64::consts::PI - (theta_t - theta_s),
        alpha,
        beta,
        alpha_prime: -(alpha * alpha * cos_d + beta * beta) / sin_d,
        fx_t: -sin_s / l_s,
        fx_s: sin_t / l_s,
        sin_t,
        cos_t,
    }
}

/// What [`offset`] needs of a thigh l_t and a shank l_s, per lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Links<V> {
    /// l_t² − l_s², m².
    pub(crate) k: V,
    /// 0.5/l_t, 1/m.
    pub(crate) half_inv_lt: V,
    /// 0.5/l_s, 1/m.
    pub(crate) half_inv_ls: V,
    /// 1/l_t, 1/m.
    pub(crate) inv_lt: V,
    /// 1/l_s, 1/m.
    pub(crate) inv_ls: V,
    /// 1/(l_t + l_s), 1/m.
    pub(crate) inv_total: V,
    /// |l_t − l_s|, m.
    pub(crate) gap: V,
}

impl Links<f64> {
    pub(crate) fn new(l_t: f64, l_s: f64) -> Links<f64> {
        Links {
            k: l_t * l_t - l_s * l_s,
            half_inv_lt: 0.5 / l_t,
            half_inv_ls: 0.5 / l_s,
            inv_lt: 1.0 / l_t,
            inv_ls: 1.0 / l_s,
            inv_total: 1.0 / (l_t + l_s),
            gap: (l_t - l_s).abs(),
        }
    }
}

/// The unclassified pose of any links and any foot position, over lanes (`docs/model.md`,
/// "Kinematics"): algebraic in the lanes, with one [`asin`](lanes::asin_with) for φ
/// (asin sin φ, y > 0) and two [`acos`](lanes::acos_with) for the angles at the hip and the
/// foot (one on equal links), all our own (same bits at every width), and no other
/// transcendental function.
/// With d = √(x_f² + y²), cos φ = y/d, sin φ = −x_f/d, c_t = (l_t² + d² − l_s²)/(2·l_t·d) and c_s = (l_s² + d² − l_t²)/(2·l_s·d):
/// θ_t = φ + acos c_t, θ_s = φ − acos c_s, their sines and cosines by the addition formulas,
/// S = sin(θ_t − θ_s) = s_t·c_s + c_t·s_s, C_d = c_t·c_s − s_t·s_s,
/// α = −cos θ_s/(l_t·S), β = cos θ_t/(l_s·S), α' = (β·sin θ_s/l_t − α·C_d·(α − β))/S and
/// f_x = −sin θ_s/(l_t·S)·τ_t + sin θ_t/(l_s·S)·τ_s (the rows of J⁻ᵀ).
///
/// `equal` (links of equal length, k = 0; a constant where the kernel calls it): c_s = c_t to
/// the bit, so one `acos` and one square root serve both angles — the same bits as the
/// general form, fewer operations.
#[inline(always)]
pub(crate) fn offset<V: Real>(
    x_f: V,
    y: V,
    links: &Links<V>,
    equal: bool,
    k: &lanes::Constants<V>,
) -> PoseV<V> {
    let one = V::splat(1.0);
    let d2 = x_f * x_f + y * y;
    let d = d2.sqrt();
    let inv_d = one / d;
    let (cos_phi, sin_phi) = (y * inv_d, -x_f * inv_d);
    // On equal links c_t = d/2l (the centred form's c, with d = y): two roundings fewer
    // than (d² + k)/d/2l, and the division is off its chain.
    let c_t = if equal {
        d * links.half_inv_lt
    } else {
        (d2 + links.k) * inv_d * links.half_inv_lt
    };
    let s_t = (one - c_t * c_t).sqrt();
    // On equal links c_t = d/2l > 0 wherever the pose is used.
    let gamma_t = if equal {
        lanes::acos_positive(c_t, k, false)
    } else {
        lanes::acos_with(c_t, k)
    };
    let (c_s, s_s, gamma_s) = if equal {
        (c_t, s_t, gamma_t)
    } else {
        let c_s = (d2 - links.k) * inv_d * links.half_inv_ls;
        (c_s, (one - c_s * c_s).sqrt(), lanes::acos_with(c_s, k))
    };
    // φ = atan2(−x_f, y) = asin(sin φ) for y > 0, as in every valid state (an invalid
    // state's pose is never used). (asin shares acos's polynomial and, unlike atan2, needs
    // no division.) On equal links its table is made opaque once more: sharing each
    // coefficient's read with γ's `acos`, the compiler would hold the coefficients in
    // registers and spill other values.
    let phi = lanes::asin_with(sin_phi, if equal { k.opaque() } else { k });
    let theta_t = phi + gamma_t;
    let theta_s = phi - gamma_s;
    let sin_t = sin_phi * c_t + cos_phi * s_t;
    let cos_t = cos_phi * c_t - sin_phi * s_t;
    let sin_s = sin_phi * c_s - cos_phi * s_s;
    let cos_s = cos_phi * c_s + sin_phi * s_s;
    // On equal links s_t·c_s and c_t·s_s are one product.
    let sin_d = if equal {
        let sc = s_t * c_s;
        sc + sc
    } else {
        s_t * c_s + c_t * s_s
    };
    let cos_d = c_t * c_s - s_t * s_s;
    let inv_sin_d = one / sin_d;
    // On equal links 1/l_s = 1/l_t: one product.
    let t_inv = links.inv_lt * inv_sin_d;
    let s_inv = if equal {
        t_inv
    } else {
        links.inv_ls * inv_sin_d
    };
    let alpha = -cos_s * t_inv;
    let beta = cos_t * s_inv;
    // On equal links |l_t − l_s| = 0 and d − 0 = d: fold = reach.
    let reach = d * links.inv_total;
    PoseV {
        reach,
        fold: if equal {
            reach
        } else {
            (d - links.gap) * links.inv_total
        },
        theta_t,
        theta_s,
        psi: V::splat(std::f64::consts::PI) - (theta_t - theta_s),
        alpha,
        beta,
        alpha_prime: (beta * sin_s * links.inv_lt - alpha * cos_d * (alpha - beta)) * inv_sin_d,
        fx_t: -sin_s * t_inv,
        fx_s: sin_t * s_inv,
        sin_t,
        cos_t,
    }
}

/// What [`offset_equal`] needs of equal links l and a foot offset x_f, per lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EqualOffset<V> {
    /// x_f, m.
    pub(crate) x_f: V,
    /// x_f², m².
    pub(crate) x_f2: V,
    /// −x_f/2l.
    pub(crate) neg_x_f_h: V,
    /// 1/2l, 1/m.
    pub(crate) h: V,
    /// 1/4l² (as (1/2l)²), 1/m².
    pub(crate) h2: V,
    /// 1 − x_f²/4l² (as 1 − h2·x_f²).
    pub(crate) one_minus_h2_x_f2: V,
    /// l, m.
    pub(crate) l: V,
}

impl EqualOffset<f64> {
    pub(crate) fn new(l: f64, x_f: f64) -> EqualOffset<f64> {
        let h = 0.5 / l;
        EqualOffset {
            x_f,
            x_f2: x_f * x_f,
            neg_x_f_h: -x_f * h,
            h,
            h2: h * h,
            one_minus_h2_x_f2: 1.0 - h * h * (x_f * x_f),
            l,
        }
    }
}

/// The unclassified pose of equal links l with the foot offset, over lanes: algebraic in
/// c² = d²/4l² (d² = x_f² + y²), with one square root, one division and no inverse
/// trigonometry but [`angle_of`](lanes::angle_of), once for θ_s and once for θ_t (the
/// kernel's rigid hip needs no θ_t, and the compiler drops it there).
///
/// With γ the angle at the hip between the thigh and the line to the foot, c = cos γ = d/2l
/// and s = sin γ, the products of the addition formulas simplify: c·sin φ = −x_f/2l,
/// c·cos φ = y/2l, s·cos φ = y·w and s·sin φ = −x_f·w with w = s/d. One square root gives
/// s·d = √(s²·d²) with s² = 1 − c², one division 1/(s·d), and w = s²/(s·d). Then
/// 1/(l·S) = 1/(2l·s·c) = 1/(s·d), C_d = c² − s², and α, β, α' and the rows of J⁻ᵀ are
/// [`offset`]'s with l_t = l_s = l.
///
/// `reach` and `fold` are c² here, not c: the kernel compares them with the thresholds
/// squared ([`C2_COLLAPSE`], [`C2_EXTENDED`]), which spares the square root c would take.
/// These are the model's formulas with other roundings: results agree with [`offset`]'s
/// (and libm's) to a few ulp.
#[inline(always)]
pub(crate) fn offset_equal<V: Real>(
    y: V,
    leg: &EqualOffset<V>,
    k: &lanes::Constants<V>,
) -> PoseV<V> {
    let one = V::splat(1.0);
    // The square root and the division side by side, and every product they do not need
    // before them: the pose's chain is the step's (`ahead` in the kernel).
    let d2 = leg.x_f2 + y * y;
    let c2 = leg.h2 * d2;
    let s2 = leg.one_minus_h2_x_f2 - leg.h2 * y * y;
    let s2d2 = s2 * d2;
    // 1/(s·d) = √(s²d²)/(s²d²), and s·cos φ = y·s²/(s·d), s·sin φ = −x_f·s²/(s·d), each
    // a product of the square root and what the division gives beside it.
    let (root, inv) = (s2d2.sqrt(), one / s2d2);
    let t_inv = root * inv;
    let (yw, xw) = (root * (y * s2 * inv), root * (leg.x_f * s2 * inv));
    let yh = y * leg.h;
    let sin_t = leg.neg_x_f_h + yw;
    let cos_t = yh + xw;
    let sin_s = leg.neg_x_f_h - yw;
    let cos_s = yh - xw;
    let cos_d = c2 - s2;
    let alpha = -cos_s * t_inv;
    let beta = cos_t * t_inv;
    let theta_t = lanes::angle_of(sin_t, cos_t, k);
    let theta_s = lanes::angle_of(sin_s, cos_s, k);
    PoseV {
        reach: c2,
        fold: c2,
        theta_t,
        theta_s,
        psi: V::splat(std::f64::consts::PI) - (theta_t - theta_s),
        alpha,
        beta,
        alpha_prime: (beta * sin_s - leg.l * alpha * cos_d * (alpha - beta)) * t_inv,
        fx_t: -sin_s * t_inv,
        fx_s: sin_t * t_inv,
        sin_t,
        cos_t,
    }
}

/// θ_t > θ_max from sin θ_t and cos θ_t (no angle), with θ_max ∈ (0, π] given by its
/// cosine and sine, for θ_t ∈ (−π/2, π) — every valid state of equal links: θ_t = φ + γ with
/// φ ∈ (−π/2, π/2) where y > 0 and γ ∈ (0, π/2) where 0 < c < 1. It is sin θ_t > 0 and
/// sin(θ_t − θ_max) > 0: where θ_t > θ_max, θ_t ∈ (0, π) and θ_t − θ_max ∈ (0, π); where
/// sin θ_t > 0, θ_t ∈ (0, π), so θ_t − θ_max ∈ (−π, π) and its sine's sign is its own.
#[inline(always)]
pub(crate) fn past_theta_max<V: Real>(sin_t: V, cos_t: V, cos_max: V, sin_max: V) -> V::Mask {
    let zero = V::splat(0.0);
    sin_t.gt(zero) & (sin_t * cos_max - cos_t * sin_max).gt(zero)
}

/// The c² below which the knee is past its stop: with γ = (π − Ψ)/2 ∈ (0, π/2) and
/// c = cos γ, Ψ < Ψ_min ⇔ γ > (π − Ψ_min)/2 ⇔ c² < cos²((π − Ψ_min)/2) = (1 − cos Ψ_min)/2.
pub(crate) fn knee_stop_c2(psi_min: f64) -> f64 {
    (1.0 - psi_min.cos()) / 2.0
}

/// The knee stop of [`centred`]'s pose as a bound on γ = θ_t: the least γ ≥ 0 at which its
/// Ψ = π − (γ + γ) is below Ψ_min, so that `γ >= centred_stop_gamma(Ψ_min)` is the truth of
/// `Ψ < Ψ_min` to the bit for every γ ≥ 0 and NaN (NaN where no γ is past the stop). The
/// compare is monotone in γ (the doubling is exact, π − x falls with x), so the bound is
/// found once per leg, a few ulps from (π − Ψ_min)/2 (by bisection on the bits of the
/// non-negative doubles where that guess is no number to start from): the loop then compares
/// γ, with no Ψ to compute.
pub(crate) fn centred_stop_gamma(psi_min: f64) -> f64 {
    let stopped = |gamma: f64| std::f64::consts::PI - (gamma + gamma) < psi_min;
    if stopped(0.0) {
        return 0.0;
    }
    if !stopped(f64::INFINITY) {
        return f64::NAN;
    }
    // From here on stopped(0) is false, so the bound is above 0 and a walk down stops there.
    let guess = (std::f64::consts::PI - psi_min) / 2.0;
    if guess.is_finite() && guess > 0.0 {
        let mut gamma = guess;
        for _ in 0..64 {
            match (stopped(gamma), stopped(gamma.next_down())) {
                (true, false) => return gamma,
                (true, true) => gamma = gamma.next_down(),
                (false, _) => gamma = gamma.next_up(),
            }
        }
    }
    // stopped(lo) is false, stopped(hi) true; for non-negative doubles the bits' order is
    // the numbers' order.
    let (mut lo, mut hi) = (0.0f64.to_bits(), f64::INFINITY.to_bits());
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if stopped(f64::from_bits(mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    f64::from_bits(hi)
}

/// [`C_COLLAPSE`]² and [`C_EXTENDED`]²: the thresholds of [`offset_equal`]'s c².
pub(crate) const C2_COLLAPSE: f64 = C_COLLAPSE * C_COLLAPSE;
/// See [`C2_COLLAPSE`].
pub(crate) const C2_EXTENDED: f64 = C_EXTENDED * C_EXTENDED;

/// The unclassified pose of equal links with the foot under the hip (x_f = 0), over lanes:
/// algebraic in c = y/2l with one [`acos`](lanes::acos_with), one square root and one
/// division. `half_inv_l` is 0.5/l.
#[inline(always)]
pub(crate) fn centred<V: Real>(y: V, half_inv_l: V, k: &lanes::Constants<V>) -> PoseV<V> {
    let one = V::splat(1.0);
    let c = y * half_inv_l;
    // θ_s = −θ_t, cos θ_t = c, sin θ_t = s, S = 2cs, C_d = 2c² − 1. One division gives
    // both 1/s and 1/c.
    let s = (one - c * c).sqrt();
    let inv_sc = one / (s * c);
    let inv_s = c * inv_sc;
    let inv_c = s * inv_sc;
    let alpha = -half_inv_l * inv_s;
    // c = y/2l > 0 in every valid state, and an invalid state's pose is never used.
    // Written after α, whose square root and division are the longer chain (the next
    // step's ÿ needs α sooner than γ).
    let gamma = lanes::acos_positive(c, k, true);
    PoseV {
        reach: c,
        fold: c,
        theta_t: gamma,
        theta_s: -gamma,
        // 2γ as a sum: the same bits, on an adder rather than a multiplier.
        psi: V::splat(std::f64::consts::PI) - (gamma + gamma),
        alpha,
        beta: -alpha,
        // −(α²·C_d + β²)/S with β² = α²: −α²·2c²/(2cs) = −α²·c/s.
        alpha_prime: -alpha * alpha * c * inv_s,
        // (s·τ_t + s·τ_s)/(l·2cs) = (τ_t + τ_s)/(2lc).
        fx_t: half_inv_l * inv_c,
        fx_s: half_inv_l * inv_c,
        sin_t: s,
        cos_t: c,
    }
}

/// The prototype's pose for any foot position `x_f` (m) and hip height `y` (m).
pub fn pose(x_f: f64, y: f64) -> Result<Pose, Invalid> {
    pose_of(L, L, x_f, y)
}

/// The pose of a thigh `l_t` and a shank `l_s` (m) for any foot position `x_f` and hip
/// height `y` (m): for equal links the paper's formulas with libm's trigonometry (as [`pose`];
/// the start of every jump), else the algebraic form the kernel steps with ([`pose_algebraic`]).
pub fn pose_of(l_t: f64, l_s: f64, x_f: f64, y: f64) -> Result<Pose, Invalid> {
    if l_t == l_s {
        general(l_t, x_f, y).classified(y)
    } else {
        pose_algebraic(l_t, l_s, x_f, y)
    }
}

/// The pose as the kernel computes it at every step of a leg that is not the trig-free
/// centred case: for equal links with the foot offset [`offset_equal`]'s (one square root,
/// one division, our own `angle_of`: the kernel's for a rigid hip; with an SEA hip it steps
/// with [`offset`]'s equal-link form), for any other leg [`offset`]'s (our own `asin` and
/// `acos`). Equal to [`pose_of`] to rounding.
pub fn pose_algebraic(l_t: f64, l_s: f64, x_f: f64, y: f64) -> Result<Pose, Invalid> {
    let k = &lanes::Constants::new();
    if l_t == l_s && x_f != 0.0 {
        offset_equal(y, &EqualOffset::new(l_t, x_f), k).classified_by(y, C2_COLLAPSE, C2_EXTENDED)
    } else {
        offset(x_f, y, &Links::new(l_t, l_s), false, k).classified(y)
    }
}

/// The prototype's pose with the foot under the hip (x_f = 0): algebraic in c = y/2l, one
/// `acos` (our own, `lanes::acos_with`, so that vector lanes give the same bits), no other
/// transcendental function. Equal to [`pose`]`(0, y)` to rounding.
pub fn pose_centred(y: f64) -> Result<Pose, Invalid> {
    centred(y, 0.5 / L, &lanes::Constants::new()).classified(y)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    /// A grid of `n` + 1 points over [a, b].
    fn grid(a: f64, b: f64, n: u32) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| a + (b - a) * f64::from(i) / f64::from(n))
    }

    /// The rigid hip's offset pose gives libm's form of the paper's formulas (`general`) to
    /// rounding, over the feet and heights of valid states.
    #[test]
    fn the_equal_link_offset_pose_is_the_general_pose_to_rounding() {
        let l = crate::model::params::L;
        let k = crate::model::lanes::Constants::new();
        let mut checked = 0;
        for x_f in grid(-0.2, 0.2, 80).filter(|x| *x != 0.0) {
            let leg = super::EqualOffset::new(l, x_f);
            for y in grid(1e-3, 2.0 * l, 400) {
                let want = super::general(l, x_f, y);
                let c = want.reach;
                if !(c > 2e-3 && c < 0.999) {
                    continue;
                }
                let got = super::offset_equal(y, &leg, &k);
                let close = |name: &str, a: f64, b: f64, scale: f64| {
                    assert!(
                        (a - b).abs() <= 1e-11 * scale.max(b.abs()),
                        "x_f {x_f}, y {y}: {name} {a} vs {b}"
                    );
                };
                close("c²", got.reach, c * c, 1.0);
                close("θ_t", got.theta_t, want.theta_t, 1.0);
                close("θ_s", got.theta_s, want.theta_s, 1.0);
                close("α", got.alpha, want.alpha, 1.0);
                close("β", got.beta, want.beta, 1.0);
                close("α'", got.alpha_prime, want.alpha_prime, 1.0);
                close("fx_t", got.fx_t, want.fx_t, 1.0);
                close("fx_s", got.fx_s, want.fx_s, 1.0);
                checked += 1;
            }
        }
        assert!(checked > 10_000, "only {checked}");
    }

    #[test]
    fn the_thigh_limit_without_the_angle_is_the_angle_compare() {
        let mut checked = 0;
        for theta_max in grid(1e-3, PI, 300).chain([PI / 2.0, PI]) {
            let (cos_max, sin_max) = (theta_max.cos(), theta_max.sin());
            for theta_t in grid(-PI / 2.0 + 1e-9, PI - 1e-9, 2000) {
                if (theta_t - theta_max).abs() < 1e-12 {
                    continue;
                }
                let past = super::past_theta_max(theta_t.sin(), theta_t.cos(), cos_max, sin_max);
                assert_eq!(
                    past,
                    theta_t > theta_max,
                    "θ_t {theta_t}, θ_max {theta_max}"
                );
                checked += 1;
            }
        }
        assert!(checked > 500_000);
    }

    /// `γ >= centred_stop_gamma(Ψ_min)` is `π − (γ + γ) < Ψ_min` to the bit: on a grid of
    /// Ψ_min (with the ends, beyond them and NaN), at γ around each bound, on a grid of γ
    /// and at the special values.
    #[test]
    fn the_centred_knee_stop_on_gamma_is_the_psi_compare() {
        let stopped = |gamma: f64, psi_min: f64| PI - (gamma + gamma) < psi_min;
        let mut limits: Vec<f64> = grid(-1.0, PI + 1.0, 2000).collect();
        limits.extend([0.0, -0.0, PI, PI.next_up(), PI.next_down(), f64::INFINITY]);
        limits.extend([f64::NEG_INFINITY, f64::NAN, 1e-300, -1e-300]);
        for psi_min in limits {
            let bound = super::centred_stop_gamma(psi_min);
            let mut gammas: Vec<f64> = grid(0.0, PI, 4000).collect();
            gammas.extend([0.0, -0.0, 1e-300, f64::MAX, f64::INFINITY, f64::NAN]);
            if bound.is_finite() {
                let mut g = bound;
                for _ in 0..4 {
                    g = g.next_down().max(0.0);
                }
                for _ in 0..8 {
                    gammas.push(g);
                    g = g.next_up();
                }
            }
            for gamma in gammas {
                assert_eq!(
                    gamma >= bound,
                    stopped(gamma, psi_min),
                    "γ {gamma:e}, Ψ_min {psi_min:e}, bound {bound:e}"
                );
            }
        }
    }

    #[test]
    fn the_knee_stop_on_c_squared_is_the_angle_compare() {
        for psi_min in grid(0.0, PI - 1e-3, 300) {
            let stop = super::knee_stop_c2(psi_min);
            for c in grid(1e-4, 1.0 - 1e-6, 3000) {
                let psi = PI - 2.0 * c.acos();
                if (psi - psi_min).abs() < 1e-12 {
                    continue;
                }
                assert_eq!(c * c < stop, psi < psi_min, "c {c}, Ψ_min {psi_min}");
            }
        }
    }
}
