//! The route handlers: parse at the edge, ask the store, shape the answer.

use std::collections::HashMap;
use std::fmt::Write as _;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::AppState;
use super::error::{ApiError, ApiJson};
use super::views::*;
use crate::cli::{TRAJECTORY_COLUMNS, trajectory_row};
use crate::model::{Leg, Robot, Trajectory};
use crate::problem::{Evaluation, JobRequest, JobSpec, JumpMode};
use crate::store::{CancelOutcome, JobRow, JobStatus, NewJob, TrialRow, TrialStatus, now_ms};

type Params = Query<HashMap<String, String>>;

fn parse_id(text: &str, what: &str) -> Result<i64, ApiError> {
    text.parse::<i64>()
        .map_err(|_| ApiError::NotFound(format!("no {what} with id {text:?}")))
}

fn query_number<T: std::str::FromStr>(
    params: &HashMap<String, String>,
    name: &str,
    rule: &str,
) -> Result<Option<T>, ApiError> {
    match params.get(name) {
        None => Ok(None),
        Some(text) => text
            .parse::<T>()
            .map(Some)
            .map_err(|_| ApiError::invalid(name, format!("{name} must be {rule}, got {text:?}"))),
    }
}

async fn job_row(state: &AppState, id: &str) -> Result<JobRow, ApiError> {
    let id = parse_id(id, "job")?;
    state
        .store
        .job(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))
}

fn progress(job: &JobRow, trials: &[TrialRow]) -> Progress {
    let count = |status: TrialStatus| trials.iter().filter(|t| t.status == status).count() as u32;
    let generations_done: u64 = trials.iter().map(|t| u64::from(t.generations_done)).sum();
    let generations_total = u64::from(job.trials) * u64::from(job.generations);
    let evaluations: u64 = trials.iter().map(|t| t.evaluations).sum();
    let elapsed_s = job
        .started_at
        .map(|start| (job.finished_at.unwrap_or_else(now_ms) - start).max(1) as f64 / 1000.0);
    let evaluations_per_s = elapsed_s.map(|s| evaluations as f64 / s);
    let eta_s = match (job.status, elapsed_s) {
        (JobStatus::Queued | JobStatus::Running, Some(s)) if generations_done > 0 => {
            Some((generations_total - generations_done) as f64 * s / generations_done as f64)
        }
        _ => None,
    };
    Progress {
        trials_done: count(TrialStatus::Done),
        trials_running: count(TrialStatus::Running),
        trials_pending: count(TrialStatus::Pending),
        trials_cancelled: count(TrialStatus::Cancelled),
        generations_done,
        generations_total,
        fraction: generations_done as f64 / generations_total.max(1) as f64,
        evaluations,
        evaluations_per_s,
        eta_s,
    }
}

fn best_trial(trials: &[TrialRow]) -> Option<&TrialRow> {
    trials
        .iter()
        .filter(|t| t.best_fitness.is_some() && t.best_genome.is_some())
        .max_by(|a, b| {
            let (fa, fb) = (
                a.best_fitness.unwrap_or(f64::NEG_INFINITY),
                b.best_fitness.unwrap_or(f64::NEG_INFINITY),
            );
            fa.total_cmp(&fb).then(b.trial.cmp(&a.trial))
        })
}

fn job_view(state: &AppState, job: &JobRow, trials: &[TrialRow]) -> Result<JobView, ApiError> {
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
        progress: progress(job, trials),
        best_fitness: best_trial(trials).and_then(|t| t.best_fitness),
        spec: spec.to_request(),
        robot: RobotView::of(&spec.problem.robot),
        links: JobLinks {
            best: format!("{base}/best"),
            trials: format!("{base}/trials"),
            generations_csv: format!("{base}/generations.csv"),
            cancel: format!("{base}/cancel"),
            this: base,
        },
    })
}

/// The decoded, simulated best genome of a trial — cached: a trial's best at a given
/// generation never changes, and simulating it on every poll is most of a `/best` request.
fn best_genome(
    state: &AppState,
    spec: &JobSpec,
    trial: &TrialRow,
) -> Result<Option<BestGenome>, ApiError> {
    let Some(generation) = trial.best_generation else {
        return Ok(None);
    };
    let key = (trial.job_id, trial.trial, generation);
    if let Some(best) = state.cached_best(key) {
        return Ok(Some(best));
    }
    let best = simulate_best(spec, trial)?;
    if let Some(best) = &best {
        state.cache_best(key, best.clone());
    }
    Ok(best)
}

