//! The PostgreSQL backend, for workers on many hosts. Claims take the next trial with
//! `FOR UPDATE SKIP LOCKED` in one short transaction (never a transaction held open for a
//! trial); every fenced write locks its trial row for the length of its transaction only.
//! Lease times come from the database clock, so workers' clocks need not agree.
//!
//! Lock order, everywhere: a job's row before any of its trial rows. A transaction that
//! changes both (completing or failing a trial, cancelling or failing a job) locks the job
//! row first; one that locks a trial row (a claim, a generation's write, a heartbeat, a
//! release) locks no job row after it — a claim that starts a queued job marks it running
//! in a statement of its own, after its transaction. So a cancel that meets a finishing
//! trial waits for it instead of deadlocking (`tests/store.rs` races them).

use std::time::Duration;

use async_trait::async_trait;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions, PgRow};
use sqlx::{PgPool, QueryBuilder, Row};
use std::str::FromStr;

use super::Series;
use super::{
    CancelOutcome, Claim, GenerationRow, GenerationWrite, JobRow, JobStatus, NewJob, Store,
    StoreError, StoreStats, StoredCheckpoint, TrialFailure, TrialRow, TrialStatus, TrialTotals,
    WriteOutcome, genome_from, genome_json, mode_from,
};
use crate::ga::{FrontPoint, GenerationRecord};

/// The database clock in Unix milliseconds.
const NOW: &str = "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::BIGINT";

const JOB_COLUMNS: &str = "id, name, summary, spec, seed, trials, generations, population, \
                           status, error, created_at, started_at, finished_at";
const TRIAL_COLUMNS: &str = "job_id, trial, status, lease_owner, lease_expires_at, attempt, \
                             generations_done, evaluations, best_fitness, best_genome, \
                             best_generation, started_at, finished_at, failures, error, \
                             hypervolume";

/// End a job none of whose trials is pending or running any more: `failed` (naming the
/// first failed trial's reason and how many failed) if any trial failed, else `done`.
/// $1 = job. Run with the job row locked.
const END_SETTLED_JOB: &str = "UPDATE jobs SET \
    status = CASE WHEN EXISTS (SELECT 1 FROM trials WHERE job_id = $1 AND status = 'failed') \
        THEN 'failed' ELSE 'done' END, \
    error = (SELECT 'trial ' || t.trial || ' failed: ' || COALESCE(t.error, 'no reason') \
        || ' (' || (SELECT COUNT(*) FROM trials f WHERE f.job_id = $1 AND f.status = 'failed') \
        || ' of ' || jobs.trials || ' trials failed)' \
        FROM trials t WHERE t.job_id = $1 AND t.status = 'failed' ORDER BY t.trial LIMIT 1), \
    finished_at = (EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::BIGINT \
    WHERE id = $1 AND status IN ('queued', 'running') \
    AND NOT EXISTS (SELECT 1 FROM trials WHERE job_id = $1 AND status IN ('pending', 'running'))";

/// The PostgreSQL store.
#[derive(Debug, Clone)]
pub struct PostgresStore {
    pool: PgPool,
}

super::row_decoders!(PgRow);

fn lease_ms(lease: Duration) -> i64 {
    lease.as_millis().min(i64::MAX as u128) as i64
}

impl PostgresStore {
    /// Connect to `url` (`postgres://…`) and run the migrations.
    pub async fn open(url: &str) -> Result<PostgresStore, StoreError> {
        let options = PgConnectOptions::from_str(url)?.application_name("evojump");
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(options)
            .await?;
        sqlx::migrate!("./migrations/postgres").run(&pool).await?;
        Ok(PostgresStore { pool })
    }

    /// Lock a job's row for this transaction (first: see the module docs' lock order).
    async fn lock_job(tx: &mut sqlx::PgConnection, job_id: i64) -> Result<(), StoreError> {
        sqlx::query("SELECT id FROM jobs WHERE id = $1 FOR UPDATE")
            .bind(job_id)
            .execute(&mut *tx)
            .await?;
        Ok(())
    }

