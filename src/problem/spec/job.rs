//! The validated job: [`JobRequest::validate`] turns a request into a [`JobSpec`] that
//! cannot be invalid, and [`JobSpec::to_request`] writes it back fully explicit for storage.

use super::optimiser::resolve_optimiser;
use super::preset::Preset;
use super::problem::resolve_problem;
use super::request::{
    GaRequest, GeneRequest, JobRequest, OptimiserKind, OptimiserRequest, ProblemRequest,
};
use super::{MAX_SEED, SpecError};
use crate::ga::OptimiserSettings;
use crate::model::Robot;
use crate::problem::{Objective, Problem, ProblemKind, Setting};

/// A validated job: everything concrete, nothing left to check.
#[derive(Debug, Clone, PartialEq)]
pub struct JobSpec {
    /// Display name.
    pub name: String,
    /// The preset it started from, if any.
    pub preset: Option<Preset>,
    /// The search problem.
    pub problem: Problem,
    /// The optimiser and its settings.
    pub optimiser: OptimiserSettings,
    /// Independent trials.
    pub trials: u32,
    /// Job seed.
    pub seed: u64,
    /// Store every evaluated individual.
    pub record_evaluations: bool,
}

impl JobRequest {
    /// Validate into a job. `seed_if_missing` supplies the seed when the request has none
    /// (the API draws one; the CLI uses 1).
    pub fn validate(&self, seed_if_missing: u64) -> Result<JobSpec, SpecError> {
        let preset = match &self.preset {
            None => None,
            Some(name) => Some(Preset::parse(name).ok_or_else(|| {
                SpecError::new(
                    "preset",
                    format!(
                        "unknown preset {name:?}: expected one of {}",
                        Preset::ALL.map(Preset::name).join(", ")
                    ),
                )
            })?),
        };
        let name = match &self.name {
            Some(name) => {
                let trimmed = name.trim();
                if trimmed.is_empty() || trimmed.chars().count() > 200 {
                    return Err(SpecError::new(
                        "name",
                        "must be 1 to 200 characters (not only spaces)",
                    ));
                }
                if trimmed.chars().any(char::is_control) {
                    return Err(SpecError::new(
                        "name",
                        "must not contain control characters",
                    ));
                }
                trimmed.to_string()
            }
            None => preset.map_or("custom", Preset::name).to_string(),
        };
        let robot = match &self.robot {
            None => Robot::PROTOTYPE,
            Some(input) => input
                .resolve("robot.")
                .map_err(|e| SpecError::new(e.field, e.message))?,
        };
        let base = preset.map(Preset::problem).unwrap_or_default();
        let mut problem = resolve_problem(
            &base,
            self.problem.as_ref().unwrap_or(&Default::default()),
            robot,
        )?;
        if let Some(objective) = &self.objective {
            problem.objective = objective
                .resolve(&problem.robot)
                .map_err(|(field, message)| {
                    SpecError::new(format!("objective.{field}"), message)
                })?;
        }
        let optimiser = resolve_optimiser(self.ga.as_ref(), self.optimiser.as_ref(), &problem)?;
        if problem.objective.pareto().is_some() && optimiser.ga().is_none() {
            return Err(SpecError::new(
                "objective.kind",
                format!(
                    "a pareto search needs the GA (NSGA-II's ranking in the paper's GA); \
                     optimiser.kind = {} optimises one fitness: use height or penalised",
                    optimiser.kind()
                ),
            ));
        }
        let trials = self.trials.unwrap_or(30);
        if !(1..=1000).contains(&trials) {
            return Err(SpecError::new(
                "trials",
                format!("must be between 1 and 1000, got {trials}"),
            ));
        }
        let seed = self.seed.unwrap_or(seed_if_missing);
        if seed > MAX_SEED {
            return Err(SpecError::new(
                "seed",
                format!("must be between 0 and {MAX_SEED}, got {seed}"),
            ));
        }
        Ok(JobSpec {
            name,
            preset,
            problem,
            optimiser,
            trials,
            seed,
            record_evaluations: self.record_evaluations.unwrap_or(false),
        })
    }
}

impl JobSpec {
    /// The job's optimiser over its problem's genes, ranking by two objectives when the
    /// objective is a Pareto search (refused for an optimiser other than the GA, which
    /// validation already does).
    pub fn optimiser(&self) -> Result<crate::ga::Optimiser, crate::ga::SettingsError> {
        crate::ga::Optimiser::new(self.optimiser, self.problem.bounds())?
            .with_pareto(self.problem.objective.pareto())
    }

