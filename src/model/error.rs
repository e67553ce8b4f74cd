//! Why a genome or a robot cannot be simulated: a [`GenomeError`] names the JSON field and
//! the rule it breaks, and whether the rule is on that field alone or across several
//! ([`Scope`]). Below both the genome and the robot, which report through it.

/// Why a genome cannot be simulated. `field` names the offending JSON field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct GenomeError {
    /// The JSON field (e.g. `y_b0`, `t_h[1]`).
    pub field: String,
    /// What rule it breaks, with the value.
    pub message: String,
    /// Whether the rule is on one field or across several.
    pub scope: Scope,
}

/// What a broken rule is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// One field alone (a bound, finiteness, an integer): a request schema can state it, so
    /// a request that breaks it is malformed.
    Field,
    /// Several fields together — the leg cannot stand at its start, an SEA is too stiff for
    /// Δt, a profile's currents and time stamps do not pair up, a time stamp lies beyond
    /// t_max. No JSON Schema can state these: they are the model's verdict on a well-formed
    /// leg (`POST /simulate` reports it as `rejected`, a search scores the genome 0).
    Leg,
}

impl GenomeError {
    /// A broken rule on one field.
    pub(crate) fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        GenomeError {
            field: field.into(),
            message: message.into(),
            scope: Scope::Field,
        }
    }

    /// A broken rule across fields ([`Scope::Leg`]), named by the field it is reported on.
    pub(crate) fn across(field: impl Into<String>, message: impl Into<String>) -> Self {
        GenomeError {
            scope: Scope::Leg,
            ..GenomeError::new(field, message)
        }
    }
}