fn simulate_best(spec: &JobSpec, trial: &TrialRow) -> Result<Option<BestGenome>, ApiError> {
    let (Some(fitness), Some(genome), Some(generation)) = (
        trial.best_fitness,
        trial.best_genome.as_ref(),
        trial.best_generation,
    ) else {
        return Ok(None);
    };
    let problem = &spec.problem;
    let evaluation = problem
        .evaluate(genome)
        .map_err(|e| ApiError::Internal(format!("stored best genome does not simulate: {e}")))?;
    Ok(Some(BestGenome {
        trial: trial.trial,
        generation,
        fitness,
        height: evaluation.height,
        genome: problem.describe(genome),
        model_genome: problem.decode(genome),
        mode: evaluation.mode.unwrap_or(JumpMode::None),
        evaluation,
    }))
}

fn trajectory_view(
    leg: &Leg,
    robot: &Robot,
    x_f0: f64,
    stride: u32,
) -> (crate::model::Jump, TrajectoryView) {
    let mut trajectory = Trajectory::every(stride);
    let jump = leg.simulate_with(&mut trajectory);
    let mut data = vec![Vec::with_capacity(trajectory.samples.len()); TRAJECTORY_COLUMNS.len()];
    for sample in &trajectory.samples {
        for (column, value) in data.iter_mut().zip(trajectory_row(sample)) {
            column.push(value);
        }
    }
    let view = TrajectoryView {
        stride: trajectory.stride,
        columns: TRAJECTORY_COLUMNS.iter().map(|c| c.to_string()).collect(),
        data,
        mu: robot.mu,
        l_t: robot.l_t,
        l_s: robot.l_s,
        psi_min: robot.psi_min,
        x_f0,
    };
    (jump, view)
}

fn stride_param(params: &HashMap<String, String>) -> Result<u32, ApiError> {
    let stride = query_number::<u32>(params, "stride", "an integer from 1 to 1000")?.unwrap_or(10);
    if !(1..=1000).contains(&stride) {
        return Err(ApiError::invalid(
            "stride",
            format!("stride must be an integer from 1 to 1000, got {stride}"),
        ));
    }
    Ok(stride)
}

/// Submit a job.
#[utoipa::path(post, path = "/jobs", request_body = JobRequest,
    responses((status = 201, body = JobView), (status = 400, body = super::error::ErrorBody),
              (status = 401, body = super::error::ErrorBody), (status = 413, body = super::error::ErrorBody),
              (status = 422, body = super::error::ErrorBody)),
    security(("bearer" = [])))]
pub async fn create_job(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<JobRequest>,
) -> Result<Response, ApiError> {
    let seed = rand::random::<u64>() & crate::problem::spec::MAX_SEED;
    let spec = request.validate(seed)?;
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
            generations: spec.ga.generations,
            population: spec.ga.population,
        })
        .await?;
    state.wake.notify_waiters();
    tracing::info!(job_id = job.id, summary = %job.summary, "job submitted");
    let trials = state.store.trials(job.id).await?;
    let view = job_view(&state, &job, &trials)?;
    let location = view.links.this.clone();
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response())
}

/// List jobs, newest first.
#[utoipa::path(get, path = "/jobs",
    params(("status" = Option<String>, Query, description = "queued, running, done, cancelled or failed"),
           ("limit" = Option<u32>, Query, description = "page size, 1–500 (default 50)"),
           ("offset" = Option<u64>, Query, description = "jobs to skip")),
    responses((status = 200, body = JobList), (status = 422, body = super::error::ErrorBody)))]
