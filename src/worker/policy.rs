//! The failure policy (ARCHITECTURE.md, "Failure policy"): what a worker does when the
//! store fails. A [`Fault::Busy`], [`Fault::Full`] or [`Fault::Unreachable`] error is
//! transient: the same operation is retried after a capped exponential back-off with
//! jitter, and counted; an unreachable store is retried only until the store deadline,
//! counted from the start of the first try that failed (a try that hangs is cut off at
//! the deadline), then the worker gives up (and its process exits non-zero). Any other error is fatal for
//! the trial the worker holds (see [`super::Worker`]).

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use tokio::sync::watch;
use tracing::warn;

use super::stats::{Counted, WorkerStats};
use crate::store::{Fault, StoreError};

/// How a worker treats failures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FailurePolicy {
    /// Claims of one trial that may end in an error fatal for it; the last makes it
    /// `failed` (`--max-attempts`).
    pub max_attempts: u32,
    /// How long the store may stay unreachable before the worker gives up and exits
    /// non-zero (`--store-deadline`), so a supervisor restarts it.
    pub store_deadline: Duration,
    /// The first back-off; each retry doubles it up to `backoff_cap`.
    pub backoff_base: Duration,
    /// The longest back-off.
    pub backoff_cap: Duration,
}

impl Default for FailurePolicy {
    fn default() -> Self {
        FailurePolicy {
            max_attempts: 3,
            store_deadline: Duration::from_secs(60),
            backoff_base: Duration::from_millis(50),
            backoff_cap: Duration::from_secs(5),
        }
    }
}

impl FailurePolicy {
    /// The same policy with `max_attempts`.
    pub fn with_max_attempts(mut self, max_attempts: u32) -> FailurePolicy {
        self.max_attempts = max_attempts;
        self
    }

    /// The wait before retry number `retry` (0 for the first), given a uniform draw
    /// `jitter` in [0, 1): base·2^retry capped at `backoff_cap`, of which a random half is
    /// waited ("equal jitter": between half and all of it), so workers that failed
    /// together do not retry together.
    pub fn backoff(&self, retry: u32, jitter: f64) -> Duration {
        let full = self
            .backoff_base
            .saturating_mul(1u32 << retry.min(20))
            .min(self.backoff_cap);
        full.mul_f64(0.5 + 0.5 * jitter.clamp(0.0, 1.0))
    }
}

/// Why a retried operation gave up.
#[derive(Debug)]
pub(crate) enum GaveUp {
    /// A non-transient error: retrying the same thing will not help.
    Fatal(StoreError),
    /// The store stayed unreachable past the deadline.
    Unreachable {
        /// What was being done.
        what: &'static str,
        /// The last error.
        error: StoreError,
    },
    /// Shutdown was requested while waiting to retry.
    Stopped,
}

/// One operation's run of failures: counts them, says how long to wait before the next
/// try, and when to give up. The store's health is degraded while any run is open.
pub(crate) struct Retrying<'a> {
    what: &'static str,
    policy: FailurePolicy,
    stats: &'a WorkerStats,
    retries: u32,
    unreachable_since: Option<Instant>,
    _degraded: Option<Counted<'a>>,
}

impl<'a> Retrying<'a> {
    pub(crate) fn new(
        what: &'static str,
        policy: FailurePolicy,
        stats: &'a WorkerStats,
    ) -> Retrying<'a> {
        Retrying {
            what,
            policy,
            stats,
            retries: 0,
            unreachable_since: None,
            _degraded: None,
        }
    }

    /// How long the next try may take: the rest of the deadline while the store is
    /// unreachable, the whole deadline otherwise (a try that hangs — a connection pool
    /// waiting for a server that is gone — counts against it like one that fails).
    pub(crate) fn time_for_next_try(&self) -> Duration {
        let deadline = self.policy.store_deadline;
        self.unreachable_since.map_or(deadline, |since| {
            deadline
                .saturating_sub(since.elapsed())
                .max(Duration::from_millis(1))
        })
    }

    /// The try that started at `started` failed with `error`: how long to wait before
    /// trying again, or why not to.
    pub(crate) fn failed_since(
        &mut self,
        started: Instant,
        error: StoreError,
    ) -> Result<Duration, GaveUp> {
        if error.fault() == Fault::Unreachable && self.unreachable_since.is_none() {
            self.unreachable_since = Some(started);
        }
        self.failed(error)
    }

    /// The operation failed with `error`: how long to wait before trying it again, or why
    /// not to.
    pub(crate) fn failed(&mut self, error: StoreError) -> Result<Duration, GaveUp> {
        let fault = error.fault();
        if !fault.is_transient() {
            return Err(GaveUp::Fatal(error));
        }
        self.stats.store_retried(fault, self.what, &error);
        if self._degraded.is_none() {
            self._degraded = Some(Counted::start(&self.stats.retrying));
        }
        if fault == Fault::Unreachable {
            let since = *self.unreachable_since.get_or_insert_with(Instant::now);
            if since.elapsed() >= self.policy.store_deadline {
                return Err(GaveUp::Unreachable {
                    what: self.what,
                    error,
                });
            }
        } else {
            self.unreachable_since = None;
        }
        let delay = self.policy.backoff(self.retries, rand::random::<f64>());
        if self.retries < 3 || self.retries.is_power_of_two() {
            warn!(what = self.what, fault = fault.as_str(), retry = self.retries, delay_ms = delay.as_millis() as u64, %error, "store failed; retrying");
        }
        self.retries += 1;
        Ok(delay)
    }
}

