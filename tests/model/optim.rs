//! Differential evolution and CMA-ES behind the optimiser interface, tested as the GA is
//! (`tests/model/ga.rs`): known optima, bit identity with 1, 2 and 4 threads, resume from a
//! serialised state at any generation (also in the middle of an IPOP iteration that spans
//! several generations), bounds and integer genes, settings validation — and the job spec's
//! `optimiser` field. No leg model here except where a spec needs a preset. MAP-Elites's
//! behaviour comes from [`Described`]: the other optimisers ignore it.

use evojump::ga::{
    CmaesSettings, DeSettings, DeStrategy, Fitness, GaSettings, GeneBounds, MapElitesSettings,
    Mode, Optimiser, OptimiserSettings, Restarts, Score, StepOutput, TrialState,
};
use evojump::problem::{JobRequest, OptimiserKind, OptimiserRequest};
use serde_json::json;

use crate::support::numeric::{exact, exact_in_pool, rastrigin, records, trial_outputs};

fn de(population: u32, generations: u32, strategy: DeStrategy) -> OptimiserSettings {
    OptimiserSettings::De(DeSettings {
        population,
        generations,
        strategy,
        ..DeSettings::default()
    })
}

fn cmaes(population: u32, generations: u32, restarts: Restarts) -> OptimiserSettings {
    OptimiserSettings::Cmaes(CmaesSettings {
        population,
        generations,
        restarts,
        ..CmaesSettings::default()
    })
}

fn mapelites(population: u32, generations: u32, bins: u32) -> OptimiserSettings {
    OptimiserSettings::MapElites(MapElitesSettings {
        population,
        generations,
        bins,
        ..MapElitesSettings::default()
    })
}

/// A fitness function with a behaviour for MAP-Elites: 1/2 + atan(x₀)/π, in (0, 1).
struct Described<F>(F);

impl<F> Fitness for Described<F>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    fn fitness_batch(&self, genomes: &[&[f64]]) -> Vec<f64> {
        genomes.iter().map(|g| (self.0)(g)).collect()
    }

    fn score_batch(&self, genomes: &[&[f64]]) -> Vec<Score> {
        genomes
            .iter()
            .map(|g| Score {
                behaviour: 0.5 + g[0].atan() / std::f64::consts::PI,
                ..Score::of((self.0)(g))
            })
            .collect()
    }
}

fn run<F>(
    optimiser: &Optimiser,
    seed: u64,
    trial: u32,
    fitness: &F,
) -> (Vec<StepOutput>, TrialState)
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let fitness = &Described(fitness);
    trial_outputs(|observe| optimiser.run_trial(seed, trial, fitness, observe))
}

fn sphere(x: &[f64]) -> f64 {
    -x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum::<f64>()
}

/// Rosenbrock, negated: a curved valley, maximum 0 at (1, …, 1) — needs a learned
/// covariance (or many evaluations).
fn rosenbrock(x: &[f64]) -> f64 {
    -x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum::<f64>()
}

/// Every optimiser configuration these tests run.
fn every_kind() -> Vec<(&'static str, OptimiserSettings)> {
    vec![
        ("de rand1bin", de(24, 30, DeStrategy::Rand1Bin)),
        ("de best1bin", de(24, 30, DeStrategy::Best1Bin)),
        (
            "de currenttobest1bin",
            de(24, 30, DeStrategy::CurrentToBest1Bin),
        ),
        ("cmaes", cmaes(12, 30, Restarts::None)),
        ("cmaes ipop", cmaes(8, 60, Restarts::Ipop)),
        ("mapelites", mapelites(24, 30, 6)),
        (
            "mapelites tournament 4",
            OptimiserSettings::MapElites(MapElitesSettings {
                population: 24,
                generations: 30,
                bins: 6,
                tournament: 4,
                ..MapElitesSettings::default()
            }),
        ),
    ]
}

// ---------------------------------------------------------------------------------------
// Known optima
// ---------------------------------------------------------------------------------------

fn check_optimum<F>(
    name: &str,
    settings: OptimiserSettings,
    genes: Vec<GeneBounds>,
    fitness: F,
    tolerance: f64,
) where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let optimiser = Optimiser::new(settings, genes).expect("valid optimiser");
    let state = optimiser.run_trial(7, 0, &Described(fitness), |_, _| {});
    let best = state.best.expect("a finished trial has a best genome");
    assert!(
        best.fitness >= -tolerance,
        "{name}: best {} at {:?}, expected 0 within {tolerance}",
        best.fitness,
        best.genome
    );
}

