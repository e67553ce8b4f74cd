//! The job spec as submitted and stored: the serde (and OpenAPI) types of `POST /jobs`,
//! `evojump run --spec` and the stored jobs. Every field is optional; validation
//! ([`JobRequest::validate`]) fills in presets and defaults and checks them.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::ga::{DeStrategy, Restarts};
use crate::model::{RobotInput, Variant};
use crate::problem::{ObjectiveRequest, ProblemKind};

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
    pub(super) fn foreign_fields(&self) -> Vec<&'static str> {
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
