//! HTTP: axum routes, the error shape, auth, OpenAPI and the dashboard's assets. The only
//! module that knows HTTP; it talks to storage and the problem layer, never to workers: a
//! submission only notifies [`AppState::submitted`], and `/metrics` appends what the
//! process hands it ([`AppState::with_metrics`]).

mod dashboard;
pub mod error;
mod guard;
mod handlers;
pub mod limits;
mod robot;
pub mod views;
pub mod wire;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::Router;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{HeaderValue, Method, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use subtle::ConstantTimeEq;
use tokio::sync::Notify;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::timeout::TimeoutLayer;
use utoipa::OpenApi;

use crate::problem::{JobRequest, JobSpec};
use crate::store::{JobRow, Store};
use error::ApiError;
pub use limits::Limits;
use limits::Slots;

/// Largest request body, bytes.
pub const BODY_LIMIT: usize = 1024 * 1024;

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// Storage.
    pub store: Arc<dyn Store>,
    /// Bearer token required for writes, when set.
    pub token: Option<Arc<str>>,
    /// Notified when a job is submitted (in-process workers wait on it).
    pub submitted: Arc<Notify>,
    /// More Prometheus text for `/metrics`, from the rest of the process.
    metrics: MetricsHook,
    /// Why the process is degraded, if it is (its workers retrying a store failure), for
    /// `/healthz`.
    health: HealthHook,
    /// Process start, for uptime.
    pub started: Instant,
    /// What one request may ask for.
    limits: Arc<Limits>,
    /// Slots for simulations and other CPU work (shed with 503 when full).
    simulations: Slots,
    /// Slots for CSV downloads and comparisons (shed with 503 when full).
    downloads: Slots,
    /// Submissions one at a time, so the active-jobs limit holds in this process.
    submit_lock: Arc<tokio::sync::Mutex<()>>,
    /// Answers of `POST /simulate` and the trajectory routes, by request: jumps are
    /// immutable.
    jumps: Arc<ByteCache>,
    /// Validated specs by job id: jobs are immutable, so parse each once.
    specs: Arc<Mutex<HashMap<i64, Arc<JobSpec>>>>,
    /// Simulated best genomes by (job, trial, generation found): immutable too.
    bests: Arc<Mutex<HashMap<BestKey, views::BestGenome>>>,
    /// Reads of `GET /jobs/{id}/best` by job, shared by concurrent requests (see
    /// [`AppState::best_view`]).
    best_reads: Arc<Mutex<HashMap<i64, BestReads>>>,
    /// Wakes requests waiting for a `/best` read.
    best_read_done: Arc<Notify>,
}

/// The `/best` reads of one job.
#[derive(Debug, Default)]
struct BestReads {
    /// Reads started so far; the one in flight, if any, is number `started`.
    started: u64,
    /// A read is in flight.
    reading: bool,
    /// The latest successful read: its number and response.
    latest: Option<(u64, views::BestView)>,
}

/// (job, trial, generation that found the best).
type BestKey = (i64, u32, u32);

/// Most cached best genomes before the cache starts over.
const BEST_CACHE_LIMIT: usize = 10_000;

/// Appends Prometheus text to a `/metrics` answer.
type MetricsWriter = dyn Fn(&mut String) + Send + Sync;

/// A writer of extra `/metrics` lines.
#[derive(Clone, Default)]
struct MetricsHook(Option<Arc<MetricsWriter>>);

impl std::fmt::Debug for MetricsHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "MetricsHook(set)"
        } else {
            "MetricsHook(none)"
        })
    }
}

/// Says why the process is degraded, or `None`.
type HealthProbe = dyn Fn() -> Option<String> + Send + Sync;

/// A probe of the rest of the process's health.
#[derive(Clone, Default)]
struct HealthHook(Option<Arc<HealthProbe>>);

impl std::fmt::Debug for HealthHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "HealthHook(set)"
        } else {
            "HealthHook(none)"
        })
    }
}

/// Response bodies by key, up to a total size; full, it starts over (entries are cheap to
/// recompute, and starting over bounds memory without bookkeeping).
#[derive(Debug)]
pub(crate) struct ByteCache {
    entries: Mutex<(HashMap<String, axum::body::Bytes>, usize)>,
    budget: usize,
}