pub async fn list_jobs(
    State(state): State<AppState>,
    Query(params): Params,
) -> Result<Json<JobList>, ApiError> {
    let status = match params.get("status") {
        None => None,
        Some(text) => Some(JobStatus::parse(text).ok_or_else(|| {
            ApiError::invalid(
                "status",
                format!(
                    "status must be one of queued, running, done, cancelled, failed; got {text:?}"
                ),
            )
        })?),
    };
    let limit = query_number::<u32>(&params, "limit", "an integer from 1 to 500")?.unwrap_or(50);
    if !(1..=500).contains(&limit) {
        return Err(ApiError::invalid(
            "limit",
            format!("limit must be an integer from 1 to 500, got {limit}"),
        ));
    }
    let offset = query_number::<u64>(&params, "offset", "a non-negative integer")?.unwrap_or(0);
    let (rows, total) = state.store.list_jobs(status, limit, offset).await?;
    let mut jobs = Vec::with_capacity(rows.len());
    for job in &rows {
        let trials = state.store.trials(job.id).await?;
        jobs.push(job_view(&state, job, &trials)?);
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
    responses((status = 200, body = JobView), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    let job = job_row(&state, &id).await?;
    let trials = state.store.trials(job.id).await?;
    Ok(Json(job_view(&state, &job, &trials)?))
}

/// The best genome so far, decoded, with its jump (also while the job runs).
#[utoipa::path(get, path = "/jobs/{id}/best", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = BestView), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_best(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<BestView>, ApiError> {
    let job_id = parse_id(&id, "job")?;
    let read = || async {
        let job = job_row(&state, &id).await?;
        let spec = state.spec(&job)?;
        let trials = state.store.trials(job.id).await?;
        let best = match best_trial(&trials) {
            Some(trial) => best_genome(&state, &spec, trial)?,
            None => None,
        };
        Ok(BestView {
            job_id: job.id,
            status: job.status,
            best,
        })
    };
    Ok(Json(state.best_view(job_id, read).await?))
}

/// The time series of the best jump.
#[utoipa::path(get, path = "/jobs/{id}/best/trajectory",
    params(("id" = i64, Path, description = "job id"), ("stride" = Option<u32>, Query, description = "steps between samples, 1–1000 (default 10)")),
    responses((status = 200, body = BestTrajectory), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_best_trajectory(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(params): Params,
) -> Result<Json<BestTrajectory>, ApiError> {
    let stride = stride_param(&params)?;
    let job = job_row(&state, &id).await?;
    let trials = state.store.trials(job.id).await?;
    let trial = best_trial(&trials)
        .ok_or_else(|| ApiError::NotFound(format!("job {} has no result yet", job.id)))?;
    trial_trajectory(&state, &job, trial, stride)
}

/// The time series of one trial's best jump.
#[utoipa::path(get, path = "/jobs/{id}/trials/{trial}/trajectory",
    params(("id" = i64, Path, description = "job id"), ("trial" = u32, Path, description = "trial index"),
           ("stride" = Option<u32>, Query, description = "steps between samples, 1–1000 (default 10)")),
    responses((status = 200, body = BestTrajectory), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_trial_trajectory(
    State(state): State<AppState>,
    Path((id, trial)): Path<(String, String)>,
    Query(params): Params,
) -> Result<Json<BestTrajectory>, ApiError> {
    let stride = stride_param(&params)?;
    let job = job_row(&state, &id).await?;
    let row = trial_row(&state, &job, &trial).await?;
    if row.best_genome.is_none() {
        return Err(ApiError::NotFound(format!(
            "trial {} of job {} has no result yet",
            row.trial, job.id
        )));
    }
    trial_trajectory(&state, &job, &row, stride)
}

fn trial_trajectory(
    state: &AppState,
    job: &JobRow,
    trial: &TrialRow,
    stride: u32,
) -> Result<Json<BestTrajectory>, ApiError> {
    let spec = state.spec(job)?;
    let best = best_genome(state, &spec, trial)?
        .ok_or_else(|| ApiError::NotFound(format!("job {} has no result yet", job.id)))?;
    let robot = &spec.problem.robot;
    let leg = Leg::with_robot(&best.model_genome, spec.problem.model, robot)
        .map_err(|e| ApiError::Internal(format!("stored best genome does not simulate: {e}")))?;
    let (_, trajectory) = trajectory_view(&leg, robot, best.model_genome.x_f0, stride);
    Ok(Json(BestTrajectory {
        job_id: job.id,
        best,
        trajectory,
    }))
}

async fn trial_row(state: &AppState, job: &JobRow, trial: &str) -> Result<TrialRow, ApiError> {
    let index: u32 = trial
        .parse()
        .map_err(|_| ApiError::NotFound(format!("job {} has no trial {trial:?}", job.id)))?;
    state
        .store
        .trials(job.id)
        .await?
        .into_iter()
        .find(|t| t.trial == index)
        .ok_or_else(|| {
            ApiError::NotFound(format!(
                "job {} has no trial {index} (it has {})",
                job.id, job.trials
            ))
        })
}

/// Every trial of a job.
#[utoipa::path(get, path = "/jobs/{id}/trials", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = TrialList), (status = 404, body = super::error::ErrorBody)))]
pub async fn list_trials(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<TrialList>, ApiError> {
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
    let trials = state.store.trials(job.id).await?;
    Ok(Json(TrialList {
        job_id: job.id,
        genes: spec.problem.free_names(),
        gamma_min: spec.ga.gamma_min,
        trials: trials.iter().map(TrialView::from).collect(),
    }))
}

/// One trial with its generation history (`?after=k`: only generations after k).
#[utoipa::path(get, path = "/jobs/{id}/trials/{trial}",
    params(("id" = i64, Path, description = "job id"), ("trial" = u32, Path, description = "trial index"),
           ("after" = Option<u32>, Query, description = "only generations after this one")),
    responses((status = 200, body = TrialDetail), (status = 404, body = super::error::ErrorBody), (status = 422, body = super::error::ErrorBody)))]
pub async fn get_trial(
    State(state): State<AppState>,
    Path((id, trial)): Path<(String, String)>,
    Query(params): Params,
) -> Result<Json<TrialDetail>, ApiError> {
    let after = query_number::<u32>(&params, "after", "a non-negative integer")?;
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
    let row = trial_row(&state, &job, &trial).await?;
    let generations = state
        .store
        .generations(job.id, Some(row.trial), after)
        .await?;
    Ok(Json(TrialDetail {
        job_id: job.id,
        genes: spec.problem.free_names(),
        gamma_min: spec.ga.gamma_min,
        best: best_genome(&state, &spec, &row)?,
        trial: TrialView::from(&row),
        generations: generations
            .iter()
            .map(|g| GenerationView::from(&g.record))
            .collect(),
    }))
}

/// Every generation row of every trial, as CSV (one column per free gene of the best genome).
#[utoipa::path(get, path = "/jobs/{id}/generations.csv", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, content_type = "text/csv", body = String), (status = 404, body = super::error::ErrorBody)))]
pub async fn generations_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
    let rows = state.store.generations(job.id, None, None).await?;
    let mut writer = csv::Writer::from_writer(Vec::new());
    let genes = spec.problem.free_names();
    let mut header: Vec<String> = [
        "trial",
        "generation",
        "best_fitness",
        "mean_fitness",
        "worst_fitness",
        "diversity",
        "mode",
        "p_c",
        "p_m",
        "sigma",
        "evaluations",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend(genes.iter().map(|g| format!("best_{g}")));
    let csv_error = |e: csv::Error| ApiError::Internal(format!("writing CSV: {e}"));
    writer.write_record(&header).map_err(csv_error)?;
    for row in &rows {
        let r = &row.record;
        let mut record = vec![
            row.trial.to_string(),
            r.generation.to_string(),
            r.best_fitness.to_string(),
            r.mean_fitness.to_string(),
            r.worst_fitness.to_string(),
            r.diversity.to_string(),
            r.mode.as_str().to_string(),
            r.p_c.to_string(),
            r.p_m.to_string(),
            r.sigma.to_string(),
            r.evaluations.to_string(),
        ];
        record.extend(r.best_genome.iter().map(|v| v.to_string()));
        writer.write_record(&record).map_err(csv_error)?;
    }
    let body = writer
        .into_inner()
        .map_err(|e| ApiError::Internal(format!("writing CSV: {e}")))?;
    let filename = format!("attachment; filename=\"job-{}-generations.csv\"", job.id);
    Ok((
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
            (header::CONTENT_DISPOSITION, filename),
        ],
        body,
    )
        .into_response())
}

/// Cancel a queued or running job (409 when it already finished).
#[utoipa::path(post, path = "/jobs/{id}/cancel", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = JobView), (status = 401, body = super::error::ErrorBody),
              (status = 404, body = super::error::ErrorBody), (status = 409, body = super::error::ErrorBody)),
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
    Ok(Json(job_view(&state, &job, &trials)?))
}

