//! The SQLite backend: one file in WAL mode, busy timeout, foreign keys on; write
//! transactions start with `BEGIN IMMEDIATE` so concurrent writers queue on the busy timeout
//! instead of failing on a lock upgrade. Several worker processes can share one file.

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use async_trait::async_trait;
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteRow, SqliteSynchronous,
};
use sqlx::{Connection, QueryBuilder, Row, SqliteConnection, SqlitePool};

use super::{
    CancelOutcome, Claim, GenerationRow, GenerationWrite, JobRow, JobStatus, NewJob, Store,
    StoreError, StoreStats, TrialRow, TrialStatus, WriteOutcome, genome_from, genome_json,
    mode_from, now_ms,
};
use crate::ga::GenerationRecord;

/// The embedded SQLite store.
#[derive(Debug, Clone)]
pub struct SqliteStore {
    pool: SqlitePool,
    /// SQLite has one writer at a time. Writers of this process queue here, in order,
    /// instead of in SQLite's busy handler, which sleeps with back-off (milliseconds each
    /// time) and left the in-process workers idle. Other processes still meet the busy
    /// timeout. The lock holds the connection that generation writes use: always the same
    /// one, so its page cache stays warm (a pooled connection's is reset whenever another
    /// connection has written).
    write_lock: Arc<tokio::sync::Mutex<SqliteConnection>>,
}

const JOB_COLUMNS: &str = "id, name, summary, spec, seed, trials, generations, population, \
                           status, error, created_at, started_at, finished_at";
const TRIAL_COLUMNS: &str = "job_id, trial, status, lease_owner, lease_expires_at, attempt, \
                             generations_done, evaluations, best_fitness, best_genome, \
                             best_generation, started_at, finished_at";

fn lease_ms(lease: Duration) -> i64 {
    lease.as_millis().min(i64::MAX as u128) as i64
}

super::row_decoders!(SqliteRow);

/// Copy the write-ahead log into the database file every 200 ms, off the writers' path.
/// PASSIVE never blocks readers or writers; it stops when the pool is closed.
async fn checkpoint_wal(pool: SqlitePool, write_lock: Arc<tokio::sync::Mutex<SqliteConnection>>) {
    let mut ticker = tokio::time::interval(Duration::from_millis(500));
    while !pool.is_closed() {
        ticker.tick().await;
        if let Err(error) = checkpoint_once(&pool, &write_lock).await {
            if pool.is_closed() {
                return;
            }
            tracing::warn!(%error, "WAL checkpoint failed");
        }
    }
}

/// WAL frames (4 KiB pages) past which the checkpointer truncates the WAL.
const WAL_TRUNCATE_FRAMES: i64 = 16_384;

/// One checkpoint: PASSIVE (never blocks anyone); and when the WAL has grown past
/// [`WAL_TRUNCATE_FRAMES`] — under a steady stream of writes a PASSIVE checkpoint never
/// catches up with the WAL's end, so SQLite never restarts it and the file grows without
/// bound — a TRUNCATE under this process's writer lock, which waits for readers and resets
/// the WAL to empty.
async fn checkpoint_once(
    pool: &SqlitePool,
    write_lock: &tokio::sync::Mutex<SqliteConnection>,
) -> Result<(), sqlx::Error> {
    let row = sqlx::query("PRAGMA wal_checkpoint(PASSIVE)")
        .fetch_one(pool)
        .await?;
    let frames: i64 = row.try_get(1)?;
    if frames > WAL_TRUNCATE_FRAMES {
        let mut writer = write_lock.lock().await;
        let started = std::time::Instant::now();
        sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
            .execute(&mut *writer)
            .await?;
        tracing::debug!(
            frames,
            micros = started.elapsed().as_micros() as u64,
            "WAL truncated"
        );
    }
    Ok(())
}

