//! The store contract, on every backend this run can reach: SQLite always, PostgreSQL when
//! `EVOJUMP_TEST_POSTGRES` names a server (`scripts/pg-test-server start`; `.ci/run` does).
//! Claims are atomic and fenced, a lost lease writes nothing, generations are written once
//! and in order, cancellation stops writes.

use std::sync::Arc;
use std::time::Duration;

use crate::support::db::{Database, every_backend};

use evojump::ga::{GenerationRecord, Mode};
use evojump::store::{
    CancelOutcome, Claim, GenerationWrite, JobStatus, NewJob, Store, TrialFailure, TrialStatus,
    WriteOutcome,
};

struct Backend {
    store: Arc<dyn Store>,
    name: &'static str,
    /// The database's URL (for tests that look at it from a connection of their own).
    url: String,
    _database: Database,
}

async fn backends() -> Vec<Backend> {
    let mut backends = Vec::new();
    for database in every_backend("the PostgreSQL run of this store test").await {
        backends.push(Backend {
            store: evojump::store::open(&database.url)
                .await
                .unwrap_or_else(|e| panic!("open {}: {e}", database.name)),
            name: database.name,
            url: database.url.clone(),
            _database: database,
        });
    }
    backends
}

fn job(trials: u32) -> NewJob {
    NewJob {
        name: "contract".into(),
        summary: "store contract".into(),
        spec_json: "{}".into(),
        seed: 1,
        trials,
        generations: 3,
        population: 4,
    }
}

fn record(generation: u32) -> GenerationRecord {
    GenerationRecord {
        generation,
        best_fitness: 0.5 + f64::from(generation) / 10.0,
        mean_fitness: 0.25,
        worst_fitness: 0.0,
        diversity: 0.125,
        mode: Mode::Exploit,
        p_c: 0.8,
        p_m: 0.5,
        sigma: 0.08,
        best_genome: vec![0.1, std::f64::consts::PI, -1.0e-300],
        evaluations: u64::from(generation + 1) * 4,
        front_size: None,
        hypervolume: None,
    }
}

/// What a worker writes for `generation`: its row, a checkpoint naming it, the best so far.
fn generation_write(generation: u32) -> GenerationWrite {
    let record = record(generation);
    let genome = record.best_genome.clone();
    GenerationWrite {
        checkpoint_json: format!("{{\"generation\": {}}}", generation + 1),
        checkpoint_format: 1,
        best: Some((record.best_fitness, genome, generation)),
        evaluations: Some(vec![(vec![f64::from(generation)], 0.5)]),
        front: None,
        record,
    }
}

/// Write one generation through one of the store's paths, by generation modulo 3:
/// `write_generation`; where the store has an inline writer, its `write_generation` on a
/// blocking thread (as workers do), and its `try_write_generation`, retried while the
/// writer is busy (as workers do when another worker is writing). Every contract below
/// holds for all of them.
async fn write(store: &Arc<dyn Store>, claim: &Claim, generation: u32) -> WriteOutcome {
    let write = generation_write(generation);
    let lease = Duration::from_secs(30);
    let (store, claim) = (store.clone(), claim.clone());
    let outcome = match (generation % 3, store.inline_writer()) {
        (0, _) | (_, None) => store.write_generation(&claim, &write, lease).await,
        (1, Some(writer)) => {
            tokio::task::spawn_blocking(move || writer.write_generation(&claim, &write, lease))
                .await
                .expect("blocking write task")
        }
        (_, Some(writer)) => tokio::task::spawn_blocking(move || {
            loop {
                match writer.try_write_generation(&claim, &write, lease) {
                    Ok(None) => std::thread::sleep(Duration::from_millis(1)),
                    Ok(Some(outcome)) => break Ok(outcome),
                    Err(error) => break Err(error),
                }
            }
        })
        .await
        .expect("blocking write task"),
    };
    outcome.expect("write")
}

const LONG: Duration = Duration::from_secs(30);

