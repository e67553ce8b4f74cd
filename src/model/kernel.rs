//! The stance's Euler loop (`docs/model.md`, "Dynamics" and "One jump"), written once over [`Real`] lanes.
//!
//! With `V = f64` it simulates one jump (and can record it); with four AVX2 lanes it simulates
//! four jumps in lock-step (eight, as two groups of four, where that is faster: [`run_avx2`]),
//! and a lane whose jump ends is refilled with the next leg of the batch, so the lanes stay
//! busy until the batch runs dry. Branches become per-lane masks and selects; the rare
//! events (a current step, the end of a jump) leave the vector path for a scalar one. Every
//! lane computes exactly the operations the scalar loop computes, so a jump
//! gives the same bits in any lane width (tests/model_reference.rs checks it).

use super::genome::Profile;
use super::kinematics::{self, PoseV};
use super::lanes::{self, Constants, MAX_LANES, Real};
use super::params::{C_COLLAPSE, C_EXTENDED, G};
use super::robot::{Motor, Robot};
use super::sim::{EndReason, Jump, Leg, Recorder, Sample};

/// Declares a struct of lanes `Name<V>` and its columns `Name<Columns>`: every field's lanes
/// as an array in memory, where one lane is read or written as a scalar struct without a
/// round trip through a vector (`from_columns`, `columns`, `column`, `set_column`,
/// `copy_column`).
macro_rules! lane_struct {
    ($(#[$meta:meta])* $name:ident { $($(#[$field_meta:meta])* $field:ident),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, Default)]
        pub(super) struct $name<V> {
            $($(#[$field_meta])* pub(super) $field: V,)*
        }

        impl<V: Real> $name<V> {
            /// The lanes from their columns.
            #[inline(always)]
            fn from_columns(columns: &$name<Columns>) -> $name<V> {
                $name { $($field: V::from_fn(|i| columns.$field[i]),)* }
            }

            /// The lanes as columns (past `V::LANES`, copies of the last lane).
            #[allow(dead_code, reason = "not every lane struct is read lane by lane")]
            #[inline(always)]
            fn columns(&self) -> $name<Columns> {
                $name {
                    $($field: Columns(std::array::from_fn(|i| self.$field.lane(i.min(V::LANES - 1)))),)*
                }
            }
        }

        impl $name<Columns> {
            /// Lane `i` as a scalar struct.
            #[allow(dead_code, reason = "not every lane struct is read lane by lane")]
            #[inline(always)]
            fn column(&self, i: usize) -> $name<f64> {
                $name { $($field: self.$field[i],)* }
            }

            /// Replace lane `i`.
            #[inline(always)]
            fn set_column(&mut self, i: usize, value: &$name<f64>) {
                $(self.$field[i] = value.$field;)*
            }

            /// Make lane `to` a copy of lane `from`.
            #[inline(always)]
            fn copy_column(&mut self, to: usize, from: usize) {
                $(self.$field[to] = self.$field[from];)*
            }
        }
    };
}

/// One field's lanes in memory (see [`lane_struct`]), aligned so that no group of lanes
/// read as a vector straddles a cache line.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct Columns([f64; MAX_LANES]);

impl std::ops::Index<usize> for Columns {
    type Output = f64;
    #[inline(always)]
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl std::ops::IndexMut<usize> for Columns {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.0[i]
    }
}

lane_struct! {
    /// A motor with its gear ratio, with the constants of its loop hoisted.
    Drive {
        /// Gear ratio n.
        ratio,
        /// V_max/R, A.
        v_over_r,
        /// K/R, A·s/rad.
        k_over_r,
        /// Torque constant K, N·m/A.
        torque_constant,
        /// Viscous damping B, N·m·s/rad.
        damping,
        /// Rotor inertia J, kg·m².
        inertia,
        /// Winding resistance R, Ω.
        resistance,
        /// η_f.
        eta_forward,
        /// The η of the back-driven gearbox, 1/η_b.
        eta_back,
        /// 1/(J·n), for dω/dt.
        inv_j_n,
        /// 1/(η_f·n): the joint torque reflected to the motor, forward.
        inv_eta_forward_n,
        /// 1/(η_b·n): the same, back-driven.
        inv_eta_back_n,
        /// The bitwise differences η_f ^ η_b and 1/(η_f·n) ^ 1/(η_b·n), for
        /// [`Real::select_flip`].
        eta_flip, inv_eta_n_flip,
    }
}

lane_struct! {
    /// What the loop needs of one leg, besides its profiles.
    Consts {
        /// Foot offset x_f0, m.
        x_f0,
        /// Thigh and shank lengths, m.
        l_t, l_s,
        /// 0.5/l_t (the centred kinematics of equal links).
        half_inv_l,
        /// The rest of [`kinematics::EqualOffset`]: x_f0², −x_f0·(0.5/l_t), (0.5/l_t)²,
        /// 1 − (0.5/l_t)²·x_f0².
        x_f2, neg_x_f_h, half_inv_l2, one_minus_h2_x_f2,
        /// The rest of [`kinematics::Links`]: l_t² − l_s², 0.5/l_s, 1/l_t, 1/l_s,
        /// 1/(l_t + l_s), |l_t − l_s|.
        link_k, half_inv_ls, inv_lt, inv_ls, inv_total, link_gap,
        /// Δt, s.
        dt,
        /// The last step index before a timeout (t_max/Δt), as a float (exact).
        last_step,
        /// μ, Ψ_min, θ_max, θ_min.
        mu, psi_min, theta_max, theta_min,
        /// The knee stop and the thigh's limit as the equal-link offset pose compares them
        /// (see the loop): (1 − cos Ψ_min)/2, cos θ_max, sin θ_max.
        stop_c2, cos_theta_max, sin_theta_max,
        /// The knee stop and the shank's limit as the centred pose compares them, on γ = θ_t
        /// (see the loop): [`kinematics::centred_stop_gamma`], −θ_min.
        stop_gamma, neg_theta_min,
        /// Knee spring K_s, N·m/rad.
        k_s,
        /// Hip spring K_t, N·m/rad (unused for the rigid hip).
        k_t,
        /// Body mass, kg.
        body_mass,
        /// m_b·g, N.
        weight,
        /// n_h²·B_h.
        n2_b,
        /// Products of the rigid hip's constants, hoisted out of the loop (each the same
        /// rounding as in the loop): η_f·n_h²·J_h, η_b·n_h²·J_h (of 1/M, both directions),
        /// η_f·n_h, η_b·n_h, J_h·n_h, −n_h²·J_h.
        eta_n2_j_forward, eta_n2_j_back, eta_n_forward, eta_n_back, j_n, neg_n2_j,
        /// Whether the amplifier regenerates (the electrical energy sums P, not max(P, 0)):
        /// a mask kept as a lane ([`Real::mask_of`]).
        regen,
    }
}

lane_struct! {
    /// The state of §4 with the running totals and the commanded currents.
    State {
        y, y_dot, theta_k, omega_k,
        /// θ_h, ω_h: unused for the rigid hip.
        theta_h, omega_h,
        /// The step index k, as a float (exact).
        k,
        y_min, slip, stop, thigh, shank, energy,
        /// Σ of the electrical power drawn (no regeneration) and of the copper loss over the
        /// steps (× Δt at the end: energies), and the peak power ("Energy and power" in
        /// `docs/model.md`).
        elec, copper, peak,
        /// The commanded currents, and the time of the next current step of either motor (∞
        /// after the last of both).
        i_h_cmd, i_k_cmd, next,
        /// sign(i_h_cmd), sign(i_k_cmd): 1, −1 or 0 ([`sign`]).
        sign_h, sign_k,
    }
}

impl Drive<f64> {
    pub(super) fn new(motor: Motor, ratio: f64, v_max: f64) -> Drive<f64> {
        let eta_back = motor.eta_back();
        let inv_eta_forward_n = 1.0 / (motor.eta_forward * ratio);
        let inv_eta_back_n = 1.0 / (eta_back * ratio);
        Drive {
            ratio,
            v_over_r: v_max / motor.resistance,
            k_over_r: motor.torque_constant / motor.resistance,
            torque_constant: motor.torque_constant,
            damping: motor.damping,
            inertia: motor.inertia,
            resistance: motor.resistance,
            eta_forward: motor.eta_forward,
            eta_back,
            inv_j_n: 1.0 / (motor.inertia * ratio),
            inv_eta_forward_n,
            inv_eta_back_n,
            eta_flip: lanes::flip(motor.eta_forward, eta_back),
            inv_eta_n_flip: lanes::flip(inv_eta_forward_n, inv_eta_back_n),
        }
    }
}

impl<V: Real> Drive<V> {
    /// Variant `default`: the sign-symmetric voltage limit and the efficiency of the effective
    /// motor torque τ̄ (§5). Returns (realised current, whether the gearbox drives forward).
    /// `sign` is sign(i_cmd) ([`sign`]), kept beside the command: it changes only when the
    /// command does.
    ///
    /// The current is clamped to [lower, upper] by a minimum and a maximum (one instruction
    /// each, where a blend is three): the same value as "upper above it, lower below it, else
    /// the command" except where a bound is NaN (a runaway state, reported as a collapse) or
    /// a zero of the other sign.
    #[inline(always)]
    fn symmetric(&self, i_cmd: V, sign: V, speed: V) -> (V, V::Mask) {
        let zero = V::splat(0.0);
        let back_emf = self.k_over_r * speed;
        let upper = self.v_over_r - back_emf;
        let lower = -self.v_over_r - back_emf;
        let high = i_cmd.gt(upper);
        let low = i_cmd.lt(lower);
        let current = i_cmd.min_lt(upper).max_gt(lower);
        // The torque's sign is +1 above the limit, −1 below it, else the command's, and the
        // gearbox drives forward where speed·sign ≥ 0. For ±1 that product is ±speed
        // exactly, so the product with the chosen sign need not be on the speed's
        // dependency chain: the limits' masks choose among speed, −speed and speed·sign,
        // compared once. (The other formulation, the masks choosing among the three
        // compares with 0, was 3–6 % faster on Sapphire Rapids, where a 4-lane blend is
        // three micro-operations, and 3.5 % slower on Zen 3, where it is one: 0.964 and
        // 0.965 × its time on three-trial `profile1` and `profile1-noslip` runs. Zen 3 is
        // the machine kind, so this one stays.)
        let commanded = speed * sign;
        let forward = V::select(high, speed, V::select(low, -speed, commanded)).ge(zero);
        (current, forward)
    }

    /// Variant `as_printed`: Eq. 1/3/4 literally — the current is limited only above +θ̇*
    /// (a minimum, as in [`Drive::symmetric`]).
    #[inline(always)]
    fn printed_limit(&self, i_cmd: V, speed: V) -> V {
        let upper = self.v_over_r - self.k_over_r * speed;
        i_cmd.min_lt(upper)
    }

    /// dω/dt of an SEA's joint-side rest angle (Eq. 2 divided by n).
    #[inline(always)]
    fn sea_acceleration(&self, current: V, speed: V, tau: V, forward: V::Mask) -> V {
        let reflected = tau
            * V::select_flip(
                forward,
                self.inv_eta_forward_n,
                self.inv_eta_back_n,
                self.inv_eta_n_flip,
            );
        (self.torque_constant * current - self.damping * speed - reflected) * self.inv_j_n
    }
}

/// 1, −1 or 0 as `x` is positive, negative or neither: the torque's direction a commanded
/// current asks for (§5).
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Everything the kernel keeps of a [`Leg`] besides its profiles.
#[derive(Debug, Clone)]
pub(super) struct Prepared {
    pub(super) consts: Consts<f64>,
    pub(super) hip: Drive<f64>,
    pub(super) knee: Drive<f64>,
    pub(super) initial: State<f64>,
}

impl Consts<f64> {
    /// A leg's constants; n_h²·J and n_h²·B come from its hip drive.
    pub(super) fn new(x_f0: f64, k_s: f64, k_t: f64, robot: &Robot, hip: &Drive<f64>) -> Self {
        let links = kinematics::Links::new(robot.l_t, robot.l_s);
        let equal = kinematics::EqualOffset::new(robot.l_t, x_f0);
        let n2_j = hip.ratio * hip.ratio * hip.inertia;
        Consts {
            link_k: links.k,
            half_inv_ls: links.half_inv_ls,
            inv_lt: links.inv_lt,
            inv_ls: links.inv_ls,
            inv_total: links.inv_total,
            link_gap: links.gap,
            x_f0,
            l_t: robot.l_t,
            l_s: robot.l_s,
            half_inv_l: equal.h,
            x_f2: equal.x_f2,
            neg_x_f_h: equal.neg_x_f_h,
            half_inv_l2: equal.h2,
            one_minus_h2_x_f2: equal.one_minus_h2_x_f2,
            dt: robot.dt,
            last_step: f64::from(robot.steps()),
            mu: robot.mu,
            psi_min: robot.psi_min,
            theta_max: robot.theta_max,
            theta_min: robot.theta_min,
            stop_c2: kinematics::knee_stop_c2(robot.psi_min),
            stop_gamma: kinematics::centred_stop_gamma(robot.psi_min),
            neg_theta_min: -robot.theta_min,
            cos_theta_max: robot.theta_max.cos(),
            sin_theta_max: robot.theta_max.sin(),
            k_s,
            k_t,
            body_mass: robot.m_b,
            weight: robot.m_b * G,
            n2_b: hip.ratio * hip.ratio * hip.damping,
            eta_n2_j_forward: hip.eta_forward * n2_j,
            eta_n2_j_back: hip.eta_back * n2_j,
            eta_n_forward: hip.eta_forward * hip.ratio,
            eta_n_back: hip.eta_back * hip.ratio,
            j_n: hip.inertia * hip.ratio,
            neg_n2_j: -n2_j,
            regen: if robot.regeneration {
                lanes::TRUE_LANE
            } else {
                0.0
            },
        }
    }
}

impl State<f64> {
    /// The state at k = 0: at rest at (y_b0, θ_k0, θ_h0), the profiles at their first current.
    pub(super) fn initial(
        y_b0: f64,
        theta_k0: f64,
        theta_h0: f64,
        hip: &Profile,
        knee: &Profile,
    ) -> Self {
        let first = |times: &[f64]| times.first().copied().unwrap_or(f64::INFINITY);
        State {
            y: y_b0,
            y_dot: 0.0,
            theta_k: theta_k0,
            omega_k: 0.0,
            theta_h: theta_h0,
            omega_h: 0.0,
            k: 0.0,
            y_min: f64::INFINITY,
            slip: 0.0,
            stop: 0.0,
            thigh: 0.0,
            shank: 0.0,
            energy: 0.0,
            elec: 0.0,
            copper: 0.0,
            peak: 0.0,
            i_h_cmd: hip.currents[0],
            i_k_cmd: knee.currents[0],
            sign_h: sign(hip.currents[0]),
            sign_k: sign(knee.currents[0]),
            next: first(&hip.times).min(first(&knee.times)),
        }
    }
}

/// The jump of a lane that ended: the scalar epilogue of the loop.
/// `dt` and `leg_length` are the lane's robot's Δt and l_t + l_s.
/// Without `energy` the electrical totals were not accumulated: they are NaN.
fn finish(
    reason: EndReason,
    t: f64,
    s: &State<f64>,
    y_min: f64,
    dt: f64,
    leg_length: f64,
    energy: bool,
) -> Jump {
    let totals = [
        s.slip, s.stop, s.thigh, s.shank, s.energy, s.elec, s.copper, s.peak,
    ];
    // A runaway (non-finite) state is no jump at all: a collapse, its non-finite numbers
    // reported as 0 so that no output is ever NaN or infinite.
    let runaway = !(s.y.is_finite() && s.y_dot.is_finite() && s.energy.is_finite());
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    let (reason, height) = match reason {
        _ if runaway => (EndReason::Collapse, 0.0),
        EndReason::Liftoff | EndReason::Extension => {
            let height = s.y + s.y_dot.max(0.0).powi(2) / (2.0 * G);
            if height.is_finite() {
                (reason, height)
            } else {
                (EndReason::Collapse, 0.0)
            }
        }
        EndReason::Collapse | EndReason::Timeout => (reason, 0.0),
    };
    let totals = totals.map(finite);
    let electrical = |x: f64| if energy { x } else { f64::NAN };
    Jump {
        end_reason: reason,
        height_m: height,
        end_time_s: t,
        end_height_m: finite(s.y),
        end_velocity_mps: finite(s.y_dot),
        y_min_m: finite(y_min),
        slip_time_s: totals[0],
        knee_stop_time_s: totals[1],
        thigh_max_time_s: totals[2],
        shank_min_time_s: totals[3],
        energy_j: totals[4],
        energy_elec_j: electrical(totals[5] * dt),
        energy_copper_j: electrical(totals[6] * dt),
        power_peak_w: electrical(totals[7]),
        dt_s: dt,
        leg_length_m: leg_length,
    }
}

/// A jump handed from one lane type to another mid-stance ([`run_from`]): its leg, where it
/// is in its profiles, and its state at the start of a step that is still to run.
#[derive(Debug, Clone, Copy)]
pub(super) struct InFlight {
    slot: usize,
    hip_step: usize,
    knee_step: usize,
    state: State<f64>,
}

/// Which leg each lane simulates, where each lane is in its profiles, and the lanes' legs'
/// constants as columns: a lane refilled writes its own (one scalar struct), and the loop
/// reads them back as vectors ([`Lanes::constants`]), where gathering every lane's from its
/// leg (as many loads and inserts as lanes, for every field) cost the offset foot's
/// eight-lane kernel 2 % of a search.
struct Lanes<'a> {
    legs: &'a [&'a Leg],
    /// Jumps to resume before the next leg is loaded, and how many of them are taken.
    pending: &'a [InFlight],
    resumed: usize,
    /// The leg index of each lane.
    slot: [usize; MAX_LANES],
    /// Whether the lane's result is wanted (an idle lane shadows an active one).
    active: [bool; MAX_LANES],
    hip_step: [usize; MAX_LANES],
    knee_step: [usize; MAX_LANES],
    /// The next leg to load.
    next: usize,
    /// The constants of each lane's leg. (Boxed: held in the struct itself, 6 KB of it, the
    /// loop compiled slower, `simulate` on offset rigid-hip genomes 0.27 s against 0.26.)
    consts: Box<Consts<Columns>>,
    hip: Box<Drive<Columns>>,
    knee: Box<Drive<Columns>>,
}

impl<'a> Lanes<'a> {
    /// The first `lanes` jumps of `pending`, then of `legs` from `from` on, in lanes, and
    /// each lane's state; `None` when there is no jump at all. Idle lanes shadow lane 0.
    fn new(
        legs: &'a [&'a Leg],
        pending: &'a [InFlight],
        from: usize,
        lanes: usize,
    ) -> Option<(Lanes<'a>, State<Columns>)> {
        let mut this = Lanes {
            legs,
            pending,
            resumed: 0,
            slot: [0; MAX_LANES],
            active: [false; MAX_LANES],
            hip_step: [0; MAX_LANES],
            knee_step: [0; MAX_LANES],
            next: from,
            consts: Box::default(),
            hip: Box::default(),
            knee: Box::default(),
        };
        let mut states = State::<Columns>::default();
        for i in 0..lanes {
            match this.refill(i) {
                Some(state) => states.set_column(i, &state),
                None if i == 0 => return None,
                None => {
                    this.shadow(i, 0);
                    states.copy_column(i, 0);
                }
            }
        }
        Some((this, states))
    }

    /// Whether every jump has been loaded into a lane.
    fn dry(&self) -> bool {
        self.resumed >= self.pending.len() && self.next >= self.legs.len()
    }

    /// The lanes' legs' constants. (A function, not a closure, so that it is inlined into
    /// the vector kernel and compiled with its target features.)
    #[inline(always)]
    fn constants<V: Real>(&self) -> (Consts<V>, Drive<V>, Drive<V>) {
        (
            Consts::from_columns(&self.consts),
            Drive::from_columns(&self.hip),
            Drive::from_columns(&self.knee),
        )
    }

    /// Load the next jump into lane `i` (a pending one first, else the next leg from its
    /// start) and return its state; `None` (and the lane idle) when none is left.
    fn refill(&mut self, i: usize) -> Option<State<f64>> {
        let (slot, hip_step, knee_step, state) = if let Some(jump) = self.pending.get(self.resumed)
        {
            self.resumed += 1;
            (jump.slot, jump.hip_step, jump.knee_step, jump.state)
        } else if self.next < self.legs.len() {
            self.next += 1;
            let slot = self.next - 1;
            (slot, 0, 0, self.legs[slot].prepared.initial)
        } else {
            self.active[i] = false;
            return None;
        };
        self.active[i] = true;
        (self.slot[i], self.hip_step[i], self.knee_step[i]) = (slot, hip_step, knee_step);
        let prepared = &self.legs[slot].prepared;
        self.consts.set_column(i, &prepared.consts);
        self.hip.set_column(i, &prepared.hip);
        self.knee.set_column(i, &prepared.knee);
        Some(state)
    }

    /// Make idle lane `i` a copy of lane `leader` (its leg, its constants and its profile
    /// position; the caller copies the state). An idle lane computes what its leader
    /// computes, so it ends when the leader does and never on its own.
    fn shadow(&mut self, i: usize, leader: usize) {
        self.slot[i] = self.slot[leader];
        self.hip_step[i] = self.hip_step[leader];
        self.knee_step[i] = self.knee_step[leader];
        self.consts.copy_column(i, leader);
        self.hip.copy_column(i, leader);
        self.knee.copy_column(i, leader);
    }

    /// Advance lane `i`'s profiles to time `t` (`t >= t_j` switches to step j + 1): the hip's
    /// and the knee's commanded currents, and the time of either motor's next step.
    fn advance(&mut self, i: usize, t: f64) -> (f64, f64, f64) {
        let leg = self.legs[self.slot[i]];
        let next = |profile: &Profile, step: &mut usize| {
            while *step < profile.times.len() && t >= profile.times[*step] {
                *step += 1;
            }
            let at = profile.times.get(*step).copied().unwrap_or(f64::INFINITY);
            (profile.currents[*step], at)
        };
        let (i_h, next_h) = next(&leg.hip_profile, &mut self.hip_step[i]);
        let (i_k, next_k) = next(&leg.knee_profile, &mut self.knee_step[i]);
        (i_h, i_k, next_h.min(next_k))
    }
}

