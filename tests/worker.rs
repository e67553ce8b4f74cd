//! A worker whose store's writer is often busy (another worker writing): its generations
//! wait, at most 2, while the trial computes on; they are written once each and in order,
//! and the job's rows are bit for bit those of a job whose writes never waited.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use async_trait::async_trait;
use evojump::problem::JobRequest;
use evojump::store::{
    CancelOutcome, Claim, GenerationRow, GenerationWrite, JobRow, JobStatus, NewJob, Store,
    StoreError, StoreStats, TrialRow, WriteOutcome,
};
use evojump::worker::{TrialEnd, Worker, WorkerConfig, WorkerStats};

/// A store whose writer is busy for two of every three tries; everything else is the
/// SQLite store underneath.
#[derive(Debug)]
struct OftenBusy {
    inner: Arc<dyn Store>,
    tries: AtomicU64,
    waits: AtomicU64,
}

#[async_trait]
impl Store for OftenBusy {
    async fn ping(&self) -> Result<(), StoreError> {
        self.inner.ping().await
    }
    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError> {
        self.inner.create_job(job).await
    }
    async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        self.inner.job(id).await
    }
    async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        offset: u64,
    ) -> Result<(Vec<JobRow>, u64), StoreError> {
        self.inner.list_jobs(status, limit, offset).await
    }
    async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError> {
        self.inner.trials(job_id).await
    }
    async fn generations(
        &self,
        job_id: i64,
        trial: Option<u32>,
        after: Option<u32>,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        self.inner.generations(job_id, trial, after).await
    }
    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError> {
        self.inner.cancel_job(id).await
    }
    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError> {
        self.inner.fail_job(id, error).await
    }
    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        self.inner.claim_trial(owner, lease).await
    }
    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError> {
        self.inner.heartbeat(claim, lease).await
    }
    async fn checkpoint(
        &self,
        job_id: i64,
        trial: u32,
    ) -> Result<Option<(u32, String)>, StoreError> {
        self.inner.checkpoint(job_id, trial).await
    }
    async fn write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.inner.write_generation(claim, write, lease).await
    }
    fn writes_inline(&self) -> bool {
        true
    }
    fn write_generation_blocking(
        &self,
        runtime: &tokio::runtime::Handle,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        self.waits.fetch_add(1, Ordering::Relaxed);
        self.inner
            .write_generation_blocking(runtime, claim, write, lease)
    }
    fn try_write_generation_blocking(
        &self,
        runtime: &tokio::runtime::Handle,
        claim: &Claim,
        write: &GenerationWrite,
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError> {
        if self.tries.fetch_add(1, Ordering::Relaxed) % 3 != 2 {
            return Ok(None);
        }
        self.inner
            .try_write_generation_blocking(runtime, claim, write, lease)
    }
    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError> {
        self.inner.complete_trial(claim).await
    }
    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError> {
        self.inner.release_trial(claim).await
    }
    async fn stats(&self) -> Result<StoreStats, StoreError> {
        self.inner.stats().await
    }
}

async fn run_job(store: Arc<dyn Store>) -> (Vec<GenerationRow>, Vec<TrialRow>, u64) {
    let request: JobRequest = serde_json::from_str(
        r#"{"preset": "profile1", "trials": 2, "seed": 11, "ga": {"generations": 15, "population": 24}}"#,
    )
    .expect("request");
    let spec = request.validate(0).expect("validates");
    let job = store
        .create_job(&NewJob {
            name: spec.name.clone(),
            summary: spec.summary(),
            spec_json: serde_json::to_string(&spec.to_request()).expect("spec"),
            seed: spec.seed,
            trials: spec.trials,
            generations: spec.optimiser.generations(),
            population: spec.optimiser.population(),
        })
        .await
        .expect("job");
    let config = WorkerConfig::new(0, Duration::from_secs(30));
    let (owner, lease) = (config.owner.clone(), config.lease);
    let stats = Arc::new(WorkerStats::default());
    let mut worker = Worker::new(store.clone(), config, stats.clone());
    let (_shutdown, shutdown) = tokio::sync::watch::channel(false);
    while let Some(claim) = store.claim_trial(&owner, lease).await.expect("claim") {
        let end = worker.run_claim(&claim, &shutdown).await.expect("trial");
        assert_eq!(end, TrialEnd::Completed);
    }
    let rows = store.generations(job.id, None, None).await.expect("rows");
    let trials = store.trials(job.id).await.expect("trials");
    (rows, trials, stats.generations.load(Ordering::Relaxed))
}

fn sqlite(dir: &tempfile::TempDir, name: &str) -> String {
    format!("sqlite://{}", dir.path().join(name).display())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn generations_that_find_the_writer_busy_wait_and_change_no_bit() {
    let dir = tempfile::tempdir().expect("temp dir");
    let plain = evojump::store::open(&sqlite(&dir, "plain.db"))
        .await
        .expect("open");
    let busy = Arc::new(OftenBusy {
        inner: evojump::store::open(&sqlite(&dir, "busy.db"))
            .await
            .expect("open"),
        tries: AtomicU64::new(0),
        waits: AtomicU64::new(0),
    });
    let (expected, expected_trials, _) = run_job(plain).await;
    let (rows, trials, written) = run_job(busy.clone()).await;

    assert_eq!(expected.len(), 2 * 15);
    assert_eq!(written, 2 * 15, "every generation counted once");
    let key = |row: &GenerationRow| {
        let r = &row.record;
        (
            row.trial,
            r.generation,
            r.best_fitness.to_bits(),
            r.mean_fitness.to_bits(),
            r.worst_fitness.to_bits(),
            r.diversity.to_bits(),
            r.evaluations,
            r.best_genome
                .iter()
                .map(|g| g.to_bits())
                .collect::<Vec<_>>(),
        )
    };
    assert_eq!(
        rows.iter().map(key).collect::<Vec<_>>(),
        expected.iter().map(key).collect::<Vec<_>>(),
        "rows written after waiting must be those of a run that never waited"
    );
    let best = |t: &TrialRow| {
        let genome: Option<Vec<u64>> = t
            .best_genome
            .as_ref()
            .map(|g| g.iter().map(|x| x.to_bits()).collect());
        (
            t.trial,
            t.best_fitness.map(f64::to_bits),
            genome,
            t.evaluations,
        )
    };
    assert_eq!(
        trials.iter().map(best).collect::<Vec<_>>(),
        expected_trials.iter().map(best).collect::<Vec<_>>()
    );
    // Two busy tries in every three: of every four generations, one is written at its
    // first try, three wait until the backlog is full and then for the writer.
    let (tries, waits) = (
        busy.tries.load(Ordering::Relaxed),
        busy.waits.load(Ordering::Relaxed),
    );
    assert!(tries >= 15 && waits >= 15, "{tries} tries, {waits} waits");
}
