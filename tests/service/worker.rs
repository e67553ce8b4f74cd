//! The worker under faults, through the fault-injecting store (`store::faults`) over
//! SQLite: both generation sinks (inline, and pipelined as on a database server), transient
//! failures retried without changing a bit, errors fatal for a trial counted up to
//! `max_attempts`, a store that stays unreachable ending the worker, a checkpoint that is
//! missing, poisoned or from a newer binary, and a full disk.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use evojump::problem::JobRequest;
use evojump::store::faults::{Faults, FaultyStore};
use evojump::store::sqlite::SqliteStore;
use evojump::store::{
    Fault, GenerationRow, JobRow, JobStatus, NewJob, Store, TrialRow, TrialStatus,
};
use evojump::worker::{
    CommitPolicy, FailurePolicy, TrialEnd, Worker, WorkerConfig, WorkerError, WorkerStats,
};

use crate::support::db::{Database, sqlite};

const SPEC: &str = r#"{"preset": "profile1", "trials": 2, "seed": 11, "ga": {"generations": 15, "population": 24}}"#;

/// A policy with short back-offs, so retried failures do not make the tests slow.
fn quick_policy() -> FailurePolicy {
    FailurePolicy {
        backoff_base: Duration::from_millis(2),
        backoff_cap: Duration::from_millis(20),
        ..FailurePolicy::default()
    }
}

fn new_job(spec_json: &str) -> NewJob {
    let request: JobRequest = serde_json::from_str(spec_json).expect("request");
    let spec = request.validate(0).expect("validates");
    NewJob {
        name: spec.name.clone(),
        summary: spec.summary(),
        spec_json: serde_json::to_string(&spec.to_request()).expect("spec"),
        seed: spec.seed,
        trials: spec.trials,
        generations: spec.optimiser.generations(),
        population: spec.optimiser.population(),
    }
}

/// A fault-injecting store over a fresh SQLite file.
async fn faulty(db: &Database) -> (Arc<dyn Store>, Arc<Faults>) {
    let faults = Arc::new(Faults::default());
    let inner = evojump::store::open(&db.url).await.expect("open");
    (
        Arc::new(FaultyStore::new(inner, faults.clone())) as Arc<dyn Store>,
        faults,
    )
}

/// Claim and run trials one after the other until none is left; every end is returned.
async fn drain(store: &Arc<dyn Store>, worker: &mut Worker, owner: &str) -> Vec<TrialEnd> {
    let (_keep, shutdown) = tokio::sync::watch::channel(false);
    let mut ends = Vec::new();
    while let Some(claim) = store
        .claim_trial(owner, Duration::from_secs(30))
        .await
        .expect("claim")
    {
        ends.push(worker.run_claim(&claim, &shutdown).await.expect("trial"));
    }
    ends
}

fn worker(store: &Arc<dyn Store>, policy: FailurePolicy) -> (Worker, Arc<WorkerStats>, String) {
    grouping_worker(store, policy, CommitPolicy::EVERY_GENERATION)
}

/// A worker that writes its generations in groups under `commit`.
fn grouping_worker(
    store: &Arc<dyn Store>,
    policy: FailurePolicy,
    commit: CommitPolicy,
) -> (Worker, Arc<WorkerStats>, String) {
    let config = WorkerConfig::new(0, Duration::from_secs(30))
        .with_policy(policy)
        .with_commit(commit);
    let owner = config.owner.clone();
    let stats = Arc::new(WorkerStats::default());
    (
        Worker::new(store.clone(), config, stats.clone()),
        stats,
        owner,
    )
}

struct Outcome {
    job: JobRow,
    rows: Vec<GenerationRow>,
    trials: Vec<TrialRow>,
}

async fn outcome(store: &Arc<dyn Store>, job_id: i64) -> Outcome {
    Outcome {
        job: store.job(job_id).await.expect("job").expect("exists"),
        rows: store.generations(job_id, None, None).await.expect("rows"),
        trials: store.trials(job_id).await.expect("trials"),
    }
}