/// A claim of `owner` with the lease [`LONG`], which must find a trial (`what` names it).
async fn claim_one(store: &Arc<dyn Store>, owner: &str, what: &str) -> Claim {
    store
        .claim_trial(owner, LONG)
        .await
        .expect("claim")
        .expect(what)
}

#[tokio::test]
async fn claims_are_exclusive_and_fenced_and_generations_are_written_once_in_order() {
    for backend in backends().await {
        let store = &backend.store;
        let created = store.create_job(&job(2)).await.expect("create");
        assert_eq!(created.status, JobStatus::Queued, "{}", backend.name);
        let a = claim_one(store, "a", "a trial").await;
        let b = claim_one(store, "b", "a trial").await;
        assert_ne!(
            (a.job_id, a.trial),
            (b.job_id, b.trial),
            "{}: one trial claimed twice",
            backend.name
        );
        assert!(
            store.claim_trial("c", LONG).await.expect("claim").is_none(),
            "{}",
            backend.name
        );
        assert_eq!(
            store.job(created.id).await.unwrap().unwrap().status,
            JobStatus::Running
        );

        assert_eq!(
            write(store, &a, 0).await,
            WriteOutcome::Written,
            "{}",
            backend.name
        );
        // The same generation again, and a gap: both refused, nothing written.
        assert_eq!(
            write(store, &a, 0).await,
            WriteOutcome::LeaseLost,
            "{}",
            backend.name
        );
        assert_eq!(
            write(store, &a, 2).await,
            WriteOutcome::LeaseLost,
            "{}",
            backend.name
        );
        assert_eq!(
            write(store, &a, 1).await,
            WriteOutcome::Written,
            "{}",
            backend.name
        );
        let rows = store
            .generations(created.id, Some(a.trial), None)
            .await
            .unwrap();
        assert_eq!(
            rows.iter().map(|r| r.record.generation).collect::<Vec<_>>(),
            [0, 1]
        );
        assert_eq!(
            rows[1].record,
            record(1),
            "{}: a generation row does not round-trip",
            backend.name
        );
        let checkpoint = store
            .checkpoint(created.id, a.trial)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            (
                checkpoint.generation,
                checkpoint.format,
                checkpoint.state.as_str()
            ),
            (2, 1, "{\"generation\": 2}"),
            "{}",
            backend.name
        );
        let after = store
            .generations(created.id, Some(a.trial), Some(0))
            .await
            .unwrap();
        assert_eq!(after.len(), 1, "{}: ?after=0", backend.name);

        // A stale attempt cannot write, heartbeat, complete or release.
        let stale = Claim {
            attempt: a.attempt + 7,
            ..a.clone()
        };
        assert_eq!(
            write(store, &stale, 2).await,
            WriteOutcome::LeaseLost,
            "{}",
            backend.name
        );
        assert!(
            !store.heartbeat(&stale, LONG).await.unwrap(),
            "{}",
            backend.name
        );
        assert_eq!(
            store.complete_trial(&stale).await.unwrap(),
            WriteOutcome::LeaseLost
        );
        store.release_trial(&stale).await.unwrap();
        assert!(
            store.heartbeat(&a, LONG).await.unwrap(),
            "{}: the real lease was released",
            backend.name
        );

        assert_eq!(write(store, &a, 2).await, WriteOutcome::Written);
        assert_eq!(
            store.complete_trial(&a).await.unwrap(),
            WriteOutcome::Written
        );
        for g in 0..3 {
            assert_eq!(write(store, &b, g).await, WriteOutcome::Written);
        }
        assert_eq!(
            store.complete_trial(&b).await.unwrap(),
            WriteOutcome::Written
        );
        let done = store.job(created.id).await.unwrap().unwrap();
        assert_eq!(
            done.status,
            JobStatus::Done,
            "{}: the last trial did not finish the job",
            backend.name
        );
        let trials = store.trials(created.id).await.unwrap();
        assert!(
            trials
                .iter()
                .all(|t| t.status == TrialStatus::Done && t.generations_done == 3)
        );
        assert_eq!(
            trials[0].best_genome.as_deref(),
            Some(&record(2).best_genome[..])
        );
        assert_eq!(
            store.cancel_job(created.id).await.unwrap(),
            CancelOutcome::AlreadyFinished(JobStatus::Done)
        );
    }
}

