//! WORKERS: storage → GA + problem → storage. A worker leases one trial at a time, resumes
//! it from its checkpoint, runs it generation by generation (the population in parallel on
//! rayon), writes each generation fenced by its lease, heartbeats, and completes or releases
//! the trial. Runs inside `evojump serve` or as `evojump worker` processes.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use tokio::sync::{Notify, watch};
use tracing::{Instrument, info, info_span, warn};

use crate::ga::{Ga, TrialState};
use crate::problem::{JobRequest, JobSpec};
use crate::store::{Claim, GenerationWrite, Store, StoreError, WriteOutcome};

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
}

impl WorkerConfig {
    /// A config for worker `index` of this process with the given lease.
    pub fn new(index: usize, lease: Duration) -> WorkerConfig {
        WorkerConfig {
            owner: format!("{}:{}:{index}", hostname(), std::process::id()),
            lease,
            heartbeat: lease / 3,
            poll: Duration::from_millis(500),
        }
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
    /// Simulations run.
    pub evaluations: AtomicU64,
    /// Trials completed.
    pub trials_completed: AtomicU64,
    /// Leases lost (another worker took over, or the lease expired).
    pub leases_lost: AtomicU64,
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
}

/// A job ready to run: its validated spec and GA.
#[derive(Debug)]
struct PreparedJob {
    spec: Arc<JobSpec>,
    ga: Arc<Ga>,
}

fn prepare(spec_json: &str) -> Result<PreparedJob, String> {
    let request: JobRequest =
        serde_json::from_str(spec_json).map_err(|e| format!("stored spec does not parse: {e}"))?;
    let spec = request
        .validate(0)
        .map_err(|e| format!("stored spec no longer validates: {e}"))?;
    let ga = Ga::new(spec.ga, spec.problem.bounds()).map_err(|e| format!("GA settings: {e}"))?;
    Ok(PreparedJob {
        spec: Arc::new(spec),
        ga: Arc::new(ga),
    })
}

/// How a trial run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrialEnd {
    /// Every generation written; the trial is done.
    Completed,
    /// Shutdown requested: the lease was released after the generation in flight.
    Released,
    /// The lease was lost; nothing more was written.
    LeaseLost,
    /// The job was cancelled or failed.
    Cancelled,
}

/// One worker: a loop of claim → run → complete.
#[derive(Debug)]
pub struct Worker {
    store: Arc<dyn Store>,
    config: WorkerConfig,
    stats: Arc<WorkerStats>,
    jobs: HashMap<i64, Arc<PreparedJob>>,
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
    /// is submitted in-process (otherwise the queue is polled).
    pub async fn run(
        mut self,
        mut shutdown: watch::Receiver<bool>,
        wake: Arc<Notify>,
    ) -> Result<(), WorkerError> {
        info!(owner = %self.config.owner, "worker started");
        while !*shutdown.borrow() {
            let claim = match self
                .store
                .claim_trial(&self.config.owner, self.config.lease)
                .await
            {
                Ok(claim) => claim,
                Err(error) => {
                    warn!(%error, "claiming a trial failed; retrying");
                    None
                }
            };
            match claim {
                Some(claim) => {
                    let span = info_span!(
                        "trial",
                        job_id = claim.job_id,
                        trial = claim.trial,
                        attempt = claim.attempt
                    );
                    let end = self.run_claim(&claim, &shutdown).instrument(span).await;
                    if let Err(error) = end {
                        warn!(%error, job_id = claim.job_id, trial = claim.trial, "trial interrupted; releasing its lease");
                        // Best effort: if this fails too, the lease expires on its own.
                        let _ = self.store.release_trial(&claim).await;
                        tokio::time::sleep(self.config.poll).await;
                    }
                }
                None => {
                    tokio::select! {
                        _ = tokio::time::sleep(self.config.poll) => {}
                        _ = wake.notified() => {}
                        _ = shutdown.changed() => {}
                    }
                }
            }
        }
        info!(owner = %self.config.owner, "worker stopped");
        Ok(())
    }

    async fn job(&mut self, job_id: i64) -> Result<Option<Arc<PreparedJob>>, WorkerError> {
        if let Some(job) = self.jobs.get(&job_id) {
            return Ok(Some(job.clone()));
        }
        let Some(row) = self.store.job(job_id).await? else {
            return Ok(None);
        };
        match prepare(&row.spec_json) {
            Ok(job) => {
                let job = Arc::new(job);
                self.jobs.insert(job_id, job.clone());
                Ok(Some(job))
            }
            Err(error) => {
                warn!(job_id, %error, "job cannot run; marking it failed");
                self.store.fail_job(job_id, &error).await?;
                Ok(None)
            }
        }
    }

