//! The command line: one clap definition for every subcommand, with `EVOJUMP_…` env vars.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::model::Variant;

/// evojump: evolve the highest jump of a two-link leg with series-elastic actuators.
#[derive(Debug, Parser)]
#[command(name = "evojump", version, about)]
pub struct Cli {
    /// The widest vector lanes the simulator may use: `auto` (AVX-512, else AVX2, else
    /// scalar), `avx2` (at most four lanes: what an AVX2 machine does) or `scalar`. Every
    /// choice gives the same bits; only the speed differs.
    #[arg(
        long,
        global = true,
        value_enum,
        env = "EVOJUMP_LANES",
        default_value = "auto"
    )]
    pub lanes: LanesArg,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// `--lanes`: the cap on [`crate::model::Lanes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LanesArg {
    /// The widest the CPU has.
    Auto,
    /// At most AVX2's four lanes.
    Avx2,
    /// One jump at a time.
    Scalar,
}

impl From<LanesArg> for crate::model::Lanes {
    fn from(arg: LanesArg) -> Self {
        match arg {
            LanesArg::Auto => crate::model::Lanes::Auto,
            LanesArg::Avx2 => crate::model::Lanes::Four,
            LanesArg::Scalar => crate::model::Lanes::Scalar,
        }
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one jump (or a JSONL batch) and print the result as JSON.
    Simulate(SimulateArgs),
    /// Run a search locally (no database) with any of the four optimisers (the paper's GA,
    /// DE, CMA-ES, MAP-Elites): a progress bar, then a table per trial and the overall best.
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
    /// Job seed of every search, 0 to 2^53 − 1.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = integer::<u64>(0, crate::problem::spec::MAX_SEED.into()))]
    pub seed: u64,
    /// Worker threads, 1–1024 (default: all cores).
    #[arg(long, env = "EVOJUMP_THREADS", allow_negative_numbers = true, value_parser = parse_threads)]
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
    #[arg(long, env = "EVOJUMP_LEASE", default_value = "30s", value_parser = parse_lease)]
    pub lease: std::time::Duration,
    /// Threads for simulations, 1–1024 (default: all cores).
    #[arg(long, env = "EVOJUMP_THREADS", allow_negative_numbers = true, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Claims of one trial that may end in an error fatal for it (a panic, a spec or
    /// checkpoint that cannot be used); the last makes the trial `failed`.
    #[arg(long, env = "EVOJUMP_MAX_ATTEMPTS", default_value_t = 3, allow_negative_numbers = true, value_parser = integer::<u32>(1, u32::MAX.into()))]
    pub max_attempts: u32,
    /// How long the database may stay unreachable before a worker gives up and the
    /// process exits non-zero (so a supervisor restarts it); e.g. 60s, 5m.
    #[arg(long, env = "EVOJUMP_STORE_DEADLINE", default_value = "60s", value_parser = humantime::parse_duration)]
    pub store_deadline: std::time::Duration,
    /// Group commit: most generations of a trial written in one transaction (K), 1–1000;
    /// 1 writes each generation on its own. A group is written at K generations or
    /// `--commit-interval` of computing, whichever comes first, and at a trial's end.
    /// The default 32 lets many workers share one database (docs/benchmarks.md, "The
    /// database's load model").
    #[arg(long, env = "EVOJUMP_COMMIT_GENERATIONS", default_value_t = crate::worker::DEFAULT_COMMIT_GENERATIONS, allow_negative_numbers = true, value_parser = parse_commit_generations)]
    pub commit_generations: u32,
    /// Group commit: most computing one group of generations holds (T), 0s–60s (e.g. 500ms,
    /// 2s); `/best` and the trial histories lag the computation by about this much at most,
    /// plus the write, and a worker killed loses at most about 4 × T of computing (the
    /// group being written, 2 waiting and the one being gathered). 0s writes each
    /// generation on its own.
    #[arg(long, env = "EVOJUMP_COMMIT_INTERVAL", default_value = "500ms", value_parser = parse_commit_interval)]
    pub commit_interval: std::time::Duration,
}

impl DatabaseArgs {
    /// The workers' failure policy these settings ask for.
    pub fn failure_policy(&self) -> crate::worker::FailurePolicy {
        crate::worker::FailurePolicy {
            max_attempts: self.max_attempts,
            store_deadline: self.store_deadline,
            ..Default::default()
        }
    }

