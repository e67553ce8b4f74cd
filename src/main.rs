//! The evojump binary: parse the command line, set up tracing, dispatch. Nothing else.

use std::process::ExitCode;

use clap::Parser;
use evojump::cli;
use evojump::config::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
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
    };
    match outcome {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(usage)) => {
            eprintln!("evojump: {usage}");
            ExitCode::from(2)
        }
        Err(error) => {
            eprintln!("evojump: {error:#}");
            ExitCode::FAILURE
        }
    }
}
