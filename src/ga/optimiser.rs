//! The optimisers a job may choose — the paper's adaptive GA, differential evolution
//! ([`De`]) and CMA-ES ([`Cmaes`]) — behind one ask/tell interface: [`Optimiser::start`]
//! gives a trial's [`TrialState`], each [`Optimiser::step`] evaluates the batch the state
//! asks for (`state.population`), tells the optimiser the results, records the generation
//! and asks for the next batch. The worker, `evojump run`, the store and the API only ever
//! see this interface, so every optimiser shares the trial loop, the batch fitness
//! interface, the generation record, checkpoints and the storage schema.
//!
//! DE, CMA-ES and MAP-Elites search the box normalised to [0, 1] per gene; a point outside is mirrored
//! back in ([`mirror`]), and the fitness sees the decoded genome (`lo + u·(hi − lo)`, an
//! integer gene rounded: [`decode`]).

use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::ParetoSettings;
use super::cmaes::{Cmaes, CmaesSettings};
use super::de::{De, DeSettings};
use super::mapelites::{MapElites, MapElitesSettings};
use super::{
    Best, Fitness, Ga, GaSettings, GeneBounds, Individual, MIN_BATCH, Score, SettingsError,
    operators,
};
use super::{StepOutput, TrialState};

/// Which optimiser a job runs, with its validated settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OptimiserSettings {
    /// The paper's adaptive GA.
    Ga(GaSettings),
    /// Differential evolution.
    De(DeSettings),
    /// CMA-ES (optionally with IPOP restarts).
    Cmaes(CmaesSettings),
    /// MAP-Elites over the behaviour, then DE refinement of the best elites.
    MapElites(MapElitesSettings),
}

impl OptimiserSettings {
    /// `ga`, `de`, `cmaes` or `mapelites`.
    pub fn kind(&self) -> &'static str {
        match self {
            OptimiserSettings::Ga(_) => "ga",
            OptimiserSettings::De(_) => "de",
            OptimiserSettings::Cmaes(_) => "cmaes",
            OptimiserSettings::MapElites(_) => "mapelites",
        }
    }

    /// Individuals evaluated per generation.
    pub fn population(&self) -> u32 {
        match self {
            OptimiserSettings::Ga(s) => s.population,
            OptimiserSettings::De(s) => s.population,
            OptimiserSettings::Cmaes(s) => s.population,
            OptimiserSettings::MapElites(s) => s.population,
        }
    }

    /// Generations per trial.
    pub fn generations(&self) -> u32 {
        match self {
            OptimiserSettings::Ga(s) => s.generations,
            OptimiserSettings::De(s) => s.generations,
            OptimiserSettings::Cmaes(s) => s.generations,
            OptimiserSettings::MapElites(s) => s.generations,
        }
    }

    /// The GA's settings, if this is the GA.
    pub fn ga(&self) -> Option<&GaSettings> {
        match self {
            OptimiserSettings::Ga(s) => Some(s),
            _ => None,
        }
    }

    /// Check every bound; the error's field is relative to the job's `optimiser` (or `ga`).
    pub fn validate(&self) -> Result<(), SettingsError> {
        match self {
            OptimiserSettings::Ga(s) => s.validate(),
            OptimiserSettings::De(s) => s.validate(),
            OptimiserSettings::Cmaes(s) => s.validate(),
            OptimiserSettings::MapElites(s) => s.validate(),
        }
    }
}

/// A job's optimiser over its gene box: the one solver type the executors drive.
#[derive(Debug, Clone)]
pub enum Optimiser {
    /// The paper's adaptive GA.
    Ga(Ga),
    /// Differential evolution.
    De(De),
    /// CMA-ES.
    Cmaes(Cmaes),
    /// MAP-Elites.
    MapElites(MapElites),
}

impl From<Ga> for Optimiser {
    fn from(ga: Ga) -> Self {
        Optimiser::Ga(ga)
    }
}

impl Optimiser {
    /// The optimiser `settings` choose over `genes` (at least one gene, finite lo ≤ hi).
    pub fn new(
        settings: OptimiserSettings,
        genes: Vec<GeneBounds>,
    ) -> Result<Optimiser, SettingsError> {
        Ok(match settings {
            OptimiserSettings::Ga(s) => Optimiser::Ga(Ga::new(s, genes)?),
            OptimiserSettings::De(s) => Optimiser::De(De::new(s, genes)?),
            OptimiserSettings::Cmaes(s) => Optimiser::Cmaes(Cmaes::new(s, genes)?),
            OptimiserSettings::MapElites(s) => Optimiser::MapElites(MapElites::new(s, genes)?),
        })
    }

    /// The same optimiser with two objectives (fitness and cost): only the GA ranks by
    /// them (NSGA-II's ranking); the others refuse.
    pub fn with_pareto(self, pareto: Option<ParetoSettings>) -> Result<Optimiser, SettingsError> {
        match (self, pareto) {
            (optimiser, None) => Ok(optimiser),
            (Optimiser::Ga(ga), Some(pareto)) => Ok(Optimiser::Ga(ga.with_pareto(pareto))),
            (other, Some(_)) => Err(SettingsError::new(
                "kind",
                format!(
                    "a two-objective (pareto) search needs the GA; {} optimises one fitness",
                    other.settings().kind()
                ),
            )),
        }
    }

    /// The same optimiser evaluating batches on the calling thread (same results).
    pub fn sequential(self) -> Optimiser {
        match self {
            Optimiser::Ga(o) => Optimiser::Ga(o.sequential()),
            Optimiser::De(o) => Optimiser::De(o.sequential()),
            Optimiser::Cmaes(o) => Optimiser::Cmaes(o.sequential()),
            Optimiser::MapElites(o) => Optimiser::MapElites(o.sequential()),
        }
    }

