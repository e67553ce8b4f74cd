//! What one simulated jump tells, in SI units: the JSON of `evojump simulate`, of
//! `POST /simulate` and of a result's jump, with its penalties and jump mode.

use serde::{Deserialize, Serialize};

use super::mode::JumpMode;
use crate::model::{self, EndReason};

/// Penalty factors f1..f4 (Eq. 12), each in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PenaltyReport {
    /// f1: foot slip.
    pub slip: f64,
    /// f2: knee hard stop.
    pub knee_stop: f64,
    /// f3: thigh beyond θ_max.
    pub thigh_max: f64,
    /// f4: shank beyond θ_min.
    pub shank_min: f64,
}

/// Everything one simulated jump tells, in SI units — the output of `evojump simulate` and
/// `POST /simulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Evaluation {
    /// Body height at the top of flight, m.
    pub height: f64,
    /// Foot height above the ground at the top of flight (height − (l_t + l_s)), m.
    pub foot_clearance: f64,
    /// Fitness F of Eq. 11 (0 unless the leg lifted off).
    pub fitness: f64,
    /// Liftoff time, s (null without liftoff).
    pub liftoff_time: Option<f64>,
    /// Hip height at liftoff, m (null without liftoff).
    pub liftoff_height: Option<f64>,
    /// Vertical hip velocity at liftoff, m/s (null without liftoff).
    pub liftoff_velocity: Option<f64>,
    /// Lowest hip height during stance, m.
    pub y_min: f64,
    /// Fraction of the stance with the foot force outside the friction cone.
    pub slip_fraction: f64,
    /// Work done by the joints during stance (mechanical, at the gear outputs), J.
    pub energy_used: f64,
    /// Electrical energy both motors drew from the supply, no regeneration, J
    /// (`docs/model.md`, "Energy and power").
    #[serde(default)]
    pub energy_elec: f64,
    /// Copper loss in both windings, J.
    #[serde(default)]
    pub energy_copper: f64,
    /// Peak electrical power drawn, W.
    #[serde(default)]
    pub power_peak: f64,
    /// `liftoff`, `extension`, `collapse` or `timeout`.
    pub end_reason: String,
    /// Penalty factors.
    pub penalties: PenaltyReport,
    /// The jump mode (`docs/model.md`, "Jump modes"): `crouch`, `countermovement`,
    /// `catapult` or `none`; absent where the stance was not recorded (batch simulation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<JumpMode>,
}

impl Evaluation {
    /// The report of one jump; `enforce_slip` selects the fitness rule.
    pub fn of(jump: &model::Jump, enforce_slip: bool) -> Evaluation {
        let penalties = jump.penalties();
        let lifted = jump.end_reason == EndReason::Liftoff;
        let when_lifted = |value: f64| lifted.then_some(value);
        Evaluation {
            height: jump.height_m,
            foot_clearance: jump.foot_clearance_m(),
            fitness: jump.fitness(enforce_slip),
            liftoff_time: when_lifted(jump.end_time_s),
            liftoff_height: when_lifted(jump.end_height_m),
            liftoff_velocity: when_lifted(jump.end_velocity_mps),
            y_min: jump.y_min_m,
            slip_fraction: jump.slip_fraction(),
            energy_used: jump.energy_j,
            energy_elec: jump.energy_elec_j,
            energy_copper: jump.energy_copper_j,
            power_peak: jump.power_peak_w,
            end_reason: jump.end_reason.as_str().to_string(),
            penalties: PenaltyReport {
                slip: penalties.slip,
                knee_stop: penalties.knee_stop,
                thigh_max: penalties.thigh_max,
                shank_min: penalties.shank_min,
            },
            mode: None,
        }
    }

    /// The report with its jump mode.
    pub fn with_mode(mut self, mode: JumpMode) -> Evaluation {
        self.mode = Some(mode);
        self
    }

    /// Simulate `leg` and report the jump with its mode.
    pub fn simulate(leg: &model::Leg, enforce_slip: bool) -> Evaluation {
        let (jump, mode) = super::mode::simulate(leg);
        Evaluation::of(&jump, enforce_slip).with_mode(mode)
    }
}
