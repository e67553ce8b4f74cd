//! The paper's adaptive GA (Section III): rank scaling, stochastic uniform selection,
//! scattered crossover, and a mutation that switches between uniform (explore) and
//! Gaussian (exploit) by the population's diversity; with two objectives it ranks by
//! NSGA-II's non-dominated sorting and crowding ([`super::pareto`]).

use std::collections::HashMap;

use rand_chacha::ChaCha8Rng;

use super::evaluate::{evaluate_scores, mean_of_finite};
use super::pareto::{self, Front, ParetoSettings};
use super::settings::{GaSettings, SettingsError, check_genes};
use super::{
    Best, Fitness, GeneBounds, GenerationRecord, Individual, Mode, StepOutput, TrialState,
    operators, trial_rng,
};

/// The adaptive GA over a box of genes.
#[derive(Debug, Clone)]
pub struct Ga {
    settings: GaSettings,
    genes: Vec<GeneBounds>,
    /// Evaluate a population on the rayon pool (default) or on the calling thread. The
    /// results are the same bits either way; sequential suits callers that already run one
    /// trial per core.
    parallel: bool,
    /// Rank by NSGA-II's non-dominated sorting and crowding (fitness and cost) instead of
    /// by fitness.
    pareto: Option<ParetoSettings>,
}

impl Ga {
    /// A GA with validated `settings` over `genes` (at least one gene, lo ≤ hi, finite).
    pub fn new(settings: GaSettings, genes: Vec<GeneBounds>) -> Result<Ga, SettingsError> {
        settings.validate()?;
        check_genes(&genes)?;
        Ok(Ga {
            settings,
            genes,
            parallel: true,
            pareto: None,
        })
    }

    /// The same GA with two objectives: selection ranks by non-dominated sorting with
    /// crowding distance (NSGA-II) in place of the scalar rank, and the elites are the
    /// trial's non-dominated set (at most half the population, thinned by crowding; topped
    /// up to χ from the ranking while it is smaller).
    pub fn with_pareto(mut self, pareto: ParetoSettings) -> Ga {
        self.pareto = Some(pareto);
        self
    }

    /// The two-objective settings, if any.
    pub fn pareto(&self) -> Option<&ParetoSettings> {
        self.pareto.as_ref()
    }

    /// The same GA evaluating populations on the calling thread (same results).
    pub fn sequential(mut self) -> Ga {
        self.parallel = false;
        self
    }

    /// The settings.
    pub fn settings(&self) -> &GaSettings {
        &self.settings
    }

    /// The gene box.
    pub fn genes(&self) -> &[GeneBounds] {
        &self.genes
    }

    /// The initial state of trial `trial`: a uniform random population W(0).
    pub fn start(&self, seed: u64, trial: u32) -> TrialState {
        let mut rng = trial_rng(seed, trial);
        let population = (0..self.settings.population)
            .map(|_| Individual {
                genome: self
                    .genes
                    .iter()
                    .map(|gene| operators::uniform(gene, &mut rng))
                    .collect(),
                fitness: None,
                cost: None,
            })
            .collect();
        TrialState {
            generation: 0,
            population,
            rng,
            evaluations: 0,
            best: None,
            mode: None,
            sigma: self.settings.sigma_scale,
            search: None,
            front: self.pareto.map(|_| Front::default()),
        }
    }

    /// Evaluate W(k) (in parallel, skipping genomes whose fitness is known), record it, and
    /// breed W(k + 1) into `state`. Call only while `!state.is_finished(..)`.
    pub fn step<F>(&self, state: &mut TrialState, fitness: &F) -> StepOutput
    where
        F: Fitness + ?Sized,
    {
        let k = state.generation;
        let settings = &self.settings;

        // Evaluate. Results are collected in index order: thread count cannot change them.
        state.evaluations += evaluate_scores(
            &mut state.population,
            fitness,
            self.parallel,
            self.pareto.is_some(),
        );

        let population = std::mem::take(&mut state.population);
        let fitnesses: Vec<f64> = population
            .iter()
            .map(|individual| individual.fitness.unwrap_or(f64::NEG_INFINITY))
            .collect();
        // Rank order: best first; ties keep population order (stable sort).
        let mut order: Vec<usize> = (0..population.len()).collect();
        order.sort_by(|&a, &b| fitnesses[b].total_cmp(&fitnesses[a]));
        // The highest fitness, the first of equals (in either ranking).
        let best_index = order[0];
        let worst_index = order[order.len() - 1];
        let mut front_change = None;
        let mut front_stats = (None, None);
        let mut elites = None;
        if let Some(pareto) = &self.pareto {
            let costs: Vec<f64> = population
                .iter()
                .map(|individual| individual.cost.unwrap_or(f64::INFINITY))
                .collect();
            order = pareto::rank_order(&fitnesses, &costs).0;
            let old = state.front.take().unwrap_or_default();
            let candidates = population
                .iter()
                .zip(fitnesses.iter().zip(&costs))
                .map(|(individual, (&f, &c))| (individual.genome.as_slice(), f, c));
            let front = old.merged(candidates, k, pareto.reference);
            if front != old || k == 0 {
                front_change = Some(front.points.clone());
            }
            front_stats = (
                Some(front.points.len() as u32),
                Some(front.hypervolume(pareto.reference)),
            );
            elites = Some(self.pareto_elites(&front, &population, &order));
            state.front = Some(front);
        }
        let best_fitness = fitnesses[best_index];
        let improved = state
            .best
            .as_ref()
            .is_none_or(|best| best_fitness > best.fitness);
        if improved {
            state.best = Some(Best {
                genome: population[best_index].genome.clone(),
                fitness: best_fitness,
                generation: k,
            });
        }

        let diversity = operators::diversity(&population, &self.genes);
        let mode = if diversity < settings.gamma_min && 2 * k < settings.generations {
            Mode::Explore
        } else {
            Mode::Exploit
        };
        let (p_c, p_m) = match mode {
            Mode::Explore => (settings.p_c1, settings.p_m1),
            Mode::Exploit => (settings.p_c2, settings.p_m2),
        };
        // MATLAB mutationgaussian: σ_k = Scale·(1 − Shrink·k/N), as a fraction of the range.
        let sigma = settings.sigma_scale
            * (1.0 - settings.sigma_shrink * f64::from(k) / f64::from(settings.generations));
        let mean_fitness = mean_of_finite(&fitnesses);
        let record = GenerationRecord {
            generation: k,
            best_fitness,
            mean_fitness,
            worst_fitness: fitnesses[worst_index],
            diversity,
            mode,
            p_c,
            p_m,
            sigma,
            best_genome: population[best_index].genome.clone(),
            evaluations: state.evaluations,
            front_size: front_stats.0,
            hypervolume: front_stats.1,
        };

        state.population = if k + 1 < settings.generations {
            let elites = elites.unwrap_or_else(|| {
                order[..settings.elite as usize]
                    .iter()
                    .map(|&i| population[i].clone())
                    .collect()
            });
            self.breed(
                &population,
                &fitnesses,
                &order,
                elites,
                mode,
                p_c,
                p_m,
                sigma,
                &mut state.rng,
            )
        } else {
            // The last generation: nothing more to breed; keep the evaluated population.
            population.clone()
        };
        state.generation = k + 1;
        state.mode = Some(mode);
        state.sigma = sigma;

        StepOutput {
            record,
            evaluated: population
                .into_iter()
                .zip(fitnesses)
                .map(|(individual, fitness)| (individual.genome, fitness))
                .collect(),
            front: front_change,
        }
    }

