//! The SQLite backend: one file in WAL mode, busy timeout, foreign keys on; write
//! transactions start with `BEGIN IMMEDIATE` so concurrent writers queue on the busy timeout
//! instead of failing on a lock upgrade. Several worker processes can share one file.
//!
//! Two drivers on the one file, each where it serves: the sqlx pool for reads, migrations,
//! the API's writes, heartbeats and releases (async), and one synchronous rusqlite
//! connection, the *writer*, for the workers' frequent writes — a generation's transaction,
//! claims and a trial's completion. A worker's simulation thread writes its generation
//! itself (tens of microseconds). Through sqlx the
//! same write went to the connection's own thread and streamed a result back per statement,
//! each one a thread wake-up: 52 000–62 000 context switches per paper-scale job, against
//! about 1 000 for `evojump run`. Both link the same SQLite (one `libsqlite3-sys`).

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use async_trait::async_trait;
use rusqlite::{OptionalExtension, TransactionBehavior, params};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteRow, SqliteSynchronous,
};
use sqlx::{Row, SqlitePool};

use super::Series;
use super::{
    CancelOutcome, Claim, GenerationRow, GenerationWrite, InlineWriter, JobRow, JobStatus, NewJob,
    Store, StoreError, StoreStats, StoredCheckpoint, TRIAL_TOTALS_COLUMNS, TrialFailure, TrialRow,
    TrialStatus, TrialTotals, WriteOutcome, genome_from, genome_json, mode_from, now_ms,
};
use crate::ga::{FrontPoint, GenerationRecord};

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

const JOB_COLUMNS: &str = "id, name, summary, spec, seed, trials, generations, population, \
                           status, error, created_at, started_at, finished_at";
const TRIAL_COLUMNS: &str = "job_id, trial, status, lease_owner, lease_expires_at, attempt, \
                             generations_done, evaluations, best_fitness, best_genome, \
                             best_generation, started_at, finished_at, failures, error, \
                             hypervolume";

fn lease_ms(lease: Duration) -> i64 {
    lease.as_millis().min(i64::MAX as u128) as i64
}

super::row_decoders!(SqliteRow);

/// Copy the write-ahead log into the database file every 500 ms, off the writers' path.
/// PASSIVE never blocks readers or writers; it stops when the pool is closed.
async fn checkpoint_wal(
    pool: SqlitePool,
    write_lock: Arc<tokio::sync::Mutex<rusqlite::Connection>>,
) {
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

/// WAL frames (4 KiB pages) past which the checkpointer restarts the WAL.
const WAL_RESTART_FRAMES: i64 = 16_384;

/// How long the WAL restart waits for readers to finish, holding the writer connection
/// (the in-process writer lock) meanwhile. Short on purpose: a long read must not stall
/// every write behind it; when readers do not finish in time the restart gives up and the
/// next tick (500 ms later) tries again. Added to it is copying what the PASSIVE
/// checkpoint just before left in the WAL: the frames of the few milliseconds between the
/// two.
pub const WAL_RESTART_WAIT: Duration = Duration::from_millis(50);

/// One checkpoint: PASSIVE (never blocks anyone); and when the WAL has grown past
/// [`WAL_RESTART_FRAMES`] — under a steady stream of writes a PASSIVE checkpoint never
/// catches up with the WAL's end, so SQLite never restarts it and the file grows without
/// bound — a RESTART on the writer connection: it waits for readers, and the next write
/// starts the WAL from its beginning again. The file keeps its size (about 64 MiB plus
/// what half a second of writes adds) and is overwritten in place. TRUNCATE instead made
/// every write after it extend the file again: a paper-scale job's writes took 1.35 s in
/// all, against 0.6–0.7 s with RESTART.
async fn checkpoint_once(
    pool: &SqlitePool,
    write_lock: &Arc<tokio::sync::Mutex<rusqlite::Connection>>,
) -> Result<(), StoreError> {
    let row = sqlx::query("PRAGMA wal_checkpoint(PASSIVE)")
        .fetch_one(pool)
        .await?;
    let frames: i64 = row.try_get(1)?;
    if frames > WAL_RESTART_FRAMES {
        on_writer(write_lock, move |writer| {
            let started = std::time::Instant::now();
            // The busy handler is what waits for readers: bound it, then restore it for
            // the writes (another process's write transaction may take longer).
            writer.busy_timeout(WAL_RESTART_WAIT)?;
            let restarted = writer.query_row("PRAGMA wal_checkpoint(RESTART)", [], |row| {
                row.get::<_, i64>(0)
            });
            writer.busy_timeout(BUSY_TIMEOUT)?;
            // Busy (a reader outlasted the wait) comes as the first column or an error.
            let busy = match restarted {
                Ok(busy) => busy != 0,
                Err(error) if super::rusqlite_fault(&error) == super::Fault::Busy => true,
                Err(error) => return Err(error.into()),
            };
            tracing::debug!(
                frames,
                busy,
                micros = started.elapsed().as_micros() as u64,
                "WAL restart"
            );
            Ok(())
        })
        .await?;
    }
    Ok(())
}

/// Run `work` on the writer connection, on a blocking thread (from async code).
async fn on_writer<T: Send + 'static>(
    write_lock: &Arc<tokio::sync::Mutex<rusqlite::Connection>>,
    work: impl FnOnce(&mut rusqlite::Connection) -> Result<T, StoreError> + Send + 'static,
) -> Result<T, StoreError> {
    let write_lock = Arc::clone(write_lock);
    tokio::task::spawn_blocking(move || work(&mut write_lock.blocking_lock()))
        .await
        .map_err(|e| StoreError::Task(e.to_string()))?
}