/// Every number of every generation row, as bits.
fn row_bits(rows: &[GenerationRow]) -> Vec<(u32, u32, Vec<u64>, u64)> {
    rows.iter()
        .map(|row| {
            let r = &row.record;
            let mut bits = vec![
                r.best_fitness.to_bits(),
                r.mean_fitness.to_bits(),
                r.worst_fitness.to_bits(),
                r.diversity.to_bits(),
                r.p_c.to_bits(),
                r.p_m.to_bits(),
                r.sigma.to_bits(),
            ];
            bits.extend(r.best_genome.iter().map(|g| g.to_bits()));
            (row.trial, r.generation, bits, r.evaluations)
        })
        .collect()
}

/// A trial's index, best fitness and genome as bits, and evaluation count.
type TrialBits = (u32, Option<u64>, Option<Vec<u64>>, u64);

/// Each trial's best and evaluation count, as bits.
fn trial_bits(trials: &[TrialRow]) -> Vec<TrialBits> {
    trials
        .iter()
        .map(|t| {
            (
                t.trial,
                t.best_fitness.map(f64::to_bits),
                t.best_genome
                    .as_ref()
                    .map(|g| g.iter().map(|x| x.to_bits()).collect()),
                t.evaluations,
            )
        })
        .collect()
}

/// The job run start to end by one worker on a store without faults.
async fn clean_run(spec_json: &str) -> Outcome {
    let db = sqlite("clean.db");
    let (store, _faults) = faulty(&db).await;
    let job = store.create_job(&new_job(spec_json)).await.expect("job");
    let (mut worker, _, owner) = worker(&store, quick_policy());
    let ends = drain(&store, &mut worker, &owner).await;
    assert!(
        ends.iter().all(|end| *end == TrialEnd::Completed),
        "{ends:?}"
    );
    outcome(&store, job.id).await
}

fn assert_same_results(run: &Outcome, clean: &Outcome, what: &str) {
    assert_eq!(
        run.job.status,
        JobStatus::Done,
        "{what}: {:?}",
        run.job.error
    );
    assert_eq!(row_bits(&run.rows), row_bits(&clean.rows), "{what}: rows");
    assert_eq!(
        trial_bits(&run.trials),
        trial_bits(&clean.trials),
        "{what}: trial bests"
    );
}

/// Busy and full-disk write failures are retried, counted, and change no bit, through
/// either sink.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn transient_write_failures_are_retried_and_change_no_bit() {
    let clean = clean_run(SPEC).await;
    assert_eq!(clean.rows.len(), 2 * 15);
    for (pipelined, fault) in [
        (false, Fault::Busy),
        (false, Fault::Full),
        (true, Fault::Busy),
        (true, Fault::Full),
    ] {
        let what = format!("pipelined {pipelined}, {}", fault.as_str());
        let db = sqlite("faulty.db");
        let (store, faults) = faulty(&db).await;
        faults.pipelined.store(pipelined, Ordering::SeqCst);
        let job = store.create_job(&new_job(SPEC)).await.expect("job");
        let (mut worker, stats, owner) = worker(&store, quick_policy());
        // Ten failures in a row, then every write goes through.
        faults.fail_writes(10, fault);
        let ends = drain(&store, &mut worker, &owner).await;
        assert_eq!(ends, [TrialEnd::Completed, TrialEnd::Completed], "{what}");
        assert_same_results(&outcome(&store, job.id).await, &clean, &what);
        let retries = match fault {
            Fault::Full => stats.store_retries_full.load(Ordering::Relaxed),
            _ => stats.store_retries_busy.load(Ordering::Relaxed),
        };
        assert_eq!(
            retries, 10,
            "{what}: every failure retried and counted once"
        );
        assert_eq!(stats.generations.load(Ordering::Relaxed), 30, "{what}");
        assert_eq!(stats.degraded(), None, "{what}: healthy again");
    }
}

