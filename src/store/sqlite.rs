//! The SQLite backend: one file in WAL mode, busy timeout, foreign keys on; write
//! transactions start with `BEGIN IMMEDIATE` so concurrent writers queue on the busy timeout
//! instead of failing on a lock upgrade. Several worker processes can share one file.
//!
//! Two drivers on the one file, each where it serves: the sqlx pool for reads, migrations,
//! the API's writes, heartbeats and releases (async), and one synchronous rusqlite
//! connection, the *writer* (`writer.rs`), for the workers' frequent writes — a group of
//! generations, claims, a trial's completion or failure. A worker's simulation thread
//! writes its generations itself ([`Store::inline_writer`]): through sqlx the same write
//! went to the connection's own thread and streamed a result back per statement, each one a
//! thread wake-up. Both drivers link the same SQLite (one `libsqlite3-sys`). The WAL is
//! checkpointed in the background (`wal.rs`). The reads are the shared ones
//! (`store::sql`); statements' "now" is this process's clock, bound as a value.

mod wal;
mod writer;

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use async_trait::async_trait;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Sqlite, SqlitePool};

use super::sql::{self, Clock, Reads, lease_ms};
use super::{
    CancelOutcome, Claim, GenerationWrite, InlineWriter, JobRow, NewJob, Store, StoreError,
    TrialFailure, TrialTotals, WriteOutcome, now_ms,
};
pub use wal::WAL_RESTART_WAIT;
use writer::{
    BUSY_TIMEOUT, claim_trial_on, complete_trial_on, fail_trial_on, on_writer, open_writer,
    write_generations_on,
};

/// The embedded SQLite store.
#[derive(Debug, Clone)]
pub struct SqliteStore {
    pool: SqlitePool,
    /// SQLite has one writer at a time. Writers of this process queue here, in order,
    /// instead of in SQLite's busy handler, which sleeps with back-off (milliseconds each
    /// time) and left the in-process workers idle. Other processes still meet the busy
    /// timeout. The lock holds the writer connection (see the module docs): always the same
    /// one, so its page cache stays warm (a pooled connection's is reset whenever another
    /// connection has written). Writes through the pool hold the lock as a token.
    write_lock: Arc<tokio::sync::Mutex<rusqlite::Connection>>,
}

impl SqliteStore {
    /// Open (creating if missing) the database at `url` and run the migrations.
    pub async fn open(url: &str) -> Result<SqliteStore, StoreError> {
        let options = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(BUSY_TIMEOUT)
            .foreign_keys(true)
            // No checkpoint inside a writer's commit (it would copy and sync the WAL's pages
            // in the middle of a worker's write); a background task checkpoints (`wal.rs`).
            .pragma("wal_autocheckpoint", "0");
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(options.clone())
            .await?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await?;
        let writer = open_writer(url, &options)?;
        let write_lock = Arc::new(tokio::sync::Mutex::new(writer));
        tokio::spawn(wal::checkpoint_wal(pool.clone(), Arc::clone(&write_lock)));
        Ok(SqliteStore { pool, write_lock })
    }

    /// Cap the database file at `pages` pages for the workers' writes (the writer
    /// connection), or lift the cap (`None`): past it a write fails as on a full disk
    /// (SQLITE_FULL). For fault drills and tests: SQLite's `max_page_count`, which lasts
    /// as long as the connection.
    pub async fn limit_pages(&self, pages: Option<u64>) -> Result<u64, StoreError> {
        on_writer(&self.write_lock, move |writer| {
            // SQLite never sets the cap below the file's current size.
            let pages = pages.unwrap_or(4_294_967_294).min(i64::MAX as u64) as i64;
            Ok(
                writer.query_row(&format!("PRAGMA max_page_count = {pages}"), [], |row| {
                    row.get::<_, i64>(0)
                })? as u64,
            )
        })
        .await
    }

    /// Pages in the database file now.
    pub async fn page_count(&self) -> Result<u64, StoreError> {
        on_writer(&self.write_lock, |writer| {
            Ok(writer.query_row("PRAGMA page_count", [], |row| row.get::<_, i64>(0))? as u64)
        })
        .await
    }
}

type Shared<'p> = Reads<'p, Sqlite>;

