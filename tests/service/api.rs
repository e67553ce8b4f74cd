//! HTTP API tests: every endpoint and every error case of design §6–8, through the real
//! router (`tower::ServiceExt::oneshot`) over a fresh SQLite database per test. Jobs are
//! finished by driving a worker by hand, so each test is deterministic and quick.

use std::time::Duration;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode, header};
use serde_json::{Value, json};
use tower::ServiceExt;

use evojump::store::NewJob;

use crate::support::api::{Api, Reply, send_to};

/// A small crouch job: 3 trials × 5 generations × 10 individuals.
fn small_job(seed: u64) -> Value {
    json!({
        "preset": "crouch",
        "name": format!("small {seed}"),
        "ga": {"population": 10, "generations": 5},
        "trials": 3,
        "seed": seed,
    })
}

/// The crouch genome of Table III and the height the model gives it, m.
const CROUCH_GENOME: &str = r#"{"genome":{"y_b0":0.119,"i_h":[-7.5],"i_k":[12.0]}}"#;
const CROUCH_HEIGHT_M: f64 = 0.6711;

fn number(value: &Value, what: &str) -> f64 {
    value
        .as_f64()
        .unwrap_or_else(|| panic!("{what} is not a number: {value}"))
}

// ---------------------------------------------------------------------------------------
// Endpoints
// ---------------------------------------------------------------------------------------

#[tokio::test]
async fn submitting_a_job_answers_201_with_location_links_and_the_explicit_spec() {
    let api = Api::new(None).await;
    let reply = api.post("/jobs", &small_job(7).to_string()).await;
    assert_eq!(reply.status, StatusCode::CREATED, "{}", reply.text());
    let job = reply.json();
    let id = job["id"].as_i64().expect("id");
    assert_eq!(reply.header(header::LOCATION), format!("/jobs/{id}"));
    assert_eq!(job["status"], "queued");
    assert_eq!(job["name"], "small 7");
    assert_eq!(job["preset"], "crouch");
    assert_eq!(job["seed"], 7);
    assert_eq!(
        (&job["trials"], &job["generations"], &job["population"]),
        (&json!(3), &json!(5), &json!(10))
    );
    assert_eq!(job["links"]["self"], format!("/jobs/{id}"));
    assert_eq!(job["links"]["best"], format!("/jobs/{id}/best"));
    assert_eq!(job["links"]["trials"], format!("/jobs/{id}/trials"));
    assert_eq!(
        job["links"]["generations_csv"],
        format!("/jobs/{id}/generations.csv")
    );
    assert_eq!(job["links"]["cancel"], format!("/jobs/{id}/cancel"));
    // The stored spec is fully explicit: every gene, every GA setting, the seed.
    let spec = &job["spec"];
    assert_eq!(spec["seed"], 7);
    assert_eq!(spec["trials"], 3);
    assert_eq!(spec["ga"]["population"], 10);
    assert!(spec["ga"]["elite"].is_u64(), "{spec}");
    let genes = spec["problem"]["genes"].as_object().expect("genes");
    for gene in ["y_b0", "i_h0", "i_k0"] {
        assert!(genes.contains_key(gene), "{gene} missing from {spec}");
    }
    // Resubmitting the explicit spec gives the same job.
    let again = api.post("/jobs", &spec.to_string()).await;
    assert_eq!(again.status, StatusCode::CREATED, "{}", again.text());
    assert_eq!(again.json()["spec"], *spec);
}

#[tokio::test]
async fn listing_jobs_filters_by_status_and_pages_newest_first_with_a_total() {
    let api = Api::new(None).await;
    let mut ids = Vec::new();
    for seed in 1..=3 {
        ids.push(api.submit(&small_job(seed)).await);
    }
    let cancelled = ids[0];
    let reply = api.post(&format!("/jobs/{cancelled}/cancel"), "").await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.text());

    let page_ids = |page: &Value| -> Vec<i64> {
        page["jobs"]
            .as_array()
            .expect("jobs")
            .iter()
            .map(|j| j["id"].as_i64().expect("id"))
            .collect()
    };
    let check = |page: Value, total: u64, expected: Vec<i64>| {
        assert_eq!(page["total"], total, "{page}");
        assert_eq!(page_ids(&page), expected, "{page}");
    };
    check(api.get_json("/jobs").await, 3, vec![ids[2], ids[1], ids[0]]);
    check(
        api.get_json("/jobs?status=queued").await,
        2,
        vec![ids[2], ids[1]],
    );
    check(
        api.get_json("/jobs?status=cancelled").await,
        1,
        vec![ids[0]],
    );
    check(api.get_json("/jobs?status=done").await, 0, vec![]);
    check(api.get_json("/jobs?limit=2").await, 3, vec![ids[2], ids[1]]);
    check(
        api.get_json("/jobs?limit=2&offset=2").await,
        3,
        vec![ids[0]],
    );
    check(api.get_json("/jobs?offset=5").await, 3, vec![]);
    check(
        api.get_json("/jobs?status=queued&limit=1&offset=1").await,
        2,
        vec![ids[1]],
    );
    let page = api.get_json("/jobs?limit=2&offset=1").await;
    assert_eq!((&page["limit"], &page["offset"]), (&json!(2), &json!(1)));
}