    /// The settings.
    pub fn settings(&self) -> OptimiserSettings {
        match self {
            Optimiser::Ga(o) => OptimiserSettings::Ga(*o.settings()),
            Optimiser::De(o) => OptimiserSettings::De(*o.settings()),
            Optimiser::Cmaes(o) => OptimiserSettings::Cmaes(*o.settings()),
            Optimiser::MapElites(o) => OptimiserSettings::MapElites(*o.settings()),
        }
    }

    /// The gene box.
    pub fn genes(&self) -> &[GeneBounds] {
        match self {
            Optimiser::Ga(o) => o.genes(),
            Optimiser::De(o) => o.genes(),
            Optimiser::Cmaes(o) => o.genes(),
            Optimiser::MapElites(o) => o.genes(),
        }
    }

    /// The initial state of trial `trial` of a job seeded `seed`.
    pub fn start(&self, seed: u64, trial: u32) -> TrialState {
        match self {
            Optimiser::Ga(o) => o.start(seed, trial),
            Optimiser::De(o) => o.start(seed, trial),
            Optimiser::Cmaes(o) => o.start(seed, trial),
            Optimiser::MapElites(o) => o.start(seed, trial),
        }
    }

    /// True once every generation of the trial is done.
    pub fn is_finished(&self, state: &TrialState) -> bool {
        state.generation >= self.settings().generations()
    }

    /// Evaluate the batch `state` asks for, tell the optimiser, record the generation and
    /// ask for the next batch. Call only while `!self.is_finished(state)`. A state of another
    /// optimiser (a damaged checkpoint) is restarted from nothing rather than trusted.
    pub fn step<F>(&self, state: &mut TrialState, fitness: &F) -> StepOutput
    where
        F: Fitness + ?Sized,
    {
        match self {
            Optimiser::Ga(o) => o.step(state, fitness),
            Optimiser::De(o) => o.step(state, fitness),
            Optimiser::Cmaes(o) => o.step(state, fitness),
            Optimiser::MapElites(o) => o.step(state, fitness),
        }
    }

    /// Run a whole trial, calling `observe` after each generation (tests and scripts).
    pub fn run_trial<F, O>(&self, seed: u64, trial: u32, fitness: &F, mut observe: O) -> TrialState
    where
        F: Fitness + ?Sized,
        O: FnMut(&StepOutput, &TrialState),
    {
        let mut state = self.start(seed, trial);
        while !self.is_finished(&state) {
            let output = self.step(&mut state, fitness);
            observe(&output, &state);
        }
        state
    }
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

/// Check the budget of DE, CMA-ES or MAP-Elites (`name` in the message): 4–10 000 per
/// generation, 1–10 000 generations.
pub(super) fn check_budget(
    population: u32,
    generations: u32,
    name: &str,
) -> Result<(), SettingsError> {
    if !(4..=10_000).contains(&population) {
        return Err(SettingsError::new(
            "population",
            format!("must be between 4 and 10000 for {name}, got {population}"),
        ));
    }
    if !(1..=10_000).contains(&generations) {
        return Err(SettingsError::new(
            "generations",
            format!("must be between 1 and 10000, got {generations}"),
        ));
    }
    Ok(())
}

/// Check differential variation's F ∈ (0, 2] and CR ∈ [0, 1] (DE and MAP-Elites).
pub(super) fn check_differential(f: f64, cr: f64) -> Result<(), SettingsError> {
    if !(f > 0.0 && f <= 2.0) {
        return Err(SettingsError::new(
            "f",
            format!("must be in (0, 2], got {f}"),
        ));
    }
    if !(0.0..=1.0).contains(&cr) {
        return Err(SettingsError::new(
            "cr",
            format!("must be in [0, 1], got {cr}"),
        ));
    }
    Ok(())
}

/// Check a gene box: at least one gene, each with finite lo ≤ hi.
pub(super) fn check_genes(genes: &[GeneBounds]) -> Result<(), SettingsError> {
    if genes.is_empty() {
        return Err(SettingsError::new(
            "genes",
            "at least one free gene is needed",
        ));
    }
    for (index, gene) in genes.iter().enumerate() {
        if !(gene.lo.is_finite() && gene.hi.is_finite() && gene.lo <= gene.hi) {
            return Err(SettingsError::new(
                format!("genes[{index}]"),
                format!("needs finite lo <= hi, got [{}, {}]", gene.lo, gene.hi),
            ));
        }
    }
    Ok(())
}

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
    let finite: Vec<f64> = fitnesses
        .iter()
        .copied()
        .filter(|f| f.is_finite())
        .collect();
    let mean = if finite.is_empty() {
        f64::NEG_INFINITY
    } else {
        finite.iter().sum::<f64>() / finite.len() as f64
    };
    let best = fitnesses
        .get(best_index)
        .copied()
        .unwrap_or(f64::NEG_INFINITY);
    (best_index, best, mean, worst)
}

/// What DE, CMA-ES and MAP-Elites keep in a [`TrialState`] beyond the shared fields (the GA
/// keeps nothing more, so its checkpoints are unchanged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
// Externally tagged (`{"de": {…}}`): an internally tagged enum buffers its content, which
// cannot hold the 128-bit word position of a serialised ChaCha8 stream.
#[serde(rename_all = "snake_case")]
pub enum SearchState {
    /// Differential evolution's target population.
    De(super::de::DeState),
    /// CMA-ES's distribution and the iteration in progress.
    Cmaes(Box<super::cmaes::CmaesState>),
    /// MAP-Elites's archive, its refinement's targets and the batch in flight.
    MapElites(super::mapelites::MapElitesState),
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
