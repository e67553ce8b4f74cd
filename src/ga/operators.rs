//! Selection, crossover, mutation and diversity — the GA's operators, MATLAB-style.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{GeneBounds, Individual};

/// A uniform draw in the gene's range (over the integers for an integer gene).
pub fn uniform(gene: &GeneBounds, rng: &mut ChaCha8Rng) -> f64 {
    if gene.integer {
        let (lo, hi) = (gene.lo.ceil() as i64, gene.hi.floor() as i64);
        if lo >= hi {
            return gene.clamp(lo as f64);
        }
        rng.random_range(lo..=hi) as f64
    } else if gene.width() > 0.0 {
        gene.lo + rng.random::<f64>() * gene.width()
    } else {
        gene.lo
    }
}

/// MATLAB `fitscalingrank`: expectation ∝ 1/√rank, ranks from the best (`order[0]`).
/// Returns the expectation of each individual, indexed by individual.
pub fn rank_scaling(order: &[usize]) -> Vec<f64> {
    let mut expectation = vec![0.0; order.len()];
    for (rank, &index) in order.iter().enumerate() {
        expectation[index] = 1.0 / ((rank + 1) as f64).sqrt();
    }
    expectation
}

/// MATLAB `selectionstochunif`: one wheel of `expectation`, `count` equally spaced pointers
/// from one random offset. Returns parent indices in wheel order.
pub fn stochastic_uniform(expectation: &[f64], count: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    if count == 0 {
        return Vec::new();
    }
    let total: f64 = expectation.iter().sum();
    let step = total / count as f64;
    let mut position = rng.random::<f64>() * step;
    let mut parents = Vec::with_capacity(count);
    let mut index = 0;
    let mut cumulative = expectation[0];
    for _ in 0..count {
        while cumulative < position && index + 1 < expectation.len() {
            index += 1;
            cumulative += expectation[index];
        }
        parents.push(index);
        position += step;
    }
    parents
}

/// Fisher–Yates shuffle with the trial's stream (MATLAB shuffles the selected parents).
pub fn shuffle(items: &mut [usize], rng: &mut ChaCha8Rng) {
    for i in (1..items.len()).rev() {
        let j = rng.random_range(0..=i);
        items.swap(i, j);
    }
}

/// MATLAB `crossoverscattered`: each gene from either parent with probability ½.
pub fn scattered(first: &[f64], second: &[f64], rng: &mut ChaCha8Rng) -> Vec<f64> {
    first
        .iter()
        .zip(second)
        .map(|(&a, &b)| if rng.random::<bool>() { a } else { b })
        .collect()
}

/// The genes to mutate: each with probability `rate`; at least one, so that a mutant
/// always differs from its parent in some gene.
fn mutation_mask(genes: usize, rate: f64, rng: &mut ChaCha8Rng) -> Vec<bool> {
    let mut mask: Vec<bool> = (0..genes).map(|_| rng.random::<f64>() < rate).collect();
    if !mask.iter().any(|&m| m) {
        let forced = rng.random_range(0..genes);
        mask[forced] = true;
    }
    mask
}

/// Each gene of `parent` picked by the mutation mask is replaced by `mutate(value, gene)`.
fn mutate_masked(
    parent: &[f64],
    genes: &[GeneBounds],
    rate: f64,
    rng: &mut ChaCha8Rng,
    mut mutate: impl FnMut(f64, &GeneBounds, &mut ChaCha8Rng) -> f64,
) -> Vec<f64> {
    let mask = mutation_mask(parent.len(), rate, rng);
    parent
        .iter()
        .zip(genes)
        .zip(mask)
        .map(|((&value, gene), hit)| if hit { mutate(value, gene, rng) } else { value })
        .collect()
}

/// Exploration: each selected gene redrawn uniformly in its range.
pub fn mutate_uniform(
    parent: &[f64],
    genes: &[GeneBounds],
    rate: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    mutate_masked(parent, genes, rate, rng, |_, gene, rng| uniform(gene, rng))
}

/// Exploitation: each selected gene perturbed by N(0, σ·range), clamped (and rounded).
pub fn mutate_gaussian(
    parent: &[f64],
    genes: &[GeneBounds],
    rate: f64,
    sigma: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    mutate_masked(parent, genes, rate, rng, |value, gene, rng| {
        let noise: f64 = StandardNormal.sample(rng);
        gene.clamp(value + noise * sigma * gene.width())
    })
}