#[tokio::test]
async fn a_job_reports_its_progress_before_during_and_after_its_trials_run() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(11)).await;
    let uri = format!("/jobs/{id}");

    let job = api.get_json(&uri).await;
    let progress = &job["progress"];
    assert_eq!(job["status"], "queued");
    assert_eq!(progress["trials_pending"], 3, "{progress}");
    assert_eq!(progress["trials_done"], 0, "{progress}");
    assert_eq!(progress["generations_done"], 0, "{progress}");
    assert_eq!(progress["generations_total"], 15, "{progress}");
    assert_eq!(progress["fraction"], 0.0, "{progress}");
    assert!(job["best_fitness"].is_null(), "{job}");
    assert!(job["started_at"].is_null(), "{job}");

    api.run_trials(1).await;
    let job = api.get_json(&uri).await;
    let progress = &job["progress"];
    assert_eq!(job["status"], "running");
    assert_eq!(progress["trials_done"], 1, "{progress}");
    assert_eq!(progress["trials_pending"], 2, "{progress}");
    assert_eq!(progress["generations_done"], 5, "{progress}");
    assert!(number(&progress["evaluations"], "evaluations") > 0.0);
    assert!(number(&progress["eta_s"], "eta_s") >= 0.0, "{progress}");
    assert!(job["best_fitness"].is_f64(), "{job}");
    assert!(job["started_at"].is_string(), "{job}");
    // The best so far is there while the job runs.
    let best = api.get_json(&format!("/jobs/{id}/best")).await;
    assert_eq!(best["status"], "running");
    assert_eq!(best["best"]["trial"], 0, "{best}");
    assert_eq!(best["best"]["fitness"], job["best_fitness"]);
    // Its jump mode, next to the evaluation and in it (docs/model.md §11).
    let mode = &best["best"]["mode"];
    assert!(
        ["crouch", "countermovement", "catapult", "none"].contains(&mode.as_str().unwrap_or("")),
        "{best}"
    );
    assert_eq!(&best["best"]["evaluation"]["mode"], mode, "{best}");

    api.run_all().await;
    let job = api.get_json(&uri).await;
    let progress = &job["progress"];
    assert_eq!(job["status"], "done");
    assert_eq!(progress["trials_done"], 3, "{progress}");
    assert_eq!(progress["trials_pending"], 0, "{progress}");
    assert_eq!(progress["trials_running"], 0, "{progress}");
    assert_eq!(progress["generations_done"], 15, "{progress}");
    assert_eq!(progress["fraction"], 1.0, "{progress}");
    assert!(progress["eta_s"].is_null(), "{progress}");
    assert!(number(&progress["evaluations_per_s"], "evaluations_per_s") > 0.0);
    assert!(job["finished_at"].is_string(), "{job}");
}

#[tokio::test]
async fn best_is_null_before_any_generation_and_decoded_with_units_after_running() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(12)).await;
    let uri = format!("/jobs/{id}/best");
    let before = api.get_json(&uri).await;
    assert_eq!(before["job_id"], id);
    assert_eq!(before["status"], "queued");
    assert!(before["best"].is_null(), "{before}");

    api.run_all().await;
    let view = api.get_json(&uri).await;
    assert_eq!(view["status"], "done");
    let best = &view["best"];
    let trial = best["trial"].as_u64().expect("trial");
    assert!(trial < 3, "{best}");
    assert!(
        best["generation"].as_u64().expect("generation") < 5,
        "{best}"
    );
    let fitness = number(&best["fitness"], "fitness");
    let height = number(&best["height"], "height");
    assert!(fitness > 0.0 && height > 0.0, "{best}");
    assert_eq!(best["evaluation"]["height"], best["height"]);
    assert_eq!(best["evaluation"]["fitness"], best["fitness"]);
    let penalties = best["evaluation"]["penalties"]
        .as_object()
        .expect("penalties");
    for factor in ["slip", "knee_stop", "thigh_max"] {
        let value = number(&penalties[factor], factor);
        assert!((0.0..=1.0).contains(&value), "{factor} = {value}");
    }
    // Every gene with its unit; the free ones with their range, the value inside it.
    let genome = best["genome"].as_array().expect("genome");
    let gene = |name: &str| {
        genome
            .iter()
            .find(|g| g["name"] == name)
            .unwrap_or_else(|| panic!("{name} missing from {genome:?}"))
    };
    let unit = |name: &str| gene(name)["unit"].as_str().expect("unit").to_string();
    assert_eq!(unit("y_b0"), "m");
    assert_eq!(unit("i_h0"), "A");
    assert_eq!(unit("i_k0"), "A");
    for name in ["y_b0", "i_h0", "i_k0"] {
        let range = gene(name)["range"]
            .as_array()
            .expect("free gene has a range");
        let value = number(&gene(name)["value"], name);
        let (lo, hi) = (number(&range[0], "lo"), number(&range[1], "hi"));
        assert!(
            lo <= value && value <= hi,
            "{name} = {value} outside [{lo}, {hi}]"
        );
    }
    assert!(
        genome.iter().any(|g| g["range"].is_null()),
        "fixed genes have a null range: {genome:?}"
    );
    // The model genome is the form POST /simulate takes, and it jumps as reported.
    assert_eq!(best["model_genome"]["y_b0"], gene("y_b0")["value"]);
    let body = json!({"genome": best["model_genome"]}).to_string();
    let simulated = api.post("/simulate", &body).await;
    assert_eq!(simulated.status, StatusCode::OK, "{}", simulated.text());
    assert_eq!(simulated.json()["evaluation"]["height"], best["height"]);
    // It is the best over the trials.
    let job = api.get_json(&format!("/jobs/{id}")).await;
    assert_eq!(job["best_fitness"], best["fitness"]);
}

#[tokio::test]
async fn trials_list_every_trial_and_a_trial_lists_its_generations_in_order() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(13)).await;
    let listing = api.get_json(&format!("/jobs/{id}/trials")).await;
    assert_eq!(listing["genes"], json!(["y_b0", "i_h0", "i_k0"]));
    assert!(listing["gamma_min"].is_f64(), "{listing}");
    let trials = listing["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), 3);
    for (index, trial) in trials.iter().enumerate() {
        assert_eq!(trial["trial"], index);
        assert_eq!(trial["status"], "pending");
        assert_eq!(trial["generations_done"], 0);
    }
    let empty = api.get_json(&format!("/jobs/{id}/trials/1")).await;
    assert_eq!(empty["generations"], json!([]));
    assert!(empty["best"].is_null(), "{empty}");

    api.run_all().await;
    let listing = api.get_json(&format!("/jobs/{id}/trials")).await;
    for trial in listing["trials"].as_array().expect("trials") {
        assert_eq!(trial["status"], "done", "{trial}");
        assert_eq!(trial["generations_done"], 5, "{trial}");
        assert_eq!(trial["attempts"], 1, "{trial}");
        assert!(trial["best_fitness"].is_f64(), "{trial}");
    }
    let detail = api.get_json(&format!("/jobs/{id}/trials/1")).await;
    assert_eq!(detail["trial"]["trial"], 1);
    assert_eq!(detail["best"]["trial"], 1);
    let generations = detail["generations"].as_array().expect("generations");
    let ks: Vec<u64> = generations
        .iter()
        .map(|g| g["generation"].as_u64().expect("k"))
        .collect();
    assert_eq!(ks.len(), 5, "{ks:?}");
    assert!(ks.windows(2).all(|w| w[1] == w[0] + 1), "{ks:?}");
    for row in generations {
        let (best, mean, worst) = (
            number(&row["best_fitness"], "best"),
            number(&row["mean_fitness"], "mean"),
            number(&row["worst_fitness"], "worst"),
        );
        assert!(worst <= mean && mean <= best, "{row}");
        assert!(["explore", "exploit"].contains(&row["mode"].as_str().expect("mode")));
        assert_eq!(row["best_genome"].as_array().expect("genome").len(), 3);
    }
    // The best fitness of a trial never falls (elitism).
    let bests: Vec<f64> = generations
        .iter()
        .map(|g| number(&g["best_fitness"], "best"))
        .collect();
    assert!(bests.windows(2).all(|w| w[1] >= w[0]), "{bests:?}");
}

