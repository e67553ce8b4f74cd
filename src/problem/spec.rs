//! The job spec: the one serde type that `POST /jobs`, `evojump run --spec` and the stored
//! jobs share ([`JobRequest`]), and its validation into a [`JobSpec`] that cannot be invalid.
//!
//! A preset is only a filled-in request: its fields are the base and everything the user
//! writes overrides them. The stored form of a job is [`JobSpec::to_request`]: fully explicit,
//! so re-validating it gives the same job even if a preset's definition changes later.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::objective::{Objective, ObjectiveRequest};
use super::space::{Gene, Param, Problem, ProblemKind, Setting};
use crate::ga::{
    CmaesSettings, DeSettings, DeStrategy, GaSettings, MapElitesSettings, OptimiserSettings,
    Restarts,
};
use crate::model::{self, Robot, RobotInput, Variant, params};

/// Largest seed: 2⁵³ − 1, so that seeds survive JSON numbers in every client.
pub const MAX_SEED: u64 = (1 << 53) - 1;
/// Most current steps per motor in a profile (the model's bound).
pub const MAX_STEPS: u8 = model::MAX_PROFILE_STEPS as u8;

/// Table II's y_b0 range ends at 0.28 m, beyond the fully extended leg (2l = 0.2794 m); the
/// presets stop at 0.2793 m, the highest start at which the leg is not yet fully extended
/// (for any robot: [`y_b0_range`]).
pub const Y_B0_RANGE: [f64; 2] = [0.01, 0.2793];
/// Table II: time stamps, s.
pub const TIME_RANGE: [f64; 2] = [0.01, 0.75];
/// Table II: hip current, A (for any robot: scaled by its hip motor's I_max / 7.5 A).
pub const HIP_CURRENT_RANGE: [f64; 2] = [-7.5, 2.0];
/// Table II: knee current, A (for any robot: scaled by its knee motor's I_max / 12 A).
pub const KNEE_CURRENT_RANGE: [f64; 2] = [-2.0, 12.0];
/// Foot offset range of the no-slip presets, m (the paper gives none; ±10 cm keeps most
/// start heights valid).
pub const FOOT_RANGE: [f64; 2] = [-0.1, 0.1];
/// Table V: gear ratios.
pub const GEAR_RANGE: [f64; 2] = [5.0, 1000.0];
/// Table V: spring stiffness, N·m/rad.
pub const STIFFNESS_RANGE: [f64; 2] = [1.0, 500.0];
/// Largest gear ratio a spec may ask for.
pub const MAX_GEAR: f64 = 10_000.0;
/// Largest spring stiffness a spec may ask for, N·m/rad.
pub const MAX_STIFFNESS: f64 = 100_000.0;

/// A named problem of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub enum Preset {
    /// Table III, Eq. 14: [y_b0, i_h0, i_k0], no profile steps, slip ignored.
    #[serde(rename = "crouch")]
    Crouch,
    /// Table IV, Eq. 15: one step per motor, slip ignored.
    #[serde(rename = "profile1")]
    Profile1,
    /// Section IV "Eliminating slip": φ2 + x_f0, slip enforced.
    #[serde(rename = "profile1-noslip", alias = "profile-noslip")]
    Profile1NoSlip,
    /// The same with four steps per motor.
    #[serde(rename = "profile4-noslip")]
    Profile4NoSlip,
    /// Tables V–VI, Eq. 16: [y_b0, ρ, n_h, n_k, K_t, K_s], full current from t = 0.
    #[serde(rename = "actuator")]
    Actuator,
}

