//! The storage interface: [`Store`], which every backend implements (and the
//! fault-injecting wrapper forwards), and [`InlineWriter`], a store's synchronous
//! generation writes. The guarantees a backend must give are in the module docs of
//! [`crate::store`]; the helpers at the end say what a group of generation writes means
//! (consecutive generations, the newest best and front), the same for every backend.

use std::time::Duration;

use async_trait::async_trait;

use super::{
    CancelOutcome, Claim, FrontPoint, GenerationRow, GenerationWrite, JobRow, JobStatus, NewJob,
    Series, StoreError, StoreStats, StoredCheckpoint, TrialFailure, TrialRow, TrialTotals,
    WriteOutcome,
};

/// The storage interface every backend implements (see the module docs for its guarantees).
#[async_trait]
pub trait Store: Send + Sync + std::fmt::Debug {
    /// Check the database answers.
    async fn ping(&self) -> Result<(), StoreError>;
    /// Insert a job and its pending trials.
    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError>;
    /// A job by id.
    async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError>;
    /// Jobs, newest first, optionally by status; returns the page and the total count.
    async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        offset: u64,
    ) -> Result<(Vec<JobRow>, u64), StoreError>;
    /// Every trial of a job, by index.
    async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError>;
    /// Generation rows of a job, by trial and generation; optionally one trial only and
    /// only generations after `after`.
    async fn generations(
        &self,
        job_id: i64,
        trial: Option<u32>,
        after: Option<u32>,
    ) -> Result<Vec<GenerationRow>, StoreError>;
    /// At most `limit` generation rows of a job after `after` = (trial, generation), by
    /// trial and generation: one page of a download, read by key, never by offset. The
    /// default reads every row (backends override it).
    async fn generations_page(
        &self,
        job_id: i64,
        after: Option<(u32, u32)>,
        limit: u32,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let rows = self.generations(job_id, None, None).await?;
        Ok(rows
            .into_iter()
            .filter(|row| after.is_none_or(|after| (row.trial, row.record.generation) > after))
            .take(limit as usize)
            .collect())
    }
    /// Cancel a queued or running job and its unfinished trials.
    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError>;
    /// Mark a job failed (its unfinished trials are cancelled).
    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError>;
    /// Lease the next runnable trial (pending, or running with an expired lease) of a
    /// queued or running job, oldest job first.
    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError>;
    /// Extend a lease; false when it was lost.
    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError>;
    /// The latest checkpoint of a trial.
    async fn checkpoint(
        &self,
        job_id: i64,
        trial: u32,
    ) -> Result<Option<StoredCheckpoint>, StoreError>;
    /// Write a group of consecutive generations in one fenced transaction (group commit):
    /// every row and recorded evaluation, the trial's best and evaluation count after the
    /// last, and the last one's checkpoint. The first must be the trial's next generation
    /// (its `generations_done`); a refusal or an error writes none of the group. Generations
    /// that are not consecutive are an error ([`group_span`]).
    async fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError>;
    /// Write one generation (row, checkpoint, best, evaluations), fenced: a group of one.
    async fn write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.write_generations(claim, std::slice::from_ref(write), lease)
            .await
    }
    /// The store's synchronous write path, when it has one worth using from a worker's
    /// simulation thread (an embedded database, where a write is a little CPU work on this
    /// host and handing it to another thread costs more than it saves). None (the default):
    /// a database server, where a write is mostly waiting for round trips, and a worker
    /// pipelines [`Store::write_generation`] instead.
    fn inline_writer(&self) -> Option<std::sync::Arc<dyn InlineWriter>> {
        None
    }
    /// Mark a fully written trial done; fenced. When no trial of the job is pending or
    /// running any more, the job ends: `done`, or `failed` if a trial failed.
    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError>;
    /// Give a lease back (the trial becomes pending, its checkpoint stays); fenced.
    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError>;
    /// Give a lease back but keep the trial from being claimed for `delay` (it stays
    /// `running` with no owner and a lease that expires then); fenced. For a trial this
    /// binary must leave alone (a checkpoint from a newer binary).
    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError>;
    /// Record that this claim ended in an error fatal for the trial: count it and keep
    /// `reason`; the trial becomes pending again, or `failed` once it has `max_failures`
    /// such ends, and then its job ends as [`Store::complete_trial`] says. Fenced.
    async fn fail_trial(
        &self,
        claim: &Claim,
        reason: &str,
        max_failures: u32,
    ) -> Result<TrialFailure, StoreError>;
    /// Counts for metrics.
    async fn stats(&self) -> Result<StoreStats, StoreError>;
    /// The trial totals of each of `job_ids` that has trials, in one query (the default
    /// reads each job's trials: backends override it).
    async fn trial_totals(&self, job_ids: &[i64]) -> Result<Vec<(i64, TrialTotals)>, StoreError> {
        let mut totals = Vec::with_capacity(job_ids.len());
        for &id in job_ids {
            let trials = self.trials(id).await?;
            if !trials.is_empty() {
                totals.push((id, TrialTotals::of(&trials)));
            }
        }
        Ok(totals)
    }
    /// (trial, generation, evaluations so far, value) of a job's generations that are
    /// multiples of `every` or equal to `last`, by generation then trial, the value the best
    /// fitness or the hypervolume ([`Series`]; generations without one are left out): a
    /// convergence curve without reading every generation row (the default does read them:
    /// backends override it).
    async fn series(
        &self,
        job_id: i64,
        series: Series,
        every: u32,
        last: u32,
    ) -> Result<Vec<(u32, u32, u64, f64)>, StoreError> {
        let mut points: Vec<(u32, u32, u64, f64)> = self
            .generations(job_id, None, None)
            .await?
            .iter()
            .filter_map(|row| {
                let r = &row.record;
                let value = match series {
                    Series::BestFitness => Some(r.best_fitness),
                    Series::Hypervolume => r.hypervolume,
                };
                Some((row.trial, r.generation, r.evaluations, value?))
            })
            .filter(|(_, k, _, _)| k.is_multiple_of(every.max(1)) || *k == last)
            .collect();
        points.sort_by_key(|(trial, k, _, _)| (*k, *trial));
        Ok(points)
    }
    /// Every trial's stored non-dominated set (a two-objective job), by trial then cost.
    async fn front_points(&self, job_id: i64) -> Result<Vec<(u32, FrontPoint)>, StoreError>;
}

