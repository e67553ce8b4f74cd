//! Evaluating a batch of individuals, shared by every optimiser: the genomes of unknown
//! fitness scored in parallel chunks (or as one batch), gathered in index order, and what a
//! generation record says of the scores.

use rayon::prelude::*;

use super::{Fitness, Individual, Score};

/// Smallest batch the parallel GA hands one task: enough for a vector evaluator to keep its
/// lanes full.
const MIN_BATCH: usize = 32;

/// Evaluate every individual of `population` whose fitness is unknown, in parallel chunks
/// of at least [`MIN_BATCH`] on rayon or as one batch; results are gathered in index order,
/// so the thread count cannot change them. NaN becomes −∞. Returns how many were simulated.
pub(super) fn evaluate<F>(population: &mut [Individual], fitness: &F, parallel: bool) -> u64
where
    F: Fitness + ?Sized,
{
    evaluate_scores(population, fitness, parallel, false)
}

/// [`evaluate`], keeping each individual's cost too when `with_cost` (a two-objective
/// search; NaN becomes +∞).
pub(super) fn evaluate_scores<F>(
    population: &mut [Individual],
    fitness: &F,
    parallel: bool,
    with_cost: bool,
) -> u64
where
    F: Fitness + ?Sized,
{
    score_into(population, fitness, parallel, with_cost, with_cost).0
}

/// [`evaluate`], also returning each individual's behaviour ([`Score::behaviour`]; NaN for
/// one whose fitness was already known): what MAP-Elites files them by.
pub(super) fn evaluate_behaviours<F>(
    population: &mut [Individual],
    fitness: &F,
    parallel: bool,
) -> (u64, Vec<f64>)
where
    F: Fitness + ?Sized,
{
    score_into(population, fitness, parallel, false, true)
}

/// Score the individuals of unknown fitness (with [`Fitness::score_batch`] when `scored`,
/// else [`Fitness::fitness_batch`]), keep their costs when `with_cost`, and return how many
/// were simulated with every individual's behaviour.
fn score_into<F>(
    population: &mut [Individual],
    fitness: &F,
    parallel: bool,
    with_cost: bool,
    scored: bool,
) -> (u64, Vec<f64>)
where
    F: Fitness + ?Sized,
{
    let pending: Vec<usize> = (0..population.len())
        .filter(|&i| population[i].fitness.is_none())
        .collect();
    let genomes: Vec<&[f64]> = pending
        .iter()
        .map(|&i| population[i].genome.as_slice())
        .collect();
    let batch = |chunk: &[&[f64]]| -> Vec<Score> {
        if scored {
            fitness.score_batch(chunk)
        } else {
            fitness
                .fitness_batch(chunk)
                .into_iter()
                .map(Score::of)
                .collect()
        }
    };
    let scores: Vec<Score> = if parallel {
        let size = MIN_BATCH.max(genomes.len().div_ceil(rayon::current_num_threads()));
        genomes.par_chunks(size).flat_map_iter(batch).collect()
    } else {
        batch(&genomes)
    };
    assert_eq!(
        scores.len(),
        genomes.len(),
        "a fitness batch returned the wrong count"
    );
    let mut behaviours = vec![f64::NAN; population.len()];
    for (&i, score) in pending.iter().zip(scores) {
        behaviours[i] = score.behaviour;
        population[i].fitness = Some(if score.fitness.is_nan() {
            f64::NEG_INFINITY
        } else {
            score.fitness
        });
        population[i].cost = with_cost.then_some(if score.cost.is_nan() {
            f64::INFINITY
        } else {
            score.cost
        });
    }
    (pending.len() as u64, behaviours)
}

/// An evaluated batch's scores (an unevaluated or NaN individual scores −∞) and the
/// (genome, score) pairs a generation reports as evaluated.
pub(super) fn scored(population: &[Individual]) -> (Vec<f64>, Vec<(Vec<f64>, f64)>) {
    let scores: Vec<f64> = population
        .iter()
        .map(|i| i.fitness.unwrap_or(f64::NEG_INFINITY))
        .collect();
    let evaluated = population
        .iter()
        .zip(&scores)
        .map(|(i, &f)| (i.genome.clone(), f))
        .collect();
    (scores, evaluated)
}

/// Best, mean (of the finite values; −∞ if none) and worst of fitnesses, and the index of
/// the first best.
pub(super) fn summarise(fitnesses: &[f64]) -> (usize, f64, f64, f64) {
    let mut best_index = 0;
    let mut worst = f64::INFINITY;
    for (i, &f) in fitnesses.iter().enumerate() {
        if f > fitnesses[best_index] {
            best_index = i;
        }
        worst = worst.min(f);
    }
    let mean = mean_of_finite(fitnesses);
    let best = fitnesses
        .get(best_index)
        .copied()
        .unwrap_or(f64::NEG_INFINITY);
    (best_index, best, mean, worst)
}

/// The mean of the finite fitnesses, summed in order; −∞ if there is none.
pub(super) fn mean_of_finite(fitnesses: &[f64]) -> f64 {
    let finite: Vec<f64> = fitnesses
        .iter()
        .copied()
        .filter(|f| f.is_finite())
        .collect();
    if finite.is_empty() {
        f64::NEG_INFINITY
    } else {
        finite.iter().sum::<f64>() / finite.len() as f64
    }
}
