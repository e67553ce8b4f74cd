//! Cost of one generation's write as a worker makes it: the checkpoint's serialisation and
//! the fenced SQLite transaction (row, checkpoint, trial's best) through
//! the store's inline writer (`InlineWriter::write_generation`), on a real profile1 population halfway through a trial.
//!
//! Run: `cargo bench --bench store -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use evojump::ga::Optimiser;
use evojump::problem::JobRequest;
use evojump::store::NewJob;

fn generation_write(c: &mut Criterion) {
    let spec = JobRequest {
        preset: Some("profile1".into()),
        ..JobRequest::default()
    }
    .validate(1)
    .expect("profile1 validates");
    let ga = Optimiser::new(spec.optimiser, spec.problem.bounds())
        .expect("GA")
        .sequential();
    // The write of generation 100: a population halfway through a trial, as compressible as
    // a typical checkpoint (the first generations' are larger, the last ones' smaller).
    let mut state = ga.start(1, 0);
    for _ in 0..100 {
        state = evojump::worker::compute(&spec, &ga, &spec.problem, state)
            .expect("a generation")
            .state;
    }
    let computed =
        evojump::worker::compute(&spec, &ga, &spec.problem, state).expect("generation 100");
    eprintln!(
        "checkpoint of generation 100: {} bytes",
        computed.write.checkpoint_json.len()
    );

    c.bench_function("checkpoint/serialise", |b| {
        b.iter(|| serde_json::to_string(black_box(&computed.state)).expect("serialises"))
    });

    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    let dir = tempfile::tempdir().expect("temp dir");
    let url = format!("sqlite://{}", dir.path().join("bench.db").display());
    let store = runtime
        .block_on(evojump::store::open(&url))
        .expect("open SQLite");
    let job = NewJob {
        name: "bench".into(),
        summary: "bench".into(),
        spec_json: "{}".into(),
        seed: 1,
        trials: 1,
        generations: u32::MAX,
        population: 150,
    };
    let lease = Duration::from_secs(600);
    let claim = runtime.block_on(async {
        store.create_job(&job).await.expect("job");
        store
            .claim_trial("bench", lease)
            .await
            .expect("claim")
            .expect("a trial")
    });
    let writer = store.inline_writer().expect("SQLite writes inline");
    let mut write = computed.write;
    let mut generation = 0;
    c.bench_function("generation_write/sqlite", |b| {
        b.iter_custom(|iterations| {
            let started = Instant::now();
            for _ in 0..iterations {
                write.record.generation = generation;
                let outcome = writer
                    .write_generation(&claim, &write, lease)
                    .expect("write");
                assert_eq!(outcome, evojump::store::WriteOutcome::Written);
                generation += 1;
            }
            started.elapsed()
        })
    });
}

criterion_group!(benches, generation_write);
criterion_main!(benches);
