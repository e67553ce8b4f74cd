//! Objectives beyond the height (issue 13): the penalised fitness, and the two-objective
//! (Pareto) GA — its fronts are mutually non-dominated, re-simulate to their stored values,
//! are the same bits with 1 or N threads and after a resume from a checkpoint, and reach
//! the API as `GET /jobs/{id}/pareto`, `/compare` by hypervolume and battery estimates.

use std::sync::Arc;
use std::time::Duration;

use axum::http::{Method, StatusCode};
use serde_json::{Value, json};

use evojump::ga::{
    Fitness, Front, GaSettings, GeneBounds, Optimiser, OptimiserSettings, ParetoSettings, Score,
    TrialState,
};
use evojump::problem::{JobRequest, JobSpec};

use crate::support::api::Api;

/// A toy two-objective problem: fitness x₀, cost x₀² + x₁ + x₂; the front is x₁ = x₂ = 0.
struct Toy;

impl Fitness for Toy {
    fn fitness_batch(&self, genomes: &[&[f64]]) -> Vec<f64> {
        self.score_batch(genomes)
            .iter()
            .map(|s| s.fitness)
            .collect()
    }

    fn score_batch(&self, genomes: &[&[f64]]) -> Vec<Score> {
        genomes
            .iter()
            .map(|g| Score {
                fitness: g[0],
                cost: g[0] * g[0] + g[1] + g[2],
                behaviour: f64::NAN,
            })
            .collect()
    }
}

fn toy_optimiser(population: u32, generations: u32) -> Optimiser {
    let settings = GaSettings {
        population,
        generations,
        ..GaSettings::paper(3)
    };
    Optimiser::new(
        OptimiserSettings::Ga(settings),
        vec![GeneBounds::real(0.0, 1.0); 3],
    )
    .expect("valid GA")
    .with_pareto(Some(ParetoSettings {
        reference: [0.0, 3.0],
    }))
    .expect("the GA takes two objectives")
}

fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 >= b.0 && a.1 <= b.1 && (a.0 > b.0 || a.1 < b.1)
}

fn assert_non_dominated(points: &[(f64, f64)]) {
    for (i, &a) in points.iter().enumerate() {
        for (j, &b) in points.iter().enumerate() {
            assert!(
                i == j || !dominates(a, b),
                "point {i} {a:?} dominates point {j} {b:?}"
            );
        }
    }
}

fn front_bits(front: &Front) -> Vec<(Vec<u64>, u64, u64, u32)> {
    front
        .points
        .iter()
        .map(|p| {
            (
                p.genome.iter().map(|x| x.to_bits()).collect(),
                p.fitness.to_bits(),
                p.cost.to_bits(),
                p.generation,
            )
        })
        .collect()
}

#[test]
fn the_pareto_ga_converges_to_a_non_dominated_front_with_a_growing_hypervolume() {
    let optimiser = toy_optimiser(40, 60);
    let mut hypervolumes = Vec::new();
    let state = optimiser.run_trial(5, 0, &Toy, |output, state| {
        let front = state
            .front
            .as_ref()
            .expect("a Pareto trial keeps its front");
        assert_eq!(output.record.front_size, Some(front.points.len() as u32));
        hypervolumes.push(output.record.hypervolume.expect("a hypervolume"));
    });
    assert!(
        hypervolumes.windows(2).all(|w| w[1] >= w[0]),
        "the hypervolume of everything seen so far never falls: {hypervolumes:?}"
    );
    let front = state.front.expect("front");
    assert!(front.points.len() >= 10, "{} points", front.points.len());
    let objectives = front.objectives();
    assert_non_dominated(&objectives);
    // Every point is its genome's evaluation, bit for bit, and near the true front.
    for point in &front.points {
        let score = Toy.score_batch(&[&point.genome])[0];
        assert_eq!(score.fitness.to_bits(), point.fitness.to_bits());
        assert_eq!(score.cost.to_bits(), point.cost.to_bits());
        assert!(
            point.genome[1] + point.genome[2] < 0.1,
            "{:?}",
            point.genome
        );
    }
    // The true front's hypervolume up to (0, 3) is ∫₀¹ (3 − x²) dx = 8/3.
    let last = *hypervolumes.last().expect("generations");
    assert!(last > 0.9 * 8.0 / 3.0 && last <= 8.0 / 3.0, "{last}");
    // The best fitness is still tracked: the front's highest point.
    let best = state.best.expect("best");
    let top = objectives.iter().map(|o| o.0).fold(f64::MIN, f64::max);
    assert_eq!(best.fitness.to_bits(), top.to_bits());
}

