//! `evojump run`: every trial of a search, locally, with a progress bar and a result table.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use super::UsageError;
use crate::config::RunArgs;
use crate::ga::{FrontPoint, GenerationRecord};
use crate::problem::front;
use crate::problem::objective::{DEFAULT_JUMPS, DEFAULT_SPECIFIC_ENERGY, ObjectiveKind};
use crate::problem::{
    Battery, Energy, Evaluation, GaRequest, GeneRequest, GeneValue, JobRequest, JobSpec, Objective,
    ObjectiveRequest, OptimiserKind, OptimiserRequest, Preset, ProblemRequest,
};
use crate::stats;
use crate::worker::Spread;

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
    /// A Pareto search: the trial's final non-dominated set.
    #[serde(skip)]
    pub front: Vec<FrontPoint>,
}

/// One point of a Pareto run's merged front (`--out`).
#[derive(Debug, Clone, Serialize)]
pub struct FrontRow {
    /// Trial that found it.
    pub trial: u32,
    /// Generation that first evaluated it.
    pub generation: u32,
    /// Fitness of Eq. 11–12, m.
    pub fitness: f64,
    /// The second objective, in its unit.
    pub cost: f64,
    /// The genome, decoded with units.
    pub genome: Vec<GeneValue>,
    /// Its jump.
    pub evaluation: Option<Evaluation>,
    /// Its battery estimate (100 jumps at 150 Wh/kg).
    pub battery: Option<Battery>,
}

