//! STORAGE: the only module with SQL. Jobs, trials with their leases, one row per trial
//! generation, the latest checkpoint per trial, and optionally every evaluation.
//!
//! [`Store`] is the interface; [`sqlite::SqliteStore`] (the embedded default) and
//! [`postgres::PostgresStore`] (many hosts) implement it.
//! A backend must give these guarantees:
//! - a claim is one atomic statement: it takes a pending trial or one whose lease expired,
//!   increments `attempt` (the fence) and sets owner and expiry;
//! - every write of a worker is fenced by (job, trial, attempt, status = running): a worker
//!   that lost its lease gets [`WriteOutcome::LeaseLost`] and changes nothing;
//! - a group of consecutive generations (one or more: group commit) is one transaction —
//!   their rows, the trial's best, the last one's checkpoint — fenced as a whole, and a
//!   group can only start right after the last generation written, so no row is ever
//!   written twice or skipped, and a refused group writes none of its generations.
//!
//! The files: [`error`] (the error and its classification), [`rows`] (the row types),
//! [`interface`] (the traits), `sql` (the SQL both backends share: column lists, common
//! statements, the reads, the row decoders), then one file per backend with only what
//! its engine does differently (locking, clocks, upserts, the SQLite writer connection
//! and WAL), and [`faults`] (a fault-injecting wrapper). Imports point one way:
//! backends → `sql` → `rows`, `error`; nothing here imports a backend but [`open`].

pub mod error;
pub mod faults;
pub mod interface;
pub mod postgres;
pub mod rows;
mod sql;
pub mod sqlite;

use std::time::{SystemTime, UNIX_EPOCH};

pub(crate) use error::rusqlite_fault;
pub use error::{Fault, StoreError};
pub use interface::{InlineWriter, Store, group_span};
pub(crate) use interface::{group_best, group_front};
pub use postgres::PostgresStore;
pub use rows::{
    CancelOutcome, Claim, GenerationRow, GenerationWrite, JobRow, JobStatus, NewJob, Series,
    StoreStats, StoredCheckpoint, TrialFailure, TrialRow, TrialStatus, TrialTotals, WriteOutcome,
};
pub(crate) use rows::{FrontPoint, GenerationRecord, Mode};
pub use sqlite::SqliteStore;

/// Open the store a URL names, running migrations: `sqlite://PATH` (created if missing) or
/// `postgres://USER:PASSWORD@HOST:PORT/DATABASE`.
pub async fn open(url: &str) -> Result<std::sync::Arc<dyn Store>, StoreError> {
    if url.starts_with("sqlite:") {
        Ok(std::sync::Arc::new(sqlite::SqliteStore::open(url).await?))
    } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
        Ok(std::sync::Arc::new(
            postgres::PostgresStore::open(url).await?,
        ))
    } else {
        Err(StoreError::Url(url.to_string()))
    }
}

/// Unix time in milliseconds.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}