impl ByteCache {
    fn new(budget: usize) -> ByteCache {
        ByteCache {
            entries: Mutex::new((HashMap::new(), 0)),
            budget,
        }
    }

    pub(crate) fn get(&self, key: &str) -> Option<axum::body::Bytes> {
        let entries = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        entries.0.get(key).cloned()
    }

    pub(crate) fn put(&self, key: String, body: axum::body::Bytes) {
        if body.len() > self.budget / 4 {
            return;
        }
        let mut entries = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        if entries.1 + body.len() > self.budget {
            entries.0.clear();
            entries.1 = 0;
        }
        entries.1 += body.len();
        if let Some(old) = entries.0.insert(key, body) {
            entries.1 -= old.len();
        }
    }
}

/// Bytes of simulated answers kept.
const JUMP_CACHE_BYTES: usize = 32 * 1024 * 1024;

impl AppState {
    /// State over `store`, with an optional write token and the default [`Limits`].
    pub fn new(store: Arc<dyn Store>, token: Option<String>) -> AppState {
        let limits = Limits::default();
        AppState {
            store,
            token: token.filter(|t| !t.is_empty()).map(Arc::from),
            submitted: Arc::new(Notify::new()),
            metrics: MetricsHook::default(),
            health: HealthHook::default(),
            started: Instant::now(),
            simulations: Slots::new(
                limits.max_concurrent_simulations,
                "max_concurrent_simulations",
            ),
            downloads: Slots::new(limits.max_concurrent_downloads, "max_concurrent_downloads"),
            limits: Arc::new(limits),
            submit_lock: Arc::default(),
            jumps: Arc::new(ByteCache::new(JUMP_CACHE_BYTES)),
            specs: Arc::default(),
            bests: Arc::default(),
            best_reads: Arc::default(),
            best_read_done: Arc::new(Notify::new()),
        }
    }

    /// The same state with these limits.
    pub fn with_limits(mut self, limits: Limits) -> AppState {
        self.simulations = Slots::new(
            limits.max_concurrent_simulations,
            "max_concurrent_simulations",
        );
        self.downloads = Slots::new(limits.max_concurrent_downloads, "max_concurrent_downloads");
        self.limits = Arc::new(limits);
        self
    }

    /// The same state with `write` appending Prometheus text to `/metrics` (the process's
    /// workers' counters, say).
    pub fn with_metrics(mut self, write: impl Fn(&mut String) + Send + Sync + 'static) -> AppState {
        self.metrics = MetricsHook(Some(Arc::new(write)));
        self
    }

    /// The same state with `probe` saying why the process is degraded (`/healthz`).
    pub fn with_health(
        mut self,
        probe: impl Fn() -> Option<String> + Send + Sync + 'static,
    ) -> AppState {
        self.health = HealthHook(Some(Arc::new(probe)));
        self
    }

    /// Why the process is degraded, if it is.
    pub(crate) fn degraded(&self) -> Option<String> {
        self.health.0.as_ref().and_then(|probe| probe())
    }

    /// The limits in force.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Job `id`'s `/best` response, from a read of the database that started after this call
    /// did — so it is never older than the request — but shared: requests that arrive while a
    /// read is in flight wait for the next one and all take its result, so 50 pollers cost
    /// one read at a time, not 50. An ended job's response is kept: it never changes.
    pub(crate) async fn best_view<F, Fut>(
        &self,
        id: i64,
        read: F,
    ) -> Result<views::BestView, ApiError>
    where
        F: Fn() -> Fut,
        Fut: std::future::Future<Output = Result<views::BestView, ApiError>>,
    {
        let mut needed = None;
        loop {
            let notified = self.best_read_done.notified();
            tokio::pin!(notified);
            let number = {
                let mut reads = self.best_reads.lock().unwrap_or_else(|p| p.into_inner());
                if reads.len() >= BEST_CACHE_LIMIT && !reads.contains_key(&id) {
                    reads.retain(|_, r| r.reading);
                }
                let job = reads.entry(id).or_default();
                // The first read to start after this call.
                let needed = *needed.get_or_insert(job.started + 1);
                if let Some((number, view)) = &job.latest
                    && (*number >= needed || view.status.is_finished())
                {
                    return Ok(view.clone());
                }
                if job.reading {
                    // Register before unlocking, so the end of the read cannot be missed.
                    notified.as_mut().enable();
                    None
                } else {
                    job.reading = true;
                    job.started += 1;
                    Some(job.started)
                }
            };
            let Some(number) = number else {
                notified.await;
                continue;
            };
            // This request reads; the guard hands the turn on even if it is dropped midway.
            let mut turn = ReadTurn {
                state: self,
                id,
                number,
                view: None,
            };
            let result = read().await;
            if let Ok(view) = &result {
                turn.view = Some(view.clone());
            }
            drop(turn);
            return result;
        }
    }