/// Which lanes ended at a step, and how (bit i for lane i).
struct Ended {
    lanes: u32,
    valid: u32,
    extended: u32,
    timeout: u32,
}

/// The lanes in `ended` end their jumps at time `t`: write each active lane's [`Jump`], load
/// the next jumps, make every idle lane shadow an active one and read the constants anew.
/// Returns the lanes' new state; [`After::Done`] when no lane is active any more (the batch
/// is done), and [`After::Handoff`] with the active lanes' jumps when every jump is loaded
/// and at most `handoff` lanes are active.
///
/// The state goes in and out by value, and the loop passes copies made on the cold path
/// (`black_box`): a loop variable whose address reaches a call lives in memory, every field
/// stored each step beside the registers it is computed in. (Passed by value alone, it
/// still did: rustc hands a large moved argument over as the local's own address, and the
/// profile1 kernel stored its 19 state fields twice a step.)
///
/// Out of line and cold: it runs once per jump, and inlined it would make the loop keep the
/// whole state in memory. (It needs no target feature: it moves lanes, it computes none.)
#[cold]
#[inline(never)]
#[allow(
    clippy::too_many_arguments,
    reason = "the loop's locals, passed as they are"
)]
fn end_lanes<V: Real, const ENERGY: bool>(
    ended: &Ended,
    t: &V,
    y_min: &V,
    state: State<V>,
    consts: &Consts<V>,
    lanes: &mut Lanes,
    out: &mut [Jump],
    handoff: usize,
) -> After<V> {
    // As columns, a lane read and written as a scalar struct: replacing one lane of a
    // vector in place goes through memory, a store of the vector, one of the lane and a
    // load of the vector that must wait for both, for every field of every lane refilled
    // (`end_lanes` took 1.5–2.7 % of a one-thread `simulate` run that way).
    let mut each = state.columns();
    for i in (0..V::LANES).filter(|i| ended.lanes & (1 << i) != 0) {
        let bit = 1 << i;
        let lane = each.column(i);
        let dt = consts.dt.lane(i);
        let (reason, t, y_min) = if ended.timeout & bit != 0 {
            (
                EndReason::Timeout,
                consts.last_step.lane(i) * dt,
                lane.y_min,
            )
        } else if ended.valid & bit == 0 {
            (EndReason::Collapse, t.lane(i), y_min.lane(i))
        } else if ended.extended & bit != 0 {
            (EndReason::Extension, t.lane(i), y_min.lane(i))
        } else {
            // Liftoff: the only other way a stance ends.
            (EndReason::Liftoff, t.lane(i), y_min.lane(i))
        };
        if lanes.active[i] {
            let leg_length = consts.l_t.lane(i) + consts.l_s.lane(i);
            out[lanes.slot[i]] = finish(reason, t, &lane, y_min, dt, leg_length, ENERGY);
        }
        if let Some(next) = lanes.refill(i) {
            each.set_column(i, &next);
        }
    }
    let busy = || (0..V::LANES).filter(|&i| lanes.active[i]);
    let Some(leader) = busy().next() else {
        return After::Done;
    };
    if lanes.dry() && busy().count() <= handoff {
        let jumps = busy().map(|i| InFlight {
            slot: lanes.slot[i],
            hip_step: lanes.hip_step[i],
            knee_step: lanes.knee_step[i],
            state: each.column(i),
        });
        return After::Handoff(jumps.collect());
    }
    for i in 0..V::LANES {
        if !lanes.active[i] {
            lanes.shadow(i, leader);
            each.copy_column(i, leader);
        }
    }
    After::Go(State::from_columns(&each))
}

