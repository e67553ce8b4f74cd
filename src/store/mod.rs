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

pub mod faults;
pub mod postgres;
pub mod sqlite;

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use async_trait::async_trait;
use serde::Serialize;

use crate::ga::{FrontPoint, GenerationRecord, Mode};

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

/// Lifecycle of a job.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    /// Submitted, no trial claimed yet.
    Queued,
    /// At least one trial claimed.
    Running,
    /// Every trial finished.
    Done,
    /// Cancelled by a user.
    Cancelled,
    /// No trial can still succeed: every trial ended, and at least one of them `failed`
    /// (its reason is in `error`; the completed trials stay queryable).
    Failed,
}

impl JobStatus {
    /// Every status.
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Done,
        JobStatus::Cancelled,
        JobStatus::Failed,
    ];

    /// The stored name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Done => "done",
            JobStatus::Cancelled => "cancelled",
            JobStatus::Failed => "failed",
        }
    }

    /// Parse a stored name.
    pub fn parse(text: &str) -> Option<JobStatus> {
        JobStatus::ALL.into_iter().find(|s| s.as_str() == text)
    }

    /// Done, cancelled or failed: no more work will happen, and the job will never change
    /// again.
    pub fn is_finished(self) -> bool {
        matches!(
            self,
            JobStatus::Done | JobStatus::Cancelled | JobStatus::Failed
        )
    }
}

/// Lifecycle of a trial.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TrialStatus {
    /// Waiting for a worker (possibly with a checkpoint to resume from).
    Pending,
    /// Leased by a worker.
    Running,
    /// All generations written.
    Done,
    /// Its job was cancelled.
    Cancelled,
    /// Too many claims ended in an error fatal for the trial (`--max-attempts`); the last
    /// reason is kept.
    Failed,
}

impl TrialStatus {
    /// Every status.
    pub const ALL: [TrialStatus; 5] = [
        TrialStatus::Pending,
        TrialStatus::Running,
        TrialStatus::Done,
        TrialStatus::Cancelled,
        TrialStatus::Failed,
    ];

    /// The stored name.
    pub fn as_str(self) -> &'static str {
        match self {
            TrialStatus::Pending => "pending",
            TrialStatus::Running => "running",
            TrialStatus::Done => "done",
            TrialStatus::Cancelled => "cancelled",
            TrialStatus::Failed => "failed",
        }
    }

    /// Parse a stored name.
    pub fn parse(text: &str) -> Option<TrialStatus> {
        TrialStatus::ALL.into_iter().find(|s| s.as_str() == text)
    }
}

/// A job to insert.
#[derive(Debug, Clone)]
pub struct NewJob {
    /// Display name.
    pub name: String,
    /// One-line description.
    pub summary: String,
    /// The explicit job request, as JSON.
    pub spec_json: String,
    /// Job seed.
    pub seed: u64,
    /// Trial count.
    pub trials: u32,
    /// Generations per trial.
    pub generations: u32,
    /// Population size.
    pub population: u32,
}

/// A stored job.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    /// Job id.
    pub id: i64,
    /// Display name.
    pub name: String,
    /// One-line description.
    pub summary: String,
    /// The explicit job request, as JSON.
    pub spec_json: String,
    /// Job seed.
    pub seed: u64,
    /// Trial count.
    pub trials: u32,
    /// Generations per trial.
    pub generations: u32,
    /// Population size.
    pub population: u32,
    /// Status.
    pub status: JobStatus,
    /// Why it failed, for failed jobs.
    pub error: Option<String>,
    /// Unix ms.
    pub created_at: i64,
    /// Unix ms of the first claim.
    pub started_at: Option<i64>,
    /// Unix ms of the end.
    pub finished_at: Option<i64>,
}

