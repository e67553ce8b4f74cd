//! The route handlers: parse at the edge, ask the store, shape the answer.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Arc;

use axum::Json;
use axum::body::{Body, Bytes};
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::AppState;
use super::error::{ApiError, ApiJson};
use super::limits::{on_blocking_pool, too_large};
use super::views::*;
use crate::model::{Leg, Robot, TRAJECTORY_COLUMNS, Trajectory, trajectory_row};
use crate::problem::objective;
use crate::problem::{Battery, Evaluation, JobRequest, JobSpec, JumpMode, Objective};
use crate::store::{
    CancelOutcome, GenerationRow, JobRow, JobStatus, NewJob, Series, TrialRow, TrialStatus,
    TrialTotals, now_ms,
};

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

/// The decoded, simulated best genome of a trial — cached: a trial's best at a given
/// generation never changes, and simulating it on every poll is most of a `/best` request.
/// The simulation runs on the blocking pool.
async fn best_genome(
    state: &AppState,
    spec: &Arc<JobSpec>,
    trial: &TrialRow,
) -> Result<Option<BestGenome>, ApiError> {
    let Some(generation) = trial.best_generation else {
        return Ok(None);
    };
    let key = (trial.job_id, trial.trial, generation);
    if let Some(best) = state.cached_best(key) {
        return Ok(Some(best));
    }
    let (spec, row) = (spec.clone(), trial.clone());
    let best = on_blocking_pool(&state.simulations, move || simulate_best(&spec, &row)).await?;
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
        battery: Battery::of(
            evaluation.energy_elec,
            objective::DEFAULT_JUMPS,
            objective::DEFAULT_SPECIFIC_ENERGY,
        ),
        evaluation,
    }))
}

/// The battery estimate's query parameters: `jumps` (1 – 10⁶, default 100) and
/// `specific_energy` (Wh/kg, in [1, 1000], default 150).
fn battery_params(params: &HashMap<String, String>) -> Result<(u32, f64), ApiError> {
    let jumps_rule = "an integer from 1 to 1000000";
    let jumps =
        query_number::<u32>(params, "jumps", jumps_rule)?.unwrap_or(objective::DEFAULT_JUMPS);
    if !(1..=1_000_000).contains(&jumps) {
        return Err(ApiError::invalid(
            "jumps",
            format!("jumps must be {jumps_rule}, got {jumps}"),
        ));
    }
    // From 1 Wh/kg (below any battery's) on, so that the mass stays finite.
    let energy_rule = "a number of Wh/kg in [1, 1000]";
    let specific = query_number::<f64>(params, "specific_energy", energy_rule)?
        .unwrap_or(objective::DEFAULT_SPECIFIC_ENERGY);
    if !(1.0..=1000.0).contains(&specific) {
        return Err(ApiError::invalid(
            "specific_energy",
            format!("specific_energy must be {energy_rule}, got {specific}"),
        ));
    }
    Ok((jumps, specific))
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

/// The `stride` query parameter, 1 to 1000 (the sample limit is checked once the robot, and
/// so the number of steps, is known: [`check_stride`]).
fn stride_param(params: &HashMap<String, String>) -> Result<u32, ApiError> {
    let stride = query_number::<u32>(params, "stride", "an integer from 1 to 1000")?.unwrap_or(10);
    stride_in_range(stride)
}

fn stride_in_range(stride: u32) -> Result<u32, ApiError> {
    if !(1..=1000).contains(&stride) {
        return Err(ApiError::invalid(
            "stride",
            format!("stride must be an integer from 1 to 1000, got {stride}"),
        ));
    }
    Ok(stride)
}

/// A stride from 1 to 1000 whose trajectory cannot have more samples than the limit.
/// `steps` is the robot's t_max/Δt (15 000 on the prototype).
fn check_stride(state: &AppState, stride: u32, steps: u32) -> Result<u32, ApiError> {
    stride_in_range(stride)?;
    let samples = most_samples(stride, steps);
    let limit = state.limits.max_trajectory_samples;
    if samples > limit {
        return Err(too_large(
            "stride",
            "max_trajectory_samples",
            u64::from(limit),
            u64::from(samples),
            &format!(
                "the most samples a trajectory at stride {stride} can have ({steps} steps / \
                 stride + 2)"
            ),
        ));
    }
    Ok(stride)
}

/// The most samples a trajectory recorded every `stride` steps can have: every stride-th
/// step of at most `steps`, the first and the last.
pub(crate) fn most_samples(stride: u32, steps: u32) -> u32 {
    steps / stride.max(1) + 2
}

/// A JSON body already serialised (a cached answer).
fn json_bytes(body: Bytes) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], body).into_response()
}

