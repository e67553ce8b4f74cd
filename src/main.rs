//! The evojump binary: parse the command line, set up tracing, dispatch. Nothing else.

use std::io::IsTerminal;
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

/// Parse the command line. Help and `--version` print as clap prints them; a refused
/// argument prints one line, `evojump: ` and clap's message without its usage block (the
/// flag, the value and the rule: `invalid value '-5' for '--population <POPULATION>':
/// expected an integer from 2 to 10000, got -5`), and exits with code 2 like every other
/// usage error of the binary.
fn parse_cli() -> Result<Cli, ExitCode> {
    use clap::error::ErrorKind;
    Cli::try_parse().map_err(|error| {
        if matches!(
            error.kind(),
            ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        ) {
            // Printing help to a closed pipe is no error worth reporting. The exit status is
            // clap's: 0 for asked-for help, 2 for help in place of a missing subcommand.
            let _ = error.print();
            return ExitCode::from(u8::try_from(error.exit_code()).unwrap_or(2));
        }
        // `render()`'s Display is plain text. The message ends where clap's usage block or
        // its "For more information" hint begins; its own lines (a list of missing
        // arguments, a "tip:") are kept, joined on one line.
        let rendered = error.render().to_string();
        let mut message = String::new();
        for line in rendered
            .lines()
            .take_while(|line| !line.starts_with("Usage:") && !line.starts_with("For more"))
            .map(str::trim)
            .filter(|line| !line.is_empty())
        {
            if !message.is_empty() {
                message.push_str(if message.ends_with(':') { " " } else { "; " });
            }
            message.push_str(line);
        }
        eprintln!(
            "evojump: {}",
            message.strip_prefix("error: ").unwrap_or(&message)
        );
        ExitCode::from(2)
    })
}

fn main() -> ExitCode {
    let cli = match parse_cli() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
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
        // Colour only for a terminal: a log redirected to a file or a pipe stays plain text.
        .with_ansi(std::io::stderr().is_terminal())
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
