//! The state every handler shares: the store, the token, the limits and their slots, the
//! caches, and what the rest of the process hands the API (its metrics and its health).

use std::sync::Arc;
use std::time::Instant;

use prometheus_client::collector::Collector;
use tokio::sync::Notify;

use super::cache::{BestCache, ByteCache, JUMP_CACHE_BYTES, SharedReads, SpecCache};
use super::error::ApiError;
use super::limits::{Limits, Slots};
use crate::problem::JobSpec;
use crate::store::{JobRow, Store};

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// Storage.
    pub store: Arc<dyn Store>,
    /// Bearer token required for writes, when set.
    pub token: Option<Arc<str>>,
    /// Notified when a job is submitted (in-process workers wait on it).
    pub submitted: Arc<Notify>,
    /// The rest of the process's metrics for `/metrics` (its workers' counters, say).
    pub(in crate::api) metrics: Option<Arc<dyn Collector>>,
    /// Why the process is degraded, if it is (its workers retrying a store failure), for
    /// `/healthz`.
    health: HealthHook,
    /// Process start, for uptime.
    pub started: Instant,
    /// What one request may ask for.
    pub(in crate::api) limits: Arc<Limits>,
    /// Slots for simulations and other CPU work (shed with 503 when full).
    pub(in crate::api) simulations: Slots,
    /// Slots for CSV downloads and comparisons (shed with 503 when full).
    pub(in crate::api) downloads: Slots,
    /// Submissions one at a time, so the active-jobs limit holds in this process.
    pub(in crate::api) submit_lock: Arc<tokio::sync::Mutex<()>>,
    /// Answers of `POST /simulate` and the trajectory routes, by request: jumps are
    /// immutable.
    pub(in crate::api) jumps: Arc<ByteCache>,
    /// Validated specs by job id.
    specs: Arc<SpecCache>,
    /// Simulated best genomes by (job, trial, generation found).
    pub(in crate::api) bests: Arc<BestCache>,
    /// Reads of `GET /jobs/{id}/best` by job, shared by concurrent requests.
    pub(in crate::api) best_reads: Arc<SharedReads>,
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

impl AppState {
    /// State over `store`, with an optional write token and the default [`Limits`].
    pub fn new(store: Arc<dyn Store>, token: Option<String>) -> AppState {
        let limits = Limits::default();
        AppState {
            store,
            token: token.filter(|t| !t.is_empty()).map(Arc::from),
            submitted: Arc::new(Notify::new()),
            metrics: None,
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

    /// The same state with `collector` adding the rest of the process's metrics to
    /// `/metrics` (its workers' counters, say), after the store's.
    pub fn with_metrics(mut self, collector: impl Collector) -> AppState {
        self.metrics = Some(Arc::new(collector));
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

    /// The validated spec of a stored job (parsed once per job: jobs are immutable).
    pub(crate) fn spec(&self, job: &JobRow) -> Result<Arc<JobSpec>, ApiError> {
        self.specs.spec(job)
    }
}
