//! The job spec: the one serde type that `POST /jobs`, `evojump run --spec` and the stored
//! jobs share ([`JobRequest`]), and its validation into a [`JobSpec`] that cannot be invalid.
//!
//! A preset is only a filled-in request: its fields are the base and everything the user
//! writes overrides them. The stored form of a job is [`JobSpec::to_request`]: fully explicit,
//! so re-validating it gives the same job even if a preset's definition changes later.

mod job;
mod optimiser;
mod preset;
mod problem;
mod request;

pub use job::JobSpec;
pub use preset::Preset;
pub use problem::y_b0_range;
pub use request::{
    GaRequest, GeneRequest, JobRequest, OptimiserKind, OptimiserRequest, ProblemRequest,
};

use crate::model;

/// Largest seed: 2⁵³ − 1, so that seeds survive JSON numbers in every client.
pub const MAX_SEED: u64 = (1 << 53) - 1;
/// Most current steps per motor in a profile (the model's bound).
pub const MAX_STEPS: u8 = model::MAX_PROFILE_STEPS as u8;

/// Table II's y_b0 range ends at 0.28 m, beyond the fully extended leg (2l = 0.2794 m); the
/// presets stop at 0.2793 m, the highest start at which the leg is not yet fully extended
/// (for any robot: [`y_b0_range`]).
pub const Y_B0_RANGE: [f64; 2] = [0.01, 0.2793];
/// Table II: time stamps, s.
pub const TIME_RANGE: [f64; 2] = [0.01, 0.75];
/// Table II: hip current, A (for any robot: scaled by its hip motor's I_max / 7.5 A).
pub const HIP_CURRENT_RANGE: [f64; 2] = [-7.5, 2.0];
/// Table II: knee current, A (for any robot: scaled by its knee motor's I_max / 12 A).
pub const KNEE_CURRENT_RANGE: [f64; 2] = [-2.0, 12.0];
/// Foot offset range of the no-slip presets, m (the paper gives none; ±10 cm keeps most
/// start heights valid).
pub const FOOT_RANGE: [f64; 2] = [-0.1, 0.1];
/// Table V: gear ratios.
pub const GEAR_RANGE: [f64; 2] = [5.0, 1000.0];
/// Table V: spring stiffness, N·m/rad.
pub const STIFFNESS_RANGE: [f64; 2] = [1.0, 500.0];
/// Largest gear ratio a spec may ask for.
pub const MAX_GEAR: f64 = 10_000.0;
/// Largest spring stiffness a spec may ask for, N·m/rad.
pub const MAX_STIFFNESS: f64 = 100_000.0;

/// Why a request is not a valid job: the field (a dotted path) and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SpecError {
    /// Dotted path of the field, e.g. `ga.population` or `problem.genes.y_b0`.
    pub field: String,
    /// The rule broken, with the value.
    pub message: String,
}

impl SpecError {
    pub(super) fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        SpecError {
            field: field.into(),
            message: message.into(),
        }
    }
}
