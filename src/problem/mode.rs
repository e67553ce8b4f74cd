//! The jump mode of a simulated stance — crouch, countermovement or catapult (the paper's
//! Section IV names) — classified from the trajectory by the rule of `docs/model.md`,
//! "Jump modes".
//!
//! The rule looks at the dip of the hip below its start, y_b0 − y_min, and at the knee spring
//! during it:
//!
//! 1. no liftoff, or a top of flight not above y_b0 (the foot unloaded while the body fell)
//!    → `none`;
//! 2. the hip never dips more than [`DIP_CROUCH_M`] below y_b0 → `crouch` (it rises from the
//!    start);
//! 3. it dips [`DIP_COUNTERMOVEMENT_M`] or more → `countermovement` (the body falls and is
//!    caught);
//! 4. a smaller dip during which the knee spring loads — its torque at the lowest point at
//!    least [`SPRING_LOADING`] times its static value at t = 0 — → `catapult` (the weight is
//!    put onto the knee spring, which is loaded before the release); a small dip without
//!    loading the spring is a small `countermovement`.

use serde::{Deserialize, Serialize};

use crate::model::{EndReason, Jump, Leg, Recorder, Sample};

/// Largest dip below y_b0 of a crouch jump, m.
pub const DIP_CROUCH_M: f64 = 0.002;
/// Smallest dip of a countermovement jump whatever the spring does, m.
pub const DIP_COUNTERMOVEMENT_M: f64 = 0.030;
/// Knee-spring torque at the lowest point over its value at t = 0 that makes a small dip a
/// catapult.
pub const SPRING_LOADING: f64 = 1.5;

/// How a jump uses its stance (`docs/model.md`, "Jump modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JumpMode {
    /// The hip rises from the start (Table III).
    Crouch,
    /// The body falls first and is caught: the stretch by the falling body (Table IV, first).
    Countermovement,
    /// The hip settles slightly while the knee spring loads, then releases (Table IV, second).
    Catapult,
    /// The leg did not lift off, or its top of flight is not above its start.
    None,
}

impl JumpMode {
    /// The name in JSON and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            JumpMode::Crouch => "crouch",
            JumpMode::Countermovement => "countermovement",
            JumpMode::Catapult => "catapult",
            JumpMode::None => "none",
        }
    }
}

impl std::fmt::Display for JumpMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the rule needs from a stance: the start, and the lowest point with the knee spring's
/// torque there. A [`Recorder`], so it sees every step.
#[derive(Debug, Clone, Copy, Default)]
pub struct ModeRecorder {
    start: Option<(f64, f64)>,
    lowest: Option<(f64, f64)>,
}

impl ModeRecorder {
    /// The mode of the stance recorded, given the jump it ended in.
    pub fn mode(&self, jump: &Jump) -> JumpMode {
        let (Some((y_b0, tau_s0)), Some((y_min, tau_s_low))) = (self.start, self.lowest) else {
            return JumpMode::None;
        };
        // Unloading the foot while falling is a liftoff (f_y ≤ 0) but not a jump.
        if jump.end_reason != EndReason::Liftoff || jump.height_m <= y_b0 {
            return JumpMode::None;
        }
        classify(y_b0, tau_s0, y_min, tau_s_low)
    }

    fn see(&mut self, sample: &Sample) {
        if self.start.is_none() {
            self.start = Some((sample.y, sample.tau_s));
        }
        if self.lowest.is_none_or(|(y, _)| sample.y < y) {
            self.lowest = Some((sample.y, sample.tau_s));
        }
    }
}

impl Recorder for ModeRecorder {
    fn record(&mut self, _: u32, _: bool, sample: impl FnOnce() -> Sample) {
        self.see(&sample());
    }
}

/// Two recorders fed the same samples (a trajectory and the mode).
impl<A: Recorder, B: Recorder> Recorder for (A, B) {
    fn record(&mut self, step: u32, last: bool, sample: impl FnOnce() -> Sample) {
        let sample = sample();
        self.0.record(step, last, || sample);
        self.1.record(step, last, || sample);
    }
}

/// The rule on its numbers: start height and knee-spring torque, lowest height and the
/// torque there (m, N·m).
pub fn classify(y_b0: f64, tau_s0: f64, y_min: f64, tau_s_low: f64) -> JumpMode {
    let dip = y_b0 - y_min;
    if dip < DIP_CROUCH_M {
        JumpMode::Crouch
    } else if dip >= DIP_COUNTERMOVEMENT_M {
        JumpMode::Countermovement
    } else if tau_s_low.abs() >= SPRING_LOADING * tau_s0.abs() {
        JumpMode::Catapult
    } else {
        JumpMode::Countermovement
    }
}

/// Simulate `leg` and classify its jump.
pub fn simulate(leg: &Leg) -> (Jump, JumpMode) {
    simulate_with(leg, &mut ())
}

/// [`simulate`], handing every step to `recorder` too.
pub fn simulate_with<R: Recorder>(leg: &Leg, recorder: &mut R) -> (Jump, JumpMode) {
    let mut both = (ModeRecorder::default(), recorder);
    let jump = leg.simulate_with(&mut both);
    (jump, both.0.mode(&jump))
}

impl<R: Recorder> Recorder for &mut R {
    fn record(&mut self, step: u32, last: bool, sample: impl FnOnce() -> Sample) {
        (**self).record(step, last, sample);
    }
}
