//! `GET /compare`: the query parsed, every job read, then the statistics
//! ([`crate::api::compare`]).

use axum::Json;
use axum::extract::State;
use serde::Deserialize;
use utoipa::IntoParams;

use crate::api::compare::{self, JobReads};
use crate::api::error::ApiError;
use crate::api::limits::too_large;
use crate::api::query::{ApiQuery, out_of_range};
use crate::api::state::AppState;
use crate::api::views::CompareView;
use crate::problem::Objective;
use crate::store::Series;

/// Most points of a comparison's convergence curve per job.
const CONVERGENCE_POINTS: u32 = 100;

/// `GET /compare`'s query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct CompareQuery {
    /// comma-separated job ids, at most max_compare_jobs (20 by default) distinct ones
    #[param(required = true, pattern = "^[0-9]{1,18}(,[0-9]{1,18}){0,19}$")]
    jobs: Option<String>,
    /// reach counts evaluations to this fraction of the best trial best over the jobs (0 < fraction ≤ 1; default 0.99)
    #[param(exclusive_minimum = 0, maximum = 1)]
    fraction: Option<f64>,
}

impl CompareQuery {
    /// The distinct job ids in the order given (at most `limit`), and the fraction.
    fn parse(&self, limit: u32) -> Result<(Vec<i64>, f64), ApiError> {
        let list = self.jobs.as_deref().ok_or_else(|| {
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
        let fraction = self.fraction.unwrap_or(0.99);
        if !(fraction > 0.0 && fraction <= 1.0) {
            return Err(out_of_range("fraction", fraction));
        }
        if ids.len() > limit as usize {
            return Err(too_large(
                "jobs",
                "max_compare_jobs",
                u64::from(limit),
                ids.len() as u64,
                "the number of distinct job ids",
            ));
        }
        Ok((ids, fraction))
    }
}

/// Compare jobs of any optimisers: trial-best statistics, convergence, evaluations to a target, pairwise tests.
///
/// Convergence is the median (with IQR) of the trials' best fitness so far per generation,
/// with the median evaluations run by then; `reach` counts the evaluations to `fraction` of
/// the best trial best over the compared jobs. Both come from at most CONVERGENCE_POINTS + 1
/// sampled generations of each trial (best so far over the samples), never every row.
#[utoipa::path(get, path = "/compare", params(CompareQuery),
    responses((status = 200, body = CompareView), (status = 404, body = crate::api::error::ErrorBody), (status = 422, body = crate::api::error::ErrorBody)))]
pub async fn compare(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<CompareQuery>,
) -> Result<Json<CompareView>, ApiError> {
    let (ids, fraction) = query.parse(state.limits.max_compare_jobs)?;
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
    let objectives: Vec<Objective> = rows
        .iter()
        .map(|(_, spec)| spec.problem.objective)
        .collect();
    let metric = compare::metric(&objectives)?;
    let mut jobs = Vec::with_capacity(rows.len());
    for (job, spec) in rows {
        // The trial bests come from the trial rows; the convergence curve from at most
        // CONVERGENCE_POINTS generations of each trial, never from every generation row.
        let trials = state.store.trials(job.id).await?;
        let trial_bests = trials
            .iter()
            .filter_map(|t| match metric {
                Series::BestFitness => t.best_fitness,
                Series::Hypervolume => t.hypervolume,
            })
            .collect();
        let every = job.generations.div_ceil(CONVERGENCE_POINTS).max(1);
        let last = job.generations.saturating_sub(1);
        let series = state.store.series(job.id, metric, every, last).await?;
        jobs.push(JobReads {
            optimiser: spec.optimiser.kind().to_string(),
            job,
            trial_bests,
            series,
        });
    }
    Ok(Json(compare::compare(metric, jobs, fraction)))
}