fn to_json_bytes<T: serde::Serialize>(value: &T) -> Result<Bytes, ApiError> {
    serde_json::to_vec(value)
        .map(Bytes::from)
        .map_err(|e| ApiError::Internal(format!("serialising an answer: {e}")))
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

/// Submit a job.
#[utoipa::path(post, path = "/jobs", request_body = super::wire::JobRequestDoc,
    responses((status = 201, body = JobView), (status = 400, body = super::error::ErrorBody),
              (status = 401, body = super::error::ErrorBody), (status = 413, body = super::error::ErrorBody),
              (status = 422, body = super::error::ErrorBody)),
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

/// List jobs, newest first.
#[utoipa::path(get, path = "/jobs",
    params(("status" = Option<crate::store::JobStatus>, Query, description = "only jobs with this status"),
           ("limit" = Option<u32>, Query, description = "page size (default 50)", minimum = 1, maximum = 500),
           ("offset" = Option<u64>, Query, description = "jobs to skip", minimum = 0, maximum = 9_223_372_036_854_775_807_u64)),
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
    responses((status = 200, body = JobView), (status = 404, body = super::error::ErrorBody)))]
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

/// The best genome so far, decoded, with its jump (also while the job runs).
#[utoipa::path(get, path = "/jobs/{id}/best", params(("id" = i64, Path, description = "job id"),
    ("jumps" = Option<u32>, Query, description = "jumps the battery estimate supplies (default 100)", minimum = 1, maximum = 1000000),
    ("specific_energy" = Option<f64>, Query, description = "the battery's specific energy, Wh/kg, in [1, 1000] (default 150)", minimum = 1, maximum = 1000)),
    responses((status = 200, body = BestView), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_best(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(params): Params,
) -> Result<Json<BestView>, ApiError> {
    let job_id = parse_id(&id, "job")?;
    let (jumps, specific_energy) = battery_params(&params)?;
    let read = || async {
        let job = job_row(&state, &id).await?;
        let spec = state.spec(&job)?;
        let trials = state.store.trials(job.id).await?;
        let best = match best_trial(&trials) {
            Some(trial) => best_genome(&state, &spec, trial).await?,
            None => None,
        };
        Ok(BestView {
            job_id: job.id,
            status: job.status,
            best,
        })
    };
    let mut view = state.best_view(job_id, read).await?;
    if let Some(best) = &mut view.best {
        best.battery = Battery::of(best.evaluation.energy_elec, jumps, specific_energy);
    }
    Ok(Json(view))
}

/// The merged front of a Pareto job, every point decoded and simulated.
#[utoipa::path(get, path = "/jobs/{id}/pareto",
    params(("id" = i64, Path, description = "job id"),
           ("jumps" = Option<u32>, Query, description = "jumps the battery estimate supplies (default 100)", minimum = 1, maximum = 1000000),
           ("specific_energy" = Option<f64>, Query, description = "the battery's specific energy, Wh/kg, in [1, 1000] (default 150)", minimum = 1, maximum = 1000)),
    responses((status = 200, body = ParetoView), (status = 404, body = super::error::ErrorBody),
              (status = 409, body = super::error::ErrorBody), (status = 422, body = super::error::ErrorBody),
              (status = 503, body = super::error::ErrorBody)))]
