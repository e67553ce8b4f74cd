//! Operations: health, metrics, the OpenAPI document and the fallbacks.

use axum::Json;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};

use crate::api::error::ApiError;
use crate::api::metrics;
use crate::api::openapi::openapi_json_for;
use crate::api::state::AppState;
use crate::api::views::Health;

/// Liveness and database check.
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = Health), (status = 500, body = crate::api::error::ErrorBody)))]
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
    let text = metrics::render(stats, state.metrics.as_ref(), state.started.elapsed())
        .map_err(|e| ApiError::Internal(format!("encoding the metrics: {e}")))?;
    Ok(([(header::CONTENT_TYPE, metrics::CONTENT_TYPE)], text).into_response())
}

/// The OpenAPI 3.1 document, as this server enforces it (with or without a write token).
pub async fn openapi(State(state): State<AppState>) -> Response {
    static WITH_TOKEN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    static WITHOUT_TOKEN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let text = if state.token.is_some() {
        WITH_TOKEN.get_or_init(|| openapi_json_for(true))
    } else {
        WITHOUT_TOKEN.get_or_init(|| openapi_json_for(false))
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