/// A store's synchronous generation writes ([`Store::inline_writer`]), for a worker's
/// simulation thread; never call them from async code. Same guarantees as
/// [`Store::write_generation`].
pub trait InlineWriter: Send + Sync + std::fmt::Debug {
    /// Write a group of consecutive generations ([`Store::write_generations`]), waiting for
    /// the store's writer.
    fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError>;
    /// The same unless the store's writer is busy with another write: then `None`, nothing
    /// is written, and the caller may compute on and try again.
    fn try_write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError>;
    /// [`InlineWriter::write_generations`] of one generation.
    fn write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.write_generations(claim, std::slice::from_ref(write), lease)
    }
    /// [`InlineWriter::try_write_generations`] of one generation.
    fn try_write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError> {
        self.try_write_generations(claim, std::slice::from_ref(write), lease)
    }
}

/// The first and last generation of a group of writes, which must be consecutive (a
/// writer's bug otherwise: refused before anything is written); `None` for no writes.
pub fn group_span(writes: &[GenerationWrite]) -> Result<Option<(u32, u32)>, StoreError> {
    let (Some(first), Some(last)) = (writes.first(), writes.last()) else {
        return Ok(None);
    };
    let first = first.record.generation;
    let consecutive = writes
        .iter()
        .zip(first..)
        .all(|(write, expected)| write.record.generation == expected);
    if !consecutive {
        return Err(StoreError::Corrupt(format!(
            "a group of generation writes must be consecutive, got {:?}",
            writes
                .iter()
                .map(|w| w.record.generation)
                .collect::<Vec<_>>()
        )));
    }
    Ok(Some((first, last.record.generation)))
}

/// The trial's best after a group: the newest any of its writes carries (each carries the
/// best so far), as writing them one by one would leave it.
pub(crate) fn group_best(writes: &[GenerationWrite]) -> Option<&(f64, Vec<f64>, u32)> {
    writes.iter().rev().find_map(|write| write.best.as_ref())
}

/// The trial's non-dominated set after a group: the newest any of its writes carries (a
/// write carries one only when its generation changed it).
pub(crate) fn group_front(writes: &[GenerationWrite]) -> Option<&[FrontPoint]> {
    writes.iter().rev().find_map(|write| write.front.as_deref())
}