#[test]
fn a_pareto_trial_is_the_same_bits_sequential_parallel_and_resumed_from_a_checkpoint() {
    let optimiser = toy_optimiser(30, 24);
    let whole = optimiser.run_trial(9, 2, &Toy, |_, _| {});
    let sequential = optimiser
        .clone()
        .sequential()
        .run_trial(9, 2, &Toy, |_, _| {});
    let (a, b) = (whole.front.as_ref(), sequential.front.as_ref());
    assert_eq!(front_bits(a.unwrap()), front_bits(b.unwrap()));

    // Stop after 10 generations, go through the checkpoint's JSON, carry on.
    let mut state = optimiser.start(9, 2);
    for _ in 0..10 {
        optimiser.step(&mut state, &Toy);
    }
    let json = serde_json::to_string(&state).expect("serialise");
    assert!(
        json.contains("\"front\""),
        "the checkpoint carries the front"
    );
    let mut resumed: TrialState = serde_json::from_str(&json).expect("deserialise");
    while !optimiser.is_finished(&resumed) {
        optimiser.step(&mut resumed, &Toy);
    }
    assert_eq!(
        front_bits(resumed.front.as_ref().unwrap()),
        front_bits(whole.front.as_ref().unwrap())
    );
    assert_eq!(resumed.population, whole.population);
}

fn spec(request: Value) -> JobSpec {
    let request: JobRequest = serde_json::from_value(request).expect("a request");
    request.validate(1).expect("a valid spec")
}

#[test]
fn a_pareto_job_on_the_leg_stores_points_that_re_simulate_to_their_values() {
    let spec = spec(json!({
        "preset": "profile1", "trials": 1, "seed": 4,
        "ga": {"population": 40, "generations": 12},
        "objective": {"kind": "pareto", "objectives": ["height", "energy_elec"]},
    }));
    let optimiser = spec.optimiser().expect("optimiser");
    let state = optimiser.run_trial(spec.seed, 0, &spec.problem, |_, _| {});
    let front = state.front.expect("front");
    assert!(front.points.len() > 3, "{} points", front.points.len());
    assert_non_dominated(&front.objectives());
    for point in &front.points {
        let evaluation = spec.problem.evaluate(&point.genome).expect("simulates");
        assert_eq!(evaluation.fitness.to_bits(), point.fitness.to_bits());
        assert_eq!(evaluation.energy_elec.to_bits(), point.cost.to_bits());
        assert!(point.fitness > 0.0 && point.cost < 1728.0);
    }
    // Power as the second objective.
    let spec = self::spec(json!({
        "preset": "crouch", "trials": 1, "ga": {"population": 20, "generations": 4},
        "objective": {"kind": "pareto", "objectives": ["height", "power_peak"], "reference": [0.1, 900]},
    }));
    let state = spec
        .optimiser()
        .unwrap()
        .run_trial(1, 0, &spec.problem, |_, _| {});
    for point in &state.front.unwrap().points {
        let evaluation = spec.problem.evaluate(&point.genome).unwrap();
        assert_eq!(evaluation.power_peak.to_bits(), point.cost.to_bits());
        assert!(point.fitness > 0.1 && point.cost < 900.0);
    }
}

#[test]
fn the_penalised_fitness_is_the_height_less_the_weighted_energy() {
    let genome = [0.119, -7.5, 12.0];
    for (energy, field) in [("elec", "energy_elec"), ("mech", "energy_used")] {
        let spec = spec(json!({
            "preset": "crouch",
            "objective": {"kind": "penalised", "energy": energy, "weight": 0.002},
        }));
        let evaluation = spec.problem.evaluate(&genome).expect("simulates");
        let e = serde_json::to_value(&evaluation).unwrap()[field]
            .as_f64()
            .unwrap();
        assert!(e > 10.0, "{field} = {e}");
        let fitness = spec.problem.fitness(&genome);
        assert_eq!(
            fitness.to_bits(),
            (evaluation.fitness - 0.002 * e).to_bits()
        );
    }
    // The default objective is the paper's fitness, and stored specs stay as they were.
    let height = spec(json!({"preset": "crouch"}));
    let evaluation = height.problem.evaluate(&genome).unwrap();
    assert_eq!(
        height.problem.fitness(&genome).to_bits(),
        evaluation.fitness.to_bits()
    );
    assert!(height.to_request().objective.is_none());
}

