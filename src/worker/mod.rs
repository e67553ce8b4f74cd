//! WORKERS: storage → GA + problem → storage. A worker leases one trial at a time, resumes
//! it from its checkpoint (or recomputes it from the seed when the checkpoint cannot be
//! used), runs it generation by generation on one thread ([`runner`], spreading the
//! population over idle cores, [`spread`]), hands each generation to the backend's sink
//! ([`sink`]: written fenced by its lease), heartbeats, and completes, releases or fails
//! the trial under the failure policy ([`policy`]). Runs inside `evojump serve` or as
//! `evojump worker` processes.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::{Notify, watch};
use tracing::{Instrument, info, info_span, warn};

pub mod policy;
mod runner;
mod sink;
mod spread;

pub use spread::Spread;

pub use policy::FailurePolicy;
use policy::{GaveUp, retry};
use runner::{RunEnd, Start, TrialRunner};
use sink::{GenerationSink, InlineSink, PipelinedSink, SinkContext, SinkEnd};

use crate::ga::{Fitness, GenerationRecord, Optimiser, TrialState};
use crate::problem::{JobRequest, JobSpec};
use crate::store::{
    Claim, GenerationRow, GenerationWrite, Store, StoreError, StoredCheckpoint, TrialFailure,
    WriteOutcome,
};

/// The checkpoint format this binary writes and reads ([`GenerationWrite::checkpoint_format`]):
/// a [`TrialState`] as JSON. A future binary whose checkpoints this one cannot read writes a
/// larger number, and this binary leaves such trials alone.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Most generations one transaction may hold (`--commit-generations`).
pub const MAX_COMMIT_GENERATIONS: u32 = 1000;
/// Longest commit interval (`--commit-interval`).
pub const MAX_COMMIT_INTERVAL: Duration = Duration::from_secs(60);
/// The default K of `serve` and `worker` (`--commit-generations`; measured: README,
/// "Running on many machines").
pub const DEFAULT_COMMIT_GENERATIONS: u32 = 32;
/// The default T of `serve` and `worker` (`--commit-interval`).
pub const DEFAULT_COMMIT_INTERVAL: Duration = Duration::from_millis(500);

/// Group commit: how many computed generations a worker writes in one transaction. A
/// group is closed at `generations` (K) generations or `interval` (T) of computing,
/// whichever comes first, and at the end of a run (a trial's last generation is never
/// held back); see `sink`'s module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommitPolicy {
    /// K, 1 to [`MAX_COMMIT_GENERATIONS`]: 1 writes every generation in its own
    /// transaction as soon as it is computed.
    pub generations: u32,
    /// T, at most [`MAX_COMMIT_INTERVAL`]: how much computing one group may hold; readers
    /// (`/best`, a trial's history) see a generation about this long after it was
    /// computed at most, plus the write. Zero: every generation on its own.
    pub interval: Duration,
}

impl CommitPolicy {
    /// One transaction per generation (K = 1).
    pub const EVERY_GENERATION: CommitPolicy = CommitPolicy {
        generations: 1,
        interval: Duration::ZERO,
    };

    /// The defaults of `serve` and `worker`.
    pub const DEFAULT: CommitPolicy = CommitPolicy {
        generations: DEFAULT_COMMIT_GENERATIONS,
        interval: DEFAULT_COMMIT_INTERVAL,
    };
}

/// How a worker behaves.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// This worker's name in leases (unique per process and worker).
    pub owner: String,
    /// Lease length; a dead worker's trial is taken over this long after its last heartbeat.
    pub lease: Duration,
    /// Heartbeat period (well under the lease).
    pub heartbeat: Duration,
    /// How long to wait for new work when the queue is empty.
    pub poll: Duration,
    /// What to do when things fail.
    pub policy: FailurePolicy,
    /// How generations are grouped into transactions.
    pub commit: CommitPolicy,
}