    /// The elites of a two-objective generation: the trial's non-dominated set, at most
    /// ⌊S/2⌋ points (thinned by crowding), topped up to χ from `order` while smaller.
    fn pareto_elites(
        &self,
        front: &Front,
        population: &[Individual],
        order: &[usize],
    ) -> Vec<Individual> {
        let half = (self.settings.population / 2) as usize;
        let mut elites: Vec<Individual> = front
            .thinned(half.max(1))
            .into_iter()
            .map(Individual::from)
            .collect();
        let mut taken: std::collections::HashSet<Vec<u64>> =
            elites.iter().map(|e| bits(&e.genome)).collect();
        for &i in order {
            if elites.len() >= self.settings.elite as usize {
                break;
            }
            if taken.insert(bits(&population[i].genome)) {
                elites.push(population[i].clone());
            }
        }
        elites
    }

    /// W(k + 1): the elites (χ of them, or a two-objective search's), round((S − E)·p_c)
    /// crossover children, the rest mutants.
    #[allow(clippy::too_many_arguments)]
    fn breed(
        &self,
        population: &[Individual],
        fitnesses: &[f64],
        order: &[usize],
        elites: Vec<Individual>,
        mode: Mode,
        p_c: f64,
        p_m: f64,
        sigma: f64,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Individual> {
        let size = self.settings.population as usize;
        let elite = elites.len();
        let children = size - elite;
        let crossover_children = ((children as f64) * p_c).round() as usize;
        let mutation_children = children - crossover_children;

        let expectation = operators::rank_scaling(order);
        let mut parents = operators::stochastic_uniform(
            &expectation,
            2 * crossover_children + mutation_children,
            rng,
        );
        operators::shuffle(&mut parents, rng);

        let mut next = Vec::with_capacity(size);
        next.extend(elites);
        for pair in parents[..2 * crossover_children].chunks_exact(2) {
            let genome = operators::scattered(
                &population[pair[0]].genome,
                &population[pair[1]].genome,
                rng,
            );
            next.push(Individual {
                genome,
                fitness: None,
                cost: None,
            });
        }
        for &parent in &parents[2 * crossover_children..] {
            let genome = match mode {
                Mode::Explore => {
                    operators::mutate_uniform(&population[parent].genome, &self.genes, p_m, rng)
                }
                Mode::Exploit => operators::mutate_gaussian(
                    &population[parent].genome,
                    &self.genes,
                    p_m,
                    sigma,
                    rng,
                ),
            };
            next.push(Individual {
                genome,
                fitness: None,
                cost: None,
            });
        }

        // A child identical to a genome of this generation inherits its fitness (and cost):
        // no re-simulation of elites and clones.
        let known: HashMap<Vec<u64>, (f64, Option<f64>)> = population
            .iter()
            .zip(fitnesses)
            .map(|(individual, &fitness)| (bits(&individual.genome), (fitness, individual.cost)))
            .collect();
        for child in next.iter_mut().skip(elite) {
            if let Some(&(fitness, cost)) = known.get(&bits(&child.genome)) {
                child.fitness = Some(fitness);
                child.cost = cost;
            }
        }
        next
    }

    /// Run a whole trial, calling `observe` after each generation. For tests and scripts;
    /// the worker drives [`Ga::step`] itself to checkpoint between generations.
    pub fn run_trial<F, O>(&self, seed: u64, trial: u32, fitness: &F, mut observe: O) -> TrialState
    where
        F: Fitness + ?Sized,
        O: FnMut(&StepOutput, &TrialState),
    {
        let mut state = self.start(seed, trial);
        while !state.is_finished(&self.settings) {
            let output = self.step(&mut state, fitness);
            observe(&output, &state);
        }
        state
    }
}

fn bits(genome: &[f64]) -> Vec<u64> {
    genome.iter().map(|x| x.to_bits()).collect()
}
