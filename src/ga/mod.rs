//! OPTIMISERS: the adaptive genetic algorithm of the paper (Section III), MATLAB GA toolbox
//! conventions where the paper is silent, and beside it differential evolution (`de.rs`)
//! and CMA-ES (`cmaes.rs`), all behind one ask/tell interface, [`Optimiser`]
//! (`optimiser.rs`). Knows nothing of legs, SQL or HTTP.
//!
//! The roles follow argmin: a [`Fitness`] (maximised; any `Fn(&[f64]) -> f64`, or a
//! batch evaluator such as the leg problem's vector kernel), the solver
//! [`Ga`] that moves a [`TrialState`] forward one generation per [`Ga::step`], and an
//! executor (the worker or `evojump run`) that owns the loop, the records and checkpoints.
//!
//! Determinism: every random number of a trial comes from one ChaCha8 stream keyed by
//! (job seed, trial index); evaluation is pure and its results are gathered in index order,
//! so a trial is bit-identical with one thread or many, and a [`TrialState`] that was
//! serialised after a generation resumes bit-identically.

mod cmaes;
mod de;
mod mapelites;
mod operators;
mod optimiser;
mod packed;
mod pareto;
mod settings;

use std::collections::HashMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use cmaes::{Cmaes, CmaesSettings, CmaesState, Restarts};
pub use de::{De, DeSettings, DeState, DeStrategy};
pub use mapelites::{MapElites, MapElitesSettings, MapElitesState};
pub use optimiser::{Optimiser, OptimiserSettings, SearchState, decode, mirror};
pub use pareto::{FRONT_CAP, Front, FrontPoint, ParetoSettings, hypervolume, merge_fronts};
pub use settings::{GaSettings, SettingsError};

/// What the GA maximises, asked a batch at a time so that an evaluator can share work across
/// genomes (the leg problem runs them in vector lanes). Must be pure: the same genome always
/// gets the same fitness, whatever else is in its batch.
pub trait Fitness: Sync {
    /// The fitness of each genome, in order (NaN counts as the worst).
    fn fitness_batch(&self, genomes: &[&[f64]]) -> Vec<f64>;

    /// The fitness and the cost of each genome, in order, for a two-objective search
    /// (maximise the fitness, minimise the cost; NaN counts as the worst). By default the
    /// cost is 0: an evaluator with a second objective overrides this.
    fn score_batch(&self, genomes: &[&[f64]]) -> Vec<Score> {
        self.fitness_batch(genomes)
            .into_iter()
            .map(Score::of)
            .collect()
    }
}

/// One genome's evaluation: its fitness, its cost in a two-objective search, and its
/// behaviour (where MAP-Elites files it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Maximised.
    pub fitness: f64,
    /// Minimised (e.g. the electrical energy of a jump).
    pub cost: f64,
    /// The behaviour descriptor in [0, 1] that MAP-Elites bins by (the leg problem: the
    /// stance's duration over the robot's t_max); NaN when the evaluator has none (every
    /// genome then falls in the first bin).
    pub behaviour: f64,
}

impl Score {
    /// A fitness alone: cost 0, no behaviour.
    pub fn of(fitness: f64) -> Score {
        Score {
            fitness,
            cost: 0.0,
            behaviour: f64::NAN,
        }
    }
}

impl<F> Fitness for F
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    fn fitness_batch(&self, genomes: &[&[f64]]) -> Vec<f64> {
        genomes.iter().map(|genome| self(genome)).collect()
    }
}

/// Smallest batch the parallel GA hands one task: enough for a vector evaluator to keep its
/// lanes full.
const MIN_BATCH: usize = 32;

/// One gene of the search box: a closed range, optionally integer-valued (e.g. ρ ∈ {0, 1}).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeneBounds {
    /// Lower end of the range.
    pub lo: f64,
    /// Upper end of the range (≥ `lo`).
    pub hi: f64,
    /// Integer gene: values are rounded, uniform draws are over the integers.
    pub integer: bool,
}

impl GeneBounds {
    /// A continuous gene in [lo, hi].
    pub fn real(lo: f64, hi: f64) -> Self {
        GeneBounds {
            lo,
            hi,
            integer: false,
        }
    }

    /// An integer gene in [lo, hi].
    pub fn integer(lo: f64, hi: f64) -> Self {
        GeneBounds {
            lo,
            hi,
            integer: true,
        }
    }

    /// Width of the range (0 for a degenerate range).
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// Clamp into the range; integer genes are rounded first.
    pub fn clamp(&self, value: f64) -> f64 {
        let value = if self.integer { value.round() } else { value };
        if value.is_nan() {
            return self.lo;
        }
        value.max(self.lo).min(self.hi)
    }
}

/// Which half of the adaptive rule bred the next population.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// γ(k) < γ_min and k < N/2: p_c1 and uniform mutation at per-gene rate p_m1.
    Explore,
    /// Otherwise: p_c2 and Gaussian mutation at per-gene rate p_m2.
    Exploit,
}