/// Open the writer connection on the file sqlx opened (and put in WAL mode, which the file
/// keeps), with the pool's settings.
fn open_writer(
    url: &str,
    options: &SqliteConnectOptions,
) -> Result<rusqlite::Connection, StoreError> {
    let path = options.get_filename();
    let name = path.to_string_lossy();
    if name == ":memory:" || name.starts_with("file:sqlx-in-memory") {
        // Each connection would have its own database: workers could not share it.
        return Err(StoreError::Url(url.to_string()));
    }
    let writer = rusqlite::Connection::open_with_flags(
        path,
        rusqlite::OpenFlags::SQLITE_OPEN_READ_WRITE | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )?;
    writer.busy_timeout(BUSY_TIMEOUT)?;
    writer.execute_batch(
        "PRAGMA foreign_keys = ON; PRAGMA synchronous = NORMAL; PRAGMA wal_autocheckpoint = 0;",
    )?;
    Ok(writer)
}

/// How long a write waits for another process's write transaction.
const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// A group's fenced progress: runs only for the lease's attempt, a running trial whose job
/// is neither cancelled nor failed, and only when the group starts at the next generation
/// (?3 = generations done; ?10 = the generation after the group's last), so no generation
/// is written twice or skipped. Extends the lease and records the trial's best.
const PROGRESS_TRIAL: &str = "UPDATE trials SET generations_done = ?10, evaluations = ?5, \
    lease_expires_at = ?6, best_fitness = COALESCE(?7, best_fitness), \
    best_genome = COALESCE(?8, best_genome), best_generation = COALESCE(?9, best_generation), \
    hypervolume = COALESCE(?11, hypervolume) \
    WHERE job_id = ?1 AND trial = ?2 AND attempt = ?4 AND generations_done = ?3 \
    AND status = 'running' AND (SELECT status FROM jobs WHERE id = ?1) NOT IN ('cancelled', 'failed')";

const INSERT_GENERATION: &str = "INSERT INTO generations (job_id, trial, generation, \
    best_fitness, mean_fitness, worst_fitness, diversity, mode, p_c, p_m, sigma, best_genome, \
    evaluations, created_at, front_size, hypervolume) \
    VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)";