impl Preset {
    /// Every preset, in paper order.
    pub const ALL: [Preset; 5] = [
        Preset::Crouch,
        Preset::Profile1,
        Preset::Profile1NoSlip,
        Preset::Profile4NoSlip,
        Preset::Actuator,
    ];

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Crouch => "crouch",
            Preset::Profile1 => "profile1",
            Preset::Profile1NoSlip => "profile1-noslip",
            Preset::Profile4NoSlip => "profile4-noslip",
            Preset::Actuator => "actuator",
        }
    }

    /// Parse a preset name (also the design's alias `profile-noslip`).
    pub fn parse(name: &str) -> Option<Preset> {
        match name {
            "profile-noslip" => Some(Preset::Profile1NoSlip),
            other => Preset::ALL.into_iter().find(|p| p.name() == other),
        }
    }

    /// The preset as a problem request: the base that user fields override.
    pub fn problem(self) -> ProblemRequest {
        let range = |r: [f64; 2]| GeneRequest::Range(r);
        let (steps, genes, enforce_slip, full_current) = match self {
            Preset::Crouch => (0, vec![], false, false),
            Preset::Profile1 => (1, vec![], false, false),
            Preset::Profile1NoSlip => (1, vec![("x_f0", range(FOOT_RANGE))], true, false),
            Preset::Profile4NoSlip => (4, vec![("x_f0", range(FOOT_RANGE))], true, false),
            Preset::Actuator => (
                0,
                vec![
                    ("rho", range([0.0, 1.0])),
                    ("n_h", range(GEAR_RANGE)),
                    ("n_k", range(GEAR_RANGE)),
                    ("K_t", range(STIFFNESS_RANGE)),
                    ("K_s", range(STIFFNESS_RANGE)),
                ],
                false,
                true,
            ),
        };
        ProblemRequest {
            kind: None,
            hip_steps: Some(steps),
            knee_steps: Some(steps),
            full_current: Some(full_current),
            enforce_slip: Some(enforce_slip),
            model: None,
            genes: genes
                .into_iter()
                .map(|(name, gene)| (name.to_string(), gene))
                .collect(),
        }
    }
}

/// A parameter's setting in a request: `{"range": [lo, hi]}` or `{"fixed": value}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum GeneRequest {
    /// Evolve in [lo, hi].
    Range([f64; 2]),
    /// Hold at this value.
    Fixed(f64),
}

/// The problem part of a request. Every field is optional; omitted ones come from the preset
/// or the defaults (Table II ranges for y_b0 and the profile, the prototype otherwise).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ProblemRequest {
    /// `leg` (the default: simulate every genome), or `synthetic-write-bench`: not a leg
    /// model and not a paper problem, a benchmark of the write path whose fitness costs
    /// almost nothing ([`ProblemKind`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<ProblemKind>,
    /// Current steps on the hip motor (0–8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip_steps: Option<u8>,
    /// Current steps on the knee motor (0–8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knee_steps: Option<u8>,
    /// No current profile: full extending current from t = 0 (Section V).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub full_current: Option<bool>,
    /// Multiply the fitness by the slip factor f1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enforce_slip: Option<bool>,
    /// Model variant: `default` or `as_printed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub model: Option<Variant>,
    /// Parameter settings by gene name (`y_b0`, `x_f0`, `i_h0`, `t_h1`, …, `rho`, `n_h`,
    /// `n_k`, `K_t`, `K_s`); the group keys `i_h`, `t_h`, `i_k`, `t_k` set every step of a
    /// motor at once, a named step overrides its group.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub genes: BTreeMap<String, GeneRequest>,
}

/// GA settings of a request; omitted ones take the defaults of [`GaSettings::paper`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GaRequest {
    /// Population size S (2–10 000; default 150).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<u32>,
    /// Generations N per trial (1–10 000; default 200).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generations: Option<u32>,
    /// Elite count χ (< population; default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elite: Option<u32>,
    /// Crossover fraction in exploration (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_c1: Option<f64>,
    /// Crossover fraction in exploitation (default 0.8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_c2: Option<f64>,
    /// Per-gene rate of uniform mutation in exploration (default 0.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_m1: Option<f64>,
    /// Per-gene rate of Gaussian mutation in exploitation (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_m2: Option<f64>,
    /// Diversity threshold γ_min (default 0.05·√d).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma_min: Option<f64>,
    /// Initial Gaussian σ as a fraction of the range (default 0.08).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_scale: Option<f64>,
    /// Shrink of σ by the last generation (default 1: linearly to 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_shrink: Option<f64>,
}

/// Which optimiser a job runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum OptimiserKind {
    /// The paper's adaptive GA (the default).
    Ga,
    /// Differential evolution.
    De,
    /// CMA-ES.
    Cmaes,
    /// MAP-Elites over the jump's stance duration, then DE refinement.
    #[serde(rename = "mapelites")]
    MapElites,
}

