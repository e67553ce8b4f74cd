//! The optimisers a job may choose — the paper's adaptive GA ([`Ga`]), differential
//! evolution ([`De`]), CMA-ES ([`Cmaes`]) and MAP-Elites ([`MapElites`]) — behind one
//! ask/tell interface: [`Optimiser::start`]
//! gives a trial's [`TrialState`], each [`Optimiser::step`] evaluates the batch the state
//! asks for (`state.population`), tells the optimiser the results, records the generation
//! and asks for the next batch. The worker, `evojump run`, the store and the API only ever
//! see this interface, so every optimiser shares the trial loop, the batch fitness
//! interface, the generation record, checkpoints and the storage schema.

use super::adaptive::Ga;
use super::cmaes::{Cmaes, CmaesSettings};
use super::de::{De, DeSettings};
use super::mapelites::{MapElites, MapElitesSettings};
use super::pareto::ParetoSettings;
use super::settings::{GaSettings, SettingsError};
use super::{Fitness, GeneBounds, StepOutput, TrialState};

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
