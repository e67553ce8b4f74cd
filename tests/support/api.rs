//! The API in process: the real router over a fresh SQLite database in a temporary
//! directory, requests sent with `tower::ServiceExt::oneshot`, and a worker driven by hand
//! to finish jobs, so each test is deterministic and quick.

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::http::{HeaderMap, Method, Request, StatusCode, header};
use serde_json::Value;
use tower::ServiceExt;

use evojump::api::{AppState, HttpOptions, Limits, app, app_with};
use evojump::store::Store;
use evojump::store::sqlite::SqliteStore;
use evojump::worker::{TrialEnd, Worker, WorkerConfig, WorkerStats};

/// The API over a fresh database in a temporary directory.
pub struct Api {
    pub router: Router,
    pub store: Arc<dyn Store>,
    _dir: tempfile::TempDir,
}

/// What the server answered.
pub struct Reply {
    pub status: StatusCode,
    pub headers: HeaderMap,
    /// The body as sent.
    pub bytes: Vec<u8>,
    /// The body as JSON, `null` when it is not JSON.
    pub body: Value,
}

impl Reply {
    /// The body as JSON; panics (showing the body) when it is not JSON.
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.bytes).unwrap_or_else(|e| {
            panic!(
                "body is not JSON ({e}): {}",
                String::from_utf8_lossy(&self.bytes)
            )
        })
    }

    pub fn text(&self) -> String {
        String::from_utf8(self.bytes.clone()).expect("body is UTF-8")
    }

    /// The header `name`; panics when it is missing.
    pub fn header(&self, name: header::HeaderName) -> &str {
        self.headers
            .get(&name)
            .unwrap_or_else(|| panic!("no {name} header"))
            .to_str()
            .expect("header is ASCII")
    }
}

/// Send `request` to `router` and read the whole answer.
pub async fn send_to(router: &Router, request: Request<Body>) -> Reply {
    let response = router
        .clone()
        .oneshot(request)
        .await
        .expect("router is infallible");
    let status = response.status();
    let headers = response.headers().clone();
    let bytes = axum::body::to_bytes(response.into_body(), usize::MAX)
        .await
        .expect("read body")
        .to_vec();
    let body = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
    Reply {
        status,
        headers,
        bytes,
        body,
    }
}

impl Api {
    /// The router `build` makes over a fresh SQLite store.
    pub async fn over(build: impl FnOnce(Arc<dyn Store>) -> Router) -> Api {
        let dir = tempfile::tempdir().expect("temp dir");
        let url = format!("sqlite://{}", dir.path().join("db").display());
        let store: Arc<dyn Store> = Arc::new(SqliteStore::open(&url).await.expect("open store"));
        Api {
            router: build(store.clone()),
            store,
            _dir: dir,
        }
    }

    /// `app` with the default limits and an optional write token.
    pub async fn new(token: Option<&str>) -> Api {
        let token = token.map(String::from);
        Api::over(|store| app(AppState::new(store, token))).await
    }

    /// `app_with` these limits and HTTP options, without a token.
    pub async fn with_limits(limits: Limits, options: HttpOptions) -> Api {
        Api::over(|store| app_with(AppState::new(store, None).with_limits(limits), &options)).await
    }

    /// Send a request with exactly these headers.
    pub async fn request(
        &self,
        method: Method,
        uri: &str,
        headers: &[(&str, &str)],
        body: &str,
    ) -> Reply {
        let mut request = Request::builder().method(method).uri(uri);
        for (name, value) in headers {
            request = request.header(*name, *value);
        }
        let request = request.body(Body::from(body.to_string())).expect("request");
        send_to(&self.router, request).await
    }

    /// Send a request declared as JSON, with the bearer `token` if one is given.
    pub async fn send(
        &self,
        method: Method,
        uri: &str,
        body: impl Into<Body>,
        token: Option<&str>,
    ) -> Reply {
        let mut request = Request::builder()
            .method(method)
            .uri(uri)
            .header(header::CONTENT_TYPE, "application/json");
        if let Some(token) = token {
            request = request.header(header::AUTHORIZATION, format!("Bearer {token}"));
        }
        send_to(&self.router, request.body(body.into()).expect("request")).await
    }

    /// [`Api::send`] with an optional JSON body, answering the status and the JSON body
    /// (`null` when the answer is not JSON).
    pub async fn call(
        &self,
        method: Method,
        uri: &str,
        body: Option<Value>,
    ) -> (StatusCode, Value) {
        let body = body.map_or(Body::empty(), |body| Body::from(body.to_string()));
        let reply = self.send(method, uri, body, None).await;
        (reply.status, reply.body)
    }

    pub async fn get(&self, uri: &str) -> Reply {
        self.send(Method::GET, uri, Body::empty(), None).await
    }

    /// GET that must answer 200 with JSON.
    pub async fn get_json(&self, uri: &str) -> Value {
        let reply = self.get(uri).await;
        assert_eq!(reply.status, StatusCode::OK, "GET {uri}: {}", reply.text());
        reply.json()
    }

    pub async fn post(&self, uri: &str, body: &str) -> Reply {
        self.send(Method::POST, uri, body.to_string(), None).await
    }

    pub async fn post_json(&self, uri: &str, body: &Value) -> Reply {
        self.post(uri, &body.to_string()).await
    }

    /// Submit a job that must be accepted; returns its id.
    pub async fn submit(&self, request: &Value) -> i64 {
        let reply = self.post("/jobs", &request.to_string()).await;
        assert_eq!(reply.status, StatusCode::CREATED, "{}", reply.text());
        reply.json()["id"].as_i64().expect("job id")
    }

    /// `total` of `GET /jobs`: how many jobs are stored.
    pub async fn job_total(&self) -> u64 {
        self.get_json("/jobs").await["total"]
            .as_u64()
            .expect("total")
    }

    /// Run up to `max_trials` claimable trials to the end with one worker driven by hand;
    /// each must complete.
    pub async fn run_trials(&self, max_trials: usize) {
        let config = WorkerConfig::new(0, Duration::from_secs(30));
        let (owner, lease) = (config.owner.clone(), config.lease);
        let mut worker = Worker::new(self.store.clone(), config, Arc::new(WorkerStats::default()));
        let (_shutdown_tx, shutdown_rx) = tokio::sync::watch::channel(false);
        for _ in 0..max_trials {
            let Some(claim) = self.store.claim_trial(&owner, lease).await.expect("claim") else {
                return;
            };
            let end = worker
                .run_claim(&claim, &shutdown_rx)
                .await
                .expect("trial runs");
            assert_eq!(end, TrialEnd::Completed);
        }
    }

    /// Run every claimable trial to the end.
    pub async fn run_all(&self) {
        self.run_trials(usize::MAX).await;
    }
}
