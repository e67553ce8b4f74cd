//! The command line: one clap definition for every subcommand, with `EVOJUMP_…` env vars.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::model::Variant;

/// evojump: evolve the highest jump of a two-link leg with series-elastic actuators.
#[derive(Debug, Parser)]
#[command(name = "evojump", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one jump (or a JSONL batch) and print the result as JSON.
    Simulate(SimulateArgs),
    /// Run a GA search locally (no database) with a progress bar and a result table.
    Run(RunArgs),
    /// Serve the HTTP API and dashboard, with in-process workers.
    Serve(ServeArgs),
    /// Run workers only: lease trials from the database and run them.
    Worker(WorkerArgs),
    /// Print the OpenAPI document (what openapi/openapi.json holds).
    Openapi,
    /// Print a named robot (default the prototype of Table I) as JSON: a starting point to
    /// edit for `--robot`, a genome's or a job spec's `"robot"`.
    Robot(RobotArgs),
    /// Simulate the paper's published genomes and run its searches; print paper vs evojump
    /// (`docs/model.md`, "How faithful").
    Reproduce(ReproduceArgs),
}

/// `evojump robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// `prototype` or `paper-fit` (`docs/model.md`, "The robot").
    #[arg(default_value = "prototype")]
    pub name: String,
}

/// How much search `evojump reproduce` spends per problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Budget {
    /// 6 trials × 50 generations × 80: well under a minute for all five searches.
    Quick,
    /// The paper's 30 trials × 200 generations × 150.
    Paper,
}

/// Output format of `evojump reproduce`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A Markdown table (what `docs/model.md` holds).
    Markdown,
    /// One JSON document.
    Json,
}

/// `evojump reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Search budget per problem.
    #[arg(long, value_enum, default_value = "quick")]
    pub budget: Budget,
    /// Model variant: default or as_printed.
    #[arg(long, default_value = "default")]
    pub model: Variant,
    /// Output format.
    #[arg(long, value_enum, default_value = "markdown")]
    pub format: Format,
    /// The robot: `prototype`, `paper-fit`, or JSON inline / `@file.json` (any subset of the
    /// fields of `evojump robot`).
    #[arg(long, default_value = "prototype")]
    pub robot: String,
    /// Job seed of every search.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, env = "EVOJUMP_THREADS")]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Where the data lives and how leases behave — shared by `serve` and `worker`.
#[derive(Debug, Args)]
pub struct DatabaseArgs {
    /// Database URL: sqlite://PATH (created if missing).
    #[arg(long, env = "EVOJUMP_DATABASE", default_value = "sqlite://evojump.db")]
    pub database: String,
    /// Lease length: a dead worker's trial is resumed elsewhere this long after its last
    /// heartbeat (e.g. 30s, 2m).
    #[arg(long, env = "EVOJUMP_LEASE", default_value = "30s", value_parser = humantime::parse_duration)]
    pub lease: std::time::Duration,
    /// Threads for simulations (default: all cores).
    #[arg(long, env = "EVOJUMP_THREADS")]
    pub threads: Option<usize>,
}

/// `evojump serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Database and lease settings.
    #[command(flatten)]
    pub db: DatabaseArgs,
    /// Address to listen on (port 0 picks a free port; the URL is printed).
    #[arg(long, env = "EVOJUMP_BIND", default_value = "127.0.0.1:8080")]
    pub bind: String,
    /// In-process workers (0 = API only). Default: one per core.
    #[arg(long, env = "EVOJUMP_WORKERS")]
    pub workers: Option<usize>,
    /// Bearer token required for writes (POST); reads stay public.
    #[arg(long, env = "EVOJUMP_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Allow cross-origin requests from this origin (repeatable); CORS is off by default.
    #[arg(
        long = "cors-origin",
        env = "EVOJUMP_CORS_ORIGINS",
        value_delimiter = ','
    )]
    pub cors_origins: Vec<String>,
    /// Request timeout.
    #[arg(long, default_value = "30s", value_parser = humantime::parse_duration)]
    pub request_timeout: std::time::Duration,
}

/// `evojump worker`.
#[derive(Debug, Args)]
pub struct WorkerArgs {
    /// Database and lease settings.
    #[command(flatten)]
    pub db: DatabaseArgs,
    /// Workers in this process, each running one trial at a time.
    #[arg(long, env = "EVOJUMP_WORKERS", default_value_t = 1)]
    pub workers: usize,
}

/// `evojump simulate`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["genome", "genomes", "preset"])))]
pub struct SimulateArgs {
    /// Genome JSON (`docs/model.md`, "The genome"): inline, `@file.json`, or `-` for stdin.
    #[arg(long)]
    pub genome: Option<String>,
    /// A JSONL file with one genome per line (`-` for stdin); prints one result per line.
    #[arg(long)]
    pub genomes: Option<String>,
    /// A published genome: crouch, cmj, catapult or sea.
    #[arg(long)]
    pub preset: Option<String>,
    /// The robot of genomes without their own `"robot"`: a name (`prototype`, `paper-fit`;
    /// its n_h then goes to ρ = 0 genomes that set none) or JSON inline, `@file.json` or `-`
    /// (any subset of the fields of `evojump robot`; default the prototype).
    #[arg(long)]
    pub robot: Option<String>,
    /// Model variant: default or as_printed.
    #[arg(long, default_value = "default")]
    pub model: Variant,
    /// Multiply the fitness by the slip factor f1.
    #[arg(long)]
    pub enforce_slip: bool,
    /// Write the jump's time series to this CSV file (single genome only).
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Integration steps between trajectory rows (1 = every 0.1 ms).
    #[arg(long, default_value_t = 10)]
    pub stride: u32,
}

/// `evojump run`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("what").required(true).multiple(true).args(["preset", "spec"])))]
pub struct RunArgs {
    /// A preset: crouch, profile1, profile1-noslip, profile4-noslip, actuator.
    #[arg(long)]
    pub preset: Option<String>,
    /// A job spec JSON file (the body of `POST /jobs`); `--preset` and the flags below
    /// override its fields.
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Independent trials (default 30).
    #[arg(long)]
    pub trials: Option<u32>,
    /// Generations per trial (default 200).
    #[arg(long)]
    pub generations: Option<u32>,
    /// Population size (default 150).
    #[arg(long)]
    pub population: Option<u32>,
    /// Job seed (default 1 when the spec has none).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Model variant: default or as_printed.
    #[arg(long)]
    pub model: Option<Variant>,
    /// The robot: a name (`prototype`, `paper-fit`; its n_h is then fixed where the search
    /// does not set n_h) or JSON inline, `@file.json` or `-` (any subset of the fields of
    /// `evojump robot`); replaces the spec's `"robot"`.
    #[arg(long)]
    pub robot: Option<String>,
    /// Enforce the no-slip condition (f1).
    #[arg(long)]
    pub enforce_slip: bool,
    /// Write every generation record and the best genomes as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, env = "EVOJUMP_THREADS")]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}
