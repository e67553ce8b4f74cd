//! The SQL both backends share, written once: the column lists, the statements whose text
//! is the same on both engines, the reads ([`Reads`], generic over sqlx's [`Database`]) and
//! the row decoders. Both schemas store every integer as a 64-bit integer and name every
//! column alike, so one decoder serves both.
//!
//! Placeholders are written `$N`: PostgreSQL's own, and one of SQLite's that sqlx binds by
//! its number. The SQLite writer connection (rusqlite) binds by position, so the statements
//! it runs get `?N` instead ([`rusqlite_style`]). Where the engines differ — the clock a
//! statement reads ([`Clock`]), locks, upserts, how a list of ids is passed — the backends
//! say so themselves.

use sqlx::{ColumnIndex, Database, Decode, Encode, Executor, IntoArguments, Pool, Row, Type};

use super::{
    Claim, FrontPoint, GenerationRecord, GenerationRow, JobRow, JobStatus, Mode, Series,
    StoreError, StoreStats, StoredCheckpoint, TrialRow, TrialStatus, TrialTotals, WriteOutcome,
};

/// A job row's columns, in [`JobRow`]'s order.
pub(crate) const JOB_COLUMNS: &str = "id, name, summary, spec, seed, trials, generations, \
    population, status, error, created_at, started_at, finished_at";

/// A trial row's columns, in [`TrialRow`]'s order.
pub(crate) const TRIAL_COLUMNS: &str = "job_id, trial, status, lease_owner, lease_expires_at, \
    attempt, generations_done, evaluations, best_fitness, best_genome, best_generation, \
    started_at, finished_at, failures, error, hypervolume";

/// A generation row's columns as read.
const GENERATION_COLUMNS: &str = "trial, generation, best_fitness, mean_fitness, \
    worst_fitness, diversity, mode, p_c, p_m, sigma, best_genome, evaluations, front_size, \
    hypervolume, created_at";

/// The columns of [`Store::trial_totals`](super::Store::trial_totals), one row per job
/// (sums cast to `BIGINT`: PostgreSQL's sum of a `BIGINT` is a `NUMERIC`; SQLite's sum of
/// integers is an integer already).
pub(crate) const TRIAL_TOTALS_COLUMNS: &str = "job_id, \
    CAST(SUM(CASE WHEN status = 'done' THEN 1 ELSE 0 END) AS BIGINT) AS done, \
    CAST(SUM(CASE WHEN status = 'running' THEN 1 ELSE 0 END) AS BIGINT) AS running, \
    CAST(SUM(CASE WHEN status = 'pending' THEN 1 ELSE 0 END) AS BIGINT) AS pending, \
    CAST(SUM(CASE WHEN status = 'cancelled' THEN 1 ELSE 0 END) AS BIGINT) AS cancelled, \
    CAST(SUM(CASE WHEN status = 'failed' THEN 1 ELSE 0 END) AS BIGINT) AS failed, \
    CAST(SUM(generations_done) AS BIGINT) AS generations_done, \
    CAST(SUM(evaluations) AS BIGINT) AS evaluations, \
    MAX(CASE WHEN best_genome IS NOT NULL THEN best_fitness END) AS best_fitness";

/// The start of a generation rows' insert (the values follow: 16 a row).
pub(crate) const INSERT_GENERATIONS: &str = "INSERT INTO generations (job_id, trial, \
    generation, best_fitness, mean_fitness, worst_fitness, diversity, mode, p_c, p_m, sigma, \
    best_genome, evaluations, created_at, front_size, hypervolume) ";

/// The start of a front points' insert (the values follow: 7 a row).
pub(crate) const INSERT_FRONT_POINTS: &str =
    "INSERT INTO front_points (job_id, trial, point, generation, genome, fitness, cost) ";

/// The start of an evaluations' insert (the values follow: 6 a row).
pub(crate) const INSERT_EVALUATIONS: &str =
    "INSERT INTO evaluations (job_id, trial, generation, individual, genome, fitness) ";

