//! `evojump serve` and `evojump worker`: the service processes.

use std::sync::Arc;

use anyhow::Context;
use axum::serve::ListenerExt;
use tokio::sync::{Notify, watch};
use tracing::info;

use crate::api::{self, AppState, HttpOptions};
use crate::config::{DatabaseArgs, ServeArgs, WorkerArgs};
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

/// `evojump serve`: the API and dashboard plus in-process workers.
pub async fn serve(args: &ServeArgs) -> anyhow::Result<()> {
    init_threads(&args.db)?;
    let store = store::open(&args.db.database)
        .await
        .with_context(|| format!("opening {}", args.db.database))?;
    let state = AppState::new(store.clone(), args.token.clone());
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let (stop, stopped) = watch::channel(false);
    let stop = Arc::new(stop);
    let handles = worker::spawn_pool(
        store,
        workers,
        args.db.lease,
        args.db.failure_policy(),
        stopped,
        state.wake.clone(),
        state.worker_stats.clone(),
    );
    let failed = Arc::new(Notify::new());
    let supervisor = supervise(handles, stop.clone(), failed.clone());
    let listener = tokio::net::TcpListener::bind(&args.bind)
        .await
        .with_context(|| format!("binding {}", args.bind))?;
    let address = listener.local_addr().context("reading the bound address")?;
    let options = HttpOptions {
        cors_origins: args.cors_origins.clone(),
        request_timeout: Some(args.request_timeout),
    };
    info!(%address, workers, database = %args.db.database, auth = state.token.is_some(), "serving");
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
    init_threads(&args.db)?;
    let store = store::open(&args.db.database)
        .await
        .with_context(|| format!("opening {}", args.db.database))?;
    let (stop, stopped) = watch::channel(false);
    let stop = Arc::new(stop);
    let handles = worker::spawn_pool(
        store,
        args.workers.max(1),
        args.db.lease,
        args.db.failure_policy(),
        stopped,
        Arc::new(Notify::new()),
        Arc::new(WorkerStats::default()),
    );
    let supervisor = supervise(handles, stop.clone(), Arc::new(Notify::new()));
    tokio::spawn(async move {
        shutdown_signal().await;
        let _ = stop.send(true);
    });
    join_workers(supervisor).await?;
    info!("stopped");
    Ok(())
}
