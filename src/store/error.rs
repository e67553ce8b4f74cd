//! The store's errors and their classification: [`StoreError`] is what every store
//! operation returns, [`Fault`] the kind of failure it is (busy, full, unreachable, other),
//! which the worker's failure policy acts on. One place reads both drivers' error codes
//! (sqlx for the pools, rusqlite for the SQLite writer connection) and both engines'
//! (SQLite result codes, PostgreSQL SQLSTATEs).

use std::time::Duration;

/// A storage failure. Callers log it; the API answers 500 without details.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database refused or failed.
    #[error("database error: {0}")]
    Database(#[from] sqlx::Error),
    /// The SQLite writer connection refused or failed.
    #[error("database error: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// A migration failed.
    #[error("migration failed: {0}")]
    Migration(#[from] sqlx::migrate::MigrateError),
    /// A blocking database task panicked or was cancelled.
    #[error("database task failed: {0}")]
    Task(String),
    /// A stored value does not parse.
    #[error("corrupt stored data: {0}")]
    Corrupt(String),
    /// The database URL is not one we can open.
    #[error("unsupported database URL {0:?}: expected sqlite://PATH or postgres://…")]
    Url(String),
    /// No answer in time (the caller gave up waiting; what it asked may or may not have
    /// happened — fenced writes make asking again safe).
    #[error("the database did not answer within {0:?}")]
    Timeout(Duration),
}

/// What kind of failure a [`StoreError`] is, for the worker's failure policy
/// (ARCHITECTURE.md, "Failure policy").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// Contention: a lock, a busy file, a serialisation failure or deadlock the database
    /// broke. Transient: retry the same operation.
    Busy,
    /// No space (a full disk, a database at its size limit, out of memory on the server).
    /// Transient: retry until space returns.
    Full,
    /// The database cannot be reached or used (connection refused or lost, pool timed
    /// out, server shutting down, the file gone, moved, unreadable or read-only).
    /// Transient, up to the worker's store deadline.
    Unreachable,
    /// Anything else (a constraint, corrupt stored data, a bug): retrying the same thing
    /// will not help.
    Other,
}

impl Fault {
    /// The name used in logs, metrics and `/healthz`.
    pub fn as_str(self) -> &'static str {
        match self {
            Fault::Busy => "busy",
            Fault::Full => "full",
            Fault::Unreachable => "unreachable",
            Fault::Other => "other",
        }
    }

    /// Whether retrying the same operation can succeed.
    pub fn is_transient(self) -> bool {
        self != Fault::Other
    }
}

impl StoreError {
    /// Classify this error (see [`Fault`]).
    pub fn fault(&self) -> Fault {
        match self {
            StoreError::Database(error) => sqlx_fault(error),
            StoreError::Sqlite(error) => rusqlite_fault(error),
            StoreError::Timeout(_) => Fault::Unreachable,
            StoreError::Migration(_)
            | StoreError::Task(_)
            | StoreError::Corrupt(_)
            | StoreError::Url(_) => Fault::Other,
        }
    }
}

fn sqlx_fault(error: &sqlx::Error) -> Fault {
    match error {
        sqlx::Error::Io(_)
        | sqlx::Error::Tls(_)
        | sqlx::Error::Protocol(_)
        | sqlx::Error::PoolTimedOut
        | sqlx::Error::PoolClosed
        | sqlx::Error::WorkerCrashed => Fault::Unreachable,
        sqlx::Error::Database(error) => {
            let code = error.code().map(|c| c.into_owned()).unwrap_or_default();
            match code.parse::<i32>() {
                // SQLite: the extended result code; its low byte is the primary code.
                Ok(extended) => sqlite_code_fault(extended & 0xff),
                // PostgreSQL: the SQLSTATE.
                Err(_) => sqlstate_fault(&code),
            }
        }
        _ => Fault::Other,
    }
}

/// SQLite primary result codes (sqlite3.h).
fn sqlite_code_fault(primary: i32) -> Fault {
    match primary {
        5 | 6 => Fault::Busy,                        // SQLITE_BUSY, SQLITE_LOCKED
        7 | 13 => Fault::Full,                       // SQLITE_NOMEM, SQLITE_FULL
        8 | 10 | 11 | 14 | 26 => Fault::Unreachable, // READONLY, IOERR, CORRUPT, CANTOPEN, NOTADB
        _ => Fault::Other,
    }
}

/// PostgreSQL SQLSTATE classes (Appendix A of its manual).
fn sqlstate_fault(code: &str) -> Fault {
    match code {
        "40001" | "40P01" | "55P03" | "53300" => Fault::Busy, // serialisation, deadlock, lock, connections
        "53100" | "53200" => Fault::Full,                     // disk full, out of memory
        "25006" | "57P01" | "57P02" | "57P03" => Fault::Unreachable, // read-only, shutting down
        _ if code.starts_with("08") => Fault::Unreachable,    // connection exceptions
        _ => Fault::Other,
    }
}

pub(crate) fn rusqlite_fault(error: &rusqlite::Error) -> Fault {
    use rusqlite::ErrorCode;
    match error {
        rusqlite::Error::SqliteFailure(failure, _) => match failure.code {
            ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked => Fault::Busy,
            ErrorCode::DiskFull | ErrorCode::OutOfMemory => Fault::Full,
            ErrorCode::ReadOnly
            | ErrorCode::SystemIoFailure
            | ErrorCode::DatabaseCorrupt
            | ErrorCode::CannotOpen
            | ErrorCode::NotADatabase
            | ErrorCode::PermissionDenied => Fault::Unreachable,
            _ => Fault::Other,
        },
        _ => Fault::Other,
    }
}