/// Group commit through either sink, also with the writer often busy and with transient
/// failures: the rows and bests of one transaction per generation, bit for bit, in one
/// commit per K generations (the interval is never reached here), and a trial's last,
/// short group is written at its end, not held back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn group_commit_changes_no_bit_through_either_sink() {
    let clean = clean_run(SPEC).await;
    for (pipelined, busy, failing, k, commits) in [
        (false, false, 0, 4, 2 * 4),
        (true, false, 0, 4, 2 * 4),
        (false, true, 0, 4, 2 * 4),
        (false, false, 3, 4, 2 * 4),
        (true, false, 3, 4, 2 * 4),
        (false, false, 0, 1000, 2),
        (true, false, 0, 1000, 2),
    ] {
        let what = format!("pipelined {pipelined}, busy {busy}, failing {failing}, K = {k}");
        let db = sqlite("grouped.db");
        let (store, faults) = faulty(&db).await;
        faults.pipelined.store(pipelined, Ordering::SeqCst);
        faults.busy_tries.store(busy, Ordering::SeqCst);
        faults.fail_writes(failing, Fault::Busy);
        let job = store.create_job(&new_job(SPEC)).await.expect("job");
        let commit = CommitPolicy {
            generations: k,
            interval: Duration::from_secs(60),
        };
        let (mut worker, stats, owner) = grouping_worker(&store, quick_policy(), commit);
        let ends = drain(&store, &mut worker, &owner).await;
        assert_eq!(ends, [TrialEnd::Completed, TrialEnd::Completed], "{what}");
        assert_same_results(&outcome(&store, job.id).await, &clean, &what);
        assert_eq!(stats.generations.load(Ordering::Relaxed), 30, "{what}");
        assert_eq!(
            stats.generation_commits.load(Ordering::Relaxed),
            commits,
            "{what}: 15 generations per trial in groups of up to {k}"
        );
    }
}

/// A commit interval of zero writes every generation on its own, whatever K.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_zero_commit_interval_writes_every_generation_on_its_own() {
    let db = sqlite("zero.db");
    let (store, _faults) = faulty(&db).await;
    store.create_job(&new_job(SPEC)).await.expect("job");
    let commit = CommitPolicy {
        generations: 1000,
        interval: Duration::ZERO,
    };
    let (mut worker, stats, owner) = grouping_worker(&store, quick_policy(), commit);
    drain(&store, &mut worker, &owner).await;
    assert_eq!(stats.generation_commits.load(Ordering::Relaxed), 30);
}

/// A worker whose writer is often busy (another worker writing) computes on while at most
/// two generations wait; they are written once each, in order, bit for bit as without.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn generations_that_find_the_writer_busy_wait_and_change_no_bit() {
    let clean = clean_run(SPEC).await;
    let db = sqlite("busy.db");
    let (store, faults) = faulty(&db).await;
    faults.busy_tries.store(true, Ordering::SeqCst);
    let job = store.create_job(&new_job(SPEC)).await.expect("job");
    let (mut worker, stats, owner) = worker(&store, quick_policy());
    let ends = drain(&store, &mut worker, &owner).await;
    assert_eq!(ends, [TrialEnd::Completed, TrialEnd::Completed]);
    assert_same_results(&outcome(&store, job.id).await, &clean, "busy writer");
    assert_eq!(stats.generations.load(Ordering::Relaxed), 30);
    // Two busy tries in every three: most generations waited behind the writer.
    assert!(faults.busy_turned_away.load(Ordering::Relaxed) >= 15);
}