    /// The workers' group commit these settings ask for.
    pub fn commit_policy(&self) -> crate::worker::CommitPolicy {
        crate::worker::CommitPolicy {
            generations: self.commit_generations,
            interval: self.commit_interval,
        }
    }

    /// The config of this process's worker `index`.
    pub fn worker_config(&self, index: usize) -> crate::worker::WorkerConfig {
        crate::worker::WorkerConfig::new(index, self.lease)
            .with_policy(self.failure_policy())
            .with_commit(self.commit_policy())
    }
}

/// `evojump serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Database and lease settings.
    #[command(flatten)]
    pub db: DatabaseArgs,
    /// Address to listen on (port 0 picks a free port; the URL is printed). A non-loopback
    /// address needs EVOJUMP_TOKEN or --allow-anonymous-writes.
    #[arg(long, env = "EVOJUMP_BIND", default_value = "127.0.0.1:8080")]
    pub bind: String,
    /// In-process workers, 0–1024 (0 = API only). Default: one per core.
    #[arg(long, env = "EVOJUMP_WORKERS", allow_negative_numbers = true, value_parser = parse_serve_workers)]
    pub workers: Option<usize>,
    /// Bearer token required for writes (POST); reads stay public. At least 16 bytes, and not
    /// a placeholder of `deploy/` (e.g. `openssl rand -hex 32`).
    #[arg(long, env = "EVOJUMP_TOKEN", hide_env_values = true, value_parser = parse_token)]
    pub token: Option<String>,
    /// Serve writes without a token on a non-loopback address (anyone who reaches the port
    /// can submit and cancel jobs).
    #[arg(long, env = "EVOJUMP_ALLOW_ANONYMOUS_WRITES")]
    pub allow_anonymous_writes: bool,
    /// Allow cross-origin requests, writes included, from this origin (repeatable;
    /// `scheme://host[:port]`, or `*` for any); CORS is off by default.
    #[arg(
        long = "cors-origin",
        env = "EVOJUMP_CORS_ORIGINS",
        value_delimiter = ',',
        value_parser = parse_cors_origin
    )]
    pub cors_origins: Vec<String>,
    /// Request timeout, 1 s – 1 h.
    #[arg(long, env = "EVOJUMP_REQUEST_TIMEOUT", default_value = "30s", value_parser = parse_request_timeout)]
    pub request_timeout: std::time::Duration,
    /// What one request may ask for.
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// The API's limits (`serve`): each refusal names the limit and its value.
#[derive(Debug, Clone, Args)]
pub struct LimitArgs {
    /// Most evaluations (trials × generations × population) one job may ask for.
    #[arg(long, env = "EVOJUMP_MAX_EVALUATIONS_PER_JOB", default_value_t = 100_000_000, allow_negative_numbers = true, value_parser = integer::<u64>(1, u64::MAX.into()))]
    pub max_evaluations_per_job: u64,
    /// Most evaluation rows a job with `record_evaluations` may store (trials × generations ×
    /// population).
    #[arg(long, env = "EVOJUMP_MAX_RECORDED_EVALUATIONS", default_value_t = 1_000_000, allow_negative_numbers = true, value_parser = integer::<u64>(0, u64::MAX.into()))]
    pub max_recorded_evaluations: u64,
    /// Most free genes in one problem.
    #[arg(long, env = "EVOJUMP_MAX_GENES", default_value_t = 64, allow_negative_numbers = true, value_parser = integer::<u32>(1, u32::MAX.into()))]
    pub max_genes: u32,
    /// Most current steps per motor in one problem (the model's bound is 8).
    #[arg(long, env = "EVOJUMP_MAX_STEPS", default_value_t = 8, allow_negative_numbers = true, value_parser = integer::<u8>(0, 8))]
    pub max_steps: u8,
    /// Most queued + running jobs; a submission past it gets 429 with Retry-After.
    #[arg(long, env = "EVOJUMP_MAX_ACTIVE_JOBS", default_value_t = 100, allow_negative_numbers = true, value_parser = integer::<u64>(1, u64::MAX.into()))]
    pub max_active_jobs: u64,
    /// Most job ids in one `/compare`.
    #[arg(long, env = "EVOJUMP_MAX_COMPARE_JOBS", default_value_t = 20, allow_negative_numbers = true, value_parser = integer::<u32>(2, 1000))]
    pub max_compare_jobs: u32,
    /// Most samples one trajectory may have (the bound is 15 000 / stride + 2).
    #[arg(long, env = "EVOJUMP_MAX_TRAJECTORY_SAMPLES", default_value_t = 8_000, allow_negative_numbers = true, value_parser = integer::<u32>(3, u32::MAX.into()))]
    pub max_trajectory_samples: u32,
    /// Most simulations, trajectories and other CPU work of the API at once; more get 503
    /// with Retry-After.
    #[arg(long, env = "EVOJUMP_MAX_CONCURRENT_SIMULATIONS", default_value_t = 4, allow_negative_numbers = true, value_parser = integer::<u32>(1, 1024))]
    pub max_concurrent_simulations: u32,
    /// Most CSV downloads and comparisons at once; more get 503 with Retry-After.
    #[arg(long, env = "EVOJUMP_MAX_CONCURRENT_DOWNLOADS", default_value_t = 4, allow_negative_numbers = true, value_parser = integer::<u32>(1, 1024))]
    pub max_concurrent_downloads: u32,
}