#[test]
fn each_de_strategy_solves_the_shifted_sphere_in_five_dimensions() {
    for strategy in [
        DeStrategy::Rand1Bin,
        DeStrategy::Best1Bin,
        DeStrategy::CurrentToBest1Bin,
    ] {
        check_optimum(
            strategy.as_str(),
            de(40, 200, strategy),
            vec![GeneBounds::real(-5.0, 5.0); 5],
            sphere,
            1e-6,
        );
    }
}

#[test]
fn cmaes_solves_the_sphere_and_the_rosenbrock_valley() {
    for restarts in [Restarts::None, Restarts::Ipop] {
        check_optimum(
            "cmaes sphere",
            cmaes(12, 150, restarts),
            vec![GeneBounds::real(-5.0, 5.0); 5],
            sphere,
            1e-10,
        );
        check_optimum(
            "cmaes rosenbrock",
            cmaes(12, 600, restarts),
            vec![GeneBounds::real(-2.0, 2.0); 4],
            rosenbrock,
            1e-8,
        );
    }
}

#[test]
fn mapelites_solves_the_shifted_sphere_and_keeps_an_elite_per_behaviour() {
    check_optimum(
        "mapelites sphere",
        mapelites(40, 200, 10),
        vec![GeneBounds::real(-5.0, 5.0); 5],
        sphere,
        // Three quarters of the budget spread over the behaviour, not all converge.
        1e-4,
    );
    // The archive spreads over the behaviour (1/2 + atan(x₀)/π): every bin that x₀ ∈ [−5, 5]
    // reaches is filled, and the record's p_c is that coverage.
    let optimiser =
        Optimiser::new(mapelites(40, 40, 10), vec![GeneBounds::real(-5.0, 5.0); 2]).unwrap();
    let (outputs, _) = run(&optimiser, 1, 0, &sphere);
    let coverage = outputs[29].record.p_c;
    assert!((0.8..=1.0).contains(&coverage), "coverage {coverage}");
}

#[test]
fn mapelites_grows_its_archive_then_refines_the_last_quarter() {
    let optimiser =
        Optimiser::new(mapelites(20, 40, 8), vec![GeneBounds::real(-5.0, 5.0); 3]).unwrap();
    let (outputs, state) = run(&optimiser, 4, 0, &rastrigin);
    let modes: Vec<Mode> = outputs.iter().map(|o| o.record.mode).collect();
    assert!(modes[..30].iter().all(|&m| m == Mode::Explore), "{modes:?}");
    assert!(modes[30..].iter().all(|&m| m == Mode::Exploit), "{modes:?}");
    // Every generation evaluates the population; the best so far never gets worse.
    for pair in outputs.windows(2) {
        assert_eq!(pair[1].record.evaluations - pair[0].record.evaluations, 20);
        assert!(pair[1].record.best_fitness >= pair[0].record.best_fitness);
    }
    assert_eq!(state.evaluations, 800);
    // Without a behaviour (a bare function) every genome shares one bin: the search is
    // random, then refines from fewer than three targets — it still runs and keeps a best.
    let bare = optimiser.run_trial(4, 0, &rastrigin, |_, _| {});
    assert!(bare.best.is_some());
    // Nothing ever fit to file: the records describe each batch, with a genome.
    let never = |_: &[f64]| f64::NAN;
    let (outputs, _) = run(&optimiser, 4, 0, &never);
    assert!(outputs.iter().all(|o| o.record.best_genome.len() == 3));
}

#[test]
fn ipop_restarts_double_the_population_and_find_the_global_rastrigin_optimum() {
    let optimiser = Optimiser::new(
        cmaes(10, 800, Restarts::Ipop),
        vec![GeneBounds::real(-5.12, 5.12); 3],
    )
    .unwrap();
    let (outputs, state) = run(&optimiser, 3, 0, &rastrigin);
    // p_m records λ of the running restart: it doubles at each restart.
    let lambdas: Vec<f64> = outputs.iter().map(|o| o.record.p_m).collect();
    assert_eq!(lambdas[0], 10.0);
    assert!(
        lambdas.contains(&20.0) && lambdas.contains(&40.0),
        "{lambdas:?}"
    );
    let restarts = outputs
        .iter()
        .filter(|o| o.record.mode == Mode::Explore)
        .count();
    assert!(restarts >= 2, "{restarts} restarts");
    let best = state.best.unwrap();
    assert!(
        best.fitness > -1e-6,
        "best {} at {:?}",
        best.fitness,
        best.genome
    );
}

