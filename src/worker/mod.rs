//! WORKERS: storage → GA + problem → storage. A worker leases one trial at a time, resumes
//! it from its checkpoint, runs it generation by generation on one thread (spreading the
//! population over idle cores, [`spread`]), writes each generation fenced by its lease,
//! heartbeats, and completes or releases the trial. Runs inside `evojump serve` or as
//! `evojump worker` processes.

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

use tokio::sync::{Notify, watch};
use tracing::{Instrument, info, info_span, warn};

mod spread;

use crate::ga::{Fitness, Optimiser, TrialState};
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
    /// Trials running in this process now.
    pub trials_running: AtomicUsize,
    /// Workers of this process, and how many of them are waiting for work (not claiming,
    /// not running a trial).
    workers: AtomicUsize,
    workers_waiting: AtomicUsize,
}

impl WorkerStats {
    /// Count one written generation of `evaluations` simulations.
    fn generation_written(&self, evaluations: u64) {
        self.generations.fetch_add(1, Ordering::Relaxed);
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
}

/// A job ready to run: its validated spec and optimiser (evaluating on the trial's thread, which
/// spreads a population itself when there are idle cores).
#[derive(Debug)]
struct PreparedJob {
    spec: Arc<JobSpec>,
    ga: Arc<Optimiser>,
}

fn prepare(spec_json: &str) -> Result<PreparedJob, String> {
    let request: JobRequest =
        serde_json::from_str(spec_json).map_err(|e| format!("stored spec does not parse: {e}"))?;
    let spec = request
        .validate(0)
        .map_err(|e| format!("stored spec no longer validates: {e}"))?;
    let ga = Optimiser::new(spec.optimiser, spec.problem.bounds())
        .map_err(|e| format!("optimiser settings: {e}"))?;
    Ok(PreparedJob {
        spec: Arc::new(spec),
        ga: Arc::new(ga.sequential()),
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
        let stats = self.stats.clone();
        let _worker = Counted::start(&stats.workers);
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
                    let _waiting = Counted::start(&stats.workers_waiting);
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
        let trial = TrialRun {
            store: self.store.clone(),
            stats: self.stats.clone(),
            lease: self.config.lease,
            claim: claim.clone(),
            job: job.clone(),
            shutdown: shutdown.clone(),
            lost: lost.clone(),
            runtime: tokio::runtime::Handle::current(),
        };
        // The whole trial runs on one blocking thread: the same OS thread generation after
        // generation (hopping threads per generation cost a third of the throughput).
        // The trial's span goes with it, so its log lines name the job, trial and attempt.
        let span = tracing::Span::current();
        let end = tokio::task::spawn_blocking(move || span.in_scope(|| trial.generations(state)))
            .await
            .map_err(|e| WorkerError::Task(e.to_string()))
            .and_then(|end| end);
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
}

/// Everything the generation loop of one claim needs, owned, for its blocking thread.
struct TrialRun {
    store: Arc<dyn Store>,
    stats: Arc<WorkerStats>,
    lease: Duration,
    claim: Claim,
    job: Arc<PreparedJob>,
    shutdown: watch::Receiver<bool>,
    lost: Arc<AtomicBool>,
    runtime: tokio::runtime::Handle,
}

impl TrialRun {
    /// The generation loop of one claim, on a blocking thread; returns how it ended and the
    /// generations written.
    ///
    /// Each generation is written fenced by the lease, and only after the one before it was
    /// written. How depends on the store ([`Store::writes_inline`]): from this thread,
    /// usually before the next generation is computed (SQLite: no other thread is woken for
    /// it; when another worker's write holds the store's writer, the generation waits while
    /// this thread computes the next), or by a writer task while this thread computes on (a
    /// database server: its round trips are overlapped with computing).
    fn generations(self, mut state: TrialState) -> Result<(TrialEnd, u32), WorkerError> {
        lower_thread_priority();
        let _running = Counted::start(&self.stats.trials_running);
        let mut writer = if self.store.writes_inline() {
            Writer::inline()
        } else {
            Writer::queued(&self)
        };
        let mut evaluator = spread::Spread::new(self.job.spec.clone());
        // Where the thread's time goes, for the trial's closing log line.
        let (mut computing, mut writing) = (Duration::ZERO, Duration::ZERO);
        let mut written = state.generation;
        let mut failure = None;
        let end = loop {
            if self.job.ga.is_finished(&state) {
                break None;
            } else if *self.shutdown.borrow() {
                break Some(TrialEnd::Released);
            } else if self.lost.load(Ordering::Relaxed) || writer.stopped() {
                // A stopped writer's outcome says why.
                break Some(TrialEnd::LeaseLost);
            }
            let before = state.evaluations;
            let started = std::time::Instant::now();
            evaluator.set_helpers(self.stats.helpers_per_trial());
            let computed = match compute(&self.job.spec, &self.job.ga, &evaluator, state) {
                Ok(computed) => computed,
                Err(error) => {
                    failure = Some(error);
                    break Some(TrialEnd::LeaseLost);
                }
            };
            state = computed.state;
            let computed_at = std::time::Instant::now();
            computing += computed_at - started;
            let evaluations = state.evaluations - before;
            let outcome = writer.write(&self, computed.write, evaluations);
            writing += computed_at.elapsed();
            match outcome {
                Ok(None) => {}
                Ok(Some(WriteOutcome::Cancelled)) => break Some(TrialEnd::Cancelled),
                Ok(Some(_)) => break Some(TrialEnd::LeaseLost),
                Err(error) => {
                    failure = Some(error.into());
                    break Some(TrialEnd::LeaseLost);
                }
            }
        };
        // The writer writes what waits; then it says how it ended.
        let (refused, queued) = writer.finish(&self)?;
        written += queued;
        tracing::debug!(
            compute_ms = computing.as_millis() as u64,
            write_ms = writing.as_millis() as u64,
            shares_helped = evaluator.helped(),
            "trial run: time computing, and writing or waiting for the write queue"
        );
        if let Some(error) = failure {
            return Err(error);
        }
        let end = match (refused, end) {
            (Some(WriteOutcome::Cancelled), _) => TrialEnd::Cancelled,
            (Some(_), _) => TrialEnd::LeaseLost,
            (None, Some(end)) => end,
            (None, None) => match self
                .runtime
                .block_on(self.store.complete_trial(&self.claim))?
            {
                WriteOutcome::Written => TrialEnd::Completed,
                WriteOutcome::LeaseLost => TrialEnd::LeaseLost,
                WriteOutcome::Cancelled => TrialEnd::Cancelled,
            },
        };
        Ok((end, written))
    }
}

/// Where a trial run's computed generations are written (see [`TrialRun::generations`]).
enum Writer {
    /// By the simulation thread itself, in order. A generation that finds the store's
    /// writer busy (another worker's write holds it) waits in `backlog` while this thread
    /// computes the next one, instead of the thread sleeping until the writer is free and
    /// its core idling; at most [`WRITE_QUEUE`] wait, then the thread waits too.
    Inline {
        backlog: VecDeque<(GenerationWrite, u64)>,
        written: u32,
    },
    /// By a writer task, in order; at most [`WRITE_QUEUE`] computed generations wait.
    Queued {
        queue: tokio::sync::mpsc::Sender<(GenerationWrite, u64)>,
        task: tokio::task::JoinHandle<Result<(Option<WriteOutcome>, u32), StoreError>>,
        stopped: Arc<AtomicBool>,
    },
}

/// Computed generations that may wait for a writer. Small on purpose: a worker killed
/// mid-trial loses the work of these, the one being written and the one being computed
/// (nothing of the results: a resume recomputes them from the last checkpoint, bit for
/// bit).
const WRITE_QUEUE: usize = 2;

impl Writer {
    fn inline() -> Writer {
        Writer::Inline {
            backlog: VecDeque::with_capacity(WRITE_QUEUE + 1),
            written: 0,
        }
    }

    fn queued(trial: &TrialRun) -> Writer {
        let (queue, pending) = tokio::sync::mpsc::channel(WRITE_QUEUE);
        let stopped = Arc::new(AtomicBool::new(false));
        let task = trial.runtime.spawn(write_queue(
            trial.store.clone(),
            trial.claim.clone(),
            trial.lease,
            trial.stats.clone(),
            pending,
            stopped.clone(),
        ));
        Writer::Queued {
            queue,
            task,
            stopped,
        }
    }

    /// Whether a queued writer stopped at a refusal or an error.
    fn stopped(&self) -> bool {
        match self {
            Writer::Inline { .. } => false,
            Writer::Queued { stopped, .. } => stopped.load(Ordering::Relaxed),
        }
    }

    /// Write one generation (`evaluations` simulations), or leave it waiting for the
    /// writer (see [`Writer::Inline`]) or the queue. `Some(refusal)` when a write was
    /// refused: the trial run must end, and nothing after the refused generation is written.
    fn write(
        &mut self,
        trial: &TrialRun,
        write: GenerationWrite,
        evaluations: u64,
    ) -> Result<Option<WriteOutcome>, StoreError> {
        match self {
            Writer::Inline { backlog, written } => {
                backlog.push_back((write, evaluations));
                let wait = backlog.len() > WRITE_QUEUE;
                write_backlog(trial, backlog, written, wait)
            }
            Writer::Queued { queue, .. } => match queue.blocking_send((write, evaluations)) {
                Ok(()) => Ok(None),
                Err(_) => Ok(Some(WriteOutcome::LeaseLost)),
            },
        }
    }

    /// Write what waits, and hear how the writing ended: the first refusal (or none) and the
    /// number of generations written.
    fn finish(self, trial: &TrialRun) -> Result<(Option<WriteOutcome>, u32), WorkerError> {
        match self {
            Writer::Inline {
                mut backlog,
                mut written,
            } => {
                let refused = write_backlog(trial, &mut backlog, &mut written, true)?;
                Ok((refused, written))
            }
            Writer::Queued { queue, task, .. } => {
                drop(queue);
                Ok(trial
                    .runtime
                    .block_on(task)
                    .map_err(|e| WorkerError::Task(e.to_string()))??)
            }
        }
    }
}

/// Write the waiting generations in order from this thread, the oldest first; without
/// `wait`, stop at the first that finds the store's writer busy. `Some(refusal)` or an error
/// ends the run: what waits behind the generation that failed is dropped.
fn write_backlog(
    trial: &TrialRun,
    backlog: &mut VecDeque<(GenerationWrite, u64)>,
    written: &mut u32,
    wait: bool,
) -> Result<Option<WriteOutcome>, StoreError> {
    while let Some((write, evaluations)) = backlog.front() {
        let (claim, lease) = (&trial.claim, trial.lease);
        let outcome = if wait {
            trial
                .store
                .write_generation_blocking(&trial.runtime, claim, write, lease)
                .map(Some)
        } else {
            trial
                .store
                .try_write_generation_blocking(&trial.runtime, claim, write, lease)
        };
        // A failed write ends the run like a refused one (as with the queued writer):
        // nothing behind it is written.
        let evaluations = *evaluations;
        let outcome = outcome.inspect_err(|_| backlog.clear())?;
        match outcome {
            None => return Ok(None),
            Some(WriteOutcome::Written) => {
                trial.stats.generation_written(evaluations);
                *written += 1;
                backlog.pop_front();
            }
            Some(refused) => {
                backlog.clear();
                return Ok(Some(refused));
            }
        }
    }
    Ok(None)
}

/// The writer of one trial run: writes the queued generations in order and returns the first
/// refusal (or none) with the number written. Sets `stopped` when it stops early.
async fn write_queue(
    store: Arc<dyn Store>,
    claim: Claim,
    lease: Duration,
    stats: Arc<WorkerStats>,
    mut pending: tokio::sync::mpsc::Receiver<(GenerationWrite, u64)>,
    stopped: Arc<AtomicBool>,
) -> Result<(Option<WriteOutcome>, u32), StoreError> {
    let mut written = 0;
    while let Some((write, evaluations)) = pending.recv().await {
        match store.write_generation(&claim, &write, lease).await {
            Ok(WriteOutcome::Written) => {
                written += 1;
                stats.generation_written(evaluations);
            }
            Ok(refused) => {
                stopped.store(true, Ordering::Relaxed);
                return Ok((Some(refused), written));
            }
            Err(error) => {
                stopped.store(true, Ordering::Relaxed);
                return Err(error);
            }
        }
    }
    Ok((None, written))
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
            best,
            evaluations,
        },
    })
}

/// Compute one generation of `state` and write it (row, checkpoint, best) in one fenced
/// transaction: the single-step form, for tests and tools. Returns the state after the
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

/// Run simulations at a lower scheduling priority (nice 10) than the API on the same host,
/// so reads stay fast while jobs run. Linux nice values are per thread; elsewhere a no-op.
pub fn lower_thread_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority only reads its integer arguments; who = 0 is the calling thread.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 10);
    }
}

/// Start `count` workers on `store` in this process; they stop when `shutdown` turns true.
/// With at least one worker per simulation thread, each worker evaluates its populations on
/// its own thread; threads no worker uses help the running trials ([`spread`]).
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
            let config = WorkerConfig::new(index, lease);
            let worker = Worker::new(store.clone(), config, stats.clone());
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