/// Tokens that `deploy/` and the docs use as placeholders: never accepted.
const PLACEHOLDER_TOKENS: [&str; 6] = [
    "change-me",
    "changeme",
    "change_me",
    "replace-me",
    "placeholder",
    "<token>",
];

/// Whether `secret` is (or contains) one of the placeholders of `deploy/`.
pub fn is_placeholder(secret: &str) -> bool {
    let lower = secret.to_ascii_lowercase();
    PLACEHOLDER_TOKENS.iter().any(|p| lower.contains(p))
}

fn parse_token(text: &str) -> Result<String, String> {
    if is_placeholder(text) {
        return Err(
            "this is a placeholder, not a secret: generate one (openssl rand -hex 32)".into(),
        );
    }
    if text.len() < 16 {
        return Err(format!(
            "a token must be at least 16 bytes, got {} (openssl rand -hex 32)",
            text.len()
        ));
    }
    Ok(text.to_string())
}

fn parse_lease(text: &str) -> Result<std::time::Duration, String> {
    let lease = humantime::parse_duration(text).map_err(|e| e.to_string())?;
    if lease < std::time::Duration::from_secs(1) || lease > std::time::Duration::from_secs(86_400) {
        return Err(format!("the lease must be from 1s to 24h, got {text}"));
    }
    Ok(lease)
}

fn parse_commit_generations(text: &str) -> Result<u32, String> {
    integer(1, crate::worker::MAX_COMMIT_GENERATIONS.into())(text)
}

fn parse_commit_interval(text: &str) -> Result<std::time::Duration, String> {
    let interval = humantime::parse_duration(text).map_err(|e| e.to_string())?;
    if interval > crate::worker::MAX_COMMIT_INTERVAL {
        return Err(format!(
            "the commit interval must be from 0s to 60s, got {text}"
        ));
    }
    Ok(interval)
}

fn parse_request_timeout(text: &str) -> Result<std::time::Duration, String> {
    let timeout = humantime::parse_duration(text).map_err(|e| e.to_string())?;
    if timeout < std::time::Duration::from_secs(1) || timeout > std::time::Duration::from_secs(3600)
    {
        return Err(format!(
            "the request timeout must be from 1s to 1h, got {text}"
        ));
    }
    Ok(timeout)
}

/// The value parser of an integer flag that takes `low..=high`: its refusal says that range
/// (`expected an integer from 2 to 10000, got -5`), where clap's own parser would say the
/// range of the Rust type. Flags that use it also set `allow_negative_numbers`, so that
/// `--population -5` is read as a (refused) value rather than as an unknown flag.
fn integer<T: TryFrom<i128>>(
    low: i128,
    high: i128,
) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let refusal = |got: &dyn std::fmt::Display| {
            format!("expected an integer from {low} to {high}, got {got}")
        };
        let n: i128 = text
            .trim()
            .parse()
            .map_err(|_| refusal(&format!("{text:?}")))?;
        if !(low..=high).contains(&n) {
            return Err(refusal(&n));
        }
        T::try_from(n).map_err(|_| refusal(&n))
    }
}

fn parse_threads(text: &str) -> Result<usize, String> {
    integer(1, 1024)(text)
}

fn parse_serve_workers(text: &str) -> Result<usize, String> {
    integer(0, 1024)(text)
}

