//! The step loop: [`run_from`] steps the lanes' jumps from step to step — the pose
//! ([`pose_at`], of each kind of [`links`]), the commanded currents, the knee's and the hip's
//! torques and the body's acceleration, the end of a stance, the penalty clocks and energy,
//! then explicit Euler — and hands the lanes whose jumps ended to [`end_lanes`].

use super::drive::{Drive, sign};
use super::prepared::{Consts, Prepared, State};
use super::refill::{After, Ended, InFlight, Lanes, end_lanes};
use crate::model::jump::{Jump, Recorder, Sample};
use crate::model::kinematics::{self, PoseV};
use crate::model::lanes::{Constants, MAX_LANES, Real};
use crate::model::params::{C_COLLAPSE, C_EXTENDED};

/// The kinematics a leg's links and foot allow, as the kernel's `LINKS`: 2 for equal links with
/// the foot under the hip (the trig-free centred form), 1 for equal links with the foot
/// offset ([`pose_at`]: `offset_equal` for a rigid hip; for an SEA hip one `acos` serves the
/// hip and the foot, c_t = c_s, the bits of the general form on the same leg), 0 for any
/// other.
pub(crate) fn links(x_f0: f64, l_t: f64, l_s: f64) -> u8 {
    match (l_t == l_s, x_f0 == 0.0) {
        (true, true) => 2,
        (true, false) => 1,
        (false, _) => 0,
    }
}

/// Whether the pose of [`pose_at`] is [`kinematics::offset_equal`]'s, whose `fold` and
/// `reach` are c² and which has no ψ, and no θ_t to spare (see the loop's penalty clocks).
pub(super) const fn squared_pose(links: u8, sea: bool) -> bool {
    links == 1 && !sea
}

/// The pose at height `y` of the lanes' legs ([`links`]'s `LINKS`, the hip an SEA or not).
///
/// The offset foot on equal links has two forms. With a rigid hip the pose needs θ_s alone
/// and runs in the step before (`ahead`): [`kinematics::offset_equal`], with one square
/// root, one division and one [`angle_of`](crate::model::lanes::angle_of) on its chain, a
/// shorter chain than the φ ± γ form's. With an SEA hip the pose needs both angles within
/// its own step, where φ's `asin` and γ's `acos` run side by side and two `angle_of` would
/// not: it keeps the φ ± γ form.
#[inline(always)]
fn pose_at<V: Real, const LINKS: u8, const SEA: bool>(
    y: V,
    consts: &Consts<V>,
    k: &Constants<V>,
) -> PoseV<V> {
    if LINKS == 2 {
        kinematics::centred(y, consts.half_inv_l, k)
    } else if squared_pose(LINKS, SEA) {
        let leg = kinematics::EqualOffset {
            x_f: consts.x_f0,
            x_f2: consts.x_f2,
            neg_x_f_h: consts.neg_x_f_h,
            h: consts.half_inv_l,
            h2: consts.half_inv_l2,
            one_minus_h2_x_f2: consts.one_minus_h2_x_f2,
            l: consts.l_t,
        };
        kinematics::offset_equal(y, &leg, k)
    } else {
        let links = kinematics::Links {
            k: consts.link_k,
            half_inv_lt: consts.half_inv_l,
            half_inv_ls: consts.half_inv_ls,
            inv_lt: consts.inv_lt,
            inv_ls: consts.inv_ls,
            inv_total: consts.inv_total,
            gap: consts.link_gap,
        };
        kinematics::offset(consts.x_f0, y, &links, LINKS == 1, k)
    }
}

/// `x + β·τ` of the pose of [`links`]'s `LINKS`. The centred pose has β = −α, and there
/// `x − α·τ` is the same bits (IEEE negation is exact, so (−α)·τ = −(α·τ) and x + (−y) =
/// x − y): β need not be a value of its own, computed and carried from step to step.
#[inline(always)]
fn plus_beta<V: Real, const LINKS: u8>(x: V, pose: &PoseV<V>, tau: V) -> V {
    if LINKS == 2 {
        x - pose.alpha * tau
    } else {
        x + pose.beta * tau
    }
}

