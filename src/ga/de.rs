//! Differential evolution (Storn & Price 1997): DE/rand/1/bin, DE/best/1/bin and
//! DE/current-to-best/1/bin over the box normalised to [0, 1], mirrored at its faces.
//!
//! Generation 0 evaluates a uniform random population, which becomes the target population.
//! Every later generation evaluates one trial vector per target (mutation, then binomial
//! crossover with at least one gene from the mutant), and a trial replaces its target when
//! it is at least as fit. The record describes the target population after selection.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::evaluate::{evaluate, scored};
use super::normalised::{Described, asking, describe, mirror, normalise, uniform_population};
use super::settings::{SettingsError, check_budget, check_differential, check_genes};
use super::{
    Best, Fitness, GeneBounds, GenerationRecord, Individual, Mode, SearchState, StepOutput,
    TrialState, packed, trial_rng,
};

/// How a mutant is built from the target population.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeStrategy {
    /// v = x_r1 + F·(x_r2 − x_r3): the robust default.
    Rand1Bin,
    /// v = x_best + F·(x_r1 − x_r2): faster, greedier.
    Best1Bin,
    /// v = x_i + F·(x_best − x_i) + F·(x_r1 − x_r2).
    CurrentToBest1Bin,
}

impl DeStrategy {
    /// The name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            DeStrategy::Rand1Bin => "rand1bin",
            DeStrategy::Best1Bin => "best1bin",
            DeStrategy::CurrentToBest1Bin => "currenttobest1bin",
        }
    }
}

/// The settings of differential evolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeSettings {
    /// Population size (4–10 000; default 150).
    pub population: u32,
    /// Generations per trial (1–10 000; default 200).
    pub generations: u32,
    /// Differential weight F, in (0, 2] (default 0.5).
    pub f: f64,
    /// Crossover probability CR, in [0, 1] (default 0.9).
    pub cr: f64,
    /// Mutation strategy (default `rand1bin`).
    pub strategy: DeStrategy,
}

impl Default for DeSettings {
    /// Textbook DE/rand/1/bin at the paper's budget: S = 150, N = 200, F = 0.5, CR = 0.9.
    fn default() -> Self {
        DeSettings {
            population: 150,
            generations: 200,
            f: 0.5,
            cr: 0.9,
            strategy: DeStrategy::Rand1Bin,
        }
    }
}

impl DeSettings {
    /// Check every bound; the error names the field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        check_budget(self.population, self.generations, "DE")?;
        check_differential(self.f, self.cr)
    }
}

/// DE's part of a [`TrialState`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeState {
    /// The target population in normalised coordinates, with fitnesses (empty before
    /// generation 0 was evaluated).
    #[serde(with = "packed")]
    pub targets: Vec<Individual>,
    /// The normalised coordinates of `TrialState::population` (the batch being evaluated).
    #[serde(with = "packed")]
    pub trials: Vec<Individual>,
}

/// Differential evolution over a box of genes.
#[derive(Debug, Clone)]
pub struct De {
    settings: DeSettings,
    genes: Vec<GeneBounds>,
    parallel: bool,
}

impl De {
    /// DE with validated `settings` over `genes`.
    pub fn new(settings: DeSettings, genes: Vec<GeneBounds>) -> Result<De, SettingsError> {
        settings.validate()?;
        check_genes(&genes)?;
        Ok(De {
            settings,
            genes,
            parallel: true,
        })
    }

    /// The same DE evaluating populations on the calling thread (same results).
    pub fn sequential(mut self) -> De {
        self.parallel = false;
        self
    }

    /// The settings.
    pub fn settings(&self) -> &DeSettings {
        &self.settings
    }

    /// The gene box.
    pub fn genes(&self) -> &[GeneBounds] {
        &self.genes
    }

    /// Trial `trial`'s start: a uniform random population of the normalised box.
    pub fn start(&self, seed: u64, trial: u32) -> TrialState {
        let mut rng = trial_rng(seed, trial);
        let trials = uniform_population(self.settings.population, self.genes.len(), &mut rng);
        self.state(0, trials, Vec::new(), rng, 0, None)
    }

    fn state(
        &self,
        generation: u32,
        trials: Vec<Individual>,
        targets: Vec<Individual>,
        rng: ChaCha8Rng,
        evaluations: u64,
        best: Option<Best>,
    ) -> TrialState {
        let search = |trials| SearchState::De(DeState { targets, trials });
        asking(
            &self.genes,
            trials,
            search,
            generation,
            rng,
            evaluations,
            best,
        )
    }