#[tokio::test]
async fn after_k_returns_only_the_generations_newer_than_k() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(14)).await;
    api.run_all().await;
    let all = api.get_json(&format!("/jobs/{id}/trials/0")).await["generations"].clone();
    let all = all.as_array().expect("generations");
    let check = |after: u64, page: Value| {
        let expected: Vec<&Value> = all
            .iter()
            .filter(|g| g["generation"].as_u64().expect("k") > after)
            .collect();
        let got: Vec<&Value> = page["generations"]
            .as_array()
            .expect("rows")
            .iter()
            .collect();
        assert_eq!(got, expected, "after={after}");
    };
    let first = all[0]["generation"].as_u64().expect("k");
    for after in [first, first + 2, first + 4, first + 10] {
        check(
            after,
            api.get_json(&format!("/jobs/{id}/trials/0?after={after}"))
                .await,
        );
    }
    let latest = all.last().expect("rows")["generation"].as_u64().expect("k");
    let none = api
        .get_json(&format!("/jobs/{id}/trials/0?after={latest}"))
        .await;
    assert_eq!(none["generations"], json!([]));
}

#[tokio::test]
async fn trajectories_have_the_named_columns_and_data_arrays_of_equal_length() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(15)).await;
    api.run_all().await;
    let best = api.get_json(&format!("/jobs/{id}/best")).await["best"].clone();
    let check = |view: Value, trial: u64| {
        assert_eq!(view["job_id"], id);
        assert_eq!(view["best"]["trial"], trial);
        let trajectory = &view["trajectory"];
        let columns = trajectory["columns"].as_array().expect("columns");
        assert_eq!(columns.first(), Some(&json!("t")));
        for name in ["y", "f_x", "f_y", "i_h", "i_k"] {
            assert!(
                columns.contains(&json!(name)),
                "{name} missing: {columns:?}"
            );
        }
        let data = trajectory["data"].as_array().expect("data");
        assert_eq!(data.len(), columns.len());
        let length = data[0].as_array().expect("column").len();
        assert!(length > 10, "only {length} samples");
        assert!(
            data.iter()
                .all(|c| c.as_array().expect("column").len() == length)
        );
        let t: Vec<f64> = data[0]
            .as_array()
            .expect("t")
            .iter()
            .map(|v| number(v, "t"))
            .collect();
        assert!(t.windows(2).all(|w| w[1] > w[0]), "time increases");
        for key in ["mu", "l_t", "l_s", "psi_min"] {
            assert!(trajectory[key].is_f64(), "trajectory.{key}: {trajectory}");
        }
    };
    let best_trial = best["trial"].as_u64().expect("trial");
    check(
        api.get_json(&format!("/jobs/{id}/best/trajectory")).await,
        best_trial,
    );
    for trial in 0..3 {
        check(
            api.get_json(&format!("/jobs/{id}/trials/{trial}/trajectory"))
                .await,
            trial,
        );
    }
    // A coarser stride gives fewer samples of the same jump.
    let fine = api
        .get_json(&format!("/jobs/{id}/best/trajectory?stride=2"))
        .await;
    let coarse = api
        .get_json(&format!("/jobs/{id}/best/trajectory?stride=100"))
        .await;
    let samples = |v: &Value| v["trajectory"]["data"][0].as_array().expect("t").len();
    assert!(samples(&fine) > samples(&coarse));
    assert_eq!(fine["trajectory"]["stride"], 2);
}

#[tokio::test]
async fn generations_csv_has_a_header_and_one_row_per_trial_and_generation() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(16)).await;
    let empty = api.get(&format!("/jobs/{id}/generations.csv")).await;
    assert_eq!(empty.status, StatusCode::OK);
    assert_eq!(empty.text().lines().count(), 1, "only the header");

    api.run_all().await;
    let reply = api.get(&format!("/jobs/{id}/generations.csv")).await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.text());
    assert!(
        reply.header(header::CONTENT_TYPE).starts_with("text/csv"),
        "{:?}",
        reply.headers
    );
    let text = reply.text();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(&header[..3], ["trial", "generation", "best_fitness"]);
    assert_eq!(
        &header[header.len() - 3..],
        ["best_y_b0", "best_i_h0", "best_i_k0"]
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3 * 5, "{text}");
    assert!(rows.iter().all(|r| r.len() == header.len()), "{text}");
    let mut keys: Vec<(u32, u32)> = rows
        .iter()
        .map(|r| (r[0].parse().expect("trial"), r[1].parse().expect("k")))
        .collect();
    let in_order = keys.clone();
    keys.sort();
    keys.dedup();
    assert_eq!(
        keys, in_order,
        "sorted by trial and generation, no duplicates"
    );
    for row in &rows {
        let fitness: f64 = row[2].parse().expect("best_fitness");
        assert!(fitness.is_finite());
    }
}

#[tokio::test]
async fn cancelling_answers_200_then_the_job_is_cancelled_and_a_second_cancel_is_409() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(17)).await;
    let reply = api.post(&format!("/jobs/{id}/cancel"), "").await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.text());
    assert_eq!(reply.json()["status"], "cancelled");
    let job = api.get_json(&format!("/jobs/{id}")).await;
    assert_eq!(job["status"], "cancelled");
    assert_eq!(job["progress"]["trials_cancelled"], 3, "{job}");
    // Nothing is left to claim.
    assert!(
        api.store
            .claim_trial("nobody", Duration::from_secs(5))
            .await
            .expect("claim")
            .is_none()
    );
    let again = api.post(&format!("/jobs/{id}/cancel"), "").await;
    assert_eq!(again.status, StatusCode::CONFLICT, "{}", again.text());
    let error = &again.json()["error"];
    assert_eq!(error["code"], "conflict");
    assert!(
        error["message"]
            .as_str()
            .expect("message")
            .contains("cancelled"),
        "{error}"
    );
}