/// The `--out` document.
#[derive(Debug, Serialize)]
struct RunReport<'a> {
    spec: JobRequest,
    trials: &'a [TrialResult],
    best_trial: u32,
    summary: Option<stats::Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    front: Option<Vec<FrontRow>>,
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
            "mapelites" => OptimiserKind::MapElites,
            other => {
                return Err(UsageError::field(
                    Some("optimiser".into()),
                    format!("unknown optimiser {other:?}: expected ga, de, cmaes or mapelites"),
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
    if let Some(objective) = &args.objective {
        request.objective = Some(parse_objective(objective)?);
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

/// `--objective`: a shorthand (`height`, `penalised:W`, `penalised:elec|mech:W`, `pareto`,
/// `pareto:COST`) or the JSON objective of a spec.
pub fn parse_objective(text: &str) -> Result<ObjectiveRequest, UsageError> {
    let field = || Some("objective".to_string());
    let text = text.trim();
    if text.starts_with('{') {
        return crate::json::parse(text.as_bytes())
            .map_err(|e| UsageError::field(field(), format!("invalid objective: {}", e.message)));
    }
    let mut request = ObjectiveRequest {
        kind: ObjectiveKind::Height,
        energy: None,
        weight: None,
        objectives: None,
        reference: None,
    };
    let parts: Vec<&str> = text.split(':').collect();
    let weight = |w: &str| {
        w.parse::<f64>().map_err(|_| {
            UsageError::field(
                field(),
                format!("the weight must be a number in m/J, got {w:?}"),
            )
        })
    };
    match parts.as_slice() {
        ["height"] => {}
        ["penalised", w] => {
            request.kind = ObjectiveKind::Penalised;
            request.weight = Some(weight(w)?);
        }
        ["penalised", energy, w] => {
            request.kind = ObjectiveKind::Penalised;
            request.energy = Some(match *energy {
                "elec" => Energy::Elec,
                "mech" => Energy::Mech,
                other => {
                    return Err(UsageError::field(
                        field(),
                        format!("unknown energy {other:?}: expected elec or mech"),
                    ));
                }
            });
            request.weight = Some(weight(w)?);
        }
        ["pareto"] => request.kind = ObjectiveKind::Pareto,
        ["pareto", cost] => {
            request.kind = ObjectiveKind::Pareto;
            request.objectives = Some(vec!["height".into(), (*cost).into()]);
        }
        _ => {
            return Err(UsageError::field(
                field(),
                format!(
                    "unknown objective {text:?}: expected height, penalised:W, \
                     penalised:elec:W, penalised:mech:W, pareto, pareto:energy_elec, \
                     pareto:energy_mech, pareto:power_peak or a JSON object"
                ),
            ));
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
/// after each generation. Trials run in parallel, one per thread, each evaluating its
/// population on its own thread; once fewer trials than threads are left (the tail of a
/// search, or fewer trials than threads), each spreads its populations over the idle threads
/// as the workers do (`worker::Spread`). The bits are those of one batch on one thread.
pub fn run_trials(
    spec: &JobSpec,
    progress: &(dyn Fn(u64, f64) + Sync),
) -> anyhow::Result<Vec<TrialResult>> {
    let problem = &spec.problem;
    let ga = spec
        .optimiser()
        .context("building the optimiser")?
        .sequential();
    let shared_spec = std::sync::Arc::new(spec.clone());
    let threads = rayon::current_num_threads();
    let running = AtomicUsize::new(0);
    let results = (0..spec.trials)
        .into_par_iter()
        .with_max_len(1)
        .map(|trial| {
            running.fetch_add(1, Ordering::AcqRel);
            let mut evaluator = Spread::new(shared_spec.clone());
            let mut records = Vec::with_capacity(spec.optimiser.generations() as usize);
            let mut state = ga.start(spec.seed, trial);
            while !ga.is_finished(&state) {
                let active = running.load(Ordering::Acquire).max(1);
                evaluator.set_helpers(threads.saturating_sub(active) / active);
                let output = ga.step(&mut state, &evaluator);
                progress(
                    output.record.evaluations
                        - records
                            .last()
                            .map_or(0, |r: &GenerationRecord| r.evaluations),
                    output.record.best_fitness,
                );
                records.push(output.record);
            }
            drop(evaluator);
            running.fetch_sub(1, Ordering::AcqRel);
            let best = state.best.expect("a finished trial has a best genome");
            TrialResult {
                trial,
                best_fitness: best.fitness,
                best_generation: best.generation,
                best_genome: problem.describe(&best.genome),
                best_evaluation: problem.evaluate(&best.genome).ok(),
                generations: records,
                front: state.front.map(|f| f.points).unwrap_or_default(),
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
    for warning in spec.problem.warnings() {
        eprintln!("warning: {warning}");
    }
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
    let front = spec
        .problem
        .objective
        .pareto_cost()
        .map(|_| merged_front(&spec, &results));
    if let Some(front) = &front {
        print_front(&spec, front);
    }
    if let Some(path) = &args.out {
        let best_trial = best_trial(&results);
        let bests: Vec<f64> = results.iter().map(|r| r.best_fitness).collect();
        let report = RunReport {
            spec: spec.to_request(),
            trials: &results,
            best_trial,
            summary: stats::summary(&bests),
            front,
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

/// The merged front of every trial's final front, each point simulated.
fn merged_front(spec: &JobSpec, results: &[TrialResult]) -> Vec<FrontRow> {
    let fronts = results
        .iter()
        .flat_map(|r| r.front.iter().map(|p| (r.trial, p.clone())))
        .collect();
    front::merged_front(&spec.problem, fronts)
        .into_iter()
        .map(|merged| {
            let evaluation = merged.evaluation.ok();
            FrontRow {
                trial: merged.trial,
                generation: merged.point.generation,
                fitness: merged.point.fitness,
                cost: merged.point.cost,
                genome: merged.genome,
                battery: evaluation
                    .as_ref()
                    .map(|e| Battery::of(e.energy_elec, DEFAULT_JUMPS, DEFAULT_SPECIFIC_ENERGY)),
                evaluation,
            }
        })
        .collect()
}

fn print_front(spec: &JobSpec, front: &[FrontRow]) {
    let Objective::Pareto { cost, reference } = spec.problem.objective else {
        return;
    };
    let objectives: Vec<(f64, f64)> = front.iter().map(|p| (p.fitness, p.cost)).collect();
    println!();
    println!(
        "merged front: {} points, fitness against {} ({}), hypervolume {:.4} m·{} above [{}, {}]",
        front.len(),
        cost.as_str(),
        cost.unit(),
        crate::ga::hypervolume(&objectives, reference),
        cost.unit(),
        reference[0],
        reference[1]
    );
    println!(
        "{:>10}  {:>8}  {:>8}  {:>10}  {:>12}  {:>5}  {:>5}  genome",
        cost.as_str(),
        "fitness",
        "height",
        "elec Wh",
        "battery g",
        "trial",
        "gen"
    );
    for point in front {
        let height = point.evaluation.as_ref().map_or(f64::NAN, |e| e.height);
        let (wh, grams) = point.battery.map_or((f64::NAN, f64::NAN), |b| {
            (b.energy_elec_wh, b.mass_kg * 1000.0)
        });
        println!(
            "{:>10.3}  {:>8.4}  {:>8.4}  {:>10.5}  {:>12.1}  {:>5}  {:>5}  {}",
            point.cost,
            point.fitness,
            height,
            wh,
            grams,
            point.trial,
            point.generation,
            genome_text(&point.genome)
        );
    }
    println!(
        "battery: {DEFAULT_JUMPS} jumps at {DEFAULT_SPECIFIC_ENERGY} Wh/kg (mass = jumps × elec Wh / specific energy)"
    );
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
