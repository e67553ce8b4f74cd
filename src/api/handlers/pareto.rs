//! A Pareto job's merged front: every point decoded and simulated, kept per progress.

use std::collections::HashMap;

use axum::extract::{Path, State};
use axum::response::Response;

use super::{job_row, json_bytes, to_json_bytes};
use crate::api::error::ApiError;
use crate::api::limits::on_blocking_pool;
use crate::api::query::{ApiQuery, BatteryQuery};
use crate::api::state::AppState;
use crate::api::views::{ParetoPoint, ParetoTrial, ParetoView};
use crate::problem::{Battery, Cost, JobSpec, Objective, front};
use crate::store::JobRow;

/// The merged front of a Pareto job, every point decoded and simulated.
#[utoipa::path(get, path = "/jobs/{id}/pareto",
    params(("id" = i64, Path, description = "job id"), BatteryQuery),
    responses((status = 200, body = ParetoView), (status = 404, body = crate::api::error::ErrorBody),
              (status = 409, body = crate::api::error::ErrorBody), (status = 422, body = crate::api::error::ErrorBody),
              (status = 503, body = crate::api::error::ErrorBody)))]
pub async fn get_pareto(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<BatteryQuery>,
) -> Result<Response, ApiError> {
    let (jumps, specific_energy) = query.battery()?;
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
        let problem = &spec.problem;
        let merged = front::merged_front(problem, stored);
        let hypervolume = front::front_hypervolume(&merged, reference);
        let mut points = Vec::with_capacity(merged.len());
        for merged in merged {
            let evaluation = merged.evaluation.map_err(|e| {
                ApiError::Internal(format!("stored front genome does not simulate: {e}"))
            })?;
            let point = &merged.point;
            points.push(ParetoPoint {
                trial: merged.trial,
                generation: point.generation,
                fitness: point.fitness,
                cost: point.cost,
                height: evaluation.height,
                genome: merged.genome,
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
            hypervolume,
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
pub(super) fn pareto_of(job: &JobRow, spec: &JobSpec) -> Result<(Cost, [f64; 2]), ApiError> {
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