#[tokio::test]
async fn cancelling_a_finished_job_is_409_and_changes_nothing() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(18)).await;
    api.run_all().await;
    let before = api.get_json(&format!("/jobs/{id}")).await;
    assert_eq!(before["status"], "done");
    let reply = api.post(&format!("/jobs/{id}/cancel"), "").await;
    assert_eq!(reply.status, StatusCode::CONFLICT, "{}", reply.text());
    let error = &reply.json()["error"];
    assert_eq!(error["code"], "conflict");
    assert!(
        error["message"].as_str().expect("message").contains("done"),
        "{error}"
    );
    assert_eq!(api.get_json(&format!("/jobs/{id}")).await, before);
}

#[tokio::test]
async fn compare_reports_per_job_statistics_convergence_and_one_mann_whitney_pair() {
    let api = Api::new(None).await;
    let a = api.submit(&small_job(21)).await;
    let b = api.submit(&small_job(22)).await;
    api.run_all().await;
    let view = api.get_json(&format!("/compare?jobs={a},{b}")).await;
    let jobs = view["jobs"].as_array().expect("jobs");
    assert_eq!(jobs.len(), 2);
    for (job, id) in jobs.iter().zip([a, b]) {
        assert_eq!(job["id"], id);
        assert_eq!(job["status"], "done");
        let bests = job["trial_bests"].as_array().expect("trial_bests");
        assert_eq!(bests.len(), 3);
        let stats = &job["stats"];
        assert_eq!(stats["count"], 3);
        for field in ["median", "mean", "sd", "min", "max", "q1", "q3"] {
            assert!(stats[field].is_f64(), "stats.{field}: {stats}");
        }
        assert_eq!(job["best"], stats["max"]);
        let convergence = job["convergence"].as_array().expect("convergence");
        assert_eq!(convergence.len(), 5, "{convergence:?}");
        for point in convergence {
            assert_eq!(point["trials"], 3);
            let (q1, median, q3) = (
                number(&point["q1"], "q1"),
                number(&point["median"], "median"),
                number(&point["q3"], "q3"),
            );
            assert!(q1 <= median && median <= q3, "{point}");
        }
    }
    let pairs = view["pairs"].as_array().expect("pairs");
    assert_eq!(pairs.len(), 1);
    assert_eq!((&pairs[0]["a"], &pairs[0]["b"]), (&json!(a), &json!(b)));
    let test = &pairs[0]["mann_whitney"];
    let p = number(&test["p_value"], "p_value");
    assert!((0.0..=1.0).contains(&p), "{test}");
    let u = number(&test["u"], "u");
    assert!((0.0..=9.0).contains(&u), "{test}");

    // A repeated id is compared once; one job gives no pairs.
    let single = api.get_json(&format!("/compare?jobs={a},{a}")).await;
    assert_eq!(single["jobs"].as_array().expect("jobs").len(), 1);
    assert_eq!(single["pairs"], json!([]));
}

#[tokio::test]
async fn simulating_the_crouch_genome_jumps_to_0_6711_m_and_can_return_its_trajectory() {
    let api = Api::new(None).await;
    let reply = api.post("/simulate", CROUCH_GENOME).await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.text());
    let body = reply.json();
    let height = number(&body["evaluation"]["height"], "height");
    assert!(
        (height - CROUCH_HEIGHT_M).abs() < 0.0005,
        "height {height} m, expected {CROUCH_HEIGHT_M} m"
    );
    assert_eq!(body["evaluation"]["end_reason"], "liftoff");
    assert!(body["trajectory"].is_null(), "{body}");

    let request =
        r#"{"genome":{"y_b0":0.119,"i_h":[-7.5],"i_k":[12.0]},"trajectory":true,"stride":5}"#;
    let reply = api.post("/simulate", request).await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.text());
    let body = reply.json();
    assert_eq!(body["evaluation"]["height"], height);
    let trajectory = &body["trajectory"];
    assert_eq!(trajectory["stride"], 5);
    let columns = trajectory["columns"].as_array().expect("columns");
    let data = trajectory["data"].as_array().expect("data");
    assert_eq!(data.len(), columns.len());
    let length = data[0].as_array().expect("t").len();
    assert!(length > 10);
    assert!(
        data.iter()
            .all(|c| c.as_array().expect("column").len() == length)
    );
}

#[tokio::test]
async fn healthz_answers_ok_and_metrics_count_jobs_by_status() {
    let api = Api::new(None).await;
    let health = api.get_json("/healthz").await;
    assert_eq!(health["status"], "ok");
    assert_eq!(health["version"], env!("CARGO_PKG_VERSION"));

    api.submit(&small_job(31)).await;
    api.submit(&small_job(32)).await;
    let reply = api.get("/metrics").await;
    assert_eq!(reply.status, StatusCode::OK);
    assert!(
        reply.header(header::CONTENT_TYPE).starts_with("text/plain"),
        "{:?}",
        reply.headers
    );
    let text = reply.text();
    let lines: Vec<&str> = text.lines().collect();
    for expected in [
        "# TYPE evojump_jobs gauge",
        r#"evojump_jobs{status="queued"} 2"#,
        r#"evojump_jobs{status="done"} 0"#,
        r#"evojump_trials{status="pending"} 6"#,
        "evojump_generation_rows 0",
    ] {
        assert!(lines.contains(&expected), "no line {expected:?} in\n{text}");
    }
    // Every sample line is `name{labels} value` with a numeric value.
    for line in lines.iter().filter(|l| !l.starts_with('#')) {
        let (_, value) = line.rsplit_once(' ').expect("name value");
        assert!(value.parse::<f64>().is_ok(), "{line}");
    }
}

