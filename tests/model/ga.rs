//! The adaptive GA on its own: known optima, determinism, resume, the adaptive rule, the
//! evaluation cache, bounds and settings validation. No leg model here.

use std::sync::atomic::{AtomicUsize, Ordering};

use evojump::ga::{Ga, GaSettings, GeneBounds, Mode, StepOutput, TrialState, trial_rng};
use rand::Rng;

use crate::support::numeric::{exact, exact_in_pool, rastrigin, records, trial_outputs};

/// Settings for the analytic tests: the paper's rates with a small S and N.
fn settings(population: u32, generations: u32, free_genes: usize) -> GaSettings {
    GaSettings {
        population,
        generations,
        ..GaSettings::paper(free_genes)
    }
}

/// Runs one whole trial and returns every step's output with the final state.
fn run<F>(ga: &Ga, seed: u64, trial: u32, fitness: &F) -> (Vec<StepOutput>, TrialState)
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    trial_outputs(|observe| ga.run_trial(seed, trial, fitness, observe))
}

fn sphere(x: &[f64]) -> f64 {
    -x.iter().map(|v| v * v).sum::<f64>()
}

// ---------------------------------------------------------------------------------------
// Known optima
// ---------------------------------------------------------------------------------------

/// Runs trial 0 of seed 7 and checks the best fitness is within `tolerance` of `optimum`
/// and the best genome within `distance` (Euclidean) of `argmax`.
fn check_optimum<F>(
    name: &str,
    settings: GaSettings,
    genes: Vec<GeneBounds>,
    fitness: F,
    (optimum, argmax): (f64, &[f64]),
    (tolerance, distance): (f64, f64),
) where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let ga = Ga::new(settings, genes).expect("valid GA");
    let state = ga.run_trial(7, 0, &fitness, |_, _| {});
    let best = state.best.expect("a finished trial has a best genome");
    let off: f64 = best
        .genome
        .iter()
        .zip(argmax)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    assert!(
        (best.fitness - optimum).abs() <= tolerance && off <= distance,
        "{name}: best {} at {:?} (distance {off}), expected {optimum} ± {tolerance} within \
         {distance} of {argmax:?}",
        best.fitness,
        best.genome,
    );
}

#[test]
fn the_sphere_in_five_dimensions_is_solved_near_the_origin() {
    check_optimum(
        "sphere 5-D",
        settings(60, 150, 5),
        vec![GeneBounds::real(-5.0, 5.0); 5],
        sphere,
        (0.0, &[0.0; 5]),
        (1e-3, 0.05),
    );
}

#[test]
fn rastrigin_in_two_dimensions_finds_the_global_not_a_local_optimum() {
    // The nearest local optima (at distance ≈ 1 from the origin) have fitness ≈ −1: a
    // tolerance of 0.01 only passes in the global basin.
    check_optimum(
        "rastrigin 2-D",
        settings(80, 150, 2),
        vec![GeneBounds::real(-5.12, 5.12); 2],
        rastrigin,
        (0.0, &[0.0; 2]),
        (1e-2, 1e-2),
    );
}

#[test]
fn an_optimum_at_the_corner_of_the_box_is_reached_exactly_by_clamping() {
    // Uniform draws never give the upper end (they are in [lo, hi)), so reaching 1.0 exactly
    // takes a Gaussian mutation clamped onto the bound.
    let ga = Ga::new(settings(40, 60, 3), vec![GeneBounds::real(0.0, 1.0); 3]).unwrap();
    let sum = |x: &[f64]| x.iter().sum::<f64>();
    let state = ga.run_trial(7, 0, &sum, |_, _| {});
    let best = state.best.unwrap();
    assert_eq!(best.genome, vec![1.0, 1.0, 1.0]);
    assert_eq!(best.fitness, 3.0);
}

