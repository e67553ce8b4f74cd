//! `evojump run`: every trial of a search, locally, with a progress bar and a result table.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use super::UsageError;
use crate::config::RunArgs;
use crate::ga::{GenerationRecord, Optimiser};
use crate::problem::{
    Evaluation, GaRequest, GeneRequest, GeneValue, JobRequest, JobSpec, OptimiserKind,
    OptimiserRequest, Preset, ProblemRequest,
};
use crate::stats;

/// One trial's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct TrialResult {
    /// Trial index.
    pub trial: u32,
    /// Best fitness found.
    pub best_fitness: f64,
    /// Generation that found it.
    pub best_generation: u32,
    /// The best genome, decoded with units.
    pub best_genome: Vec<GeneValue>,
    /// The best genome's jump.
    pub best_evaluation: Option<Evaluation>,
    /// Every generation record.
    pub generations: Vec<GenerationRecord>,
}

/// The `--out` document.
#[derive(Debug, Serialize)]
struct RunReport<'a> {
    spec: JobRequest,
    trials: &'a [TrialResult],
    best_trial: u32,
    summary: Option<stats::Summary>,
    wall_time_s: f64,
    evaluations: u64,
    evaluations_per_s: f64,
}

/// Build the job request from `--spec` and the flags (flags win).
pub fn request(args: &RunArgs) -> Result<JobRequest, UsageError> {
    let mut request = match &args.spec {
        None => JobRequest::default(),
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                UsageError::field(
                    Some("spec".into()),
                    format!("cannot read {}: {e}", path.display()),
                )
            })?;
            crate::json::parse(text.as_bytes())
                .map_err(|e| UsageError::field(e.field, format!("invalid spec: {}", e.message)))?
        }
    };
    if let Some(preset) = &args.preset {
        request.preset = Some(preset.clone());
    }
    if let Some(robot) = &args.robot {
        request.robot = Some(super::simulate::parse_robot_input(robot)?);
        if let Some(named) = super::simulate::named_robot(robot) {
            fix_rigid_hip_n_h(&mut request, named.n_h);
        }
    }
    if let Some(name) = &args.optimiser {
        let kind = match name.as_str() {
            "ga" => OptimiserKind::Ga,
            "de" => OptimiserKind::De,
            "cmaes" => OptimiserKind::Cmaes,
            other => {
                return Err(UsageError::field(
                    Some("optimiser".into()),
                    format!("unknown optimiser {other:?}: expected ga, de or cmaes"),
                ));
            }
        };
        // The flag wins over the spec: settings of another optimiser are dropped.
        if request.optimiser.as_ref().is_some_and(|o| o.kind != kind) {
            request.optimiser = None;
        }
        if kind != OptimiserKind::Ga {
            request.ga = None;
            request
                .optimiser
                .get_or_insert_with(|| OptimiserRequest::of(kind));
        }
    }
    if let Some(optimiser) = request.optimiser.as_mut() {
        optimiser.population = args.population.or(optimiser.population);
        optimiser.generations = args.generations.or(optimiser.generations);
    } else {
        let ga = request.ga.get_or_insert_with(GaRequest::default);
        ga.population = args.population.or(ga.population);
        ga.generations = args.generations.or(ga.generations);
    }
    request.trials = args.trials.or(request.trials);
    request.seed = args.seed.or(request.seed);
    if args.model.is_some() || args.enforce_slip {
        let problem = request.problem.get_or_insert_with(ProblemRequest::default);
        problem.model = args.model.or(problem.model);
        if args.enforce_slip {
            problem.enforce_slip = Some(true);
        }
    }
    Ok(request)
}

/// A named robot's rigid-hip gear ratio, fixed in a search that does not set n_h itself
/// (neither its preset nor its own genes): `docs/model.md`, "The paper-fit robot".
pub fn fix_rigid_hip_n_h(request: &mut JobRequest, n_h: f64) {
    let preset_sets_n_h = request
        .preset
        .as_deref()
        .and_then(Preset::parse)
        .is_some_and(|preset| preset.problem().genes.contains_key("n_h"));
    if preset_sets_n_h {
        return;
    }
    request
        .problem
        .get_or_insert_with(ProblemRequest::default)
        .genes
        .entry("n_h".to_string())
        .or_insert(GeneRequest::Fixed(n_h));
}