/// The hip an SEA (Eq. 2 for its rotor, Eq. 8 for the body), at the step's state `s`, pose
/// and knee torque τ_s, for the command (i_cmd, sign(i_cmd)): the realised current, τ_t,
/// ÿ, dω_h/dt and the hip joint's speed.
#[inline(always)]
fn sea_hip<V: Real, const LINKS: u8, const PRINTED: bool>(
    s: &State<V>,
    pose: &PoseV<V>,
    consts: &Consts<V>,
    hip: &Drive<V>,
    (i_h_cmd, sign_h): (V, V),
    tau_s: V,
) -> (V, V, V, V, V) {
    let zero = V::splat(0.0);
    let tau_t = consts.k_t * (s.theta_h - pose.theta_t);
    let w_h = hip.ratio * s.omega_h;
    let (i_h, forward_h) = if PRINTED {
        // The hip SEA extends at negative speed: evaluate the printed limit in its
        // mirrored frame.
        (-hip.printed_limit(-i_h_cmd, -w_h), (w_h * tau_t).ge(zero))
    } else {
        hip.symmetric(i_h_cmd, sign_h, w_h)
    };
    let omega_h_dot = hip.sea_acceleration(i_h, w_h, tau_t, forward_h);
    let y_ddot =
        (plus_beta::<V, LINKS>(pose.alpha * tau_t, pose, tau_s) - consts.weight) / consts.body_mass;
    (i_h, tau_t, y_ddot, omega_h_dot, s.omega_h)
}

/// The hip rigid (Eq. 8–10), as [`sea_hip`]: the realised current, τ_t, ÿ, 0 (no rotor of
/// its own) and the hip joint's speed α·ẏ. `k` is the kernel's opaque table.
#[inline(always)]
fn rigid_hip<V: Real, const LINKS: u8, const PRINTED: bool>(
    s: &State<V>,
    pose: &PoseV<V>,
    consts: &Consts<V>,
    hip: &Drive<V>,
    (i_h_cmd, sign_h): (V, V),
    tau_s: V,
    k: &Constants<V>,
) -> (V, V, V, V, V) {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let (alpha, alpha_prime) = (pose.alpha, pose.alpha_prime);
    let (n_h, n2_b) = (hip.ratio, consts.n2_b);
    let y_dot = s.y_dot;
    let w_h = n_h * alpha * y_dot;
    // 1/M = 1/(m_b + η·n_h²·J·α²) of the gearbox's direction, with `one` for its 1. It
    // depends on ẏ only through η, so the symmetric variant computes it for both
    // directions, off the ẏ → ÿ chain, and selects. (Macros, not closures: a closure is
    // compiled without the kernel's target features.)
    macro_rules! inv_mass {
        ($eta_n2_j:expr, $one:expr) => {
            $one / (consts.body_mass + $eta_n2_j * alpha * alpha)
        };
    }
    // Eq. 8–10 with T_m = K·i and C = −n_h²·J·α'.
    macro_rules! rigid {
        // η, 1/M and η·n_h of the gearbox's direction.
        ($i_h:expr, $eta:expr, $inv_mass:expr, $eta_n:expr) => {{
            let (i_h, eta, inv_mass, eta_n): (V, V, V, V) = ($i_h, $eta, $inv_mass, $eta_n);
            let torque = hip.torque_constant * i_h;
            let coriolis = consts.neg_n2_j * alpha_prime;
            let y_ddot = (plus_beta::<V, LINKS>(
                alpha * eta * (n_h * torque + coriolis * y_dot * y_dot - alpha * n2_b * y_dot),
                pose,
                tau_s,
            ) - consts.weight)
                * inv_mass;
            let tau_t = eta_n
                * (torque
                    - consts.j_n * (alpha * y_ddot + alpha_prime * y_dot * y_dot)
                    - hip.damping * w_h);
            (y_ddot, tau_t)
        }};
    }
    if PRINTED {
        // η_f unless that drives the gearbox backwards; then re-evaluate with η_b.
        let i_h = hip.printed_limit(i_h_cmd, w_h);
        let (y_ddot_f, tau_t_f) = rigid!(
            i_h,
            hip.eta_forward,
            inv_mass!(consts.eta_n2_j_forward, one),
            consts.eta_n_forward
        );
        let (y_ddot_b, tau_t_b) = rigid!(
            i_h,
            hip.eta_back,
            inv_mass!(consts.eta_n2_j_back, one),
            consts.eta_n_back
        );
        let back = (w_h * tau_t_f).lt(zero);
        let y_ddot = V::select(back, y_ddot_b, y_ddot_f);
        let tau_t = V::select(back, tau_t_b, tau_t_f);
        (i_h, tau_t, y_ddot, zero, alpha * y_dot)
    } else {
        // Both directions' 1/M first: they need only the pose. One 1 comes from the opaque
        // table: given the same numerator LLVM turns a select of two divisions into a
        // division of a select, which puts the division back on the ẏ chain.
        let (inv_mass_f, inv_mass_b) = (
            inv_mass!(consts.eta_n2_j_forward, one),
            inv_mass!(consts.eta_n2_j_back, k.one()),
        );
        let (i_h, forward_h) = hip.symmetric(i_h_cmd, sign_h, w_h);
        // η·n_h a product rather than another select: a blend costs more than a multiply.
        // (η_f·n_h²·J is eta_n2_j_forward to the bit, and so for η_b.)
        let eta = V::select_flip(forward_h, hip.eta_forward, hip.eta_back, hip.eta_flip);
        let inv_mass = V::select(forward_h, inv_mass_f, inv_mass_b);
        let (y_ddot, tau_t) = rigid!(i_h, eta, inv_mass, eta * n_h);
        (i_h, tau_t, y_ddot, zero, alpha * y_dot)
    }
}