    /// Lock the trial row for this transaction and check the claim still holds.
    async fn fence(tx: &mut sqlx::PgConnection, claim: &Claim) -> Result<WriteOutcome, StoreError> {
        let row = sqlx::query(
            "SELECT t.status AS trial_status, t.attempt, j.status AS job_status \
             FROM trials t JOIN jobs j ON j.id = t.job_id \
             WHERE t.job_id = $1 AND t.trial = $2 FOR UPDATE OF t",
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

    /// End a queued or running job with `status` and cancel its unfinished trials, inside
    /// the caller's transaction.
    async fn finish_job(
        tx: &mut sqlx::PgConnection,
        id: i64,
        status: &str,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        sqlx::query(&format!(
            "UPDATE jobs SET status = $2, error = COALESCE($3, error), finished_at = {NOW} \
             WHERE id = $1 AND status IN ('queued', 'running')"
        ))
        .bind(id)
        .bind(status)
        .bind(error)
        .execute(&mut *tx)
        .await?;
        sqlx::query(&format!(
            "UPDATE trials SET status = 'cancelled', lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = {NOW} WHERE job_id = $1 AND status IN ('pending', 'running')"
        ))
        .bind(id)
        .execute(&mut *tx)
        .await?;
        Ok(())
    }
}

#[async_trait]
impl Store for PostgresStore {
    async fn ping(&self) -> Result<(), StoreError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError> {
        let mut tx = self.pool.begin().await?;
        let row = sqlx::query(&format!(
            "INSERT INTO jobs (name, summary, spec, seed, trials, generations, population, \
             created_at) VALUES ($1, $2, $3, $4, $5, $6, $7, {NOW}) RETURNING {JOB_COLUMNS}"
        ))
        .bind(&job.name)
        .bind(&job.summary)
        .bind(&job.spec_json)
        .bind(job.seed as i64)
        .bind(i64::from(job.trials))
        .bind(i64::from(job.generations))
        .bind(i64::from(job.population))
        .fetch_one(&mut *tx)
        .await?;
        let created = job_from(&row)?;
        sqlx::query(
            "INSERT INTO trials (job_id, trial) SELECT $1, i FROM generate_series(0, $2 - 1) AS i",
        )
        .bind(created.id)
        .bind(i64::from(job.trials))
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(created)
    }

    async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        let row = sqlx::query(&format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1"))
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
            "SELECT {JOB_COLUMNS} FROM jobs WHERE ($1::TEXT IS NULL OR status = $1) \
             ORDER BY id DESC LIMIT $2 OFFSET $3"
        ))
        .bind(status)
        .bind(i64::from(limit))
        .bind(offset.min(i64::MAX as u64) as i64)
        .fetch_all(&self.pool)
        .await?;
        let total: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE ($1::TEXT IS NULL OR status = $1)")
                .bind(status)
                .fetch_one(&self.pool)
                .await?;
        let jobs = rows.iter().map(job_from).collect::<Result<_, _>>()?;
        Ok((jobs, total as u64))
    }