impl WorkerConfig {
    /// A config for worker `index` of this process with the given lease, writing every
    /// generation in its own transaction ([`CommitPolicy::EVERY_GENERATION`]).
    pub fn new(index: usize, lease: Duration) -> WorkerConfig {
        WorkerConfig {
            owner: format!("{}:{}:{index}", hostname(), std::process::id()),
            lease,
            heartbeat: lease / 3,
            poll: Duration::from_millis(500),
            policy: FailurePolicy::default(),
            commit: CommitPolicy::EVERY_GENERATION,
        }
    }

    /// The same config with `policy`.
    pub fn with_policy(mut self, policy: FailurePolicy) -> WorkerConfig {
        self.policy = policy;
        self
    }

    /// The same config with `commit`.
    pub fn with_commit(mut self, commit: CommitPolicy) -> WorkerConfig {
        self.commit = commit;
        self
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "localhost".to_string())
}

/// Counters of this process's workers, for `/metrics`.
#[derive(Debug, Default)]
pub struct WorkerStats {
    /// Generations written.
    pub generations: AtomicU64,
    /// Transactions that wrote generations (one per group).
    pub generation_commits: AtomicU64,
    /// Simulations run.
    pub evaluations: AtomicU64,
    /// Trials completed.
    pub trials_completed: AtomicU64,
    /// Leases lost (another worker took over, or the lease expired).
    pub leases_lost: AtomicU64,
    /// Trials running in this process now.
    pub trials_running: AtomicUsize,
    /// Store operations retried after a transient failure, by kind: contention …
    pub store_retries_busy: AtomicU64,
    /// … a full disk (or database size limit) …
    pub store_retries_full: AtomicU64,
    /// … an unreachable store.
    pub store_retries_unreachable: AtomicU64,
    /// Claims that ended in an error fatal for the trial.
    pub trial_failures: AtomicU64,
    /// Trials this process's workers marked `failed` (their last allowed fatal end).
    pub trials_failed: AtomicU64,
    /// Trials recomputed from the seed because their checkpoint was missing or unusable.
    pub checkpoints_recomputed: AtomicU64,
    /// Trials left alone because a newer binary wrote their checkpoint or job spec.
    pub checkpoints_deferred: AtomicU64,
    /// Store operations retrying now (the store is degraded while any is), and the last
    /// failure's description.
    retrying: AtomicUsize,
    degraded_reason: Mutex<String>,
    /// Workers of this process, and how many of them are waiting for work (not claiming,
    /// not running a trial).
    workers: AtomicUsize,
    workers_waiting: AtomicUsize,
}

impl WorkerStats {
    /// Count one written group of `generations` generations and `evaluations` simulations.
    fn group_written(&self, generations: u32, evaluations: u64) {
        self.generations
            .fetch_add(u64::from(generations), Ordering::Relaxed);
        self.generation_commits.fetch_add(1, Ordering::Relaxed);
        self.evaluations.fetch_add(evaluations, Ordering::Relaxed);
    }

    /// How many helpers each running trial may spread its population over (see
    /// [`spread`]): the simulation threads no trial runs on, shared among the running
    /// trials. None while every thread has a trial (most of a job): then each trial keeps
    /// one core busy on its own thread. The results are the same bits either way.
    ///
    /// A worker between two trials (claiming the next) still counts as busy: the few
    /// milliseconds it takes are not worth waking helpers for.
    fn helpers_per_trial(&self) -> usize {
        let running = self.trials_running.load(Ordering::Relaxed).max(1);
        let busy = self
            .workers
            .load(Ordering::Relaxed)
            .saturating_sub(self.workers_waiting.load(Ordering::Relaxed));
        rayon::current_num_threads().saturating_sub(busy.max(running)) / running
    }
}

/// Adds one to a counter of [`WorkerStats`] while it lives.
struct Counted<'a>(&'a AtomicUsize);