/// A stored trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRow {
    /// Job id.
    pub job_id: i64,
    /// Trial index.
    pub trial: u32,
    /// Status.
    pub status: TrialStatus,
    /// Worker holding the lease.
    pub lease_owner: Option<String>,
    /// Unix ms when the lease expires.
    pub lease_expires_at: Option<i64>,
    /// Claims so far (the fence).
    pub attempt: u32,
    /// Generations written.
    pub generations_done: u32,
    /// Simulations run.
    pub evaluations: u64,
    /// Best fitness so far.
    pub best_fitness: Option<f64>,
    /// Best genome so far (GA genome: free genes in order).
    pub best_genome: Option<Vec<f64>>,
    /// Generation that found the best.
    pub best_generation: Option<u32>,
    /// Unix ms of the first claim.
    pub started_at: Option<i64>,
    /// Unix ms of completion.
    pub finished_at: Option<i64>,
    /// Claims that ended in an error fatal for the trial.
    pub failures: u32,
    /// The last such error (why the trial failed, once `failed`).
    pub error: Option<String>,
    /// A two-objective job: the hypervolume of the trial's non-dominated set so far.
    pub hypervolume: Option<f64>,
}

/// A trial's latest checkpoint, as stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredCheckpoint {
    /// Generations done when it was written (the next generation to compute).
    pub generation: u32,
    /// The format its writer declared ([`GenerationWrite::checkpoint_format`]).
    pub format: u32,
    /// The GA state, as JSON (opaque to the store).
    pub state: String,
}

/// A stored generation row.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerationRow {
    /// Trial index.
    pub trial: u32,
    /// The GA's record.
    pub record: GenerationRecord,
    /// Unix ms when written.
    pub created_at: i64,
}

/// A leased trial.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Claim {
    /// Job id.
    pub job_id: i64,
    /// Trial index.
    pub trial: u32,
    /// The attempt this lease is for (the fence).
    pub attempt: u32,
    /// The worker holding it.
    pub owner: String,
}

/// Everything one generation writes, in one transaction.
#[derive(Debug, Clone)]
pub struct GenerationWrite {
    /// The generation's record.
    pub record: GenerationRecord,
    /// The GA state after the generation, as JSON.
    pub checkpoint_json: String,
    /// The format of `checkpoint_json` (the writer's version of it; stored beside it so a
    /// reader can tell a checkpoint newer than it understands).
    pub checkpoint_format: u32,
    /// The trial's best so far: (fitness, genome, generation).
    pub best: Option<(f64, Vec<f64>, u32)>,
    /// Every evaluated individual (genome, fitness), when the job records them.
    pub evaluations: Option<Vec<(Vec<f64>, f64)>>,
    /// A two-objective job: the trial's non-dominated set, when this generation changed it
    /// (replaces the stored set).
    pub front: Option<Vec<FrontPoint>>,
}

/// What a fenced write did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteOutcome {
    /// Written.
    Written,
    /// The lease is gone (expired and claimed by another worker, or released): nothing
    /// was written.
    LeaseLost,
    /// The job was cancelled: nothing was written.
    Cancelled,
}

/// What recording a fatal end of a claim did ([`Store::fail_trial`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrialFailure {
    /// Counted; the trial is pending again (this many fatal ends so far).
    Retry(u32),
    /// Counted, and that was the last allowed: the trial is `failed` (and its job too when
    /// no trial of it can still succeed).
    Failed,
    /// The lease was gone or the job finished: nothing was recorded.
    LeaseLost,
}

/// What cancelling a job did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelOutcome {
    /// Now cancelled.
    Cancelled,
    /// No such job.
    NotFound,
    /// Already finished with this status.
    AlreadyFinished(JobStatus),
}

/// What a job's trials add up to: enough for its progress without reading every trial.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrialTotals {
    /// Trials done.
    pub done: u32,
    /// Trials running.
    pub running: u32,
    /// Trials pending.
    pub pending: u32,
    /// Trials cancelled.
    pub cancelled: u32,
    /// Trials failed (fatal errors past the attempt limit).
    pub failed: u32,
    /// Generations written, over all trials.
    pub generations_done: u64,
    /// Simulations run, over all trials.
    pub evaluations: u64,
    /// The best fitness of any trial that has a best genome.
    pub best_fitness: Option<f64>,
}