#[test]
fn objectives_validate_name_the_field_and_store_explicitly() {
    let refused = |request: Value, field: &str| {
        let request: JobRequest = serde_json::from_value(request).expect("parses");
        let error = request.validate(1).expect_err("refused");
        assert_eq!(error.field, field, "{error}");
    };
    refused(
        json!({"preset": "crouch", "objective": {"kind": "pareto"}, "optimiser": {"kind": "de"}}),
        "objective.kind",
    );
    refused(
        json!({"preset": "crouch", "objective": {"kind": "pareto", "objectives": ["height", "joy"]}}),
        "objective.objectives[1]",
    );
    refused(
        json!({"preset": "crouch", "objective": {"kind": "pareto", "objectives": ["energy_elec", "height"]}}),
        "objective.objectives",
    );
    refused(
        json!({"preset": "crouch", "objective": {"kind": "pareto", "reference": [0, -1]}}),
        "objective.reference[1]",
    );
    refused(
        json!({"preset": "crouch", "objective": {"kind": "penalised", "weight": -1}}),
        "objective.weight",
    );
    refused(
        json!({"preset": "crouch", "objective": {"kind": "height", "weight": 1}}),
        "objective.weight",
    );
    let unknown: Result<JobRequest, _> =
        serde_json::from_value(json!({"objective": {"kind": "fastest"}}));
    assert!(unknown.is_err());
    // The stored form is explicit (the default reference written out) and re-validates to
    // the same job.
    let spec = spec(json!({"preset": "profile1", "objective": {"kind": "pareto"}}));
    let stored = serde_json::to_value(spec.to_request()).unwrap();
    assert_eq!(
        stored["objective"],
        json!({"kind": "pareto", "objectives": ["height", "energy_elec"], "reference": [0.0, 1728.0]})
    );
    let again: JobRequest = serde_json::from_value(stored).unwrap();
    assert_eq!(again.validate(99).unwrap(), spec);
}

// ---------------------------------------------------------------------------------------
// Through the API
// ---------------------------------------------------------------------------------------

fn pareto_job(seed: u64, reference: f64) -> Value {
    json!({
        "preset": "profile1", "trials": 3, "seed": seed,
        "ga": {"population": 30, "generations": 6},
        "objective": {"kind": "pareto", "reference": [0, reference]},
    })
}