/// A trial whose every attempt panics is `failed` after `max_attempts` claims, with the
/// reason; the job fails only once no trial can still succeed, and the completed trial
/// stays queryable.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_trial_that_always_panics_fails_after_max_attempts_and_the_rest_stays() {
    let clean = clean_run(SPEC).await;
    for pipelined in [false, true] {
        let db = sqlite("panics.db");
        let (store, faults) = faulty(&db).await;
        faults.pipelined.store(pipelined, Ordering::SeqCst);
        let job = store.create_job(&new_job(SPEC)).await.expect("job");
        *faults.panic_at.lock().expect("lock") = vec![(1, 4)];
        let (mut worker, stats, owner) = worker(&store, quick_policy());
        let ends = drain(&store, &mut worker, &owner).await;
        // Trial 0 completes; trial 1 is claimed three times, first in claim order each time.
        let failed: Vec<Option<bool>> = ends
            .iter()
            .map(|end| match end {
                TrialEnd::Fatal {
                    reason,
                    trial_failed,
                } => {
                    assert!(
                        reason.contains("panicked: injected panic at trial 1 generation 4"),
                        "{reason}"
                    );
                    Some(*trial_failed)
                }
                TrialEnd::Completed => None,
                other => panic!("unexpected {other:?}"),
            })
            .collect();
        assert_eq!(
            failed,
            [None, Some(false), Some(false), Some(true)],
            "pipelined {pipelined}"
        );
        let run = outcome(&store, job.id).await;
        assert_eq!(run.job.status, JobStatus::Failed);
        let error = run.job.error.clone().unwrap_or_default();
        assert!(
            error.contains("trial 1 failed") && error.contains("injected panic"),
            "{error}"
        );
        let (done, failed) = (&run.trials[0], &run.trials[1]);
        assert_eq!(
            (done.status, done.failures, &done.error),
            (TrialStatus::Done, 0, &None)
        );
        assert_eq!((failed.status, failed.failures), (TrialStatus::Failed, 3));
        assert!(
            failed
                .error
                .as_deref()
                .unwrap_or("")
                .contains("injected panic")
        );
        // What trial 1 wrote before its panics is kept; trial 0 is the clean run's.
        assert_eq!(failed.generations_done, 4);
        assert_eq!(
            row_bits(&run.rows),
            row_bits(&clean.rows)
                .into_iter()
                .filter(|row| row.0 == 0 || row.1 < 4)
                .collect::<Vec<_>>()
        );
        assert_eq!(stats.trial_failures.load(Ordering::Relaxed), 3);
        assert_eq!(stats.trials_failed.load(Ordering::Relaxed), 1);
    }
}

/// A stored spec that no longer validates is fatal for each trial: every trial fails
/// after `max_attempts` claims (it does not loop forever), then the job.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unusable_spec_fails_each_trial_after_max_attempts_then_the_job() {
    let db = sqlite("spec.db");
    let (store, _faults) = faulty(&db).await;
    let mut bad = new_job(SPEC);
    bad.spec_json = r#"{"preset": "no-such-preset"}"#.to_string();
    let job = store.create_job(&bad).await.expect("job");
    let (mut worker, _, owner) = worker(&store, quick_policy().with_max_attempts(2));
    let ends = drain(&store, &mut worker, &owner).await;
    assert_eq!(ends.len(), 4, "two claims per trial: {ends:?}");
    let run = outcome(&store, job.id).await;
    assert_eq!(run.job.status, JobStatus::Failed);
    for trial in &run.trials {
        assert_eq!((trial.status, trial.failures), (TrialStatus::Failed, 2));
        assert!(
            trial.error.as_deref().unwrap_or("").contains("stored spec"),
            "{:?}",
            trial.error
        );
    }
}

/// A worker whose store stays unreachable past its deadline stops with an error (and its
/// process exits non-zero); the trial it held is claimable again once the store is back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_worker_whose_store_stays_unreachable_past_its_deadline_stops_with_an_error() {
    for pipelined in [false, true] {
        let db = sqlite("gone.db");
        let (store, faults) = faulty(&db).await;
        faults.pipelined.store(pipelined, Ordering::SeqCst);
        store.create_job(&new_job(SPEC)).await.expect("job");
        let policy = FailurePolicy {
            store_deadline: Duration::from_millis(300),
            ..quick_policy()
        };
        let (worker, stats, _) = worker(&store, policy);
        // Unreachable from the first write on: the worker holds a trial when it happens.
        *faults.unreachable_after_writes.lock().expect("lock") = Some(3);
        let (_keep, shutdown) = tokio::sync::watch::channel(false);
        let run = tokio::spawn(worker.run(shutdown, Arc::new(tokio::sync::Notify::new())));
        // A guard, not a timing assert: a worker that never gives up fails here.
        let ended = tokio::time::timeout(Duration::from_secs(120), run)
            .await
            .expect("the worker must give up")
            .expect("worker task");
        match ended {
            Err(WorkerError::StoreUnreachable { deadline, .. }) => {
                assert_eq!(deadline, Duration::from_millis(300));
            }
            other => panic!("pipelined {pipelined}: expected StoreUnreachable, got {other:?}"),
        }
        assert!(stats.store_retries_unreachable.load(Ordering::Relaxed) > 0);
        assert!(
            stats.degraded().is_none(),
            "the retrying ended with the worker"
        );
    }
}