/// What [`end_lanes`] hands back to the loop.
enum After<V> {
    /// Go on with this state (and the lanes' legs' constants, [`Lanes::constants`]).
    Go(State<V>),
    /// Every jump has ended.
    Done,
    /// Stop, and hand these jumps on.
    Handoff(Vec<InFlight>),
}

/// The kinematics a leg's links and foot allow, as the kernel's `LINKS`: 2 for equal links with
/// the foot under the hip (the trig-free centred form), 1 for equal links with the foot
/// offset ([`pose_at`]: `offset_equal` for a rigid hip; for an SEA hip one `acos` serves the
/// hip and the foot, c_t = c_s, the bits of the general form on the same leg), 0 for any
/// other.
pub(super) fn links(x_f0: f64, l_t: f64, l_s: f64) -> u8 {
    match (l_t == l_s, x_f0 == 0.0) {
        (true, true) => 2,
        (true, false) => 1,
        (false, _) => 0,
    }
}

/// Whether the pose of [`pose_at`] is [`kinematics::offset_equal`]'s, whose `fold` and
/// `reach` are c² and which has no ψ, and no θ_t to spare (see the loop's penalty clocks).
const fn squared_pose(links: u8, sea: bool) -> bool {
    links == 1 && !sea
}

/// The pose at height `y` of the lanes' legs ([`links`]'s `LINKS`, the hip an SEA or not).
///
/// The offset foot on equal links has two forms. With a rigid hip the pose needs θ_s alone
/// and runs in the step before (`ahead`): [`kinematics::offset_equal`], with one square
/// root, one division and one [`angle_of`](super::lanes::angle_of) on its chain, is
/// 0.85 × the time of the φ ± γ form (`scripts/kernel-ab`, Zen 3, AVX2). With an SEA hip
/// the pose needs both angles within its own step, and two `angle_of` were 1.09–1.12 × the
/// time of φ ± γ, where φ's `asin` and γ's `acos` run side by side: it keeps that form.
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