impl TrialTotals {
    /// The totals of trials already read.
    pub fn of(trials: &[TrialRow]) -> TrialTotals {
        let count =
            |status: TrialStatus| trials.iter().filter(|t| t.status == status).count() as u32;
        TrialTotals {
            done: count(TrialStatus::Done),
            running: count(TrialStatus::Running),
            pending: count(TrialStatus::Pending),
            cancelled: count(TrialStatus::Cancelled),
            failed: count(TrialStatus::Failed),
            generations_done: trials.iter().map(|t| u64::from(t.generations_done)).sum(),
            evaluations: trials.iter().map(|t| t.evaluations).sum(),
            best_fitness: trials
                .iter()
                .filter(|t| t.best_genome.is_some())
                .filter_map(|t| t.best_fitness)
                .reduce(f64::max),
        }
    }
}

/// The columns of [`Store::trial_totals`] (SQLite; PostgreSQL casts its sums back to
/// `BIGINT`).
pub(crate) const TRIAL_TOTALS_COLUMNS: &str = "job_id, \
    SUM(CASE WHEN status = 'done' THEN 1 ELSE 0 END) AS done, \
    SUM(CASE WHEN status = 'running' THEN 1 ELSE 0 END) AS running, \
    SUM(CASE WHEN status = 'pending' THEN 1 ELSE 0 END) AS pending, \
    SUM(CASE WHEN status = 'cancelled' THEN 1 ELSE 0 END) AS cancelled, \
    SUM(CASE WHEN status = 'failed' THEN 1 ELSE 0 END) AS failed, \
    SUM(generations_done) AS generations_done, SUM(evaluations) AS evaluations, \
    MAX(CASE WHEN best_genome IS NOT NULL THEN best_fitness END) AS best_fitness";

/// Counts for `/metrics`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoreStats {
    /// Jobs per status.
    pub jobs: Vec<(JobStatus, u64)>,
    /// Trials per status.
    pub trials: Vec<(TrialStatus, u64)>,
    /// Generation rows.
    pub generations: u64,
    /// Simulations recorded by trials.
    pub evaluations: u64,
}

