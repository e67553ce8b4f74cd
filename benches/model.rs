//! Cost of one simulated jump (the GA's unit of work) and of a batch of jumps on 1 and 2
//! threads.
//!
//! Run: `cargo bench --bench model -- --warm-up-time 1 --measurement-time 3`.
//! `jump/<preset>` reports the time of one `model::simulate` (validation + stance: one jump on
//! its own, scalar) and, as its throughput, integration steps per second; `lanes/<preset>/<w>`
//! the same for 64 copies through `simulate_batch` at lane width `auto` (AVX-512: 8, AVX2: 4),
//! `four` and `scalar`, and `lanes/<preset>/mechanical` at width `auto` without the electrical
//! totals (what a height-only search simulates; `auto` over it is their cost);
//! `batch/threads/<n>` reports jumps per second of GA-like chunks of 64 mixed genomes through
//! `simulate_batch` on n threads.

use std::hint::black_box;

use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use evojump::model::params::DT;
use evojump::model::{
    Genome, Lanes, Leg, Variant, simulate, simulate_batch, simulate_batch_mechanical_with,
    simulate_batch_with,
};
use evojump::problem::published;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The four published genomes (`docs/model.md`, "How faithful").
fn presets() -> [(&'static str, Genome); 4] {
    published::NAMES.map(|name| {
        let genome = published::genome(name).expect("every published name has a genome");
        (name, genome)
    })
}

/// Number of Euler steps a jump visits: k = 0 … t_end/Δt.
fn steps_of(genome: &Genome) -> u64 {
    let jump = simulate(genome, Variant::Default).expect("preset genomes are valid");
    (jump.end_time_s / DT).round() as u64 + 1
}

fn bench_jump(c: &mut Criterion) {
    let mut group = c.benchmark_group("jump");
    for (name, genome) in presets() {
        let steps = steps_of(&genome);
        eprintln!("jump/{name}: {steps} integration steps");
        group.throughput(Throughput::Elements(steps));
        group.bench_function(name, |b| {
            b.iter(|| simulate(black_box(&genome), Variant::Default))
        });
    }
    group.finish();
}

/// The batch kernel: 64 copies of each preset through `simulate_batch` (four AVX2 lanes where
/// the CPU has them), reported per jump and, as throughput, integration steps per second.
fn bench_lanes(c: &mut Criterion) {
    const COPIES: usize = 64;
    let mut group = c.benchmark_group("lanes");
    for (name, genome) in presets() {
        let steps = steps_of(&genome) * COPIES as u64;
        let legs: Vec<Leg> = (0..COPIES)
            .map(|_| Leg::new(&genome, Variant::Default).expect("preset genomes are valid"))
            .collect();
        group.throughput(Throughput::Elements(steps));
        for (lanes, label) in [
            (Lanes::Auto, "auto"),
            (Lanes::Four, "four"),
            (Lanes::Scalar, "scalar"),
        ] {
            group.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| simulate_batch_with(black_box(&legs), lanes))
            });
        }
        // The same without the electrical totals (a height-only search): their cost is the
        // ratio of `auto` to this, in one run.
        group.bench_function(format!("{name}/mechanical"), |b| {
            b.iter(|| simulate_batch_mechanical_with(black_box(&legs), Lanes::Auto))
        });
    }
    group.finish();
}

/// A GA-like batch: random genomes from Table II/V's ranges (y_b0 only where the leg is
/// valid), both hip types, 0–4 steps per motor, interleaved with the presets. Deterministic.
fn mixed_genomes(count: usize) -> Vec<Genome> {
    let mut rng = ChaCha8Rng::seed_from_u64(20_240_611);
    let presets = presets();
    (0..count)
        .map(|index| {
            if index % 10 == 0 {
                return presets[(index / 10) % presets.len()].1.clone();
            }
            let mut profile = |lo: f64, hi: f64| {
                let steps = rng.random_range(0..=4usize);
                let currents = (0..=steps).map(|_| rng.random_range(lo..=hi)).collect();
                let times = (0..steps).map(|_| rng.random_range(0.01..=0.75)).collect();
                (currents, times)
            };
            let (i_h, t_h) = profile(-7.5, 2.0);
            let (i_k, t_k) = profile(-2.0, 12.0);
            Genome {
                y_b0: rng.random_range(0.01..=0.27),
                x_f0: 0.0,
                i_h: Some(i_h),
                t_h,
                i_k: Some(i_k),
                t_k,
                rho: rng.random_range(0..=1u8),
                n_h: rng.random_range(5.0..=1000.0),
                n_k: rng.random_range(5.0..=1000.0),
                k_t: rng.random_range(1.0..=500.0),
                k_s: rng.random_range(1.0..=500.0),
                robot: None,
            }
        })
        .collect()
}

/// What the GA does with a chunk of genomes: validate, simulate as one batch (vector lanes).
fn fitness_of_chunk(genomes: &[Genome]) -> Vec<f64> {
    let legs: Vec<Leg> = genomes
        .iter()
        .filter_map(|genome| Leg::new(genome, Variant::Default).ok())
        .collect();
    simulate_batch(&legs)
        .iter()
        .map(|jump| jump.fitness(false))
        .collect()
}

fn bench_batch(c: &mut Criterion) {
    const BATCH: usize = 2000;
    let genomes = mixed_genomes(BATCH);
    let total_steps: u64 = genomes.iter().map(steps_of).sum();
    eprintln!(
        "batch: {BATCH} genomes, {total_steps} integration steps ({:.0} per jump)",
        total_steps as f64 / BATCH as f64
    );
    let mut group = c.benchmark_group("batch");
    group.sample_size(10).sampling_mode(SamplingMode::Flat);
    group.throughput(Throughput::Elements(BATCH as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        group.bench_with_input(
            BenchmarkId::new("threads", threads),
            &genomes,
            |b, genomes| {
                b.iter(|| {
                    pool.install(|| {
                        genomes
                            .par_chunks(64)
                            .flat_map_iter(fitness_of_chunk)
                            .collect::<Vec<f64>>()
                    })
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, bench_jump, bench_lanes, bench_batch);
criterion_main!(benches);
