//! The evojump binary: parse the command line, set up tracing, dispatch. Nothing else.

use std::process::ExitCode;

use clap::Parser;
use evojump::cli;
use evojump::config::{Cli, Command};

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("starting the async runtime: {e}"))
}

/// Let a write to a closed pipe end the process quietly, as it ends `cat` or `grep`
/// (`evojump simulate --genomes big.jsonl | head`), where Rust's runtime ignores SIGPIPE and
/// the write fails instead: a panic from `print!`, an error and exit status 2 elsewhere.
/// Not for `serve` and `worker`: a server outlives the pipes and sockets it writes to.
fn end_quietly_on_a_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with the default disposition has no preconditions; it runs before
    // any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve(_) | Command::Worker(_)) {
        end_quietly_on_a_closed_pipe();
    }
    evojump::model::set_lanes(cli.lanes.into());
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let outcome = match &cli.command {
        Command::Simulate(args) => Ok(cli::simulate::run(args)),
        Command::Run(args) => cli::run::run(args),
        Command::Serve(args) => runtime()
            .and_then(|rt| rt.block_on(cli::serve::serve(args)))
            .map(Ok),
        Command::Worker(args) => runtime()
            .and_then(|rt| rt.block_on(cli::serve::worker(args)))
            .map(Ok),
        Command::Robot(args) => Ok(cli::simulate::print_robot(&args.name)),
        Command::Reproduce(args) => cli::reproduce::run(args),
        Command::Openapi => {
            print!("{}", evojump::api::openapi_json());
            Ok(Ok(()))
        }
    };
    match outcome {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(usage)) => {
            eprintln!("evojump: {usage}");
            ExitCode::from(2)
        }
        Err(error) => {
            eprintln!("evojump: {error:#}");
            // A refused setting (a public bind without a token, say) is a usage error.
            if error.downcast_ref::<cli::UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
