//! A fault-injecting [`Store`]: any store underneath, with failures switched on and off
//! from outside — the failure policy's tests drive workers through it, and so can a fault
//! drill. Every operation first asks the shared [`Faults`]; without faults it forwards.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use async_trait::async_trait;

use super::{
    CancelOutcome, Claim, Fault, GenerationRow, GenerationWrite, InlineWriter, JobRow, JobStatus,
    NewJob, Store, StoreError, StoreStats, StoredCheckpoint, TrialFailure, TrialRow, WriteOutcome,
};

/// The faults a [`FaultyStore`] injects, shared with whoever switches them.
#[derive(Debug, Default)]
pub struct Faults {
    /// Every operation fails as an unreachable database (a stopped server).
    pub unreachable: AtomicBool,
    /// The next this-many generation writes fail with [`Faults::write_fault`].
    pub failing_writes: AtomicU32,
    /// The kind of failure of those writes (default busy).
    pub write_fault: Mutex<Option<Fault>>,
    /// Writing one of these (trial, generation) panics, every time.
    pub panic_at: Mutex<Vec<(u32, u32)>>,
    /// After this many generation writes tried, the store turns unreachable.
    pub unreachable_after_writes: Mutex<Option<u64>>,
    /// The inline writer's `try_write_generation` finds the writer busy two tries in three
    /// (as when other workers write often).
    pub busy_tries: AtomicBool,
    /// Tries turned away as busy.
    pub busy_turned_away: AtomicU64,
    busy_tries_seen: AtomicU64,
    /// Hide the inner store's inline writer, so workers pipeline their writes as on a
    /// database server.
    pub pipelined: AtomicBool,
    /// Generation writes tried (with or without a fault).
    pub writes_tried: AtomicU64,
    /// Operations refused with an injected fault.
    pub injected: AtomicU64,
}

/// An error of the given kind, as a real backend would return it.
pub fn error_of(fault: Fault) -> StoreError {
    let sqlite = |code| {
        StoreError::Sqlite(rusqlite::Error::SqliteFailure(
            rusqlite::ffi::Error::new(code),
            Some("injected fault".to_string()),
        ))
    };
    match fault {
        Fault::Busy => sqlite(5),
        Fault::Full => sqlite(13),
        Fault::Unreachable => StoreError::Database(sqlx::Error::PoolTimedOut),
        Fault::Other => StoreError::Corrupt("injected fault".to_string()),
    }
}

impl Faults {
    /// Fail the next `count` generation writes with `fault`.
    pub fn fail_writes(&self, count: u32, fault: Fault) {
        if let Ok(mut kind) = self.write_fault.lock() {
            *kind = Some(fault);
        }
        self.failing_writes.store(count, Ordering::SeqCst);
    }

    fn check(&self) -> Result<(), StoreError> {
        if self.unreachable.load(Ordering::SeqCst) {
            self.injected.fetch_add(1, Ordering::Relaxed);
            return Err(error_of(Fault::Unreachable));
        }
        Ok(())
    }

    fn check_write(&self, claim: &Claim, writes: &[GenerationWrite]) -> Result<(), StoreError> {
        let tried = self.writes_tried.fetch_add(1, Ordering::Relaxed) + 1;
        let turn_unreachable = self
            .unreachable_after_writes
            .lock()
            .map(|after| after.is_some_and(|after| tried > after))
            .unwrap_or(false);
        if turn_unreachable {
            self.unreachable.store(true, Ordering::SeqCst);
        }
        self.check()?;
        let panic_here = self
            .panic_at
            .lock()
            .map(|at| {
                writes
                    .iter()
                    .find(|write| at.contains(&(claim.trial, write.record.generation)))
                    .map(|write| write.record.generation)
            })
            .unwrap_or(None);
        if let Some(generation) = panic_here {
            panic!(
                "injected panic at trial {} generation {generation}",
                claim.trial
            );
        }
        let failing = self
            .failing_writes
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1))
            .is_ok();
        if failing {
            self.injected.fetch_add(1, Ordering::Relaxed);
            let fault = self
                .write_fault
                .lock()
                .ok()
                .and_then(|kind| *kind)
                .unwrap_or(Fault::Busy);
            return Err(error_of(fault));
        }
        Ok(())
    }
}