/// Compare jobs: statistics of their trial bests, median convergence, pairwise tests.
#[utoipa::path(get, path = "/compare", params(("jobs" = String, Query, description = "comma-separated job ids, 1–20")),
    responses((status = 200, body = CompareView), (status = 404, body = super::error::ErrorBody), (status = 422, body = super::error::ErrorBody)))]
pub async fn compare(
    State(state): State<AppState>,
    Query(params): Params,
) -> Result<Json<CompareView>, ApiError> {
    let list = params.get("jobs").ok_or_else(|| {
        ApiError::invalid(
            "jobs",
            "jobs is required: a comma-separated list of job ids",
        )
    })?;
    let mut ids = Vec::new();
    for part in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let id = part.parse::<i64>().map_err(|_| {
            ApiError::invalid(
                "jobs",
                format!("jobs must be comma-separated integer ids, got {part:?}"),
            )
        })?;
        if !ids.contains(&id) {
            ids.push(id);
        }
    }
    if ids.is_empty() || ids.len() > 20 {
        return Err(ApiError::invalid(
            "jobs",
            format!("jobs must name 1 to 20 job ids, got {}", ids.len()),
        ));
    }
    let mut jobs = Vec::with_capacity(ids.len());
    for &id in &ids {
        let job = state
            .store
            .job(id)
            .await?
            .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))?;
        let trials = state.store.trials(id).await?;
        let trial_bests: Vec<f64> = trials.iter().filter_map(|t| t.best_fitness).collect();
        let generations = state.store.generations(id, None, None).await?;
        let mut by_generation: std::collections::BTreeMap<u32, Vec<f64>> = Default::default();
        for row in &generations {
            by_generation
                .entry(row.record.generation)
                .or_default()
                .push(row.record.best_fitness);
        }
        let convergence = by_generation
            .into_iter()
            .filter_map(|(generation, values)| {
                let s = crate::stats::summary(&values)?;
                Some(ConvergencePoint {
                    generation,
                    median: s.median,
                    q1: s.q1,
                    q3: s.q3,
                    trials: s.count,
                })
            })
            .collect();
        jobs.push(CompareJob {
            id,
            name: job.name,
            summary: job.summary,
            status: job.status,
            best: trial_bests.iter().copied().reduce(f64::max),
            stats: crate::stats::summary(&trial_bests),
            trial_bests,
            convergence,
        });
    }
    let mut pairs = Vec::new();
    for i in 0..jobs.len() {
        for j in (i + 1)..jobs.len() {
            pairs.push(ComparePair {
                a: jobs[i].id,
                b: jobs[j].id,
                mann_whitney: crate::stats::mann_whitney(
                    &jobs[i].trial_bests,
                    &jobs[j].trial_bests,
                ),
            });
        }
    }
    Ok(Json(CompareView { jobs, pairs }))
}