/// The storage interface every backend implements (see the module docs for its guarantees).
#[async_trait]
pub trait Store: Send + Sync + std::fmt::Debug {
    /// Check the database answers.
    async fn ping(&self) -> Result<(), StoreError>;
    /// Insert a job and its pending trials.
    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError>;
    /// A job by id.
    async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError>;
    /// Jobs, newest first, optionally by status; returns the page and the total count.
    async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        offset: u64,
    ) -> Result<(Vec<JobRow>, u64), StoreError>;
    /// Every trial of a job, by index.
    async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError>;
    /// Generation rows of a job, by trial and generation; optionally one trial only and
    /// only generations after `after`.
    async fn generations(
        &self,
        job_id: i64,
        trial: Option<u32>,
        after: Option<u32>,
    ) -> Result<Vec<GenerationRow>, StoreError>;
    /// At most `limit` generation rows of a job after `after` = (trial, generation), by
    /// trial and generation: one page of a download, read by key, never by offset. The
    /// default reads every row (backends override it).
    async fn generations_page(
        &self,
        job_id: i64,
        after: Option<(u32, u32)>,
        limit: u32,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let rows = self.generations(job_id, None, None).await?;
        Ok(rows
            .into_iter()
            .filter(|row| after.is_none_or(|after| (row.trial, row.record.generation) > after))
            .take(limit as usize)
            .collect())
    }
    /// Cancel a queued or running job and its unfinished trials.
    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError>;
    /// Mark a job failed (its unfinished trials are cancelled).
    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError>;
    /// Lease the next runnable trial (pending, or running with an expired lease) of a
    /// queued or running job, oldest job first.
    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError>;
    /// Extend a lease; false when it was lost.
    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError>;
    /// The latest checkpoint of a trial.
    async fn checkpoint(
        &self,
        job_id: i64,
        trial: u32,
    ) -> Result<Option<StoredCheckpoint>, StoreError>;
    /// Write a group of consecutive generations in one fenced transaction (group commit):
    /// every row and recorded evaluation, the trial's best and evaluation count after the
    /// last, and the last one's checkpoint. The first must be the trial's next generation
    /// (its `generations_done`); a refusal or an error writes none of the group. Generations
    /// that are not consecutive are an error ([`group_span`]).
    async fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError>;
    /// Write one generation (row, checkpoint, best, evaluations), fenced: a group of one.
    async fn write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.write_generations(claim, std::slice::from_ref(write), lease)
            .await
    }
    /// The store's synchronous write path, when it has one worth using from a worker's
    /// simulation thread (an embedded database, where a write is a little CPU work on this
    /// host and handing it to another thread costs more than it saves). None (the default):
    /// a database server, where a write is mostly waiting for round trips, and a worker
    /// pipelines [`Store::write_generation`] instead.
    fn inline_writer(&self) -> Option<std::sync::Arc<dyn InlineWriter>> {
        None
    }
    /// Mark a fully written trial done; fenced. When no trial of the job is pending or
    /// running any more, the job ends: `done`, or `failed` if a trial failed.
    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError>;
    /// Give a lease back (the trial becomes pending, its checkpoint stays); fenced.
    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError>;
    /// Give a lease back but keep the trial from being claimed for `delay` (it stays
    /// `running` with no owner and a lease that expires then); fenced. For a trial this
    /// binary must leave alone (a checkpoint from a newer binary).
    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError>;
    /// Record that this claim ended in an error fatal for the trial: count it and keep
    /// `reason`; the trial becomes pending again, or `failed` once it has `max_failures`
    /// such ends, and then its job ends as [`Store::complete_trial`] says. Fenced.
    async fn fail_trial(
        &self,
        claim: &Claim,
        reason: &str,
        max_failures: u32,
    ) -> Result<TrialFailure, StoreError>;
    /// Counts for metrics.
    async fn stats(&self) -> Result<StoreStats, StoreError>;
    /// The trial totals of each of `job_ids` that has trials, in one query (the default
    /// reads each job's trials: backends override it).
    async fn trial_totals(&self, job_ids: &[i64]) -> Result<Vec<(i64, TrialTotals)>, StoreError> {
        let mut totals = Vec::with_capacity(job_ids.len());
        for &id in job_ids {
            let trials = self.trials(id).await?;
            if !trials.is_empty() {
                totals.push((id, TrialTotals::of(&trials)));
            }
        }
        Ok(totals)
    }
    /// (trial, generation, evaluations so far, value) of a job's generations that are
    /// multiples of `every` or equal to `last`, by generation then trial, the value the best
    /// fitness or the hypervolume ([`Series`]; generations without one are left out): a
    /// convergence curve without reading every generation row (the default does read them:
    /// backends override it).
    async fn series(
        &self,
        job_id: i64,
        series: Series,
        every: u32,
        last: u32,
    ) -> Result<Vec<(u32, u32, u64, f64)>, StoreError> {
        let mut points: Vec<(u32, u32, u64, f64)> = self
            .generations(job_id, None, None)
            .await?
            .iter()
            .filter_map(|row| {
                let r = &row.record;
                let value = match series {
                    Series::BestFitness => Some(r.best_fitness),
                    Series::Hypervolume => r.hypervolume,
                };
                Some((row.trial, r.generation, r.evaluations, value?))
            })
            .filter(|(_, k, _, _)| k.is_multiple_of(every.max(1)) || *k == last)
            .collect();
        points.sort_by_key(|(trial, k, _, _)| (*k, *trial));
        Ok(points)
    }
    /// Every trial's stored non-dominated set (a two-objective job), by trial then cost.
    async fn front_points(&self, job_id: i64) -> Result<Vec<(u32, FrontPoint)>, StoreError>;
}

/// Which per-generation value [`Store::series`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    /// The best fitness of the generation.
    BestFitness,
    /// The hypervolume of the trial's non-dominated set (two-objective jobs).
    Hypervolume,
}

