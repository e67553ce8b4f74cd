//! Caches of immutable things — validated specs, simulated bests, simulated answers by
//! request — and the `/best` reads shared by concurrent requests.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use tokio::sync::Notify;

use super::error::ApiError;
use super::views::{BestGenome, BestView};
use crate::problem::{JobRequest, JobSpec};
use crate::store::JobRow;

/// The `/best` reads of one job.
#[derive(Debug, Default)]
struct BestReads {
    /// Reads started so far; the one in flight, if any, is number `started`.
    started: u64,
    /// A read is in flight.
    reading: bool,
    /// The latest successful read: its number and response.
    latest: Option<(u64, BestView)>,
}

/// (job, trial, generation that found the best).
pub(in crate::api) type BestKey = (i64, u32, u32);

/// Most cached best genomes before the cache starts over.
const BEST_CACHE_LIMIT: usize = 10_000;

/// Response bodies by key, up to a total size; full, it starts over (entries are cheap to
/// recompute, and starting over bounds memory without bookkeeping).
#[derive(Debug)]
pub(crate) struct ByteCache {
    entries: Mutex<(HashMap<String, axum::body::Bytes>, usize)>,
    budget: usize,
}

impl ByteCache {
    pub(in crate::api) fn new(budget: usize) -> ByteCache {
        ByteCache {
            entries: Mutex::new((HashMap::new(), 0)),
            budget,
        }
    }

    pub(crate) fn get(&self, key: &str) -> Option<axum::body::Bytes> {
        let entries = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        entries.0.get(key).cloned()
    }

    pub(crate) fn put(&self, key: String, body: axum::body::Bytes) {
        if body.len() > self.budget / 4 {
            return;
        }
        let mut entries = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        if entries.1 + body.len() > self.budget {
            entries.0.clear();
            entries.1 = 0;
        }
        entries.1 += body.len();
        if let Some(old) = entries.0.insert(key, body) {
            entries.1 -= old.len();
        }
    }
}

/// Bytes of simulated answers kept.
pub(in crate::api) const JUMP_CACHE_BYTES: usize = 32 * 1024 * 1024;

/// Validated specs by job id: jobs are immutable, so each is parsed once.
#[derive(Debug, Default)]
pub(crate) struct SpecCache(Mutex<HashMap<i64, Arc<JobSpec>>>);

impl SpecCache {
    /// The validated spec of a stored job.
    pub(crate) fn spec(&self, job: &JobRow) -> Result<Arc<JobSpec>, ApiError> {
        let mut cache = self
            .0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(spec) = cache.get(&job.id) {
            return Ok(spec.clone());
        }
        let request: JobRequest = serde_json::from_str(&job.spec_json).map_err(|e| {
            ApiError::Internal(format!("stored spec of job {} does not parse: {e}", job.id))
        })?;
        let spec = Arc::new(request.validate(job.seed).map_err(|e| {
            ApiError::Internal(format!(
                "stored spec of job {} does not validate: {e}",
                job.id
            ))
        })?);
        cache.insert(job.id, spec.clone());
        Ok(spec)
    }
}

/// Simulated best genomes by (job, trial, generation found): immutable too.
#[derive(Debug, Default)]
pub(crate) struct BestCache(Mutex<HashMap<BestKey, BestGenome>>);

impl BestCache {
    pub(crate) fn get(&self, key: BestKey) -> Option<BestGenome> {
        let cache = self
            .0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        cache.get(&key).cloned()
    }

    pub(crate) fn put(&self, key: BestKey, best: BestGenome) {
        let mut cache = self
            .0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if cache.len() >= BEST_CACHE_LIMIT {
            cache.clear();
        }
        cache.insert(key, best);
    }
}

/// Reads of `GET /jobs/{id}/best` by job, shared by concurrent requests.
#[derive(Debug, Default)]
pub(crate) struct SharedReads {
    reads: Mutex<HashMap<i64, BestReads>>,
    /// Wakes requests waiting for a read.
    done: Notify,
}

impl SharedReads {
    /// Job `id`'s `/best` response, from a read of the database that started after this call
    /// did — so it is never older than the request — but shared: requests that arrive while a
    /// read is in flight wait for the next one and all take its result, so 50 pollers cost
    /// one read at a time, not 50. An ended job's response is kept: it never changes.
    pub(crate) async fn view<F, Fut>(&self, id: i64, read: F) -> Result<BestView, ApiError>
    where
        F: Fn() -> Fut,
        Fut: std::future::Future<Output = Result<BestView, ApiError>>,
    {
        let mut needed = None;
        loop {
            let notified = self.done.notified();
            tokio::pin!(notified);
            let number = {
                let mut reads = self.reads.lock().unwrap_or_else(|p| p.into_inner());
                if reads.len() >= BEST_CACHE_LIMIT && !reads.contains_key(&id) {
                    reads.retain(|_, r| r.reading);
                }
                let job = reads.entry(id).or_default();
                // The first read to start after this call.
                let needed = *needed.get_or_insert(job.started + 1);
                if let Some((number, view)) = &job.latest
                    && (*number >= needed || view.status.is_finished())
                {
                    return Ok(view.clone());
                }
                if job.reading {
                    // Register before unlocking, so the end of the read cannot be missed.
                    notified.as_mut().enable();
                    None
                } else {
                    job.reading = true;
                    job.started += 1;
                    Some(job.started)
                }
            };
            let Some(number) = number else {
                notified.await;
                continue;
            };
            // This request reads; the guard hands the turn on even if it is dropped midway.
            let mut turn = ReadTurn {
                reads: self,
                id,
                number,
                view: None,
            };
            let result = read().await;
            if let Ok(view) = &result {
                turn.view = Some(view.clone());
            }
            drop(turn);
            return result;
        }
    }
}

/// The turn of the request reading a job's `/best`: when it ends (done, failed or dropped),
/// it records the result, if any, and wakes the waiting requests.
struct ReadTurn<'a> {
    reads: &'a SharedReads,
    id: i64,
    number: u64,
    view: Option<BestView>,
}

impl Drop for ReadTurn<'_> {
    fn drop(&mut self) {
        {
            let mut reads = self.reads.reads.lock().unwrap_or_else(|p| p.into_inner());
            let job = reads.entry(self.id).or_default();
            job.reading = false;
            if let Some(view) = self.view.take() {
                job.latest = Some((self.number, view));
            }
        }
        self.reads.done.notify_waiters();
    }
}
