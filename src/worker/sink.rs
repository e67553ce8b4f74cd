//! Generation sinks: where a trial runner's computed generations go, one per kind of
//! backend behind one small interface ([`GenerationSink`]). A sink gathers the generations
//! into *groups* under the worker's [`CommitPolicy`] (group commit: up to K generations or
//! T of computing, whichever comes first; the run's end closes the last group at once) and
//! writes each group in one fenced transaction ([`Store::write_generations`]). It writes a
//! group only after the one before it was written, retries a transient failure of the same
//! write under the [`FailurePolicy`], and stops at the first refusal (lease lost, job
//! cancelled): nothing of the refused group, nor what was computed past it, is written (a
//! resume recomputes it bit for bit).
//!
//! - [`InlineSink`] (an embedded database, [`Store::inline_writer`]): writes from the
//!   simulation thread itself. A group that finds the store's writer busy (another
//!   worker's write holds it) waits while the thread computes on, at most [`WAITING`]
//!   groups; then the thread waits for the writer.
//! - [`PipelinedSink`] (a database server): a writer task writes while the thread
//!   computes on, at most [`WAITING`] groups queued behind the one being written.
//!
//! With K = 1 every generation is a group of its own, written as soon as it is computed,
//! as before group commit. Held in memory per trial, at most: the group being written,
//! [`WAITING`] closed groups and the one being gathered — (2 + [`WAITING`]) · K
//! generations, each with its row and checkpoint — and the generation being computed.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::policy::{FailurePolicy, GaveUp, retry, retry_blocking};
use super::{CommitPolicy, WorkerStats};
use crate::store::{Claim, GenerationWrite, InlineWriter, Store, WriteOutcome};

/// Closed groups that may wait for a writer. Small on purpose: a worker killed mid-trial
/// loses the work of these, the group being written, the one being gathered and the
/// generation being computed (nothing of the results: a resume recomputes them from the
/// last checkpoint, bit for bit). With K = 1, 2 generations, as before group commit.
pub(crate) const WAITING: usize = 2;

/// One computed generation, ready to write.
pub(crate) struct Pending {
    /// Its row, checkpoint and best.
    pub(crate) write: GenerationWrite,
    /// Simulations it ran (for the counters once written).
    pub(crate) evaluations: u64,
    /// The time computing it took (a group holds at most the commit interval of it).
    pub(crate) computing: Duration,
}

/// Consecutive generations written in one transaction.
pub(crate) struct Group {
    writes: Vec<GenerationWrite>,
    /// Simulations they ran.
    evaluations: u64,
}

impl Group {
    fn generations(&self) -> u32 {
        self.writes.len() as u32
    }
}

/// Gathers generations into groups under a [`CommitPolicy`]: a group is closed when it
/// holds K generations, or when one more generation, taking as long to compute as the
/// last, would make it hold the commit interval T of computing or more — so its oldest
/// generation waits at most about T for the group's write (its own computing is not
/// counted). The time counted is computing only, not waiting for the writer: when the
/// database falls behind, groups stay as large as its policy allows instead of shrinking
/// to single generations. T = 0 closes every group at its first generation.
pub(crate) struct Gatherer {
    commit: CommitPolicy,
    writes: Vec<GenerationWrite>,
    evaluations: u64,
    /// Computing held in the group, after its first generation.
    held: Duration,
}

impl Gatherer {
    pub(crate) fn new(commit: CommitPolicy) -> Gatherer {
        Gatherer {
            commit,
            writes: Vec::new(),
            evaluations: 0,
            held: Duration::ZERO,
        }
    }

    /// Add the next generation; the group, if that closed it.
    pub(crate) fn add(&mut self, pending: Pending) -> Option<Group> {
        if !self.writes.is_empty() {
            self.held += pending.computing;
        }
        self.writes.push(pending.write);
        self.evaluations += pending.evaluations;
        let full = self.writes.len() >= self.commit.generations.max(1) as usize;
        let due = self.held + pending.computing >= self.commit.interval;
        if full || due { self.close() } else { None }
    }

    /// Close the group gathered so far, if it holds anything (the run's end).
    pub(crate) fn close(&mut self) -> Option<Group> {
        self.held = Duration::ZERO;
        if self.writes.is_empty() {
            return None;
        }
        Some(Group {
            writes: std::mem::take(&mut self.writes),
            evaluations: std::mem::take(&mut self.evaluations),
        })
    }