pub async fn get_pareto(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(params): Params,
) -> Result<Response, ApiError> {
    let (jumps, specific_energy) = battery_params(&params)?;
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
    let (cost, reference) = pareto_of(&job, &spec)?;
    let trials = state.store.trials(job.id).await?;
    // The answer changes only when a generation is written: key it by the progress.
    let done: u64 = trials.iter().map(|t| u64::from(t.generations_done)).sum();
    let key = format!("pareto {} {done} {jumps} {specific_energy:?}", job.id);
    if let Some(body) = state.jumps.get(&key) {
        return Ok(json_bytes(body));
    }
    let stored = state.store.front_points(job.id).await?;
    let status = job.status;
    let job_id = job.id;
    let body = on_blocking_pool(&state.simulations, move || {
        let mut sizes: HashMap<u32, usize> = HashMap::new();
        for (trial, _) in &stored {
            *sizes.entry(*trial).or_default() += 1;
        }
        let merged = crate::ga::merge_fronts(stored);
        let objectives: Vec<(f64, f64)> = merged.iter().map(|(_, p)| (p.fitness, p.cost)).collect();
        let problem = &spec.problem;
        let mut points = Vec::with_capacity(merged.len());
        for (trial, point) in merged {
            let evaluation = problem.evaluate(&point.genome).map_err(|e| {
                ApiError::Internal(format!("stored front genome does not simulate: {e}"))
            })?;
            points.push(ParetoPoint {
                trial,
                generation: point.generation,
                fitness: point.fitness,
                cost: point.cost,
                height: evaluation.height,
                genome: problem.describe(&point.genome),
                model_genome: problem.decode(&point.genome),
                battery: Battery::of(evaluation.energy_elec, jumps, specific_energy),
                evaluation,
            });
        }
        to_json_bytes(&ParetoView {
            job_id,
            status,
            objectives: vec!["height".into(), cost.as_str().into()],
            cost_unit: cost.unit().into(),
            reference,
            hypervolume: crate::ga::hypervolume(&objectives, reference),
            points,
            trials: trials
                .iter()
                .map(|t| ParetoTrial {
                    trial: t.trial,
                    front_size: sizes.get(&t.trial).copied().unwrap_or(0),
                    hypervolume: t.hypervolume,
                })
                .collect(),
        })
    })
    .await?;
    state.jumps.put(key, body.clone());
    Ok(json_bytes(body))
}

/// The objective of a Pareto job, or 409.
fn pareto_of(job: &JobRow, spec: &JobSpec) -> Result<(crate::problem::Cost, [f64; 2]), ApiError> {
    match spec.problem.objective {
        Objective::Pareto { cost, reference } => Ok((cost, reference)),
        other => Err(ApiError::Conflict(format!(
            "job {} optimises one objective ({}): only a job with objective.kind = pareto \
             has a front",
            job.id,
            other.kind()
        ))),
    }
}

/// The jump view of one point of a Pareto job's merged front (`point` indexes the points of
/// `GET /jobs/{id}/pareto` as they are now, cost ascending).
#[utoipa::path(get, path = "/jobs/{id}/pareto/{point}/trajectory",
    params(("id" = i64, Path, description = "job id"), ("point" = u32, Path, description = "index into the merged front, cost ascending", minimum = 0),
           ("stride" = Option<u32>, Query, description = "steps between samples, in [1, 1000] (default 10); the robot's steps (t_max / Δt, 15 000 on the prototype) / stride + 2 must not exceed max_trajectory_samples, else 403 (8000 by default: stride ≥ 2 on the prototype)", minimum = 1, maximum = 1000),
           ("jumps" = Option<u32>, Query, description = "jumps the battery estimate supplies (default 100)", minimum = 1, maximum = 1000000),
           ("specific_energy" = Option<f64>, Query, description = "the battery's specific energy, Wh/kg, in [1, 1000] (default 150)", minimum = 1, maximum = 1000)),
    responses((status = 200, body = BestTrajectory), (status = 404, body = super::error::ErrorBody),
              (status = 409, body = super::error::ErrorBody)))]