/// Simulate `legs` (all of one kind: [`links`], hip SEA or rigid, variant printed or not)
/// into `out`, `V::LANES` at a time. `recorder` sees lane 0 (use it with one leg).
/// `ENERGY` accumulates the electrical energy, copper loss and peak power; without it (a
/// search whose objective needs none of them) those are NaN and every other result is the
/// same bits.
#[inline(always)]
pub(crate) fn run<
    V: Real,
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
    R,
>(
    legs: &[&Prepared],
    out: &mut [Jump],
    recorder: &mut R,
) where
    R: Recorder,
{
    let rest = run_from::<V, ENERGY, LINKS, SEA, PRINTED, R>(legs, out, recorder, &[], 0, 0);
    debug_assert!(rest.is_empty());
}

/// [`run`] of `legs[from..]` that first resumes the jumps `pending` (of `legs`, results into
/// `out` at their legs' places), and that stops once every jump is loaded and at most
/// `handoff` lanes are still busy: it returns their jumps, for a narrower lane type to
/// finish ([`run_avx2`](super::dispatch::run_avx2)). A jump's bits do not depend on the lanes it steps in, nor on
/// being handed over: an [`InFlight`] holds all of its state between steps.
#[inline(always)]
pub(super) fn run_from<
    V: Real,
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
    R,