#[tokio::test]
async fn an_expired_lease_is_taken_over_and_the_old_owner_is_fenced_out() {
    for backend in backends().await {
        let store = &backend.store;
        let created = store.create_job(&job(1)).await.expect("create");
        // Leases long enough to hold however loaded the machine is, and one that has
        // already run out: no test here depends on how fast it runs.
        let old = claim_one(store, "old", "a trial").await;
        assert_eq!(write(store, &old, 0).await, WriteOutcome::Written);
        assert!(
            store.claim_trial("new", LONG).await.unwrap().is_none(),
            "{}: stolen early",
            backend.name
        );
        // A heartbeat of a zero lease sets the expiry to now; a few ms later it is past.
        assert!(store.heartbeat(&old, Duration::ZERO).await.unwrap());
        tokio::time::sleep(Duration::from_millis(5)).await;
        let new = claim_one(store, "new", "takeover").await;
        assert_eq!((new.job_id, new.trial), (old.job_id, old.trial));
        assert_eq!(new.attempt, old.attempt + 1, "{}", backend.name);
        assert_eq!(
            write(store, &old, 1).await,
            WriteOutcome::LeaseLost,
            "{}: stale write",
            backend.name
        );
        assert!(!store.heartbeat(&old, LONG).await.unwrap());
        assert_eq!(
            write(store, &new, 1).await,
            WriteOutcome::Written,
            "{}",
            backend.name
        );
        let trials = store.trials(created.id).await.unwrap();
        assert_eq!(
            (trials[0].attempt, trials[0].generations_done),
            (new.attempt, 2)
        );
        assert_eq!(trials[0].lease_owner.as_deref(), Some("new"));
    }
}

#[tokio::test]
async fn cancelling_stops_writes_and_releasing_makes_a_trial_claimable_again() {
    for backend in backends().await {
        let store = &backend.store;
        let first = store.create_job(&job(1)).await.expect("create");
        let claim = claim_one(store, "w", "a trial").await;
        store.release_trial(&claim).await.unwrap();
        let again = claim_one(store, "w2", "released trial").await;
        assert_eq!(
            (again.trial, again.attempt),
            (claim.trial, claim.attempt + 1)
        );
        assert_eq!(
            store.cancel_job(first.id).await.unwrap(),
            CancelOutcome::Cancelled
        );
        assert_eq!(
            write(store, &again, 0).await,
            WriteOutcome::Cancelled,
            "{}",
            backend.name
        );
        assert_eq!(
            store.cancel_job(first.id).await.unwrap(),
            CancelOutcome::AlreadyFinished(JobStatus::Cancelled)
        );
        assert_eq!(
            store.cancel_job(first.id + 1000).await.unwrap(),
            CancelOutcome::NotFound
        );
        assert!(
            store.claim_trial("w3", LONG).await.unwrap().is_none(),
            "{}: a cancelled job's trial was claimed",
            backend.name
        );
        let (jobs, total) = store
            .list_jobs(Some(JobStatus::Cancelled), 10, 0)
            .await
            .unwrap();
        assert_eq!((jobs.len(), total), (1, 1));
        store
            .fail_job(first.id, "ignored: already finished")
            .await
            .unwrap();
        assert_eq!(
            store.job(first.id).await.unwrap().unwrap().status,
            JobStatus::Cancelled
        );
        let stats = store.stats().await.unwrap();
        assert!(
            stats.jobs.contains(&(JobStatus::Cancelled, 1)),
            "{}: {stats:?}",
            backend.name
        );
    }
}