const INSERT_FRONT_POINT: &str = "INSERT INTO front_points (job_id, trial, point, generation, \
    genome, fitness, cost) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)";

const UPSERT_CHECKPOINT: &str = "INSERT INTO checkpoints (job_id, trial, generation, state, \
    format) VALUES (?1, ?2, ?3, ?4, ?5) ON CONFLICT (job_id, trial) DO UPDATE SET \
    generation = excluded.generation, state = excluded.state, format = excluded.format";

/// End a job none of whose trials is pending or running any more: `failed` (naming the
/// first failed trial's reason and how many failed) if any trial failed, else `done`.
/// ?1 = job, ?2 = now.
const END_SETTLED_JOB: &str = "UPDATE jobs SET \
    status = CASE WHEN EXISTS (SELECT 1 FROM trials WHERE job_id = ?1 AND status = 'failed') \
        THEN 'failed' ELSE 'done' END, \
    error = (SELECT 'trial ' || t.trial || ' failed: ' || COALESCE(t.error, 'no reason') \
        || ' (' || (SELECT COUNT(*) FROM trials f WHERE f.job_id = ?1 AND f.status = 'failed') \
        || ' of ' || jobs.trials || ' trials failed)' \
        FROM trials t WHERE t.job_id = ?1 AND t.status = 'failed' ORDER BY t.trial LIMIT 1), \
    finished_at = ?2 \
    WHERE id = ?1 AND status IN ('queued', 'running') \
    AND NOT EXISTS (SELECT 1 FROM trials WHERE job_id = ?1 AND status IN ('pending', 'running'))";

const INSERT_EVALUATION: &str = "INSERT INTO evaluations (job_id, trial, generation, \
    individual, genome, fitness) VALUES (?1, ?2, ?3, ?4, ?5, ?6)";

/// Is this (job, trial, attempt) still leased and its job still running? Call inside a
/// write transaction.
fn fence(conn: &rusqlite::Connection, claim: &Claim) -> Result<WriteOutcome, StoreError> {
    let row = conn
        .prepare_cached(
            "SELECT t.status, t.attempt, j.status FROM trials t JOIN jobs j ON j.id = t.job_id \
             WHERE t.job_id = ?1 AND t.trial = ?2",
        )?
        .query_row(params![claim.job_id, claim.trial], |row| {
            Ok((
                row.get::<_, String>(0)?,
                row.get::<_, i64>(1)?,
                row.get::<_, String>(2)?,
            ))
        })
        .optional()?;
    Ok(match row {
        None => WriteOutcome::LeaseLost,
        Some((_, _, job)) if job == "cancelled" || job == "failed" => WriteOutcome::Cancelled,
        Some((trial, attempt, _)) if trial != "running" || attempt != i64::from(claim.attempt) => {
            WriteOutcome::LeaseLost
        }
        Some(_) => WriteOutcome::Written,
    })
}

/// A write transaction on the writer connection. Should an earlier one have been left open
/// (its rollback on drop failed), it is rolled back first instead of failing every later
/// write with "cannot start a transaction within a transaction".
fn begin_immediate(
    conn: &mut rusqlite::Connection,
) -> Result<rusqlite::Transaction<'_>, StoreError> {
    if !conn.is_autocommit() {
        conn.execute_batch("ROLLBACK")?;
    }
    Ok(conn.transaction_with_behavior(TransactionBehavior::Immediate)?)
}