impl SqliteStore {
    /// Open (creating if missing) the database at `url` and run the migrations.
    pub async fn open(url: &str) -> Result<SqliteStore, StoreError> {
        let options = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true)
            // No checkpoint inside a writer's commit (each one copies and fsyncs up to 4 MB:
            // it gave generation writes a p99 of 10 ms); a background task checkpoints.
            .pragma("wal_autocheckpoint", "0");
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(options.clone())
            .await?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await?;
        let writer = SqliteConnection::connect_with(&options).await?;
        let write_lock = Arc::new(tokio::sync::Mutex::new(writer));
        tokio::spawn(checkpoint_wal(pool.clone(), Arc::clone(&write_lock)));
        Ok(SqliteStore { pool, write_lock })
    }

    /// End a queued or running job with `status` and cancel its unfinished trials, inside
    /// the caller's transaction.
    async fn finish_job(
        tx: &mut sqlx::SqliteConnection,
        id: i64,
        status: &str,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        let now = now_ms();
        sqlx::query(
            "UPDATE jobs SET status = ?2, error = COALESCE(?3, error), finished_at = ?4 \
             WHERE id = ?1 AND status IN ('queued', 'running')",
        )
        .bind(id)
        .bind(status)
        .bind(error)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        sqlx::query(
            "UPDATE trials SET status = 'cancelled', lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = ?2 WHERE job_id = ?1 AND status IN ('pending', 'running')",
        )
        .bind(id)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        Ok(())
    }

    /// Is this (job, trial, attempt) still leased and its job still running? Call inside a
    /// write transaction.
    async fn fence(
        tx: &mut sqlx::SqliteConnection,
        claim: &Claim,
    ) -> Result<WriteOutcome, StoreError> {
        let row = sqlx::query(
            "SELECT t.status AS trial_status, t.attempt, j.status AS job_status \
             FROM trials t JOIN jobs j ON j.id = t.job_id WHERE t.job_id = ?1 AND t.trial = ?2",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .fetch_optional(&mut *tx)
        .await?;
        let Some(row) = row else {
            return Ok(WriteOutcome::LeaseLost);
        };
        let job_status: String = row.try_get("job_status")?;
        if job_status == "cancelled" || job_status == "failed" {
            return Ok(WriteOutcome::Cancelled);
        }
        let trial_status: String = row.try_get("trial_status")?;
        let attempt: i64 = row.try_get("attempt")?;
        if trial_status != "running" || attempt != i64::from(claim.attempt) {
            return Ok(WriteOutcome::LeaseLost);
        }
        Ok(WriteOutcome::Written)
    }
}

/// One generation's whole write transaction as one statement batch: one round trip to the
/// connection's thread instead of six. The fence is in the `UPDATE`'s `WHERE` (lease attempt,
/// trial running, job not cancelled or failed, and only the next generation); the two inserts
/// run only when it matched (`changes() = 1` chains through them), and the batch's one row
/// says whether the last of them wrote (1) or the write was fenced off (0). (Not the
/// driver's rows-affected: SQLite's change counter carries over into BEGIN and COMMIT.)
///
/// Parameters: ?1 job, ?2 trial, ?3 generation, ?4 the checkpoint, ?5 attempt,
/// ?6 evaluations, ?7 lease expiry, ?8–?10 the trial's new best (or NULLs), ?11–?19 the
/// generation row, ?20 now. All statements share them by number. sqlx-sqlite treats an index
/// a statement skips as a positional parameter and stops binding once those run past the
/// argument count, so the order matters: the checkpoint insert comes last and uses ?1–?4
/// without a gap.
macro_rules! generation_statements {
    () => {
        "UPDATE trials SET generations_done = ?3 + 1, evaluations = ?6, lease_expires_at = ?7, \
          best_fitness = COALESCE(?8, best_fitness), best_genome = COALESCE(?9, best_genome), \
          best_generation = COALESCE(?10, best_generation) \
          WHERE job_id = ?1 AND trial = ?2 AND attempt = ?5 AND generations_done = ?3 \
          AND status = 'running' \
          AND (SELECT status FROM jobs WHERE id = ?1) NOT IN ('cancelled', 'failed'); \
        INSERT INTO generations (job_id, trial, generation, best_fitness, mean_fitness, \
          worst_fitness, diversity, mode, p_c, p_m, sigma, best_genome, evaluations, created_at) \
          SELECT ?1, ?2, ?3, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?6, ?20 \
          WHERE changes() = 1; \
        INSERT INTO checkpoints (job_id, trial, generation, state) \
          SELECT ?1, ?2, ?3 + 1, ?4 WHERE changes() = 1 \
          ON CONFLICT (job_id, trial) DO UPDATE SET generation = excluded.generation, \
          state = excluded.state; \
        SELECT changes();"
    };
}