/// A fatal end of a claim is counted on the trial; the last allowed one fails it, and
/// the job ends `failed` (naming the trial and its reason) only once no trial is pending
/// or running, keeping its completed trials; a deferred trial is not claimable for its
/// delay.
#[tokio::test]
async fn failed_trials_are_counted_and_end_their_job_only_when_no_trial_can_succeed() {
    for backend in backends().await {
        let (store, name) = (&backend.store, backend.name);
        let created = store.create_job(&job(2)).await.expect("create");
        let first = claim_one(store, "w", "trial 0").await;
        assert_eq!(
            store.fail_trial(&first, "boom", 2).await.unwrap(),
            TrialFailure::Retry(1),
            "{name}"
        );
        // A stale claim records nothing.
        assert_eq!(
            store.fail_trial(&first, "stale", 2).await.unwrap(),
            TrialFailure::LeaseLost,
            "{name}"
        );
        let again = claim_one(store, "w", "trial 0 again").await;
        assert_eq!((again.trial, again.attempt), (0, 2), "{name}");
        assert_eq!(
            store.fail_trial(&again, "boom twice", 2).await.unwrap(),
            TrialFailure::Failed,
            "{name}"
        );
        let job_row = store.job(created.id).await.unwrap().unwrap();
        assert_eq!(
            job_row.status,
            JobStatus::Running,
            "{name}: trial 1 can still succeed"
        );
        let second = claim_one(store, "w", "trial 1").await;
        assert_eq!(second.trial, 1, "{name}: a failed trial is not claimed");
        for generation in 0..3 {
            assert_eq!(
                write(store, &second, generation).await,
                WriteOutcome::Written
            );
        }
        assert_eq!(
            store.complete_trial(&second).await.unwrap(),
            WriteOutcome::Written
        );
        let job_row = store.job(created.id).await.unwrap().unwrap();
        assert_eq!(job_row.status, JobStatus::Failed, "{name}");
        let error = job_row.error.unwrap_or_default();
        assert!(
            error.contains("trial 0 failed: boom twice") && error.contains("1 of 2"),
            "{name}: {error}"
        );
        let trials = store.trials(created.id).await.unwrap();
        assert_eq!(
            (
                trials[0].status,
                trials[0].failures,
                trials[0].error.as_deref()
            ),
            (TrialStatus::Failed, 2, Some("boom twice")),
            "{name}"
        );
        assert_eq!(
            (trials[1].status, trials[1].generations_done),
            (TrialStatus::Done, 3)
        );
        assert_eq!(
            store
                .generations(created.id, Some(1), None)
                .await
                .unwrap()
                .len(),
            3
        );

        // Deferred: handed back, but not claimable until the delay is over.
        let other = store.create_job(&job(1)).await.expect("create");
        let claim = claim_one(store, "w", "a trial").await;
        assert_eq!(claim.job_id, other.id);
        store.defer_trial(&claim, LONG).await.unwrap();
        assert!(
            store.claim_trial("w", LONG).await.unwrap().is_none(),
            "{name}"
        );
        let trial = &store.trials(other.id).await.unwrap()[0];
        assert_eq!(
            (trial.status, trial.lease_owner.as_deref()),
            (TrialStatus::Running, None)
        );
        store.defer_trial(&claim, Duration::ZERO).await.unwrap();
        tokio::time::sleep(Duration::from_millis(5)).await;
        let again = claim_one(store, "w", "claimable again").await;
        assert_eq!((again.trial, again.attempt), (0, 2), "{name}");
    }
}