/// A group's transaction on the writer connection: the fenced progress (from the group's
/// first generation to past its last), then each generation's row and recorded
/// evaluations, and the last one's checkpoint, committed together.
fn write_generations_on(
    conn: &mut rusqlite::Connection,
    claim: &Claim,
    writes: &[GenerationWrite],
    lease: Duration,
    now: i64,
) -> Result<WriteOutcome, StoreError> {
    let (Some((first, last)), Some(newest)) = (super::group_span(writes)?, writes.last()) else {
        return Ok(WriteOutcome::Written);
    };
    let best = super::group_best(writes);
    // Dropped without commit (any early return or error), the transaction rolls back.
    let tx = begin_immediate(conn)?;
    let progressed = tx.prepare_cached(PROGRESS_TRIAL)?.execute(params![
        claim.job_id,
        claim.trial,
        first,
        claim.attempt,
        newest.record.evaluations as i64,
        now + lease_ms(lease),
        best.map(|b| b.0),
        best.map(|b| genome_json(&b.1)),
        best.map(|b| b.2),
        last + 1,
        newest.record.hypervolume,
    ])?;
    if progressed != 1 {
        // Fenced off; nothing is written. Say why: a live lease whose generation count
        // moved on has been lost all the same.
        return Ok(match fence(&tx, claim)? {
            WriteOutcome::Written => WriteOutcome::LeaseLost,
            outcome => outcome,
        });
    }
    for write in writes {
        let record = &write.record;
        tx.prepare_cached(INSERT_GENERATION)?.execute(params![
            claim.job_id,
            claim.trial,
            record.generation,
            record.best_fitness,
            record.mean_fitness,
            record.worst_fitness,
            record.diversity,
            record.mode.as_str(),
            record.p_c,
            record.p_m,
            record.sigma,
            genome_json(&record.best_genome),
            record.evaluations as i64,
            now,
            record.front_size,
            record.hypervolume,
        ])?;
        if let Some(evaluations) = &write.evaluations {
            let mut insert = tx.prepare_cached(INSERT_EVALUATION)?;
            for (individual, (genome, fitness)) in evaluations.iter().enumerate() {
                insert.execute(params![
                    claim.job_id,
                    claim.trial,
                    record.generation,
                    individual as i64,
                    genome_json(genome),
                    fitness,
                ])?;
            }
        }
    }
    if let Some(front) = super::group_front(writes) {
        tx.prepare_cached("DELETE FROM front_points WHERE job_id = ?1 AND trial = ?2")?
            .execute(params![claim.job_id, claim.trial])?;
        let mut insert = tx.prepare_cached(INSERT_FRONT_POINT)?;
        for (index, point) in front.iter().enumerate() {
            insert.execute(params![
                claim.job_id,
                claim.trial,
                index as i64,
                point.generation,
                genome_json(&point.genome),
                point.fitness,
                point.cost,
            ])?;
        }
    }
    tx.prepare_cached(UPSERT_CHECKPOINT)?.execute(params![
        claim.job_id,
        claim.trial,
        last + 1,
        newest.checkpoint_json,
        newest.checkpoint_format,
    ])?;
    tx.commit()?;
    Ok(WriteOutcome::Written)
}

/// Lease the oldest runnable trial to `owner` until `expires` (one atomic, fenced claim),
/// and mark its job running.
fn claim_trial_on(
    conn: &mut rusqlite::Connection,
    owner: String,
    expires: i64,
    now: i64,
) -> Result<Option<Claim>, StoreError> {
    let tx = begin_immediate(conn)?;
    // One atomic statement: pick the oldest runnable trial and fence it.
    let claimed = tx
        .prepare_cached(
            "UPDATE trials SET status = 'running', lease_owner = ?1, lease_expires_at = ?2, \
             attempt = attempt + 1, started_at = COALESCE(started_at, ?3) \
             WHERE rowid = (SELECT t.rowid FROM trials t JOIN jobs j ON j.id = t.job_id \
                 WHERE j.status IN ('queued', 'running') \
                   AND (t.status = 'pending' OR (t.status = 'running' AND t.lease_expires_at < ?3)) \
                 ORDER BY t.job_id, t.trial LIMIT 1) \
             RETURNING job_id, trial, attempt",
        )?
        .query_row(params![owner, expires, now], |row| {
            Ok((row.get::<_, i64>(0)?, row.get::<_, i64>(1)?, row.get::<_, i64>(2)?))
        })
        .optional()?;
    let Some((job_id, trial, attempt)) = claimed else {
        return Ok(None);
    };
    tx.prepare_cached(
        "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, ?2) \
         WHERE id = ?1 AND status = 'queued'",
    )?
    .execute(params![job_id, now])?;
    tx.commit()?;
    Ok(Some(Claim {
        job_id,
        trial: u32::try_from(trial).map_err(|_| StoreError::Corrupt(format!("trial {trial}")))?,
        attempt: u32::try_from(attempt)
            .map_err(|_| StoreError::Corrupt(format!("attempt {attempt}")))?,
        owner,
    }))
}