/// Run one attempt of every trial that panics at generation `at`, leaving each with its
/// rows and checkpoint up to there and pending again.
async fn interrupted_job(store: &Arc<dyn Store>, faults: &Faults, at: u32) -> i64 {
    let job = store.create_job(&new_job(SPEC)).await.expect("job");
    let (mut worker, _, owner) = worker(store, quick_policy());
    let (_keep, shutdown) = tokio::sync::watch::channel(false);
    *faults.panic_at.lock().expect("lock") = vec![(0, at), (1, at)];
    // Both claimed first: a trial handed back is first in claim order again.
    let mut claims = Vec::new();
    for _ in 0..2 {
        claims.push(
            store
                .claim_trial(&owner, Duration::from_secs(30))
                .await
                .expect("claim")
                .expect("a trial"),
        );
    }
    for claim in &claims {
        let end = worker.run_claim(claim, &shutdown).await.expect("trial");
        assert!(
            matches!(
                end,
                TrialEnd::Fatal {
                    trial_failed: false,
                    ..
                }
            ),
            "{end:?}"
        );
    }
    faults.panic_at.lock().expect("lock").clear();
    job.id
}

/// Overwrite (or delete, with `None`) a trial's checkpoint, as a damaged database would.
fn poison(db: &Database, job_id: i64, trial: u32, state: Option<&str>, format: i64) {
    let path = db.url.trim_start_matches("sqlite://");
    let conn = rusqlite::Connection::open(path).expect("open");
    match state {
        Some(state) => conn.execute(
            "UPDATE checkpoints SET state = ?3, format = ?4 WHERE job_id = ?1 AND trial = ?2",
            rusqlite::params![job_id, trial, state, format],
        ),
        None => conn.execute(
            "DELETE FROM checkpoints WHERE job_id = ?1 AND trial = ?2",
            rusqlite::params![job_id, trial],
        ),
    }
    .expect("poison");
}

fn stored_checkpoint(db: &Database, job_id: i64, trial: u32) -> String {
    let path = db.url.trim_start_matches("sqlite://");
    let conn = rusqlite::Connection::open(path).expect("open");
    conn.query_row(
        "SELECT state FROM checkpoints WHERE job_id = ?1 AND trial = ?2",
        rusqlite::params![job_id, trial],
        |row| row.get(0),
    )
    .expect("checkpoint")
}

/// A checkpoint that is missing, does not parse, or is another trial's makes the worker
/// recompute the trial from its seed, check the stored rows bit for bit, and finish it
/// exactly as a clean run does.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lost_or_poisoned_checkpoint_is_recomputed_and_the_job_ends_bit_identical() {
    let clean = clean_run(SPEC).await;
    for poisoning in ["deleted", "garbage", "truncated", "the other trial's"] {
        let db = sqlite("poisoned.db");
        let (store, faults) = faulty(&db).await;
        let job_id = interrupted_job(&store, &faults, 6).await;
        let other = stored_checkpoint(&db, job_id, 0);
        let own = stored_checkpoint(&db, job_id, 1);
        match poisoning {
            "deleted" => poison(&db, job_id, 1, None, 1),
            "garbage" => poison(&db, job_id, 1, Some("{\"not\": \"a trial\"}"), 1),
            "truncated" => poison(&db, job_id, 1, Some(&own[..own.len() / 2]), 1),
            _ => poison(&db, job_id, 1, Some(&other), 1),
        }
        let (mut worker, stats, owner) = worker(&store, quick_policy());
        let ends = drain(&store, &mut worker, &owner).await;
        assert_eq!(
            ends,
            [TrialEnd::Completed, TrialEnd::Completed],
            "{poisoning}"
        );
        assert_same_results(&outcome(&store, job_id).await, &clean, poisoning);
        // Only the poisoned trial was recomputed; trial 0 resumed from its checkpoint.
        assert_eq!(
            stats.checkpoints_recomputed.load(Ordering::Relaxed),
            1,
            "{poisoning}"
        );
    }
}