/// Cancels race trials that complete, claims and generation writes, on every backend:
/// no deadlock (PostgreSQL would abort one side with 40P01), no error at all, and each job
/// ends consistent — cancelled with no trial running, or done with every trial done.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn cancels_racing_completing_trials_never_deadlock_or_fail() {
    for backend in backends().await {
        let (store, name) = (&backend.store, backend.name);
        for round in 0..20 {
            let trials = 8;
            let created = store.create_job(&job(trials)).await.expect("create");
            let mut claims = Vec::new();
            for _ in 0..trials - 1 {
                let claim = claim_one(store, "w", "a trial").await;
                for generation in 0..3 {
                    write(store, &claim, generation).await;
                }
                claims.push(claim);
            }
            // The last trial stays pending: a claim races the cancel too.
            let mut tasks = tokio::task::JoinSet::new();
            for claim in claims {
                let store = store.clone();
                tasks.spawn(async move { store.complete_trial(&claim).await.map(|_| ()) });
            }
            for _ in 0..2 {
                let cancel = store.clone();
                let id = created.id;
                tasks.spawn(async move { cancel.cancel_job(id).await.map(|_| ()) });
            }
            let claimer = store.clone();
            tasks.spawn(async move { claimer.claim_trial("late", LONG).await.map(|_| ()) });
            while let Some(result) = tasks.join_next().await {
                result
                    .expect("task")
                    .unwrap_or_else(|e| panic!("{name}, round {round}: {e}"));
            }
            let job_row = store.job(created.id).await.unwrap().unwrap();
            let trials = store.trials(created.id).await.unwrap();
            match job_row.status {
                JobStatus::Cancelled => assert!(
                    trials
                        .iter()
                        .all(|t| matches!(t.status, TrialStatus::Done | TrialStatus::Cancelled)),
                    "{name}: {trials:?}"
                ),
                other => panic!(
                    "{name}, round {round}: the cancel must win or the job stay open, got {other:?}"
                ),
            }
        }
    }
}

/// PostgreSQL's lock order, seen from outside: while another transaction holds a job's
/// row, a completion (or a trial's failure) of one of its trials waits for it without
/// having locked the trial's row — so a cancel, which locks the job and then its trials,
/// can never wait for it in turn. (Taking the trial first, as before, deadlocked.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn postgres_locks_a_job_row_before_its_trial_rows() {
    use sqlx::Connection;
    let Some(backend) = backends().await.into_iter().find(|b| b.name == "postgres") else {
        return; // backends() said "skipped"
    };
    let store = &backend.store;
    for failing in [false, true] {
        let created = store.create_job(&job(2)).await.expect("create");
        let claim = claim_one(store, "w", "a trial").await;
        for generation in 0..3 {
            write(store, &claim, generation).await;
        }
        let mut holder = sqlx::PgConnection::connect(&backend.url)
            .await
            .expect("connect");
        sqlx::query("BEGIN")
            .execute(&mut holder)
            .await
            .expect("begin");
        sqlx::query("SELECT id FROM jobs WHERE id = $1 FOR UPDATE")
            .bind(created.id)
            .execute(&mut holder)
            .await
            .expect("lock the job");
        let (store2, claim2) = (store.clone(), claim.clone());
        let finishing = tokio::spawn(async move {
            if failing {
                store2.fail_trial(&claim2, "boom", 3).await.map(|_| ())
            } else {
                store2.complete_trial(&claim2).await.map(|_| ())
            }
        });
        // Give it time to get as far as it can; however little it gets, the check below
        // cannot fail for a store that keeps the order.
        tokio::time::sleep(Duration::from_millis(300)).await;
        let mut probe = sqlx::PgConnection::connect(&backend.url)
            .await
            .expect("connect");
        let trial_free = sqlx::query(
            "SELECT trial FROM trials WHERE job_id = $1 AND trial = $2 FOR UPDATE NOWAIT",
        )
        .bind(created.id)
        .bind(i64::from(claim.trial))
        .execute(&mut probe)
        .await;
        assert!(
            trial_free.is_ok(),
            "failing {failing}: the trial row was locked before the job row: {trial_free:?}"
        );
        sqlx::query("ROLLBACK")
            .execute(&mut holder)
            .await
            .expect("release");
        finishing
            .await
            .expect("task")
            .expect("finishes once the job row is free");
    }
}