pub async fn get_pareto_trajectory(
    State(state): State<AppState>,
    Path((id, point)): Path<(String, String)>,
    Query(params): Params,
) -> Result<Response, ApiError> {
    let stride = stride_param(&params)?;
    let (jumps, specific_energy) = battery_params(&params)?;
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
    pareto_of(&job, &spec)?;
    let index: usize = point.parse().map_err(|_| {
        ApiError::invalid(
            "point",
            format!("point must be a non-negative integer, got {point:?}"),
        )
    })?;
    check_stride(&state, stride, spec.problem.robot.steps())?;
    let merged = crate::ga::merge_fronts(state.store.front_points(job.id).await?);
    let count = merged.len();
    let (trial, point) = merged.into_iter().nth(index).ok_or_else(|| {
        ApiError::NotFound(format!(
            "the front of job {} has no point {index} (it has {count})",
            job.id
        ))
    })?;
    let job_id = job.id;
    let body = on_blocking_pool(&state.simulations, move || {
        let problem = &spec.problem;
        let leg = problem.leg(&point.genome).map_err(|e| {
            ApiError::Internal(format!("stored front genome does not simulate: {e}"))
        })?;
        let model_genome = problem.decode(&point.genome);
        let (_, trajectory) = trajectory_view(&leg, &problem.robot, model_genome.x_f0, stride);
        let evaluation = Evaluation::simulate(&leg, problem.enforce_slip);
        to_json_bytes(&BestTrajectory {
            job_id,
            best: BestGenome {
                trial,
                generation: point.generation,
                fitness: point.fitness,
                height: evaluation.height,
                genome: problem.describe(&point.genome),
                model_genome,
                mode: evaluation.mode.unwrap_or(JumpMode::None),
                battery: Battery::of(evaluation.energy_elec, jumps, specific_energy),
                evaluation,
            },
            trajectory,
        })
    })
    .await?;
    Ok(json_bytes(body))
}

/// The time series of the best jump.
#[utoipa::path(get, path = "/jobs/{id}/best/trajectory",
    params(("id" = i64, Path, description = "job id"), ("stride" = Option<u32>, Query, description = "steps between samples, in [1, 1000] (default 10); the robot's steps (t_max / Δt, 15 000 on the prototype) / stride + 2 must not exceed max_trajectory_samples, else 403 (8000 by default: stride ≥ 2 on the prototype)", minimum = 1, maximum = 1000)),
    responses((status = 200, body = BestTrajectory), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_best_trajectory(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(params): Params,
) -> Result<Response, ApiError> {
    let stride = stride_param(&params)?;
    let job = job_row(&state, &id).await?;
    let trials = state.store.trials(job.id).await?;
    let trial = best_trial(&trials)
        .ok_or_else(|| ApiError::NotFound(format!("job {} has no result yet", job.id)))?;
    trial_trajectory(&state, &job, trial, stride).await
}

/// The time series of one trial's best jump.
#[utoipa::path(get, path = "/jobs/{id}/trials/{trial}/trajectory",
    params(("id" = i64, Path, description = "job id"), ("trial" = u32, Path, description = "trial index", minimum = 0),
           ("stride" = Option<u32>, Query, description = "steps between samples, in [1, 1000] (default 10); the robot's steps (t_max / Δt, 15 000 on the prototype) / stride + 2 must not exceed max_trajectory_samples, else 403 (8000 by default: stride ≥ 2 on the prototype)", minimum = 1, maximum = 1000)),
    responses((status = 200, body = BestTrajectory), (status = 404, body = super::error::ErrorBody)))]
pub async fn get_trial_trajectory(
    State(state): State<AppState>,
    Path((id, trial)): Path<(String, String)>,
    Query(params): Params,
) -> Result<Response, ApiError> {
    let stride = stride_param(&params)?;
    let job = job_row(&state, &id).await?;
    let row = trial_row(&state, &job, &trial).await?;
    if row.best_genome.is_none() {
        return Err(ApiError::NotFound(format!(
            "trial {} of job {} has no result yet",
            row.trial, job.id
        )));
    }
    trial_trajectory(&state, &job, &row, stride).await
}

