//! MAP-Elites (Mouret & Clune, "Illuminating search spaces by mapping elites", 2015) over one
//! behaviour descriptor, with differential variation, then a DE/best/1/bin refinement that
//! starts from the best elites.
//!
//! Where the fitness landscape is deceptive — the best jumps need several genes placed
//! together and no gradual improvement leads there (the no-slip problems, where holding the
//! leg still before pushing dilutes the slip fraction) — an optimiser that keeps only its
//! fittest points settles in the nearest basin. MAP-Elites keeps the fittest genome of each
//! *behaviour* instead: the behaviour is [`Score::behaviour`](super::Score::behaviour) (the
//! leg problem: the stance's duration over t_max), cut into `bins` equal bins of [0, 1], and
//! the archive holds one elite per bin. Jumps that stand still longer before they push are
//! kept beside the quick ones and improved on their own terms until they overtake them.
//!
//! One trial, in generations of `population` evaluations:
//! - Generation 0 evaluates a uniform random population of the normalised box.
//! - Each later *archive* generation breeds `population` children from the archive: a
//!   parent by a tournament of `tournament` elites (uniform picks, the first of the fittest
//!   wins; 2–4 by the number of genes), a mutant `parent + F·(x_r1 − x_r2)` of two other
//!   elites, binomial crossover with the parent (CR, at least one gene from the mutant),
//!   mirrored into the box. A child replaces the elite of its bin when it is at least as
//!   fit (or fills an empty bin). With fewer than three elites a child is a uniform random
//!   point.
//! - The last `round(refine · generations)` generations (the first generation is always an
//!   archive generation) refine: the targets are the elites, fittest first, at most
//!   `population` of them; each generation makes `population` trial vectors
//!   `x_best + F·(x_r1 − x_r2)` crossed with target `j mod P`, and a trial replaces its target
//!   when at least as fit (trials sharing a target compete in order). Refined points enter
//!   the archive too.
//!
//! Every draw comes from the trial's stream in a fixed order, so a trial is deterministic per
//! (seed, trial) and the same with any number of threads; the state (archive, targets, the
//! batch in flight) is a checkpoint, so a trial resumes bit for bit.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::evaluate::{evaluate_behaviours, scored, summarise};
use super::normalised::{
    Described, asking, describe, mirror, normalise, unevaluated, uniform_point, uniform_population,
};
use super::settings::{
    SettingsError, check_budget, check_count, check_differential, check_fraction, check_genes,
};
use super::{
    Best, Fitness, GeneBounds, GenerationRecord, Individual, Mode, SearchState, StepOutput,
    TrialState, packed, trial_rng,
};

/// The settings of MAP-Elites.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapElitesSettings {
    /// Evaluations per generation (4–10 000; default 150).
    pub population: u32,
    /// Generations per trial (1–10 000; default 200).
    pub generations: u32,
    /// Bins of the behaviour, [0, 1] cut into equal parts (1–10 000; default 80).
    pub bins: u32,
    /// Differential weight F, in (0, 2] (default 0.5).
    pub f: f64,
    /// Crossover probability CR, in [0, 1] (default 0.9).
    pub cr: f64,
    /// The fraction of the generations that refine the best elites, in [0, 1] (default
    /// 0.25).
    pub refine: f64,
    /// Elites drawn (uniformly, with replacement) for each archive child's parent; the
    /// fittest of them, the first drawn among equals, is the parent. 1–100; the default
    /// depends on the number of genes ([`MapElitesSettings::tournament_for`]); a settings
    /// document without it (written before it existed) reads as 2, what it was then.
    #[serde(default = "two")]
    pub tournament: u32,
}

fn two() -> u32 {
    2
}