#[test]
fn a_mixed_integer_problem_picks_the_right_integer_and_never_leaves_the_integers() {
    // Gene 0 ∈ {0, 1}: with 1 the best is 1.0 at (0.3, −0.2); with 0 the best is only 0.6,
    // at the far corner (−1, 1), a wide attractive basin.
    let mixed = |x: &[f64]| {
        let (a, b) = (x[1], x[2]);
        if x[0] == 1.0 {
            1.0 - 4.0 * ((a - 0.3).powi(2) + (b + 0.2).powi(2))
        } else {
            0.6 - 0.1 * ((a + 1.0).powi(2) + (b - 1.0).powi(2))
        }
    };
    let genes = vec![
        GeneBounds::integer(0.0, 1.0),
        GeneBounds::real(-1.0, 1.0),
        GeneBounds::real(-1.0, 1.0),
    ];
    let ga = Ga::new(settings(40, 80, 3), genes).unwrap();
    let mut integer_values = Vec::new();
    let (outputs, state) = run(&ga, 7, 0, &mixed);
    for output in &outputs {
        integer_values.extend(output.evaluated.iter().map(|(genome, _)| genome[0]));
        integer_values.push(output.record.best_genome[0]);
    }
    assert!(
        integer_values.iter().all(|&v| v == 0.0 || v == 1.0),
        "the integer gene took a value outside {{0, 1}}"
    );
    assert!(integer_values.contains(&0.0) && integer_values.contains(&1.0));
    let best = state.best.unwrap();
    assert_eq!(best.genome[0], 1.0);
    assert!(
        (best.fitness - 1.0).abs() < 1e-4,
        "best {} at {:?}",
        best.fitness,
        best.genome
    );
}

// ---------------------------------------------------------------------------------------
// Determinism and resume
// ---------------------------------------------------------------------------------------

fn determinism_ga() -> Ga {
    // γ_min = 0.3 on 3 genes makes the run switch between both modes.
    let settings = GaSettings {
        gamma_min: 0.3,
        ..settings(30, 24, 3)
    };
    Ga::new(settings, vec![GeneBounds::real(-5.12, 5.12); 3]).unwrap()
}

fn run_in_pool(threads: usize, ga: &Ga, seed: u64, trial: u32) -> (String, String, String) {
    exact_in_pool(threads, || run(ga, seed, trial, &rastrigin))
}

#[test]
fn a_trial_is_bit_identical_with_one_two_and_four_threads() {
    let ga = determinism_ga();
    let one = run_in_pool(1, &ga, 42, 3);
    assert!(one.0.contains("\"explore\"") && one.0.contains("\"exploit\""));
    for threads in [2, 4] {
        let many = run_in_pool(threads, &ga, 42, 3);
        assert_eq!(one.0, many.0, "records differ with {threads} threads");
        assert_eq!(
            one.1, many.1,
            "evaluated populations differ with {threads} threads"
        );
        assert_eq!(one.2, many.2, "final states differ with {threads} threads");
    }
}

#[test]
fn different_trials_and_seeds_get_different_streams() {
    let ga = determinism_ga();
    let base = run_in_pool(1, &ga, 42, 3);
    for (seed, trial) in [(42, 4), (42, 0), (43, 3)] {
        let other = run_in_pool(1, &ga, seed, trial);
        assert_ne!(
            base.1, other.1,
            "seed {seed} trial {trial} repeats seed 42 trial 3"
        );
    }
    let draws = |seed, trial| -> Vec<u64> {
        let mut rng = trial_rng(seed, trial);
        (0..4).map(|_| rng.random()).collect()
    };
    assert_eq!(draws(42, 3), draws(42, 3));
    assert_ne!(draws(42, 3), draws(42, 4));
    assert_ne!(draws(42, 3), draws(43, 3));
}

