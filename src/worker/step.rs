//! One generation: compute it (evaluate, breed, serialise the checkpoint), and the
//! single-step form that also writes it, for tests and tools.

use std::sync::Arc;
use std::time::Duration;

use super::{CHECKPOINT_FORMAT, WorkerError};
use crate::ga::{Fitness, Optimiser, TrialState};
use crate::problem::JobSpec;
use crate::store::{Claim, GenerationWrite, Store, WriteOutcome};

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
