//! The SQLite store's writer connection: one synchronous rusqlite connection on the file,
//! for the workers' frequent writes (a group of generations, claims, a trial's completion
//! or failure), each one `BEGIN IMMEDIATE` transaction. The statements both engines share
//! come from [`crate::store::sql`] with their placeholders as `?N`.

use std::sync::{Arc, LazyLock};
use std::time::Duration;

use rusqlite::{OptionalExtension, TransactionBehavior, params};
use sqlx::sqlite::SqliteConnectOptions;

use crate::store::sql::{self, genome_json, lease_ms, rusqlite_style};
use crate::store::{Claim, GenerationWrite, StoreError, TrialFailure, WriteOutcome};

/// Run `work` on the writer connection, on a blocking thread (from async code).
pub(super) async fn on_writer<T: Send + 'static>(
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
pub(super) fn open_writer(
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
pub(super) const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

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

/// The writer connection's forms of the statements both engines share (see
/// [`crate::store::sql`]), made once.
struct Statements {
    insert_generation: String,
    insert_front_point: String,
    insert_evaluation: String,
    delete_front: String,
    upsert_checkpoint: String,
    fence: String,
    complete_trial: String,
    count_failure: String,
    end_settled_job: String,
}

static SQL: LazyLock<Statements> = LazyLock::new(|| Statements {
    insert_generation: format!(
        "{}VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)",
        sql::INSERT_GENERATIONS
    ),
    insert_front_point: format!(
        "{}VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        sql::INSERT_FRONT_POINTS
    ),
    insert_evaluation: format!("{}VALUES (?1, ?2, ?3, ?4, ?5, ?6)", sql::INSERT_EVALUATIONS),
    delete_front: rusqlite_style(sql::DELETE_FRONT),
    upsert_checkpoint: rusqlite_style(sql::UPSERT_CHECKPOINT),
    fence: rusqlite_style(sql::FENCE),
    // now = ?4, ?6 and ?2: the next parameter after each statement's own.
    complete_trial: rusqlite_style(&sql::complete_trial("$4")),
    count_failure: rusqlite_style(&sql::count_failure("$6")),
    end_settled_job: rusqlite_style(&sql::end_settled_job("$2")),
});

/// Is this (job, trial, attempt) still leased and its job still running? Call inside a
/// write transaction.
fn fence(conn: &rusqlite::Connection, claim: &Claim) -> Result<WriteOutcome, StoreError> {
    let row = conn
        .prepare_cached(&SQL.fence)?
        .query_row(params![claim.job_id, claim.trial], |row| {
            Ok((row.get(0)?, row.get(1)?, row.get(2)?))
        })
        .optional()?;
    Ok(sql::fence_outcome(row, claim))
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
pub(super) fn write_generations_on(
    conn: &mut rusqlite::Connection,
    claim: &Claim,
    writes: &[GenerationWrite],
    lease: Duration,
    now: i64,
) -> Result<WriteOutcome, StoreError> {
    let (Some((first, last)), Some(newest)) = (crate::store::group_span(writes)?, writes.last())
    else {
        return Ok(WriteOutcome::Written);
    };
    let best = crate::store::group_best(writes);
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
        tx.prepare_cached(&SQL.insert_generation)?.execute(params![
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
            let mut insert = tx.prepare_cached(&SQL.insert_evaluation)?;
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
    if let Some(front) = crate::store::group_front(writes) {
        tx.prepare_cached(&SQL.delete_front)?
            .execute(params![claim.job_id, claim.trial])?;
        let mut insert = tx.prepare_cached(&SQL.insert_front_point)?;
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
    tx.prepare_cached(&SQL.upsert_checkpoint)?.execute(params![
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
pub(super) fn claim_trial_on(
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
pub(super) fn complete_trial_on(
    conn: &mut rusqlite::Connection,
    claim: &Claim,
    now: i64,
) -> Result<WriteOutcome, StoreError> {
    let tx = begin_immediate(conn)?;
    let fence = fence(&tx, claim)?;
    if fence != WriteOutcome::Written {
        return Ok(fence);
    }
    tx.prepare_cached(&SQL.complete_trial)?.execute(params![
        claim.job_id,
        claim.trial,
        claim.attempt,
        now
    ])?;
    tx.prepare_cached(&SQL.end_settled_job)?
        .execute(params![claim.job_id, now])?;
    tx.commit()?;
    Ok(WriteOutcome::Written)
}

/// Count a fatal end of this claim (see [`Store::fail_trial`](crate::store::Store::fail_trial)); fenced.
pub(super) fn fail_trial_on(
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
    let (failures, status): (i64, String) = tx.prepare_cached(&SQL.count_failure)?.query_row(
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
        tx.prepare_cached(&SQL.end_settled_job)?
            .execute(params![claim.job_id, now])?;
        TrialFailure::Failed
    } else {
        TrialFailure::Retry(failures as u32)
    };
    tx.commit()?;
    Ok(outcome)
}
