//! The trial runner: computes a trial's generations on one blocking thread and hands each
//! to a [`GenerationSink`]; it knows nothing of how they are written. When the trial's
//! checkpoint could not be used it first recomputes the written generations from the seed
//! and checks each against its stored row, bit for bit.

use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use tokio::sync::watch;

use super::resume::{PreparedJob, Start};
use super::sink::{GenerationSink, Pending, SinkEnd};
use super::stats::{Counted, WorkerStats};
use super::{compute, lower_thread_priority, spread};
use crate::ga::{GenerationRecord, TrialState};

/// How a run ended.
pub(crate) enum RunEnd {
    /// Every generation computed; the sink's end says whether all were written.
    Finished,
    /// Shutdown requested.
    Shutdown,
    /// The heartbeat found the lease lost.
    LeaseLost,
    /// The sink stopped (its end says why).
    SinkStopped,
    /// Something fatal for the trial: a panic while computing, or a recomputed generation
    /// that differs from its stored row.
    Fatal(String),
}

/// One claim's generation loop.
pub(crate) struct TrialRunner {
    pub(crate) job: Arc<PreparedJob>,
    pub(crate) trial: u32,
    pub(crate) stats: Arc<WorkerStats>,
    pub(crate) shutdown: watch::Receiver<bool>,
    pub(crate) lost: Arc<AtomicBool>,
}

impl TrialRunner {
    /// Run from `start` until the trial is finished or something stops it; returns how the
    /// run ended, how the sink's writing ended, and the generations it wrote.
    pub(crate) fn run(
        self,
        start: Start,
        mut sink: Box<dyn GenerationSink>,
    ) -> (RunEnd, SinkEnd, u32) {
        lower_thread_priority();
        let _running = Counted::start(&self.stats.trials_running);
        let mut evaluator = spread::Spread::new(self.job.spec.clone());
        let (mut computing, mut writing) = (Duration::ZERO, Duration::ZERO);
        let state = match start {
            Start::Resume(state) => Ok(*state),
            Start::Recompute { rows, why } => self.recompute(&mut evaluator, &rows, &why),
        };
        let end = match state {
            Err(reason) => RunEnd::Fatal(reason),
            Ok(mut state) => loop {
                if self.job.ga.is_finished(&state) {
                    break RunEnd::Finished;
                } else if *self.shutdown.borrow() {
                    break RunEnd::Shutdown;
                } else if self.lost.load(Ordering::Relaxed) {
                    break RunEnd::LeaseLost;
                }
                let before = state.evaluations;
                let started = Instant::now();
                let (computed, next) = match self.step(&mut evaluator, state) {
                    Ok(computed) => computed,
                    Err(reason) => break RunEnd::Fatal(reason),
                };
                state = next;
                let computed_at = Instant::now();
                computing += computed_at - started;
                let pending = Pending {
                    write: computed,
                    evaluations: state.evaluations - before,
                    computing: computed_at - started,
                };
                let going = sink.push(pending);
                writing += computed_at.elapsed();
                if !going {
                    break RunEnd::SinkStopped;
                }
            },
        };
        // What was computed before the end is still written (the sink writes what waits).
        let (sink_end, written) = sink.finish();
        tracing::debug!(
            compute_ms = computing.as_millis() as u64,
            write_ms = writing.as_millis() as u64,
            shares_helped = evaluator.helped(),
            "trial run: time computing, and writing or waiting for the writer"
        );
        (end, sink_end, written)
    }

    /// One generation; a panic in it is caught and becomes the trial's fatal reason.
    fn step(
        &self,
        evaluator: &mut spread::Spread,
        state: TrialState,
    ) -> Result<(crate::store::GenerationWrite, TrialState), String> {
        evaluator.set_helpers(self.stats.helpers_per_trial());
        let (spec, ga) = (&self.job.spec, &self.job.ga);
        let evaluator = &*evaluator;
        match std::panic::catch_unwind(AssertUnwindSafe(|| compute(spec, ga, evaluator, state))) {
            Ok(Ok(computed)) => Ok((computed.write, computed.state)),
            Ok(Err(error)) => Err(error.to_string()),
            Err(panic) => Err(format!("the GA panicked: {}", panic_message(&panic))),
        }
    }

    /// Recompute the stored generations from the seed and check each against its row;
    /// the state after the last one, or why the trial cannot go on.
    fn recompute(
        &self,
        evaluator: &mut spread::Spread,
        rows: &[GenerationRecord],
        why: &str,
    ) -> Result<TrialState, String> {
        tracing::warn!(
            generations = rows.len(),
            reason = why,
            "checkpoint not usable; recomputing the trial from its seed"
        );
        self.stats
            .checkpoints_recomputed
            .fetch_add(1, Ordering::Relaxed);
        let mut state = self.job.ga.start(self.job.spec.seed, self.trial);
        for stored in rows {
            if *self.shutdown.borrow() {
                // Nothing is lost: the next claim recomputes again.
                return Err(format!("shutdown while recomputing ({why})"));
            }
            let (computed, next) = self.step(evaluator, state)?;
            if let Some(field) = first_difference(&computed.record, stored) {
                return Err(format!(
                    "checkpoint {why}; recomputed generation {} from the seed, and its {field} \
                     differs from the stored row",
                    stored.generation
                ));
            }
            state = next;
        }
        tracing::info!(
            generations = rows.len(),
            "recomputed generations equal the stored rows bit for bit; carrying on"
        );
        Ok(state)
    }
}

/// The first field in which two generation records differ, comparing numbers bit for bit.
pub(crate) fn first_difference(a: &GenerationRecord, b: &GenerationRecord) -> Option<&'static str> {
    let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
    if a.generation != b.generation {
        Some("generation")
    } else if !same(a.best_fitness, b.best_fitness) {
        Some("best fitness")
    } else if !same(a.mean_fitness, b.mean_fitness) {
        Some("mean fitness")
    } else if !same(a.worst_fitness, b.worst_fitness) {
        Some("worst fitness")
    } else if !same(a.diversity, b.diversity) {
        Some("diversity")
    } else if a.mode != b.mode {
        Some("mode")
    } else if !same(a.p_c, b.p_c) || !same(a.p_m, b.p_m) || !same(a.sigma, b.sigma) {
        Some("GA rates")
    } else if a.best_genome.len() != b.best_genome.len()
        || !a
            .best_genome
            .iter()
            .zip(&b.best_genome)
            .all(|(x, y)| same(*x, *y))
    {
        Some("best genome")
    } else if a.evaluations != b.evaluations {
        Some("evaluation count")
    } else if a.front_size != b.front_size
        || a.hypervolume.map(f64::to_bits) != b.hypervolume.map(f64::to_bits)
    {
        Some("front")
    } else {
        None
    }
}

pub(crate) fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(text) = panic.downcast_ref::<&str>() {
        (*text).to_string()
    } else if let Some(text) = panic.downcast_ref::<String>() {
        text.clone()
    } else {
        "(no message)".to_string()
    }
}