impl Default for MapElitesSettings {
    /// The paper's budget (150 × 200), 80 bins, F = 0.5, CR = 0.9, the last quarter refining,
    /// a tournament of two (the default of up to 12 genes; [`MapElitesSettings::for_genes`]
    /// gives any problem's), chosen on profile4-noslip (`docs/optimisers.md`).
    fn default() -> Self {
        MapElitesSettings {
            population: 150,
            generations: 200,
            bins: 80,
            f: 0.5,
            cr: 0.9,
            refine: 0.25,
            tournament: 2,
        }
    }
}

impl MapElitesSettings {
    /// The defaults for a problem of `genes` genes: [`Default`] with the tournament of
    /// [`MapElitesSettings::tournament_for`].
    pub fn for_genes(genes: usize) -> MapElitesSettings {
        MapElitesSettings {
            tournament: Self::tournament_for(genes),
            ..MapElitesSettings::default()
        }
    }

    /// The default tournament of a problem of `genes` genes: round(genes/5) clamped to 2–4,
    /// so 2 up to 12 genes, 3 for 13–17, 4 from 18. The more genes, the less likely a
    /// differential child of an arbitrary elite improves on anything, and the more the
    /// archive gains from breeding its fitter elites — up to a point, past which it loses
    /// the held stance (the sweep behind the clamp: `docs/optimisers.md`).
    pub fn tournament_for(genes: usize) -> u32 {
        ((genes as f64 / 5.0).round() as u32).clamp(2, 4)
    }

    /// Check every bound; the error names the field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        check_budget(self.population, self.generations, "MAP-Elites")?;
        check_differential(self.f, self.cr)?;
        check_count("bins", self.bins, 1, 10_000)?;
        check_count("tournament", self.tournament, 1, 100)?;
        check_fraction("refine", self.refine)
    }

    /// Generations that grow the archive: all but the refining ones, at least the first.
    pub fn archive_generations(&self) -> u32 {
        let refining = (self.refine * f64::from(self.generations)).round() as u32;
        self.generations.saturating_sub(refining).max(1)
    }
}

/// MAP-Elites's part of a [`TrialState`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapElitesState {
    /// The archive's elites in normalised coordinates with their fitnesses, in bin order.
    #[serde(with = "packed")]
    pub elites: Vec<Individual>,
    /// The bin of each elite, ascending.
    pub bins: Vec<u32>,
    /// The refinement's targets (empty until it begins).
    #[serde(with = "packed")]
    pub targets: Vec<Individual>,
    /// The normalised coordinates of `TrialState::population` (the batch being evaluated).
    #[serde(with = "packed")]
    pub trials: Vec<Individual>,
    /// In the refinement: the target each trial of the batch competes for.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slots: Vec<u32>,
}

/// MAP-Elites over a box of genes.
#[derive(Debug, Clone)]
pub struct MapElites {
    settings: MapElitesSettings,
    genes: Vec<GeneBounds>,
    parallel: bool,
}

impl MapElites {
    /// MAP-Elites with validated `settings` over `genes`.
    pub fn new(
        settings: MapElitesSettings,
        genes: Vec<GeneBounds>,
    ) -> Result<MapElites, SettingsError> {
        settings.validate()?;
        check_genes(&genes)?;
        Ok(MapElites {
            settings,
            genes,
            parallel: true,
        })
    }

    /// The same optimiser evaluating populations on the calling thread (same results).
    pub fn sequential(mut self) -> MapElites {
        self.parallel = false;
        self
    }

    /// The settings.
    pub fn settings(&self) -> &MapElitesSettings {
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
        let search = MapElitesState {
            elites: Vec::new(),
            bins: Vec::new(),
            targets: Vec::new(),
            trials,
            slots: Vec::new(),
        };
        self.state(0, search, rng, 0, None)
    }