impl<'a> Counted<'a> {
    fn start(counter: &'a AtomicUsize) -> Counted<'a> {
        counter.fetch_add(1, Ordering::Relaxed);
        Counted(counter)
    }
}

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// Why a worker stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    /// Storage failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The blocking GA task panicked or was cancelled.
    #[error("GA task failed: {0}")]
    Task(String),
    /// The store stayed unreachable past the policy's deadline: the worker gave up (and its
    /// process exits non-zero, so a supervisor restarts it).
    #[error("store unreachable for {deadline:?} while {what}: {error}")]
    StoreUnreachable {
        /// What the worker was doing.
        what: &'static str,
        /// The deadline that passed.
        deadline: Duration,
        /// The last error.
        error: StoreError,
    },
}

/// A job ready to run: its validated spec and optimiser (evaluating on the trial's thread, which
/// spreads a population itself when there are idle cores).
#[derive(Debug)]
pub(crate) struct PreparedJob {
    spec: Arc<JobSpec>,
    ga: Arc<Optimiser>,
}

/// Why a stored spec cannot be run by this binary.
enum Unusable {
    /// It names fields this binary does not know: a newer binary wrote it (a rolling
    /// upgrade); leave its trials alone, as for a newer checkpoint.
    Newer(String),
    /// It does not parse or validate: fatal for each trial.
    Broken(String),
}

fn prepare(spec_json: &str) -> Result<PreparedJob, Unusable> {
    let request: JobRequest = serde_json::from_str(spec_json).map_err(|e| {
        let message = format!("stored spec does not parse: {e}");
        if e.to_string().starts_with("unknown field") {
            Unusable::Newer(message)
        } else {
            Unusable::Broken(message)
        }
    })?;
    let spec = request
        .validate(0)
        .map_err(|e| Unusable::Broken(format!("stored spec no longer validates: {e}")))?;
    let ga = spec
        .optimiser()
        .map_err(|e| Unusable::Broken(format!("optimiser settings: {e}")))?;
    Ok(PreparedJob {
        spec: Arc::new(spec),
        ga: Arc::new(ga.sequential()),
    })
}

/// How a trial run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrialEnd {
    /// Every generation written; the trial is done.
    Completed,
    /// Shutdown requested: the lease was released after the generation in flight.
    Released,
    /// The lease was lost; nothing more was written.
    LeaseLost,
    /// The job was cancelled or failed.
    Cancelled,
    /// Its checkpoint was written by a newer binary: left alone (released for a lease's
    /// length, so another worker may take it).
    Deferred,
    /// An error fatal for the trial (counted: see [`FailurePolicy::max_attempts`]).
    Fatal {
        /// Why.
        reason: String,
        /// Whether that was its last allowed attempt: the trial is `failed`.
        trial_failed: bool,
    },
}

/// One worker: a loop of claim → run → complete (or release, or fail).
#[derive(Debug)]
pub struct Worker {
    store: Arc<dyn Store>,
    config: WorkerConfig,
    stats: Arc<WorkerStats>,
    jobs: HashMap<i64, Arc<PreparedJob>>,
}

/// What [`Worker::job`] found.
enum JobLookup {
    Ready(Arc<PreparedJob>),
    Missing,
    Unusable(String),
    Newer(String),
}

impl Worker {
    /// A worker on `store`.
    pub fn new(store: Arc<dyn Store>, config: WorkerConfig, stats: Arc<WorkerStats>) -> Worker {
        Worker {
            store,
            config,
            stats,
            jobs: HashMap::new(),
        }
    }