fn parse_workers(text: &str) -> Result<usize, String> {
    integer(1, 1024)(text)
}

/// `*`, or an origin as browsers send it: `http` or `https`, a host, an optional port, no
/// path, no trailing slash.
pub fn parse_cors_origin(text: &str) -> Result<String, String> {
    if text == "*" {
        return Ok(text.to_string());
    }
    let rule = "an origin is scheme://host[:port] (http or https, no path), or *";
    let rest = text
        .strip_prefix("http://")
        .or_else(|| text.strip_prefix("https://"))
        .ok_or_else(|| format!("{rule}; got {text:?}"))?;
    let (host, port) = if let Some(close) = rest.strip_prefix('[').and_then(|r| r.find(']')) {
        // [IPv6]:port
        let (host, after) = rest.split_at(close + 2);
        match after.strip_prefix(':') {
            Some(port) => (host, Some(port)),
            None if after.is_empty() => (host, None),
            None => return Err(format!("{rule}; got {text:?}")),
        }
    } else {
        match rest.split_once(':') {
            Some((host, port)) => (host, Some(port)),
            None => (rest, None),
        }
    };
    let host_ok = !host.is_empty()
        && host
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '[' | ']' | ':'));
    let port_ok = port.is_none_or(|p| p.parse::<u16>().is_ok_and(|p| p > 0));
    if !host_ok || !port_ok {
        return Err(format!("{rule}; got {text:?}"));
    }
    Ok(text.to_ascii_lowercase())
}

/// `evojump worker`.
#[derive(Debug, Args)]
pub struct WorkerArgs {
    /// Database and lease settings.
    #[command(flatten)]
    pub db: DatabaseArgs,
    /// Workers in this process, each running one trial at a time, 1–1024.
    #[arg(long, env = "EVOJUMP_WORKERS", default_value_t = 1, allow_negative_numbers = true, value_parser = parse_workers)]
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
    /// Integration steps between trajectory rows (1 = every 0.1 ms; 0 is taken as 1).
    #[arg(long, default_value_t = 10, allow_negative_numbers = true, value_parser = integer::<u32>(0, u32::MAX.into()))]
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
    /// Independent trials, 1–1000 (default 30).
    #[arg(long, allow_negative_numbers = true, value_parser = integer::<u32>(1, 1000))]
    pub trials: Option<u32>,
    /// Generations per trial, 1–10000 (default 200).
    #[arg(long, allow_negative_numbers = true, value_parser = integer::<u32>(1, 10_000))]
    pub generations: Option<u32>,
    /// Population size, 2–10000 (default 150; DE, CMA-ES and MAP-Elites need at least 4).
    #[arg(long, allow_negative_numbers = true, value_parser = integer::<u32>(2, 10_000))]
    pub population: Option<u32>,
    /// Optimiser: ga (the paper's adaptive GA, default), de (differential evolution) or
    /// cmaes (CMA-ES with IPOP restarts) or mapelites (MAP-Elites over the stance's
    /// duration, then DE refinement), each with its default settings unless the spec gives
    /// them.
    #[arg(long, value_parser = ["ga", "de", "cmaes", "mapelites"])]
    pub optimiser: Option<String>,
    /// What to optimise: `height` (Eq. 11–12, default), `penalised:W` (F − W·E_elec, W in
    /// m/J), `penalised:mech:W`, `pareto` (height against electrical energy),
    /// `pareto:energy_mech`, `pareto:power_peak`, or the spec's JSON objective inline;
    /// replaces the spec's `"objective"`. A Pareto run prints the merged front.
    #[arg(long)]
    pub objective: Option<String>,
    /// Job seed, 0 to 2^53 − 1 (default 1 when the spec has none).
    #[arg(long, allow_negative_numbers = true, value_parser = integer::<u64>(0, crate::problem::spec::MAX_SEED.into()))]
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
    /// Worker threads, 1–1024 (default: all cores).
    #[arg(long, env = "EVOJUMP_THREADS", allow_negative_numbers = true, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flags' defaults are the worker's documented constants.
    #[test]
    fn group_commit_defaults_are_the_documented_ones() {
        let cli = Cli::try_parse_from(["evojump", "worker"]).expect("parses");
        let Command::Worker(args) = cli.command else {
            panic!("not the worker command");
        };
        assert_eq!(
            args.db.commit_policy(),
            crate::worker::CommitPolicy::DEFAULT
        );
    }
}