#[test]
fn a_trial_resumed_from_serialised_state_equals_the_uninterrupted_run() {
    let ga = determinism_ga();
    let (outputs, finished) = run(&ga, 42, 3, &rastrigin);
    let total = ga.settings().generations as usize;
    for stop_after in [1, 7, total - 1] {
        let mut state = ga.start(42, 3);
        for _ in 0..stop_after {
            ga.step(&mut state, &rastrigin);
        }
        let saved = serde_json::to_string(&state).unwrap();
        let mut resumed: TrialState = serde_json::from_str(&saved).unwrap();
        assert_eq!(resumed, state);
        let mut continued = Vec::new();
        while !resumed.is_finished(ga.settings()) {
            continued.push(ga.step(&mut resumed, &rastrigin));
        }
        assert_eq!(
            exact(&records(&continued)),
            exact(&records(&outputs[stop_after..])),
            "records after generation {stop_after} differ"
        );
        assert_eq!(
            exact(&resumed),
            exact(&finished),
            "stopped after {stop_after}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// The adaptive rule
// ---------------------------------------------------------------------------------------

/// Distinct rates, so that every record says which pair was used.
fn adaptive_settings(generations: u32, gamma_min: f64) -> GaSettings {
    GaSettings {
        population: 20,
        generations,
        elite: 2,
        p_c1: 0.25,
        p_c2: 0.75,
        p_m1: 0.9,
        p_m2: 0.3,
        gamma_min,
        sigma_scale: 0.2,
        sigma_shrink: 0.8,
    }
}

/// Every record follows the rule: explore iff γ(k) < γ_min and k < N/2, with that mode's
/// rates. Returns how many records explored.
fn check_rule(settings: GaSettings, fitness: fn(&[f64]) -> f64) -> usize {
    let ga = Ga::new(settings, vec![GeneBounds::real(-1.0, 1.0); 2]).unwrap();
    let (outputs, _) = run(&ga, 5, 0, &fitness);
    assert_eq!(outputs.len(), settings.generations as usize);
    let mut explored = 0;
    for record in records(&outputs) {
        let k = record.generation;
        let explore = record.diversity < settings.gamma_min && 2 * k < settings.generations;
        let (mode, p_c, p_m) = if explore {
            explored += 1;
            (Mode::Explore, settings.p_c1, settings.p_m1)
        } else {
            (Mode::Exploit, settings.p_c2, settings.p_m2)
        };
        assert_eq!(
            (record.mode, record.p_c, record.p_m),
            (mode, p_c, p_m),
            "generation {k} of {} with γ = {} and γ_min = {}",
            settings.generations,
            record.diversity,
            settings.gamma_min
        );
        if 2 * k >= settings.generations {
            assert_eq!(record.mode, Mode::Exploit, "explored at k = {k} ≥ N/2");
        }
    }
    explored
}

#[test]
fn with_an_unreachable_diversity_threshold_the_first_half_explores_and_the_second_exploits() {
    // γ ≤ √2 here, so γ_min = 1e9 is always above it: the mode depends on k alone.
    for (generations, explored) in [(10, 5), (11, 6), (1, 1), (2, 1)] {
        assert_eq!(
            check_rule(adaptive_settings(generations, 1e9), sphere),
            explored,
            "N = {generations}"
        );
    }
}

#[test]
fn with_a_zero_diversity_threshold_the_ga_never_explores() {
    assert_eq!(check_rule(adaptive_settings(12, 0.0), sphere), 0);
}

#[test]
fn a_population_collapsed_on_a_sharp_optimum_switches_to_exploration_before_half_time() {
    // A needle at the origin pulls the population together until γ < γ_min; the uniform
    // mutation of exploration then spreads it out again, so both modes occur before N/2.
    fn needle(x: &[f64]) -> f64 {
        (-1e3 * x.iter().map(|v| v * v).sum::<f64>()).exp()
    }
    let settings = adaptive_settings(60, 0.2);
    let explored = check_rule(settings, needle);
    assert!(explored > 0, "never explored");
    assert!(
        explored < 30,
        "explored in every generation of the first half"
    );
}

#[test]
fn sigma_shrinks_linearly_from_its_scale() {
    for (scale, shrink, generations) in [(0.2, 0.8, 10), (0.08, 1.0, 7), (1.5, 0.0, 4)] {
        let settings = GaSettings {
            sigma_scale: scale,
            sigma_shrink: shrink,
            ..adaptive_settings(generations, 0.1)
        };
        let ga = Ga::new(settings, vec![GeneBounds::real(-1.0, 1.0); 2]).unwrap();
        let (outputs, state) = run(&ga, 5, 0, &sphere);
        for record in records(&outputs) {
            let k = f64::from(record.generation);
            let expected = scale * (1.0 - shrink * k / f64::from(generations));
            assert!(
                (record.sigma - expected).abs() <= 1e-15,
                "σ at k = {k}: {} instead of {expected}",
                record.sigma
            );
        }
        assert_eq!(state.sigma, outputs.last().unwrap().record.sigma);
    }
}

// ---------------------------------------------------------------------------------------
// Evaluations and bounds
// ---------------------------------------------------------------------------------------

#[test]
fn elites_and_clones_are_not_simulated_again() {
    for (population, generations, elite) in [(30, 20, 2), (10, 15, 9), (12, 10, 0)] {
        let settings = GaSettings {
            elite,
            ..settings(population, generations, 3)
        };
        let ga = Ga::new(settings, vec![GeneBounds::real(-5.12, 5.12); 3]).unwrap();
        let calls = AtomicUsize::new(0);
        let counted = |x: &[f64]| {
            calls.fetch_add(1, Ordering::Relaxed);
            rastrigin(x)
        };
        let (outputs, state) = run(&ga, 11, 0, &counted);
        let calls = calls.load(Ordering::Relaxed) as u64;
        let last = &outputs.last().unwrap().record;
        assert_eq!(calls, last.evaluations);
        assert_eq!(calls, state.evaluations);
        let (s, n, e) = (
            u64::from(population),
            u64::from(generations),
            u64::from(elite),
        );
        assert!(
            calls <= s + (n - 1) * (s - e),
            "{calls} simulations for S = {s}, N = {n}, χ = {e}"
        );
        // The counter in the records only grows, by at most S − χ after generation 0.
        for pair in outputs.windows(2) {
            let grown = pair[1].record.evaluations - pair[0].record.evaluations;
            assert!(grown <= s - e);
        }
        // With elites, the best fitness never falls.
        if elite > 0 {
            for pair in outputs.windows(2) {
                assert!(pair[1].record.best_fitness >= pair[0].record.best_fitness);
            }
        }
    }
}

#[test]
fn genes_stay_inside_their_bounds_in_every_population() {
    let genes = vec![
        GeneBounds::real(-2.0, -1.5),
        GeneBounds::real(0.0, 1e-3),
        GeneBounds::real(3.0, 3.0),
        GeneBounds::integer(-2.0, 3.0),
        GeneBounds::real(-100.0, 250.0),
    ];
    // The fitness pulls every gene out of its box, so clamping is exercised at both ends.
    let outward = |x: &[f64]| -x[0] + x[1] * 1e3 + x[3] * 10.0 - x[4];
    for gamma_min in [0.0, 1e9] {
        let ga = Ga::new(
            GaSettings {
                gamma_min,
                sigma_scale: 3.0,
                ..settings(20, 20, genes.len())
            },
            genes.clone(),
        )
        .unwrap();
        let (outputs, state) = run(&ga, 3, 1, &outward);
        let inside = |genome: &[f64]| {
            genome.len() == genes.len()
                && genome
                    .iter()
                    .zip(&genes)
                    .all(|(&v, g)| v >= g.lo && v <= g.hi && (!g.integer || v == v.round()))
        };
        for output in &outputs {
            assert!(inside(&output.record.best_genome), "{:?}", output.record);
            for (genome, _) in &output.evaluated {
                assert!(inside(genome), "{genome:?} outside the box");
            }
        }
        assert!(inside(&state.best.unwrap().genome));
        // Clamping did happen: some evaluated genome sits exactly on each pulled-to end.
        let evaluated: Vec<&Vec<f64>> = outputs
            .iter()
            .flat_map(|output| output.evaluated.iter().map(|(genome, _)| genome))
            .collect();
        for (gene, end) in [(0, -2.0), (1, 1e-3), (3, 3.0), (4, -100.0)] {
            assert!(
                evaluated.iter().any(|genome| genome[gene] == end),
                "γ_min = {gamma_min}: gene {gene} never reached {end}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Settings
// ---------------------------------------------------------------------------------------

/// `change` applied to valid settings gives `Ok` (`None`) or an error naming `field`.
fn check_settings(change: impl Fn(&mut GaSettings), field: Option<&str>) {
    let mut settings = GaSettings::paper(3);
    change(&mut settings);
    match (settings.validate(), field) {
        (Ok(()), None) => {}
        (Err(error), Some(field)) => {
            assert_eq!(error.field, field, "{settings:?}: {error}");
            assert!(!error.message.is_empty());
        }
        (outcome, expected) => {
            panic!("{settings:?}: got {outcome:?}, expected an error on {expected:?}")
        }
    }
}

#[test]
fn the_paper_settings_are_valid() {
    for genes in [1, 3, 7, 23] {
        assert_eq!(GaSettings::paper(genes).validate(), Ok(()));
    }
    let paper = GaSettings::paper(4);
    assert_eq!((paper.population, paper.generations), (150, 200));
    assert!(paper.p_c1 < paper.p_c2 && paper.p_m1 > paper.p_m2);
    assert_eq!(paper.gamma_min, 0.1);
}

#[test]
fn validation_accepts_the_ends_of_every_range() {
    check_settings(|s| (s.population, s.elite) = (2, 1), None);
    check_settings(|s| s.population = 10_000, None);
    check_settings(|s| s.generations = 1, None);
    check_settings(|s| s.generations = 10_000, None);
    check_settings(|s| s.elite = 0, None);
    check_settings(|s| s.elite = s.population - 1, None);
    check_settings(
        |s| (s.p_c1, s.p_c2, s.p_m1, s.p_m2) = (0.0, 1.0, 0.0, 1.0),
        None,
    );
    check_settings(|s| s.sigma_shrink = 0.0, None);
    check_settings(|s| s.gamma_min = 0.0, None);
    check_settings(|s| s.sigma_scale = 10.0, None);
}

#[test]
fn validation_rejects_each_bad_setting_with_its_field_name() {
    check_settings(|s| s.population = 0, Some("population"));
    check_settings(|s| s.population = 1, Some("population"));
    check_settings(|s| s.population = 10_001, Some("population"));
    check_settings(|s| s.generations = 0, Some("generations"));
    check_settings(|s| s.generations = 10_001, Some("generations"));
    check_settings(|s| s.elite = s.population, Some("elite"));
    check_settings(|s| s.elite = s.population + 5, Some("elite"));
    check_settings(|s| s.p_c1 = -0.1, Some("p_c1"));
    check_settings(|s| s.p_c2 = 1.1, Some("p_c2"));
    check_settings(|s| s.p_m1 = f64::NAN, Some("p_m1"));
    check_settings(|s| s.p_m2 = 2.0, Some("p_m2"));
    check_settings(|s| s.sigma_shrink = -1.0, Some("sigma_shrink"));
    check_settings(|s| s.gamma_min = -0.01, Some("gamma_min"));
    check_settings(|s| s.gamma_min = f64::INFINITY, Some("gamma_min"));
    check_settings(|s| s.sigma_scale = 0.0, Some("sigma_scale"));
    check_settings(|s| s.sigma_scale = 10.5, Some("sigma_scale"));
    check_settings(|s| s.sigma_scale = f64::NAN, Some("sigma_scale"));
}

#[test]
fn a_ga_needs_a_valid_box_and_valid_settings() {
    let check = |settings: GaSettings, genes: Vec<GeneBounds>, field: &str| {
        let error = Ga::new(settings, genes).expect_err(field);
        assert_eq!(error.field, field);
    };
    let good = GaSettings::paper(2);
    check(good, vec![], "genes");
    check(
        good,
        vec![GeneBounds::real(0.0, 1.0), GeneBounds::real(1.0, 0.0)],
        "genes[1]",
    );
    check(
        good,
        vec![GeneBounds::real(f64::NEG_INFINITY, 0.0)],
        "genes[0]",
    );
    check(good, vec![GeneBounds::real(0.0, f64::NAN)], "genes[0]");
    check(
        GaSettings {
            population: 1,
            ..good
        },
        vec![GeneBounds::real(0.0, 1.0)],
        "population",
    );
    assert!(Ga::new(good, vec![GeneBounds::real(2.0, 2.0)]).is_ok());
}
