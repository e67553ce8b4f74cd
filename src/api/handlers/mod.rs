//! The route handlers, one file per resource: parse at the edge (paths here, query strings
//! in [`super::query`]), ask the store, shape the answer.
//!
//! `jobs` (submit, list, read, cancel), `trials` (a job's trials and its best genome),
//! `pareto` (a Pareto job's merged front), `trajectories` (the time series of a best jump or
//! a front's point), `generations` (the CSV download), `compare`, `simulate`, and `ops`
//! (health, metrics, the OpenAPI document, the fallbacks).

mod compare;
mod generations;
mod jobs;
mod ops;
mod pareto;
mod simulate;
mod trajectories;
mod trials;

use axum::body::Bytes;
use axum::http::header;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::state::AppState;
use crate::store::JobRow;

pub use compare::*;
pub use generations::*;
pub use jobs::*;
pub use ops::*;
pub use pareto::*;
pub use simulate::*;
pub use trajectories::*;
pub use trials::*;

/// A job id from the path; one that is not a number is no job (404).
fn parse_id(text: &str, what: &str) -> Result<i64, ApiError> {
    text.parse::<i64>()
        .map_err(|_| ApiError::NotFound(format!("no {what} with id {text:?}")))
}

/// The stored job whose id is `id` (404 when there is none).
async fn job_row(state: &AppState, id: &str) -> Result<JobRow, ApiError> {
    let id = parse_id(id, "job")?;
    state
        .store
        .job(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))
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