#[tokio::test]
async fn recorded_evaluations_are_written_with_their_generation_or_not_at_all() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("evaluations.db");
    let store = evojump::store::open(&format!("sqlite://{}", path.display()))
        .await
        .expect("open SQLite");
    store.create_job(&job(1)).await.expect("create");
    let claim = claim_one(&store, "a", "a trial").await;
    let evaluated: Vec<(Vec<f64>, f64)> = (0..1500)
        .map(|i| (vec![f64::from(i), -0.5], f64::from(i) / 1500.0))
        .collect();
    let write_with = |generation: u32| {
        let record = record(generation);
        let evaluated = evaluated.clone();
        let store = store.clone();
        let claim = claim.clone();
        async move {
            let write = GenerationWrite {
                record,
                checkpoint_json: "{}".into(),
                checkpoint_format: 1,
                best: None,
                evaluations: Some(evaluated),
                front: None,
            };
            store
                .write_generation(&claim, &write, LONG)
                .await
                .expect("write")
        }
    };
    assert_eq!(write_with(0).await, WriteOutcome::Written);
    // Generation 0 again is fenced off: its evaluations are not written twice.
    assert_eq!(write_with(0).await, WriteOutcome::LeaseLost);
    assert_eq!(write_with(1).await, WriteOutcome::Written);
    let generations = store
        .generations(claim.job_id, Some(claim.trial), None)
        .await
        .unwrap();
    assert_eq!(generations.len(), 2);

    let pool = sqlx::SqlitePool::connect(&format!("sqlite://{}", path.display()))
        .await
        .expect("read the file");
    let counts: Vec<(i64, i64, f64)> = sqlx::query_as(
        "SELECT generation, COUNT(*), SUM(fitness) FROM evaluations GROUP BY generation ORDER BY generation",
    )
    .fetch_all(&pool)
    .await
    .expect("count");
    let sum: f64 = evaluated.iter().map(|(_, f)| f).sum();
    assert_eq!(counts.len(), 2, "{counts:?}");
    for (generation, (g, count, total)) in counts.into_iter().enumerate() {
        assert_eq!(g, generation as i64);
        assert_eq!(count, 1500);
        assert!((total - sum).abs() < 1e-9, "{total} vs {sum}");
    }
}

/// The SQLite store opens one file through two drivers (the sqlx pool and the rusqlite
/// writer). That is safe only while both link the same SQLite library: with two copies in
/// one process, one copy closing its file would drop the other's POSIX locks.
#[test]
fn both_sqlite_drivers_link_one_sqlite_library() {
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.lock"))
        .expect("Cargo.lock");
    let copies = lock
        .lines()
        .filter(|line| *line == "name = \"libsqlite3-sys\"")
        .count();
    assert_eq!(
        copies, 1,
        "Cargo.lock holds {copies} versions of libsqlite3-sys"
    );
}

