//! OPTIMISERS: the adaptive genetic algorithm of the paper (Section III, `adaptive.rs`),
//! MATLAB GA toolbox conventions where the paper is silent, and beside it differential
//! evolution (`de.rs`), CMA-ES (`cmaes.rs`) and MAP-Elites (`mapelites.rs`), all behind one
//! ask/tell interface, [`Optimiser`] (`optimiser.rs`). Knows nothing of legs, SQL or HTTP.
//!
//! The roles follow argmin: a [`Fitness`] (maximised; any `Fn(&[f64]) -> f64`, or a
//! batch evaluator such as the leg problem's vector kernel), the solver ([`Optimiser`], or
//! one of the four directly) that moves a [`TrialState`] forward one generation per
//! `step`, and an executor (the worker or `evojump run`) that owns the loop, the records and
//! checkpoints.
//!
//! This file holds the types every part shares (the fitness interface, genes, individuals,
//! the trial state and the generation record). Below the optimisers, importing none of
//! them: `settings.rs` (settings errors and their checks), `packed.rs` (the population's
//! serialised form), `operators.rs` (the GA's operators and the diversity), `pareto.rs`
//! (non-dominated sorting, fronts), `evaluate.rs` (a batch evaluated in parallel chunks,
//! gathered in index order) and `normalised.rs` (the unit box DE, CMA-ES and MAP-Elites
//! search: mirroring, decoding, describing). Then the four optimisers, which import none of
//! each other, and on top `optimiser.rs`, which dispatches to them. The trial state's
//! [`SearchState`] names each optimiser's checkpointed part, so this file refers to their
//! state types: a trial's checkpoint is one closed type that every executor stores and
//! resumes without knowing the optimiser.
//!
//! Determinism: every random number of a trial comes from one ChaCha8 stream keyed by
//! (job seed, trial index); evaluation is pure and its results are gathered in index order,
//! so a trial is bit-identical with one thread or many, and a [`TrialState`] that was
//! serialised after a generation resumes bit-identically.

mod adaptive;
mod cmaes;
mod de;
mod evaluate;
mod mapelites;
mod normalised;
mod operators;
mod optimiser;
mod packed;
mod pareto;
mod settings;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use adaptive::Ga;
pub use cmaes::{Cmaes, CmaesSettings, CmaesState, Restarts};
pub use de::{De, DeSettings, DeState, DeStrategy};
pub use mapelites::{MapElites, MapElitesSettings, MapElitesState};
pub use normalised::{decode, mirror};
pub use optimiser::{Optimiser, OptimiserSettings};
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
/// | field | GA | DE | CMA-ES | MAP-Elites |
/// | --- | --- | --- | --- | --- |
/// | `mode` | explore / exploit | exploit | explore in a generation that (re)started a run, else exploit | explore while growing the archive, exploit while refining |
/// | `p_c` | crossover fraction | CR | axis ratio √(λ_max/λ_min) of C | the archive's coverage (filled bins / bins) |
/// | `p_m` | per-gene mutation rate | F | λ, offspring per iteration of the current run | F |
/// | `sigma` | Gaussian σ_k (fraction of range) | mean normalised length of the steps from targets to trial vectors | σ (fraction of range) | mean normalised length of the steps from parents (or targets) to children |
///
/// Best, mean and worst describe the GA's evaluated population, DE's target population after
/// selection, CMA-ES's evaluated offspring, MAP-Elites's archive (its targets while
/// refining).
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

/// The random stream of trial `trial` of a job seeded `seed`.
pub fn trial_rng(seed: u64, trial: u32) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(u64::from(trial));
    rng
}

/// What DE, CMA-ES and MAP-Elites keep in a [`TrialState`] beyond the shared fields (the GA
/// keeps nothing more, so its checkpoints are unchanged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
// Externally tagged (`{"de": {…}}`): an internally tagged enum buffers its content, which
// cannot hold the 128-bit word position of a serialised ChaCha8 stream.
#[serde(rename_all = "snake_case")]
pub enum SearchState {
    /// Differential evolution's target population.
    De(DeState),
    /// CMA-ES's distribution and the iteration in progress.
    Cmaes(Box<CmaesState>),
    /// MAP-Elites's archive, its refinement's targets and the batch in flight.
    MapElites(MapElitesState),
}