    /// Claim and run trials until `shutdown` turns true. `wake` is notified when new work
    /// is submitted in-process (otherwise the queue is polled). Ends with
    /// [`WorkerError::StoreUnreachable`] when the store stays unreachable past the policy's
    /// deadline.
    pub async fn run(
        mut self,
        mut shutdown: watch::Receiver<bool>,
        wake: Arc<Notify>,
    ) -> Result<(), WorkerError> {
        info!(owner = %self.config.owner, "worker started");
        let stats = self.stats.clone();
        let _worker = Counted::start(&stats.workers);
        while !*shutdown.borrow() {
            let (owner, lease) = (self.config.owner.clone(), self.config.lease);
            let store = self.store.clone();
            let claim = self
                .retry("claiming a trial", Some(&shutdown), || {
                    store.claim_trial(&owner, lease)
                })
                .await;
            let claim = match claim {
                Ok(claim) => claim,
                Err(GaveUp::Stopped) => break,
                Err(GaveUp::Unreachable { what, error }) => {
                    return Err(self.unreachable(what, error));
                }
                Err(GaveUp::Fatal(error)) => {
                    warn!(%error, "claiming a trial failed; trying again after a poll");
                    None
                }
            };
            let Some(claim) = claim else {
                let _waiting = Counted::start(&stats.workers_waiting);
                tokio::select! {
                    _ = tokio::time::sleep(self.config.poll) => {}
                    _ = wake.notified() => {}
                    _ = shutdown.changed() => {}
                }
                continue;
            };
            let span = info_span!(
                "trial",
                job_id = claim.job_id,
                trial = claim.trial,
                attempt = claim.attempt
            );
            if let Err(error) = self.run_claim(&claim, &shutdown).instrument(span).await {
                warn!(%error, job_id = claim.job_id, trial = claim.trial, "worker giving up; releasing its lease");
                self.release_best_effort(&claim).await;
                return Err(error);
            }
        }
        info!(owner = %self.config.owner, "worker stopped");
        Ok(())
    }

    /// [`policy::retry`] with this worker's policy and counters.
    async fn retry<T, F, Fut>(
        &self,
        what: &'static str,
        shutdown: Option<&watch::Receiver<bool>>,
        op: F,
    ) -> Result<T, GaveUp>
    where
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = Result<T, StoreError>>,
    {
        retry(what, self.config.policy, &self.stats, shutdown, op).await
    }

    fn unreachable(&self, what: &'static str, error: StoreError) -> WorkerError {
        WorkerError::StoreUnreachable {
            what,
            deadline: self.config.policy.store_deadline,
            error,
        }
    }

    async fn job(&mut self, job_id: i64) -> Result<JobLookup, GaveUp> {
        if let Some(job) = self.jobs.get(&job_id) {
            return Ok(JobLookup::Ready(job.clone()));
        }
        let store = self.store.clone();
        let row = self
            .retry("reading a job", None, || store.job(job_id))
            .await?;
        let Some(row) = row else {
            return Ok(JobLookup::Missing);
        };
        Ok(match prepare(&row.spec_json) {
            Ok(job) => {
                let job = Arc::new(job);
                self.jobs.insert(job_id, job.clone());
                JobLookup::Ready(job)
            }
            Err(Unusable::Broken(error)) => JobLookup::Unusable(error),
            Err(Unusable::Newer(error)) => JobLookup::Newer(error),
        })
    }

    /// Run one leased trial from its checkpoint to the end, or until shutdown, cancellation,
    /// a lost lease or an error fatal for the trial (counted, see [`FailurePolicy`]). An
    /// error is returned only when the worker must stop: the store stayed unreachable.
    pub async fn run_claim(
        &mut self,
        claim: &Claim,
        shutdown: &watch::Receiver<bool>,
    ) -> Result<TrialEnd, WorkerError> {
        let end = self.run_claim_once(claim, shutdown).await;
        let end = match end {
            Ok(end) => end,
            Err(GaveUp::Fatal(error)) => {
                let reason = format!("store error: {error}");
                match self.fatal(claim, reason).await {
                    Ok(end) => end,
                    Err(gave_up) => return self.gave_up(claim, gave_up).await,
                }
            }
            Err(gave_up) => return self.gave_up(claim, gave_up).await,
        };
        match &end {
            TrialEnd::Completed => {
                self.stats.trials_completed.fetch_add(1, Ordering::Relaxed);
                info!("trial completed");
            }
            TrialEnd::Released => info!("lease released for shutdown"),
            TrialEnd::LeaseLost => {
                self.stats.leases_lost.fetch_add(1, Ordering::Relaxed);
                warn!("lease lost; another worker owns the trial now");
            }
            TrialEnd::Cancelled => info!("job cancelled; trial stopped"),
            TrialEnd::Deferred => {}
            TrialEnd::Fatal { .. } => {}
        }
        Ok(end)
    }

