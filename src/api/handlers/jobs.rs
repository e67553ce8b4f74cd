//! Jobs: submit (with the job-size and active-job limits), list, read, cancel.

use std::collections::HashMap;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use utoipa::IntoParams;

use super::{job_row, parse_id};
use crate::api::error::{ApiError, ApiJson};
use crate::api::limits::too_large;
use crate::api::query::{ApiQuery, out_of_range};
use crate::api::state::AppState;
use crate::api::views::{JobLinks, JobList, JobView, Progress, RobotView, timestamp};
use crate::problem::{JobRequest, JobSpec};
use crate::store::{CancelOutcome, JobRow, JobStatus, NewJob, TrialTotals, now_ms};

/// Submit a job.
#[utoipa::path(post, path = "/jobs", request_body = crate::api::wire::JobRequestDoc,
    responses((status = 201, body = JobView), (status = 400, body = crate::api::error::ErrorBody),
              (status = 401, body = crate::api::error::ErrorBody), (status = 413, body = crate::api::error::ErrorBody),
              (status = 422, body = crate::api::error::ErrorBody)),
    security(("bearer" = [])))]
pub async fn create_job(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<JobRequest>,
) -> Result<Response, ApiError> {
    // One submission at a time, so two cannot both pass the active-jobs check. A full queue
    // answers 429 before the request is read further, as a rate limit at the door would:
    // what the caller sent, well formed or not, waits for the retry. (Validation is pure and
    // quick, so holding the lock through it costs nothing.)
    let _one_at_a_time = state.submit_lock.lock().await;
    check_active_jobs(&state).await?;
    let seed = rand::random::<u64>() & crate::problem::spec::MAX_SEED;
    let spec = request.validate(seed)?;
    check_job_limits(&state, &spec)?;
    let spec_json = serde_json::to_string(&spec.to_request())
        .map_err(|e| ApiError::Internal(format!("spec does not serialise: {e}")))?;
    let job = state
        .store
        .create_job(&NewJob {
            name: spec.name.clone(),
            summary: spec.summary(),
            spec_json,
            seed: spec.seed,
            trials: spec.trials,
            generations: spec.optimiser.generations(),
            population: spec.optimiser.population(),
        })
        .await?;
    drop(_one_at_a_time);
    state.submitted.notify_waiters();
    tracing::info!(job_id = job.id, summary = %job.summary, "job submitted");
    let trials = state.store.trials(job.id).await?;
    let view = job_view(&state, &job, &TrialTotals::of(&trials))?;
    let location = view.links.this.clone();
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response())
}

/// `GET /jobs`'s query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListJobsQuery {
    /// only jobs with this status
    status: Option<JobStatus>,
    /// page size (default 50)
    #[param(minimum = 1, maximum = 500)]
    limit: Option<u32>,
    /// jobs to skip
    #[param(minimum = 0, maximum = 9_223_372_036_854_775_807_u64)]
    offset: Option<u64>,
}

/// List jobs, newest first.
#[utoipa::path(get, path = "/jobs", params(ListJobsQuery),
    responses((status = 200, body = JobList), (status = 422, body = crate::api::error::ErrorBody)))]
pub async fn list_jobs(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<ListJobsQuery>,
) -> Result<Json<JobList>, ApiError> {
    let status = query.status;
    let limit = query.limit.unwrap_or(50);
    if !(1..=500).contains(&limit) {
        return Err(out_of_range("limit", limit));
    }
    let offset = query.offset.unwrap_or(0);
    if offset > i64::MAX as u64 {
        return Err(ApiError::invalid(
            "offset",
            format!("offset must be at most {}, got {offset}", i64::MAX),
        ));
    }
    let (rows, total) = state.store.list_jobs(status, limit, offset).await?;
    // Every job's trial totals in one query, not one query per job.
    let ids: Vec<i64> = rows.iter().map(|job| job.id).collect();
    let totals: HashMap<i64, TrialTotals> =
        state.store.trial_totals(&ids).await?.into_iter().collect();
    let none = TrialTotals::default();
    let mut jobs = Vec::with_capacity(rows.len());
    for job in &rows {
        jobs.push(job_view(&state, job, totals.get(&job.id).unwrap_or(&none))?);
    }
    Ok(Json(JobList {
        jobs,
        total,
        limit,
        offset,
    }))
}

/// A job with its progress.
#[utoipa::path(get, path = "/jobs/{id}", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = JobView), (status = 404, body = crate::api::error::ErrorBody)))]
pub async fn get_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    let job = job_row(&state, &id).await?;
    let totals = state.store.trial_totals(&[job.id]).await?;
    let totals = totals
        .into_iter()
        .next()
        .map(|(_, t)| t)
        .unwrap_or_default();
    Ok(Json(job_view(&state, &job, &totals)?))
}

/// Cancel a queued or running job (409 when it already finished).
#[utoipa::path(post, path = "/jobs/{id}/cancel", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = JobView), (status = 401, body = crate::api::error::ErrorBody),
              (status = 404, body = crate::api::error::ErrorBody), (status = 409, body = crate::api::error::ErrorBody)),
    security(("bearer" = [])))]
