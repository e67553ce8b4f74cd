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
//! trial waits for it instead of deadlocking (`tests/service/store.rs` races them).
//!
//! The reads and the statements whose text both engines share are in `store::sql`; this
//! file holds what PostgreSQL does its own way: the row locks, `SKIP LOCKED` claims, the
//! database clock, multi-row inserts and `= ANY` over an array of ids.

use std::str::FromStr;
use std::sync::LazyLock;
use std::time::Duration;

use async_trait::async_trait;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions};
use sqlx::{PgPool, Postgres, QueryBuilder, Row};

use super::sql::{self, Clock, Reads, genome_json, lease_ms};
use super::{
    CancelOutcome, Claim, GenerationWrite, JobRow, NewJob, Store, StoreError, TrialFailure,
    TrialTotals, WriteOutcome,
};

/// The database clock in Unix milliseconds.
const NOW: &str = "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::BIGINT";

/// Statements' "now": the database's clock.
const CLOCK: Clock = Clock::Database(NOW);

static END_SETTLED_JOB: LazyLock<String> = LazyLock::new(|| sql::end_settled_job(NOW));

/// The PostgreSQL store.
#[derive(Debug, Clone)]
pub struct PostgresStore {
    pool: PgPool,
}

type Shared<'p> = Reads<'p, Postgres>;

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
        let row = sqlx::query(&format!("{} FOR UPDATE OF t", sql::FENCE))
            .bind(claim.job_id)
            .bind(i64::from(claim.trial))
            .fetch_optional(&mut *tx)
            .await?;
        let row = row
            .map(|row| -> Result<_, StoreError> {
                Ok((row.try_get(0)?, row.try_get(1)?, row.try_get(2)?))
            })
            .transpose()?;
        Ok(sql::fence_outcome(row, claim))
    }
}

#[async_trait]
impl Store for PostgresStore {
    sql::shared_reads!();

    async fn create_job(&self, job: &NewJob) -> Result<JobRow, StoreError> {
        let mut tx = self.pool.begin().await?;
        let row = sqlx::query(&format!(
            "INSERT INTO jobs (name, summary, spec, seed, trials, generations, population, \
             created_at) VALUES ($1, $2, $3, $4, $5, $6, $7, {NOW}) RETURNING {}",
            sql::JOB_COLUMNS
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
        let created = Shared::job_from(&row)?;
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

    async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError> {
        let mut tx = self.pool.begin().await?;
        let outcome = Shared::cancel_job(&mut tx, CLOCK, id, " FOR UPDATE").await?;
        if outcome == CancelOutcome::Cancelled {
            tx.commit().await?;
        }
        Ok(outcome)
    }

    async fn fail_job(&self, id: i64, error: &str) -> Result<(), StoreError> {
        let mut tx = self.pool.begin().await?;
        Shared::finish_job(&mut tx, CLOCK, id, "failed", Some(error)).await?;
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
        let lease = Reads(&self.pool)
            .set_lease(claim, CLOCK, lease_ms(lease), false)
            .await?;
        Ok(lease.rows_affected() == 1)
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
        let mut rows = QueryBuilder::new(sql::INSERT_GENERATIONS);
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
            sqlx::query(sql::DELETE_FRONT)
                .bind(claim.job_id)
                .bind(i64::from(claim.trial))
                .execute(&mut *tx)
                .await?;
            // 7 binds per row; FRONT_CAP rows fit one statement.
            if !front.is_empty() {
                let mut insert = QueryBuilder::new(sql::INSERT_FRONT_POINTS);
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
        sqlx::query(sql::UPSERT_CHECKPOINT)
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
                let mut insert = QueryBuilder::new(sql::INSERT_EVALUATIONS);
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
        sqlx::query(&sql::complete_trial(NOW))
            .bind(claim.job_id)
            .bind(i64::from(claim.trial))
            .bind(i64::from(claim.attempt))
            .execute(&mut *tx)
            .await?;
        sqlx::query(&END_SETTLED_JOB)
            .bind(claim.job_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(WriteOutcome::Written)
    }

    async fn defer_trial(&self, claim: &Claim, delay: Duration) -> Result<(), StoreError> {
        Reads(&self.pool)
            .set_lease(claim, CLOCK, lease_ms(delay), true)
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
        let row = sqlx::query(&sql::count_failure(NOW))
            .bind(claim.job_id)
            .bind(i64::from(claim.trial))
            .bind(i64::from(claim.attempt))
            .bind(reason)
            .bind(i64::from(max_failures.max(1)))
            .fetch_one(&mut *tx)
            .await?;
        let status: String = row.try_get("status")?;
        let outcome = if status == "failed" {
            sqlx::query(&END_SETTLED_JOB)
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
        Reads(&self.pool).release_trial(claim).await
    }

    async fn trial_totals(&self, job_ids: &[i64]) -> Result<Vec<(i64, TrialTotals)>, StoreError> {
        let rows = sqlx::query(&format!(
            "SELECT {} FROM trials WHERE job_id = ANY($1) GROUP BY job_id",
            sql::TRIAL_TOTALS_COLUMNS
        ))
        .bind(job_ids)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(Shared::totals_from).collect()
    }
}