    /// A retried operation gave up outside the trial's own fault: stop the worker
    /// (unreachable store) or hand the trial back (shutdown).
    async fn gave_up(&self, claim: &Claim, gave_up: GaveUp) -> Result<TrialEnd, WorkerError> {
        match gave_up {
            GaveUp::Unreachable { what, error } => Err(self.unreachable(what, error)),
            GaveUp::Stopped | GaveUp::Fatal(_) => {
                self.release_best_effort(claim).await;
                Ok(TrialEnd::Released)
            }
        }
    }

    /// Give a lease back if the store answers within a few seconds; if not, the lease
    /// expires on its own (and a worker that is giving up does not wait for it).
    async fn release_best_effort(&self, claim: &Claim) {
        let release = self.store.release_trial(claim);
        if let Ok(Err(error)) = tokio::time::timeout(Duration::from_secs(2), release).await {
            warn!(%error, "releasing the lease failed; it will expire on its own");
        }
    }

    /// Count an error fatal for the trial, under the policy's attempt limit.
    async fn fatal(&self, claim: &Claim, reason: String) -> Result<TrialEnd, GaveUp> {
        let max = self.config.policy.max_attempts;
        let store = self.store.clone();
        let recorded = self
            .retry("recording a trial's failure", None, || {
                store.fail_trial(claim, &reason, max)
            })
            .await?;
        self.stats.trial_failures.fetch_add(1, Ordering::Relaxed);
        let trial_failed = match recorded {
            TrialFailure::Failed => {
                self.stats.trials_failed.fetch_add(1, Ordering::Relaxed);
                warn!(%reason, attempts = max, "trial failed: its last allowed attempt ended in an error fatal for it");
                true
            }
            TrialFailure::Retry(failures) => {
                warn!(%reason, failures, max_attempts = max, "trial attempt ended in an error fatal for it; released for another attempt");
                false
            }
            TrialFailure::LeaseLost => {
                warn!(%reason, "trial attempt ended in an error fatal for it, but the lease was already lost");
                false
            }
        };
        Ok(TrialEnd::Fatal {
            reason,
            trial_failed,
        })
    }

    /// Leave a trial a newer binary wrote alone: hand it back, unclaimable for a lease.
    async fn defer(&self, claim: &Claim, reason: &str) -> Result<TrialEnd, GaveUp> {
        warn!(
            reason,
            "written by a newer binary: leaving the trial alone for a lease"
        );
        self.stats
            .checkpoints_deferred
            .fetch_add(1, Ordering::Relaxed);
        let (store, lease) = (self.store.clone(), self.config.lease);
        self.retry("deferring a trial", None, || {
            store.defer_trial(claim, lease)
        })
        .await?;
        Ok(TrialEnd::Deferred)
    }

