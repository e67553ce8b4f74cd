//! `POST /simulate`: one genome's jump (and its time series), kept by request.

use axum::Json;
use axum::extract::State;
use axum::response::{IntoResponse, Response};

use super::trajectories::{check_stride, trajectory_view};
use super::{json_bytes, to_json_bytes};
use crate::api::error::{ApiError, ApiJson};
use crate::api::limits::on_blocking_pool;
use crate::api::state::AppState;
use crate::api::views::{Rejection, SimulateRequest, SimulateResponse};
use crate::model::{GenomeError, Leg, Scope};
use crate::problem::Evaluation;

/// Simulate one genome.
#[utoipa::path(post, path = "/simulate", request_body = crate::api::wire::SimulateRequestDoc,
    responses((status = 200, body = SimulateResponse), (status = 400, body = crate::api::error::ErrorBody),
              (status = 401, body = crate::api::error::ErrorBody), (status = 422, body = crate::api::error::ErrorBody)),
    security(("bearer" = [])))]
pub async fn simulate(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<SimulateRequest>,
) -> Result<Response, ApiError> {
    let variant = request.model.unwrap_or_default();
    let invalid = |e: GenomeError| {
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
        Err(e) if e.scope == Scope::Leg => {
            return Ok(Json(SimulateResponse {
                evaluation: None,
                trajectory: None,
                rejected: Some(Rejection {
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
