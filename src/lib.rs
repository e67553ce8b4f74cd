//! evojump: evolving dynamic jumps of a two-link leg with series-elastic actuators.
//!
//! Modules in reading order; data flows `api → store ← worker → ga → problem → model`.

/// PHYSICS: the leg, its actuators and one simulated jump.
pub mod model;