#[tokio::test]
async fn the_pareto_route_gives_the_merged_front_with_simulated_points_and_batteries() {
    let api = Api::new(None).await;
    let id = api.submit(&pareto_job(3, 400.0)).await;
    let other = api.submit(&pareto_job(4, 400.0)).await;
    let height = api
        .submit(
            &json!({"preset": "crouch", "trials": 1, "ga": {"population": 10, "generations": 2}}),
        )
        .await;
    api.run_all().await;

    let view = api
        .get_json(&format!("/jobs/{id}/pareto?jumps=50&specific_energy=200"))
        .await;
    assert_eq!(view["objectives"], json!(["height", "energy_elec"]));
    assert_eq!(view["cost_unit"], "J");
    assert_eq!(view["reference"], json!([0.0, 400.0]));
    let points = view["points"].as_array().expect("points");
    assert!(points.len() > 3, "{view}");
    let objectives: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p["fitness"].as_f64().unwrap(), p["cost"].as_f64().unwrap()))
        .collect();
    assert_non_dominated(&objectives);
    assert!(
        objectives.windows(2).all(|w| w[0].1 <= w[1].1),
        "cost ascending"
    );
    let merged_hv = evojump::ga::hypervolume(&objectives, [0.0, 400.0]);
    assert_eq!(view["hypervolume"].as_f64().unwrap(), merged_hv);
    for trial in view["trials"].as_array().unwrap() {
        assert!(trial["hypervolume"].as_f64().unwrap() <= merged_hv + 1e-12);
        assert!(trial["front_size"].as_u64().unwrap() >= 1);
    }
    for point in points {
        let e = point["evaluation"]["energy_elec"].as_f64().unwrap();
        assert_eq!(point["cost"].as_f64().unwrap(), e);
        let battery = &point["battery"];
        assert_eq!(battery["jumps"], 50);
        assert_eq!(battery["energy_elec_wh"].as_f64().unwrap(), e / 3600.0);
        assert_eq!(
            battery["mass_kg"].as_f64().unwrap(),
            50.0 * (e / 3600.0) / 200.0
        );
        assert!(point["genome"].as_array().unwrap()[0]["unit"].is_string());
        // The model genome re-simulates to the stored point (the jump view's request).
        let (status, simulated) = api
            .call(
                Method::POST,
                "/simulate",
                Some(json!({"genome": point["model_genome"]})),
            )
            .await;
        assert_eq!(status, StatusCode::OK, "{simulated}");
        assert_eq!(simulated["evaluation"]["energy_elec"].as_f64().unwrap(), e);
        assert_eq!(
            simulated["evaluation"]["fitness"].as_f64().unwrap(),
            point["fitness"].as_f64().unwrap()
        );
    }
    // The best carries its battery, with the defaults and with parameters.
    let best = api.get_json(&format!("/jobs/{id}/best")).await;
    assert_eq!(best["best"]["battery"]["jumps"], 100);
    assert_eq!(best["best"]["battery"]["specific_energy_wh_per_kg"], 150.0);
    let best = api.get_json(&format!("/jobs/{id}/best?jumps=7")).await;
    assert_eq!(best["best"]["battery"]["jumps"], 7);
    for bad in [
        "jumps=0",
        "jumps=x",
        "specific_energy=0",
        "specific_energy=0.5",
        "specific_energy=1e9",
    ] {
        let (status, body) = api
            .call(Method::GET, &format!("/jobs/{id}/pareto?{bad}"), None)
            .await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {body}");
    }
    // A height job has no front.
    let (status, body) = api
        .call(Method::GET, &format!("/jobs/{height}/pareto"), None)
        .await;
    assert_eq!(status, StatusCode::CONFLICT, "{body}");

    // Two Pareto jobs of one reference compare by their trials' hypervolumes.
    let compare = api.get_json(&format!("/compare?jobs={id},{other}")).await;
    assert_eq!(compare["metric"], "hypervolume");
    let trial_hvs: Vec<f64> = view["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["hypervolume"].as_f64().unwrap())
        .collect();
    let compared: Vec<f64> = compare["jobs"][0]["trial_bests"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(compared, trial_hvs);
    assert!(compare["pairs"][0]["mann_whitney"].is_object(), "{compare}");
    // Pareto jobs of different references do not compare.
    let far = api.submit(&pareto_job(5, 800.0)).await;
    let (status, _) = api
        .call(Method::GET, &format!("/compare?jobs={id},{far}"), None)
        .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
}

/// A worker that stops mid-trial (its lease lapses, as after kill -9) and another that
/// resumes from the checkpoint give the same front, bit for bit, as an uninterrupted job.
#[tokio::test]
async fn an_interrupted_pareto_job_resumes_to_the_same_front() {
    let api = Api::new(None).await;
    let request = json!({
        "preset": "profile1", "trials": 1, "seed": 8,
        "ga": {"population": 30, "generations": 8},
        "objective": {"kind": "pareto"},
    });
    let whole = api.submit(&request.clone()).await;
    api.run_all().await;
    let interrupted = api.submit(&request).await;
    let lease = Duration::from_millis(300);
    let claim = api
        .store
        .claim_trial("doomed", lease)
        .await
        .unwrap()
        .expect("a trial");
    let job = api.store.job(interrupted).await.unwrap().unwrap();
    let spec: JobRequest = serde_json::from_str(&job.spec_json).unwrap();
    let spec = Arc::new(spec.validate(0).unwrap());
    let optimiser = Arc::new(spec.optimiser().unwrap());
    let mut state = optimiser.start(spec.seed, 0);
    for _ in 0..3 {
        let (next, outcome) = evojump::worker::run_one_generation(
            &api.store, &claim, &spec, &optimiser, state, lease,
        )
        .await
        .expect("a generation");
        assert_eq!(outcome, evojump::store::WriteOutcome::Written);
        state = next;
    }
    drop(state); // the worker dies here
    tokio::time::sleep(Duration::from_millis(400)).await;
    api.run_all().await;
    let a = api.get_json(&format!("/jobs/{whole}/pareto")).await;
    let b = api.get_json(&format!("/jobs/{interrupted}/pareto")).await;
    assert_eq!(a["points"], b["points"]);
    assert_eq!(a["hypervolume"], b["hypervolume"]);
    assert_eq!(a["trials"], b["trials"]);
}

/// `regeneration: true` on the robot counts braking power back: the electrical energy falls
/// (the crouch brakes its knee at the end of stance), and nothing else of the jump moves.
#[test]
fn regeneration_returns_braking_power_and_changes_nothing_else() {
    let simulate = |robot: Value| -> Value {
        let spec = spec(json!({"preset": "crouch", "robot": robot}));
        serde_json::to_value(spec.problem.evaluate(&[0.119, -7.5, 12.0]).unwrap()).unwrap()
    };
    let plain = simulate(json!({}));
    let regen = simulate(json!({"regeneration": true}));
    let (a, b) = (
        plain["energy_elec"].as_f64().unwrap(),
        regen["energy_elec"].as_f64().unwrap(),
    );
    assert!(b < a, "with regeneration {b} J, without {a} J");
    for field in [
        "height",
        "fitness",
        "energy_used",
        "energy_copper",
        "power_peak",
    ] {
        assert_eq!(plain[field], regen[field], "{field}");
    }
    // Stored specs say it only when on.
    let spec = spec(json!({"preset": "crouch", "robot": {"regeneration": true}}));
    let stored = serde_json::to_value(spec.to_request()).unwrap();
    assert_eq!(stored["robot"]["regeneration"], true);
    let plain = self::spec(json!({"preset": "crouch"}));
    assert!(
        serde_json::to_value(plain.to_request()).unwrap()["robot"]
            .get("regeneration")
            .is_none()
    );
}
