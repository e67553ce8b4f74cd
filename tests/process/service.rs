//! End to end with real processes: `evojump serve` on port 0 with a temp database, separate
//! `evojump worker` processes, kill -9 of a worker and of the server mid-job. The results must
//! be the same bits as an uninterrupted run: every generation row exactly once, every best
//! genome identical.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::support::db::{every_backend_blocking, sqlite};
use crate::support::process::{self, Process, get_json, get_text, submit, wait_done};

/// Every backend this run can test.
fn databases() -> Vec<crate::support::db::Database> {
    every_backend_blocking("the PostgreSQL run of this test")
}

/// Group commit flags: one transaction per generation (the reference runs), and groups of
/// 16 generations with an interval no test job reaches, so a kill lands inside a group.
const EVERY_GENERATION: &[&str] = &["--commit-generations", "1"];
const GROUPS_OF_16: &[&str] = &["--commit-generations", "16", "--commit-interval", "60s"];

/// Start `evojump serve` on a free port (with the default group commit); returns the
/// process and its base URL.
fn serve(db: &str, workers: usize, lease: &str) -> (Process, String) {
    serve_with(db, workers, lease, &[])
}

/// [`serve`] with more flags.
fn serve_with(db: &str, workers: usize, lease: &str, flags: &[&str]) -> (Process, String) {
    let workers = workers.to_string();
    let mut args = vec!["--database", db, "--lease", lease];
    args.extend(["--workers", &workers, "--threads", "1"]);
    args.extend(flags);
    process::serve(&args, Stdio::null())
}

fn worker(db: &str, lease: &str) -> Process {
    worker_with(db, lease, &[])
}

/// [`worker`] with more flags.
fn worker_with(db: &str, lease: &str, flags: &[&str]) -> Process {
    let mut args = vec!["--database", db, "--lease", lease, "--threads", "1"];
    args.extend(flags);
    process::worker(&args)
}

fn job_spec() -> Value {
    json!({"preset": "crouch", "name": "e2e", "trials": 3, "seed": 7,
           "ga": {"generations": 120, "population": 60}})
}