#[tokio::test]
async fn served_openapi_equals_the_checked_in_file_byte_for_byte() {
    let api = Api::new(Some("a-token-of-sixteen-bytes-or-more")).await;
    let reply = api.get("/openapi.json").await;
    assert_eq!(reply.status, StatusCode::OK);
    assert!(
        reply
            .header(header::CONTENT_TYPE)
            .starts_with("application/json")
    );
    let served = reply.text();
    let checked_in = include_str!("../../openapi/openapi.json");
    if served != checked_in {
        let first_difference = served
            .lines()
            .zip(checked_in.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .map_or_else(
                || {
                    format!(
                        "lengths differ: served {} lines, file {} lines",
                        served.lines().count(),
                        checked_in.lines().count()
                    )
                },
                |(n, (a, b))| format!("line {}: served {a:?}, file {b:?}", n + 1),
            );
        panic!(
            "openapi/openapi.json is out of date ({first_difference}); \
             run `cargo run -- openapi > openapi/openapi.json`"
        );
    }
    let document: Value = serde_json::from_str(&served).expect("OpenAPI is JSON");
    assert!(document["paths"]["/jobs"].is_object());
    assert_eq!(
        document["paths"]["/jobs"]["post"]["security"],
        json!([{"bearer": []}])
    );
}

/// A server without a write token serves a document in which no operation requires the
/// bearer scheme or answers 401 (what it enforces); everything else is the same.
#[tokio::test]
async fn a_token_less_server_documents_writes_without_auth() {
    let served = Api::new(None).await.get("/openapi.json").await.text();
    let document: Value = serde_json::from_str(&served).expect("OpenAPI is JSON");
    let mut full: Value =
        serde_json::from_str(include_str!("../../openapi/openapi.json")).expect("OpenAPI is JSON");
    let mut writes = 0;
    for item in full["paths"].as_object_mut().expect("paths").values_mut() {
        for operation in item.as_object_mut().expect("a path item").values_mut() {
            let operation = operation.as_object_mut().expect("an operation");
            writes += usize::from(operation.remove("security").is_some());
            operation["responses"]
                .as_object_mut()
                .expect("responses")
                .remove("401");
        }
    }
    assert_eq!(
        writes, 3,
        "POST /jobs, /jobs/{{id}}/cancel and /simulate need the token"
    );
    let note = "\n\nThis server has no write token: writes need no Authorization header.";
    let description = full["info"]["description"].as_str().expect("a description");
    full["info"]["description"] = json!(format!("{description}{note}"));
    assert_eq!(document, full);
}

// ---------------------------------------------------------------------------------------
// Errors (design §8): status, code, the field named, nothing written
// ---------------------------------------------------------------------------------------

/// One rejected request.
struct Rejected<'a> {
    method: Method,
    uri: &'a str,
    body: String,
    status: StatusCode,
    code: &'a str,
    /// `error.field`, which `error.message` must also name.
    field: Option<&'a str>,
}

fn post<'a>(
    uri: &'a str,
    body: &str,
    status: u16,
    code: &'a str,
    field: Option<&'a str>,
) -> Rejected<'a> {
    Rejected {
        method: Method::POST,
        uri,
        body: body.to_string(),
        status: StatusCode::from_u16(status).expect("status"),
        code,
        field,
    }
}

fn get<'a>(uri: &'a str, status: u16, code: &'a str, field: Option<&'a str>) -> Rejected<'a> {
    Rejected {
        method: Method::GET,
        uri,
        body: String::new(),
        status: StatusCode::from_u16(status).expect("status"),
        code,
        field,
    }
}