impl Series {
    /// The generations column.
    pub(crate) fn column(self) -> &'static str {
        match self {
            Series::BestFitness => "best_fitness",
            Series::Hypervolume => "hypervolume",
        }
    }
}

/// A store's synchronous generation writes ([`Store::inline_writer`]), for a worker's
/// simulation thread; never call them from async code. Same guarantees as
/// [`Store::write_generation`].
pub trait InlineWriter: Send + Sync + std::fmt::Debug {
    /// Write a group of consecutive generations ([`Store::write_generations`]), waiting for
    /// the store's writer.
    fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError>;
    /// The same unless the store's writer is busy with another write: then `None`, nothing
    /// is written, and the caller may compute on and try again.
    fn try_write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError>;
    /// [`InlineWriter::write_generations`] of one generation.
    fn write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.write_generations(claim, std::slice::from_ref(write), lease)
    }
    /// [`InlineWriter::try_write_generations`] of one generation.
    fn try_write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError> {
        self.try_write_generations(claim, std::slice::from_ref(write), lease)
    }
}

/// The first and last generation of a group of writes, which must be consecutive (a
/// writer's bug otherwise: refused before anything is written); `None` for no writes.
pub fn group_span(writes: &[GenerationWrite]) -> Result<Option<(u32, u32)>, StoreError> {
    let (Some(first), Some(last)) = (writes.first(), writes.last()) else {
        return Ok(None);
    };
    let first = first.record.generation;
    let consecutive = writes
        .iter()
        .zip(first..)
        .all(|(write, expected)| write.record.generation == expected);
    if !consecutive {
        return Err(StoreError::Corrupt(format!(
            "a group of generation writes must be consecutive, got {:?}",
            writes
                .iter()
                .map(|w| w.record.generation)
                .collect::<Vec<_>>()
        )));
    }
    Ok(Some((first, last.record.generation)))
}

/// The trial's best after a group: the newest any of its writes carries (each carries the
/// best so far), as writing them one by one would leave it.
pub(crate) fn group_best(writes: &[GenerationWrite]) -> Option<&(f64, Vec<f64>, u32)> {
    writes.iter().rev().find_map(|write| write.best.as_ref())
}

/// The trial's non-dominated set after a group: the newest any of its writes carries (a
/// write carries one only when its generation changed it).
pub(crate) fn group_front(writes: &[GenerationWrite]) -> Option<&[FrontPoint]> {
    writes.iter().rev().find_map(|write| write.front.as_deref())
}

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

pub(crate) fn mode_from(text: &str) -> Result<Mode, StoreError> {
    match text {
        "explore" => Ok(Mode::Explore),
        "exploit" => Ok(Mode::Exploit),
        other => Err(StoreError::Corrupt(format!("unknown GA mode {other:?}"))),
    }
}

pub(crate) fn genome_from(text: &str) -> Result<Vec<f64>, StoreError> {
    serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("genome JSON: {e}")))
}

pub(crate) fn genome_json(genome: &[f64]) -> String {
    // A Vec<f64> of finite numbers always serialises.
    serde_json::to_string(genome).unwrap_or_else(|_| "[]".to_string())
}

