//! A job's trials, one trial with its generations, and the job's best genome (decoded,
//! simulated, cached).

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use serde::Deserialize;
use utoipa::IntoParams;

use super::{job_row, parse_id};
use crate::api::error::ApiError;
use crate::api::limits::on_blocking_pool;
use crate::api::query::{ApiQuery, BatteryQuery};
use crate::api::state::AppState;
use crate::api::views::{BestGenome, BestView, GenerationView, TrialDetail, TrialList, TrialView};
use crate::problem::{Battery, JobSpec, JumpMode, objective};
use crate::store::{JobRow, TrialRow};

/// `GET /jobs/{id}/trials/{trial}`'s query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct TrialQuery {
    /// only generations after this one
    #[param(minimum = 0)]
    after: Option<u32>,
}

/// Every trial of a job.
#[utoipa::path(get, path = "/jobs/{id}/trials", params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = TrialList), (status = 404, body = crate::api::error::ErrorBody)))]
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
           TrialQuery),
    responses((status = 200, body = TrialDetail), (status = 404, body = crate::api::error::ErrorBody), (status = 422, body = crate::api::error::ErrorBody)))]
pub async fn get_trial(
    State(state): State<AppState>,
    Path((id, trial)): Path<(String, String)>,
    ApiQuery(query): ApiQuery<TrialQuery>,
) -> Result<Json<TrialDetail>, ApiError> {
    let after = query.after;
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

/// The best genome so far, decoded, with its jump (also while the job runs).
#[utoipa::path(get, path = "/jobs/{id}/best", params(("id" = i64, Path, description = "job id"), BatteryQuery),
    responses((status = 200, body = BestView), (status = 404, body = crate::api::error::ErrorBody)))]
pub async fn get_best(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<ApiQuery<BatteryQuery>, ApiError>,
) -> Result<Json<BestView>, ApiError> {
    // A job id that is not a number answers 404 before a bad query value does.
    let job_id = parse_id(&id, "job")?;
    let ApiQuery(query) = query?;
    let (jumps, specific_energy) = query.battery()?;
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
    let mut view = state.best_reads.view(job_id, read).await?;
    if let Some(best) = &mut view.best {
        best.battery = Battery::of(best.evaluation.energy_elec, jumps, specific_energy);
    }
    Ok(Json(view))
}

pub(super) async fn trial_row(
    state: &AppState,
    job: &JobRow,
    trial: &str,
) -> Result<TrialRow, ApiError> {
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

pub(super) fn best_trial(trials: &[TrialRow]) -> Option<&TrialRow> {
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

/// The decoded, simulated best genome of a trial — cached: a trial's best at a given
/// generation never changes, and simulating it on every poll is most of a `/best` request.
/// The simulation runs on the blocking pool.
pub(super) async fn best_genome(
    state: &AppState,
    spec: &Arc<JobSpec>,
    trial: &TrialRow,
) -> Result<Option<BestGenome>, ApiError> {
    let Some(generation) = trial.best_generation else {
        return Ok(None);
    };
    let key = (trial.job_id, trial.trial, generation);
    if let Some(best) = state.bests.get(key) {
        return Ok(Some(best));
    }
    let (spec, row) = (spec.clone(), trial.clone());
    let best = on_blocking_pool(&state.simulations, move || simulate_best(&spec, &row)).await?;
    if let Some(best) = &best {
        state.bests.put(key, best.clone());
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

/// The diversity threshold shown with a job's trials: the GA's γ_min, or for the other
/// optimisers the GA's default (0.05·√d), a reference line for their diversity.
fn gamma_min(spec: &JobSpec) -> f64 {
    match spec.optimiser.ga() {
        Some(ga) => ga.gamma_min,
        None => crate::ga::GaSettings::default_gamma_min(spec.problem.bounds().len()),
    }
}