/// Simulate `legs` (all of one kind: [`links`], hip SEA or rigid, variant printed or not)
/// into `out`, `V::LANES` at a time. `recorder` sees lane 0 (use it with one leg).
/// `ENERGY` accumulates the electrical energy, copper loss and peak power; without it (a
/// search whose objective needs none of them) those are NaN and every other result is the
/// same bits.
#[inline(always)]
pub(super) fn run<
    V: Real,
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
    R,
>(
    legs: &[&Leg],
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
/// finish ([`run_avx2`]). A jump's bits do not depend on the lanes it steps in, nor on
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
    legs: &[&Leg],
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
    // only if it comes first in the step, not after the dynamics. Same values, same bits;
    // 6 % faster on the centred sets and 3 % on the offset rigid hip (`scripts/kernel-ab`,
    // AVX2; 5–8 % at AVX-512 width). The offset pose with an SEA hip carries too many
    // values for the sixteen AVX2 registers that way and was 4–8 % slower: it keeps the
    // pose in its own step.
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

        let (i_h, tau_t, y_ddot, omega_h_dot, hip_rate) = if SEA {
            let tau_t = consts.k_t * (s.theta_h - pose.theta_t);
            let w_h = hip.ratio * s.omega_h;
            let (i_h, forward_h) = if PRINTED {
                // The hip SEA extends at negative speed: evaluate the printed limit in its
                // mirrored frame.
                (-hip.printed_limit(-i_h_cmd, -w_h), (w_h * tau_t).ge(zero))
            } else {
                hip.symmetric(i_h_cmd, state.sign_h, w_h)
            };
            let omega_h_dot = hip.sea_acceleration(i_h, w_h, tau_t, forward_h);
            let y_ddot = (plus_beta::<V, LINKS>(pose.alpha * tau_t, &pose, tau_s) - consts.weight)
                / consts.body_mass;
            (i_h, tau_t, y_ddot, omega_h_dot, s.omega_h)
        } else {
            let (alpha, alpha_prime) = (pose.alpha, pose.alpha_prime);
            let (n_h, n2_b) = (hip.ratio, consts.n2_b);
            let y_dot = s.y_dot;
            let w_h = n_h * alpha * y_dot;
            // 1/M = 1/(m_b + η·n_h²·J·α²) of the gearbox's direction, with `one` for its
            // 1. It depends on ẏ only through η, so the symmetric variant computes it for
            // both directions, off the ẏ → ÿ chain, and selects. (Macros, not closures: a
            // closure is compiled without the kernel's target features.)
            macro_rules! inv_mass {
                ($eta_n2_j:expr, $one:expr) => {
                    $one / (consts.body_mass + $eta_n2_j * alpha * alpha)
                };
            }
            // Eq. 8–10 with T_m = K·i and C = −n_h²·J·α'. (A macro, not a closure: a
            // closure is compiled without the kernel's target features.)
            macro_rules! rigid {
                // η, 1/M and η·n_h of the gearbox's direction.
                ($i_h:expr, $eta:expr, $inv_mass:expr, $eta_n:expr) => {{
                    let (i_h, eta, inv_mass, eta_n): (V, V, V, V) = ($i_h, $eta, $inv_mass, $eta_n);
                    let torque = hip.torque_constant * i_h;
                    let coriolis = consts.neg_n2_j * alpha_prime;
                    let y_ddot = (plus_beta::<V, LINKS>(
                        alpha
                            * eta
                            * (n_h * torque + coriolis * y_dot * y_dot - alpha * n2_b * y_dot),
                        &pose,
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
                // Both directions' 1/M first: they need only the pose. One 1 comes from the
                // opaque table: given the same numerator LLVM turns a select of two
                // divisions into a division of a select, the division back on the ẏ chain
                // (0.95–0.98 × the time with the two divisions, `scripts/kernel-ab` on Zen 3).
                let (inv_mass_f, inv_mass_b) = (
                    inv_mass!(consts.eta_n2_j_forward, one),
                    inv_mass!(consts.eta_n2_j_back, k.one()),
                );
                let (i_h, forward_h) = hip.symmetric(i_h_cmd, state.sign_h, w_h);
                // η·n_h a product rather than another select: a blend costs more than a
                // multiply. (η_f·n_h²·J is eta_n2_j_forward to the bit, and so for η_b.)
                let eta = V::select_flip(forward_h, hip.eta_forward, hip.eta_back, hip.eta_flip);
                let inv_mass = V::select(forward_h, inv_mass_f, inv_mass_b);
                let (y_ddot, tau_t) = rigid!(i_h, eta, inv_mass, eta * n_h);
                (i_h, tau_t, y_ddot, zero, alpha * y_dot)
            }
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

/// [`run`] on AVX2 lanes: four, or two groups of four stepped as one ([`Pair`]) for the
/// kinds whose step that measured faster on Zen 3 (`scripts/kernel-ab`, one thread; the same
/// bits either way): the rigid hip with the foot offset on equal links (0.90 × the time of
/// one group, and 0.94 on three-trial one-thread `run --preset profile1-noslip`) and unequal
/// links (0.97). Their pose's chain — a square root and a division, then `angle_of`, or
/// `asin` and `acos` — is long, and a second group's independent step fills the reorder
/// window while one waits on it. The centred rigid hip gains less (profile1-like 0.953,
/// crouch-like 0.943 with `simulate`; 0.980 on a one-thread `run --preset profile1` with
/// populations of 3 000), less than a short batch's end costs at eight lanes (three-trial
/// `run --preset profile1`, batches of 150 legs: 1.016; `actuator` 1.101): it takes two
/// groups only on long batches. The centred SEA hip (actuator-like 0.991) and the SEA hip
/// with the foot offset (1.005) keep one.
///
/// A pair hands its jumps to one group once every leg is loaded and at most four lanes are
/// busy ([`run_from`]), so that a batch's end idles four lanes at most, not eight: 0.974 ×
/// the time of `run --preset profile1-noslip` without the handoff (Zen 5 at AVX2 width,
/// three rounds of A, B, B, A).
///
/// [`Pair`]: super::lanes::pair::Pair
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn run_avx2<
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
>(
    legs: &[&Leg],
    out: &mut [Jump],
) {
    use super::lanes::{avx2::F64x4, pair::Pair};
    // A batch's end leaves lanes idle while its last jumps finish, about half a jump each,
    // twice as many at eight lanes: on a search's batches of some 150 legs that cost more
    // than the centred rigid hip gains (below), on `simulate`'s long ones it does not.
    const LONG_BATCH: usize = 1024;
    let long = legs.len() >= LONG_BATCH;
    if squared_pose(LINKS, SEA) || LINKS == 0 || (LINKS == 2 && !SEA && long) {
        // SAFETY: the caller's contract.
        let rest = unsafe {
            avx2_run_from::<Pair<F64x4>, ENERGY, LINKS, SEA, PRINTED>(
                legs,
                out,
                &[],
                0,
                F64x4::LANES,
            )
        };
        // SAFETY: the same.
        unsafe {
            avx2_run_from::<F64x4, ENERGY, LINKS, SEA, PRINTED>(legs, out, &rest, legs.len(), 0)
        };
    } else {
        run::<F64x4, ENERGY, LINKS, SEA, PRINTED, ()>(legs, out, &mut ());
    }
}

/// [`run_from`] on AVX2 lanes of type `V`, its loop a function of its own.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn avx2_run_from<
    V: Real,
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
>(
    legs: &[&Leg],
    out: &mut [Jump],
    pending: &[InFlight],
    from: usize,
    handoff: usize,
) -> Vec<InFlight> {
    run_from::<V, ENERGY, LINKS, SEA, PRINTED, ()>(legs, out, &mut (), pending, from, handoff)
}

/// [`run`] on eight AVX-512 lanes. (Handing a batch's last four jumps to four AVX2 lanes, as
/// [`run_avx2`]'s pair does, gained nothing here: 1.000 and 0.997 × the time of `run
/// --preset profile1` and `profile1-noslip` on Zen 5, whose 512-bit step costs what a
/// 256-bit one does.)
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn run_avx512<
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
>(
    legs: &[&Leg],
    out: &mut [Jump],
) {
    run::<super::lanes::avx512::F64x8, ENERGY, LINKS, SEA, PRINTED, ()>(legs, out, &mut ());
}

#[cfg(test)]
mod tests {
    use super::{Drive, Real};
    use crate::model::robot::Robot;

    /// A command, its sign and a speed.
    type Case = (f64, f64, f64);
    /// The current's bits and whether the gearbox drives forward.
    type Got = (u64, bool);

    /// What [`Drive::symmetric`] computes, written as §5 reads: the current clamped to the
    /// voltage limits, and the gearbox forward where speed·(the torque's sign) ≥ 0.
    fn literal(drive: &Drive<f64>, i_cmd: f64, sign: f64, speed: f64) -> Got {
        let back_emf = drive.k_over_r * speed;
        let (upper, lower) = (drive.v_over_r - back_emf, -drive.v_over_r - back_emf);
        let (high, low) = (i_cmd > upper, i_cmd < lower);
        let current = i_cmd.min_lt(upper).max_gt(lower);
        let torque_sign = if high {
            1.0
        } else if low {
            -1.0
        } else {
            sign
        };
        (current.to_bits(), speed * torque_sign >= 0.0)
    }

    /// Commands, signs and speeds around the limits, with the zeros, infinities and NaN.
    fn cases(drive: &Drive<f64>) -> Vec<Case> {
        let limit = drive.v_over_r;
        let speeds = [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            0.5,
            -0.5,
            3.0,
            -3.0,
            1e3,
            -1e3,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let commands = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            limit,
            -limit,
            2.0 * limit,
            -2.0 * limit,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut cases = Vec::new();
        for &speed in &speeds {
            // The command at the limit this speed sets, and its neighbours.
            let upper = drive.v_over_r - drive.k_over_r * speed;
            let near = [upper, upper.next_up(), upper.next_down()];
            for &i_cmd in commands.iter().chain(&near) {
                for sign in [1.0, -1.0, 0.0, super::sign(i_cmd)] {
                    cases.push((i_cmd, sign, speed));
                }
            }
        }
        cases
    }

    /// The gearbox direction is the literal product's truth in every lane width.
    #[test]
    fn the_gearbox_direction_is_the_literal_one_at_every_width() {
        let robot = Robot::PROTOTYPE;
        for drive in [
            Drive::new(robot.knee_motor, 40.0, robot.v_max),
            Drive::new(robot.hip_motor, 15.0, robot.v_max),
        ] {
            let cases = cases(&drive);
            for &(i_cmd, sign, speed) in &cases {
                let (current, forward) = drive.symmetric(i_cmd, sign, speed);
                assert_eq!(
                    (current.to_bits(), forward),
                    literal(&drive, i_cmd, sign, speed),
                    "scalar at i = {i_cmd}, sign = {sign}, speed = {speed}"
                );
            }
            #[cfg(target_arch = "x86_64")]
            check_vectors(&drive, &cases);
        }
    }

    #[cfg(target_arch = "x86_64")]
    fn check_vectors(drive: &Drive<f64>, cases: &[Case]) {
        use crate::model::lanes::{avx2::F64x4, avx512::F64x8};
        macro_rules! lanes {
            ($name:ident, $feature:literal, $ty:ty, $n:literal) => {
                #[target_feature(enable = $feature)]
                fn $name(drive: &Drive<f64>, chunk: &[Case]) -> [Got; $n] {
                    let mut columns = Drive::<super::Columns>::default();
                    for i in 0..crate::model::lanes::MAX_LANES {
                        columns.set_column(i, drive);
                    }
                    let lanes = Drive::<$ty>::from_columns(&columns);
                    let (current, forward) = lanes.symmetric(
                        <$ty>::from_fn(|i| chunk[i].0),
                        <$ty>::from_fn(|i| chunk[i].1),
                        <$ty>::from_fn(|i| chunk[i].2),
                    );
                    let forward = <$ty>::bits(forward);
                    std::array::from_fn(|i| (current.lane(i).to_bits(), forward & (1 << i) != 0))
                }
            };
        }
        lanes!(four, "avx2", F64x4, 4);
        lanes!(eight, "avx512f", F64x8, 8);
        // Every chunk of `lanes` cases through one width's `symmetric`, against the literal.
        let check = |width: &str, lanes: usize, symmetric: &dyn Fn(&[Case]) -> Vec<Got>| {
            for chunk in cases.chunks_exact(lanes) {
                for (got, &(i_cmd, sign, speed)) in symmetric(chunk).into_iter().zip(chunk) {
                    assert_eq!(
                        got,
                        literal(drive, i_cmd, sign, speed),
                        "{width} at i = {i_cmd}, sign = {sign}, speed = {speed}"
                    );
                }
            }
        };
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected above.
            check("AVX2", 4, &|chunk| unsafe { four(drive, chunk) }.to_vec());
        } else {
            eprintln!("skipped: this CPU has no avx2");
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F was detected above.
            check("AVX-512", 8, &|chunk| {
                unsafe { eight(drive, chunk) }.to_vec()
            });
        } else {
            eprintln!("skipped: this CPU has no avx512f");
        }
    }

    /// Jumps handed from one lane type to another mid-stance ([`super::run_from`]), at every
    /// handoff size and with more jumps pending than the next type has lanes, end as they do
    /// alone, to the bit.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn handed_over_jumps_equal_single_jumps_bitwise() {
        use super::{InFlight, Jump, Leg, avx2_run_from, run_from};
        use crate::model::genome::Genome;
        use crate::model::genome::Variant;
        use crate::model::lanes::{avx2::F64x4, pair::Pair};
        if !is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        // Equal links with the foot offset and a rigid hip (the kernel's `LINKS` = 1), of
        // different lengths so that the jumps end at different steps.
        let legs: Vec<Leg> = (0..37)
            .map(|i| {
                let x = f64::from(i);
                let genome = Genome {
                    x_f0: 0.004 * (x % 9.0 - 4.0) + 0.001,
                    i_h: Some(vec![1.0 - x % 4.0, -7.5]),
                    t_h: vec![0.05 + 0.003 * (x % 17.0)],
                    i_k: Some(vec![2.0 + x % 3.0, 12.0]),
                    t_k: vec![0.06 + 0.002 * (x % 13.0)],
                    ..Genome::prototype(0.1 + 0.0007 * (x % 101.0))
                };
                Leg::new(&genome, Variant::Default).unwrap()
            })
            .collect();
        let legs: Vec<&Leg> = legs.iter().collect();
        assert!(legs.iter().all(|leg| leg.kind() == 1));
        let alone: Vec<String> = legs
            .iter()
            .map(|leg| {
                let mut out = [Jump::UNSET];
                super::run::<f64, true, 1, false, false, ()>(&[leg], &mut out, &mut ());
                format!("{:?}", out[0])
            })
            .collect();
        for handoff in 0..=8 {
            let mut out = vec![Jump::UNSET; legs.len()];
            // SAFETY: the CPU has AVX2 (checked above).
            let rest: Vec<InFlight> = unsafe {
                avx2_run_from::<Pair<F64x4>, true, 1, false, false>(
                    &legs,
                    &mut out,
                    &[],
                    0,
                    handoff,
                )
            };
            assert!(rest.len() <= handoff, "{handoff}: {} handed on", rest.len());
            // SAFETY: as above.
            let rest = unsafe {
                avx2_run_from::<F64x4, true, 1, false, false>(&legs, &mut out, &rest, legs.len(), 2)
            };
            let rest = run_from::<f64, true, 1, false, false, ()>(
                &legs,
                &mut out,
                &mut (),
                &rest,
                legs.len(),
                0,
            );
            assert!(rest.is_empty());
            let got: Vec<String> = out.iter().map(|jump| format!("{jump:?}")).collect();
            assert_eq!(got, alone, "handoff at {handoff} busy lanes");
        }
    }
}
