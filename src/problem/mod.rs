//! PROBLEMS: the bridge model ↔ GA — search spaces, decoding, fitness (Eq. 11–12), presets
//! and the job spec that names them.

pub mod front;
pub mod mode;
pub mod objective;
pub mod published;
mod space;
pub mod spec;

pub use mode::JumpMode;
pub use objective::{Battery, Cost, Energy, Objective, ObjectiveRequest};
pub use space::{Evaluation, Gene, GeneValue, Param, PenaltyReport, Problem, ProblemKind, Setting};
pub use spec::{
    GaRequest, GeneRequest, JobRequest, JobSpec, OptimiserKind, OptimiserRequest, Preset,
    ProblemRequest, SpecError,
};