/// The generation's transaction, committed: the usual case.
const GENERATION_BATCH: &str = concat!("BEGIN IMMEDIATE; ", generation_statements!(), " COMMIT;");

/// The same, left open for the evaluations the job records.
const GENERATION_OPEN: &str = concat!("BEGIN IMMEDIATE; ", generation_statements!());

impl SqliteStore {
    /// One generation's write on the writer connection (the caller holds its lock): one
    /// round trip ([`GENERATION_BATCH`]), or, when the job records evaluations, the same
    /// statements in an open transaction ([`GENERATION_OPEN`]), the evaluations, and COMMIT.
    async fn write_generation_on(
        conn: &mut SqliteConnection,
        claim: &Claim,
        write: &GenerationWrite<'_>,
        lease: Duration,
        now: i64,
    ) -> Result<WriteOutcome, StoreError> {
        let record = write.record;
        let sql = match write.evaluations {
            None => GENERATION_BATCH,
            Some(_) => GENERATION_OPEN,
        };
        let result = sqlx::query(sql)
            .bind(claim.job_id)
            .bind(i64::from(claim.trial))
            .bind(i64::from(record.generation))
            .bind(&write.checkpoint_json)
            .bind(i64::from(claim.attempt))
            .bind(record.evaluations as i64)
            .bind(now + lease_ms(lease))
            .bind(write.best.map(|b| b.0))
            .bind(write.best.map(|b| genome_json(b.1)))
            .bind(write.best.map(|b| i64::from(b.2)))
            .bind(record.best_fitness)
            .bind(record.mean_fitness)
            .bind(record.worst_fitness)
            .bind(record.diversity)
            .bind(record.mode.as_str())
            .bind(record.p_c)
            .bind(record.p_m)
            .bind(record.sigma)
            .bind(genome_json(&record.best_genome))
            .bind(now)
            // fetch_all, not fetch_one: every statement must run.
            .fetch_all(&mut *conn)
            .await
            .and_then(|rows| match rows.as_slice() {
                [row] => row.try_get::<i64, _>(0),
                _ => Ok(-1),
            });
        let result = match (result, write.evaluations) {
            (Ok(1), Some(evaluations)) => {
                match Self::insert_evaluations(conn, claim, record.generation, evaluations).await {
                    Ok(()) => sqlx::query("COMMIT").execute(&mut *conn).await.map(|_| 1),
                    Err(error) => Err(error),
                }
            }
            // Written nothing, or something unexpected: end the open transaction first.
            (Ok(other), Some(_)) => sqlx::query("ROLLBACK")
                .execute(&mut *conn)
                .await
                .map(|_| other),
            (result, _) => result,
        };
        match result {
            Ok(1) => Ok(WriteOutcome::Written),
            Ok(0) => {
                // Fenced off; nothing was written. Say why: a live lease whose
                // generation count moved on has been lost all the same.
                match Self::fence(conn, claim).await? {
                    WriteOutcome::Written => Ok(WriteOutcome::LeaseLost),
                    outcome => Ok(outcome),
                }
            }
            Ok(other) => Err(StoreError::Corrupt(format!(
                "a generation write reported {other} (expected 1 or 0)"
            ))),
            Err(error) => {
                // A statement failed inside the batch: undo whatever it began. (With no
                // transaction open, ROLLBACK fails harmlessly.)
                let _ = sqlx::query("ROLLBACK").execute(&mut *conn).await;
                Err(error.into())
            }
        }
    }

    /// The evaluated individuals of one generation, inside the caller's transaction.
    async fn insert_evaluations(
        conn: &mut SqliteConnection,
        claim: &Claim,
        generation: u32,
        evaluations: &[(Vec<f64>, f64)],
    ) -> Result<(), sqlx::Error> {
        // 6 binds per row; stay well under SQLite's bind limit.
        for (chunk_index, chunk) in evaluations.chunks(1000).enumerate() {
            let mut insert = QueryBuilder::new(
                "INSERT INTO evaluations (job_id, trial, generation, individual, genome, fitness) ",
            );
            insert.push_values(
                chunk.iter().enumerate(),
                |mut row, (i, (genome, fitness))| {
                    row.push_bind(claim.job_id)
                        .push_bind(i64::from(claim.trial))
                        .push_bind(i64::from(generation))
                        .push_bind((chunk_index * 1000 + i) as i64)
                        .push_bind(genome_json(genome))
                        .push_bind(*fitness);
                },
            );
            insert.build().execute(&mut *conn).await?;
        }
        Ok(())
    }
}