    fn clear(&mut self) {
        self.writes.clear();
        self.evaluations = 0;
        self.held = Duration::ZERO;
    }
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

/// What every sink shares: the claim its writes are fenced by, and the policies.
#[derive(Clone)]
pub(crate) struct SinkContext {
    pub(crate) claim: Claim,
    pub(crate) lease: Duration,
    pub(crate) policy: FailurePolicy,
    pub(crate) commit: CommitPolicy,
    pub(crate) stats: Arc<WorkerStats>,
    /// Set on shutdown: a write waiting to be retried gives up.
    pub(crate) shutdown: tokio::sync::watch::Receiver<bool>,
}

impl SinkContext {
    /// The end of one group's write: its generations, counted as written, or how the sink
    /// stops (a refusal, or a failure the policy gave up on).
    fn settle(&self, group: &Group, outcome: Result<WriteOutcome, GaveUp>) -> Result<u32, SinkEnd> {
        match outcome {
            Ok(WriteOutcome::Written) => {
                self.stats
                    .group_written(group.generations(), group.evaluations);
                Ok(group.generations())
            }
            Ok(refused) => Err(SinkEnd::Refused(refused)),
            Err(gave_up) => Err(SinkEnd::Failed(gave_up)),
        }
    }
}

/// Writes from the simulation thread (see the module docs).
pub(crate) struct InlineSink {
    writer: Arc<dyn InlineWriter>,
    context: SinkContext,
    gathering: Gatherer,
    waiting: VecDeque<Group>,
    written: u32,
    stopped: Option<SinkEnd>,
}

impl InlineSink {
    pub(crate) fn new(writer: Arc<dyn InlineWriter>, context: SinkContext) -> InlineSink {
        InlineSink {
            writer,
            gathering: Gatherer::new(context.commit),
            context,
            waiting: VecDeque::with_capacity(WAITING + 1),
            written: 0,
            stopped: None,
        }
    }

    /// Write the waiting groups in order, the oldest first; without `wait`, stop at the
    /// first that finds the store's writer busy.
    fn write_waiting(&mut self, wait: bool) {
        while self.stopped.is_none() {
            let Some(front) = self.waiting.front() else {
                return;
            };
            let context = &self.context;
            let (claim, lease) = (&context.claim, context.lease);
            let mut first_try = !wait;
            let stop = || *context.shutdown.borrow();
            let outcome = retry_blocking(
                "writing generations",
                context.policy,
                &context.stats,
                &stop,
                || {
                    if std::mem::take(&mut first_try) {
                        self.writer
                            .try_write_generations(claim, &front.writes, lease)
                    } else {
                        // A retry waits for the writer: the back-off already kept the core
                        // idle.
                        self.writer
                            .write_generations(claim, &front.writes, lease)
                            .map(Some)
                    }
                },
            );
            let Some(outcome) = outcome.transpose() else {
                return;
            };
            match context.settle(front, outcome) {
                Ok(generations) => {
                    self.written += generations;
                    self.waiting.pop_front();
                }
                Err(end) => self.stop(end),
            }
        }
    }

    fn stop(&mut self, end: SinkEnd) {
        self.waiting.clear();
        self.gathering.clear();
        self.stopped = Some(end);
    }
}

impl GenerationSink for InlineSink {
    fn push(&mut self, pending: Pending) -> bool {
        if self.stopped.is_some() {
            return false;
        }
        if let Some(group) = self.gathering.add(pending) {
            self.waiting.push_back(group);
        }
        let wait = self.waiting.len() > WAITING;
        self.write_waiting(wait);
        self.stopped.is_none()
    }

    fn finish(mut self: Box<Self>) -> (SinkEnd, u32) {
        if let Some(group) = self.gathering.close() {
            self.waiting.push_back(group);
        }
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
    gathering: Gatherer,
    queue: Option<tokio::sync::mpsc::Sender<Group>>,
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
        // The channel holds what waits; the writer task holds the group being written.
        let (queue, pending) = tokio::sync::mpsc::channel(WAITING);
        let stopped = Arc::new(AtomicBool::new(false));
        let gathering = Gatherer::new(context.commit);
        let task = runtime.spawn(write_queue(store, context, pending, stopped.clone()));
        PipelinedSink {
            gathering,
            queue: Some(queue),
            task,
            stopped,
            runtime,
        }
    }