/// A trial's best jump with its time series: simulated on the blocking pool, and kept (a
/// trial's best at a given generation never changes).
async fn trial_trajectory(
    state: &AppState,
    job: &JobRow,
    trial: &TrialRow,
    stride: u32,
) -> Result<Response, ApiError> {
    let key = format!(
        "trajectory {} {} {:?} {stride}",
        job.id, trial.trial, trial.best_generation
    );
    if let Some(body) = state.jumps.get(&key) {
        return Ok(json_bytes(body));
    }
    let spec = state.spec(job)?;
    check_stride(state, stride, spec.problem.robot.steps())?;
    let best = best_genome(state, &spec, trial)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job {} has no result yet", job.id)))?;
    let job_id = job.id;
    let body = on_blocking_pool(&state.simulations, move || {
        let robot = &spec.problem.robot;
        let leg = Leg::with_robot(&best.model_genome, spec.problem.model, robot).map_err(|e| {
            ApiError::Internal(format!("stored best genome does not simulate: {e}"))
        })?;
        let (_, trajectory) = trajectory_view(&leg, robot, best.model_genome.x_f0, stride);
        to_json_bytes(&BestTrajectory {
            job_id,
            best,
            trajectory,
        })
    })
    .await?;
    state.jumps.put(key, body.clone());
    Ok(json_bytes(body))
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
        gamma_min: gamma_min(&spec),
        trials: trials.iter().map(TrialView::from).collect(),
    }))
}

/// One trial with its generation history (`?after=k`: only generations after k).
#[utoipa::path(get, path = "/jobs/{id}/trials/{trial}",
    params(("id" = i64, Path, description = "job id"), ("trial" = u32, Path, description = "trial index", minimum = 0),
           ("after" = Option<u32>, Query, description = "only generations after this one", minimum = 0)),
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
        gamma_min: gamma_min(&spec),
        best: best_genome(&state, &spec, &row).await?,
        trial: TrialView::from(&row),
        generations: generations
            .iter()
            .map(|g| GenerationView::from(&g.record))
            .collect(),
    }))
}

/// Rows per page of a CSV download: the most a download holds in memory at once (with
/// the page being sent).
const CSV_PAGE_ROWS: u32 = 2_000;

/// Every generation row of every trial, as CSV (one column per free gene of the best genome).
#[utoipa::path(get, path = "/jobs/{id}/generations.csv", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, content_type = "text/csv", body = String), (status = 404, body = super::error::ErrorBody)))]
pub async fn generations_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    // Shed before any read: a refused download should cost next to nothing.
    let permit = state.downloads.take()?;
    let job = job_row(&state, &id).await?;
    let spec = state.spec(&job)?;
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
    header.extend(
        spec.problem
            .free_names()
            .iter()
            .map(|g| format!("best_{g}")),
    );
    let first = csv_bytes(Some(&header), &[])
        .map_err(|e| ApiError::Internal(format!("writing CSV: {e}")))?;
    // The rows stream from the database a page at a time through a channel of two pages: a
    // slow client holds back the reads instead of filling memory.
    let (sender, receiver) = tokio::sync::mpsc::channel::<Result<Bytes, std::io::Error>>(2);
    let store = state.store.clone();
    let job_id = job.id;
    tokio::spawn(async move {
        let _permit = permit;
        if sender.send(Ok(first)).await.is_err() {
            return;
        }
        let mut after = None;
        loop {
            let page = match store.generations_page(job_id, after, CSV_PAGE_ROWS).await {
                Ok(page) => page,
                Err(error) => {
                    tracing::error!(job_id, %error, "reading generations for a CSV download");
                    let _ = sender
                        .send(Err(std::io::Error::other("storage failure")))
                        .await;
                    return;
                }
            };
            let Some(last) = page.last() else {
                return;
            };
            after = Some((last.trial, last.record.generation));
            let full = page.len() == CSV_PAGE_ROWS as usize;
            let bytes = tokio::task::spawn_blocking(move || csv_bytes(None, &page)).await;
            let bytes = match bytes {
                Ok(Ok(bytes)) => Ok(bytes),
                Ok(Err(error)) => Err(std::io::Error::other(error.to_string())),
                Err(error) => Err(std::io::Error::other(error.to_string())),
            };
            let failed = bytes.is_err();
            if sender.send(bytes).await.is_err() || failed || !full {
                return;
            }
        }
    });
    let filename = format!("attachment; filename=\"job-{}-generations.csv\"", job.id);
    Ok((
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
            (header::CONTENT_DISPOSITION, filename),
        ],
        Body::from_stream(ChannelStream(receiver)),
    )
        .into_response())
}