    /// Run one leased trial from its checkpoint to the end, or until shutdown, cancellation
    /// or a lost lease.
    pub async fn run_claim(
        &mut self,
        claim: &Claim,
        shutdown: &watch::Receiver<bool>,
    ) -> Result<TrialEnd, WorkerError> {
        let Some(job) = self.job(claim.job_id).await? else {
            return Ok(TrialEnd::Cancelled);
        };
        let state = match self.store.checkpoint(claim.job_id, claim.trial).await? {
            Some((generation, json)) => match serde_json::from_str::<TrialState>(&json) {
                Ok(state) => {
                    info!(generation, "resuming from checkpoint");
                    state
                }
                Err(error) => {
                    let message =
                        format!("trial {} checkpoint does not parse: {error}", claim.trial);
                    self.store.fail_job(claim.job_id, &message).await?;
                    return Ok(TrialEnd::Cancelled);
                }
            },
            None => job.ga.start(job.spec.seed, claim.trial),
        };

        let lost = Arc::new(AtomicBool::new(false));
        let heartbeat = tokio::spawn(heartbeat(
            self.store.clone(),
            claim.clone(),
            self.config.clone(),
            lost.clone(),
        ));
        let end = self.generations(claim, &job, state, shutdown, &lost).await;
        heartbeat.abort();
        let (end, generation) = end?;
        match end {
            TrialEnd::Completed => {
                self.stats.trials_completed.fetch_add(1, Ordering::Relaxed);
                info!("trial completed");
            }
            TrialEnd::Released => {
                self.store.release_trial(claim).await?;
                info!(generation, "lease released for shutdown");
            }
            TrialEnd::LeaseLost => {
                self.stats.leases_lost.fetch_add(1, Ordering::Relaxed);
                warn!("lease lost; another worker owns the trial now");
            }
            TrialEnd::Cancelled => info!("job cancelled; trial stopped"),
        }
        Ok(end)
    }

    /// The generation loop of one claim; returns how it ended and the generation reached.
    async fn generations(
        &self,
        claim: &Claim,
        job: &Arc<PreparedJob>,
        mut state: TrialState,
        shutdown: &watch::Receiver<bool>,
        lost: &AtomicBool,
    ) -> Result<(TrialEnd, u32), WorkerError> {
        loop {
            let generation = state.generation;
            if state.is_finished(job.ga.settings()) {
                let end = match self.store.complete_trial(claim).await? {
                    WriteOutcome::Written => TrialEnd::Completed,
                    WriteOutcome::LeaseLost => TrialEnd::LeaseLost,
                    WriteOutcome::Cancelled => TrialEnd::Cancelled,
                };
                return Ok((end, generation));
            }
            if *shutdown.borrow() {
                return Ok((TrialEnd::Released, generation));
            }
            if lost.load(Ordering::Relaxed) {
                return Ok((TrialEnd::LeaseLost, generation));
            }
            let evaluations_before = state.evaluations;
            let (next, outcome) = run_one_generation(
                &self.store,
                claim,
                &job.spec,
                &job.ga,
                state,
                self.config.lease,
            )
            .await?;
            state = next;
            match outcome {
                WriteOutcome::Written => {
                    self.stats.generations.fetch_add(1, Ordering::Relaxed);
                    self.stats
                        .evaluations
                        .fetch_add(state.evaluations - evaluations_before, Ordering::Relaxed);
                }
                WriteOutcome::LeaseLost => return Ok((TrialEnd::LeaseLost, generation)),
                WriteOutcome::Cancelled => return Ok((TrialEnd::Cancelled, generation)),
            }
        }
    }
}

/// Evaluate and breed one generation of `state` on the blocking pool (rayon inside), then
/// write its row, checkpoint and best in one fenced transaction. Returns the state after the
/// generation; on anything but `Written` the caller must stop, as that state has moved past
/// what the database holds.
pub async fn run_one_generation(
    store: &Arc<dyn Store>,
    claim: &Claim,
    spec: &Arc<JobSpec>,
    ga: &Arc<Ga>,
    mut state: TrialState,
    lease: Duration,
) -> Result<(TrialState, WriteOutcome), WorkerError> {
    let (task_spec, task_ga) = (spec.clone(), ga.clone());
    let (state, output) = tokio::task::spawn_blocking(move || {
        let problem = &task_spec.problem;
        let output = task_ga.step(&mut state, &|genome: &[f64]| problem.fitness(genome));
        (state, output)
    })
    .await
    .map_err(|e| WorkerError::Task(e.to_string()))?;
    let checkpoint_json = serde_json::to_string(&state)
        .map_err(|e| WorkerError::Task(format!("checkpoint does not serialise: {e}")))?;
    let best = state
        .best
        .as_ref()
        .map(|best| (best.fitness, best.genome.as_slice(), best.generation));
    let write = GenerationWrite {
        record: &output.record,
        checkpoint_json,
        best,
        evaluations: spec
            .record_evaluations
            .then_some(output.evaluated.as_slice()),
    };
    let outcome = store.write_generation(claim, &write, lease).await?;
    Ok((state, outcome))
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

/// Start `count` workers on `store` in this process; they stop when `shutdown` turns true.
pub fn spawn_pool(
    store: Arc<dyn Store>,
    count: usize,
    lease: Duration,
    shutdown: watch::Receiver<bool>,
    wake: Arc<Notify>,
    stats: Arc<WorkerStats>,
) -> Vec<tokio::task::JoinHandle<Result<(), WorkerError>>> {
    (0..count)
        .map(|index| {
            let worker = Worker::new(
                store.clone(),
                WorkerConfig::new(index, lease),
                stats.clone(),
            );
            tokio::spawn(worker.run(shutdown.clone(), wake.clone()))
        })
        .collect()
}