    async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError> {
        let rows = sqlx::query(&format!(
            "SELECT {TRIAL_COLUMNS} FROM trials WHERE job_id = $1 ORDER BY trial"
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
             WHERE job_id = $1 AND ($2::BIGINT IS NULL OR trial = $2) \
             AND ($3::BIGINT IS NULL OR generation > $3) ORDER BY trial, generation",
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
             WHERE job_id = $1 AND (trial, generation) > ($2, $3) \
             ORDER BY trial, generation LIMIT $4",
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
        let mut tx = self.pool.begin().await?;
        let status: Option<String> =
            sqlx::query_scalar("SELECT status FROM jobs WHERE id = $1 FOR UPDATE")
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
        let mut tx = self.pool.begin().await?;
        Self::finish_job(&mut tx, id, "failed", Some(error)).await?;
        tx.commit().await?;
        Ok(())
    }

    async fn claim_trial(&self, owner: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        let mut tx = self.pool.begin().await?;
        // SKIP LOCKED: concurrent claimers never wait on each other or take the same trial.
        let row = sqlx::query(&format!(
            "WITH next AS ( \
                 SELECT t.job_id, t.trial, j.status AS job_status FROM trials t JOIN jobs j ON j.id = t.job_id \
                 WHERE j.status IN ('queued', 'running') \
                   AND (t.status = 'pending' OR (t.status = 'running' AND t.lease_expires_at < {NOW})) \
                 ORDER BY t.job_id, t.trial LIMIT 1 FOR UPDATE OF t SKIP LOCKED) \
             UPDATE trials SET status = 'running', lease_owner = $1, \
                 lease_expires_at = {NOW} + $2, attempt = trials.attempt + 1, \
                 started_at = COALESCE(trials.started_at, {NOW}) \
             FROM next WHERE trials.job_id = next.job_id AND trials.trial = next.trial \
             RETURNING trials.job_id, trials.trial, trials.attempt, next.job_status"
        ))
        .bind(owner)
        .bind(lease_ms(lease))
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
        let job_status: String = row.try_get("job_status")?;
        tx.commit().await?;
        if job_status == "queued" {
            // After the claim's transaction, which holds the trial row: locking the job
            // row inside it would invert the lock order. Should this fail, the job shows
            // `queued` until its next claim; the lease is valid all the same.
            let started = sqlx::query(&format!(
                "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, {NOW}) \
                 WHERE id = $1 AND status = 'queued'"
            ))
            .bind(claim.job_id)
            .execute(&self.pool)
            .await;
            if let Err(error) = started {
                tracing::warn!(%error, job_id = claim.job_id, "marking a claimed job running failed");
            }
        }
        Ok(Some(claim))
    }

    async fn heartbeat(&self, claim: &Claim, lease: Duration) -> Result<bool, StoreError> {
        let done = sqlx::query(&format!(
            "UPDATE trials SET lease_expires_at = {NOW} + $4 \
             WHERE job_id = $1 AND trial = $2 AND attempt = $3 AND status = 'running'"
        ))
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(lease_ms(lease))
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
            "SELECT generation, format, state FROM checkpoints WHERE job_id = $1 AND trial = $2",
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
        let (Some((first, last)), Some(newest)) = (super::group_span(writes)?, writes.last())
        else {
            return Ok(WriteOutcome::Written);
        };
        let best = super::group_best(writes);
        let mut tx = self.pool.begin().await?;
        let fence = Self::fence(&mut tx, claim).await?;
        if fence != WriteOutcome::Written {
            tx.rollback().await?;
            return Ok(fence);
        }
        // The group starts at the next generation ($4) and ends before $10.
        let progressed = sqlx::query(&format!(
            "UPDATE trials SET generations_done = $10, evaluations = $5, \
             lease_expires_at = {NOW} + $6, \
             best_fitness = COALESCE($7, best_fitness), best_genome = COALESCE($8, best_genome), \
             best_generation = COALESCE($9, best_generation), \
             hypervolume = COALESCE($11, hypervolume) \
             WHERE job_id = $1 AND trial = $2 AND attempt = $3 AND generations_done = $4"
        ))
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(i64::from(first))
        .bind(newest.record.evaluations as i64)
        .bind(lease_ms(lease))
        .bind(best.map(|b| b.0))
        .bind(best.map(|b| genome_json(&b.1)))
        .bind(best.map(|b| i64::from(b.2)))
        .bind(i64::from(last) + 1)
        .bind(newest.record.hypervolume)
        .execute(&mut *tx)
        .await?;
        if progressed.rows_affected() != 1 {
            tx.rollback().await?;
            return Ok(WriteOutcome::LeaseLost);
        }
        // Every row of the group in one statement: one round trip, and less work for the
        // server per generation than a statement each. 16 binds per row; a group is at most
        // `MAX_COMMIT_GENERATIONS` rows, far below PostgreSQL's 65 535 binds.
        let mut rows = QueryBuilder::new(
            "INSERT INTO generations (job_id, trial, generation, best_fitness, mean_fitness, \
             worst_fitness, diversity, mode, p_c, p_m, sigma, best_genome, evaluations, created_at, \
             front_size, hypervolume) ",
        );
        rows.push_values(writes, |mut row, write| {
            let record = &write.record;
            row.push_bind(claim.job_id)
                .push_bind(i64::from(claim.trial))
                .push_bind(i64::from(record.generation))
                .push_bind(record.best_fitness)
                .push_bind(record.mean_fitness)
                .push_bind(record.worst_fitness)
                .push_bind(record.diversity)
                .push_bind(record.mode.as_str())
                .push_bind(record.p_c)
                .push_bind(record.p_m)
                .push_bind(record.sigma)
                .push_bind(genome_json(&record.best_genome))
                .push_bind(record.evaluations as i64)
                .push(NOW)
                .push_bind(record.front_size.map(i64::from))
                .push_bind(record.hypervolume);
        });
        rows.build().execute(&mut *tx).await?;
        if let Some(front) = super::group_front(writes) {
            sqlx::query("DELETE FROM front_points WHERE job_id = $1 AND trial = $2")
                .bind(claim.job_id)
                .bind(i64::from(claim.trial))
                .execute(&mut *tx)
                .await?;
            // 7 binds per row; FRONT_CAP rows fit one statement.
            if !front.is_empty() {
                let mut insert = QueryBuilder::new(
                    "INSERT INTO front_points (job_id, trial, point, generation, genome, fitness, cost) ",
                );
                insert.push_values(front.iter().enumerate(), |mut row, (i, point)| {
                    row.push_bind(claim.job_id)
                        .push_bind(i64::from(claim.trial))
                        .push_bind(i as i64)
                        .push_bind(i64::from(point.generation))
                        .push_bind(genome_json(&point.genome))
                        .push_bind(point.fitness)
                        .push_bind(point.cost);
                });
                insert.build().execute(&mut *tx).await?;
            }
        }
        sqlx::query(
            "INSERT INTO checkpoints (job_id, trial, generation, state, format) \
             VALUES ($1, $2, $3, $4, $5) ON CONFLICT (job_id, trial) DO UPDATE SET \
             generation = excluded.generation, state = excluded.state, format = excluded.format",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(last) + 1)
        .bind(&newest.checkpoint_json)
        .bind(i64::from(newest.checkpoint_format))
        .execute(&mut *tx)
        .await?;
        for write in writes {
            let Some(evaluations) = &write.evaluations else {
                continue;
            };
            let generation = i64::from(write.record.generation);
            // 6 binds per row; PostgreSQL allows 65 535 per statement.
            for (chunk_index, chunk) in evaluations.chunks(1000).enumerate() {
                let mut insert = QueryBuilder::new(
                    "INSERT INTO evaluations (job_id, trial, generation, individual, genome, fitness) ",
                );
                insert.push_values(
                    chunk.iter().enumerate(),
                    |mut row, (i, (genome, fitness))| {
                        row.push_bind(claim.job_id)
                            .push_bind(i64::from(claim.trial))
                            .push_bind(generation)
                            .push_bind((chunk_index * 1000 + i) as i64)
                            .push_bind(genome_json(genome))
                            .push_bind(*fitness);
                    },
                );
                insert.build().execute(&mut *tx).await?;
            }
        }
        tx.commit().await?;
        Ok(WriteOutcome::Written)
    }

    async fn complete_trial(&self, claim: &Claim) -> Result<WriteOutcome, StoreError> {
        let mut tx = self.pool.begin().await?;
        // The job row first (the lock order), so two workers finishing the last trials at
        // once agree, and a cancel waits for this or this for it.
        Self::lock_job(&mut tx, claim.job_id).await?;
        let fence = Self::fence(&mut tx, claim).await?;
        if fence != WriteOutcome::Written {
            tx.rollback().await?;
            return Ok(fence);
        }
        sqlx::query(&format!(
            "UPDATE trials SET status = 'done', lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = {NOW} WHERE job_id = $1 AND trial = $2 AND attempt = $3"
        ))
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .execute(&mut *tx)
        .await?;
        sqlx::query(END_SETTLED_JOB)
            .bind(claim.job_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(WriteOutcome::Written)
    }

    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError> {
        sqlx::query(&format!(
            "UPDATE trials SET lease_owner = NULL, lease_expires_at = {NOW} + $4 \
             WHERE job_id = $1 AND trial = $2 AND attempt = $3 AND status = 'running'"
        ))
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(lease_ms(delay))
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
        let mut tx = self.pool.begin().await?;
        Self::lock_job(&mut tx, claim.job_id).await?;
        if Self::fence(&mut tx, claim).await? != WriteOutcome::Written {
            tx.rollback().await?;
            return Ok(TrialFailure::LeaseLost);
        }
        let row = sqlx::query(&format!(
            "UPDATE trials SET failures = failures + 1, error = $4, lease_owner = NULL, \
             lease_expires_at = NULL, \
             status = CASE WHEN failures + 1 >= $5 THEN 'failed' ELSE 'pending' END, \
             finished_at = CASE WHEN failures + 1 >= $5 THEN {NOW} ELSE NULL END \
             WHERE job_id = $1 AND trial = $2 AND attempt = $3 RETURNING failures, status"
        ))
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(reason)
        .bind(i64::from(max_failures.max(1)))
        .fetch_one(&mut *tx)
        .await?;
        let status: String = row.try_get("status")?;
        let outcome = if status == "failed" {
            sqlx::query(END_SETTLED_JOB)
                .bind(claim.job_id)
                .execute(&mut *tx)
                .await?;
            TrialFailure::Failed
        } else {
            TrialFailure::Retry(row.try_get::<i64, _>("failures")? as u32)
        };
        tx.commit().await?;
        Ok(outcome)
    }

    async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE trials SET status = 'pending', lease_owner = NULL, lease_expires_at = NULL \
             WHERE job_id = $1 AND trial = $2 AND attempt = $3 AND status = 'running'",
        )
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    async fn trial_totals(&self, job_ids: &[i64]) -> Result<Vec<(i64, TrialTotals)>, StoreError> {
        // PostgreSQL's SUM of BIGINT is NUMERIC: cast back.
        let rows = sqlx::query(
            "SELECT job_id, \
             SUM(CASE WHEN status = 'done' THEN 1 ELSE 0 END)::BIGINT AS done, \
             SUM(CASE WHEN status = 'running' THEN 1 ELSE 0 END)::BIGINT AS running, \
             SUM(CASE WHEN status = 'pending' THEN 1 ELSE 0 END)::BIGINT AS pending, \
             SUM(CASE WHEN status = 'cancelled' THEN 1 ELSE 0 END)::BIGINT AS cancelled, \
             SUM(CASE WHEN status = 'failed' THEN 1 ELSE 0 END)::BIGINT AS failed, \
             SUM(generations_done)::BIGINT AS generations_done, \
             SUM(evaluations)::BIGINT AS evaluations, \
             MAX(CASE WHEN best_genome IS NOT NULL THEN best_fitness END) AS best_fitness \
             FROM trials WHERE job_id = ANY($1) GROUP BY job_id",
        )
        .bind(job_ids)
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
             WHERE job_id = $1 AND (generation % $2 = 0 OR generation = $3) \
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
             WHERE job_id = $1 ORDER BY trial, point",
        )
        .bind(job_id)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(front_point_from).collect()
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
            "SELECT status, COUNT(*) AS n, SUM(evaluations)::BIGINT AS e FROM trials GROUP BY status",
        )
        .fetch_all(&self.pool)
        .await?
        {
            let status: String = row.try_get("status")?;
            stats.evaluations += row.try_get::<Option<i64>, _>("e")?.unwrap_or(0) as u64;
            if let Some(status) = TrialStatus::parse(&status) {
                stats.trials.push((status, row.try_get::<i64, _>("n")? as u64));
            }
        }
        let generations: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM generations")
            .fetch_one(&self.pool)
            .await?;
        stats.generations = generations as u64;
        Ok(stats)
    }
}