impl OptimiserKind {
    /// The name used in JSON and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            OptimiserKind::Ga => "ga",
            OptimiserKind::De => "de",
            OptimiserKind::Cmaes => "cmaes",
            OptimiserKind::MapElites => "mapelites",
        }
    }
}

/// The optimiser of a request: `{"kind": "ga" | "de" | "cmaes" | "mapelites", …}` with that kind's
/// settings; omitted ones take their defaults. `kind = "ga"` takes the fields of
/// [`GaRequest`] (the same as the request's `ga` object).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OptimiserRequest {
    /// `ga` (the paper's adaptive GA), `de` (differential evolution), `cmaes` or
    /// `mapelites` (MAP-Elites over the stance's duration, then DE refinement).
    pub kind: OptimiserKind,
    /// Individuals evaluated per generation (GA 2–10 000, the others 4–10 000; default
    /// 150). CMA-ES: also λ of its first run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<u32>,
    /// Generations per trial (1–10 000; default 200).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generations: Option<u32>,
    /// GA: elite count χ (default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elite: Option<u32>,
    /// GA: crossover fraction in exploration (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_c1: Option<f64>,
    /// GA: crossover fraction in exploitation (default 0.8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_c2: Option<f64>,
    /// GA: per-gene rate of uniform mutation in exploration (default 0.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_m1: Option<f64>,
    /// GA: per-gene rate of Gaussian mutation in exploitation (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_m2: Option<f64>,
    /// GA: diversity threshold γ_min (default 0.05·√d).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma_min: Option<f64>,
    /// GA: initial Gaussian σ as a fraction of the range (default 0.08).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_scale: Option<f64>,
    /// GA: shrink of σ by the last generation (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_shrink: Option<f64>,
    /// DE and MAP-Elites: differential weight F in (0, 2] (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f: Option<f64>,
    /// DE and MAP-Elites: crossover probability CR in [0, 1] (default 0.9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cr: Option<f64>,
    /// DE: `rand1bin` (default), `best1bin` or `currenttobest1bin`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub strategy: Option<DeStrategy>,
    /// CMA-ES: initial step size σ₀ as a fraction of each gene's range, in (0, 1] (default
    /// 0.3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma0: Option<f64>,
    /// CMA-ES: `ipop` (default: restart with twice the population when a run stalls) or
    /// `none`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub restarts: Option<Restarts>,
    /// MAP-Elites: bins of the behaviour (the stance's duration over t_max), 1–10 000
    /// (default 80).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bins: Option<u32>,
    /// MAP-Elites: the fraction of the generations that refine the best elites by
    /// DE/best/1/bin, in [0, 1] (default 0.25; the first generation always grows the
    /// archive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<f64>,
    /// MAP-Elites: elites drawn for each archive child's parent tournament, the fittest
    /// wins; 1–100 (1 = uniform selection; default by the number of genes d:
    /// round(d/5) clamped to 2–4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tournament: Option<u32>,
}

impl OptimiserRequest {
    /// A request of `kind` with every setting left to its default.
    pub fn of(kind: OptimiserKind) -> OptimiserRequest {
        OptimiserRequest {
            kind,
            population: None,
            generations: None,
            elite: None,
            p_c1: None,
            p_c2: None,
            p_m1: None,
            p_m2: None,
            gamma_min: None,
            sigma_scale: None,
            sigma_shrink: None,
            f: None,
            cr: None,
            strategy: None,
            sigma0: None,
            restarts: None,
            bins: None,
            refine: None,
            tournament: None,
        }
    }