    async fn run_claim_once(
        &mut self,
        claim: &Claim,
        shutdown: &watch::Receiver<bool>,
    ) -> Result<TrialEnd, GaveUp> {
        let job = match self.job(claim.job_id).await? {
            JobLookup::Ready(job) => job,
            JobLookup::Missing => return Ok(TrialEnd::Cancelled),
            JobLookup::Unusable(reason) => return self.fatal(claim, reason).await,
            JobLookup::Newer(reason) => return self.defer(claim, &reason).await,
        };
        let store = self.store.clone();
        let (job_id, trial) = (claim.job_id, claim.trial);
        let checkpoint = self
            .retry("reading a checkpoint", Some(shutdown), || {
                store.checkpoint(job_id, trial)
            })
            .await?;
        let rows = self
            .retry("reading a trial's generations", Some(shutdown), || {
                store.generations(job_id, Some(trial), None)
            })
            .await?;
        let start = match resume_point(&job, trial, checkpoint, rows) {
            Resume::From(start) => start,
            Resume::Newer(format) => {
                let reason = format!(
                    "checkpoint format {format} is newer than this binary's {CHECKPOINT_FORMAT}"
                );
                return self.defer(claim, &reason).await;
            }
        };
        if let Start::Resume(state) = &start
            && state.generation > 0
        {
            info!(generation = state.generation, "resuming from checkpoint");
        }

        let lost = Arc::new(AtomicBool::new(false));
        let heartbeat = tokio::spawn(heartbeat(
            self.store.clone(),
            claim.clone(),
            self.config.clone(),
            lost.clone(),
        ));
        let context = SinkContext {
            claim: claim.clone(),
            lease: self.config.lease,
            policy: self.config.policy,
            commit: self.config.commit,
            stats: self.stats.clone(),
            shutdown: shutdown.clone(),
        };
        let sink: Box<dyn GenerationSink> = match self.store.inline_writer() {
            Some(writer) => Box::new(InlineSink::new(writer, context)),
            None => Box::new(PipelinedSink::new(
                self.store.clone(),
                context,
                tokio::runtime::Handle::current(),
            )),
        };
        let runner = TrialRunner {
            job,
            trial,
            stats: self.stats.clone(),
            shutdown: shutdown.clone(),
            lost,
        };
        // The whole trial runs on one blocking thread: the same OS thread generation after
        // generation (hopping threads per generation cost a third of the throughput).
        // The trial's span goes with it, so its log lines name the job, trial and attempt.
        let span = tracing::Span::current();
        let ran =
            tokio::task::spawn_blocking(move || span.in_scope(|| runner.run(start, sink))).await;
        heartbeat.abort();
        let (end, sink_end, written) = match ran {
            Ok(ran) => ran,
            Err(error) => {
                let reason = if error.is_panic() {
                    format!(
                        "the trial's thread panicked: {}",
                        runner::panic_message(&error.into_panic())
                    )
                } else {
                    format!("the trial's thread failed: {error}")
                };
                (RunEnd::Fatal(reason), SinkEnd::Written, 0)
            }
        };
        tracing::debug!(written, "trial run ended");
        // The sink's refusal or failure comes first: nothing after it was written.
        match sink_end {
            SinkEnd::Refused(WriteOutcome::Cancelled) => return Ok(TrialEnd::Cancelled),
            SinkEnd::Refused(_) => return Ok(TrialEnd::LeaseLost),
            SinkEnd::Failed(gave_up) => return Err(gave_up),
            SinkEnd::Written => {}
        }
        match end {
            RunEnd::Finished => {
                let completed = self
                    .retry("completing a trial", None, || store.complete_trial(claim))
                    .await?;
                Ok(match completed {
                    WriteOutcome::Written => TrialEnd::Completed,
                    WriteOutcome::LeaseLost => TrialEnd::LeaseLost,
                    WriteOutcome::Cancelled => TrialEnd::Cancelled,
                })
            }
            RunEnd::Shutdown => {
                self.retry("releasing a trial", None, || store.release_trial(claim))
                    .await?;
                Ok(TrialEnd::Released)
            }
            RunEnd::LeaseLost => Ok(TrialEnd::LeaseLost),
            // Not reached: a stopped sink says why above.
            RunEnd::SinkStopped => Ok(TrialEnd::LeaseLost),
            RunEnd::Fatal(reason) => self.fatal(claim, reason).await,
        }
    }
}