/// CSV text of an optional header and generation rows.
fn csv_bytes(header: Option<&[String]>, rows: &[GenerationRow]) -> Result<Bytes, csv::Error> {
    let mut writer = csv::Writer::from_writer(Vec::with_capacity(rows.len() * 160 + 256));
    if let Some(header) = header {
        writer.write_record(header)?;
    }
    for row in rows {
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
        writer.write_record(&record)?;
    }
    writer
        .into_inner()
        .map(Bytes::from)
        .map_err(|e| csv::Error::from(e.into_error()))
}

/// The receiving end of a channel as a body stream.
struct ChannelStream(tokio::sync::mpsc::Receiver<Result<Bytes, std::io::Error>>);

impl futures_core::Stream for ChannelStream {
    type Item = Result<Bytes, std::io::Error>;

    fn poll_next(
        mut self: std::pin::Pin<&mut Self>,
        context: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Self::Item>> {
        self.0.poll_recv(context)
    }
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
    Ok(Json(job_view(&state, &job, &TrialTotals::of(&trials))?))
}

/// Most points of a comparison's convergence curve per job.
const CONVERGENCE_POINTS: u32 = 100;

/// Compare jobs of any optimisers: trial-best statistics, convergence, evaluations to a target, pairwise tests.
///
/// Convergence is the median (with IQR) of the trials' best fitness so far per generation,
/// with the median evaluations run by then; `reach` counts the evaluations to `fraction` of
/// the best trial best over the compared jobs. Both come from at most CONVERGENCE_POINTS + 1
/// sampled generations of each trial (best so far over the samples), never every row.
#[utoipa::path(get, path = "/compare", params(("jobs" = String, Query, description = "comma-separated job ids, at most max_compare_jobs (20 by default) distinct ones", pattern = "^[0-9]{1,18}(,[0-9]{1,18}){0,19}$"),
    ("fraction" = Option<f64>, Query, description = "reach counts evaluations to this fraction of the best trial best over the jobs (0 < fraction ≤ 1; default 0.99)", exclusive_minimum = 0, maximum = 1)),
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
    if ids.is_empty() {
        return Err(ApiError::invalid(
            "jobs",
            "jobs must name at least 1 job id, got 0",
        ));
    }
    let rule = "a number in (0, 1]";
    let fraction = query_number::<f64>(&params, "fraction", rule)?.unwrap_or(0.99);
    if !(fraction > 0.0 && fraction <= 1.0) {
        return Err(ApiError::invalid(
            "fraction",
            format!("fraction must be {rule}, got {fraction}"),
        ));
    }
    let limit = state.limits.max_compare_jobs;
    if ids.len() > limit as usize {
        return Err(too_large(
            "jobs",
            "max_compare_jobs",
            u64::from(limit),
            ids.len() as u64,
            "the number of distinct job ids",
        ));
    }
    let _permit = state.downloads.take()?;
    let mut rows = Vec::with_capacity(ids.len());
    for &id in &ids {
        let job = state
            .store
            .job(id)
            .await?
            .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))?;
        let spec = state.spec(&job)?;
        rows.push((job, spec));
    }
    // Pareto jobs of one objective and reference point compare by hypervolume; any other
    // mix by the best fitness.
    let objectives: Vec<Objective> = rows
        .iter()
        .map(|(_, spec)| spec.problem.objective)
        .collect();
    let metric = match objectives.first() {
        Some(first @ Objective::Pareto { .. }) if objectives.iter().all(|o| o == first) => {
            Series::Hypervolume
        }
        _ if objectives.iter().all(|o| o.pareto().is_some()) => {
            return Err(ApiError::invalid(
                "jobs",
                "these Pareto jobs differ in their objectives or reference point: their \
                 hypervolumes do not compare",
            ));
        }
        _ => Series::BestFitness,
    };
    let mut jobs = Vec::with_capacity(ids.len());
    let mut curves = Vec::with_capacity(ids.len());
    for (job, spec) in rows {
        let id = job.id;
        // The trial bests come from the trial rows; the convergence curve from at most
        // CONVERGENCE_POINTS generations of each trial, never from every generation row.
        let trials = state.store.trials(id).await?;
        let trial_bests: Vec<f64> = trials
            .iter()
            .filter_map(|t| match metric {
                Series::BestFitness => t.best_fitness,
                Series::Hypervolume => t.hypervolume,
            })
            .collect();
        let optimiser = spec.optimiser.kind().to_string();
        let every = job.generations.div_ceil(CONVERGENCE_POINTS).max(1);
        let last = job.generations.saturating_sub(1);
        let series = state.store.series(id, metric, every, last).await?;
        // Each trial's curve of (generation, evaluations, best so far) over the samples.
        let mut by_trial: std::collections::BTreeMap<u32, Vec<(u32, u64, f64)>> =
            Default::default();
        for &(trial, generation, evaluations, best) in &series {
            by_trial
                .entry(trial)
                .or_default()
                .push((generation, evaluations, best));
        }
        let trial_curves: Vec<Vec<(u32, u64, f64)>> = by_trial
            .into_values()
            .map(|mut rows| {
                rows.sort_by_key(|&(generation, _, _)| generation);
                crate::stats::best_so_far(&rows)
            })
            .collect();
        let mut by_generation: std::collections::BTreeMap<u32, (Vec<f64>, Vec<f64>)> =
            Default::default();
        for &(generation, evaluations, best) in trial_curves.iter().flatten() {
            let (bests, counts) = by_generation.entry(generation).or_default();
            bests.push(best);
            counts.push(evaluations as f64);
        }
        let convergence = by_generation
            .into_iter()
            .filter_map(|(generation, (values, evaluations))| {
                let s = crate::stats::summary(&values)?;
                Some(ConvergencePoint {
                    generation,
                    evaluations: crate::stats::quantile(&evaluations, 0.5)?,
                    median: s.median,
                    q1: s.q1,
                    q3: s.q3,
                    trials: s.count,
                })
            })
            .collect();
        curves.push(trial_curves);
        jobs.push(CompareJob {
            id,
            name: job.name,
            summary: job.summary,
            status: job.status,
            best: trial_bests.iter().copied().reduce(f64::max),
            stats: crate::stats::summary(&trial_bests),
            trial_bests,
            optimiser,
            convergence,
            reach: Reach {
                trials_reached: 0,
                trials: 0,
                evaluations: None,
            },
        });
    }
    let target = jobs
        .iter()
        .filter_map(|job| job.best)
        .reduce(f64::max)
        .map(|best| fraction * best);
    for (job, trial_curves) in jobs.iter_mut().zip(&curves) {
        let reached: Vec<f64> = trial_curves
            .iter()
            .filter_map(|curve| crate::stats::evaluations_to_reach(curve, target?))
            .map(|evaluations| evaluations as f64)
            .collect();
        job.reach = Reach {
            trials_reached: reached.len(),
            trials: trial_curves.len(),
            evaluations: crate::stats::summary(&reached),
        };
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
    Ok(Json(CompareView {
        metric: match metric {
            Series::BestFitness => "best_fitness",
            Series::Hypervolume => "hypervolume",
        }
        .to_string(),
        jobs,
        fraction,
        target,
        pairs,
    }))
}