    /// The names of the settings given that `kind` does not have.
    fn foreign_fields(&self) -> Vec<&'static str> {
        let ga = [
            ("elite", self.elite.is_some()),
            ("p_c1", self.p_c1.is_some()),
            ("p_c2", self.p_c2.is_some()),
            ("p_m1", self.p_m1.is_some()),
            ("p_m2", self.p_m2.is_some()),
            ("gamma_min", self.gamma_min.is_some()),
            ("sigma_scale", self.sigma_scale.is_some()),
            ("sigma_shrink", self.sigma_shrink.is_some()),
        ];
        let differential = [("f", self.f.is_some()), ("cr", self.cr.is_some())];
        let strategy = [("strategy", self.strategy.is_some())];
        let cmaes = [
            ("sigma0", self.sigma0.is_some()),
            ("restarts", self.restarts.is_some()),
        ];
        let mapelites = [
            ("bins", self.bins.is_some()),
            ("refine", self.refine.is_some()),
            ("tournament", self.tournament.is_some()),
        ];
        let foreign: [&[(&'static str, bool)]; 4] = match self.kind {
            OptimiserKind::Ga => [&differential, &strategy, &cmaes, &mapelites],
            OptimiserKind::De => [&ga, &cmaes, &mapelites, &[]],
            OptimiserKind::Cmaes => [&ga, &differential, &strategy, &mapelites],
            OptimiserKind::MapElites => [&ga, &strategy, &cmaes, &[]],
        };
        foreign
            .into_iter()
            .flatten()
            .filter(|(_, given)| *given)
            .map(|(name, _)| *name)
            .collect()
    }
}

/// A search as submitted: a preset and/or an explicit problem, GA settings, trials, seed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct JobRequest {
    /// A name to find the job by (default: the preset's name, or `custom`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `crouch`, `profile1`, `profile1-noslip`, `profile4-noslip` or `actuator`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub preset: Option<String>,
    /// Problem settings (override the preset's).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::json::optional_object"
    )]
    pub problem: Option<ProblemRequest>,
    /// GA settings.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::json::optional_object"
    )]
    pub ga: Option<GaRequest>,
    /// The optimiser and its settings (default: the GA, whose settings may also be given
    /// as `ga`).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::json::optional_object"
    )]
    pub optimiser: Option<OptimiserRequest>,
    /// Independent GA runs (1–1000; default 30).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trials: Option<u32>,
    /// Random seed (0 – 2⁵³−1; default: drawn at submission and stored).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Store every evaluated individual (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record_evaluations: Option<bool>,
    /// The robot: any subset of its fields, the rest from the prototype (default: the
    /// prototype). Stored specs write every field.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::json::optional_object"
    )]
    #[schema(value_type = Option<Object>)]
    pub robot: Option<RobotInput>,
    /// What the search optimises (default `{"kind": "height"}`: the fitness of Eq. 11–12).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::json::optional_object"
    )]
    pub objective: Option<ObjectiveRequest>,
}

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

/// Why a request is not a valid job: the field (a dotted path) and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SpecError {
    /// Dotted path of the field, e.g. `ga.population` or `problem.genes.y_b0`.
    pub field: String,
    /// The rule broken, with the value.
    pub message: String,
}

impl SpecError {
    fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        SpecError {
            field: field.into(),
            message: message.into(),
        }
    }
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