/// Where a claim starts, from the trial's stored checkpoint and generation rows.
enum Resume {
    From(Start),
    /// A checkpoint in this format, newer than [`CHECKPOINT_FORMAT`].
    Newer(u32),
}

/// A checkpoint is an optimisation, never a single point of failure: one that is missing
/// (with generations written), does not parse, or does not fit the stored rows (see
/// [`checkpoint_misfit`]) makes the trial recompute from its seed and verify the rows.
fn resume_point(
    job: &PreparedJob,
    trial: u32,
    checkpoint: Option<StoredCheckpoint>,
    rows: Vec<GenerationRow>,
) -> Resume {
    let rows: Vec<GenerationRecord> = rows.into_iter().map(|row| row.record).collect();
    let why = match checkpoint {
        None if rows.is_empty() => {
            return Resume::From(Start::Resume(Box::new(job.ga.start(job.spec.seed, trial))));
        }
        None => "is missing".to_string(),
        Some(stored) if stored.format > CHECKPOINT_FORMAT => return Resume::Newer(stored.format),
        Some(stored) => match serde_json::from_str::<TrialState>(&stored.state) {
            Err(error) => format!("does not parse ({error})"),
            Ok(state) => match checkpoint_misfit(job, &stored, &state, &rows) {
                None => return Resume::From(Start::Resume(Box::new(state))),
                Some(misfit) => misfit,
            },
        },
    };
    Resume::From(Start::Recompute { rows, why })
}

/// Why a parsed checkpoint does not fit its trial (the job's GA, the stored rows), if it
/// does not: so one overwritten with another trial's or another generation's state is
/// recomputed rather than trusted.
fn checkpoint_misfit(
    job: &PreparedJob,
    stored: &StoredCheckpoint,
    state: &TrialState,
    rows: &[GenerationRecord],
) -> Option<String> {
    let settings = job.ga.settings();
    let genes = job.ga.genes().len();
    let last_evaluations = rows.last().map_or(0, |row| row.evaluations);
    let best_of_rows = rows
        .iter()
        .map(|row| row.best_fitness)
        .reduce(f64::max)
        .map(f64::to_bits);
    if state.generation as usize != rows.len() || stored.generation != state.generation {
        Some(format!(
            "is at generation {} but {} generations are stored",
            state.generation,
            rows.len()
        ))
    } else if state.population.len() != settings.population() as usize
        || state.population.iter().any(|i| i.genome.len() != genes)
    {
        Some("does not hold a population of this job's size and genes".to_string())
    } else if state.evaluations != last_evaluations {
        Some("counts other evaluations than the stored rows".to_string())
    } else if !rows.is_empty() && state.best.as_ref().map(|b| b.fitness.to_bits()) != best_of_rows {
        Some("holds another best than the stored rows".to_string())
    } else {
        None
    }
}

/// One computed generation: the state after it, and what must be written for it.
#[derive(Debug)]
pub struct ComputedGeneration {
    /// The GA state after the generation.
    pub state: TrialState,
    /// Its row, checkpoint and best, ready to write.
    pub write: GenerationWrite,
}

/// Evaluate W(k) of `state` with `fitness` (the job's problem, or a [`spread`] evaluator
/// over it), breed W(k + 1) on the calling thread (the population on the rayon pool when the
/// GA is parallel), and serialise the checkpoint.
pub fn compute(
    spec: &JobSpec,
    ga: &Optimiser,
    fitness: &(impl Fitness + ?Sized),
    mut state: TrialState,
) -> Result<ComputedGeneration, WorkerError> {
    let output = ga.step(&mut state, fitness);
    let checkpoint_json = serde_json::to_string(&state)
        .map_err(|e| WorkerError::Task(format!("checkpoint does not serialise: {e}")))?;
    let best = state
        .best
        .as_ref()
        .map(|best| (best.fitness, best.genome.clone(), best.generation));
    let evaluations = spec.record_evaluations.then_some(output.evaluated);
    Ok(ComputedGeneration {
        state,
        write: GenerationWrite {
            record: output.record,
            checkpoint_json,
            checkpoint_format: CHECKPOINT_FORMAT,
            best,
            evaluations,
            front: output.front,
        },
    })
}