/// Simulate one genome.
#[utoipa::path(post, path = "/simulate", request_body = super::wire::SimulateRequestDoc,
    responses((status = 200, body = SimulateResponse), (status = 400, body = super::error::ErrorBody),
              (status = 401, body = super::error::ErrorBody), (status = 422, body = super::error::ErrorBody)),
    security(("bearer" = [])))]
pub async fn simulate(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<SimulateRequest>,
) -> Result<Response, ApiError> {
    let variant = request.model.unwrap_or_default();
    let invalid = |e: crate::model::GenomeError| {
        ApiError::invalid(
            format!("genome.{}", e.field),
            format!("genome.{}: {}", e.field, e.message),
        )
    };
    let robot = request.genome.robot().map_err(invalid)?;
    let stride = check_stride(&state, request.stride.unwrap_or(10), robot.steps())?;
    let leg = match Leg::with_robot(&request.genome, variant, &robot) {
        Ok(leg) => leg,
        // A rule across fields: the model's verdict on a well-formed leg, not a bad request.
        Err(e) if e.scope == crate::model::Scope::Leg => {
            return Ok(Json(SimulateResponse {
                evaluation: None,
                trajectory: None,
                rejected: Some(super::views::Rejection {
                    field: format!("genome.{}", e.field),
                    message: format!("genome.{}: {}", e.field, e.message),
                }),
            })
            .into_response());
        }
        Err(e) => return Err(invalid(e)),
    };
    // A jump is a pure function of the request: keep the answer.
    let genome = serde_json::to_string(&request.genome)
        .map_err(|e| ApiError::Internal(format!("genome does not serialise: {e}")))?;
    let key = format!(
        "simulate {genome} {variant:?} {} {} {stride}",
        request.enforce_slip, request.trajectory
    );
    if let Some(body) = state.jumps.get(&key) {
        return Ok(json_bytes(body));
    }
    let body = on_blocking_pool(&state.simulations, move || {
        let (jump, trajectory) = if request.trajectory {
            let (jump, view) = trajectory_view(&leg, &robot, request.genome.x_f0, stride);
            (jump, Some(view))
        } else {
            (leg.simulate(), None)
        };
        // The mode from a second, unrecorded run (cheap; keeps the trajectory path as it is).
        let (_, mode) = crate::problem::mode::simulate(&leg);
        to_json_bytes(&SimulateResponse {
            evaluation: Some(Evaluation::of(&jump, request.enforce_slip).with_mode(mode)),
            trajectory,
            rejected: None,
        })
    })
    .await?;
    state.jumps.put(key, body.clone());
    Ok(json_bytes(body))
}

