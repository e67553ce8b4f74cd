//! evojump: evolving dynamic jumps of a two-link leg with series-elastic actuators.
//!
//! Modules in reading order; data flows `api → store ← worker → ga → problem → model`.

/// PHYSICS: the leg, its actuators and one simulated jump.
pub mod model;

/// OPTIMISERS: the paper's adaptive GA, DE, CMA-ES and MAP-Elites behind one ask/tell
/// interface, generic over a fitness function.
pub mod ga;

/// PROBLEMS: search spaces, fitness, presets, the job spec.
pub mod problem;

/// Summary statistics over trials (quantiles, Mann–Whitney).
pub mod stats;

/// Scheduling priority of CPU work (simulations below the request threads).
pub mod priority;

/// JSON input that names the failing field.
pub mod json;

/// The command line definition.
pub mod config;

/// The subcommands: `simulate`, `run`, `reproduce`, `serve` and `worker`.
pub mod cli;

/// STORAGE: the only module with SQL.
pub mod store;

/// WORKERS: lease a trial, run it generation by generation, checkpoint, complete.
pub mod worker;

/// HTTP: routes, errors, auth, OpenAPI, dashboard.
pub mod api;