#[test]
fn without_restarts_cmaes_keeps_its_population() {
    let optimiser = Optimiser::new(
        cmaes(10, 300, Restarts::None),
        vec![GeneBounds::real(-5.12, 5.12); 3],
    )
    .unwrap();
    let (outputs, _) = run(&optimiser, 3, 0, &rastrigin);
    assert!(outputs.iter().all(|o| o.record.p_m == 10.0));
    assert!(outputs.iter().all(|o| o.record.mode == Mode::Exploit));
}

#[test]
fn an_optimum_at_a_corner_of_the_box_is_reached_through_mirroring() {
    let sum = |x: &[f64]| x.iter().sum::<f64>();
    for (name, settings) in [
        ("de", de(20, 150, DeStrategy::Rand1Bin)),
        ("cmaes", cmaes(10, 300, Restarts::None)),
    ] {
        let optimiser = Optimiser::new(settings, vec![GeneBounds::real(0.0, 1.0); 3]).unwrap();
        let best = optimiser.run_trial(7, 0, &sum, |_, _| {}).best.unwrap();
        assert!(best.fitness > 3.0 - 1e-6, "{name}: {}", best.fitness);
    }
}

// ---------------------------------------------------------------------------------------
// Determinism and resume
// ---------------------------------------------------------------------------------------

fn run_in_pool(
    threads: usize,
    optimiser: &Optimiser,
    seed: u64,
    trial: u32,
) -> (String, String, String) {
    exact_in_pool(threads, || run(optimiser, seed, trial, &rastrigin))
}

#[test]
fn every_optimiser_is_bit_identical_with_one_two_and_four_threads() {
    for (name, settings) in every_kind() {
        // 40 individuals: more than one parallel chunk of 32.
        let settings = match settings {
            OptimiserSettings::De(s) => OptimiserSettings::De(DeSettings {
                population: 70,
                ..s
            }),
            OptimiserSettings::Cmaes(s) => OptimiserSettings::Cmaes(CmaesSettings {
                population: 70,
                ..s
            }),
            OptimiserSettings::MapElites(s) => OptimiserSettings::MapElites(MapElitesSettings {
                population: 70,
                ..s
            }),
            other => other,
        };
        let optimiser = Optimiser::new(settings, vec![GeneBounds::real(-5.12, 5.12); 3]).unwrap();
        let one = run_in_pool(1, &optimiser, 42, 3);
        for threads in [2, 4] {
            let many = run_in_pool(threads, &optimiser, 42, 3);
            assert_eq!(
                one.0, many.0,
                "{name}: records differ with {threads} threads"
            );
            assert_eq!(
                one.1, many.1,
                "{name}: evaluations differ with {threads} threads"
            );
            assert_eq!(
                one.2, many.2,
                "{name}: final states differ with {threads} threads"
            );
        }
        let sequential = Optimiser::new(settings, vec![GeneBounds::real(-5.12, 5.12); 3])
            .unwrap()
            .sequential();
        assert_eq!(
            one,
            run_in_pool(2, &sequential, 42, 3),
            "{name}: sequential differs"
        );
    }
}

#[test]
fn different_trials_and_seeds_get_different_runs() {
    for (name, settings) in every_kind() {
        let optimiser = Optimiser::new(settings, vec![GeneBounds::real(-5.12, 5.12); 3]).unwrap();
        let base = run_in_pool(1, &optimiser, 42, 3);
        assert_eq!(
            base,
            run_in_pool(1, &optimiser, 42, 3),
            "{name}: not repeatable"
        );
        for (seed, trial) in [(42, 4), (43, 3)] {
            assert_ne!(
                base.1,
                run_in_pool(1, &optimiser, seed, trial).1,
                "{name}: {seed}/{trial}"
            );
        }
    }
}