    /// The fully explicit request of this job: what is stored, and what re-validates to the
    /// same job.
    pub fn to_request(&self) -> JobRequest {
        let genes = self
            .problem
            .genes
            .iter()
            .map(|gene| {
                let request = match gene.setting {
                    Setting::Free { lo, hi } => GeneRequest::Range([lo, hi]),
                    Setting::Fixed(value) => GeneRequest::Fixed(value),
                };
                (gene.param.name(), request)
            })
            .collect();
        // The GA is stored as `ga` (the form of every older job); the others as `optimiser`.
        let (ga, optimiser) = match &self.optimiser {
            OptimiserSettings::Ga(ga) => (
                Some(GaRequest {
                    population: Some(ga.population),
                    generations: Some(ga.generations),
                    elite: Some(ga.elite),
                    p_c1: Some(ga.p_c1),
                    p_c2: Some(ga.p_c2),
                    p_m1: Some(ga.p_m1),
                    p_m2: Some(ga.p_m2),
                    gamma_min: Some(ga.gamma_min),
                    sigma_scale: Some(ga.sigma_scale),
                    sigma_shrink: Some(ga.sigma_shrink),
                }),
                None,
            ),
            OptimiserSettings::De(de) => (
                None,
                Some(OptimiserRequest {
                    population: Some(de.population),
                    generations: Some(de.generations),
                    f: Some(de.f),
                    cr: Some(de.cr),
                    strategy: Some(de.strategy),
                    ..OptimiserRequest::of(OptimiserKind::De)
                }),
            ),
            OptimiserSettings::Cmaes(cmaes) => (
                None,
                Some(OptimiserRequest {
                    population: Some(cmaes.population),
                    generations: Some(cmaes.generations),
                    sigma0: Some(cmaes.sigma0),
                    restarts: Some(cmaes.restarts),
                    ..OptimiserRequest::of(OptimiserKind::Cmaes)
                }),
            ),
            OptimiserSettings::MapElites(me) => (
                None,
                Some(OptimiserRequest {
                    population: Some(me.population),
                    generations: Some(me.generations),
                    bins: Some(me.bins),
                    f: Some(me.f),
                    cr: Some(me.cr),
                    refine: Some(me.refine),
                    tournament: Some(me.tournament),
                    ..OptimiserRequest::of(OptimiserKind::MapElites)
                }),
            ),
        };
        JobRequest {
            name: Some(self.name.clone()),
            preset: self.preset.map(|p| p.name().to_string()),
            problem: Some(ProblemRequest {
                // Written only when not the leg, so leg jobs are stored as before.
                kind: (self.problem.kind != ProblemKind::Leg).then_some(self.problem.kind),
                hip_steps: Some(self.problem.hip_steps),
                knee_steps: Some(self.problem.knee_steps),
                full_current: Some(self.problem.full_current),
                enforce_slip: Some(self.problem.enforce_slip),
                model: Some(self.problem.model),
                genes,
            }),
            ga,
            optimiser,
            trials: Some(self.trials),
            seed: Some(self.seed),
            record_evaluations: Some(self.record_evaluations),
            robot: Some(self.problem.robot.to_input()),
            // Older jobs' specs have no objective: the height stays implicit, so they store
            // as they did.
            objective: (self.problem.objective != Objective::Height)
                .then(|| self.problem.objective.to_request()),
        }
    }

    /// A one-line summary: preset or problem shape, slip rule, model, optimiser (when not the
    /// GA) and size.
    pub fn summary(&self) -> String {
        let shape = match self.preset {
            Some(p) => p.name().to_string(),
            None => format!(
                "custom: {} free genes ({})",
                self.problem.bounds().len(),
                self.problem.free_names().join(", ")
            ),
        };
        let changed = self.problem.robot.differences(&Robot::PROTOTYPE);
        let robot = if changed.is_empty() {
            String::new()
        } else {
            let fields: Vec<String> = changed
                .iter()
                .map(|(field, value, _)| format!("{field} = {value}"))
                .collect();
            format!("; robot {}", fields.join(", "))
        };
        let optimiser = match &self.optimiser {
            OptimiserSettings::Ga(_) => String::new(),
            OptimiserSettings::De(de) => format!("; DE {}", de.strategy.as_str()),
            OptimiserSettings::Cmaes(cmaes) => {
                format!("; CMA-ES, restarts {}", cmaes.restarts.as_str())
            }
            OptimiserSettings::MapElites(me) => {
                format!(
                    "; MAP-Elites, {} bins, tournament {}, refine {}",
                    me.bins, me.tournament, me.refine
                )
            }
        };
        let objective = match self.problem.objective {
            Objective::Height => String::new(),
            Objective::Penalised { energy, weight } => {
                format!("; penalised by {weight} m/J × energy {energy:?}").to_lowercase()
            }
            Objective::Pareto { cost, .. } => format!("; pareto height vs {}", cost.as_str()),
        };
        let synthetic = match self.problem.kind {
            ProblemKind::Leg => "",
            ProblemKind::SyntheticWriteBench => {
                "SYNTHETIC WRITE BENCHMARK (not a leg model, not a paper problem): "
            }
        };
        format!(
            "{synthetic}{shape}; slip {}; model {}{robot}{optimiser}{objective}; {} trials × {} generations × {}",
            if self.problem.enforce_slip {
                "enforced"
            } else {
                "ignored"
            },
            self.problem.model.as_str(),
            self.trials,
            self.optimiser.generations(),
            self.optimiser.population()
        )
    }
}