    /// Evaluate the trial vectors, select, record the target population, and build the next
    /// trial vectors. A state without DE's part (a damaged checkpoint) takes its evaluated
    /// population as the targets.
    pub fn step<F>(&self, state: &mut TrialState, fitness: &F) -> StepOutput
    where
        F: Fitness + ?Sized,
    {
        let k = state.generation;
        state.evaluations += evaluate(&mut state.population, fitness, self.parallel);
        let (mut targets, trials) = match state.search.take() {
            Some(SearchState::De(de)) if de.trials.len() == state.population.len() => {
                (de.targets, de.trials)
            }
            _ => (Vec::new(), normalise(&self.genes, &state.population)),
        };
        let (scores, evaluated) = scored(&state.population);

        // Selection: a trial replaces its target when it is at least as fit.
        if targets.len() != trials.len() {
            targets = trials
                .into_iter()
                .zip(&scores)
                .map(|(t, &f)| Individual {
                    genome: t.genome,
                    fitness: Some(f),
                    cost: None,
                })
                .collect();
        } else {
            for ((target, trial), &score) in targets.iter_mut().zip(trials).zip(&scores) {
                if score >= target.fitness.unwrap_or(f64::NEG_INFINITY) {
                    *target = Individual {
                        genome: trial.genome,
                        fitness: Some(score),
                        cost: None,
                    };
                }
            }
        }

        let Described {
            best_index,
            best_fitness,
            mean_fitness,
            worst_fitness,
            best_genome,
            diversity,
        } = describe(&self.genes, &targets, &mut state.best, k);

        let (next, step_size) = self.mutants(&targets, best_index, &mut state.rng);
        let rng = state.rng.clone();
        *state = self.state(
            k + 1,
            next,
            targets,
            rng,
            state.evaluations,
            state.best.take(),
        );
        state.sigma = step_size;
        StepOutput {
            record: GenerationRecord {
                generation: k,
                best_fitness,
                mean_fitness,
                worst_fitness,
                diversity,
                mode: Mode::Exploit,
                p_c: self.settings.cr,
                p_m: self.settings.f,
                sigma: step_size,
                best_genome,
                evaluations: state.evaluations,
                front_size: None,
                hypervolume: None,
            },
            evaluated,
            front: None,
        }
    }

    /// One trial vector per target, and the mean normalised length of the steps they take
    /// from their targets (DE's step size). Random draws per target, in order: r1, r2, r3
    /// (distinct, ≠ i), the forced gene, then one uniform per gene.
    fn mutants(
        &self,
        targets: &[Individual],
        best: usize,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<Individual>, f64) {
        let size = targets.len();
        let dimensions = self.genes.len();
        let f = self.settings.f;
        let mut total_step = 0.0;
        let mut next = Vec::with_capacity(size);
        for i in 0..size {
            let mut picks = [usize::MAX; 3];
            for slot in 0..3 {
                picks[slot] = loop {
                    let r = rng.random_range(0..size);
                    if r != i && !picks[..slot].contains(&r) {
                        break r;
                    }
                };
            }
            let x = |index: usize, j: usize| targets[index].genome[j];
            let forced = rng.random_range(0..dimensions);
            let mut genome = Vec::with_capacity(dimensions);
            let mut step = 0.0;
            for j in 0..dimensions {
                let crossover = rng.random::<f64>() < self.settings.cr || j == forced;
                let value = if crossover {
                    let [r1, r2, r3] = picks;
                    let mutant = match self.settings.strategy {
                        DeStrategy::Rand1Bin => x(r1, j) + f * (x(r2, j) - x(r3, j)),
                        DeStrategy::Best1Bin => x(best, j) + f * (x(r1, j) - x(r2, j)),
                        DeStrategy::CurrentToBest1Bin => {
                            x(i, j) + f * (x(best, j) - x(i, j)) + f * (x(r1, j) - x(r2, j))
                        }
                    };
                    mirror(mutant)
                } else {
                    x(i, j)
                };
                let delta = value - x(i, j);
                step += delta * delta;
                genome.push(value);
            }
            total_step += step.sqrt();
            next.push(Individual {
                genome,
                fitness: None,
                cost: None,
            });
        }
        (next, total_step / size as f64)
    }
}