#[test]
fn a_trial_resumed_from_serialised_state_at_any_generation_equals_the_uninterrupted_run() {
    let genes = vec![GeneBounds::real(-5.12, 5.12); 3];
    for (name, settings) in every_kind() {
        let optimiser = Optimiser::new(settings, genes.clone()).unwrap();
        let (outputs, finished) = run(&optimiser, 42, 3, &rastrigin);
        let total = settings.generations() as usize;
        for stop_after in 0..total {
            let mut state = optimiser.start(42, 3);
            for _ in 0..stop_after {
                optimiser.step(&mut state, &Described(rastrigin));
            }
            let saved = serde_json::to_string(&state).unwrap();
            let mut resumed: TrialState = serde_json::from_str(&saved).unwrap();
            assert_eq!(exact(&resumed), saved, "{name}: state does not round-trip");
            let mut continued = Vec::new();
            while !optimiser.is_finished(&resumed) {
                continued.push(optimiser.step(&mut resumed, &Described(rastrigin)));
            }
            assert_eq!(
                exact(&records(&continued)),
                exact(&records(&outputs[stop_after..])),
                "{name}: records after generation {stop_after} differ"
            );
            assert_eq!(
                exact(&resumed),
                exact(&finished),
                "{name}: stopped after {stop_after}"
            );
        }
    }
}

#[test]
fn an_ipop_iteration_spanning_several_generations_resumes_bit_for_bit() {
    // A flat objective stops every run at once: λ doubles quickly, so later iterations
    // span 2, 4, 8 generations, and some checkpoints fall inside one.
    let flat = |x: &[f64]| (x[0] * 2.0).floor();
    let optimiser = Optimiser::new(
        cmaes(6, 80, Restarts::Ipop),
        vec![GeneBounds::real(0.0, 1.0); 2],
    )
    .unwrap();
    let (outputs, finished) = run(&optimiser, 5, 1, &flat);
    let lambdas: Vec<f64> = outputs.iter().map(|o| o.record.p_m).collect();
    assert!(
        lambdas.iter().any(|&l| l >= 24.0),
        "λ never grew past 4 generations: {lambdas:?}"
    );
    for stop_after in [1, 13, 29, 47, 63, 79] {
        let mut state = optimiser.start(5, 1);
        for _ in 0..stop_after {
            optimiser.step(&mut state, &flat);
        }
        let mut resumed: TrialState =
            serde_json::from_str(&serde_json::to_string(&state).unwrap()).unwrap();
        while !optimiser.is_finished(&resumed) {
            optimiser.step(&mut resumed, &flat);
        }
        assert_eq!(
            exact(&resumed),
            exact(&finished),
            "stopped after {stop_after}"
        );
    }
}

#[test]
fn a_ga_checkpoint_reads_and_writes_as_before() {
    // The GA's state has no `search` part: its checkpoint JSON is what older versions wrote.
    let ga = Optimiser::new(
        OptimiserSettings::Ga(GaSettings {
            population: 10,
            generations: 3,
            ..GaSettings::paper(2)
        }),
        vec![GeneBounds::real(0.0, 1.0); 2],
    )
    .unwrap();
    let mut state = ga.start(1, 0);
    ga.step(&mut state, &|x: &[f64]| x[0]);
    let json = serde_json::to_string(&state).unwrap();
    assert!(!json.contains("search"), "{json}");
    let de = Optimiser::new(
        de(10, 3, DeStrategy::Rand1Bin),
        vec![GeneBounds::real(0.0, 1.0); 2],
    )
    .unwrap();
    assert!(
        serde_json::to_string(&de.start(1, 0))
            .unwrap()
            .contains("\"search\":{\"de\":")
    );
}

// ---------------------------------------------------------------------------------------
// Bounds and integer genes
// ---------------------------------------------------------------------------------------

#[test]
fn genes_stay_inside_their_bounds_and_integer_genes_stay_integers() {
    let genes = vec![
        GeneBounds::integer(0.0, 1.0),
        GeneBounds::real(-1.0, 3.0),
        GeneBounds::real(10.0, 10.5),
    ];
    // The optimum lies outside the box in every gene: the search pushes on the faces.
    let outward = |x: &[f64]| x[0] * 5.0 - (x[1] - 7.0).powi(2) + x[2];
    for (name, settings) in every_kind() {
        let optimiser = Optimiser::new(settings, genes.clone()).unwrap();
        let (outputs, state) = run(&optimiser, 9, 0, &outward);
        for output in &outputs {
            for (genome, _) in &output.evaluated {
                for (value, gene) in genome.iter().zip(&genes) {
                    assert!(value >= &gene.lo && value <= &gene.hi, "{name}: {genome:?}");
                }
                assert!(
                    genome[0] == 0.0 || genome[0] == 1.0,
                    "{name}: ρ = {}",
                    genome[0]
                );
            }
        }
        let best = state.best.unwrap();
        assert_eq!(best.genome[0], 1.0, "{name}: {best:?}");
        assert!(best.genome[1] > 2.9, "{name}: {best:?}");
    }
}