    pub(crate) fn cached_best(&self, key: BestKey) -> Option<views::BestGenome> {
        let cache = self
            .bests
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        cache.get(&key).cloned()
    }

    pub(crate) fn cache_best(&self, key: BestKey, best: views::BestGenome) {
        let mut cache = self
            .bests
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if cache.len() >= BEST_CACHE_LIMIT {
            cache.clear();
        }
        cache.insert(key, best);
    }

    /// The validated spec of a stored job.
    pub(crate) fn spec(&self, job: &JobRow) -> Result<Arc<JobSpec>, ApiError> {
        let mut cache = self
            .specs
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(spec) = cache.get(&job.id) {
            return Ok(spec.clone());
        }
        let request: JobRequest = serde_json::from_str(&job.spec_json).map_err(|e| {
            ApiError::Internal(format!("stored spec of job {} does not parse: {e}", job.id))
        })?;
        let spec = Arc::new(request.validate(job.seed).map_err(|e| {
            ApiError::Internal(format!(
                "stored spec of job {} does not validate: {e}",
                job.id
            ))
        })?);
        cache.insert(job.id, spec.clone());
        Ok(spec)
    }
}

/// The turn of the request reading a job's `/best`: when it ends (done, failed or dropped),
/// it records the result, if any, and wakes the waiting requests.
struct ReadTurn<'a> {
    state: &'a AppState,
    id: i64,
    number: u64,
    view: Option<views::BestView>,
}

impl Drop for ReadTurn<'_> {
    fn drop(&mut self) {
        {
            let mut reads = self
                .state
                .best_reads
                .lock()
                .unwrap_or_else(|p| p.into_inner());
            let job = reads.entry(self.id).or_default();
            job.reading = false;
            if let Some(view) = self.view.take() {
                job.latest = Some((self.number, view));
            }
        }
        self.state.best_read_done.notify_waiters();
    }
}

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

/// Writes (every method but GET/HEAD/OPTIONS) need the bearer token when one is set.
async fn require_token(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let is_read = matches!(
        *request.method(),
        Method::GET | Method::HEAD | Method::OPTIONS
    );
    if let (false, Some(token)) = (is_read, &state.token) {
        let presented = request
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .unwrap_or("");
        let matches: bool = presented.as_bytes().ct_eq(token.as_bytes()).into();
        if !matches {
            let message = if presented.is_empty() {
                "this server needs Authorization: Bearer <token> for writes"
            } else {
                "the bearer token is wrong"
            };
            return ApiError::Unauthorized(message.to_string()).into_response();
        }
    }
    next.run(request).await
}

/// The OpenAPI document of this API.
#[derive(OpenApi)]
#[openapi(
    info(title = "evojump", description = "Evolve the highest jump of a two-link leg with series-elastic actuators: submit GA jobs, follow their trials, compare them."),
    paths(
        handlers::create_job, handlers::list_jobs, handlers::get_job, handlers::get_best,
        handlers::get_pareto, handlers::get_pareto_trajectory, handlers::get_best_trajectory, handlers::list_trials, handlers::get_trial,
        handlers::get_trial_trajectory, handlers::generations_csv, handlers::cancel_job,
        handlers::compare, handlers::simulate, handlers::healthz, handlers::metrics
    ),
    modifiers(&BearerAuth, &ErrorResponses)
)]
pub struct ApiDoc;

/// Adds to every operation each error status it can answer, with the error schema (and
/// `Retry-After` on 429 and 503), from one table rather than one list per handler.
struct ErrorResponses;