/// The row → type decoders, the same for every backend (the column names and types agree:
/// both schemas store every integer as a 64-bit integer).
macro_rules! row_decoders {
    ($row:ty) => {
        /// One row of [`TRIAL_TOTALS_COLUMNS`](super::TRIAL_TOTALS_COLUMNS) (sums as `i64`).
        fn totals_from(row: &$row) -> Result<(i64, super::TrialTotals), StoreError> {
            let count = |name: &str| -> Result<u64, StoreError> {
                Ok(row.try_get::<Option<i64>, _>(name)?.unwrap_or(0).max(0) as u64)
            };
            Ok((
                row.try_get("job_id")?,
                super::TrialTotals {
                    done: count("done")? as u32,
                    running: count("running")? as u32,
                    pending: count("pending")? as u32,
                    cancelled: count("cancelled")? as u32,
                    failed: count("failed")? as u32,
                    generations_done: count("generations_done")?,
                    evaluations: count("evaluations")?,
                    best_fitness: row.try_get("best_fitness")?,
                },
            ))
        }

        fn job_from(row: &$row) -> Result<JobRow, StoreError> {
            let status: String = row.try_get("status")?;
            Ok(JobRow {
                id: row.try_get("id")?,
                name: row.try_get("name")?,
                summary: row.try_get("summary")?,
                spec_json: row.try_get("spec")?,
                seed: row.try_get::<i64, _>("seed")? as u64,
                trials: row.try_get::<i64, _>("trials")? as u32,
                generations: row.try_get::<i64, _>("generations")? as u32,
                population: row.try_get::<i64, _>("population")? as u32,
                status: JobStatus::parse(&status)
                    .ok_or_else(|| StoreError::Corrupt(format!("job status {status:?}")))?,
                error: row.try_get("error")?,
                created_at: row.try_get("created_at")?,
                started_at: row.try_get("started_at")?,
                finished_at: row.try_get("finished_at")?,
            })
        }

        fn trial_from(row: &$row) -> Result<TrialRow, StoreError> {
            let status: String = row.try_get("status")?;
            let best_genome: Option<String> = row.try_get("best_genome")?;
            Ok(TrialRow {
                job_id: row.try_get("job_id")?,
                trial: row.try_get::<i64, _>("trial")? as u32,
                status: TrialStatus::parse(&status)
                    .ok_or_else(|| StoreError::Corrupt(format!("trial status {status:?}")))?,
                lease_owner: row.try_get("lease_owner")?,
                lease_expires_at: row.try_get("lease_expires_at")?,
                attempt: row.try_get::<i64, _>("attempt")? as u32,
                generations_done: row.try_get::<i64, _>("generations_done")? as u32,
                evaluations: row.try_get::<i64, _>("evaluations")? as u64,
                best_fitness: row.try_get("best_fitness")?,
                best_genome: best_genome.as_deref().map(genome_from).transpose()?,
                best_generation: row
                    .try_get::<Option<i64>, _>("best_generation")?
                    .map(|g| g as u32),
                started_at: row.try_get("started_at")?,
                finished_at: row.try_get("finished_at")?,
                failures: row.try_get::<i64, _>("failures")? as u32,
                error: row.try_get("error")?,
                hypervolume: row.try_get("hypervolume")?,
            })
        }

        fn generation_from(row: &$row) -> Result<GenerationRow, StoreError> {
            let mode: String = row.try_get("mode")?;
            let genome: String = row.try_get("best_genome")?;
            Ok(GenerationRow {
                trial: row.try_get::<i64, _>("trial")? as u32,
                record: GenerationRecord {
                    generation: row.try_get::<i64, _>("generation")? as u32,
                    best_fitness: row.try_get("best_fitness")?,
                    mean_fitness: row.try_get("mean_fitness")?,
                    worst_fitness: row.try_get("worst_fitness")?,
                    diversity: row.try_get("diversity")?,
                    mode: mode_from(&mode)?,
                    p_c: row.try_get("p_c")?,
                    p_m: row.try_get("p_m")?,
                    sigma: row.try_get("sigma")?,
                    best_genome: genome_from(&genome)?,
                    evaluations: row.try_get::<i64, _>("evaluations")? as u64,
                    front_size: row
                        .try_get::<Option<i64>, _>("front_size")?
                        .map(|n| n as u32),
                    hypervolume: row.try_get("hypervolume")?,
                },
                created_at: row.try_get("created_at")?,
            })
        }

        fn front_point_from(row: &$row) -> Result<(u32, FrontPoint), StoreError> {
            let genome: String = row.try_get("genome")?;
            Ok((
                row.try_get::<i64, _>("trial")? as u32,
                FrontPoint {
                    genome: genome_from(&genome)?,
                    fitness: row.try_get("fitness")?,
                    cost: row.try_get("cost")?,
                    generation: row.try_get::<i64, _>("generation")? as u32,
                },
            ))
        }
    };
}
pub(crate) use row_decoders;