/// A two-objective job's rows: each generation's front size and hypervolume, the trial's
/// latest hypervolume, and its front, replaced by the generation that changed it and left
/// alone by one that did not, and never by a refused write.
#[tokio::test]
async fn pareto_fronts_are_written_with_their_generation() {
    use evojump::ga::FrontPoint;
    for backend in backends().await {
        let store = &backend.store;
        let created = store.create_job(&job(1)).await.expect("create");
        let claim = claim_one(store, "a", "a trial").await;
        let point = |g: f64, generation: u32| FrontPoint {
            genome: vec![g, 1.0 / 3.0],
            fitness: 0.5 + g,
            cost: 10.0 + g,
            generation,
        };
        let write_front = |generation: u32, front: Option<Vec<FrontPoint>>| {
            let mut record = record(generation);
            record.front_size = Some(generation + 1);
            record.hypervolume = Some(f64::from(generation) + 0.25);
            GenerationWrite {
                checkpoint_json: "{}".into(),
                checkpoint_format: 1,
                best: None,
                evaluations: None,
                front,
                record,
            }
        };
        let fronts = [
            Some(vec![point(0.0, 0), point(1.0, 0)]),
            None,
            Some(vec![point(0.5, 2)]),
        ];
        for (generation, front) in fronts.into_iter().enumerate() {
            let write = write_front(generation as u32, front);
            assert_eq!(
                store.write_generation(&claim, &write, LONG).await.unwrap(),
                WriteOutcome::Written,
                "{}",
                backend.name
            );
            let stored = store.front_points(created.id).await.unwrap();
            let expected = match generation {
                0 | 1 => vec![(0, point(0.0, 0)), (0, point(1.0, 0))],
                _ => vec![(0, point(0.5, 2))],
            };
            assert_eq!(
                stored, expected,
                "{} after generation {generation}",
                backend.name
            );
        }
        // A refused write (generation 1 again) replaces nothing.
        let refused = write_front(1, Some(vec![]));
        assert_eq!(
            store
                .write_generation(&claim, &refused, LONG)
                .await
                .unwrap(),
            WriteOutcome::LeaseLost
        );
        assert_eq!(store.front_points(created.id).await.unwrap().len(), 1);
        let rows = store.generations(created.id, None, None).await.unwrap();
        let stats: Vec<_> = rows
            .iter()
            .map(|r| (r.record.front_size, r.record.hypervolume))
            .collect();
        assert_eq!(
            stats,
            [
                (Some(1), Some(0.25)),
                (Some(2), Some(1.25)),
                (Some(3), Some(2.25))
            ],
            "{}",
            backend.name
        );
        let trials = store.trials(created.id).await.unwrap();
        assert_eq!(trials[0].hypervolume, Some(2.25), "{}", backend.name);
        let series = store
            .series(created.id, evojump::store::Series::Hypervolume, 2, 2)
            .await
            .unwrap();
        assert_eq!(
            series,
            [(0, 0, 4, 0.25), (0, 2, 12, 2.25)],
            "{}",
            backend.name
        );
    }
}

/// Generations `range` as one group, through the store's async path or, where it has
/// one, its inline writer on a blocking thread (as workers write them).
async fn write_group(
    store: &Arc<dyn Store>,
    claim: &Claim,
    generations: std::ops::Range<u32>,
    inline: bool,
) -> Result<WriteOutcome, evojump::store::StoreError> {
    let writes: Vec<GenerationWrite> = generations.map(generation_write).collect();
    match store.inline_writer().filter(|_| inline) {
        Some(writer) => {
            let claim = claim.clone();
            tokio::task::spawn_blocking(move || writer.write_generations(&claim, &writes, LONG))
                .await
                .expect("blocking write task")
        }
        None => store.write_generations(claim, &writes, LONG).await,
    }
}

/// What a trial's writes left: its rows, its row in `trials` (best, progress, count) and
/// its checkpoint.
async fn written(
    store: &Arc<dyn Store>,
    job_id: i64,
) -> (
    Vec<GenerationRecord>,
    (u32, u64, Option<f64>, Option<u32>),
    Option<(u32, String)>,
) {
    let rows = store.generations(job_id, None, None).await.expect("rows");
    let trials = store.trials(job_id).await.expect("trials");
    let trial = &trials[0];
    let checkpoint = store.checkpoint(job_id, 0).await.expect("checkpoint");
    (
        rows.into_iter().map(|row| row.record).collect(),
        (
            trial.generations_done,
            trial.evaluations,
            trial.best_fitness,
            trial.best_generation,
        ),
        checkpoint.map(|c| (c.generation, c.state)),
    )
}