/// Simulate one genome.
#[utoipa::path(post, path = "/simulate", request_body = SimulateRequest,
    responses((status = 200, body = SimulateResponse), (status = 400, body = super::error::ErrorBody),
              (status = 401, body = super::error::ErrorBody), (status = 422, body = super::error::ErrorBody)),
    security(("bearer" = [])))]
pub async fn simulate(
    ApiJson(request): ApiJson<SimulateRequest>,
) -> Result<Json<SimulateResponse>, ApiError> {
    let variant = request.model.unwrap_or_default();
    let invalid = |e: crate::model::GenomeError| {
        ApiError::invalid(
            format!("genome.{}", e.field),
            format!("genome.{}: {}", e.field, e.message),
        )
    };
    let robot = request.genome.robot().map_err(invalid)?;
    let leg = Leg::with_robot(&request.genome, variant, &robot).map_err(invalid)?;
    let stride = request.stride.unwrap_or(10);
    if !(1..=1000).contains(&stride) {
        return Err(ApiError::invalid(
            "stride",
            format!("stride must be an integer from 1 to 1000, got {stride}"),
        ));
    }
    let (jump, trajectory) = if request.trajectory {
        let (jump, view) = trajectory_view(&leg, &robot, request.genome.x_f0, stride);
        (jump, Some(view))
    } else {
        (leg.simulate(), None)
    };
    // The mode from a second, unrecorded run (cheap; keeps the trajectory path as it is).
    let (_, mode) = crate::problem::mode::simulate(&leg);
    Ok(Json(SimulateResponse {
        evaluation: Evaluation::of(&jump, request.enforce_slip).with_mode(mode),
        trajectory,
    }))
}