>(
    legs: &[&Prepared],
    out: &mut [Jump],
    recorder: &mut R,
    pending: &[InFlight],
    from: usize,
    handoff: usize,
) -> Vec<InFlight>
where
    R: Recorder,
{
    debug_assert_eq!(legs.len(), out.len());
    // The lanes' bookkeeping holds `MAX_LANES` (a wider lane type does not compile).
    const { assert!(V::LANES <= MAX_LANES) };
    let Some((mut lanes, first)) = Lanes::new(legs, pending, from, V::LANES) else {
        return Vec::new();
    };
    let (mut consts, mut hip, mut knee) = lanes.constants::<V>();
    let mut state = State::<V>::from_columns(&first);

    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    // The equal-link offset pose of a rigid hip has c² for `fold` and `reach`, not c.
    let squared = squared_pose(LINKS, SEA);
    let (c_collapse, c_extended) = if squared {
        (
            V::splat(kinematics::C2_COLLAPSE),
            V::splat(kinematics::C2_EXTENDED),
        )
    } else {
        (V::splat(C_COLLAPSE), V::splat(C_EXTENDED))
    };
    let constants = Constants::<V>::new();
    let k = constants.opaque();
    // 1. Kinematics; an invalid state ends the stance (below). Where `ahead`, a step's
    // pose is computed in the step before, from Euler's next height: that height needs
    // only the step's own ẏ, so the pose's long chain (a square root, `acos`, a division)
    // can run beside the step's dynamics — but the out-of-order window sees it in time
    // only if it comes first in the step, not after the dynamics. Same values, same bits.
    // The offset pose with an SEA hip carries too many values for the sixteen AVX2
    // registers that way: it keeps the pose in its own step.
    let ahead = LINKS == 2 || !SEA;
    let mut pose = pose_at::<V, LINKS, SEA>(state.y, &consts, k);

    loop {
        let s = state;
        let dt = consts.dt;
        let t = s.k * dt;
        let y_min = s.y.min_lt(s.y_min);
        let y_next = s.y + dt * s.y_dot;
        let pose_next = if ahead {
            pose_at::<V, LINKS, SEA>(y_next, &consts, k)
        } else {
            pose = pose_at::<V, LINKS, SEA>(s.y, &consts, k);
            pose
        };
        // Written so that a NaN state counts as collapsed. For the centred pose fold =
        // c = y·(0.5/l) with 0.5/l > 0, so c > 10⁻³ already implies y > 0 (and is false
        // for a NaN y): one compare fewer, the same truth.
        let valid = if LINKS == 2 {
            pose.fold.gt(c_collapse)
        } else {
            s.y.gt(zero) & pose.fold.gt(c_collapse)
        };
        let extended = pose.reach.ge(c_extended);

        // 2. Commanded currents (steps, `t >= t_j`), torques and accelerations.
        let switching = V::bits(t.ge(s.next));
        if switching != 0 {
            // Only the fields a step changes (the commands, their signs, the next time):
            // reading and writing whole lanes here would keep the entire state in memory
            // through the loop.
            for i in (0..V::LANES).filter(|i| switching & (1 << i) != 0) {
                let (i_h, i_k, next) = lanes.advance(i, t.lane(i));
                state.i_h_cmd = state.i_h_cmd.with_lane(i, i_h);
                state.sign_h = state.sign_h.with_lane(i, sign(i_h));
                state.sign_k = state.sign_k.with_lane(i, sign(i_k));
                state.i_k_cmd = state.i_k_cmd.with_lane(i, i_k);
                state.next = state.next.with_lane(i, next);
            }
        }
        let (i_h_cmd, i_k_cmd) = (state.i_h_cmd, state.i_k_cmd);

        // Knee SEA (Eq. 2). The centred pose's θ_s is −θ_t, and θ_k + θ_t is θ_k − θ_s to
        // the bit (x − y is x + (−y)): θ_s need not be a value of its own.
        let tau_s = if LINKS == 2 {
            consts.k_s * (s.theta_k + pose.theta_t)
        } else {
            consts.k_s * (s.theta_k - pose.theta_s)
        };
        let w_k = knee.ratio * s.omega_k;
        let (i_k, forward_k) = if PRINTED {
            (knee.printed_limit(i_k_cmd, w_k), (w_k * tau_s).ge(zero))
        } else {
            knee.symmetric(i_k_cmd, state.sign_k, w_k)
        };
        let omega_k_dot = knee.sea_acceleration(i_k, w_k, tau_s, forward_k);

        // The hip's current and torque and the body's acceleration.
        let command = (i_h_cmd, state.sign_h);
        let (i_h, tau_t, y_ddot, omega_h_dot, hip_rate) = if SEA {
            sea_hip::<V, LINKS, PRINTED>(&s, &pose, &consts, &hip, command, tau_s)
        } else {
            rigid_hip::<V, LINKS, PRINTED>(&s, &pose, &consts, &hip, command, tau_s, k)
        };
        let f_y = plus_beta::<V, LINKS>(pose.alpha * tau_t, &pose, tau_s);
        let f_x = pose.fx_t * tau_t + pose.fx_s * tau_s;

        // 3. The end of a stance: liftoff, an invalid pose, or t_max.
        let liftoff = s.k.ge(one) & f_y.le(zero);
        let timeout = s.k.gt(consts.last_step);
        let invalid = !valid | extended;
        if V::bits(!(invalid | timeout)) & 1 != 0 {
            recorder.record(s.k.lane(0) as u32, V::bits(liftoff) & 1 != 0, || Sample {
                t: t.lane(0),
                y: s.y.lane(0),
                y_dot: s.y_dot.lane(0),
                theta_t: pose.theta_t.lane(0),
                theta_s: pose.theta_s.lane(0),
                theta_k: s.theta_k.lane(0),
                theta_h: (if SEA { s.theta_h } else { pose.theta_t }).lane(0),
                tau_t: tau_t.lane(0),
                tau_s: tau_s.lane(0),
                f_x: f_x.lane(0),
                f_y: f_y.lane(0),
                i_h_cmd: i_h_cmd.lane(0),
                i_h: i_h.lane(0),
                i_k_cmd: i_k_cmd.lane(0),
                i_k: i_k.lane(0),
            });
        }
        let ended = V::bits(invalid | liftoff | timeout);
        if ended != 0 {
            let masks = Ended {
                lanes: ended,
                valid: V::bits(valid),
                extended: V::bits(extended),
                timeout: V::bits(timeout),
            };
            // Copies made here, on the cold path: see `end_lanes`.
            let (t, y_min, handover) = std::hint::black_box((t, y_min, state));
            let next = end_lanes::<V, ENERGY>(
                &masks, &t, &y_min, handover, &consts, &mut lanes, out, handoff,
            );
            state = match next {
                After::Go(next) => next,
                After::Done => return Vec::new(),
                After::Handoff(jumps) => return jumps,
            };
            (consts, hip, knee) = lanes.constants::<V>();
            // The other lanes repeat this step: same inputs, same bits (the refilled lanes
            // need their pose).
            pose = pose_at::<V, LINKS, SEA>(state.y, &consts, k);
            continue;
        }

        // 4. Penalty clocks and energy over [t, t + Δt).
        state.y_min = y_min;
        state.slip = s.slip + V::keep(f_x.abs().gt(consts.mu * f_y), dt);
        // [`kinematics::offset_equal`]'s pose compares without ψ and θ_t (the rigid hip
        // then needs no θ_t at all, and the compiler drops it): the same truths, the
        // boundaries moved by an ulp or so.
        let (stopped, thigh_over) = if squared {
            (
                pose.fold.lt(consts.stop_c2),
                kinematics::past_theta_max(
                    pose.sin_t,
                    pose.cos_t,
                    consts.cos_theta_max,
                    consts.sin_theta_max,
                ),
            )
        } else if LINKS == 2 {
            // The centred pose's Ψ = π − 2γ and θ_s = −γ compared as γ = θ_t against
            // bounds made per leg: the same truths to the bit, without Ψ or θ_s.
            (
                pose.theta_t.ge(consts.stop_gamma),
                pose.theta_t.gt(consts.theta_max),
            )
        } else {
            (
                pose.psi.lt(consts.psi_min),
                pose.theta_t.gt(consts.theta_max),
            )
        };
        let shank_under = if LINKS == 2 {
            pose.theta_t.gt(consts.neg_theta_min)
        } else {
            pose.theta_s.lt(consts.theta_min)
        };
        state.stop = s.stop + V::keep(stopped, dt);
        state.thigh = s.thigh + V::keep(thigh_over, dt);
        state.shank = s.shank + V::keep(shank_under, dt);
        state.energy = s.energy + dt * (tau_t * hip_rate + tau_s * s.omega_k);
        if ENERGY {
            // Armature power of each motor, P = i·(R·i + K·w): what the amplifier draws.
            let w_h = hip.ratio * hip_rate;
            let (copper_h, copper_k) = (hip.resistance * i_h * i_h, knee.resistance * i_k * i_k);
            let p_h = copper_h + i_h * hip.torque_constant * w_h;
            let p_k = copper_k + i_k * knee.torque_constant * w_k;
            let drawn = p_h.max_gt(zero) + p_k.max_gt(zero);
            state.elec = s.elec + V::select(V::mask_of(consts.regen), p_h + p_k, drawn);
            state.copper = s.copper + (copper_h + copper_k);
            state.peak = drawn.max_gt(s.peak);
        }

        // 5. Explicit Euler.
        state.y = y_next; // = s.y + dt * s.y_dot
        if ahead {
            pose = pose_next;
        }
        state.y_dot = s.y_dot + dt * y_ddot;
        state.theta_k = s.theta_k + dt * s.omega_k;
        state.omega_k = s.omega_k + dt * omega_k_dot;
        if SEA {
            state.theta_h = s.theta_h + dt * s.omega_h;
            state.omega_h = s.omega_h + dt * omega_h_dot;
        }
        state.k = s.k + one;
    }
}