/// Group commit: consecutive generations written as one group leave exactly what writing
/// them one by one leaves (rows, the trial's best and progress, the last checkpoint, the
/// recorded evaluations), and a refused group — a lost lease, a cancelled job, a group
/// that does not start at the next generation or is not consecutive — writes none of its
/// generations.
#[tokio::test]
async fn a_group_of_generations_writes_what_one_by_one_writes_and_a_refused_group_nothing() {
    for backend in backends().await {
        let (store, name) = (&backend.store, backend.name);
        let single = store.create_job(&job(1)).await.expect("create");
        let claim = claim_one(store, "one", "a trial").await;
        for generation in 0..5 {
            assert_eq!(
                write(store, &claim, generation).await,
                WriteOutcome::Written
            );
        }
        let grouped = store.create_job(&job(1)).await.expect("create");
        let claim = claim_one(store, "group", "a trial").await;
        assert_eq!(claim.job_id, grouped.id, "{name}");
        let group = write_group(store, &claim, 0..2, false)
            .await
            .expect("write");
        assert_eq!(group, WriteOutcome::Written, "{name}");
        let group = write_group(store, &claim, 2..5, true).await.expect("write");
        assert_eq!(group, WriteOutcome::Written, "{name}");
        let expected = written(store, single.id).await;
        assert_eq!(
            written(store, grouped.id).await,
            expected,
            "{name}: one by one"
        );
        let evaluations = count_evaluations(&backend.url, grouped.id).await;
        assert_eq!(evaluations, 5, "{name}: every generation's evaluations");

        // Refused groups change nothing.
        for (range, what) in [
            (4..6, "a group overlapping the written rows"),
            (6..8, "a group skipping one"),
        ] {
            let outcome = write_group(store, &claim, range, true)
                .await
                .expect("write");
            assert_eq!(outcome, WriteOutcome::LeaseLost, "{name}: {what}");
            assert_eq!(written(store, grouped.id).await, expected, "{name}: {what}");
        }
        let gappy: Vec<GenerationWrite> = [5, 7].into_iter().map(generation_write).collect();
        assert!(
            store.write_generations(&claim, &gappy, LONG).await.is_err(),
            "{name}: a group that is not consecutive is an error"
        );
        assert_eq!(
            written(store, grouped.id).await,
            expected,
            "{name}: not consecutive"
        );
        // The lease handed back and taken again: the old claim's group is fenced out whole.
        store.release_trial(&claim).await.expect("release");
        let taken = claim_one(store, "other", "a trial").await;
        assert_eq!(taken.job_id, grouped.id, "{name}");
        let outcome = write_group(store, &claim, 5..8, false)
            .await
            .expect("write");
        assert_eq!(outcome, WriteOutcome::LeaseLost, "{name}: the old claim");
        assert_eq!(
            written(store, grouped.id).await,
            expected,
            "{name}: the old claim"
        );
        let evaluations = count_evaluations(&backend.url, grouped.id).await;
        assert_eq!(evaluations, 5, "{name}: no evaluations of a refused group");
        // A cancelled job refuses the live claim's group, whole.
        assert_eq!(
            store.cancel_job(grouped.id).await.expect("cancel"),
            CancelOutcome::Cancelled
        );
        let outcome = write_group(store, &taken, 5..8, true).await.expect("write");
        assert_eq!(outcome, WriteOutcome::Cancelled, "{name}: a cancelled job");
        let rows = store
            .generations(grouped.id, None, None)
            .await
            .expect("rows");
        assert_eq!(rows.len(), 5, "{name}: nothing of the cancelled group");
    }
}

/// Rows of the `evaluations` table of a job, read over a connection of the test's own.
async fn count_evaluations(url: &str, job_id: i64) -> i64 {
    use sqlx::Connection;
    if url.starts_with("sqlite:") {
        let mut connection = sqlx::SqliteConnection::connect(url).await.expect("connect");
        sqlx::query_scalar("SELECT COUNT(*) FROM evaluations WHERE job_id = ?1")
            .bind(job_id)
            .fetch_one(&mut connection)
            .await
            .expect("count")
    } else {
        let mut connection = sqlx::PgConnection::connect(url).await.expect("connect");
        sqlx::query_scalar("SELECT COUNT(*) FROM evaluations WHERE job_id = $1")
            .bind(job_id)
            .fetch_one(&mut connection)
            .await
            .expect("count")
    }
}
