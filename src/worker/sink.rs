//! Generation sinks: where a trial runner's computed generations go, one per kind of
//! backend behind one small interface ([`GenerationSink`]). A sink writes generation k + 1
//! only after k was written, retries a transient failure of the same write under the
//! [`FailurePolicy`], and stops at the first refusal (lease lost, job cancelled): what
//! was computed past it is dropped (a resume recomputes it bit for bit).
//!
//! - [`InlineSink`] (an embedded database, [`Store::inline_writer`]): writes from the
//!   simulation thread itself. A generation that finds the store's writer busy (another
//!   worker's write holds it) waits while the thread computes the next one, at most
//!   [`WAITING`] of them; then the thread waits for the writer.
//! - [`PipelinedSink`] (a database server): a writer task writes while the thread
//!   computes on, at most [`WAITING`] generations queued behind the one being written.
//!
//! Both take generations one at a time and decide themselves when to write them, so a sink
//! that writes several generations per transaction (group commit) fits the same interface.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::WorkerStats;
use super::policy::{FailurePolicy, GaveUp, retry, retry_blocking};
use crate::store::{Claim, GenerationWrite, InlineWriter, Store, WriteOutcome};

/// Computed generations that may wait for a writer. Small on purpose: a worker killed
/// mid-trial loses the work of these, the one being written and the one being computed
/// (nothing of the results: a resume recomputes them from the last checkpoint, bit for
/// bit).
pub(crate) const WAITING: usize = 2;

/// One computed generation, ready to write.
pub(crate) struct Pending {
    /// Its row, checkpoint and best.
    pub(crate) write: GenerationWrite,
    /// Simulations it ran (for the counters once written).
    pub(crate) evaluations: u64,
}

/// How a sink's writing ended.
#[derive(Debug)]
pub(crate) enum SinkEnd {
    /// Everything it took was written.
    Written,
    /// A write was refused (lease lost, job cancelled); nothing after it was written.
    Refused(WriteOutcome),
    /// A write failed for good (see [`GaveUp`]); nothing after it was written.
    Failed(GaveUp),
}

/// Where a trial runner's generations go (see the module docs).
pub(crate) trait GenerationSink: Send {
    /// Take the next generation. `false` once the sink has stopped (refused or failed):
    /// the runner must stop computing, and [`GenerationSink::finish`] says why.
    fn push(&mut self, pending: Pending) -> bool;
    /// Write everything taken, and say how the writing ended and how many generations
    /// were written.
    fn finish(self: Box<Self>) -> (SinkEnd, u32);
}

/// What every sink shares: the claim its writes are fenced by, and the policy.
#[derive(Clone)]
pub(crate) struct SinkContext {
    pub(crate) claim: Claim,
    pub(crate) lease: Duration,
    pub(crate) policy: FailurePolicy,
    pub(crate) stats: Arc<WorkerStats>,
    /// Set on shutdown: a write waiting to be retried gives up.
    pub(crate) shutdown: tokio::sync::watch::Receiver<bool>,
}

/// Writes from the simulation thread (see the module docs).
pub(crate) struct InlineSink {
    writer: Arc<dyn InlineWriter>,
    context: SinkContext,
    waiting: VecDeque<Pending>,
    written: u32,
    stopped: Option<SinkEnd>,
}

impl InlineSink {
    pub(crate) fn new(writer: Arc<dyn InlineWriter>, context: SinkContext) -> InlineSink {
        InlineSink {
            writer,
            context,
            waiting: VecDeque::with_capacity(WAITING + 1),
            written: 0,
            stopped: None,
        }
    }

    /// Write the waiting generations in order, the oldest first; without `wait`, stop at
    /// the first that finds the store's writer busy.
    fn write_waiting(&mut self, wait: bool) {
        while self.stopped.is_none() {
            let Some(front) = self.waiting.front() else {
                return;
            };
            let SinkContext {
                claim,
                lease,
                policy,
                stats,
                shutdown,
            } = &self.context;
            let mut first_try = !wait;
            let stop = || *shutdown.borrow();
            let outcome = retry_blocking("writing a generation", *policy, stats, &stop, || {
                if std::mem::take(&mut first_try) {
                    self.writer
                        .try_write_generation(claim, &front.write, *lease)
                } else {
                    // A retry waits for the writer: the back-off already kept the core idle.
                    self.writer
                        .write_generation(claim, &front.write, *lease)
                        .map(Some)
                }
            });
            match outcome {
                Ok(None) => return,
                Ok(Some(WriteOutcome::Written)) => {
                    stats.generation_written(front.evaluations);
                    self.written += 1;
                    self.waiting.pop_front();
                }
                Ok(Some(refused)) => self.stop(SinkEnd::Refused(refused)),
                Err(gave_up) => self.stop(SinkEnd::Failed(gave_up)),
            }
        }
    }