    fn state(
        &self,
        generation: u32,
        search: MapElitesState,
        rng: ChaCha8Rng,
        evaluations: u64,
        best: Option<Best>,
    ) -> TrialState {
        let mut search = search;
        let trials = std::mem::take(&mut search.trials);
        let search = move |trials| SearchState::MapElites(MapElitesState { trials, ..search });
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

    /// The bin of a behaviour: [0, 1] in `bins` equal parts, NaN in the first.
    fn bin(&self, behaviour: f64) -> u32 {
        let bins = self.settings.bins;
        if behaviour.is_nan() {
            return 0;
        }
        ((behaviour.clamp(0.0, 1.0) * f64::from(bins)) as u32).min(bins - 1)
    }

    /// Evaluate the batch, file it in the archive (and, refining, let it compete for its
    /// targets), record the generation, and breed the next batch. A state without
    /// MAP-Elites's part (a damaged checkpoint) starts an empty archive with its population.
    pub fn step<F>(&self, state: &mut TrialState, fitness: &F) -> StepOutput
    where
        F: Fitness + ?Sized,
    {
        let k = state.generation;
        let (evaluated_count, behaviours) =
            evaluate_behaviours(&mut state.population, fitness, self.parallel);
        state.evaluations += evaluated_count;
        let mut search = match state.search.take() {
            Some(SearchState::MapElites(search))
                if search.trials.len() == state.population.len() =>
            {
                search
            }
            _ => MapElitesState {
                elites: Vec::new(),
                bins: Vec::new(),
                targets: Vec::new(),
                trials: normalise(&self.genes, &state.population),
                slots: Vec::new(),
            },
        };
        let (scores, evaluated) = scored(&state.population);

        let trials = std::mem::take(&mut search.trials);
        let slots = std::mem::take(&mut search.slots);
        for (j, (trial, (&score, &behaviour))) in trials
            .iter()
            .zip(scores.iter().zip(&behaviours))
            .enumerate()
        {
            if let Some(&slot) = slots.get(j)
                && let Some(target) = search.targets.get_mut(slot as usize)
                && score >= target.fitness.unwrap_or(f64::NEG_INFINITY)
            {
                *target = evaluated_at(&trial.genome, score);
            }
            if score > f64::NEG_INFINITY {
                self.file(&mut search, &trial.genome, score, behaviour);
            }
        }

        let refining = !search.targets.is_empty();
        // What the record describes: the targets while refining, else the archive — or, while
        // the archive is empty (every fitness NaN so far), the batch itself.
        let scored: Vec<Individual>;
        let described = if refining {
            &search.targets
        } else if search.elites.is_empty() {
            scored = trials
                .iter()
                .zip(&scores)
                .map(|(t, &f)| evaluated_at(&t.genome, f))
                .collect();
            &scored
        } else {
            &search.elites
        };
        let Described {
            best_fitness,
            mean_fitness,
            worst_fitness,
            best_genome,
            diversity,
            ..
        } = describe(&self.genes, described, &mut state.best, k);
        let coverage = search.elites.len() as f64 / f64::from(self.settings.bins);

        let next = k + 1;
        if next >= self.settings.archive_generations() && search.targets.is_empty() {
            search.targets = self.first_targets(&search);
        }
        let (batch, slots, step_size) = if search.targets.is_empty() {
            let (batch, step) = self.children(&search.elites, &mut state.rng);
            (batch, Vec::new(), step)
        } else {
            self.refinements(&search.targets, &mut state.rng)
        };
        search.trials = batch;
        search.slots = slots;
        let rng = state.rng.clone();
        *state = self.state(next, search, rng, state.evaluations, state.best.take());
        state.sigma = step_size;
        StepOutput {
            record: GenerationRecord {
                generation: k,
                best_fitness,
                mean_fitness,
                worst_fitness,
                diversity,
                mode: if refining {
                    Mode::Exploit
                } else {
                    Mode::Explore
                },
                p_c: coverage,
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

    /// File a point in the archive: it takes its bin when empty or no fitter than it.
    fn file(&self, search: &mut MapElitesState, genome: &[f64], score: f64, behaviour: f64) {
        let bin = self.bin(behaviour);
        match search.bins.binary_search(&bin) {
            Ok(at) => {
                if score >= search.elites[at].fitness.unwrap_or(f64::NEG_INFINITY) {
                    search.elites[at] = evaluated_at(genome, score);
                }
            }
            Err(at) => {
                search.bins.insert(at, bin);
                search.elites.insert(at, evaluated_at(genome, score));
            }
        }
    }

    /// The refinement's targets: the elites, fittest first (ties in bin order), at most
    /// `population`.
    fn first_targets(&self, search: &MapElitesState) -> Vec<Individual> {
        let mut order: Vec<usize> = (0..search.elites.len()).collect();
        let fitness = |i: usize| search.elites[i].fitness.unwrap_or(f64::NEG_INFINITY);
        order.sort_by(|&a, &b| fitness(b).total_cmp(&fitness(a)));
        order
            .into_iter()
            .take(self.settings.population as usize)
            .map(|i| search.elites[i].clone())
            .collect()
    }

    /// An archive generation's children, and their mean normalised distance from their
    /// parents. Draws per child, in order: `tournament` picks, r1 and r2 (distinct, neither
    /// the parent), the forced gene, one uniform per gene — or, with fewer than three elites,
    /// one uniform per gene.
    fn children(&self, elites: &[Individual], rng: &mut ChaCha8Rng) -> (Vec<Individual>, f64) {
        let n = elites.len();
        let dimensions = self.genes.len();
        let fitness = |i: usize| elites[i].fitness.unwrap_or(f64::NEG_INFINITY);
        let mut total_step = 0.0;
        let mut batch = Vec::with_capacity(self.settings.population as usize);
        for _ in 0..self.settings.population {
            if n < 3 {
                batch.push(unevaluated(uniform_point(dimensions, rng)));
                continue;
            }
            let mut parent = rng.random_range(0..n);
            for _ in 1..self.settings.tournament {
                let rival = rng.random_range(0..n);
                if fitness(rival) > fitness(parent) {
                    parent = rival;
                }
            }
            let [r1, r2] = distinct_pair(n, parent, rng);
            let x = |i: usize, g: usize| elites[i].genome[g];
            let (genome, step) = self.cross(rng, dimensions, |g| {
                (
                    x(parent, g),
                    x(parent, g) + self.settings.f * (x(r1, g) - x(r2, g)),
                )
            });
            total_step += step;
            batch.push(unevaluated(genome));
        }
        (batch, total_step / f64::from(self.settings.population))
    }

    /// A refining generation's trial vectors with the target each competes for, and their
    /// mean normalised distance from their targets. Draws per trial, in order: r1 and r2
    /// (distinct, neither the target), the forced gene, one uniform per gene — or, with fewer
    /// than three targets, one uniform per gene.
    fn refinements(
        &self,
        targets: &[Individual],
        rng: &mut ChaCha8Rng,
    ) -> (Vec<Individual>, Vec<u32>, f64) {
        let p = targets.len();
        let dimensions = self.genes.len();
        let fitnesses: Vec<f64> = targets
            .iter()
            .map(|t| t.fitness.unwrap_or(f64::NEG_INFINITY))
            .collect();
        let (best, ..) = summarise(&fitnesses);
        let mut total_step = 0.0;
        let mut batch = Vec::with_capacity(self.settings.population as usize);
        let mut slots = Vec::with_capacity(self.settings.population as usize);
        for j in 0..self.settings.population as usize {
            let target = j % p;
            slots.push(target as u32);
            if p < 3 {
                batch.push(unevaluated(uniform_point(dimensions, rng)));
                continue;
            }
            let [r1, r2] = distinct_pair(p, target, rng);
            let x = |i: usize, g: usize| targets[i].genome[g];
            let (genome, step) = self.cross(rng, dimensions, |g| {
                (
                    x(target, g),
                    x(best, g) + self.settings.f * (x(r1, g) - x(r2, g)),
                )
            });
            total_step += step;
            batch.push(unevaluated(genome));
        }
        (
            batch,
            slots,
            total_step / f64::from(self.settings.population),
        )
    }

    /// Binomial crossover of a base point with a mutant (`pair(g)` = (base, mutant) of gene
    /// g), the mutant's genes mirrored into the box; returns the point and its distance from
    /// the base.
    fn cross(
        &self,
        rng: &mut ChaCha8Rng,
        dimensions: usize,
        pair: impl Fn(usize) -> (f64, f64),
    ) -> (Vec<f64>, f64) {
        let forced = rng.random_range(0..dimensions);
        let mut genome = Vec::with_capacity(dimensions);
        let mut step = 0.0;
        for g in 0..dimensions {
            let crossover = rng.random::<f64>() < self.settings.cr || g == forced;
            let (base, mutant) = pair(g);
            let value = if crossover { mirror(mutant) } else { base };
            step += (value - base) * (value - base);
            genome.push(value);
        }
        (genome, step.sqrt())
    }
}

/// Two distinct indices of `0..n`, neither `exclude` (n ≥ 3).
fn distinct_pair(n: usize, exclude: usize, rng: &mut ChaCha8Rng) -> [usize; 2] {
    let r1 = loop {
        let r = rng.random_range(0..n);
        if r != exclude {
            break r;
        }
    };
    let r2 = loop {
        let r = rng.random_range(0..n);
        if r != exclude && r != r1 {
            break r;
        }
    };
    [r1, r2]
}

fn evaluated_at(genome: &[f64], fitness: f64) -> Individual {
    Individual {
        genome: genome.to_vec(),
        fitness: Some(fitness),
        cost: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> MapElitesSettings {
        MapElitesSettings {
            population: 20,
            generations: 40,
            bins: 10,
            ..MapElitesSettings::default()
        }
    }

    #[test]
    fn the_last_quarter_refines_and_the_first_generation_always_grows_the_archive() {
        assert_eq!(MapElitesSettings::default().archive_generations(), 150);
        let all = MapElitesSettings {
            refine: 1.0,
            ..settings()
        };
        assert_eq!(all.archive_generations(), 1);
        let none = MapElitesSettings {
            refine: 0.0,
            ..settings()
        };
        assert_eq!(none.archive_generations(), 40);
    }

    #[test]
    fn behaviours_fall_in_equal_bins_and_nan_in_the_first() {
        let me = MapElites::new(settings(), vec![GeneBounds::real(0.0, 1.0)]).unwrap();
        for (behaviour, bin) in [
            (0.0, 0),
            (0.099, 0),
            (0.1, 1),
            (0.55, 5),
            (1.0, 9),
            (7.0, 9),
            (-1.0, 0),
            (f64::NAN, 0),
        ] {
            assert_eq!(me.bin(behaviour), bin, "behaviour {behaviour}");
        }
    }

    #[test]
    fn an_elite_is_replaced_only_by_a_point_at_least_as_fit_in_its_bin() {
        let me = MapElites::new(settings(), vec![GeneBounds::real(0.0, 1.0)]).unwrap();
        let mut search = MapElitesState {
            elites: Vec::new(),
            bins: Vec::new(),
            targets: Vec::new(),
            trials: Vec::new(),
            slots: Vec::new(),
        };
        me.file(&mut search, &[0.1], 1.0, 0.55);
        me.file(&mut search, &[0.2], 0.5, 0.52);
        me.file(&mut search, &[0.3], 2.0, 0.05);
        me.file(&mut search, &[0.4], 1.0, 0.58);
        assert_eq!(search.bins, vec![0, 5]);
        assert_eq!(search.elites[0].genome, vec![0.3]);
        assert_eq!(
            search.elites[1].genome,
            vec![0.4],
            "ties go to the newcomer"
        );
    }
}