/// Drop a trial's stored front ($1 = job, $2 = trial), before its replacement is inserted.
pub(crate) const DELETE_FRONT: &str = "DELETE FROM front_points WHERE job_id = $1 AND trial = $2";

/// Replace a trial's checkpoint: $1 = job, $2 = trial, $3 = generations done, $4 = state,
/// $5 = format.
pub(crate) const UPSERT_CHECKPOINT: &str = "INSERT INTO checkpoints (job_id, trial, \
    generation, state, format) VALUES ($1, $2, $3, $4, $5) ON CONFLICT (job_id, trial) DO \
    UPDATE SET generation = excluded.generation, state = excluded.state, format = excluded.format";

/// A trial's status and attempt and its job's status, for the fence ($1 = job, $2 = trial):
/// see [`fence_outcome`].
pub(crate) const FENCE: &str = "SELECT t.status, t.attempt, j.status FROM trials t \
    JOIN jobs j ON j.id = t.job_id WHERE t.job_id = $1 AND t.trial = $2";

/// Give a lease back: the trial is pending again; fenced ($1 = job, $2 = trial,
/// $3 = attempt).
pub(crate) const RELEASE_TRIAL: &str = "UPDATE trials SET status = 'pending', \
    lease_owner = NULL, lease_expires_at = NULL \
    WHERE job_id = $1 AND trial = $2 AND attempt = $3 AND status = 'running'";

/// Mark a fully written trial done ($1 = job, $2 = trial, $3 = attempt); `now` is the
/// statement's time ([`Clock::sql`]).
pub(crate) fn complete_trial(now: &str) -> String {
    format!(
        "UPDATE trials SET status = 'done', lease_owner = NULL, lease_expires_at = NULL, \
         finished_at = {now} WHERE job_id = $1 AND trial = $2 AND attempt = $3"
    )
}

/// Count a fatal end of a claim and keep its reason: the trial is pending again, or
/// `failed` once it has had $5 such ends ($1 = job, $2 = trial, $3 = attempt, $4 = reason);
/// returns the failures so far and the new status. `now` as in [`complete_trial`].
pub(crate) fn count_failure(now: &str) -> String {
    format!(
        "UPDATE trials SET failures = failures + 1, error = $4, lease_owner = NULL, \
         lease_expires_at = NULL, \
         status = CASE WHEN failures + 1 >= $5 THEN 'failed' ELSE 'pending' END, \
         finished_at = CASE WHEN failures + 1 >= $5 THEN {now} ELSE NULL END \
         WHERE job_id = $1 AND trial = $2 AND attempt = $3 RETURNING failures, status"
    )
}

/// End a job none of whose trials is pending or running any more: `failed` (naming the
/// first failed trial's reason and how many failed) if any trial failed, else `done`.
/// $1 = job; `now` as in [`complete_trial`]. PostgreSQL runs it with the job row locked.
pub(crate) fn end_settled_job(now: &str) -> String {
    format!(
        "UPDATE jobs SET \
         status = CASE WHEN EXISTS (SELECT 1 FROM trials WHERE job_id = $1 AND status = 'failed') \
             THEN 'failed' ELSE 'done' END, \
         error = (SELECT 'trial ' || t.trial || ' failed: ' || COALESCE(t.error, 'no reason') \
             || ' (' || (SELECT COUNT(*) FROM trials f WHERE f.job_id = $1 AND f.status = 'failed') \
             || ' of ' || jobs.trials || ' trials failed)' \
             FROM trials t WHERE t.job_id = $1 AND t.status = 'failed' ORDER BY t.trial LIMIT 1), \
         finished_at = {now} \
         WHERE id = $1 AND status IN ('queued', 'running') \
         AND NOT EXISTS (SELECT 1 FROM trials WHERE job_id = $1 AND status IN ('pending', 'running'))"
    )
}

/// A statement for the SQLite writer connection: `$N` placeholders as `?N` (rusqlite binds
/// by position; SQLite numbers `$N` by first appearance, `?N` by N).
pub(crate) fn rusqlite_style(sql: &str) -> String {
    sql.replace('$', "?")
}

