//! The box normalised to [0, 1] per gene, where DE, CMA-ES and MAP-Elites search: a point
//! outside is mirrored back in ([`mirror`]), the fitness sees the decoded genome
//! (`lo + u·(hi − lo)`, an integer gene rounded: [`decode`]), and a population is
//! described for its generation record in decoded units ([`describe`]).

use rand_chacha::ChaCha8Rng;

use super::evaluate::summarise;
use super::{Best, GeneBounds, Individual, SearchState, TrialState, operators};

/// Mirror a normalised coordinate into [0, 1]: the box is reflected at its faces as often
/// as needed (`x mod 2`, folded), the standard "mirroring" boundary handling of
/// evolution strategies. Non-finite input lands in the middle of the range.
pub fn mirror(x: f64) -> f64 {
    if !x.is_finite() {
        return 0.5;
    }
    let folded = x.rem_euclid(2.0);
    if folded > 1.0 { 2.0 - folded } else { folded }
}

/// The genome of a normalised point: `lo + u·(hi − lo)` per gene, clamped, integer genes
/// rounded.
pub fn decode(genes: &[GeneBounds], normalised: &[f64]) -> Vec<f64> {
    genes
        .iter()
        .zip(normalised)
        .map(|(gene, &u)| gene.clamp(gene.lo + u * gene.width()))
        .collect()
}

/// A uniform random point of the normalised box.
pub(super) fn uniform_point(dimensions: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    use rand::Rng;
    (0..dimensions).map(|_| rng.random::<f64>()).collect()
}

/// `size` unevaluated uniform random points of the normalised box, drawn point by point.
pub(super) fn uniform_population(
    size: u32,
    dimensions: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Individual> {
    (0..size)
        .map(|_| unevaluated(uniform_point(dimensions, rng)))
        .collect()
}

/// An individual of unknown fitness.
pub(super) fn unevaluated(genome: Vec<f64>) -> Individual {
    Individual {
        genome,
        fitness: None,
        cost: None,
    }
}

/// The state of a trial that asks next for `trials` (normalised points) to be evaluated:
/// its population is their decoded genomes, and `search` (made from the trials once they
/// are decoded) is the optimiser's own part. For DE and MAP-Elites; σ is theirs to set.
pub(super) fn asking(
    genes: &[GeneBounds],
    trials: Vec<Individual>,
    search: impl FnOnce(Vec<Individual>) -> SearchState,
    generation: u32,
    rng: ChaCha8Rng,
    evaluations: u64,
    best: Option<Best>,
) -> TrialState {
    let population = trials
        .iter()
        .map(|t| unevaluated(decode(genes, &t.genome)))
        .collect();
    TrialState {
        generation,
        population,
        rng,
        evaluations,
        best,
        mode: None,
        sigma: 0.0,
        search: Some(search(trials)),
        front: None,
    }
}

/// Normalised coordinates of decoded genomes (for a state that lost DE's part).
pub(super) fn normalise(genes: &[GeneBounds], population: &[Individual]) -> Vec<Individual> {
    population
        .iter()
        .map(|i| Individual {
            genome: genes
                .iter()
                .zip(&i.genome)
                .map(|(g, &x)| {
                    if g.width() > 0.0 {
                        mirror((x - g.lo) / g.width())
                    } else {
                        0.0
                    }
                })
                .collect(),
            fitness: None,
            cost: None,
        })
        .collect()
}

/// What a generation record says of a population in normalised coordinates.
pub(super) struct Described {
    /// The fittest individual's index (the first of equals).
    pub(super) best_index: usize,
    pub(super) best_fitness: f64,
    pub(super) mean_fitness: f64,
    pub(super) worst_fitness: f64,
    /// The fittest individual decoded (empty for an empty population).
    pub(super) best_genome: Vec<f64>,
    /// The diversity of the decoded population ([`operators::diversity`]).
    pub(super) diversity: f64,
}

/// Describe `population` (normalised coordinates) for generation `generation`'s record, and
/// raise the trial's `best` when its fittest beats it (DE's targets, MAP-Elites's archive or
/// targets).
pub(super) fn describe(
    genes: &[GeneBounds],
    population: &[Individual],
    best: &mut Option<Best>,
    generation: u32,
) -> Described {
    let fitnesses: Vec<f64> = population
        .iter()
        .map(|i| i.fitness.unwrap_or(f64::NEG_INFINITY))
        .collect();
    let (best_index, best_fitness, mean_fitness, worst_fitness) = summarise(&fitnesses);
    let decoded: Vec<Individual> = population
        .iter()
        .map(|i| Individual {
            genome: decode(genes, &i.genome),
            fitness: i.fitness,
            cost: None,
        })
        .collect();
    let best_genome = decoded
        .get(best_index)
        .map(|i| i.genome.clone())
        .unwrap_or_default();
    if best.as_ref().is_none_or(|b| best_fitness > b.fitness) {
        *best = Some(Best {
            genome: best_genome.clone(),
            fitness: best_fitness,
            generation,
        });
    }
    Described {
        best_index,
        best_fitness,
        mean_fitness,
        worst_fitness,
        best_genome,
        diversity: operators::diversity(&decoded, genes),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirroring_folds_every_point_into_the_unit_interval() {
        for (x, expected) in [
            (0.25, 0.25),
            (1.0, 1.0),
            (0.0, 0.0),
            (1.25, 0.75),
            (-0.25, 0.25),
            (2.5, 0.5),
            (-1.5, 0.5),
            (f64::NAN, 0.5),
            (f64::INFINITY, 0.5),
        ] {
            assert_eq!(mirror(x), expected, "mirror({x})");
        }
    }

    #[test]
    fn decoding_rounds_integer_genes_and_scales_the_rest() {
        let genes = [GeneBounds::integer(0.0, 1.0), GeneBounds::real(-2.0, 2.0)];
        assert_eq!(decode(&genes, &[0.49, 0.25]), vec![0.0, -1.0]);
        assert_eq!(decode(&genes, &[0.51, 1.0]), vec![1.0, 2.0]);
    }
}