/// γ(k): mean pairwise Euclidean distance of genomes with every gene scaled to [0, 1] by
/// its range (degenerate ranges contribute 0), so 0 ≤ γ ≤ √d. A gene a genome lacks counts
/// as 0.
pub fn diversity(population: &[Individual], genes: &[GeneBounds]) -> f64 {
    let size = population.len();
    if size < 2 {
        return 0.0;
    }
    let scale = inverse_widths(genes);
    // Gene-major (one row of all genomes per gene), so that the distances from one genome to
    // all later ones are summed over the genes in a loop over genomes: each distance is the
    // same sum in the same gene order as one pair at a time, so the same bits, and the
    // compiler can run the loop in vector lanes.
    let rows: Vec<Vec<f64>> = scale
        .iter()
        .enumerate()
        .map(|(gene, s)| {
            // A gene a genome lacks counts as 0 (the GA's genomes have every gene).
            population
                .iter()
                .map(|ind| ind.genome.get(gene).map_or(0.0, |x| x * s))
                .collect()
        })
        .collect();
    let mut squared = vec![0.0; size];
    let mut total = 0.0;
    for i in 0..size {
        let later = &mut squared[i + 1..];
        later.fill(0.0);
        for row in &rows {
            let a = row[i];
            for (sum, b) in later.iter_mut().zip(&row[i + 1..]) {
                *sum += (a - b) * (a - b);
            }
        }
        // The square roots in lanes, then their sum in pair order.
        for sum in later.iter_mut() {
            *sum = sum.sqrt();
        }
        for distance in later.iter() {
            total += distance;
        }
    }
    total / (size * (size - 1) / 2) as f64
}

/// Each gene's 1/width, 0 for a degenerate range: the factors that scale genes to [0, 1].
fn inverse_widths(genes: &[GeneBounds]) -> Vec<f64> {
    genes
        .iter()
        .map(|g| {
            if g.width() > 0.0 {
                1.0 / g.width()
            } else {
                0.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// γ as defined, one pair at a time.
    fn pairwise(population: &[Individual], genes: &[GeneBounds]) -> f64 {
        let scale = inverse_widths(genes);
        let normalised: Vec<Vec<f64>> = population
            .iter()
            .map(|ind| ind.genome.iter().zip(&scale).map(|(x, s)| x * s).collect())
            .collect();
        let mut total = 0.0;
        for i in 0..normalised.len() {
            for j in (i + 1)..normalised.len() {
                let squared: f64 = normalised[i]
                    .iter()
                    .zip(&normalised[j])
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum();
                total += squared.sqrt();
            }
        }
        let n = normalised.len();
        total / (n * (n - 1) / 2) as f64
    }

    #[test]
    fn diversity_is_the_pairwise_mean_to_the_bit() {
        let genes = [
            GeneBounds::real(-10.0, 10.0),
            GeneBounds::real(0.5, 0.5), // degenerate: contributes 0
            GeneBounds::real(0.0, 1e-3),
            GeneBounds::real(-3.0, 7.0),
            GeneBounds::real(0.0, 150.0),
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for size in [2, 3, 17, 150] {
            let population: Vec<Individual> = (0..size)
                .map(|_| Individual {
                    genome: genes
                        .iter()
                        .map(|g| g.lo + (g.hi - g.lo) * next())
                        .collect(),
                    fitness: None,
                    cost: None,
                })
                .collect();
            let got = diversity(&population, &genes);
            assert_eq!(
                got.to_bits(),
                pairwise(&population, &genes).to_bits(),
                "{size}"
            );
            assert!(got > 0.0 && got <= (genes.len() as f64).sqrt(), "{got}");
        }
        // A gene a genome lacks counts as 0 (the GA's genomes always have every gene).
        let short = |genome: Vec<f64>| Individual {
            genome,
            fitness: None,
            cost: None,
        };
        let padded = [
            short(vec![1.0, 0.5, 0.0, 0.0, 0.0]),
            short(vec![-2.0, 0.5, 1e-4, 0.0, 0.0]),
        ];
        let ragged = [short(vec![1.0, 0.5]), short(vec![-2.0, 0.5, 1e-4])];
        assert_eq!(
            diversity(&ragged, &genes).to_bits(),
            pairwise(&padded, &genes).to_bits()
        );
    }
}