/// Where a statement's "now" comes from: the engines differ here.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Clock {
    /// The database server's clock, as SQL (PostgreSQL: the workers' clocks need not
    /// agree).
    Database(&'static str),
    /// A time (Unix ms) the caller read, bound as a parameter (SQLite: one host).
    Bound(i64),
}

impl Clock {
    /// "Now" in a statement whose `now` would be parameter `$n`.
    pub(crate) fn sql(self, n: usize) -> String {
        match self {
            Clock::Database(now) => now.to_string(),
            Clock::Bound(_) => format!("${n}"),
        }
    }

    /// `lease_ms` from now in a statement whose value would be parameter `$n`, and the
    /// value to bind there (the lease, or the expiry).
    pub(crate) fn plus(self, n: usize, lease_ms: i64) -> (String, i64) {
        match self {
            Clock::Database(now) => (format!("{now} + ${n}"), lease_ms),
            Clock::Bound(now) => (format!("${n}"), now + lease_ms),
        }
    }
}

/// What the fence read ([`FENCE`]: trial status, attempt, job status, or no such trial)
/// says of a write under `claim`: written (the lease holds), cancelled (the job was
/// cancelled or failed) or lease lost.
pub(crate) fn fence_outcome(row: Option<(String, i64, String)>, claim: &Claim) -> WriteOutcome {
    match row {
        None => WriteOutcome::LeaseLost,
        Some((_, _, job)) if job == "cancelled" || job == "failed" => WriteOutcome::Cancelled,
        Some((trial, attempt, _)) if trial != "running" || attempt != i64::from(claim.attempt) => {
            WriteOutcome::LeaseLost
        }
        Some(_) => WriteOutcome::Written,
    }
}

/// A lease as stored: milliseconds, saturated.
pub(crate) fn lease_ms(lease: std::time::Duration) -> i64 {
    lease.as_millis().min(i64::MAX as u128) as i64
}

pub(crate) fn mode_from(text: &str) -> Result<Mode, StoreError> {
    match text {
        "explore" => Ok(Mode::Explore),
        "exploit" => Ok(Mode::Exploit),
        other => Err(StoreError::Corrupt(format!("unknown GA mode {other:?}"))),
    }
}

pub(crate) fn genome_from(text: &str) -> Result<Vec<f64>, StoreError> {
    serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("genome JSON: {e}")))
}

pub(crate) fn genome_json(genome: &[f64]) -> String {
    // A Vec<f64> of finite numbers always serialises.
    serde_json::to_string(genome).unwrap_or_else(|_| "[]".to_string())
}

fn job_status(text: &str) -> Result<JobStatus, StoreError> {
    JobStatus::parse(text).ok_or_else(|| StoreError::Corrupt(format!("job status {text:?}")))
}

/// The reads and the few writes whose SQL is the same on both engines, on a backend's pool,
/// and the row decoders. The bounds say what sqlx must offer for the types the store binds
/// and decodes; SQLite and PostgreSQL offer all of them.
pub(crate) struct Reads<'p, DB: Database>(pub(crate) &'p Pool<DB>);

