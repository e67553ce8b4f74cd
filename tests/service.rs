//! End to end with real processes: `evojump serve` on port 0 with a temp database, separate
//! `evojump worker` processes, kill -9 of a worker and of the server mid-job. The results must
//! be the same bits as an uninterrupted run: every generation row exactly once, every best
//! genome identical.

#[path = "support/skip.rs"]
mod skip;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

const BIN: &str = env!("CARGO_BIN_EXE_evojump");

/// A child process killed (SIGKILL) when dropped.
struct Process {
    child: Child,
}

impl Process {
    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A fresh, empty database for one test: a SQLite file in a temp dir, or a new database on
/// the PostgreSQL server of `EVOJUMP_TEST_POSTGRES` (set by `.ci/run`).
struct Database {
    url: String,
    _dir: tempfile::TempDir,
}

fn sqlite() -> Database {
    let dir = tempfile::tempdir().expect("temp dir");
    Database {
        url: format!("sqlite://{}", dir.path().join("evojump.db").display()),
        _dir: dir,
    }
}

fn postgres() -> Option<Database> {
    let Ok(admin) = std::env::var("EVOJUMP_TEST_POSTGRES") else {
        skip::skipped(
            "postgres",
            "the PostgreSQL run of this test",
            "EVOJUMP_TEST_POSTGRES is not set (scripts/pg-test-server start)",
        );
        return None;
    };
    let name = format!("evojump_{}_{}", std::process::id(), rand::random::<u32>());
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    runtime.block_on(async {
        use sqlx::Connection;
        let mut connection = sqlx::PgConnection::connect(&admin)
            .await
            .expect("connect to EVOJUMP_TEST_POSTGRES");
        sqlx::query(&format!("CREATE DATABASE {name}"))
            .execute(&mut connection)
            .await
            .expect("create a test database");
    });
    let base = admin
        .rsplit_once('/')
        .map_or(admin.as_str(), |(base, _)| base);
    Some(Database {
        url: format!("{base}/{name}"),
        _dir: tempfile::tempdir().expect("temp dir"),
    })
}

/// Every backend this run can test.
fn databases() -> Vec<Database> {
    std::iter::once(sqlite()).chain(postgres()).collect()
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
    let mut child = Command::new(BIN)
        .args([
            "serve",
            "--bind",
            "127.0.0.1:0",
            "--database",
            db,
            "--lease",
            lease,
        ])
        .args(["--workers", &workers.to_string(), "--threads", "1"])
        .args(flags)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start evojump serve");
    let stdout = child.stdout.take().expect("piped stdout");
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .expect("read the listening line");
    let url = line
        .trim()
        .strip_prefix("evojump listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    (Process { child }, url)
}

fn worker(db: &str, lease: &str) -> Process {
    worker_with(db, lease, &[])
}

/// [`worker`] with more flags.
fn worker_with(db: &str, lease: &str, flags: &[&str]) -> Process {
    let child = Command::new(BIN)
        .args([
            "worker",
            "--database",
            db,
            "--lease",
            lease,
            "--threads",
            "1",
        ])
        .args(flags)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start evojump worker");
    Process { child }
}

fn get(url: &str) -> Value {
    ureq::get(url)
        .call()
        .unwrap_or_else(|e| panic!("GET {url}: {e}"))
        .body_mut()
        .read_json()
        .expect("JSON body")
}

fn get_text(url: &str) -> String {
    ureq::get(url)
        .call()
        .unwrap_or_else(|e| panic!("GET {url}: {e}"))
        .body_mut()
        .read_to_string()
        .expect("text body")
}

fn submit(url: &str, spec: &Value) -> i64 {
    let body: Value = ureq::post(&format!("{url}/jobs"))
        .send_json(spec)
        .expect("POST /jobs")
        .body_mut()
        .read_json()
        .expect("JSON body");
    body["id"].as_i64().expect("job id")
}

fn job_spec() -> Value {
    json!({"preset": "crouch", "name": "e2e", "trials": 3, "seed": 7,
           "ga": {"generations": 120, "population": 60}})
}

/// Poll until the job is done (panics after `limit`).
fn wait_done(url: &str, id: i64, limit: Duration) -> Value {
    let started = Instant::now();
    loop {
        let best = get(&format!("{url}/jobs/{id}/best"));
        match best["status"].as_str() {
            Some("done") => return best,
            Some("queued" | "running") => {}
            other => panic!("job {id} ended as {other:?}"),
        }
        assert!(
            started.elapsed() < limit,
            "job {id} not done after {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Wait until the job has at least `count` generation rows.
fn wait_generations(url: &str, id: i64, count: u64) {
    let started = Instant::now();
    loop {
        let job = get(&format!("{url}/jobs/{id}"));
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
    let trials = get(&format!("{url}/jobs/{id}/trials"));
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

/// The reference: one uninterrupted run with in-process workers, one transaction per
/// generation (every other run, grouped or not, must give its bits).
fn reference() -> (String, Vec<Value>) {
    let db = sqlite();
    let (_server, url) = serve_with(&db.url, 2, "30s", EVERY_GENERATION);
    let id = submit(&url, &job_spec());
    wait_done(&url, id, Duration::from_secs(120));
    results(&url, id)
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
    let id = submit(&url, &job_spec());
    let best = wait_done(&url, id, Duration::from_secs(120));
    assert!(best["best"]["fitness"].as_f64().expect("fitness") > 0.6);
    let (csv, _) = results(&url, id);
    assert_every_row_once(&csv, 3, 120);
    let trials = get(&format!("{url}/jobs/{id}/trials"));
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

/// With one transaction per generation, and with groups of 16 (killed inside one: what
/// it gathered and what waited is lost, and recomputed bit for bit).
#[test]
fn a_worker_killed_mid_trial_loses_nothing_and_changes_no_bit() {
    let expected = reference();
    for database in databases() {
        for commit in [EVERY_GENERATION, GROUPS_OF_16] {
            worker_killed(&database.url, commit, &expected);
        }
    }
}

fn worker_killed(db: &str, commit: &[&str], expected: &(String, Vec<Value>)) {
    let (_server, url) = serve(db, 0, "1s");
    let mut doomed = worker_with(db, "1s", commit);
    let id = submit(&url, &job_spec());
    wait_generations(&url, id, 20);
    doomed.kill();
    let _survivor = worker_with(db, "1s", commit);
    wait_done(&url, id, Duration::from_secs(120));
    let got = results(&url, id);
    assert_every_row_once(&got.0, 3, 120);
    let trials = get(&format!("{url}/jobs/{id}/trials"));
    assert!(
        trials["trials"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["attempts"].as_u64() > Some(1)),
        "no trial was resumed: the kill came too late to test anything"
    );
    assert_eq!(
        &got, expected,
        "resuming after kill -9 changed the results ({db}, {commit:?})"
    );
}

#[test]
fn a_server_killed_mid_job_resumes_on_restart_with_the_same_bits() {
    let expected = reference();
    for database in databases() {
        for commit in [EVERY_GENERATION, GROUPS_OF_16] {
            server_killed(&database.url, commit, &expected);
        }
    }
}

fn server_killed(db: &str, commit: &[&str], expected: &(String, Vec<Value>)) {
    let id;
    {
        let (mut server, url) = serve_with(db, 1, "1s", commit);
        id = submit(&url, &job_spec());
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
    let id = submit(&url, &job_spec());
    wait_generations(&url, id, 10);
    let pid = graceful.child.id().to_string();
    let status = Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .expect("kill -TERM");
    assert!(status.success());
    let exit = graceful.child.wait().expect("worker exit");
    assert!(exit.success(), "worker exited with {exit:?} on SIGTERM");
    // The lease was released at once (not left to expire): the trial is pending again.
    let trials = get(&format!("{url}/jobs/{id}/trials"));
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
        let expected = {
            let db = sqlite();
            let (_server, url) = serve_with(&db.url, 2, "30s", EVERY_GENERATION);
            let id = submit(&url, &spec);
            wait_done(&url, id, Duration::from_secs(120));
            results(&url, id)
        };
        let db = sqlite();
        let (_server, url) = serve(&db.url, 0, "1s");
        let mut doomed = worker(&db.url, "1s");
        let id = submit(&url, &spec);
        wait_generations(&url, id, 20);
        doomed.kill();
        let _survivor = worker(&db.url, "1s");
        wait_done(&url, id, Duration::from_secs(120));
        let got = results(&url, id);
        assert_every_row_once(&got.0, 3, 120);
        let trials = get(&format!("{url}/jobs/{id}/trials"));
        assert!(
            trials["trials"]
                .as_array()
                .expect("trials")
                .iter()
                .any(|t| t["attempts"].as_u64() > Some(1)),
            "{optimiser}: no trial was resumed: the kill came too late to test anything"
        );
        assert_eq!(
            got, expected,
            "{optimiser}: resuming after kill -9 changed the results"
        );
    }
}