/// When the recomputed generations differ from the stored rows (here: a row changed in
/// the database), the trial cannot go on: fatal for it, and it says so.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recomputed_generations_that_differ_from_the_stored_rows_are_fatal_for_the_trial() {
    let db = sqlite("tampered.db");
    let (store, faults) = faulty(&db).await;
    let job_id = interrupted_job(&store, &faults, 6).await;
    poison(&db, job_id, 1, None, 1);
    let path = db.url.trim_start_matches("sqlite://");
    rusqlite::Connection::open(path)
        .expect("open")
        .execute(
            "UPDATE generations SET mean_fitness = mean_fitness + 1e-9 \
             WHERE job_id = ?1 AND trial = 1 AND generation = 3",
            [job_id],
        )
        .expect("tamper");
    let (mut worker, _, owner) = worker(&store, quick_policy());
    drain(&store, &mut worker, &owner).await;
    let run = outcome(&store, job_id).await;
    let tampered = &run.trials[1];
    assert_eq!(tampered.status, TrialStatus::Failed);
    let error = tampered.error.as_deref().unwrap_or("");
    assert!(
        error.contains("recomputed generation 3") && error.contains("mean fitness"),
        "{error}"
    );
    assert_eq!(run.trials[0].status, TrialStatus::Done);
    assert_eq!(run.job.status, JobStatus::Failed);
}

/// A checkpoint a newer binary wrote is left alone: the trial is handed back untouched for
/// a lease (not claimable meanwhile), never failed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_checkpoint_from_a_newer_binary_is_left_alone() {
    let db = sqlite("newer.db");
    let (store, faults) = faulty(&db).await;
    let job_id = interrupted_job(&store, &faults, 6).await;
    let own = stored_checkpoint(&db, job_id, 0);
    poison(
        &db,
        job_id,
        0,
        Some("{\"a format\": \"from the future\"}"),
        2,
    );
    let (mut worker, stats, owner) = worker(&store, quick_policy());
    let ends = drain(&store, &mut worker, &owner).await;
    // Trial 0 deferred (and not claimable again for a lease), trial 1 completed.
    assert_eq!(ends, [TrialEnd::Deferred, TrialEnd::Completed]);
    assert_eq!(stats.checkpoints_deferred.load(Ordering::Relaxed), 1);
    let run = outcome(&store, job_id).await;
    assert_eq!(run.job.status, JobStatus::Running);
    let deferred = &run.trials[0];
    assert_eq!(
        (
            deferred.status,
            deferred.failures,
            deferred.lease_owner.as_deref()
        ),
        (TrialStatus::Running, 1, None),
        "one failure from the interrupted run, none for the newer checkpoint"
    );
    assert_eq!(deferred.generations_done, 6);
    assert_ne!(
        stored_checkpoint(&db, job_id, 0),
        own,
        "left as the newer binary wrote it"
    );
}

