//! The router: every route, the fallbacks and the layers (auth, guard, body limit, timeout,
//! CORS).

use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderValue, Method, header};
use axum::middleware;
use axum::routing::{get, post};
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::timeout::TimeoutLayer;

use super::error::BODY_LIMIT;
use super::state::AppState;
use super::{auth, dashboard, guard, handlers};

/// HTTP options beyond the state.
#[derive(Debug, Clone)]
pub struct HttpOptions {
    /// Allowed CORS origins (`scheme://host[:port]`, or `*`); empty = CORS off. They may
    /// also write, which other origins may not.
    pub cors_origins: Vec<String>,
    /// Request timeout (default 30 s).
    pub request_timeout: Option<Duration>,
    /// The server listens on loopback only: refuse a `Host` that is not a loopback name
    /// (DNS rebinding). On by default.
    pub loopback_only: bool,
}

impl Default for HttpOptions {
    fn default() -> Self {
        HttpOptions {
            cors_origins: Vec::new(),
            request_timeout: None,
            loopback_only: true,
        }
    }
}

/// The router with every route and layer.
pub fn app(state: AppState) -> Router {
    app_with(state, &HttpOptions::default())
}

/// [`app`] with HTTP options.
pub fn app_with(state: AppState, options: &HttpOptions) -> Router {
    let mut router = Router::new()
        .route("/jobs", post(handlers::create_job).get(handlers::list_jobs))
        .route("/jobs/{id}", get(handlers::get_job))
        .route("/jobs/{id}/best", get(handlers::get_best))
        .route("/jobs/{id}/pareto", get(handlers::get_pareto))
        .route(
            "/jobs/{id}/pareto/{point}/trajectory",
            get(handlers::get_pareto_trajectory),
        )
        .route(
            "/jobs/{id}/best/trajectory",
            get(handlers::get_best_trajectory),
        )
        .route("/jobs/{id}/trials", get(handlers::list_trials))
        .route("/jobs/{id}/trials/{trial}", get(handlers::get_trial))
        .route(
            "/jobs/{id}/trials/{trial}/trajectory",
            get(handlers::get_trial_trajectory),
        )
        .route("/jobs/{id}/generations.csv", get(handlers::generations_csv))
        .route("/jobs/{id}/cancel", post(handlers::cancel_job))
        .route("/compare", get(handlers::compare))
        .route("/simulate", post(handlers::simulate))
        .route("/healthz", get(handlers::healthz))
        .route("/metrics", get(handlers::metrics))
        .route("/openapi.json", get(handlers::openapi))
        .merge(dashboard::routes())
        .fallback(handlers::not_found)
        .method_not_allowed_fallback(handlers::method_not_allowed)
        .layer(middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ))
        .layer(middleware::from_fn_with_state(
            guard::Guard {
                loopback_only: options.loopback_only,
                origins: options
                    .cors_origins
                    .iter()
                    .map(|o| o.to_ascii_lowercase())
                    .collect(),
            },
            guard::guard,
        ))
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(TimeoutLayer::with_status_code(
            axum::http::StatusCode::REQUEST_TIMEOUT,
            options.request_timeout.unwrap_or(Duration::from_secs(30)),
        ))
        .with_state(state);
    if !options.cors_origins.is_empty() {
        // `*` is "any origin": tower-http refuses it inside a list (it panicked here).
        let allow = if options.cors_origins.iter().any(|o| o == "*") {
            AllowOrigin::any()
        } else {
            AllowOrigin::list(
                options
                    .cors_origins
                    .iter()
                    .filter_map(|o| HeaderValue::from_str(o).ok()),
            )
        };
        router = router.layer(
            CorsLayer::new()
                .allow_origin(allow)
                .allow_methods([Method::GET, Method::POST])
                .allow_headers([header::AUTHORIZATION, header::CONTENT_TYPE])
                .expose_headers([header::RETRY_AFTER, header::LOCATION]),
        );
    }
    router
}