pub async fn cancel_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    let id = parse_id(&id, "job")?;
    match state.store.cancel_job(id).await? {
        CancelOutcome::Cancelled => tracing::info!(job_id = id, "job cancelled"),
        CancelOutcome::NotFound => return Err(ApiError::NotFound(format!("no job with id {id}"))),
        CancelOutcome::AlreadyFinished(status) => {
            return Err(ApiError::Conflict(format!(
                "job {id} is already {} and cannot be cancelled",
                status.as_str()
            )));
        }
    }
    let job = job_row(&state, &id.to_string()).await?;
    let trials = state.store.trials(id).await?;
    Ok(Json(job_view(&state, &job, &TrialTotals::of(&trials))?))
}

fn job_view(state: &AppState, job: &JobRow, totals: &TrialTotals) -> Result<JobView, ApiError> {
    let spec = state.spec(job)?;
    let base = format!("/jobs/{}", job.id);
    Ok(JobView {
        id: job.id,
        name: job.name.clone(),
        summary: job.summary.clone(),
        preset: spec.preset.map(|p| p.name().to_string()),
        status: job.status,
        error: job.error.clone(),
        seed: job.seed,
        trials: job.trials,
        generations: job.generations,
        population: job.population,
        created_at: timestamp(job.created_at),
        started_at: job.started_at.map(timestamp),
        finished_at: job.finished_at.map(timestamp),
        progress: progress(job, totals),
        best_fitness: totals.best_fitness,
        spec: spec.to_request(),
        robot: RobotView::of(&spec.problem.robot),
        warnings: spec.problem.warnings(),
        links: JobLinks {
            best: format!("{base}/best"),
            trials: format!("{base}/trials"),
            generations_csv: format!("{base}/generations.csv"),
            cancel: format!("{base}/cancel"),
            this: base,
        },
    })
}

fn progress(job: &JobRow, totals: &TrialTotals) -> Progress {
    let generations_done = totals.generations_done;
    let generations_total = u64::from(job.trials) * u64::from(job.generations);
    let evaluations = totals.evaluations;
    let elapsed_s = job
        .started_at
        .map(|start| (job.finished_at.unwrap_or_else(now_ms) - start).max(1) as f64 / 1000.0);
    let evaluations_per_s = elapsed_s.map(|s| evaluations as f64 / s);
    let eta_s = match (job.status, elapsed_s) {
        (JobStatus::Queued | JobStatus::Running, Some(s)) if generations_done > 0 => Some(
            generations_total.saturating_sub(generations_done) as f64 * s / generations_done as f64,
        ),
        _ => None,
    };
    Progress {
        trials_done: totals.done,
        trials_running: totals.running,
        trials_pending: totals.pending,
        trials_cancelled: totals.cancelled,
        trials_failed: totals.failed,
        generations_done,
        generations_total,
        fraction: generations_done as f64 / generations_total.max(1) as f64,
        evaluations,
        evaluations_per_s,
        eta_s,
    }
}

/// The job-size limits of a valid spec: evaluations, recorded rows, genes and steps.
fn check_job_limits(state: &AppState, spec: &JobSpec) -> Result<(), ApiError> {
    let limits = &state.limits;
    let evaluations = u64::from(spec.trials)
        * u64::from(spec.optimiser.generations())
        * u64::from(spec.optimiser.population());
    if evaluations > limits.max_evaluations_per_job {
        return Err(too_large(
            "trials",
            "max_evaluations_per_job",
            limits.max_evaluations_per_job,
            evaluations,
            "trials × ga.generations × ga.population",
        ));
    }
    if spec.record_evaluations && evaluations > limits.max_recorded_evaluations {
        return Err(too_large(
            "record_evaluations",
            "max_recorded_evaluations",
            limits.max_recorded_evaluations,
            evaluations,
            "the evaluation rows to record (trials × ga.generations × ga.population)",
        ));
    }
    for (field, steps) in [
        ("problem.hip_steps", spec.problem.hip_steps),
        ("problem.knee_steps", spec.problem.knee_steps),
    ] {
        if steps > limits.max_steps {
            return Err(too_large(
                field,
                "max_steps",
                u64::from(limits.max_steps),
                u64::from(steps),
                "the current steps per motor",
            ));
        }
    }
    let genes = spec.problem.free_names().len() as u64;
    if genes > u64::from(limits.max_genes) {
        return Err(too_large(
            "problem.genes",
            "max_genes",
            u64::from(limits.max_genes),
            genes,
            "the number of free genes",
        ));
    }
    Ok(())
}

/// Refuse a submission while `max_active_jobs` jobs are queued or running: 429.
async fn check_active_jobs(state: &AppState) -> Result<(), ApiError> {
    let (_, queued) = state.store.list_jobs(Some(JobStatus::Queued), 1, 0).await?;
    let (_, running) = state
        .store
        .list_jobs(Some(JobStatus::Running), 1, 0)
        .await?;
    let active = queued + running;
    let limit = state.limits.max_active_jobs;
    if active >= limit {
        return Err(ApiError::TooManyJobs(format!(
            "{active} jobs are queued or running, the limit max_active_jobs = {limit} (serve \
             --max-active-jobs, EVOJUMP_MAX_ACTIVE_JOBS); retry when one ends"
        )));
    }
    Ok(())
}