/// Liveness and database check.
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = Health), (status = 500, body = super::error::ErrorBody)))]
pub async fn healthz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    state.store.ping().await?;
    // Degraded while this process's workers retry a store failure (a full disk, say).
    let reason = state.degraded();
    Ok(Json(Health {
        status: if reason.is_some() { "degraded" } else { "ok" }.into(),
        reason,
        version: env!("CARGO_PKG_VERSION").into(),
    }))
}

/// Prometheus metrics.
#[utoipa::path(get, path = "/metrics", responses((status = 200, content_type = "text/plain", body = String)))]
pub async fn metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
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
    for status in TrialStatus::ALL {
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
    if let Some(write) = &state.metrics.0 {
        write(&mut out);
    }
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

/// The OpenAPI 3.1 document, as this server enforces it (with or without a write token).
pub async fn openapi(State(state): State<AppState>) -> Response {
    static WITH_TOKEN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    static WITHOUT_TOKEN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let text = if state.token.is_some() {
        WITH_TOKEN.get_or_init(|| super::openapi_json_for(true))
    } else {
        WITHOUT_TOKEN.get_or_init(|| super::openapi_json_for(false))
    };
    ([(header::CONTENT_TYPE, "application/json")], text.clone()).into_response()
}

/// Fallback: one error shape for a known path with the wrong method too.
pub async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> ApiError {
    ApiError::MethodNotAllowed(format!("{method} is not allowed on {}", uri.path()))
}

/// Fallback: one error shape for unknown paths too.
pub async fn not_found(uri: axum::http::Uri) -> ApiError {
    ApiError::NotFound(format!("no route for {}", uri.path()))
}

/// The diversity threshold shown with a job's trials: the GA's γ_min, or for the other
/// optimisers the GA's default (0.05·√d), a reference line for their diversity.
fn gamma_min(spec: &JobSpec) -> f64 {
    match spec.optimiser.ga() {
        Some(ga) => ga.gamma_min,
        None => crate::ga::GaSettings::default_gamma_min(spec.problem.bounds().len()),
    }
}