#[async_trait]
impl Store for SqliteStore {
    async fn ping(&self) -> Result<(), StoreError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError> {
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let row = sqlx::query(&format!(
            "INSERT INTO jobs (name, summary, spec, seed, trials, generations, population, \
             created_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) RETURNING {JOB_COLUMNS}"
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
        let created = job_from(&row)?;
        // One statement for all trials: a recursive counter 0..trials.
        sqlx::query(
            "WITH RECURSIVE n(i) AS (SELECT 0 UNION ALL SELECT i + 1 FROM n WHERE i + 1 < ?2) \
             INSERT INTO trials (job_id, trial) SELECT ?1, i FROM n",
        )
        .bind(created.id)
        .bind(i64::from(job.trials))
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(created)
    }

    async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        let row = sqlx::query(&format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?1"))
            .bind(id)
            .fetch_optional(&self.pool)
            .await?;
        row.as_ref().map(job_from).transpose()
    }

    async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        offset: u64,
    ) -> Result<(Vec<JobRow>, u64), StoreError> {
        let status = status.map(JobStatus::as_str);
        let rows = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE (?1 IS NULL OR status = ?1) \
             ORDER BY id DESC LIMIT ?2 OFFSET ?3"
        ))
        .bind(status)
        .bind(i64::from(limit))
        .bind(offset.min(i64::MAX as u64) as i64)
        .fetch_all(&self.pool)
        .await?;
        let total: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE (?1 IS NULL OR status = ?1)")
                .bind(status)
                .fetch_one(&self.pool)
                .await?;
        let jobs = rows.iter().map(job_from).collect::<Result<_, _>>()?;
        Ok((jobs, total as u64))
    }

    async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError> {
        let rows = sqlx::query(&format!(
            "SELECT {TRIAL_COLUMNS} FROM trials WHERE job_id = ?1 ORDER BY trial"
        ))
        .bind(job_id)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(trial_from).collect()
    }

    async fn generations(
        &self,
        job_id: i64,
        trial: Option<u32>,
        after: Option<u32>,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let rows = sqlx::query(
            "SELECT trial, generation, best_fitness, mean_fitness, worst_fitness, diversity, \
             mode, p_c, p_m, sigma, best_genome, evaluations, created_at FROM generations \
             WHERE job_id = ?1 AND (?2 IS NULL OR trial = ?2) AND (?3 IS NULL OR generation > ?3) \
             ORDER BY trial, generation",
        )
        .bind(job_id)
        .bind(trial.map(i64::from))
        .bind(after.map(i64::from))
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(generation_from).collect()
    }

    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError> {
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let status: Option<String> = sqlx::query_scalar("SELECT status FROM jobs WHERE id = ?1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(status) = status else {
            return Ok(CancelOutcome::NotFound);
        };
        let status = JobStatus::parse(&status)
            .ok_or_else(|| StoreError::Corrupt(format!("job status {status:?}")))?;
        if status.is_finished() {
            return Ok(CancelOutcome::AlreadyFinished(status));
        }
        Self::finish_job(&mut tx, id, "cancelled", None).await?;
        tx.commit().await?;
        Ok(CancelOutcome::Cancelled)
    }

    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError> {
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        Self::finish_job(&mut tx, id, "failed", Some(error)).await?;
        tx.commit().await?;
        Ok(())
    }

    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        let now = now_ms();
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        // One atomic statement: pick the oldest runnable trial and fence it.
        let row = sqlx::query(
            "UPDATE trials SET status = 'running', lease_owner = ?1, lease_expires_at = ?2, \
             attempt = attempt + 1, started_at = COALESCE(started_at, ?3) \
             WHERE rowid = (SELECT t.rowid FROM trials t JOIN jobs j ON j.id = t.job_id \
                 WHERE j.status IN ('queued', 'running') \
                   AND (t.status = 'pending' OR (t.status = 'running' AND t.lease_expires_at < ?3)) \
                 ORDER BY t.job_id, t.trial LIMIT 1) \
             RETURNING job_id, trial, attempt",
        )
        .bind(owner)
        .bind(now + lease_ms(lease))
        .bind(now)
        .fetch_optional(&mut *tx)
        .await?;
        let Some(row) = row else {
            tx.rollback().await?;
            return Ok(None);
        };
        let claim = Claim {
            job_id: row.try_get("job_id")?,
            trial: row.try_get::<i64, _>("trial")? as u32,
            attempt: row.try_get::<i64, _>("attempt")? as u32,
            owner: owner.to_string(),
        };
        sqlx::query(
            "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, ?2) \
             WHERE id = ?1 AND status = 'queued'",
        )
        .bind(claim.job_id)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Some(claim))
    }

    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError> {
        let _writer = self.write_lock.lock().await;
        let done = sqlx::query(
            "UPDATE trials SET lease_expires_at = ?4 \
             WHERE job_id = ?1 AND trial = ?2 AND attempt = ?3 AND status = 'running'",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(now_ms() + lease_ms(lease))
        .execute(&self.pool)
        .await?;
        Ok(done.rows_affected() == 1)
    }

    async fn checkpoint(
        &self,
        job_id: i64,
        trial: u32,
    ) -> Result<Option<(u32, String)>, StoreError> {
        let row = sqlx::query(
            "SELECT generation, state FROM checkpoints WHERE job_id = ?1 AND trial = ?2",
        )
        .bind(job_id)
        .bind(i64::from(trial))
        .fetch_optional(&self.pool)
        .await?;
        row.map(|row| -> Result<_, StoreError> {
            Ok((
                row.try_get::<i64, _>("generation")? as u32,
                row.try_get("state")?,
            ))
        })
        .transpose()
    }

    async fn write_generation(
        &self,
        claim: &Claim,
        write: &GenerationWrite<'_>,
        lease: Duration,
    ) -> Result<WriteOutcome, StoreError> {
        let now = now_ms();
        let mut writer = self.write_lock.lock().await;
        Self::write_generation_on(&mut writer, claim, write, lease, now).await
    }

    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError> {
        let now = now_ms();
        let _writer = self.write_lock.lock().await;
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let fence = Self::fence(&mut tx, claim).await?;
        if fence != WriteOutcome::Written {
            tx.rollback().await?;
            return Ok(fence);
        }
        sqlx::query(
            "UPDATE trials SET status = 'done', lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = ?4 WHERE job_id = ?1 AND trial = ?2 AND attempt = ?3",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(now)
        .execute(&mut *tx)
        .await?;
        sqlx::query(
            "UPDATE jobs SET status = 'done', finished_at = ?2 WHERE id = ?1 AND status = 'running' \
             AND NOT EXISTS (SELECT 1 FROM trials WHERE job_id = ?1 AND status <> 'done')",
        )
        .bind(claim.job_id)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(WriteOutcome::Written)
    }

    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError> {
        let _writer = self.write_lock.lock().await;
        sqlx::query(
            "UPDATE trials SET status = 'pending', lease_owner = NULL, lease_expires_at = NULL \
             WHERE job_id = ?1 AND trial = ?2 AND attempt = ?3 AND status = 'running'",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    async fn stats(&self) -> Result<StoreStats, StoreError> {
        let mut stats = StoreStats::default();
        for row in sqlx::query("SELECT status, COUNT(*) AS n FROM jobs GROUP BY status")
            .fetch_all(&self.pool)
            .await?
        {
            let status: String = row.try_get("status")?;
            if let Some(status) = JobStatus::parse(&status) {
                stats
                    .jobs
                    .push((status, row.try_get::<i64, _>("n")? as u64));
            }
        }
        for row in sqlx::query(
            "SELECT status, COUNT(*) AS n, SUM(evaluations) AS e FROM trials GROUP BY status",
        )
        .fetch_all(&self.pool)
        .await?
        {
            let status: String = row.try_get("status")?;
            stats.evaluations += row.try_get::<Option<i64>, _>("e")?.unwrap_or(0) as u64;
            if let Some(status) = TrialStatus::parse(&status) {
                stats
                    .trials
                    .push((status, row.try_get::<i64, _>("n")? as u64));
            }
        }
        let generations: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM generations")
            .fetch_one(&self.pool)
            .await?;
        stats.generations = generations as u64;
        Ok(stats)
    }
}
