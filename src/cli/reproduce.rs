//! `evojump reproduce`: the paper's published genomes simulated and its searches run, one
//! table of what the paper reports beside what evojump gets (`docs/model.md`, "How
//! faithful").

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::UsageError;
use crate::config::{Budget, Format, ReproduceArgs};
use crate::model::{Leg, Robot, params};
use crate::problem::published::{self, Reported};
use crate::problem::{
    Evaluation, GaRequest, GeneValue, JobRequest, JumpMode, Preset, ProblemRequest,
};

/// Trials, generations and population of a budget.
pub fn budget_size(budget: Budget) -> (u32, u32, u32) {
    match budget {
        Budget::Quick => (6, 50, 80),
        Budget::Paper => (30, 200, 150),
    }
}

/// What the paper reports, in the JSON output.
#[derive(Debug, Clone, Serialize)]
pub struct PaperColumns {
    /// Where in the paper.
    pub source: &'static str,
    /// Height, m.
    pub height: Option<f64>,
    /// Slip fraction.
    pub slip_fraction: Option<f64>,
    /// Energy used, J.
    pub energy: Option<f64>,
    /// The mode it names.
    pub mode: Option<&'static str>,
}

impl From<Reported> for PaperColumns {
    fn from(r: Reported) -> Self {
        PaperColumns {
            source: r.source,
            height: r.height,
            slip_fraction: r.slip_fraction,
            energy: r.energy,
            mode: r.mode,
        }
    }
}

/// A search's spread over its trials.
#[derive(Debug, Clone, Serialize)]
pub struct SearchColumns {
    /// Trials × generations × population.
    pub budget: [u32; 3],
    /// Median of the trials' best fitness.
    pub median_fitness: f64,
    /// How many trial bests fall in each mode.
    pub trial_modes: BTreeMap<String, u32>,
    /// The best genome's free genes.
    pub genome: Vec<GeneValue>,
    /// Wall time, s.
    pub wall_time_s: f64,
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// `genome crouch`, `search profile1`, ….
    pub name: String,
    /// What the paper reports.
    pub paper: PaperColumns,
    /// What evojump gets: the published genome's jump, or the best genome of the search.
    pub evojump: Evaluation,
    /// evojump − paper height, m (null where the paper prints no height).
    pub height_difference: Option<f64>,
    /// For a search: its spread.
    pub search: Option<SearchColumns>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
struct Report {
    version: &'static str,
    date: String,
    budget: &'static str,
    model: &'static str,
    robot: String,
    rigid_hip_n_h: f64,
    seed: u64,
    rows: Vec<Row>,
}

/// Run the subcommand.
pub fn run(args: &ReproduceArgs) -> anyhow::Result<Result<(), UsageError>> {
    let (robot, rigid_hip_n_h) = match resolve_robot(&args.robot) {
        Ok(found) => found,
        Err(e) => return Ok(Err(e)),
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(threads) = args.threads {
        pool = pool.num_threads(threads);
    }
    let pool = pool.build().context("starting the thread pool")?;

    let mut rows = Vec::new();
    for name in published::NAMES {
        let Some(genome) = published::genome_with_n_h(name, rigid_hip_n_h) else {
            continue;
        };
        let leg = Leg::with_robot(&genome, args.model, &robot)
            .with_context(|| format!("simulating the published genome {name}"))?;
        let evaluation = Evaluation::simulate(&leg, false);
        let paper = published::reported_genome(name).context("paper values")?;
        rows.push(row(format!("genome {name}"), paper, evaluation, None));
    }

    let (trials, generations, population) = budget_size(args.budget);
    let total = u64::from(trials) * u64::from(generations) * Preset::ALL.len() as u64;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} generations · {msg} · ETA {eta}",
        )
        .context("progress bar template")?
        .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    for preset in Preset::ALL {
        let mut request = JobRequest {
            preset: Some(preset.name().to_string()),
            problem: Some(ProblemRequest {
                model: Some(args.model),
                ..ProblemRequest::default()
            }),
            ga: Some(GaRequest {
                population: Some(population),
                generations: Some(generations),
                ..GaRequest::default()
            }),
            trials: Some(trials),
            seed: Some(args.seed),
            robot: Some(robot.to_input()),
            ..JobRequest::default()
        };
        super::run::fix_rigid_hip_n_h(&mut request, rigid_hip_n_h);
        let spec = match request.validate(args.seed) {
            Ok(spec) => spec,
            Err(e) => return Ok(Err(UsageError::field(Some(e.field), e.message))),
        };
        bar.set_message(format!("search {}", preset.name()));
        let started = Instant::now();
        let evaluations = AtomicU64::new(0);
        let progress = |new: u64, _best: f64| {
            evaluations.fetch_add(new, Ordering::Relaxed);
            bar.inc(1);
        };
        let results = pool.install(|| super::run::run_trials(&spec, &progress))?;
        let wall = started.elapsed().as_secs_f64();
        if !args.quiet {
            // One line per search too, for logs where the bar is not drawn (no terminal).
            bar.suspend(|| {
                eprintln!(
                    "evojump reproduce: search {} done ({trials} × {generations} × {population}, \
                     {} evaluations, {wall:.1} s)",
                    preset.name(),
                    evaluations.load(Ordering::Relaxed)
                )
            });
        }
        let Some(best) = results.iter().max_by(|a, b| {
            a.best_fitness
                .total_cmp(&b.best_fitness)
                .then(b.trial.cmp(&a.trial))
        }) else {
            continue;
        };
        let mut trial_modes = BTreeMap::new();
        for result in &results {
            let mode = result
                .best_evaluation
                .as_ref()
                .and_then(|e| e.mode)
                .unwrap_or(JumpMode::None);
            *trial_modes.entry(mode.as_str().to_string()).or_insert(0) += 1;
        }
        let mut bests: Vec<f64> = results.iter().map(|r| r.best_fitness).collect();
        bests.sort_by(f64::total_cmp);
        let median_fitness = crate::stats::summary(&bests).map_or(f64::NAN, |s| s.median);
        let Some(evaluation) = best.best_evaluation.clone() else {
            continue;
        };
        let paper = published::reported_search(preset.name()).context("paper values")?;
        rows.push(row(
            format!("search {}", preset.name()),
            paper,
            evaluation,
            Some(SearchColumns {
                budget: [trials, generations, population],
                median_fitness,
                trial_modes,
                genome: best
                    .best_genome
                    .iter()
                    .filter(|g| g.range.is_some())
                    .cloned()
                    .collect(),
                wall_time_s: wall,
            }),
        ));
    }
    bar.finish_and_clear();