/// Liveness and database check.
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = Health), (status = 500, body = super::error::ErrorBody)))]
pub async fn healthz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    state.store.ping().await?;
    Ok(Json(Health {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
    }))
}

/// Prometheus metrics.
#[utoipa::path(get, path = "/metrics", responses((status = 200, content_type = "text/plain", body = String)))]
pub async fn metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
    use std::sync::atomic::Ordering::Relaxed;
    let stats = state.store.stats().await?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# HELP evojump_jobs Jobs by status.\n# TYPE evojump_jobs gauge"
    );
    for status in JobStatus::ALL {
        let n = stats
            .jobs
            .iter()
            .find(|(s, _)| *s == status)
            .map_or(0, |(_, n)| *n);
        let _ = writeln!(out, "evojump_jobs{{status=\"{}\"}} {n}", status.as_str());
    }
    let _ = writeln!(
        out,
        "# HELP evojump_trials Trials by status.\n# TYPE evojump_trials gauge"
    );
    for status in [
        TrialStatus::Pending,
        TrialStatus::Running,
        TrialStatus::Done,
        TrialStatus::Cancelled,
    ] {
        let n = stats
            .trials
            .iter()
            .find(|(s, _)| *s == status)
            .map_or(0, |(_, n)| *n);
        let _ = writeln!(out, "evojump_trials{{status=\"{}\"}} {n}", status.as_str());
    }
    let _ = writeln!(
        out,
        "# HELP evojump_generation_rows Generation rows stored.\n# TYPE evojump_generation_rows gauge\nevojump_generation_rows {}",
        stats.generations
    );
    let _ = writeln!(
        out,
        "# HELP evojump_stored_evaluations Simulations recorded by all trials.\n# TYPE evojump_stored_evaluations gauge\nevojump_stored_evaluations {}",
        stats.evaluations
    );
    let w = &state.worker_stats;
    let _ = writeln!(
        out,
        "# HELP evojump_worker_generations_total Generations written by this process's workers.\n# TYPE evojump_worker_generations_total counter\nevojump_worker_generations_total {}",
        w.generations.load(Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP evojump_worker_evaluations_total Simulations run by this process's workers.\n# TYPE evojump_worker_evaluations_total counter\nevojump_worker_evaluations_total {}",
        w.evaluations.load(Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP evojump_worker_trials_completed_total Trials completed by this process's workers.\n# TYPE evojump_worker_trials_completed_total counter\nevojump_worker_trials_completed_total {}",
        w.trials_completed.load(Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP evojump_worker_leases_lost_total Leases this process's workers lost.\n# TYPE evojump_worker_leases_lost_total counter\nevojump_worker_leases_lost_total {}",
        w.leases_lost.load(Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP evojump_uptime_seconds Seconds since this process started.\n# TYPE evojump_uptime_seconds gauge\nevojump_uptime_seconds {:.3}",
        state.started.elapsed().as_secs_f64()
    );
    Ok((
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        out,
    )
        .into_response())
}

/// The OpenAPI 3.1 document.
pub async fn openapi() -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        super::openapi_json(),
    )
        .into_response()
}

/// Fallback: one error shape for a known path with the wrong method too.
pub async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> ApiError {
    ApiError::MethodNotAllowed(format!("{method} is not allowed on {}", uri.path()))
}

/// Fallback: one error shape for unknown paths too.
pub async fn not_found(uri: axum::http::Uri) -> ApiError {
    ApiError::NotFound(format!("no route for {}", uri.path()))
}