/// The optimiser of `ga` and `optimiser` (at most one of them may set the GA's settings).
fn resolve_optimiser(
    ga: Option<&GaRequest>,
    optimiser: Option<&OptimiserRequest>,
    problem: &Problem,
) -> Result<OptimiserSettings, SpecError> {
    let Some(request) = optimiser else {
        return resolve_ga(ga.unwrap_or(&GaRequest::default()), problem, "ga")
            .map(OptimiserSettings::Ga);
    };
    if ga.is_some() {
        let message = match request.kind {
            OptimiserKind::Ga => {
                "give the GA's settings once: in ga or in optimiser, not both".to_string()
            }
            other => format!(
                "GA settings do not apply to optimiser.kind = {}: drop ga",
                other.as_str()
            ),
        };
        return Err(SpecError::new("ga", message));
    }
    if let Some(field) = request.foreign_fields().first() {
        return Err(SpecError::new(
            format!("optimiser.{field}"),
            format!(
                "is not a setting of optimiser.kind = {}",
                request.kind.as_str()
            ),
        ));
    }
    let prefixed =
        |e: crate::ga::SettingsError| SpecError::new(format!("optimiser.{}", e.field), e.message);
    let settings = match request.kind {
        OptimiserKind::Ga => {
            let ga = GaRequest {
                population: request.population,
                generations: request.generations,
                elite: request.elite,
                p_c1: request.p_c1,
                p_c2: request.p_c2,
                p_m1: request.p_m1,
                p_m2: request.p_m2,
                gamma_min: request.gamma_min,
                sigma_scale: request.sigma_scale,
                sigma_shrink: request.sigma_shrink,
            };
            return resolve_ga(&ga, problem, "optimiser").map(OptimiserSettings::Ga);
        }
        OptimiserKind::De => {
            let defaults = DeSettings::default();
            OptimiserSettings::De(DeSettings {
                population: request.population.unwrap_or(defaults.population),
                generations: request.generations.unwrap_or(defaults.generations),
                f: request.f.unwrap_or(defaults.f),
                cr: request.cr.unwrap_or(defaults.cr),
                strategy: request.strategy.unwrap_or(defaults.strategy),
            })
        }
        OptimiserKind::Cmaes => {
            let defaults = CmaesSettings::default();
            OptimiserSettings::Cmaes(CmaesSettings {
                population: request.population.unwrap_or(defaults.population),
                generations: request.generations.unwrap_or(defaults.generations),
                sigma0: request.sigma0.unwrap_or(defaults.sigma0),
                restarts: request.restarts.unwrap_or(defaults.restarts),
            })
        }
        OptimiserKind::MapElites => {
            let defaults = MapElitesSettings::for_genes(problem.bounds().len());
            OptimiserSettings::MapElites(MapElitesSettings {
                population: request.population.unwrap_or(defaults.population),
                generations: request.generations.unwrap_or(defaults.generations),
                bins: request.bins.unwrap_or(defaults.bins),
                f: request.f.unwrap_or(defaults.f),
                cr: request.cr.unwrap_or(defaults.cr),
                refine: request.refine.unwrap_or(defaults.refine),
                tournament: request.tournament.unwrap_or(defaults.tournament),
            })
        }
    };
    settings.validate().map_err(prefixed)?;
    Ok(settings)
}

fn resolve_ga(
    request: &GaRequest,
    problem: &Problem,
    prefix: &str,
) -> Result<GaSettings, SpecError> {
    let defaults = GaSettings::paper(problem.bounds().len());
    let settings = GaSettings {
        population: request.population.unwrap_or(defaults.population),
        generations: request.generations.unwrap_or(defaults.generations),
        elite: request.elite.unwrap_or(defaults.elite),
        p_c1: request.p_c1.unwrap_or(defaults.p_c1),
        p_c2: request.p_c2.unwrap_or(defaults.p_c2),
        p_m1: request.p_m1.unwrap_or(defaults.p_m1),
        p_m2: request.p_m2.unwrap_or(defaults.p_m2),
        gamma_min: request.gamma_min.unwrap_or(defaults.gamma_min),
        sigma_scale: request.sigma_scale.unwrap_or(defaults.sigma_scale),
        sigma_shrink: request.sigma_shrink.unwrap_or(defaults.sigma_shrink),
    };
    settings
        .validate()
        .map_err(|e| SpecError::new(format!("{prefix}.{}", e.field), e.message))?;
    Ok(settings)
}

/// The default y_b0 range of a robot: from 0.01 m (or the lowest start at which the leg is
/// not collapsed, if higher) to the highest multiple of 0.1 mm below full extension
/// (l_t + l_s)(1 − 10⁻⁴): [0.01, 0.2793] m on the prototype.
pub fn y_b0_range(robot: &Robot) -> [f64; 2] {
    let total = robot.leg_length();
    let top = ((total * params::C_EXTENDED * 1e4).ceil() - 1.0) / 1e4;
    let collapsed = (robot.l_t - robot.l_s).abs() + params::C_COLLAPSE * total;
    let bottom = (((collapsed * 1e4).floor() + 1.0) / 1e4).max(Y_B0_RANGE[0]);
    if bottom < top {
        [bottom, top]
    } else {
        // A leg too short for 0.1 mm steps: the valid interval's middle half.
        let span = total * params::C_EXTENDED - collapsed;
        [collapsed + span / 4.0, collapsed + 3.0 * span / 4.0]
    }
}