/// Mark a fully written trial done, and its job done when it was the last; fenced.
fn complete_trial_on(
    conn: &mut rusqlite::Connection,
    claim: &Claim,
    now: i64,
) -> Result<WriteOutcome, StoreError> {
    let tx = begin_immediate(conn)?;
    let fence = fence(&tx, claim)?;
    if fence != WriteOutcome::Written {
        return Ok(fence);
    }
    tx.prepare_cached(
        "UPDATE trials SET status = 'done', lease_owner = NULL, lease_expires_at = NULL, \
         finished_at = ?4 WHERE job_id = ?1 AND trial = ?2 AND attempt = ?3",
    )?
    .execute(params![claim.job_id, claim.trial, claim.attempt, now])?;
    tx.prepare_cached(END_SETTLED_JOB)?
        .execute(params![claim.job_id, now])?;
    tx.commit()?;
    Ok(WriteOutcome::Written)
}

/// Count a fatal end of this claim (see [`Store::fail_trial`]); fenced.
fn fail_trial_on(
    conn: &mut rusqlite::Connection,
    claim: &Claim,
    reason: &str,
    max_failures: u32,
    now: i64,
) -> Result<TrialFailure, StoreError> {
    let tx = begin_immediate(conn)?;
    if fence(&tx, claim)? != WriteOutcome::Written {
        return Ok(TrialFailure::LeaseLost);
    }
    let (failures, status): (i64, String) = tx
        .prepare_cached(
            "UPDATE trials SET failures = failures + 1, error = ?4, lease_owner = NULL, \
             lease_expires_at = NULL, \
             status = CASE WHEN failures + 1 >= ?5 THEN 'failed' ELSE 'pending' END, \
             finished_at = CASE WHEN failures + 1 >= ?5 THEN ?6 ELSE NULL END \
             WHERE job_id = ?1 AND trial = ?2 AND attempt = ?3 RETURNING failures, status",
        )?
        .query_row(
            params![
                claim.job_id,
                claim.trial,
                claim.attempt,
                reason,
                max_failures.max(1),
                now
            ],
            |row| Ok((row.get(0)?, row.get(1)?)),
        )?;
    let outcome = if status == "failed" {
        tx.prepare_cached(END_SETTLED_JOB)?
            .execute(params![claim.job_id, now])?;
        TrialFailure::Failed
    } else {
        TrialFailure::Retry(failures as u32)
    };
    tx.commit()?;
    Ok(outcome)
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
            // No checkpoint inside a writer's commit (each one copies and fsyncs up to 4 MB:
            // it gave generation writes a p99 of 10 ms); a background task checkpoints.
            .pragma("wal_autocheckpoint", "0");
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(options.clone())
            .await?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await?;
        let writer = open_writer(url, &options)?;
        let write_lock = Arc::new(tokio::sync::Mutex::new(writer));
        tokio::spawn(checkpoint_wal(pool.clone(), Arc::clone(&write_lock)));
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
             mode, p_c, p_m, sigma, best_genome, evaluations, front_size, hypervolume, created_at \
             FROM generations \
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

    async fn generations_page(
        &self,
        job_id: i64,
        after: Option<(u32, u32)>,
        limit: u32,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let (trial, generation) = after.map_or((-1, -1), |(t, k)| (i64::from(t), i64::from(k)));
        let rows = sqlx::query(
            "SELECT trial, generation, best_fitness, mean_fitness, worst_fitness, diversity, \
             mode, p_c, p_m, sigma, best_genome, evaluations, front_size, hypervolume, created_at \
             FROM generations \
             WHERE job_id = ?1 AND (trial, generation) > (?2, ?3) \
             ORDER BY trial, generation LIMIT ?4",
        )
        .bind(job_id)
        .bind(trial)
        .bind(generation)
        .bind(i64::from(limit))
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
        let (owner, now) = (owner.to_string(), now_ms());
        on_writer(&self.write_lock, move |writer| {
            claim_trial_on(writer, owner, now + lease_ms(lease), now)
        })
        .await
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
    ) -> Result<Option<StoredCheckpoint>, StoreError> {
        let row = sqlx::query(
            "SELECT generation, format, state FROM checkpoints WHERE job_id = ?1 AND trial = ?2",
        )
        .bind(job_id)
        .bind(i64::from(trial))
        .fetch_optional(&self.pool)
        .await?;
        row.map(|row| -> Result<_, StoreError> {
            Ok(StoredCheckpoint {
                generation: row.try_get::<i64, _>("generation")? as u32,
                format: row.try_get::<i64, _>("format")? as u32,
                state: row.try_get("state")?,
            })
        })
        .transpose()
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

    async fn trial_totals(&self, job_ids: &[i64]) -> Result<Vec<(i64, TrialTotals)>, StoreError> {
        // The ids go in as one JSON array parameter, never as SQL text.
        let ids = serde_json::to_string(job_ids)
            .map_err(|e| StoreError::Corrupt(format!("job ids: {e}")))?;
        let rows = sqlx::query(&format!(
            "SELECT {TRIAL_TOTALS_COLUMNS} FROM trials \
             WHERE job_id IN (SELECT value FROM json_each(?1)) GROUP BY job_id"
        ))
        .bind(ids)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(totals_from).collect()
    }

    async fn series(
        &self,
        job_id: i64,
        series: Series,
        every: u32,
        last: u32,
    ) -> Result<Vec<(u32, u32, u64, f64)>, StoreError> {
        let column = series.column();
        let rows = sqlx::query(&format!(
            "SELECT trial, generation, evaluations, {column} AS value FROM generations \
             WHERE job_id = ?1 AND (generation % ?2 = 0 OR generation = ?3) \
             AND {column} IS NOT NULL ORDER BY generation, trial"
        ))
        .bind(job_id)
        .bind(i64::from(every.max(1)))
        .bind(i64::from(last))
        .fetch_all(&self.pool)
        .await?;
        rows.iter()
            .map(|row| {
                Ok((
                    row.try_get::<i64, _>("trial")? as u32,
                    row.try_get::<i64, _>("generation")? as u32,
                    row.try_get::<i64, _>("evaluations")?.max(0) as u64,
                    row.try_get::<f64, _>("value")?,
                ))
            })
            .collect()
    }

    async fn front_points(&self, job_id: i64) -> Result<Vec<(u32, FrontPoint)>, StoreError> {
        let rows = sqlx::query(
            "SELECT trial, point, generation, genome, fitness, cost FROM front_points \
             WHERE job_id = ?1 ORDER BY trial, point",
        )
        .bind(job_id)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(front_point_from).collect()
    }

    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError> {
        let _writer = self.write_lock.lock().await;
        sqlx::query(
            "UPDATE trials SET lease_owner = NULL, lease_expires_at = ?4 \
             WHERE job_id = ?1 AND trial = ?2 AND attempt = ?3 AND status = 'running'",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(now_ms() + lease_ms(delay))
        .execute(&self.pool)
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
    use crate::ga::Mode;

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
            record: GenerationRecord {
                generation: 0,
                best_fitness: 1.0,
                mean_fitness: 0.5,
                worst_fitness: 0.0,
                diversity: 0.1,
                mode: Mode::Explore,
                p_c: 0.8,
                p_m: 0.5,
                sigma: 0.1,
                best_genome: vec![1.0],
                evaluations: 2,
                front_size: None,
                hypervolume: None,
            },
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
