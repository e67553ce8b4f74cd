//! The time series of a jump: the job's best, a trial's best, or a point of a Pareto job's
//! front; simulated on the blocking pool, the bests' kept.

use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;
use utoipa::IntoParams;

use super::pareto::pareto_of;
use super::trials::{best_genome, best_trial, trial_row};
use super::{job_row, json_bytes, to_json_bytes};
use crate::api::error::ApiError;
use crate::api::limits::{on_blocking_pool, too_large};
use crate::api::query::{self, ApiQuery, StrideQuery};
use crate::api::state::AppState;
use crate::api::views::{BestGenome, BestTrajectory, TrajectoryView};
use crate::model::{Jump, Leg, Robot, TRAJECTORY_COLUMNS, Trajectory, trajectory_row};
use crate::problem::{Battery, Evaluation, JumpMode};
use crate::store::{JobRow, TrialRow};

/// `GET /jobs/{id}/pareto/{point}/trajectory`'s query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PointTrajectoryQuery {
    /// steps between samples, in [1, 1000] (default 10); the robot's steps (t_max / Δt, 15 000 on the prototype) / stride + 2 must not exceed max_trajectory_samples, else 403 (8000 by default: stride ≥ 2 on the prototype)
    #[param(minimum = 1, maximum = 1000)]
    stride: Option<u32>,
    /// jumps the battery estimate supplies (default 100)
    #[param(minimum = 1, maximum = 1000000)]
    jumps: Option<u32>,
    /// the battery's specific energy, Wh/kg, in [1, 1000] (default 150)
    #[param(minimum = 1, maximum = 1000)]
    specific_energy: Option<f64>,
}

/// The jump view of one point of a Pareto job's merged front (`point` indexes the points of
/// `GET /jobs/{id}/pareto` as they are now, cost ascending).
#[utoipa::path(get, path = "/jobs/{id}/pareto/{point}/trajectory",
    params(("id" = i64, Path, description = "job id"), ("point" = u32, Path, description = "index into the merged front, cost ascending", minimum = 0),
           PointTrajectoryQuery),
    responses((status = 200, body = BestTrajectory), (status = 404, body = crate::api::error::ErrorBody),
              (status = 409, body = crate::api::error::ErrorBody)))]
pub async fn get_pareto_trajectory(
    State(state): State<AppState>,
    Path((id, point)): Path<(String, String)>,
    ApiQuery(query): ApiQuery<PointTrajectoryQuery>,
) -> Result<Response, ApiError> {
    let stride = query::stride(query.stride)?;
    let (jumps, specific_energy) = query::battery(query.jumps, query.specific_energy)?;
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
    params(("id" = i64, Path, description = "job id"), StrideQuery),
    responses((status = 200, body = BestTrajectory), (status = 404, body = crate::api::error::ErrorBody)))]
pub async fn get_best_trajectory(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<StrideQuery>,
) -> Result<Response, ApiError> {
    let stride = query.stride()?;
    let job = job_row(&state, &id).await?;
    let trials = state.store.trials(job.id).await?;
    let trial = best_trial(&trials)
        .ok_or_else(|| ApiError::NotFound(format!("job {} has no result yet", job.id)))?;
    trial_trajectory(&state, &job, trial, stride).await
}

/// The time series of one trial's best jump.
#[utoipa::path(get, path = "/jobs/{id}/trials/{trial}/trajectory",
    params(("id" = i64, Path, description = "job id"), ("trial" = u32, Path, description = "trial index", minimum = 0),
           StrideQuery),
    responses((status = 200, body = BestTrajectory), (status = 404, body = crate::api::error::ErrorBody)))]
pub async fn get_trial_trajectory(
    State(state): State<AppState>,
    Path((id, trial)): Path<(String, String)>,
    ApiQuery(query): ApiQuery<StrideQuery>,
) -> Result<Response, ApiError> {
    let stride = query.stride()?;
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

/// A jump of `leg` with its time series, sampled every `stride` steps.
pub(super) fn trajectory_view(
    leg: &Leg,
    robot: &Robot,
    x_f0: f64,
    stride: u32,
) -> (Jump, TrajectoryView) {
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

/// A stride from 1 to 1000 whose trajectory cannot have more samples than the limit.
/// `steps` is the robot's t_max/Δt (15 000 on the prototype).
pub(super) fn check_stride(state: &AppState, stride: u32, steps: u32) -> Result<u32, ApiError> {
    query::stride_in_range(stride)?;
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