#[test]
fn nan_fitness_counts_as_the_worst_and_breaks_nothing() {
    let sometimes_nan = |x: &[f64]| if x[0] > 0.5 { f64::NAN } else { x[0] };
    for (name, settings) in every_kind() {
        let optimiser = Optimiser::new(settings, vec![GeneBounds::real(0.0, 1.0); 2]).unwrap();
        let best = optimiser
            .run_trial(2, 0, &Described(sometimes_nan), |_, _| {})
            .best
            .unwrap();
        assert!(
            best.fitness > 0.45 && best.fitness <= 0.5,
            "{name}: {}",
            best.fitness
        );
    }
}

// ---------------------------------------------------------------------------------------
// Settings and the job spec
// ---------------------------------------------------------------------------------------

/// Validates `json` (a job request) and returns the error's field and message, if any.
fn check(json: &str) -> Result<OptimiserSettings, (String, String)> {
    let request: JobRequest = evojump::json::parse(json.as_bytes())
        .map_err(|e| (e.field.unwrap_or_default(), e.message))?;
    request
        .validate(1)
        .map(|spec| spec.optimiser)
        .map_err(|e| (e.field, e.message))
}

fn rejects(json: &str, field: &str, words: &str) {
    match check(json) {
        Ok(settings) => panic!("{json} was accepted: {settings:?}"),
        Err((f, message)) => {
            assert_eq!(f, field, "{json}: {message}");
            assert!(
                message.contains(words),
                "{json}: {message:?} lacks {words:?}"
            );
        }
    }
}

#[test]
fn bad_optimiser_settings_are_rejected_with_the_field_name() {
    let p = r#""preset": "crouch""#;
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "f": 0}}}}"#),
        "optimiser.f",
        "must be in (0, 2]",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "f": 2.5}}}}"#),
        "optimiser.f",
        "(0, 2]",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "cr": -0.1}}}}"#),
        "optimiser.cr",
        "[0, 1]",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "population": 3}}}}"#),
        "optimiser.population",
        "between 4",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "cmaes", "sigma0": 0}}}}"#),
        "optimiser.sigma0",
        "(0, 1]",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "cmaes", "generations": 0}}}}"#),
        "optimiser.generations",
        "between 1",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "ga", "population": 1}}}}"#),
        "optimiser.population",
        "between 2",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "mapelites", "bins": 0}}}}"#),
        "optimiser.bins",
        "between 1 and 10000",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "mapelites", "refine": 1.5}}}}"#),
        "optimiser.refine",
        "[0, 1]",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "mapelites", "tournament": 0}}}}"#),
        "optimiser.tournament",
        "between 1 and 100",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "tournament": 3}}}}"#),
        "optimiser.tournament",
        "not a setting of optimiser.kind = de",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "mapelites", "strategy": "best1bin"}}}}"#),
        "optimiser.strategy",
        "not a setting of optimiser.kind = mapelites",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "bins": 10}}}}"#),
        "optimiser.bins",
        "not a setting of optimiser.kind = de",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "cmaes", "f": 0.5}}}}"#),
        "optimiser.f",
        "not a setting of optimiser.kind = cmaes",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "elite": 2}}}}"#),
        "optimiser.elite",
        "kind = de",
    );
    rejects(
        &format!(r#"{{{p}, "ga": {{"population": 20}}, "optimiser": {{"kind": "de"}}}}"#),
        "ga",
        "do not apply",
    );
    rejects(
        &format!(r#"{{{p}, "ga": {{}}, "optimiser": {{"kind": "ga"}}}}"#),
        "ga",
        "not both",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "pso"}}}}"#),
        "optimiser.kind",
        "unknown variant",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "strategy": "rand2bin"}}}}"#),
        "optimiser.strategy",
        "unknown variant",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "cmaes", "restarts": "bipop"}}}}"#),
        "optimiser.restarts",
        "unknown variant",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"population": 20}}}}"#),
        "optimiser.kind",
        "missing field",
    );
    rejects(
        &format!(r#"{{{p}, "optimiser": {{"kind": "de", "F": 0.5}}}}"#),
        "optimiser.F",
        "unknown field",
    );
}

