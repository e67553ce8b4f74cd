//! `evojump serve` and `evojump worker`: the service processes.

use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;

use anyhow::Context;
use axum::serve::ListenerExt;
use prometheus_client::collector::Collector;
use prometheus_client::encoding::DescriptorEncoder;
use tokio::sync::{Notify, watch};
use tracing::info;

use super::UsageError;
use crate::api::{self, AppState, HttpOptions, Limits, metrics};
use crate::config::{DatabaseArgs, LimitArgs, ServeArgs, WorkerArgs, is_placeholder};
use crate::store;
use crate::worker::{self, WorkerStats};

/// The simulation pool: `--threads` threads (default: all cores) at a lower priority than
/// the API.
fn init_threads(db: &DatabaseArgs) -> anyhow::Result<()> {
    let mut pool =
        rayon::ThreadPoolBuilder::new().start_handler(|_| worker::lower_thread_priority());
    if let Some(threads) = db.threads {
        pool = pool.num_threads(threads);
    }
    pool.build_global()
        .context("configuring the simulation threads")
}

/// Resolves on SIGINT or SIGTERM.
async fn shutdown_signal() {
    let interrupt = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = interrupt => {}
        _ = terminate => {}
    }
    info!("shutdown requested: no new claims; finishing the generations in flight");
}

/// Watch the workers: the first that stops with an error (its store stayed unreachable
/// past the deadline) stops the others and `failed` is notified; the returned task ends
/// with that error once every worker has stopped, so the process exits non-zero.
fn supervise(
    handles: Vec<tokio::task::JoinHandle<Result<(), worker::WorkerError>>>,
    stop: Arc<watch::Sender<bool>>,
    failed: Arc<Notify>,
) -> tokio::task::JoinHandle<anyhow::Result<()>> {
    let (ended, mut endings) = tokio::sync::mpsc::unbounded_channel();
    let count = handles.len();
    for handle in handles {
        let ended = ended.clone();
        tokio::spawn(async move {
            let _ = ended.send(handle.await);
        });
    }
    tokio::spawn(async move {
        let mut first_error = None;
        for _ in 0..count {
            let Some(ending) = endings.recv().await else {
                break;
            };
            let error = match ending {
                Ok(Ok(())) => continue,
                Ok(Err(error)) => {
                    anyhow::Error::new(error).context("a worker stopped with an error")
                }
                Err(error) => anyhow::Error::new(error).context("a worker task panicked"),
            };
            tracing::error!("{error:#}; stopping every worker");
            let _ = stop.send(true);
            failed.notify_one();
            first_error.get_or_insert(error);
        }
        first_error.map_or(Ok(()), Err)
    })
}

async fn join_workers(
    supervisor: tokio::task::JoinHandle<anyhow::Result<()>>,
) -> anyhow::Result<()> {
    supervisor.await.context("the worker supervisor panicked")?
}

/// A database URL whose password is a placeholder of `deploy/` is refused: the deploy fails
/// loudly until a real secret is set.
fn check_database_url(url: &str) -> Result<(), UsageError> {
    let password = url
        .split_once("://")
        .and_then(|(_, rest)| rest.split_once('@'))
        .and_then(|(credentials, _)| credentials.split_once(':'))
        .map(|(_, password)| password);
    if password.is_some_and(is_placeholder) {
        return Err(UsageError::field(
            Some("--database".into()),
            "the database password is a placeholder (CHANGE-ME): set a real one".into(),
        ));
    }
    Ok(())
}

/// The API's limits from the command line.
fn limits(args: &LimitArgs) -> Limits {
    Limits {
        max_evaluations_per_job: args.max_evaluations_per_job,
        max_recorded_evaluations: args.max_recorded_evaluations,
        max_genes: args.max_genes,
        max_steps: args.max_steps,
        max_active_jobs: args.max_active_jobs,
        max_compare_jobs: args.max_compare_jobs,
        max_trajectory_samples: args.max_trajectory_samples,
        max_concurrent_simulations: args.max_concurrent_simulations,
        max_concurrent_downloads: args.max_concurrent_downloads,
    }
}

/// This process's worker counters, read at each scrape of `/metrics`.
#[derive(Debug)]
struct WorkerCounters(Arc<WorkerStats>);

impl Collector for WorkerCounters {
    fn encode(&self, mut encoder: DescriptorEncoder) -> std::fmt::Result {
        let stats = &self.0;
        // Names without the `_total` the encoding appends.
        for (name, help, value) in [
            (
                "evojump_worker_generations",
                "Generations written by this process's workers.",
                &stats.generations,
            ),
            (
                "evojump_worker_generation_commits",
                "Transactions in which this process's workers wrote generations (group commit).",
                &stats.generation_commits,
            ),
            (
                "evojump_worker_evaluations",
                "Simulations run by this process's workers.",
                &stats.evaluations,
            ),
            (
                "evojump_worker_trials_completed",
                "Trials completed by this process's workers.",
                &stats.trials_completed,
            ),
            (
                "evojump_worker_leases_lost",
                "Leases this process's workers lost.",
                &stats.leases_lost,
            ),
            (
                "evojump_worker_trial_failures",
                "Claims that ended in an error fatal for the trial.",
                &stats.trial_failures,
            ),
            (
                "evojump_worker_trials_failed",
                "Trials this process's workers marked failed.",
                &stats.trials_failed,
            ),
            (
                "evojump_worker_checkpoints_recomputed",
                "Trials recomputed from their seed because the checkpoint was missing or unusable.",
                &stats.checkpoints_recomputed,
            ),
        ] {
            metrics::counter(&mut encoder, name, help, value.load(Relaxed))?;
        }
        metrics::labelled_counter(
            &mut encoder,
            "evojump_worker_store_retries",
            "Store operations this process's workers retried after a transient failure, by kind.",
            "fault",
            &[
                ("busy", stats.store_retries_busy.load(Relaxed)),
                ("full", stats.store_retries_full.load(Relaxed)),
                ("unreachable", stats.store_retries_unreachable.load(Relaxed)),
            ],
        )
    }
}

