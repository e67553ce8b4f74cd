//! Where a claimed trial starts: its job's stored spec prepared once per worker, and its
//! checkpoint checked against the stored rows — resumed when it fits, recomputed from the
//! seed (and the rows verified) when it does not, left alone when a newer binary wrote it.

use std::sync::Arc;

use super::CHECKPOINT_FORMAT;
use crate::ga::{GenerationRecord, Optimiser, TrialState};
use crate::problem::{JobRequest, JobSpec};
use crate::store::{GenerationRow, StoredCheckpoint};

/// Where a trial run starts.
pub(crate) enum Start {
    /// From a usable checkpoint (or the trial's beginning).
    Resume(Box<TrialState>),
    /// From the seed, recomputing and verifying these stored rows first (the checkpoint
    /// could not be used, for the reason given).
    Recompute {
        rows: Vec<GenerationRecord>,
        why: String,
    },
}

/// A job ready to run: its validated spec and optimiser (evaluating on the trial's thread, which
/// spreads a population itself when there are idle cores).
#[derive(Debug)]
pub(crate) struct PreparedJob {
    pub(super) spec: Arc<JobSpec>,
    pub(super) ga: Arc<Optimiser>,
}

/// Why a stored spec cannot be run by this binary.
pub(super) enum Unusable {
    /// It names fields this binary does not know: a newer binary wrote it (a rolling
    /// upgrade); leave its trials alone, as for a newer checkpoint.
    Newer(String),
    /// It does not parse or validate: fatal for each trial.
    Broken(String),
}

pub(super) fn prepare(spec_json: &str) -> Result<PreparedJob, Unusable> {
    let request: JobRequest = serde_json::from_str(spec_json).map_err(|e| {
        let message = format!("stored spec does not parse: {e}");
        if e.to_string().starts_with("unknown field") {
            Unusable::Newer(message)
        } else {
            Unusable::Broken(message)
        }
    })?;
    let spec = request
        .validate(0)
        .map_err(|e| Unusable::Broken(format!("stored spec no longer validates: {e}")))?;
    let ga = spec
        .optimiser()
        .map_err(|e| Unusable::Broken(format!("optimiser settings: {e}")))?;
    Ok(PreparedJob {
        spec: Arc::new(spec),
        ga: Arc::new(ga.sequential()),
    })
}

/// Where a claim starts, from the trial's stored checkpoint and generation rows.
pub(super) enum Resume {
    From(Start),
    /// A checkpoint in this format, newer than [`CHECKPOINT_FORMAT`].
    Newer(u32),
}

/// A checkpoint is an optimisation, never a single point of failure: one that is missing
/// (with generations written), does not parse, or does not fit the stored rows (see
/// [`checkpoint_misfit`]) makes the trial recompute from its seed and verify the rows.
pub(super) fn resume_point(
    job: &PreparedJob,
    trial: u32,
    checkpoint: Option<StoredCheckpoint>,
    rows: Vec<GenerationRow>,
) -> Resume {
    let rows: Vec<GenerationRecord> = rows.into_iter().map(|row| row.record).collect();
    let why = match checkpoint {
        None if rows.is_empty() => {
            return Resume::From(Start::Resume(Box::new(job.ga.start(job.spec.seed, trial))));
        }
        None => "is missing".to_string(),
        Some(stored) if stored.format > CHECKPOINT_FORMAT => return Resume::Newer(stored.format),
        Some(stored) => match serde_json::from_str::<TrialState>(&stored.state) {
            Err(error) => format!("does not parse ({error})"),
            Ok(state) => match checkpoint_misfit(job, &stored, &state, &rows) {
                None => return Resume::From(Start::Resume(Box::new(state))),
                Some(misfit) => misfit,
            },
        },
    };
    Resume::From(Start::Recompute { rows, why })
}

/// Why a parsed checkpoint does not fit its trial (the job's GA, the stored rows), if it
/// does not: so one overwritten with another trial's or another generation's state is
/// recomputed rather than trusted.
fn checkpoint_misfit(
    job: &PreparedJob,
    stored: &StoredCheckpoint,
    state: &TrialState,
    rows: &[GenerationRecord],
) -> Option<String> {
    let settings = job.ga.settings();
    let genes = job.ga.genes().len();
    let last_evaluations = rows.last().map_or(0, |row| row.evaluations);
    let best_of_rows = rows
        .iter()
        .map(|row| row.best_fitness)
        .reduce(f64::max)
        .map(f64::to_bits);
    if state.generation as usize != rows.len() || stored.generation != state.generation {
        Some(format!(
            "is at generation {} but {} generations are stored",
            state.generation,
            rows.len()
        ))
    } else if state.population.len() != settings.population() as usize
        || state.population.iter().any(|i| i.genome.len() != genes)
    {
        Some("does not hold a population of this job's size and genes".to_string())
    } else if state.evaluations != last_evaluations {
        Some("counts other evaluations than the stored rows".to_string())
    } else if !rows.is_empty() && state.best.as_ref().map(|b| b.fitness.to_bits()) != best_of_rows {
        Some("holds another best than the stored rows".to_string())
    } else {
        None
    }
}
