//! The lanes' bookkeeping and the end of a jump: which leg each lane simulates ([`Lanes`]),
//! loading a lane with the next jump (`refill`), and the cold path that ends the jumps of a
//! step, writes their [`Jump`]s and refills their lanes ([`end_lanes`]).

use super::drive::Drive;
use super::layout::Columns;
use super::prepared::{Consts, Prepared, State};
use crate::model::genome::Profile;
use crate::model::jump::{EndReason, Jump};
use crate::model::lanes::{MAX_LANES, Real};
use crate::model::params::G;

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

/// A jump handed from one lane type to another mid-stance ([`run_from`](super::step::run_from)): its leg, where it
/// is in its profiles, and its state at the start of a step that is still to run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct InFlight {
    slot: usize,
    hip_step: usize,
    knee_step: usize,
    state: State<f64>,
}

/// Which leg each lane simulates, where each lane is in its profiles, and the lanes' legs'
/// constants as columns: a lane refilled writes its own (one scalar struct), and the loop
/// reads them back as vectors ([`Lanes::constants`]), rather than gathering every lane's
/// from its leg at every jump's end (as many loads and inserts as lanes, for every field).
pub(super) struct Lanes<'a> {
    legs: &'a [&'a Prepared],
    /// Jumps to resume before the next leg is loaded, and how many of them are taken.
    pending: &'a [InFlight],
    resumed: usize,
    /// The leg index of each lane.
    slot: [usize; MAX_LANES],
    /// Whether the lane's result is wanted (an idle lane shadows an active one).
    pub(super) active: [bool; MAX_LANES],
    hip_step: [usize; MAX_LANES],
    knee_step: [usize; MAX_LANES],
    /// The next leg to load.
    next: usize,
    /// The constants of each lane's leg, boxed: held in the struct itself (6 KB), they make
    /// the loop compile slower.
    consts: Box<Consts<Columns>>,
    hip: Box<Drive<Columns>>,
    knee: Box<Drive<Columns>>,
}

impl<'a> Lanes<'a> {
    /// The first `lanes` jumps of `pending`, then of `legs` from `from` on, in lanes, and
    /// each lane's state; `None` when there is no jump at all. Idle lanes shadow lane 0.
    pub(super) fn new(
        legs: &'a [&'a Prepared],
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
    pub(super) fn constants<V: Real>(&self) -> (Consts<V>, Drive<V>, Drive<V>) {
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
            (slot, 0, 0, self.legs[slot].initial)
        } else {
            self.active[i] = false;
            return None;
        };
        self.active[i] = true;
        (self.slot[i], self.hip_step[i], self.knee_step[i]) = (slot, hip_step, knee_step);
        let prepared = self.legs[slot];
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
    pub(super) fn advance(&mut self, i: usize, t: f64) -> (f64, f64, f64) {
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
pub(super) struct Ended {
    pub(super) lanes: u32,
    pub(super) valid: u32,
    pub(super) extended: u32,
    pub(super) timeout: u32,
}

/// The lanes in `ended` end their jumps at time `t`: write each active lane's [`Jump`], load
/// the next jumps, make every idle lane shadow an active one and read the constants anew.
/// Returns the lanes' new state; [`After::Done`] when no lane is active any more (the batch
/// is done), and [`After::Handoff`] with the active lanes' jumps when every jump is loaded
/// and at most `handoff` lanes are active.
///
/// The state goes in and out by value, and the loop passes copies made on the cold path
/// (`black_box`): a loop variable whose address reaches a call lives in memory, every field
/// stored each step beside the registers it is computed in. (Passed by value alone it
/// still would: rustc hands a large moved argument over as the local's own address.)
///
/// Out of line and cold: it runs once per jump, and inlined it would make the loop keep the
/// whole state in memory. (It needs no target feature: it moves lanes, it computes none.)
#[cold]
#[inline(never)]
#[allow(
    clippy::too_many_arguments,
    reason = "the loop's locals, passed as they are"
)]
pub(super) fn end_lanes<V: Real, const ENERGY: bool>(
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
    // load of the vector that must wait for both, for every field of every lane refilled.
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
pub(super) enum After<V> {
    /// Go on with this state (and the lanes' legs' constants, [`Lanes::constants`]).
    Go(State<V>),
    /// Every jump has ended.
    Done,
    /// Stop, and hand these jumps on.
    Handoff(Vec<InFlight>),
}