/// Run `op` until it succeeds, retrying transient errors (see the module docs); gives up
/// early when `shutdown` turns true while it waits.
pub(crate) async fn retry<T, F, Fut>(
    what: &'static str,
    policy: FailurePolicy,
    stats: &WorkerStats,
    shutdown: Option<&watch::Receiver<bool>>,
    mut op: F,
) -> Result<T, GaveUp>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<T, StoreError>>,
{
    let mut retrying = Retrying::new(what, policy, stats);
    loop {
        let started = Instant::now();
        let limit = retrying.time_for_next_try();
        let error = match tokio::time::timeout(limit, op()).await {
            Ok(Ok(value)) => return Ok(value),
            Ok(Err(error)) => error,
            Err(_) => StoreError::Timeout(limit),
        };
        let delay = retrying.failed_since(started, error)?;
        match shutdown {
            Some(shutdown) => {
                let mut shutdown = shutdown.clone();
                if *shutdown.borrow() {
                    return Err(GaveUp::Stopped);
                }
                tokio::select! {
                    _ = tokio::time::sleep(delay) => {}
                    _ = shutdown.changed() => return Err(GaveUp::Stopped),
                }
            }
            None => tokio::time::sleep(delay).await,
        }
    }
}

/// [`retry`] for a blocking thread: waits by sleeping the thread (no CPU while the store
/// is down or full), looking at `stop` every 100 ms.
pub(crate) fn retry_blocking<T>(
    what: &'static str,
    policy: FailurePolicy,
    stats: &WorkerStats,
    stop: &dyn Fn() -> bool,
    mut op: impl FnMut() -> Result<T, StoreError>,
) -> Result<T, GaveUp> {
    let mut retrying = Retrying::new(what, policy, stats);
    loop {
        let started = Instant::now();
        let error = match op() {
            Ok(value) => return Ok(value),
            Err(error) => error,
        };
        let delay = retrying.failed_since(started, error)?;
        let until = Instant::now() + delay;
        loop {
            if stop() {
                return Err(GaveUp::Stopped);
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            std::thread::sleep(left.min(Duration::from_millis(100)));
        }
    }
}

impl WorkerStats {
    /// Count one retried store failure and remember it as the store's health.
    fn store_retried(&self, fault: Fault, what: &str, error: &StoreError) {
        let counter = match fault {
            Fault::Busy => &self.store_retries_busy,
            Fault::Full => &self.store_retries_full,
            Fault::Unreachable | Fault::Other => &self.store_retries_unreachable,
        };
        counter.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut reason) = self.degraded_reason.lock() {
            *reason = format!("store {} while {what}: {error}", fault.as_str());
        }
    }

    /// Why the store is degraded, while some operation of this process's workers is
    /// retrying a failure (a full disk, an unreachable database); None when healthy.
    pub fn degraded(&self) -> Option<String> {
        if self.retrying.load(Ordering::Relaxed) == 0 {
            return None;
        }
        self.degraded_reason
            .lock()
            .ok()
            .map(|reason| reason.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The back-off doubles from the base, stops at the cap, and waits between half and
    /// all of it.
    #[test]
    fn backoff_doubles_up_to_its_cap_with_jitter_in_the_upper_half() {
        let policy = FailurePolicy::default();
        let check = |retry: u32, jitter: f64, expected_ms: u64| {
            assert_eq!(
                policy.backoff(retry, jitter),
                Duration::from_millis(expected_ms),
                "retry {retry}, jitter {jitter}"
            );
        };
        check(0, 1.0, 50);
        check(0, 0.0, 25);
        check(1, 1.0, 100);
        check(3, 1.0, 400);
        check(6, 1.0, 3200);
        check(7, 1.0, 5000);
        check(7, 0.0, 2500);
        check(40, 0.5, 3750);
        check(u32::MAX, 1.0, 5000);
    }
}