impl<DB> Reads<'_, DB>
where
    DB: Database,
    for<'c> &'c mut DB::Connection: Executor<'c, Database = DB>,
    for<'q> DB::Arguments<'q>: IntoArguments<'q, DB>,
    for<'n> &'n str: ColumnIndex<DB::Row>,
    i64: Type<DB> + for<'q> Encode<'q, DB> + for<'r> Decode<'r, DB>,
    Option<i64>: for<'q> Encode<'q, DB>,
    f64: Type<DB> + for<'r> Decode<'r, DB>,
    String: Type<DB> + for<'r> Decode<'r, DB>,
    for<'q> &'q str: Type<DB> + Encode<'q, DB>,
    for<'q> Option<&'q str>: Encode<'q, DB>,
{
    /// [`Store::ping`](super::Store::ping).
    pub(crate) async fn ping(&self) -> Result<(), StoreError> {
        sqlx::query("SELECT 1").execute(self.0).await?;
        Ok(())
    }

    /// [`Store::job`](super::Store::job).
    pub(crate) async fn job(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        let row = sqlx::query(&format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1"))
            .bind(id)
            .fetch_optional(self.0)
            .await?;
        row.as_ref().map(Self::job_from).transpose()
    }

    /// [`Store::list_jobs`](super::Store::list_jobs).
    pub(crate) async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        offset: u64,
    ) -> Result<(Vec<JobRow>, u64), StoreError> {
        let status = status.map(JobStatus::as_str);
        let rows = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE (CAST($1 AS TEXT) IS NULL OR status = $1) \
             ORDER BY id DESC LIMIT $2 OFFSET $3"
        ))
        .bind(status)
        .bind(i64::from(limit))
        .bind(offset.min(i64::MAX as u64) as i64)
        .fetch_all(self.0)
        .await?;
        let total: i64 = sqlx::query(
            "SELECT COUNT(*) AS n FROM jobs WHERE (CAST($1 AS TEXT) IS NULL OR status = $1)",
        )
        .bind(status)
        .fetch_one(self.0)
        .await?
        .try_get("n")?;
        let jobs = rows.iter().map(Self::job_from).collect::<Result<_, _>>()?;
        Ok((jobs, total as u64))
    }

    /// [`Store::trials`](super::Store::trials).
    pub(crate) async fn trials(&self, job_id: i64) -> Result<Vec<TrialRow>, StoreError> {
        let rows = sqlx::query(&format!(
            "SELECT {TRIAL_COLUMNS} FROM trials WHERE job_id = $1 ORDER BY trial"
        ))
        .bind(job_id)
        .fetch_all(self.0)
        .await?;
        rows.iter().map(Self::trial_from).collect()
    }

    /// [`Store::generations`](super::Store::generations).
    pub(crate) async fn generations(
        &self,
        job_id: i64,
        trial: Option<u32>,
        after: Option<u32>,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let rows = sqlx::query(&format!(
            "SELECT {GENERATION_COLUMNS} FROM generations \
             WHERE job_id = $1 AND (CAST($2 AS BIGINT) IS NULL OR trial = $2) \
             AND (CAST($3 AS BIGINT) IS NULL OR generation > $3) ORDER BY trial, generation"
        ))
        .bind(job_id)
        .bind(trial.map(i64::from))
        .bind(after.map(i64::from))
        .fetch_all(self.0)
        .await?;
        rows.iter().map(Self::generation_from).collect()
    }

    /// [`Store::generations_page`](super::Store::generations_page): by key, never by
    /// offset.
    pub(crate) async fn generations_page(
        &self,
        job_id: i64,
        after: Option<(u32, u32)>,
        limit: u32,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let (trial, generation) = after.map_or((-1, -1), |(t, k)| (i64::from(t), i64::from(k)));
        let rows = sqlx::query(&format!(
            "SELECT {GENERATION_COLUMNS} FROM generations \
             WHERE job_id = $1 AND (trial, generation) > ($2, $3) \
             ORDER BY trial, generation LIMIT $4"
        ))
        .bind(job_id)
        .bind(trial)
        .bind(generation)
        .bind(i64::from(limit))
        .fetch_all(self.0)
        .await?;
        rows.iter().map(Self::generation_from).collect()
    }

    /// [`Store::checkpoint`](super::Store::checkpoint).
    pub(crate) async fn checkpoint(
        &self,
        job_id: i64,
        trial: u32,
    ) -> Result<Option<StoredCheckpoint>, StoreError> {
        let row = sqlx::query(
            "SELECT generation, format, state FROM checkpoints WHERE job_id = $1 AND trial = $2",
        )
        .bind(job_id)
        .bind(i64::from(trial))
        .fetch_optional(self.0)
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

    /// [`Store::series`](super::Store::series).
    pub(crate) async fn series(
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
        .fetch_all(self.0)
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

    /// [`Store::front_points`](super::Store::front_points).
    pub(crate) async fn front_points(
        &self,
        job_id: i64,
    ) -> Result<Vec<(u32, FrontPoint)>, StoreError> {
        let rows = sqlx::query(
            "SELECT trial, point, generation, genome, fitness, cost FROM front_points \
             WHERE job_id = $1 ORDER BY trial, point",
        )
        .bind(job_id)
        .fetch_all(self.0)
        .await?;
        rows.iter().map(Self::front_point_from).collect()
    }

    /// [`Store::stats`](super::Store::stats).
    pub(crate) async fn stats(&self) -> Result<StoreStats, StoreError> {
        let mut stats = StoreStats::default();
        let jobs = sqlx::query("SELECT status, COUNT(*) AS n FROM jobs GROUP BY status")
            .fetch_all(self.0)
            .await?;
        for row in jobs {
            let status: String = row.try_get("status")?;
            if let Some(status) = JobStatus::parse(&status) {
                stats
                    .jobs
                    .push((status, row.try_get::<i64, _>("n")? as u64));
            }
        }
        let trials = sqlx::query(
            "SELECT status, COUNT(*) AS n, CAST(SUM(evaluations) AS BIGINT) AS e FROM trials \
             GROUP BY status",
        )
        .fetch_all(self.0)
        .await?;
        for row in trials {
            let status: String = row.try_get("status")?;
            stats.evaluations += row.try_get::<Option<i64>, _>("e")?.unwrap_or(0) as u64;
            if let Some(status) = TrialStatus::parse(&status) {
                stats
                    .trials
                    .push((status, row.try_get::<i64, _>("n")? as u64));
            }
        }
        let generations: i64 = sqlx::query("SELECT COUNT(*) AS n FROM generations")
            .fetch_one(self.0)
            .await?
            .try_get("n")?;
        stats.generations = generations as u64;
        Ok(stats)
    }

    /// [`Store::release_trial`](super::Store::release_trial); fenced.
    pub(crate) async fn release_trial(&self, claim: &Claim) -> Result<(), StoreError> {
        sqlx::query(RELEASE_TRIAL)
            .bind(claim.job_id)
            .bind(i64::from(claim.trial))
            .bind(i64::from(claim.attempt))
            .execute(self.0)
            .await?;
        Ok(())
    }

    /// Set a running trial's lease to expire `lease_ms` from `clock`'s now (a heartbeat),
    /// or also drop its owner (`clear_owner`: a deferred trial); fenced: one row is
    /// affected when the lease still held.
    pub(crate) async fn set_lease(
        &self,
        claim: &Claim,
        clock: Clock,
        lease_ms: i64,
        clear_owner: bool,
    ) -> Result<DB::QueryResult, StoreError> {
        let (expires, value) = clock.plus(4, lease_ms);
        let owner = if clear_owner {
            "lease_owner = NULL, "
        } else {
            ""
        };
        let done = sqlx::query(&format!(
            "UPDATE trials SET {owner}lease_expires_at = {expires} \
             WHERE job_id = $1 AND trial = $2 AND attempt = $3 AND status = 'running'"
        ))
        .bind(claim.job_id)
        .bind(i64::from(claim.trial))
        .bind(i64::from(claim.attempt))
        .bind(value)
        .execute(self.0)
        .await?;
        Ok(done)
    }

    /// End a queued or running job with `status` (and `error`, when given) and cancel its
    /// unfinished trials, inside the caller's transaction `tx`.
    pub(crate) async fn finish_job(
        tx: &mut DB::Connection,
        clock: Clock,
        id: i64,
        status: &str,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        let end_job = format!(
            "UPDATE jobs SET status = $2, error = COALESCE($3, error), finished_at = {} \
             WHERE id = $1 AND status IN ('queued', 'running')",
            clock.sql(4)
        );
        let mut query = sqlx::query(&end_job).bind(id).bind(status).bind(error);
        if let Clock::Bound(now) = clock {
            query = query.bind(now);
        }
        query.execute(&mut *tx).await?;
        let cancel_trials = format!(
            "UPDATE trials SET status = 'cancelled', lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = {} WHERE job_id = $1 AND status IN ('pending', 'running')",
            clock.sql(2)
        );
        let mut query = sqlx::query(&cancel_trials).bind(id);
        if let Clock::Bound(now) = clock {
            query = query.bind(now);
        }
        query.execute(&mut *tx).await?;
        Ok(())
    }

    /// Cancel a job, inside the caller's write transaction `tx` (PostgreSQL locks the job's
    /// row first: `lock`).
    pub(crate) async fn cancel_job(
        tx: &mut DB::Connection,
        clock: Clock,
        id: i64,
        lock: &str,
    ) -> Result<super::CancelOutcome, StoreError> {
        let row = sqlx::query(&format!("SELECT status FROM jobs WHERE id = $1{lock}"))
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(row) = row else {
            return Ok(super::CancelOutcome::NotFound);
        };
        let status = job_status(&row.try_get::<String, _>("status")?)?;
        if status.is_finished() {
            return Ok(super::CancelOutcome::AlreadyFinished(status));
        }
        Self::finish_job(tx, clock, id, "cancelled", None).await?;
        Ok(super::CancelOutcome::Cancelled)
    }

    /// One row of [`TRIAL_TOTALS_COLUMNS`].
    pub(crate) fn totals_from(row: &DB::Row) -> Result<(i64, TrialTotals), StoreError> {
        let count = |name: &str| -> Result<u64, StoreError> {
            Ok(row.try_get::<Option<i64>, _>(name)?.unwrap_or(0).max(0) as u64)
        };
        Ok((
            row.try_get("job_id")?,
            TrialTotals {
                done: count("done")? as u32,
                running: count("running")? as u32,
                pending: count("pending")? as u32,
                cancelled: count("cancelled")? as u32,
                failed: count("failed")? as u32,
                generations_done: count("generations_done")?,
                evaluations: count("evaluations")?,
                best_fitness: row.try_get("best_fitness")?,
            },
        ))
    }

    /// One row of [`JOB_COLUMNS`].
    pub(crate) fn job_from(row: &DB::Row) -> Result<JobRow, StoreError> {
        Ok(JobRow {
            id: row.try_get("id")?,
            name: row.try_get("name")?,
            summary: row.try_get("summary")?,
            spec_json: row.try_get("spec")?,
            seed: row.try_get::<i64, _>("seed")? as u64,
            trials: row.try_get::<i64, _>("trials")? as u32,
            generations: row.try_get::<i64, _>("generations")? as u32,
            population: row.try_get::<i64, _>("population")? as u32,
            status: job_status(&row.try_get::<String, _>("status")?)?,
            error: row.try_get("error")?,
            created_at: row.try_get("created_at")?,
            started_at: row.try_get("started_at")?,
            finished_at: row.try_get("finished_at")?,
        })
    }

    /// One row of [`TRIAL_COLUMNS`].
    fn trial_from(row: &DB::Row) -> Result<TrialRow, StoreError> {
        let status: String = row.try_get("status")?;
        let best_genome: Option<String> = row.try_get("best_genome")?;
        Ok(TrialRow {
            job_id: row.try_get("job_id")?,
            trial: row.try_get::<i64, _>("trial")? as u32,
            status: TrialStatus::parse(&status)
                .ok_or_else(|| StoreError::Corrupt(format!("trial status {status:?}")))?,
            lease_owner: row.try_get("lease_owner")?,
            lease_expires_at: row.try_get("lease_expires_at")?,
            attempt: row.try_get::<i64, _>("attempt")? as u32,
            generations_done: row.try_get::<i64, _>("generations_done")? as u32,
            evaluations: row.try_get::<i64, _>("evaluations")? as u64,
            best_fitness: row.try_get("best_fitness")?,
            best_genome: best_genome.as_deref().map(genome_from).transpose()?,
            best_generation: row
                .try_get::<Option<i64>, _>("best_generation")?
                .map(|g| g as u32),
            started_at: row.try_get("started_at")?,
            finished_at: row.try_get("finished_at")?,
            failures: row.try_get::<i64, _>("failures")? as u32,
            error: row.try_get("error")?,
            hypervolume: row.try_get("hypervolume")?,
        })
    }

    /// One row of [`GENERATION_COLUMNS`].
    fn generation_from(row: &DB::Row) -> Result<GenerationRow, StoreError> {
        let mode: String = row.try_get("mode")?;
        let genome: String = row.try_get("best_genome")?;
        Ok(GenerationRow {
            trial: row.try_get::<i64, _>("trial")? as u32,
            record: GenerationRecord {
                generation: row.try_get::<i64, _>("generation")? as u32,
                best_fitness: row.try_get("best_fitness")?,
                mean_fitness: row.try_get("mean_fitness")?,
                worst_fitness: row.try_get("worst_fitness")?,
                diversity: row.try_get("diversity")?,
                mode: mode_from(&mode)?,
                p_c: row.try_get("p_c")?,
                p_m: row.try_get("p_m")?,
                sigma: row.try_get("sigma")?,
                best_genome: genome_from(&genome)?,
                evaluations: row.try_get::<i64, _>("evaluations")? as u64,
                front_size: row
                    .try_get::<Option<i64>, _>("front_size")?
                    .map(|n| n as u32),
                hypervolume: row.try_get("hypervolume")?,
            },
            created_at: row.try_get("created_at")?,
        })
    }

    /// One row of a trial's front.
    fn front_point_from(row: &DB::Row) -> Result<(u32, FrontPoint), StoreError> {
        let genome: String = row.try_get("genome")?;
        Ok((
            row.try_get::<i64, _>("trial")? as u32,
            FrontPoint {
                genome: genome_from(&genome)?,
                fitness: row.try_get("fitness")?,
                cost: row.try_get("cost")?,
                generation: row.try_get::<i64, _>("generation")? as u32,
            },
        ))
    }
}

/// The [`Store`](super::Store) methods whose SQL both backends share, each a call of
/// [`Reads`] on the backend's `pool`: expanded inside each backend's `#[async_trait] impl
/// Store`. They are written in the form `async_trait` gives a trait's methods (a boxed
/// `Send` future), because it does not look inside a macro's call.
macro_rules! shared_reads {
    () => {
        $crate::store::sql::shared_reads! {
            ping() -> ();
            job(id: i64) -> Option<$crate::store::JobRow>;
            list_jobs(status: Option<$crate::store::JobStatus>, limit: u32, offset: u64)
                -> (Vec<$crate::store::JobRow>, u64);
            trials(job_id: i64) -> Vec<$crate::store::TrialRow>;
            generations(job_id: i64, trial: Option<u32>, after: Option<u32>)
                -> Vec<$crate::store::GenerationRow>;
            generations_page(job_id: i64, after: Option<(u32, u32)>, limit: u32)
                -> Vec<$crate::store::GenerationRow>;
            checkpoint(job_id: i64, trial: u32) -> Option<$crate::store::StoredCheckpoint>;
            series(job_id: i64, series: $crate::store::Series, every: u32, last: u32)
                -> Vec<(u32, u32, u64, f64)>;
            front_points(job_id: i64) -> Vec<(u32, $crate::store::FrontPoint)>;
            stats() -> $crate::store::StoreStats;
        }
    };
    ($($name:ident($($arg:ident: $type:ty),*) -> $out:ty;)*) => {
        $(
            fn $name<'life0, 'async_trait>(
                &'life0 self,
                $($arg: $type),*
            ) -> ::std::pin::Pin<Box<
                dyn ::std::future::Future<Output = Result<$out, $crate::store::StoreError>>
                    + Send
                    + 'async_trait,
            >>
            where
                'life0: 'async_trait,
                Self: 'async_trait,
            {
                Box::pin(async move {
                    $crate::store::sql::Reads(&self.pool).$name($($arg),*).await
                })
            }
        )*
    };
}
pub(crate) use shared_reads;
