//! PROBLEMS: the bridge model ↔ GA — search spaces, decoding, fitness (Eq. 11–12), presets
//! and the job spec that names them.
//!
//! Imports point down: `spec` (the job spec) → `space` (the search space, the GA's
//! [`crate::ga::Fitness`]) → `objective` → `evaluation` (one jump's report) → `mode`
//! (the jump mode); `published` stands beside them.

mod evaluation;
pub mod front;
pub mod mode;
pub mod objective;
pub mod published;
mod space;
pub mod spec;

pub use evaluation::{Evaluation, PenaltyReport};
pub use mode::JumpMode;
pub use objective::{Battery, Cost, Energy, Objective, ObjectiveRequest};
pub use space::{Gene, GeneValue, Param, Problem, ProblemKind, Setting};
pub use spec::{
    GaRequest, GeneRequest, JobRequest, JobSpec, OptimiserKind, OptimiserRequest, Preset,
    ProblemRequest, SpecError,
};