/// Wait until the job has at least `count` generation rows.
fn wait_generations(url: &str, id: i64, count: u64) {
    let started = Instant::now();
    loop {
        let job = get_json(&format!("{url}/jobs/{id}"));
        let done = job["progress"]["generations_done"].as_u64().unwrap_or(0);
        assert!(
            done < 360,
            "the job finished before the interruption ({done} rows)"
        );
        if done >= count {
            return;
        }
        assert!(started.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Everything that must be bit-identical between runs: all generation rows (CSV prints
/// shortest round-trip floats) and every trial's best.
fn results(url: &str, id: i64) -> (String, Vec<Value>) {
    let csv = get_text(&format!("{url}/jobs/{id}/generations.csv"));
    let trials = get_json(&format!("{url}/jobs/{id}/trials"));
    let bests = trials["trials"]
        .as_array()
        .expect("trials")
        .iter()
        .map(|t| {
            json!([
                t["trial"],
                t["best_fitness"],
                t["best_generation"],
                t["generations_done"]
            ])
        })
        .collect();
    (csv, bests)
}

fn assert_every_row_once(csv: &str, trials: u64, generations: u64) {
    let mut seen = std::collections::BTreeSet::new();
    for line in csv.lines().skip(1) {
        let mut cells = line.split(',');
        let trial: u64 = cells.next().and_then(|c| c.parse().ok()).expect("trial");
        let generation: u64 = cells
            .next()
            .and_then(|c| c.parse().ok())
            .expect("generation");
        assert!(
            seen.insert((trial, generation)),
            "row ({trial}, {generation}) twice"
        );
    }
    let expected: std::collections::BTreeSet<_> = (0..trials)
        .flat_map(|t| (0..generations).map(move |g| (t, g)))
        .collect();
    assert_eq!(seen, expected, "missing or extra generation rows");
}

/// The reference for `spec`: one uninterrupted run with in-process workers, one
/// transaction per generation (every other run, grouped or not, must give its bits).
fn uninterrupted(spec: &Value) -> (String, Vec<Value>) {
    let db = sqlite("evojump.db");
    let (_server, url) = serve_with(&db.url, 2, "30s", EVERY_GENERATION);
    let id = submit(&url, spec, None);
    wait_done(&url, id, Duration::from_secs(120));
    results(&url, id)
}

/// The reference run of [`job_spec`].
fn reference() -> (String, Vec<Value>) {
    uninterrupted(&job_spec())
}

/// Run `spec` on a server without workers of its own and a worker process (with the
/// `commit` flags) that is killed (kill -9) after 20 generation rows; a second worker
/// finishes the job. Checks every row is there once and some trial was resumed; returns
/// the results.
fn with_a_worker_killed(db: &str, spec: &Value, commit: &[&str]) -> (String, Vec<Value>) {
    let (_server, url) = serve(db, 0, "1s");
    let mut doomed = worker_with(db, "1s", commit);
    let id = submit(&url, spec, None);
    wait_generations(&url, id, 20);
    doomed.kill();
    let _survivor = worker_with(db, "1s", commit);
    wait_done(&url, id, Duration::from_secs(120));
    let got = results(&url, id);
    assert_every_row_once(&got.0, 3, 120);
    let trials = get_json(&format!("{url}/jobs/{id}/trials"));
    assert!(
        trials["trials"]
            .as_array()
            .expect("trials")
            .iter()
            .any(|t| t["attempts"].as_u64() > Some(1)),
        "{spec}: no trial was resumed: the kill came too late to test anything"
    );
    got
}

#[test]
fn separate_worker_processes_run_a_job_with_every_row_exactly_once() {
    let expected = reference();
    for database in databases() {
        workers_run_a_job(&database.url, &expected);
    }
}

fn workers_run_a_job(db: &str, expected: &(String, Vec<Value>)) {
    let (_server, url) = serve(db, 0, "5s");
    let _workers = [worker(db, "5s"), worker(db, "5s")];
    let id = submit(&url, &job_spec(), None);
    let best = wait_done(&url, id, Duration::from_secs(120));
    assert!(best["best"]["fitness"].as_f64().expect("fitness") > 0.6);
    let (csv, _) = results(&url, id);
    assert_every_row_once(&csv, 3, 120);
    let trials = get_json(&format!("{url}/jobs/{id}/trials"));
    for trial in trials["trials"].as_array().expect("trials") {
        assert_eq!(trial["status"], "done");
        assert_eq!(trial["generations_done"], 120);
    }
    // Both workers took part (owners differ by process id), visible in the attempts: each
    // trial was claimed once.
    assert!(
        trials["trials"]
            .as_array()
            .unwrap()
            .iter()
            .all(|t| t["attempts"] == 1)
    );
    assert_eq!(
        &results(&url, id),
        expected,
        "worker processes change the results ({db})"
    );
}

/// `check` on every backend with each group commit setting, against the reference run.
fn on_every_backend_and_commit(check: fn(&str, &[&str], &(String, Vec<Value>))) {
    let expected = reference();
    for database in databases() {
        for commit in [EVERY_GENERATION, GROUPS_OF_16] {
            check(&database.url, commit, &expected);
        }
    }
}

/// With one transaction per generation, and with groups of 16 (killed inside one: what
/// it gathered and what waited is lost, and recomputed bit for bit).
#[test]
fn a_worker_killed_mid_trial_loses_nothing_and_changes_no_bit() {
    on_every_backend_and_commit(worker_killed);
}

fn worker_killed(db: &str, commit: &[&str], expected: &(String, Vec<Value>)) {
    let got = with_a_worker_killed(db, &job_spec(), commit);
    assert_eq!(
        &got, expected,
        "resuming after kill -9 changed the results ({db}, {commit:?})"
    );
}

#[test]
fn a_server_killed_mid_job_resumes_on_restart_with_the_same_bits() {
    on_every_backend_and_commit(server_killed);
}

fn server_killed(db: &str, commit: &[&str], expected: &(String, Vec<Value>)) {
    let id;
    {
        let (mut server, url) = serve_with(db, 1, "1s", commit);
        id = submit(&url, &job_spec(), None);
        wait_generations(&url, id, 20);
        server.kill();
    }
    let (_server, url) = serve_with(db, 2, "1s", commit);
    wait_done(&url, id, Duration::from_secs(120));
    let got = results(&url, id);
    assert_every_row_once(&got.0, 3, 120);
    assert_eq!(
        &got, expected,
        "restarting the server changed the results ({db}, {commit:?})"
    );
}

#[test]
fn sigterm_releases_the_lease_and_exits_cleanly() {
    for database in databases() {
        sigterm(&database.url);
    }
}

fn sigterm(db: &str) {
    let (_server, url) = serve(db, 0, "30s");
    let mut graceful = worker(db, "30s");
    let id = submit(&url, &job_spec(), None);
    wait_generations(&url, id, 10);
    let pid = graceful.id().to_string();
    let status = Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .expect("kill -TERM");
    assert!(status.success());
    let exit = graceful.wait();
    assert!(exit.success(), "worker exited with {exit:?} on SIGTERM");
    // The lease was released at once (not left to expire): the trial is pending again.
    let trials = get_json(&format!("{url}/jobs/{id}/trials"));
    let statuses: Vec<&str> = trials["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["status"].as_str().unwrap_or(""))
        .collect();
    assert!(
        !statuses.contains(&"running"),
        "a lease is still held: {statuses:?}"
    );
    // A new worker picks the job up straight away (the old lease was 30 s).
    let _next = worker(db, "30s");
    wait_done(&url, id, Duration::from_secs(120));
    let (csv, _) = results(&url, id);
    assert_every_row_once(&csv, 3, 120);
}

/// DE, CMA-ES and MAP-Elites through the real service: a worker killed mid-trial (kill -9)
/// and resumed by another (both with the default group commit) gives the rows and bests of
/// an uninterrupted run with two in-process workers and one transaction per generation,
/// every row once. CMA-ES runs with IPOP and a small population, so its iterations span
/// several generations and some checkpoints fall inside one; MAP-Elites refines from
/// generation 60 on, so the kill may fall in either phase.
#[test]
fn de_cmaes_and_mapelites_jobs_resume_after_kill_9_with_the_same_bits() {
    for optimiser in [
        json!({"kind": "de", "population": 60, "generations": 120, "strategy": "currenttobest1bin"}),
        json!({"kind": "cmaes", "population": 8, "generations": 120, "restarts": "ipop"}),
        json!({"kind": "mapelites", "population": 60, "generations": 120, "bins": 12, "refine": 0.5}),
    ] {
        let spec = json!({"preset": "crouch", "name": "e2e", "trials": 3, "seed": 7,
                          "optimiser": optimiser});
        let expected = uninterrupted(&spec);
        let db = sqlite("evojump.db");
        let got = with_a_worker_killed(&db.url, &spec, &[]);
        assert_eq!(
            got, expected,
            "{optimiser}: resuming after kill -9 changed the results"
        );
    }
}