    let report = Report {
        version: env!("CARGO_PKG_VERSION"),
        date: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        budget: match args.budget {
            Budget::Quick => "quick",
            Budget::Paper => "paper",
        },
        model: args.model.as_str(),
        robot: robot_label(&args.robot),
        rigid_hip_n_h,
        seed: args.seed,
        rows,
    };
    let text = match args.format {
        Format::Json => serde_json::to_string_pretty(&report).context("writing the report")? + "\n",
        Format::Markdown => markdown(&report),
    };
    // A closed stdout (`| head`) is an error, not a panic.
    std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes())
        .context("writing stdout")?;
    Ok(Ok(()))
}

/// The robot of `--robot` and the rigid hip's n_h that goes with it (a named robot's, else
/// the prototype's 33).
fn resolve_robot(value: &str) -> Result<(Robot, f64), UsageError> {
    match Robot::named(value) {
        Some(named) => Ok((named.robot, named.n_h)),
        None => Ok((super::simulate::parse_robot(value)?, params::N_H_PROTOTYPE)),
    }
}

fn robot_label(value: &str) -> String {
    match Robot::named(value) {
        Some(named) => named.name.to_string(),
        None => "custom".to_string(),
    }
}

fn row(name: String, paper: Reported, evojump: Evaluation, search: Option<SearchColumns>) -> Row {
    Row {
        height_difference: paper.height.map(|h| evojump.height - h),
        name,
        paper: paper.into(),
        evojump,
        search,
    }
}

fn opt(value: Option<f64>, digits: usize) -> String {
    value.map_or("—".to_string(), |v| format!("{v:.digits$}"))
}

fn percent(value: Option<f64>) -> String {
    value.map_or("—".to_string(), |v| format!("{:.1} %", 100.0 * v))
}

fn markdown(report: &Report) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "evojump {} reproduce · {} · budget {} · model {} · robot {} (rigid-hip n_h {}) · seed {}\n\n",
        report.version,
        report.date,
        report.budget,
        report.model,
        report.robot,
        report.rigid_hip_n_h,
        report.seed
    ));
    out.push_str(
        "| row | paper source | paper h (m) | evojump h (m) | Δh | paper slip | evojump slip \
         | paper E (J) | evojump E (J) | paper mode | evojump mode | notes |\n",
    );
    out.push_str("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for row in &report.rows {
        let e = &row.evojump;
        let difference = match (row.height_difference, row.paper.height) {
            (Some(d), Some(h)) => format!("{d:+.4} ({:+.1} %)", 100.0 * d / h),
            _ => "—".to_string(),
        };
        let notes = match &row.search {
            None => format!("y_min {:.4} m", e.y_min),
            Some(search) => {
                let modes: Vec<String> = search
                    .trial_modes
                    .iter()
                    .map(|(mode, count)| format!("{count} {mode}"))
                    .collect();
                let genome: Vec<String> = search
                    .genome
                    .iter()
                    .map(|g| format!("{}={:.4}", g.name, g.value))
                    .collect();
                format!(
                    "{}×{}×{}; fitness {:.4} (median {:.4}); trial bests: {}; {}",
                    search.budget[0],
                    search.budget[1],
                    search.budget[2],
                    e.fitness,
                    search.median_fitness,
                    modes.join(", "),
                    genome.join(" ")
                )
            }
        };
        out.push_str(&format!(
            "| {} | {} | {} | {:.4} | {} | {} | {:.1} % | {} | {:.2} | {} | {} | {} |\n",
            row.name,
            row.paper.source,
            opt(row.paper.height, 4),
            e.height,
            difference,
            percent(row.paper.slip_fraction),
            100.0 * e.slip_fraction,
            opt(row.paper.energy, 2),
            e.energy_used,
            row.paper.mode.unwrap_or("—"),
            e.mode.unwrap_or(JumpMode::None),
            notes
        ));
    }
    out
}