/// The default setting of a parameter in an explicit spec; `hip` is the hip motor whose
/// currents a profile commands.
fn default_setting(param: Param, robot: &Robot, hip: &model::Motor) -> Setting {
    let free = |[lo, hi]: [f64; 2]| Setting::Free { lo, hi };
    let knee = robot.knee_motor.i_max;
    let time_hi = TIME_RANGE[1].min(robot.t_max);
    match param {
        Param::YB0 => free(y_b0_range(robot)),
        Param::XF0 => Setting::Fixed(0.0),
        Param::HipCurrent(_) => free([
            -hip.i_max,
            HIP_CURRENT_RANGE[1] * hip.i_max / -HIP_CURRENT_RANGE[0],
        ]),
        Param::KneeCurrent(_) => free([KNEE_CURRENT_RANGE[0] * knee / KNEE_CURRENT_RANGE[1], knee]),
        Param::HipTime(_) | Param::KneeTime(_) => free([TIME_RANGE[0].min(time_hi / 2.0), time_hi]),
        Param::Rho => Setting::Fixed(0.0),
        Param::NH => Setting::Fixed(params::N_H_PROTOTYPE),
        Param::NK => Setting::Fixed(params::N_K_PROTOTYPE),
        Param::KT => Setting::Fixed(0.0),
        Param::KS => Setting::Fixed(params::K_S_PROTOTYPE),
    }
}

