//! What one request may ask of the server: sizes of jobs and answers, and how much CPU work
//! the API does at once. Each refusal names the limit, its flag and its value.

use std::sync::Arc;

use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::error::ApiError;
pub use super::error::{JOB_RETRY_AFTER_S, RETRY_AFTER_S};

/// The API's limits (`serve --max-…`, `EVOJUMP_MAX_…`).
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Most evaluations (trials × generations × population) per job.
    pub max_evaluations_per_job: u64,
    /// Most recorded evaluation rows per job (`record_evaluations`).
    pub max_recorded_evaluations: u64,
    /// Most free genes per problem.
    pub max_genes: u32,
    /// Most current steps per motor.
    pub max_steps: u8,
    /// Most queued + running jobs.
    pub max_active_jobs: u64,
    /// Most ids per `/compare`.
    pub max_compare_jobs: u32,
    /// Most samples per trajectory.
    pub max_trajectory_samples: u32,
    /// Most simulations (and trajectories) the API runs at once.
    pub max_concurrent_simulations: u32,
    /// Most CSV downloads and comparisons at once.
    pub max_concurrent_downloads: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_evaluations_per_job: 100_000_000,
            max_recorded_evaluations: 1_000_000,
            max_genes: 64,
            max_steps: 8,
            max_active_jobs: 100,
            max_compare_jobs: 20,
            max_trajectory_samples: 8_000,
            max_concurrent_simulations: 4,
            max_concurrent_downloads: 4,
        }
    }
}

/// The refusal of a request past `limit` (its flag name without `--`).
pub(crate) fn too_large(field: &str, limit: &str, value: u64, got: u64, what: &str) -> ApiError {
    ApiError::LimitExceeded {
        message: format!(
            "{field}: {what} is {got}, more than the limit {limit} = {value} (serve --{}, {})",
            limit.replace('_', "-"),
            env_name(limit)
        ),
        field: field.to_string(),
    }
}

fn env_name(limit: &str) -> String {
    format!("EVOJUMP_{}", limit.to_ascii_uppercase())
}

/// A bounded set of slots for expensive work: a request takes one or is shed at once with
/// 503 + `Retry-After`, so the runtime never queues work it cannot do.
#[derive(Debug, Clone)]
pub(crate) struct Slots {
    semaphore: Arc<Semaphore>,
    limit: &'static str,
    size: u32,
}

impl Slots {
    pub(crate) fn new(size: u32, limit: &'static str) -> Slots {
        Slots {
            semaphore: Arc::new(Semaphore::new(size.max(1) as usize)),
            limit,
            size: size.max(1),
        }
    }

    /// A slot, or 503 naming the limit.
    pub(crate) fn take(&self) -> Result<OwnedSemaphorePermit, ApiError> {
        self.semaphore.clone().try_acquire_owned().map_err(|_| {
            ApiError::Overloaded(format!(
                "the server is busy: {} = {} requests of this kind are running (serve --{}); retry in {RETRY_AFTER_S} s",
                self.limit,
                self.size,
                self.limit.replace('_', "-"),
            ))
        })
    }
}

/// Run CPU work on the blocking pool, at nice 10 (`priority`), while holding a slot of `slots`; shed with 503 when
/// every slot is taken.
pub(crate) async fn on_blocking_pool<T, F>(slots: &Slots, work: F) -> Result<T, ApiError>
where
    F: FnOnce() -> Result<T, ApiError> + Send + 'static,
    T: Send + 'static,
{
    let permit = slots.take()?;
    let outcome = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        // Below the runtime's threads: a simulation never delays a read or `/healthz`.
        crate::priority::lower_thread_priority();
        work()
    })
    .await;
    match outcome {
        Ok(result) => result,
        Err(error) => Err(ApiError::Internal(format!(
            "a simulation task failed: {error}"
        ))),
    }
}
