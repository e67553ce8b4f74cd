//! The store's row types: what goes in (a new job, a generation's write), what comes out
//! (jobs, trials, generation rows, checkpoints, totals, counts) and what a write did.
//!
//! A generation's record and a Pareto front's point are the optimiser's own types
//! ([`GenerationRecord`], [`FrontPoint`], [`Mode`] from `ga`), not copies owned by the
//! store: the `generations` and `front_points` tables store exactly those records, column
//! for column, so a copy would be a second definition to keep in step with the first and a
//! field-by-field conversion on every write and read, and a new field would change both
//! anyway. The arrow points down (`store → ga`, data types only); `ga` knows nothing of
//! the store, so there is no circle. Everything else here is the store's own.

use serde::Serialize;

/// The optimiser's record types the rows carry (see the module docs: the one import of `ga`
/// in the store).
pub(crate) use crate::ga::{FrontPoint, GenerationRecord, Mode};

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

/// What recording a fatal end of a claim did ([`Store::fail_trial`](super::Store::fail_trial)).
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

/// Which per-generation value [`Store::series`](super::Store::series) reads.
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

/// A generation's record for tests: generation `generation`, `evaluations` so far, best
/// fitness 1 with the genome [1], one objective.
#[cfg(test)]
pub(crate) fn sample_record(generation: u32, evaluations: u64) -> GenerationRecord {
    GenerationRecord {
        generation,
        best_fitness: 1.0,
        mean_fitness: 0.5,
        worst_fitness: 0.0,
        diversity: 0.1,
        mode: Mode::Explore,
        p_c: 0.8,
        p_m: 0.5,
        sigma: 0.1,
        best_genome: vec![1.0],
        evaluations,
        front_size: None,
        hypervolume: None,
    }
}