/// Run every trial of `spec` on the current rayon pool, calling `progress(evaluations, best)`
/// after each generation. Trials run in parallel, and each population in parallel inside.
pub fn run_trials(
    spec: &JobSpec,
    progress: &(dyn Fn(u64, f64) + Sync),
) -> anyhow::Result<Vec<TrialResult>> {
    let problem = &spec.problem;
    let ga = Optimiser::new(spec.optimiser, problem.bounds()).context("building the optimiser")?;
    let results = (0..spec.trials)
        .into_par_iter()
        .map(|trial| {
            let mut records = Vec::with_capacity(spec.optimiser.generations() as usize);
            let mut evaluations_before = 0;
            let state = ga.run_trial(spec.seed, trial, problem, |output, _| {
                progress(
                    output.record.evaluations - evaluations_before,
                    output.record.best_fitness,
                );
                evaluations_before = output.record.evaluations;
                records.push(output.record.clone());
            });
            let best = state.best.expect("a finished trial has a best genome");
            TrialResult {
                trial,
                best_fitness: best.fitness,
                best_generation: best.generation,
                best_genome: problem.describe(&best.genome),
                best_evaluation: problem.evaluate(&best.genome).ok(),
                generations: records,
            }
        })
        .collect();
    Ok(results)
}

/// Run the subcommand.
pub fn run(args: &RunArgs) -> anyhow::Result<Result<(), UsageError>> {
    let request = match request(args) {
        Ok(request) => request,
        Err(e) => return Ok(Err(e)),
    };
    let spec = match request.validate(1) {
        Ok(spec) => spec,
        Err(e) => return Ok(Err(UsageError::field(Some(e.field), e.message))),
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(threads) = args.threads {
        pool = pool.num_threads(threads);
    }
    let pool = pool.build().context("starting the thread pool")?;

    eprintln!("evojump run: {} (seed {})", spec.summary(), spec.seed);
    let total = u64::from(spec.trials) * u64::from(spec.optimiser.generations());
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} generations · best {msg} · ETA {eta}",
        )
        .context("progress bar template")?
        .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    let started = Instant::now();
    let evaluations = AtomicU64::new(0);
    let best = Mutex::new(f64::NEG_INFINITY);
    let progress = |new_evaluations: u64, generation_best: f64| {
        let done = evaluations.fetch_add(new_evaluations, Ordering::Relaxed) + new_evaluations;
        let best = {
            let mut best = best.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            *best = best.max(generation_best);
            *best
        };
        let rate = done as f64 / started.elapsed().as_secs_f64().max(1e-9);
        bar.set_message(format!("{best:.4} · {rate:.0} evaluations/s"));
        bar.inc(1);
    };
    let results = pool.install(|| run_trials(&spec, &progress))?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let evaluations = evaluations.load(Ordering::Relaxed);

    print_table(&spec, &results, wall, evaluations);
    if let Some(path) = &args.out {
        let best_trial = best_trial(&results);
        let bests: Vec<f64> = results.iter().map(|r| r.best_fitness).collect();
        let report = RunReport {
            spec: spec.to_request(),
            trials: &results,
            best_trial,
            summary: stats::summary(&bests),
            wall_time_s: wall,
            evaluations,
            evaluations_per_s: evaluations as f64 / wall,
        };
        let file =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        serde_json::to_writer_pretty(std::io::BufWriter::new(file), &report)
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(Ok(()))
}

fn best_trial(results: &[TrialResult]) -> u32 {
    results
        .iter()
        .max_by(|a, b| {
            a.best_fitness
                .total_cmp(&b.best_fitness)
                .then(b.trial.cmp(&a.trial))
        })
        .map_or(0, |r| r.trial)
}

fn genome_text(genome: &[GeneValue]) -> String {
    genome
        .iter()
        .filter(|g| g.range.is_some())
        .map(|g| format!("{}={:.4}", g.name, g.value))
        .collect::<Vec<_>>()
        .join(" ")
}

fn print_table(spec: &JobSpec, results: &[TrialResult], wall: f64, evaluations: u64) {
    println!(
        "{:>5}  {:>8}  {:>8}  {:>5}  genome",
        "trial", "fitness", "height", "gen"
    );
    for result in results {
        let height = result
            .best_evaluation
            .as_ref()
            .map_or(f64::NAN, |e| e.height);
        println!(
            "{:>5}  {:>8.4}  {:>8.4}  {:>5}  {}",
            result.trial,
            result.best_fitness,
            height,
            result.best_generation,
            genome_text(&result.best_genome)
        );
    }
    let bests: Vec<f64> = results.iter().map(|r| r.best_fitness).collect();
    if let Some(best) = results.iter().find(|r| r.trial == best_trial(results)) {
        println!(
            "best: trial {} fitness {:.4} height {:.4} m: {}",
            best.trial,
            best.best_fitness,
            best.best_evaluation.as_ref().map_or(f64::NAN, |e| e.height),
            genome_text(&best.best_genome)
        );
    }
    if let Some(summary) = stats::summary(&bests) {
        println!(
            "trial bests: median {:.4}, IQR {:.4} [{:.4}, {:.4}], mean {:.4} ± {:.4}",
            summary.median, summary.iqr, summary.q1, summary.q3, summary.mean, summary.sd
        );
    }
    println!(
        "{} trials × {} generations × {}: {evaluations} evaluations in {wall:.2} s ({:.0} evaluations/s)",
        spec.trials,
        spec.optimiser.generations(),
        spec.optimiser.population(),
        evaluations as f64 / wall
    );
}