#[async_trait]
impl Store for SqliteStore {
    sql::shared_reads!();

    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError> {
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let row = sqlx::query(&format!(
            "INSERT INTO jobs (name, summary, spec, seed, trials, generations, population, \
             created_at) VALUES ($1, $2, $3, $4, $5, $6, $7, $8) RETURNING {}",
            sql::JOB_COLUMNS
        ))
        .bind(&job.name)
        .bind(&job.summary)
        .bind(&job.spec_json)
        .bind(job.seed as i64)
        .bind(i64::from(job.trials))
        .bind(i64::from(job.generations))
        .bind(i64::from(job.population))
        .bind(now_ms())
        .fetch_one(&mut *tx)
        .await?;
        let created = Shared::job_from(&row)?;
        // One statement for all trials: a recursive counter 0..trials.
        sqlx::query(
            "WITH RECURSIVE n(i) AS (SELECT 0 UNION ALL SELECT i + 1 FROM n WHERE i + 1 < $2) \
             INSERT INTO trials (job_id, trial) SELECT $1, i FROM n",
        )
        .bind(created.id)
        .bind(i64::from(job.trials))
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(created)
    }

    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError> {
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let outcome = Shared::cancel_job(&mut tx, Clock::Bound(now_ms()), id, "").await?;
        if outcome == CancelOutcome::Cancelled {
            tx.commit().await?;
        }
        Ok(outcome)
    }

    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError> {
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        Shared::finish_job(&mut tx, Clock::Bound(now_ms()), id, "failed", Some(error)).await?;
        tx.commit().await?;
        Ok(())
    }

    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        let (owner, now) = (owner.to_string(), now_ms());
        on_writer(&self.write_lock, move |writer| {
            claim_trial_on(writer, owner, now + lease_ms(lease), now)
        })
        .await
    }

    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError> {
        let _writer = self.write_lock.lock().await;
        let lease = Reads(&self.pool)
            .set_lease(claim, Clock::Bound(now_ms()), lease_ms(lease), false)
            .await?;
        Ok(lease.rows_affected() == 1)
    }

    async fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        let (claim, writes, now) = (claim.clone(), writes.to_vec(), now_ms());
        on_writer(&self.write_lock, move |writer| {
            write_generations_on(writer, &claim, &writes, lease, now)
        })
        .await
    }

    fn inline_writer(&self) -> Option<Arc<dyn InlineWriter>> {
        Some(Arc::new(SqliteWriter {
            write_lock: Arc::clone(&self.write_lock),
        }))
    }

    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError> {
        let (claim, now) = (claim.clone(), now_ms());
        on_writer(&self.write_lock, move |writer| {
            complete_trial_on(writer, &claim, now)
        })
        .await
    }

    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError> {
        let _writer = self.write_lock.lock().await;
        Reads(&self.pool).release_trial(claim).await
    }

    async fn trial_totals(&self, job_ids: &[i64]) -> Result<Vec<(i64, TrialTotals)>, StoreError> {
        // The ids go in as one JSON array parameter, never as SQL text.
        let ids = serde_json::to_string(job_ids)
            .map_err(|e| StoreError::Corrupt(format!("job ids: {e}")))?;
        let rows = sqlx::query(&format!(
            "SELECT {} FROM trials WHERE job_id IN (SELECT value FROM json_each($1)) \
             GROUP BY job_id",
            sql::TRIAL_TOTALS_COLUMNS
        ))
        .bind(ids)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(Shared::totals_from).collect()
    }

    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError> {
        let _writer = self.write_lock.lock().await;
        Reads(&self.pool)
            .set_lease(claim, Clock::Bound(now_ms()), lease_ms(delay), true)
            .await?;
        Ok(())
    }

    async fn fail_trial(
        &self,
        claim: &Claim,
        reason: &str,
        max_failures: u32,
    ) -> Result<TrialFailure, StoreError> {
        let (claim, reason, now) = (claim.clone(), reason.to_string(), now_ms());
        on_writer(&self.write_lock, move |writer| {
            fail_trial_on(writer, &claim, &reason, max_failures, now)
        })
        .await
    }
}

/// The SQLite store's [`InlineWriter`]: generation writes on the writer connection from
/// the calling thread itself, with no hand-off to another thread.
#[derive(Debug)]
struct SqliteWriter {
    write_lock: Arc<tokio::sync::Mutex<rusqlite::Connection>>,
}

impl InlineWriter for SqliteWriter {
    fn write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        let now = now_ms();
        write_generations_on(
            &mut self.write_lock.blocking_lock(),
            claim,
            writes,
            lease,
            now,
        )
    }

    fn try_write_generations(
        &self,
        claim: &Claim,
        writes: &[GenerationWrite],
        lease: Duration,
    ) -> Result<Option<WriteOutcome>, StoreError> {
        let Ok(mut writer) = self.write_lock.try_lock() else {
            return Ok(None);
        };
        let now = now_ms();
        write_generations_on(&mut writer, claim, writes, lease, now).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::rows::sample_record;

    /// A worker whose write finds the writer busy is told so at once and writes nothing;
    /// once the writer is free, the same write goes through.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_busy_writer_turns_a_try_away_without_writing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let url = format!("sqlite://{}", dir.path().join("busy.db").display());
        let store = Arc::new(SqliteStore::open(&url).await.expect("open"));
        let job = store
            .create_job(&NewJob {
                name: "busy".into(),
                summary: "busy writer".into(),
                spec_json: "{}".into(),
                seed: 1,
                trials: 1,
                generations: 2,
                population: 2,
            })
            .await
            .expect("job");
        let claim = store
            .claim_trial("tester", Duration::from_secs(30))
            .await
            .expect("claim")
            .expect("a trial");
        let write = GenerationWrite {
            record: sample_record(0, 2),
            checkpoint_json: "{}".into(),
            checkpoint_format: 1,
            best: Some((1.0, vec![1.0], 0)),
            evaluations: None,
            front: None,
        };
        let writer = store.inline_writer().expect("SQLite writes inline");
        let busy = store.write_lock.lock().await;
        let (s, c, w) = (writer.clone(), claim.clone(), write.clone());
        let tried = tokio::task::spawn_blocking(move || {
            s.try_write_generation(&c, &w, Duration::from_secs(30))
        })
        .await
        .expect("task")
        .expect("try");
        assert_eq!(tried, None, "a busy writer must refuse the try");
        drop(busy);
        assert!(
            store
                .generations(job.id, None, None)
                .await
                .expect("rows")
                .is_empty()
        );
        let tried = tokio::task::spawn_blocking(move || {
            writer.try_write_generation(&claim, &write, Duration::from_secs(30))
        })
        .await
        .expect("task")
        .expect("try");
        assert_eq!(tried, Some(WriteOutcome::Written));
        assert_eq!(
            store
                .generations(job.id, None, None)
                .await
                .expect("rows")
                .len(),
            1
        );
    }
}