    /// Hand a closed group to the writer task; waits while the queue is full (the writer
    /// is behind, or retrying). `false` once the writer has stopped.
    fn send(&self, group: Group) -> bool {
        match &self.queue {
            Some(queue) => queue.blocking_send(group).is_ok(),
            None => false,
        }
    }
}

impl GenerationSink for PipelinedSink {
    fn push(&mut self, pending: Pending) -> bool {
        if self.stopped.load(Ordering::Relaxed) {
            return false;
        }
        match self.gathering.add(pending) {
            Some(group) => self.send(group),
            None => true,
        }
    }

    fn finish(mut self: Box<Self>) -> (SinkEnd, u32) {
        if !self.stopped.load(Ordering::Relaxed)
            && let Some(group) = self.gathering.close()
        {
            // A refusal meanwhile drops it: the writer's end says why.
            self.send(group);
        }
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

/// The writer task of a [`PipelinedSink`]: writes the queued groups in order; stops (and
/// sets `stopped`) at the first refusal or failure.
async fn write_queue(
    store: Arc<dyn Store>,
    context: SinkContext,
    mut pending: tokio::sync::mpsc::Receiver<Group>,
    stopped: Arc<AtomicBool>,
) -> (SinkEnd, u32) {
    let mut written = 0;
    while let Some(next) = pending.recv().await {
        let outcome = retry(
            "writing generations",
            context.policy,
            &context.stats,
            Some(&context.shutdown),
            || store.write_generations(&context.claim, &next.writes, context.lease),
        )
        .await;
        match context.settle(&next, outcome) {
            Ok(generations) => written += generations,
            Err(end) => {
                stopped.store(true, Ordering::Relaxed);
                return (end, written);
            }
        }
    }
    (SinkEnd::Written, written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pending(generation: u32, computing_ms: u64) -> Pending {
        Pending {
            write: GenerationWrite {
                record: crate::store::rows::sample_record(generation, u64::from(generation + 1)),
                checkpoint_json: "{}".into(),
                checkpoint_format: 1,
                best: None,
                evaluations: None,
                front: None,
            },
            evaluations: 1,
            computing: Duration::from_millis(computing_ms),
        }
    }

    /// The sizes of the groups `computing` (ms per generation) is gathered into, the last
    /// closed by the run's end.
    fn groups(generations: u32, interval_ms: u64, computing: &[u64]) -> Vec<usize> {
        let mut gatherer = Gatherer::new(CommitPolicy {
            generations,
            interval: Duration::from_millis(interval_ms),
        });
        let mut sizes: Vec<usize> = computing
            .iter()
            .zip(0..)
            .filter_map(|(&ms, k)| gatherer.add(pending(k, ms)))
            .map(|group| group.writes.len())
            .collect();
        sizes.extend(gatherer.close().map(|group| group.writes.len()));
        sizes
    }

    /// K closes a group; so does T of computing, counted before the next generation would
    /// pass it (the oldest waits for the others' computing only); K = 1 or T = 0 writes every
    /// generation on its own; the run's end closes what was gathered.
    #[test]
    fn groups_close_at_k_generations_or_t_of_computing_whichever_comes_first() {
        assert_eq!(groups(1, 60_000, &[1; 5]), [1, 1, 1, 1, 1]);
        assert_eq!(groups(1000, 0, &[1; 5]), [1, 1, 1, 1, 1]);
        assert_eq!(groups(2, 60_000, &[1; 5]), [2, 2, 1]);
        // 100 ms each, T = 250 ms: after three, the oldest has waited 200 ms, and a fourth
        // would make it 300.
        assert_eq!(groups(1000, 250, &[100; 7]), [3, 3, 1]);
        // Generations slower than T are written on their own, at once; one much slower than
        // the one before closes its group as soon as it is computed (the oldest then
        // waited longer than T: the bound holds for generations of steady length).
        assert_eq!(groups(1000, 250, &[400, 400]), [1, 1]);
        assert_eq!(groups(1000, 250, &[10, 10, 400, 10]), [3, 1]);
        assert_eq!(groups(1000, 250, &[]), Vec::<usize>::new());
    }
}
