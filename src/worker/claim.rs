//! The worker's loop: claim a trial, prepare its job and resume point, run it on one
//! blocking thread with a heartbeat beside it, and end the claim — complete, release,
//! defer or fail it under the failure policy.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use tokio::sync::{Notify, watch};
use tracing::{Instrument, info, info_span, warn};

use super::policy::{GaveUp, retry};
use super::resume::{PreparedJob, Resume, Start, Unusable, prepare, resume_point};
use super::runner::{self, RunEnd, TrialRunner};
use super::sink::{GenerationSink, InlineSink, PipelinedSink, SinkContext, SinkEnd};
use super::stats::Counted;
use super::{CHECKPOINT_FORMAT, TrialEnd, WorkerConfig, WorkerError, WorkerStats};
use crate::store::{Claim, Store, StoreError, TrialFailure, WriteOutcome};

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
    /// a lost lease or an error fatal for the trial (counted, see [`super::FailurePolicy`]). An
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
        // generation, its caches warm, rather than a hop between threads per generation.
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