/// `evojump serve`: the API and dashboard plus in-process workers.
pub async fn serve(args: &ServeArgs) -> anyhow::Result<()> {
    check_database_url(&args.db.database)?;
    // Bind first: whether the address is loopback decides what the server may allow.
    let listener = tokio::net::TcpListener::bind(&args.bind)
        .await
        .with_context(|| format!("binding {}", args.bind))?;
    let address = listener.local_addr().context("reading the bound address")?;
    let loopback = address.ip().is_loopback();
    if !loopback && args.token.is_none() && !args.allow_anonymous_writes {
        return Err(UsageError::field(
            Some("--bind".into()),
            format!(
                "{address} is not a loopback address: anyone who reaches it could submit and \
                 cancel jobs; set EVOJUMP_TOKEN (at least 16 bytes), or pass \
                 --allow-anonymous-writes to serve writes to anyone"
            ),
        )
        .into());
    }
    init_threads(&args.db)?;
    let store = store::open(&args.db.database)
        .await
        .with_context(|| format!("opening {}", args.db.database))?;
    let worker_stats = Arc::new(WorkerStats::default());
    let state = AppState::new(store.clone(), args.token.clone())
        .with_limits(limits(&args.limits))
        .with_metrics(WorkerCounters(worker_stats.clone()))
        .with_health({
            let stats = worker_stats.clone();
            move || stats.degraded()
        });
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let (stop, stopped) = watch::channel(false);
    let stop = Arc::new(stop);
    let handles = worker::spawn_pool(
        store,
        workers,
        |index| args.db.worker_config(index),
        stopped,
        state.submitted.clone(),
        worker_stats,
    );
    let failed = Arc::new(Notify::new());
    let supervisor = supervise(handles, stop.clone(), failed.clone());
    let options = HttpOptions {
        cors_origins: args.cors_origins.clone(),
        request_timeout: Some(args.request_timeout),
        loopback_only: loopback,
    };
    let writes = match (&state.token, loopback) {
        (Some(_), _) => "bearer token",
        (None, true) => "anonymous (loopback only)",
        (None, false) => {
            "ANONYMOUS: anyone who reaches this address can write (--allow-anonymous-writes)"
        }
    };
    if args.cors_origins.iter().any(|o| o == "*") {
        tracing::warn!("--cors-origin '*': any web page may read and, with the token, write");
    }
    info!(%address, workers, database = %args.db.database, writes, limits = ?state.limits(), "serving");
    // The one line on stdout: scripts and tests read the URL from it.
    println!("evojump listening on http://{address}");
    // TCP_NODELAY: without it a response written in two segments waits for the client's
    // delayed ACK (up to 40 ms) — that was the p99 of /best under load.
    let listener = listener.tap_io(|stream| {
        if let Err(error) = stream.set_nodelay(true) {
            tracing::debug!(%error, "TCP_NODELAY not set on a connection");
        }
    });
    axum::serve(listener, api::app_with(state, &options))
        .with_graceful_shutdown(async move {
            tokio::select! {
                _ = shutdown_signal() => {}
                _ = failed.notified() => {}
            }
            let _ = stop.send(true);
        })
        .await
        .context("serving HTTP")?;
    join_workers(supervisor).await?;
    info!("stopped");
    Ok(())
}

/// `evojump worker`: workers only.
pub async fn worker(args: &WorkerArgs) -> anyhow::Result<()> {
    check_database_url(&args.db.database)?;
    init_threads(&args.db)?;
    let store = store::open(&args.db.database)
        .await
        .with_context(|| format!("opening {}", args.db.database))?;
    let (stop, stopped) = watch::channel(false);
    let stop = Arc::new(stop);
    let stats = Arc::new(WorkerStats::default());
    let handles = worker::spawn_pool(
        store,
        args.workers.max(1),
        |index| args.db.worker_config(index),
        stopped,
        Arc::new(Notify::new()),
        stats.clone(),
    );
    let supervisor = supervise(handles, stop.clone(), Arc::new(Notify::new()));
    tokio::spawn(async move {
        shutdown_signal().await;
        let _ = stop.send(true);
    });
    join_workers(supervisor).await?;
    // What this process wrote (`scripts/bench-scale` counts SQLite's commits from it).
    info!(
        generations = stats.generations.load(Relaxed),
        generation_commits = stats.generation_commits.load(Relaxed),
        "stopped"
    );
    Ok(())
}