/// A job spec with fields this binary does not know (written by a newer one, in a rolling
/// upgrade) is left alone like a newer checkpoint: deferred, never failed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_spec_from_a_newer_binary_is_left_alone() {
    let db = sqlite("newer-spec.db");
    let (store, _faults) = faulty(&db).await;
    let mut newer = new_job(SPEC);
    newer.spec_json = newer
        .spec_json
        .replacen('{', r#"{"a_field_from_the_future": 1, "#, 1);
    let job = store.create_job(&newer).await.expect("job");
    let (mut worker, stats, owner) = worker(&store, quick_policy());
    let ends = drain(&store, &mut worker, &owner).await;
    assert_eq!(ends, [TrialEnd::Deferred, TrialEnd::Deferred]);
    assert_eq!(stats.checkpoints_deferred.load(Ordering::Relaxed), 2);
    let run = outcome(&store, job.id).await;
    assert_eq!(run.job.status, JobStatus::Running);
    assert!(
        run.trials
            .iter()
            .all(|t| t.failures == 0 && t.status == TrialStatus::Running)
    );
}

/// A full disk (SQLite at its page limit): the worker backs off (a bounded number of
/// tries, not a hot loop), `/healthz` says degraded and why, nothing written changes, and
/// once space returns the job completes bit-identical to a run that never met it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_backs_off_reports_degraded_and_completes_bit_identical() {
    const LONGER: &str = r#"{"preset": "profile1", "trials": 2, "seed": 5, "ga": {"generations": 60, "population": 24}}"#;
    let clean = clean_run(LONGER).await;
    let db = sqlite("full.db");
    let sqlite = Arc::new(SqliteStore::open(&db.url).await.expect("open"));
    let store: Arc<dyn Store> = sqlite.clone();
    let job = store.create_job(&new_job(LONGER)).await.expect("job");
    let (worker, stats, _) = worker(&store, FailurePolicy::default());
    let (stop, shutdown) = tokio::sync::watch::channel(false);
    let run = tokio::spawn(worker.run(shutdown, Arc::new(tokio::sync::Notify::new())));
    let generations_done =
        |trials: &[TrialRow]| -> u32 { trials.iter().map(|t| t.generations_done).sum() };
    while generations_done(&store.trials(job.id).await.expect("trials")) < 5 {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    // The disk is full: not one page more.
    let pages = sqlite.page_count().await.expect("pages");
    sqlite.limit_pages(Some(pages)).await.expect("limit");
    while stats.store_retries_full.load(Ordering::Relaxed) < 2 {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let before = outcome(&store, job.id).await;
    let retries_before = stats.store_retries_full.load(Ordering::Relaxed);
    tokio::time::sleep(Duration::from_secs(2)).await;
    let during = outcome(&store, job.id).await;
    let retries = stats.store_retries_full.load(Ordering::Relaxed) - retries_before;
    // Back-off from 50 ms doubling to 5 s: a handful of tries in 2 s (a hot loop makes
    // thousands; a loaded machine makes fewer, never more).
    assert!(retries <= 12, "{retries} tries in 2 s of full disk");
    assert_eq!(
        row_bits(&during.rows),
        row_bits(&before.rows),
        "nothing written changes"
    );
    // /healthz, as the API serves it from this process's worker counters.
    let probe = stats.clone();
    let state =
        evojump::api::AppState::new(store.clone(), None).with_health(move || probe.degraded());
    let health = get_json(evojump::api::app(state.clone()), "/healthz").await;
    assert_eq!(health["status"], "degraded", "{health}");
    assert!(
        health["reason"].as_str().unwrap_or("").contains("full"),
        "{health}"
    );
    // Space returns.
    sqlite.limit_pages(None).await.expect("lift");
    while !store
        .job(job.id)
        .await
        .expect("job")
        .expect("exists")
        .status
        .is_finished()
    {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let _ = stop.send(true);
    run.await.expect("worker task").expect("worker");
    assert_same_results(
        &outcome(&store, job.id).await,
        &clean,
        "after the full disk",
    );
    let health = get_json(evojump::api::app(state), "/healthz").await;
    assert_eq!(health["status"], "ok", "{health}");
}

async fn get_json(router: axum::Router, uri: &str) -> serde_json::Value {
    let request = axum::http::Request::get(uri)
        .body(axum::body::Body::empty())
        .expect("request");
    crate::support::api::send_to(&router, request).await.json()
}