    fn stop(&mut self, end: SinkEnd) {
        self.waiting.clear();
        self.stopped = Some(end);
    }
}

impl GenerationSink for InlineSink {
    fn push(&mut self, pending: Pending) -> bool {
        if self.stopped.is_some() {
            return false;
        }
        self.waiting.push_back(pending);
        let wait = self.waiting.len() > WAITING;
        self.write_waiting(wait);
        self.stopped.is_none()
    }

    fn finish(mut self: Box<Self>) -> (SinkEnd, u32) {
        self.write_waiting(true);
        (
            self.stopped.take().unwrap_or(SinkEnd::Written),
            self.written,
        )
    }
}

/// Writes from a writer task on the runtime while the simulation thread computes on (see
/// the module docs).
pub(crate) struct PipelinedSink {
    queue: Option<tokio::sync::mpsc::Sender<Pending>>,
    task: tokio::task::JoinHandle<(SinkEnd, u32)>,
    stopped: Arc<AtomicBool>,
    runtime: tokio::runtime::Handle,
}

impl PipelinedSink {
    /// Start the writer task on `runtime`.
    pub(crate) fn new(
        store: Arc<dyn Store>,
        context: SinkContext,
        runtime: tokio::runtime::Handle,
    ) -> PipelinedSink {
        // The channel holds what waits; the writer task holds the one being written.
        let (queue, pending) = tokio::sync::mpsc::channel(WAITING);
        let stopped = Arc::new(AtomicBool::new(false));
        let task = runtime.spawn(write_queue(store, context, pending, stopped.clone()));
        PipelinedSink {
            queue: Some(queue),
            task,
            stopped,
            runtime,
        }
    }
}

impl GenerationSink for PipelinedSink {
    fn push(&mut self, pending: Pending) -> bool {
        if self.stopped.load(Ordering::Relaxed) {
            return false;
        }
        match &self.queue {
            // Waits while the queue is full: the writer is behind (or retrying).
            Some(queue) => queue.blocking_send(pending).is_ok(),
            None => false,
        }
    }

    fn finish(mut self: Box<Self>) -> (SinkEnd, u32) {
        self.queue = None;
        match self.runtime.block_on(&mut self.task) {
            Ok(end) => end,
            // A panic while writing is the trial thread's own (fatal for the trial).
            Err(error) if error.is_panic() => std::panic::resume_unwind(error.into_panic()),
            Err(error) => (
                SinkEnd::Failed(GaveUp::Fatal(crate::store::StoreError::Task(
                    error.to_string(),
                ))),
                0,
            ),
        }
    }
}

/// The writer task of a [`PipelinedSink`]: writes the queued generations in order; stops
/// (and sets `stopped`) at the first refusal or failure.
async fn write_queue(
    store: Arc<dyn Store>,
    context: SinkContext,
    mut pending: tokio::sync::mpsc::Receiver<Pending>,
    stopped: Arc<AtomicBool>,
) -> (SinkEnd, u32) {
    let SinkContext {
        claim,
        lease,
        policy,
        stats,
        shutdown,
    } = context;
    let mut written = 0;
    while let Some(next) = pending.recv().await {
        let outcome = retry(
            "writing a generation",
            policy,
            &stats,
            Some(&shutdown),
            || store.write_generation(&claim, &next.write, lease),
        )
        .await;
        let end = match outcome {
            Ok(WriteOutcome::Written) => {
                written += 1;
                stats.generation_written(next.evaluations);
                continue;
            }
            Ok(refused) => SinkEnd::Refused(refused),
            Err(gave_up) => SinkEnd::Failed(gave_up),
        };
        stopped.store(true, Ordering::Relaxed);
        return (end, written);
    }
    (SinkEnd::Written, written)
}