fn resolve_problem(
    base: &ProblemRequest,
    user: &ProblemRequest,
    robot: Robot,
) -> Result<Problem, SpecError> {
    let steps = |field: &str, value: Option<u8>| -> Result<u8, SpecError> {
        let value = value.unwrap_or(0);
        if value > MAX_STEPS {
            return Err(SpecError::new(
                format!("problem.{field}"),
                format!("must be between 0 and {MAX_STEPS}, got {value}"),
            ));
        }
        Ok(value)
    };
    let hip_steps = steps("hip_steps", user.hip_steps.or(base.hip_steps))?;
    let knee_steps = steps("knee_steps", user.knee_steps.or(base.knee_steps))?;
    let full_current = user.full_current.or(base.full_current).unwrap_or(false);
    if full_current && (hip_steps > 0 || knee_steps > 0) {
        return Err(SpecError::new(
            "problem.full_current",
            "a full-current problem has no profile: hip_steps and knee_steps must be 0",
        ));
    }
    let params = Param::all(hip_steps, knee_steps, full_current);

    // Merge the gene maps (user over preset) and check every key names a parameter.
    let mut requested = base.genes.clone();
    requested.extend(user.genes.iter().map(|(k, v)| (k.clone(), *v)));
    for key in requested.keys() {
        let known = params
            .iter()
            .any(|p| p.name() == *key || p.group() == Some(key.as_str()));
        if !known {
            let hint = if full_current && (key.starts_with("i_") || key.starts_with("t_")) {
                " (a full-current problem has no current profile)".to_string()
            } else {
                format!(
                    " (with hip_steps = {hip_steps} and knee_steps = {knee_steps}, the genes are: {})",
                    params
                        .iter()
                        .map(Param::name)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            return Err(SpecError::new(
                format!("problem.genes.{key}"),
                format!("unknown gene{hint}"),
            ));
        }
    }

    let rho_request = requested.get("rho").copied();
    let rho_may_be_one = match rho_request {
        Some(GeneRequest::Fixed(v)) => v == 1.0,
        Some(GeneRequest::Range(_)) => true,
        None => false,
    };
    let rho_may_be_zero = !matches!(rho_request, Some(GeneRequest::Fixed(v)) if v == 1.0);
    // The hip motor a profile drives: the rigid hip's unless ρ is fixed at 1; its currents
    // are bounded by the larger I_max of the motors ρ allows.
    let hip_motor = robot.hip(u8::from(!rho_may_be_zero));
    let hip_limit = match (rho_may_be_zero, rho_may_be_one) {
        (true, true) => robot.hip_motor.i_max.max(robot.hip_sea_motor.i_max),
        _ => hip_motor.i_max,
    };
    let bounds = Bounds {
        robot: &robot,
        hip_limit,
        rho_may_be_one,
        rho_may_be_zero,
    };
    let mut genes = Vec::with_capacity(params.len());
    for param in params {
        let name = param.name();
        let request = requested
            .get(&name)
            .or_else(|| param.group().and_then(|g| requested.get(g)))
            .copied();
        let field = match (requested.contains_key(&name), param.group()) {
            (false, Some(group)) if requested.contains_key(group) => {
                format!("problem.genes.{group}")
            }
            _ => format!("problem.genes.{name}"),
        };
        let setting = match request {
            None => default_setting(param, &robot, &hip_motor),
            Some(GeneRequest::Fixed(value)) => Setting::Fixed(value),
            Some(GeneRequest::Range([lo, hi])) => Setting::Free { lo, hi },
        };
        check_setting(param, setting, &bounds, &field)?;
        genes.push(Gene { param, setting });
    }
    if rho_may_be_one {
        let k_t = genes
            .iter()
            .find(|g| g.param == Param::KT)
            .map(|g| g.setting);
        if let Some(Setting::Fixed(value)) = k_t
            && value <= 0.0
        {
            return Err(SpecError::new(
                "problem.genes.K_t",
                "a hip SEA (rho may be 1) needs K_t > 0: give K_t a range or a fixed value > 0",
            ));
        }
    }
    if !genes
        .iter()
        .any(|g| matches!(g.setting, Setting::Free { .. }))
    {
        return Err(SpecError::new(
            "problem.genes",
            "nothing to search: every gene is fixed",
        ));
    }
    Ok(Problem {
        kind: user.kind.or(base.kind).unwrap_or_default(),
        hip_steps,
        knee_steps,
        full_current,
        genes,
        enforce_slip: user.enforce_slip.or(base.enforce_slip).unwrap_or(false),
        model: user.model.or(base.model).unwrap_or_default(),
        robot,
        objective: Objective::Height,
    })
}

/// What bounds a gene: the robot, and which hip the problem may have.
struct Bounds<'a> {
    robot: &'a Robot,
    /// The largest |i_h| a hip motor ρ allows can take, A.
    hip_limit: f64,
    rho_may_be_one: bool,
    rho_may_be_zero: bool,
}

/// The extremes of a gene's setting: (lowest, highest).
fn span(genes: &[Gene], param: Param) -> Option<(f64, f64)> {
    genes
        .iter()
        .find(|g| g.param == param)
        .map(|g| match g.setting {
            Setting::Fixed(v) => (v, v),
            Setting::Free { lo, hi } => (lo, hi),
        })
}

impl Problem {
    /// What makes this problem pointless though well-formed — rules across the robot and the
    /// gene ranges (as `model::Scope::Leg` is across a genome's fields): an SEA that no genome
    /// of the problem can simulate, because even the softest spring with the highest gear
    /// ratio oscillates too fast for the robot's Δt (`model::MAX_OSCILLATION_STEP`). Every
    /// such genome scores 0; the job view lists these so that the submitter sees why.
    pub fn warnings(&self) -> Vec<String> {
        let robot = &self.robot;
        let rho_may_be_one = span(&self.genes, Param::Rho).is_some_and(|(_, hi)| hi >= 1.0);
        let mut joints = vec![(Param::KS, Param::NK, "knee", robot.knee_motor.inertia)];
        if rho_may_be_one {
            joints.push((Param::KT, Param::NH, "hip", robot.hip_sea_motor.inertia));
        }
        let mut warnings = Vec::new();
        for (spring, ratio, joint, inertia) in joints {
            let (Some((softest, _)), Some((_, highest))) =
                (span(&self.genes, spring), span(&self.genes, ratio))
            else {
                continue;
            };
            let step = model::oscillation_step(softest, highest, inertia, robot.dt);
            if step.is_nan() || step > model::MAX_OSCILLATION_STEP {
                warnings.push(format!(
                    "problem.genes.{}: the {joint} SEA is too stiff for robot.dt = {} s: even {} = \
                     {softest} N·m/rad with {} = {highest} gives ω·Δt = {step:.3} > {}, so every \
                     genome{} scores 0 (lower the stiffness, raise the gear ratio, or a smaller \
                     robot.dt)",
                    spring.name(),
                    robot.dt,
                    spring.name(),
                    ratio.name(),
                    model::MAX_OSCILLATION_STEP,
                    if joint == "hip" { " with rho = 1" } else { "" },
                ));
            }
        }
        warnings
    }
}

/// The physical limits of each parameter: (lowest, highest, whether the ends are allowed,
/// the rule in words).
fn limits(param: Param, bounds: &Bounds) -> (f64, f64, bool, String) {
    let robot = bounds.robot;
    let total = robot.leg_length();
    match param {
        Param::YB0 => (
            0.0,
            total,
            false,
            format!("the hip height must lie in (0, l_t + l_s = {total}) m"),
        ),
        Param::XF0 => (
            -total,
            total,
            false,
            format!(
                "the foot offset must lie in (−(l_t + l_s), l_t + l_s) = (−{total}, {total}) m"
            ),
        ),
        Param::HipCurrent(_) => {
            let limit = bounds.hip_limit;
            let which = match (bounds.rho_may_be_zero, bounds.rho_may_be_one) {
                (true, true) => "the larger of robot.hip_motor and robot.hip_sea_motor",
                (false, _) => "robot.hip_sea_motor (rho = 1)",
                (true, false) => "robot.hip_motor (rigid hip)",
            };
            (
                -limit,
                limit,
                true,
                format!("|i_h| must not exceed I_max = {limit} A of {which}"),
            )
        }
        Param::KneeCurrent(_) => {
            let limit = robot.knee_motor.i_max;
            (
                -limit,
                limit,
                true,
                format!("|i_k| must not exceed I_max = {limit} A of robot.knee_motor"),
            )
        }
        Param::HipTime(_) | Param::KneeTime(_) => (
            0.0,
            robot.t_max,
            true,
            format!("time stamps must lie in [0, t_max = {}] s", robot.t_max),
        ),
        Param::Rho => (0.0, 1.0, true, "rho is 0 (rigid hip) or 1 (hip SEA)".into()),
        Param::NH | Param::NK => (
            0.0,
            MAX_GEAR,
            false,
            "gear ratios must lie in (0, 10000]".into(),
        ),
        Param::KT => (
            0.0,
            MAX_STIFFNESS,
            true,
            "K_t must lie in [0, 100000] N·m/rad (> 0 when free)".into(),
        ),
        Param::KS => (
            0.0,
            MAX_STIFFNESS,
            false,
            "K_s must lie in (0, 100000] N·m/rad".into(),
        ),
    }
}

fn check_setting(
    param: Param,
    setting: Setting,
    bounds: &Bounds,
    field: &str,
) -> Result<(), SpecError> {
    let (low, high, closed, rule) = limits(param, bounds);
    let inside = |v: f64| {
        if closed {
            v >= low && v <= high
        } else {
            v > low
                && (v < high || (v == high && matches!(param, Param::NH | Param::NK | Param::KS)))
        }
    };
    match setting {
        Setting::Fixed(value) => {
            if !value.is_finite() {
                return Err(SpecError::new(
                    field,
                    format!("must be a finite number, got {value}"),
                ));
            }
            if param == Param::Rho && value != 0.0 && value != 1.0 {
                return Err(SpecError::new(field, format!("{rule}, got {value}")));
            }
            if !inside(value) {
                return Err(SpecError::new(field, format!("{rule}, got {value}")));
            }
        }
        Setting::Free { lo, hi } => {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(SpecError::new(
                    field,
                    format!("range ends must be finite numbers, got [{lo}, {hi}]"),
                ));
            }
            if lo >= hi {
                return Err(SpecError::new(
                    field,
                    format!(
                        "range [{lo}, {hi}] is empty or inverted: need lo < hi (use {{\"fixed\": value}} to hold a gene)"
                    ),
                ));
            }
            if param == Param::Rho && (lo != 0.0 || hi != 1.0) {
                return Err(SpecError::new(
                    field,
                    format!("a free rho has the range [0, 1], got [{lo}, {hi}]"),
                ));
            }
            if param == Param::KT && lo <= 0.0 {
                return Err(SpecError::new(
                    field,
                    format!("a free K_t needs lo > 0, got [{lo}, {hi}]"),
                ));
            }
            if !(inside(lo) && inside(hi)) {
                return Err(SpecError::new(field, format!("{rule}, got [{lo}, {hi}]")));
            }
        }
    }
    Ok(())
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