/// A store with injected faults (see the module docs).
#[derive(Debug)]
pub struct FaultyStore {
    inner: Arc<dyn Store>,
    faults: Arc<Faults>,
}

impl FaultyStore {
    /// `inner` with the faults `faults` says.
    pub fn new(inner: Arc<dyn Store>, faults: Arc<Faults>) -> FaultyStore {
        FaultyStore { inner, faults }
    }
}

#[derive(Debug)]
struct FaultyInline {
    inner: Arc<dyn InlineWriter>,
    faults: Arc<Faults>,
}

impl InlineWriter for FaultyInline {
    fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.faults.check_write(claim, writes)?;
        self.inner.write_generations(claim, writes, lease)
    }

    fn try_write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError> {
        if self.faults.busy_tries.load(Ordering::SeqCst) {
            let tries = self.faults.busy_tries_seen.fetch_add(1, Ordering::Relaxed);
            if tries % 3 != 2 {
                self.faults.busy_turned_away.fetch_add(1, Ordering::Relaxed);
                return Ok(None);
            }
        }
        self.faults.check_write(claim, writes)?;
        self.inner.try_write_generations(claim, writes, lease)
    }
}

#[async_trait]
impl Store for FaultyStore {
    async fn ping(&self) -> Result<(), StoreError> {
        self.faults.check()?;
        self.inner.ping().await
    }
    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError> {
        self.faults.check()?;
        self.inner.create_job(job).await
    }
    async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        self.faults.check()?;
        self.inner.job(id).await
    }
    async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        offset: u64,
    ) -> Result<(Vec<JobRow>, u64), StoreError> {
        self.faults.check()?;
        self.inner.list_jobs(status, limit, offset).await
    }
    async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError> {
        self.faults.check()?;
        self.inner.trials(job_id).await
    }
    async fn front_points(
        &self,
        job_id: i64,
    ) -> Result<Vec<(u32, crate::ga::FrontPoint)>, StoreError> {
        self.faults.check()?;
        self.inner.front_points(job_id).await
    }
    async fn generations(
        &self,
        job_id: i64,
        trial: Option<u32>,
        after: Option<u32>,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        self.faults.check()?;
        self.inner.generations(job_id, trial, after).await
    }
    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError> {
        self.faults.check()?;
        self.inner.cancel_job(id).await
    }
    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError> {
        self.faults.check()?;
        self.inner.fail_job(id, error).await
    }
    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        self.faults.check()?;
        self.inner.claim_trial(owner, lease).await
    }
    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError> {
        self.faults.check()?;
        self.inner.heartbeat(claim, lease).await
    }
    async fn checkpoint(
        &self,
        job_id: i64,
        trial: u32,
    ) -> Result<Option<StoredCheckpoint>, StoreError> {
        self.faults.check()?;
        self.inner.checkpoint(job_id, trial).await
    }
    async fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.faults.check_write(claim, writes)?;
        self.inner.write_generations(claim, writes, lease).await
    }
    fn inline_writer(&self) -> Option<Arc<dyn InlineWriter>> {
        if self.faults.pipelined.load(Ordering::SeqCst) {
            return None;
        }
        let inner = self.inner.inline_writer()?;
        Some(Arc::new(FaultyInline {
            inner,
            faults: self.faults.clone(),
        }))
    }
    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError> {
        self.faults.check()?;
        self.inner.complete_trial(claim).await
    }
    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError> {
        self.faults.check()?;
        self.inner.release_trial(claim).await
    }
    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError> {
        self.faults.check()?;
        self.inner.defer_trial(claim, delay).await
    }
    async fn fail_trial(
        &self,
        claim: &Claim,
        reason: &str,
        max_failures: u32,
    ) -> Result<TrialFailure, StoreError> {
        self.faults.check()?;
        self.inner.fail_trial(claim, reason, max_failures).await
    }
    async fn stats(&self) -> Result<StoreStats, StoreError> {
        self.faults.check()?;
        self.inner.stats().await
    }
}
