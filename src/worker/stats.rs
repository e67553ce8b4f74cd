//! The counters of this process's workers (for `/metrics` and `/healthz`), and how many
//! idle threads each running trial may spread its population over.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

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
    pub(super) retrying: AtomicUsize,
    pub(super) degraded_reason: Mutex<String>,
    /// Workers of this process, and how many of them are waiting for work (not claiming,
    /// not running a trial).
    pub(super) workers: AtomicUsize,
    pub(super) workers_waiting: AtomicUsize,
}

impl WorkerStats {
    /// Count one written group of `generations` generations and `evaluations` simulations.
    pub(super) fn group_written(&self, generations: u32, evaluations: u64) {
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
    pub(super) fn helpers_per_trial(&self) -> usize {
        let running = self.trials_running.load(Ordering::Relaxed).max(1);
        let busy = self
            .workers
            .load(Ordering::Relaxed)
            .saturating_sub(self.workers_waiting.load(Ordering::Relaxed));
        rayon::current_num_threads().saturating_sub(busy.max(running)) / running
    }
}

/// Adds one to a counter of [`WorkerStats`] while it lives.
pub(super) struct Counted<'a>(&'a AtomicUsize);

impl<'a> Counted<'a> {
    pub(super) fn start(counter: &'a AtomicUsize) -> Counted<'a> {
        counter.fetch_add(1, Ordering::Relaxed);
        Counted(counter)
    }
}

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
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