/// The error statuses of `method path`, beyond what the handler's own annotation lists.
fn error_statuses(method: &str, path: &str) -> &'static [u16] {
    match (method, path) {
        ("post", "/jobs") => &[400, 401, 403, 413, 415, 422, 429, 500],
        ("post", "/simulate") => &[400, 401, 403, 413, 415, 422, 500, 503],
        ("post", _) => &[401, 403, 404, 409, 415, 500],
        ("get", "/jobs") => &[403, 422, 500],
        ("get", "/compare") => &[403, 404, 422, 500, 503],
        ("get", "/healthz" | "/metrics") => &[403, 500],
        ("get", p) if p.ends_with("/trajectory") => &[403, 404, 422, 500, 503],
        ("get", "/jobs/{id}/trials/{trial}") => &[403, 404, 422, 500, 503],
        ("get", "/jobs/{id}/best") => &[403, 404, 422, 500, 503],
        ("get", "/jobs/{id}/pareto") => &[403, 404, 409, 422, 500, 503],
        ("get", "/jobs/{id}/generations.csv") => &[403, 404, 500, 503],
        _ => &[403, 404, 500],
    }
}

fn error_description(status: u16) -> &'static str {
    match status {
        400 => "The body is not JSON.",
        401 => "A write without the right bearer token (when the server has one).",
        403 => {
            "A cross-site write (Origin or Sec-Fetch-Site; `forbidden`), a Host that is not a loopback name on a loopback server (`forbidden`), or past one of the server's limits (`limit_exceeded`: `error.field` names the field that asked too much, the message the limit, its value and what was asked)."
        }
        404 => "No such job, trial or result.",
        409 => "The job already ended.",
        413 => "The body is larger than 1 MiB.",
        415 => "The body is not Content-Type: application/json.",
        422 => {
            "Breaks a rule of the request schema; `error.field` names the field, the message the rule and the value."
        }
        429 => "max_active_jobs jobs are queued or running; retry after Retry-After seconds.",
        500 => "Internal error (the message has a request id; the cause is logged).",
        503 => {
            "Every slot for this kind of work is taken (max_concurrent_simulations or max_concurrent_downloads); retry after Retry-After seconds."
        }
        _ => "Error.",
    }
}

impl utoipa::Modify for ErrorResponses {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::{
            ContentBuilder, Ref, ResponseBuilder, header::HeaderBuilder, schema::Type,
        };
        for (path, item) in openapi.paths.paths.iter_mut() {
            for (method, operation) in [("get", &mut item.get), ("post", &mut item.post)] {
                let Some(operation) = operation.as_mut() else {
                    continue;
                };
                for &status in error_statuses(method, path) {
                    let mut response = ResponseBuilder::new()
                        .description(error_description(status))
                        .content(
                            "application/json",
                            ContentBuilder::new()
                                .schema(Some(Ref::from_schema_name("ErrorBody")))
                                .build(),
                        );
                    if matches!(status, 429 | 503) {
                        response = response.header(
                            "Retry-After",
                            HeaderBuilder::new()
                                .schema(
                                    utoipa::openapi::ObjectBuilder::new()
                                        .schema_type(Type::Integer)
                                        .minimum(Some(1)),
                                )
                                .description(Some("Seconds to wait before retrying."))
                                .build(),
                        );
                    }
                    operation
                        .responses
                        .responses
                        .insert(status.to_string(), response.build().into());
                }
            }
        }
    }
}

struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
        );
    }
}

/// The OpenAPI document as pretty JSON, as a server with a write token serves it (what
/// `openapi/openapi.json` holds): every write names the bearer scheme.
pub fn openapi_json() -> String {
    openapi_json_for(true)
}

/// The OpenAPI document a server serves: with a write token, every write requires the
/// bearer scheme; without one (a loopback server, or `--allow-anonymous-writes`), no
/// operation requires it, so the document states what the server enforces.
pub fn openapi_json_for(token_required: bool) -> String {
    let mut doc = ApiDoc::openapi();
    // The gene classes the hand-written `Genes` schema refers to.
    if let Some(components) = doc.components.as_mut() {
        components.schemas.extend(wire::GenesDoc::components());
    }
    if !token_required {
        for item in doc.paths.paths.values_mut() {
            for operation in [&mut item.get, &mut item.post].into_iter().flatten() {
                operation.security = None;
                operation.responses.responses.remove("401");
            }
        }
        if let Some(description) = doc.info.description.as_mut() {
            description.push_str(
                "\n\nThis server has no write token: writes need no Authorization header.",
            );
        }
    }
    let mut text = doc
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    text.push('\n');
    text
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
        .layer(middleware::from_fn_with_state(state.clone(), require_token))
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