/// Send every case and check the error shape, and that the job count did not change. Every
/// case runs; the failures are reported together.
async fn check(api: &Api, cases: Vec<Rejected<'_>>) {
    let total = api.job_total().await;
    let mut failures = Vec::new();
    for case in cases {
        let what = format!("{} {} {:.120}", case.method, case.uri, case.body);
        let reply = api.send(case.method, case.uri, case.body, None).await;
        let text = String::from_utf8_lossy(&reply.bytes).into_owned();
        if let Err(problem) = rejection_problem(&reply, case.status, case.code, case.field) {
            failures.push(format!(
                "{what}\n    {problem}\n    got {} {text:.300}",
                reply.status
            ));
        }
        if api.job_total().await != total {
            failures.push(format!("{what}\n    wrote a job"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} case(s) failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// What is wrong with `reply` as the expected rejection, if anything.
fn rejection_problem(
    reply: &Reply,
    status: StatusCode,
    code: &str,
    field: Option<&str>,
) -> Result<(), String> {
    if reply.status != status {
        return Err(format!("expected status {status}"));
    }
    let body: Value = serde_json::from_slice(&reply.bytes).map_err(|e| format!("not JSON: {e}"))?;
    let error = body["error"].as_object().ok_or("no error object")?;
    if error.get("code") != Some(&json!(code)) {
        return Err(format!("expected code {code}"));
    }
    let message = error
        .get("message")
        .and_then(Value::as_str)
        .filter(|m| !m.is_empty())
        .ok_or("no message")?;
    match field {
        Some(field) => {
            if error.get("field") != Some(&json!(field)) {
                return Err(format!("expected field {field:?}"));
            }
            if !message.contains(field) {
                return Err(format!("the message does not name {field}"));
            }
        }
        None => {
            if !error.get("field").is_some_and(Value::is_null) {
                return Err("expected field null".to_string());
            }
        }
    }
    Ok(())
}

#[tokio::test]
async fn every_bad_job_submission_names_the_field_and_writes_nothing() {
    let api = Api::new(None).await;
    let oversized = format!(r#"{{"name": "{}"}}"#, "x".repeat(1024 * 1024 + 1));
    check(
        &api,
        vec![
            // Not JSON.
            post("/jobs", r#"{"preset": "crouch""#, 400, "invalid_json", None),
            post("/jobs", "preset=crouch", 400, "invalid_json", None),
            post(
                "/jobs",
                r#"{"preset": "crouch"} {}"#,
                400,
                "invalid_json",
                None,
            ),
            // Unknown fields, top level and nested.
            post(
                "/jobs",
                r#"{"preset": "crouch", "bogus": 1}"#,
                422,
                "invalid_request",
                Some("bogus"),
            ),
            post(
                "/jobs",
                r#"{"ga": {"popsize": 3}}"#,
                422,
                "invalid_request",
                Some("ga.popsize"),
            ),
            post(
                "/jobs",
                r#"{"problem": {"genes": {"y_b0": {"span": [0.1, 0.2]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.y_b0"),
            ),
            post(
                "/jobs",
                r#"{"problem": {"genes": {"zz": {"fixed": 1}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.zz"),
            ),
            // Wrong types.
            post(
                "/jobs",
                r#"{"trials": "three"}"#,
                422,
                "invalid_request",
                Some("trials"),
            ),
            post(
                "/jobs",
                r#"{"ga": {"population": -5}}"#,
                422,
                "invalid_request",
                Some("ga.population"),
            ),
            // Empty or inverted ranges.
            post(
                "/jobs",
                r#"{"problem": {"genes": {"y_b0": {"range": [0.2, 0.1]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.y_b0"),
            ),
            post(
                "/jobs",
                r#"{"problem": {"genes": {"y_b0": {"range": [0.1, 0.1]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.y_b0"),
            ),
            // Ranges outside the physical limits.
            post(
                "/jobs",
                r#"{"preset": "crouch", "problem": {"genes": {"i_h": {"range": [-8.0, 2.0]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.i_h"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "problem": {"genes": {"i_h0": {"fixed": 7.6}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.i_h0"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "problem": {"genes": {"y_b0": {"range": [0.1, 0.2794]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.y_b0"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "problem": {"genes": {"y_b0": {"range": [0.0, 0.2]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.y_b0"),
            ),
            // Non-finite numbers: NaN is not JSON (400); 1e999 is JSON that overflows f64 (422).
            post(
                "/jobs",
                r#"{"preset": "crouch", "ga": {"p_c1": 1e999}}"#,
                422,
                "invalid_request",
                Some("ga.p_c1"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "problem": {"genes": {"y_b0": {"range": [0.1, 1e999]}}}}"#,
                422,
                "invalid_request",
                Some("problem.genes.y_b0.range[1]"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "ga": {"p_c1": NaN}}"#,
                400,
                "invalid_json",
                Some("ga.p_c1"),
            ),
            // Absurd sizes.
            post(
                "/jobs",
                r#"{"preset": "crouch", "ga": {"population": 10001}}"#,
                422,
                "invalid_request",
                Some("ga.population"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "ga": {"population": 1}}"#,
                422,
                "invalid_request",
                Some("ga.population"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "ga": {"generations": 0}}"#,
                422,
                "invalid_request",
                Some("ga.generations"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "ga": {"generations": 10001}}"#,
                422,
                "invalid_request",
                Some("ga.generations"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "trials": 0}"#,
                422,
                "invalid_request",
                Some("trials"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "trials": 1001}"#,
                422,
                "invalid_request",
                Some("trials"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "problem": {"hip_steps": 9}}"#,
                422,
                "invalid_request",
                Some("problem.hip_steps"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "seed": 9007199254740992}"#,
                422,
                "invalid_request",
                Some("seed"),
            ),
            post("/jobs", &oversized, 413, "payload_too_large", None),
            // Unknown preset, bad name.
            post(
                "/jobs",
                r#"{"preset": "nope"}"#,
                422,
                "invalid_request",
                Some("preset"),
            ),
            post(
                "/jobs",
                r#"{"preset": "crouch", "name": "   "}"#,
                422,
                "invalid_request",
                Some("name"),
            ),
        ],
    )
    .await;
    assert_eq!(api.job_total().await, 0);
}

#[tokio::test]
async fn a_job_body_that_is_not_a_json_object_is_rejected_and_writes_nothing() {
    let api = Api::new(None).await;
    // serde's derived structs also accept a sequence of their fields in order: `[]` would be
    // a job of all defaults and `[null, "crouch"]` a crouch job.
    for body in ["[]", r#"[null, "crouch"]"#, "3", r#""crouch""#, "null"] {
        let reply = api.post("/jobs", body).await;
        assert!(
            reply.status == StatusCode::BAD_REQUEST
                || reply.status == StatusCode::UNPROCESSABLE_ENTITY,
            "{body}: {} {}",
            reply.status,
            reply.text()
        );
        assert!(reply.json()["error"]["code"].is_string(), "{body}");
    }
    assert_eq!(api.job_total().await, 0);
}

#[tokio::test]
async fn unknown_ids_and_routes_are_404_in_the_json_error_shape() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(41)).await;
    assert_eq!(id, 1, "the cases below name job 1");
    check(
        &api,
        vec![
            get("/jobs/999", 404, "not_found", None),
            get("/jobs/abc", 404, "not_found", None),
            get("/jobs/999/best", 404, "not_found", None),
            get("/jobs/999/trials", 404, "not_found", None),
            get("/jobs/999/generations.csv", 404, "not_found", None),
            get("/jobs/1/trials/77", 404, "not_found", None),
            get("/jobs/1/trials/x", 404, "not_found", None),
            get("/jobs/1/trials/77/trajectory", 404, "not_found", None),
            // No result yet.
            get("/jobs/1/best/trajectory", 404, "not_found", None),
            get("/jobs/1/trials/0/trajectory", 404, "not_found", None),
            get("/compare?jobs=1,999", 404, "not_found", None),
            post("/jobs/999/cancel", "", 404, "not_found", None),
            post("/jobs/abc/cancel", "", 404, "not_found", None),
            get("/no/such/route", 404, "not_found", None),
            post("/no/such/route", "{}", 404, "not_found", None),
        ],
    )
    .await;
    assert_eq!(api.get_json("/jobs/1").await["status"], "queued");
}

/// Rules across fields (which no JSON Schema states) are the model's verdict on a
/// well-formed request: 200 with `rejected` naming the field and the rule, no evaluation.
#[tokio::test]
async fn a_well_formed_leg_the_model_rules_out_is_answered_with_rejected() {
    let api = Api::new(None).await;
    let cases = [
        // Beyond the prototype's reach (l_t + l_s = 0.2794 m).
        (
            r#"{"genome": {"y_b0": 0.3}}"#,
            "genome.y_b0",
            "fully extended",
        ),
        // Folded tighter than the links allow.
        (
            r#"{"genome": {"y_b0": 1e-300}}"#,
            "genome.y_b0",
            "collapsed",
        ),
        // A knee SEA whose spring outruns the Euler step at the rotor's inertia.
        (
            r#"{"genome": {"y_b0": 0.119, "K_s": 1e9, "n_k": 1}}"#,
            "genome.K_s",
            "ω·Δt",
        ),
        // Currents and time stamps that do not pair up.
        (
            r#"{"genome": {"y_b0": 0.119, "i_h": [1, 2], "t_h": []}}"#,
            "genome.i_h",
            "one more entry",
        ),
        // A time stamp within the schema's [0, 10] s but past this robot's t_max.
        (
            r#"{"genome": {"y_b0": 0.119, "i_h": [1, 2], "t_h": [2.0]}}"#,
            "genome.t_h[0]",
            "t_max = 1.5",
        ),
        // A hip SEA without a spring.
        (
            r#"{"genome": {"y_b0": 0.119, "rho": 1}}"#,
            "genome.K_t",
            "rho = 1",
        ),
    ];
    for (body, field, rule) in cases {
        let reply = api.post("/simulate", body).await;
        assert_eq!(reply.status, StatusCode::OK, "{body}: {}", reply.text());
        let answer = reply.json();
        assert!(answer["evaluation"].is_null(), "{body}: {answer}");
        assert!(answer["trajectory"].is_null(), "{body}: {answer}");
        assert_eq!(answer["rejected"]["field"], field, "{body}: {answer}");
        let message = answer["rejected"]["message"].as_str().expect("message");
        assert!(message.contains(rule), "{body}: {message}");
    }
    // A sound genome has no `rejected`.
    let answer = api
        .post("/simulate", r#"{"genome": {"y_b0": 0.119}}"#)
        .await
        .json();
    assert!(answer.get("rejected").is_none(), "{answer}");
    assert!(answer["evaluation"]["height"].is_f64(), "{answer}");
}

#[tokio::test]
async fn bad_query_parameters_and_genomes_name_the_field_and_write_nothing() {
    let api = Api::new(None).await;
    api.submit(&small_job(42)).await;
    check(
        &api,
        vec![
            get("/jobs?status=bogus", 422, "invalid_request", Some("status")),
            get("/jobs?limit=0", 422, "invalid_request", Some("limit")),
            get("/jobs?limit=501", 422, "invalid_request", Some("limit")),
            get("/jobs?limit=ten", 422, "invalid_request", Some("limit")),
            get("/jobs?offset=-1", 422, "invalid_request", Some("offset")),
            get(
                "/jobs/1/trials/0?after=x",
                422,
                "invalid_request",
                Some("after"),
            ),
            get(
                "/jobs/1/best/trajectory?stride=0",
                422,
                "invalid_request",
                Some("stride"),
            ),
            get("/compare", 422, "invalid_request", Some("jobs")),
            get("/compare?jobs=", 422, "invalid_request", Some("jobs")),
            get("/compare?jobs=1,x", 422, "invalid_request", Some("jobs")),
            post(
                "/simulate",
                r#"{"genome": {"y_b0": 0.0}}"#,
                422,
                "invalid_request",
                Some("genome.y_b0"),
            ),
            post(
                "/simulate",
                r#"{"genome": {"y_b0": 0.119, "zz": 1}}"#,
                422,
                "invalid_request",
                Some("genome.zz"),
            ),
            post(
                "/simulate",
                r#"{"genome": {"y_b0": 0.119}, "bogus": true}"#,
                422,
                "invalid_request",
                Some("bogus"),
            ),
            post("/simulate", r#"{}"#, 422, "invalid_request", Some("genome")),
            post(
                "/simulate",
                r#"{"genome": {"y_b0": 1e999}}"#,
                422,
                "invalid_request",
                Some("genome.y_b0"),
            ),
            post(
                "/simulate",
                r#"{"genome": "#,
                400,
                "invalid_json",
                Some("genome"),
            ),
            post(
                "/simulate",
                r#"{"genome": {"y_b0": 0.119}, "stride": 0}"#,
                422,
                "invalid_request",
                Some("stride"),
            ),
        ],
    )
    .await;
}

#[tokio::test]
async fn a_server_error_says_internal_error_and_nothing_of_its_cause() {
    let api = Api::new(None).await;
    // A stored spec that no longer parses can only come from outside the API.
    let row = api
        .store
        .create_job(&NewJob {
            name: "broken".into(),
            summary: "broken".into(),
            spec_json: r#"{"secret_column": "SELECT * FROM jobs"}"#.into(),
            seed: 1,
            trials: 1,
            generations: 1,
            population: 2,
        })
        .await
        .expect("insert");
    let reply = api.get(&format!("/jobs/{}", row.id)).await;
    assert_eq!(reply.status, StatusCode::INTERNAL_SERVER_ERROR);
    let body = reply.json();
    assert_eq!(body["error"]["code"], "internal");
    let message = body["error"]["message"].as_str().unwrap_or_default();
    assert!(
        message.starts_with("internal error (request id "),
        "{message}"
    );
    assert!(body["error"]["field"].is_null(), "{body}");
    let text = reply.text();
    for leak in ["secret_column", "SELECT", "spec", "parse"] {
        assert!(!text.contains(leak), "{leak:?} leaked: {text}");
    }
}

// ---------------------------------------------------------------------------------------
// Auth
// ---------------------------------------------------------------------------------------

#[tokio::test]
async fn with_a_token_writes_need_the_bearer_token_and_reads_do_not() {
    let api = Api::new(Some("s3cret")).await;
    let body = small_job(51).to_string();
    let check_unauthorized = |reply: Reply, what: &str| {
        assert_eq!(
            reply.status,
            StatusCode::UNAUTHORIZED,
            "{what}: {}",
            reply.text()
        );
        let body = reply.json();
        assert_eq!(body["error"]["code"], "unauthorized", "{what}: {body}");
        assert!(
            body["error"]["message"]
                .as_str()
                .expect("message")
                .contains("token"),
            "{what}: {body}"
        );
    };
    check_unauthorized(
        api.send(Method::POST, "/jobs", body.clone(), None).await,
        "no token",
    );
    check_unauthorized(
        api.send(Method::POST, "/jobs", body.clone(), Some("wrong"))
            .await,
        "wrong token",
    );
    check_unauthorized(
        api.send(Method::POST, "/jobs", body.clone(), Some("s3cret-and-more"))
            .await,
        "longer token",
    );
    // A token without the Bearer scheme is no token.
    let raw = Request::post("/jobs")
        .header(header::AUTHORIZATION, "s3cret")
        .body(Body::from(body.clone()))
        .expect("request");
    let response = api.router.clone().oneshot(raw).await.expect("infallible");
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);
    check_unauthorized(
        api.send(Method::POST, "/simulate", CROUCH_GENOME, None)
            .await,
        "simulate without token",
    );
    assert_eq!(api.job_total().await, 0, "a 401 wrote a job");

    let created = api
        .send(Method::POST, "/jobs", body.clone(), Some("s3cret"))
        .await;
    assert_eq!(created.status, StatusCode::CREATED, "{}", created.text());
    let id = created.json()["id"].as_i64().expect("id");

    // Reads need no token.
    for uri in [
        "/jobs".to_string(),
        format!("/jobs/{id}"),
        format!("/jobs/{id}/best"),
        format!("/jobs/{id}/trials"),
        "/healthz".to_string(),
    ] {
        assert_eq!(api.get(&uri).await.status, StatusCode::OK, "{uri}");
    }
    assert_eq!(api.get("/metrics").await.status, StatusCode::OK);

    // Cancel is a write too.
    check_unauthorized(
        api.send(Method::POST, &format!("/jobs/{id}/cancel"), "", None)
            .await,
        "cancel without token",
    );
    assert_eq!(
        api.get_json(&format!("/jobs/{id}")).await["status"],
        "queued"
    );
    let cancelled = api
        .send(
            Method::POST,
            &format!("/jobs/{id}/cancel"),
            "",
            Some("s3cret"),
        )
        .await;
    assert_eq!(cancelled.status, StatusCode::OK, "{}", cancelled.text());
    assert_eq!(api.job_total().await, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_best_requests_share_reads_and_never_answer_older_than_the_request() {
    let api = Api::new(None).await;
    let id = api.submit(&small_job(21)).await;
    let uri = format!("/jobs/{id}/best");
    // Many at once while queued: all answer, all the same.
    let replies = futures_join(&api, &uri, 40).await;
    assert!(
        replies
            .iter()
            .all(|r| r["status"] == "queued" && r["best"].is_null())
    );
    // One trial written behind the API's back: the very next request sees it.
    api.run_trials(1).await;
    let after = api.get_json(&uri).await;
    assert_eq!(after["status"], "running", "{after}");
    assert_eq!(after["best"]["trial"], 0, "{after}");
    let replies = futures_join(&api, &uri, 40).await;
    assert!(
        replies.iter().all(|r| *r == after),
        "concurrent answers differ"
    );
    api.run_all().await;
    let done = api.get_json(&uri).await;
    assert_eq!(done["status"], "done", "{done}");
}

/// `count` concurrent GETs of `uri` on clones of the router.
async fn futures_join(api: &Api, uri: &str, count: usize) -> Vec<Value> {
    let tasks: Vec<_> = (0..count)
        .map(|_| {
            let router = api.router.clone();
            let uri = uri.to_string();
            tokio::spawn(async move {
                let request = Request::builder().uri(&uri).body(Body::empty()).unwrap();
                let reply = send_to(&router, request).await;
                assert_eq!(reply.status, StatusCode::OK);
                reply.json()
            })
        })
        .collect();
    let mut out = Vec::with_capacity(count);
    for task in tasks {
        out.push(task.await.unwrap());
    }
    out
}

#[tokio::test]
async fn compare_puts_jobs_of_different_optimisers_side_by_side_against_evaluations() {
    let api = Api::new(None).await;
    let optimiser_job = |optimiser: Value| json!({"preset": "crouch", "trials": 3, "seed": 31, "optimiser": optimiser});
    let ga = api.submit(&small_job(31)).await;
    let de = api
        .submit(&optimiser_job(
            json!({"kind": "de", "population": 10, "generations": 5}),
        ))
        .await;
    let cmaes = api
        .submit(&optimiser_job(
            json!({"kind": "cmaes", "population": 8, "generations": 5}),
        ))
        .await;
    let mapelites = api
        .submit(&optimiser_job(
            json!({"kind": "mapelites", "population": 12, "generations": 5, "bins": 4}),
        ))
        .await;
    api.run_all().await;
    let job = api.get_json(&format!("/jobs/{cmaes}")).await;
    assert_eq!(
        (&job["generations"], &job["population"]),
        (&json!(5), &json!(8))
    );

    let view = api
        .get_json(&format!(
            "/compare?jobs={ga},{de},{cmaes},{mapelites}&fraction=0.9"
        ))
        .await;
    assert_eq!(view["fraction"], 0.9);
    let jobs = view["jobs"].as_array().expect("jobs");
    let best = jobs
        .iter()
        .map(|job| number(&job["best"], "best"))
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(number(&view["target"], "target"), 0.9 * best);
    for (job, (kind, population)) in jobs.iter().zip([
        ("ga", 10.0),
        ("de", 10.0),
        ("cmaes", 8.0),
        ("mapelites", 12.0),
    ]) {
        assert_eq!(job["optimiser"], kind, "{job}");
        let convergence = job["convergence"].as_array().expect("convergence");
        assert_eq!(convergence.len(), 5, "{kind}");
        let mut previous = (0.0, f64::NEG_INFINITY);
        for (k, point) in convergence.iter().enumerate() {
            let evaluations = number(&point["evaluations"], "evaluations");
            let median = number(&point["median"], "median");
            if kind != "ga" {
                // DE, CMA-ES and MAP-Elites simulate every individual of every generation.
                assert_eq!(evaluations, (k as f64 + 1.0) * population, "{kind} {point}");
            }
            // The best so far never falls.
            assert!(
                evaluations >= previous.0 && median >= previous.1,
                "{kind} {point}"
            );
            previous = (evaluations, median);
        }
        let reach = &job["reach"];
        assert_eq!(reach["trials"], 3, "{reach}");
        let reached = reach["trials_reached"].as_u64().expect("trials_reached");
        assert!(reached <= 3, "{reach}");
        if reached > 0 {
            let median = number(&reach["evaluations"]["median"], "reach median");
            assert!(median > 0.0 && median <= previous.0, "{kind} {reach}");
        } else {
            assert!(reach["evaluations"].is_null(), "{reach}");
        }
    }
    // The job with the best trial reaches 90 % of it at least once.
    assert!(
        jobs.iter()
            .any(|job| job["reach"]["trials_reached"].as_u64() >= Some(1))
    );
    // Every pair of the four jobs.
    assert_eq!(view["pairs"].as_array().expect("pairs").len(), 6);
    for bad in ["0", "1.5", "x", "-0.2"] {
        let reply = api
            .get(&format!("/compare?jobs={ga},{de}&fraction={bad}"))
            .await;
        assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY, "{bad}");
        assert_eq!(reply.json()["error"]["field"], "fraction", "{bad}");
    }
}