impl Mode {
    /// The name used in JSON and CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Explore => "explore",
            Mode::Exploit => "exploit",
        }
    }
}

/// One record per generation of a trial, the same for every optimiser (and stored in the
/// same columns). The last four numbers are each optimiser's own quantities:
///
/// | field | GA | DE | CMA-ES |
/// | --- | --- | --- | --- |
/// | `mode` | explore / exploit | exploit | explore in a generation that (re)started a run, else exploit |
/// | `p_c` | crossover fraction | CR | axis ratio √(λ_max/λ_min) of C |
/// | `p_m` | per-gene mutation rate | F | λ, offspring per iteration of the current run |
/// | `sigma` | Gaussian σ_k (fraction of range) | mean normalised length of the steps from targets to trial vectors | σ (fraction of range) |
///
/// Best, mean and worst describe the GA's evaluated population, DE's target population after
/// selection, CMA-ES's evaluated offspring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// Generation index k, from 0.
    pub generation: u32,
    /// Best fitness in the population.
    pub best_fitness: f64,
    /// Mean fitness of the population.
    pub mean_fitness: f64,
    /// Worst fitness of the population.
    pub worst_fitness: f64,
    /// Diversity γ(k): mean pairwise distance of range-normalised genomes.
    pub diversity: f64,
    /// The mode the adaptive rule chose at generation k (to breed generation k + 1).
    pub mode: Mode,
    /// Crossover fraction used to breed generation k + 1.
    pub p_c: f64,
    /// Per-gene mutation rate used to breed generation k + 1.
    pub p_m: f64,
    /// Gaussian σ_k as a fraction of each gene's range (used in exploitation).
    pub sigma: f64,
    /// The best genome of the population.
    pub best_genome: Vec<f64>,
    /// Simulations run in this trial so far (cached genomes are not counted).
    pub evaluations: u64,
    /// A two-objective search: the size of the trial's non-dominated set after this
    /// generation (of everything evaluated so far, within the reference point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_size: Option<u32>,
    /// A two-objective search: that set's hypervolume up to the reference point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hypervolume: Option<f64>,
}

/// An individual with its fitness, once known.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    /// The genome, one value per gene.
    pub genome: Vec<f64>,
    /// Fitness, known for elites and cached clones before evaluation.
    pub fitness: Option<f64>,
    /// The second objective (minimised), in a two-objective search; known with the fitness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
}

/// The best genome a trial has found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Best {
    /// The genome.
    pub genome: Vec<f64>,
    /// Its fitness.
    pub fitness: f64,
    /// The generation that first evaluated it.
    pub generation: u32,
}

/// Everything a trial needs to continue: serialise it after a generation to resume exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialState {
    /// The generation `population` is (the next to be evaluated).
    pub generation: u32,
    /// The population W(k) (serialised packed: see `packed.rs`).
    #[serde(with = "packed")]
    pub population: Vec<Individual>,
    /// The trial's random stream, positioned after the last generation's draws.
    pub rng: ChaCha8Rng,
    /// Simulations run so far.
    pub evaluations: u64,
    /// Best so far.
    pub best: Option<Best>,
    /// The mode chosen at the last generation (informational).
    pub mode: Option<Mode>,
    /// The Gaussian σ_k of the last generation (informational; DE, CMA-ES and MAP-Elites:
    /// their step size).
    pub sigma: f64,
    /// What DE, CMA-ES or MAP-Elites keeps beyond the fields above; absent for the GA, so its
    /// checkpoints read and write as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchState>,
    /// A two-objective search: the non-dominated set of everything evaluated so far.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front: Option<Front>,
}

impl TrialState {
    /// True once all N generations are done.
    pub fn is_finished(&self, settings: &GaSettings) -> bool {
        self.generation >= settings.generations
    }
}

/// What one generation produced: its record and the individuals evaluated in it.
#[derive(Debug, Clone)]
pub struct StepOutput {
    /// The generation's summary.
    pub record: GenerationRecord,
    /// The generation's population with every fitness, in population order.
    pub evaluated: Vec<(Vec<f64>, f64)>,
    /// A two-objective search: the trial's non-dominated set, when this generation changed
    /// it.
    pub front: Option<Vec<FrontPoint>>,
}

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

/// The random stream of trial `trial` of a job seeded `seed`.
pub fn trial_rng(seed: u64, trial: u32) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(u64::from(trial));
    rng
}

impl Ga {
    /// A GA with validated `settings` over `genes` (at least one gene, lo ≤ hi, finite).
    pub fn new(settings: GaSettings, genes: Vec<GeneBounds>) -> Result<Ga, SettingsError> {
        settings.validate()?;
        optimiser::check_genes(&genes)?;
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
        state.evaluations += optimiser::evaluate_scores(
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
        let finite: Vec<f64> = fitnesses
            .iter()
            .copied()
            .filter(|f| f.is_finite())
            .collect();
        let mean_fitness = if finite.is_empty() {
            f64::NEG_INFINITY
        } else {
            finite.iter().sum::<f64>() / finite.len() as f64
        };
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