/// Compute one generation of `state` and write it (row, checkpoint, best) in one fenced
/// transaction of its own: the single-step form, for tests and tools. Returns the state after the
/// generation; on anything but `Written` the caller must stop, as that state has moved past
/// what the database holds.
pub async fn run_one_generation(
    store: &Arc<dyn Store>,
    claim: &Claim,
    spec: &Arc<JobSpec>,
    ga: &Arc<Optimiser>,
    state: TrialState,
    lease: Duration,
) -> Result<(TrialState, WriteOutcome), WorkerError> {
    let (spec, ga) = (spec.clone(), ga.clone());
    let computed = tokio::task::spawn_blocking(move || compute(&spec, &ga, &spec.problem, state))
        .await
        .map_err(|e| WorkerError::Task(e.to_string()))??;
    let outcome = store
        .write_generation(claim, &computed.write, lease)
        .await?;
    Ok((computed.state, outcome))
}

async fn heartbeat(
    store: Arc<dyn Store>,
    claim: Claim,
    config: WorkerConfig,
    lost: Arc<AtomicBool>,
) {
    let mut ticker = tokio::time::interval(config.heartbeat);
    ticker.tick().await;
    loop {
        ticker.tick().await;
        match store.heartbeat(&claim, config.lease).await {
            Ok(true) => {}
            Ok(false) => {
                lost.store(true, Ordering::Relaxed);
                return;
            }
            // A transient failure: keep trying until the lease would have run out.
            Err(error) => warn!(%error, "heartbeat failed"),
        }
    }
}

pub use crate::priority::lower_thread_priority;

/// Start `count` workers on `store` in this process, worker `index` with `config(index)`;
/// they stop when `shutdown` turns true. With at least one worker per simulation thread,
/// each worker evaluates its populations on its own thread; threads no worker uses help
/// the running trials ([`spread`]).
pub fn spawn_pool(
    store: Arc<dyn Store>,
    count: usize,
    config: impl Fn(usize) -> WorkerConfig,
    shutdown: watch::Receiver<bool>,
    wake: Arc<Notify>,
    stats: Arc<WorkerStats>,
) -> Vec<tokio::task::JoinHandle<Result<(), WorkerError>>> {
    (0..count)
        .map(|index| {
            let worker = Worker::new(store.clone(), config(index), stats.clone());
            tokio::spawn(worker.run(shutdown.clone(), wake.clone()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Helpers get the threads no worker is using, shared among the running trials; a
    /// worker between trials is not waiting, so its thread is not handed out.
    #[test]
    fn helpers_take_only_threads_no_worker_uses() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .expect("pool");
        let helpers = |workers: usize, waiting: usize, running: usize| {
            let stats = WorkerStats::default();
            stats.workers.store(workers, Ordering::Relaxed);
            stats.workers_waiting.store(waiting, Ordering::Relaxed);
            stats.trials_running.store(running, Ordering::Relaxed);
            pool.install(|| stats.helpers_per_trial())
        };
        assert_eq!(helpers(4, 0, 4), 0, "every thread has a trial");
        assert_eq!(helpers(4, 3, 1), 3, "the last trial of a job");
        assert_eq!(helpers(4, 2, 1), 2, "one worker is claiming its next trial");
        assert_eq!(helpers(4, 2, 2), 1, "two trials share two idle threads");
        assert_eq!(helpers(1, 0, 1), 3, "one worker on four threads");
        assert_eq!(helpers(2, 0, 2), 1, "two workers on four threads");
        assert_eq!(helpers(6, 0, 6), 0, "more trials than threads");
    }
}
