//! WORKERS: storage → GA + problem → storage. A worker ([`claim`]) leases one trial at a
//! time, resumes it from its checkpoint or recomputes it from the seed when the checkpoint
//! cannot be used ([`resume`]), runs it generation by generation on one thread ([`runner`]
//! computing each with [`step`], spreading the population over idle cores: [`spread`]),
//! hands each generation to the backend's sink ([`sink`]: written fenced by its lease),
//! heartbeats, and completes, releases or fails the trial under the failure policy
//! ([`policy`]); [`stats`] counts it all for `/metrics`. Runs inside `evojump serve` or as
//! `evojump worker` processes.
//!
//! Imports point down: `claim` → `resume`, `runner` → `sink`, `step`, `spread` →
//! `policy`, `stats` → this file's configuration and error types.

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::{Notify, watch};

mod claim;
pub mod policy;
mod resume;
mod runner;
mod sink;
mod spread;
mod stats;
mod step;

pub use claim::Worker;
pub use policy::FailurePolicy;
pub use spread::Spread;
pub use stats::WorkerStats;
pub use step::{ComputedGeneration, compute, run_one_generation};

pub use crate::priority::lower_thread_priority;
use crate::store::{Store, StoreError};

/// The checkpoint format this binary writes and reads ([`crate::store::GenerationWrite::checkpoint_format`]):
/// a [`crate::ga::TrialState`] as JSON. A future binary whose checkpoints this one cannot read writes a
/// larger number, and this binary leaves such trials alone.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Most generations one transaction may hold (`--commit-generations`).
pub const MAX_COMMIT_GENERATIONS: u32 = 1000;
/// Longest commit interval (`--commit-interval`).
pub const MAX_COMMIT_INTERVAL: Duration = Duration::from_secs(60);
/// The default K of `serve` and `worker` (`--commit-generations`; chosen by measurement,
/// `docs/benchmarks.md`).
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