#[test]
fn each_optimiser_has_documented_defaults() {
    let p = r#""preset": "profile1""#;
    assert_eq!(
        check(&format!(r#"{{{p}, "optimiser": {{"kind": "de"}}}}"#)),
        Ok(OptimiserSettings::De(DeSettings {
            population: 150,
            generations: 200,
            f: 0.5,
            cr: 0.9,
            strategy: DeStrategy::Rand1Bin
        }))
    );
    assert_eq!(
        check(&format!(r#"{{{p}, "optimiser": {{"kind": "cmaes"}}}}"#)),
        Ok(OptimiserSettings::Cmaes(CmaesSettings {
            population: 150,
            generations: 200,
            sigma0: 0.3,
            restarts: Restarts::Ipop
        }))
    );
    assert_eq!(
        check(&format!(r#"{{{p}, "optimiser": {{"kind": "mapelites"}}}}"#)),
        Ok(OptimiserSettings::MapElites(MapElitesSettings {
            population: 150,
            generations: 200,
            bins: 80,
            f: 0.5,
            cr: 0.9,
            refine: 0.25,
            tournament: 2
        }))
    );
    let ga = OptimiserSettings::Ga(GaSettings::paper(7));
    assert_eq!(check(&format!("{{{p}}}")), Ok(ga));
    assert_eq!(
        check(&format!(r#"{{{p}, "optimiser": {{"kind": "ga"}}}}"#)),
        Ok(ga)
    );
    assert_eq!(check(&format!(r#"{{{p}, "ga": {{}}}}"#)), Ok(ga));
}

/// MAP-Elites's parent tournament defaults by the number of genes (round(d/5) in 2–4), and a
/// job that names one keeps it.
#[test]
fn the_mapelites_tournament_follows_the_number_of_genes_unless_given() {
    let tournament = |body: &str| match check(body) {
        Ok(OptimiserSettings::MapElites(me)) => me.tournament,
        other => panic!("{body}: {other:?}"),
    };
    let me = r#""optimiser": {"kind": "mapelites"}"#;
    assert_eq!(tournament(&format!(r#"{{"preset": "crouch", {me}}}"#)), 2);
    assert_eq!(
        tournament(&format!(r#"{{"preset": "profile1-noslip", {me}}}"#)),
        2
    );
    assert_eq!(
        tournament(&format!(r#"{{"preset": "profile4-noslip", {me}}}"#)),
        4
    );
    assert_eq!(
        tournament(
            r#"{"preset": "profile4-noslip", "optimiser": {"kind": "mapelites", "tournament": 1}}"#
        ),
        1
    );
    let rule: Vec<u32> = [1, 7, 12, 13, 17, 18, 40]
        .into_iter()
        .map(MapElitesSettings::tournament_for)
        .collect();
    assert_eq!(rule, [2, 2, 2, 3, 3, 4, 4]);
}

#[test]
fn ga_settings_mean_the_same_in_ga_and_in_optimiser() {
    let old = check(r#"{"preset": "crouch", "ga": {"population": 20, "p_m2": 0.3}}"#);
    let new = check(
        r#"{"preset": "crouch", "optimiser": {"kind": "ga", "population": 20, "p_m2": 0.3}}"#,
    );
    assert_eq!(old, new);
    assert!(matches!(
        old,
        Ok(OptimiserSettings::Ga(GaSettings { population: 20, .. }))
    ));
}

#[test]
fn stored_specs_re_validate_to_the_same_job_and_a_ga_job_is_stored_as_before() {
    for body in [
        r#"{"preset": "actuator", "seed": 4}"#,
        r#"{"preset": "actuator", "seed": 4, "optimiser": {"kind": "de", "f": 0.7, "strategy": "best1bin"}}"#,
        r#"{"preset": "actuator", "seed": 4, "optimiser": {"kind": "cmaes", "population": 30, "restarts": "none"}}"#,
        r#"{"preset": "actuator", "seed": 4, "optimiser": {"kind": "mapelites", "bins": 12, "refine": 0.5}}"#,
        r#"{"preset": "profile4-noslip", "optimiser": {"kind": "mapelites", "tournament": 3}}"#,
    ] {
        let request: JobRequest = evojump::json::parse(body.as_bytes()).unwrap();
        let spec = request.validate(1).unwrap();
        let stored = serde_json::to_string(&spec.to_request()).unwrap();
        let again: JobRequest = serde_json::from_str(&stored).unwrap();
        assert_eq!(again.validate(99).unwrap(), spec, "{body}");
        match spec.optimiser {
            OptimiserSettings::Ga(_) => {
                assert!(
                    stored.contains("\"ga\":{") && !stored.contains("optimiser"),
                    "{stored}"
                )
            }
            _ => assert!(
                stored.contains("\"optimiser\":{") && !stored.contains("\"ga\""),
                "{stored}"
            ),
        }
    }
    // An older stored spec (no optimiser field) reads back as the GA, unchanged.
    let old = r#"{"name":"crouch","preset":"crouch","problem":{"hip_steps":0,"knee_steps":0,"full_current":false,"enforce_slip":false,"model":"default","genes":{"K_s":{"fixed":16.54},"K_t":{"fixed":0.0},"i_h0":{"range":[-7.5,2.0]},"i_k0":{"range":[-2.0,12.0]},"n_h":{"fixed":33.0},"n_k":{"fixed":66.0},"rho":{"fixed":0.0},"x_f0":{"fixed":0.0},"y_b0":{"range":[0.01,0.2793]}}},"ga":{"population":150,"generations":200,"elite":2,"p_c1":0.5,"p_c2":0.8,"p_m1":0.6,"p_m2":0.5,"gamma_min":0.08660254037844388,"sigma_scale":0.08,"sigma_shrink":1.0},"trials":30,"seed":5,"record_evaluations":false}"#;
    let request: JobRequest = serde_json::from_str(old).unwrap();
    let spec = request.validate(1).unwrap();
    assert!(matches!(spec.optimiser, OptimiserSettings::Ga(_)));
    let value = |json: &str| serde_json::from_str::<serde_json::Value>(json).unwrap();
    // The same, with the robot it always had (the prototype) now written out.
    let mut written = value(old);
    written["robot"] = serde_json::to_value(evojump::model::Robot::PROTOTYPE.to_input()).unwrap();
    assert_eq!(
        value(&serde_json::to_string(&spec.to_request()).unwrap()),
        written
    );
}

#[test]
fn the_summary_names_a_non_ga_optimiser() {
    let request = JobRequest {
        preset: Some("crouch".into()),
        optimiser: Some(OptimiserRequest {
            population: Some(40),
            ..OptimiserRequest::of(OptimiserKind::Cmaes)
        }),
        ..JobRequest::default()
    };
    let summary = request.validate(1).unwrap().summary();
    assert!(
        summary.contains("CMA-ES") && summary.contains("× 40"),
        "{summary}"
    );
}

// ---------------------------------------------------------------------------------------
// evojump run --optimiser
// ---------------------------------------------------------------------------------------

/// `evojump run` with `args`; returns the `--out` report.
fn run_cli(args: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("report.json");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_evojump"))
        .args([
            "run",
            "--preset",
            "crouch",
            "--trials",
            "2",
            "--generations",
            "3",
        ])
        .args(["--population", "8", "--quiet", "--out"])
        .arg(&out)
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&std::fs::read(&out).expect("report")).expect("JSON report")
}

#[test]
fn run_takes_the_optimiser_from_the_command_line_with_the_size_flags() {
    let de = run_cli(&["--optimiser", "de"]);
    assert_eq!(de["spec"]["optimiser"]["kind"], "de", "{}", de["spec"]);
    assert_eq!(de["spec"]["optimiser"]["population"], 8);
    assert!(de["spec"]["ga"].is_null());
    let record = &de["trials"][0]["generations"][2];
    assert_eq!(
        (&record["p_m"], &record["evaluations"]),
        (&json!(0.5), &json!(24))
    );
    let cmaes = run_cli(&["--optimiser", "cmaes"]);
    assert_eq!(cmaes["spec"]["optimiser"]["restarts"], "ipop");
    let mapelites = run_cli(&["--optimiser", "mapelites"]);
    assert_eq!(mapelites["spec"]["optimiser"]["bins"], 80);
    assert_eq!(mapelites["spec"]["optimiser"]["population"], 8);
    let ga = run_cli(&["--optimiser", "ga"]);
    assert_eq!(ga["spec"]["ga"]["population"], 8);
    assert!(ga["spec"]["optimiser"].is_null());

    let refused = std::process::Command::new(env!("CARGO_BIN_EXE_evojump"))
        .args(["run", "--preset", "crouch", "--optimiser", "pso"])
        .output()
        .expect("the binary runs");
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("pso"));
}
