//! The API's own wire types for what its OpenAPI document must state exactly: the request
//! bodies with every bound, `additionalProperties: false` and the genome typed field by field.
//! The handlers parse into the domain types (`problem::JobRequest`, `model::Genome`), which
//! stay free of schema concerns; the tests check that both accept the same fields.
//!
//! Here the job request; `genes` holds the hand-written `genes` map, `genome` the genome and
//! the `POST /simulate` body.

mod genes;
mod genome;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

pub use genes::{GeneFixed, GeneName, GeneRange, GeneRequestDoc, GenesDoc};
pub use genome::{GenomeDoc, SimulateRequestDoc, TimeStampDoc, VariantName};

/// A search as submitted (`POST /jobs`, `run --spec`): a preset and/or an explicit problem,
/// GA settings, trials, seed. Every field is optional; the job must also stay within the
/// server's limits (trials × generations × population ≤ `max_evaluations_per_job`, …),
/// which a refusal names.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = JobRequest)]
pub struct JobRequestDoc {
    /// A name to find the job by, 1–200 characters, no control characters (default: the
    /// preset's name, or `custom`).
    #[schema(
        min_length = 1,
        max_length = 200,
        pattern = "^\\s*[^\\x00-\\x1f\\x7f-\\x9f]*[^\\s\\x00-\\x1f\\x7f-\\x9f][^\\x00-\\x1f\\x7f-\\x9f]*\\s*$"
    )]
    pub name: Option<String>,
    /// The preset to start from.
    pub preset: Option<PresetName>,
    /// Problem settings (override the preset's).
    pub problem: Option<ProblemRequestDoc>,
    /// GA settings.
    pub ga: Option<GaRequestDoc>,
    /// Independent GA runs (default 30).
    #[schema(minimum = 1, maximum = 1000)]
    pub trials: Option<u32>,
    /// Random seed (default: drawn at submission and stored).
    #[schema(minimum = 0, maximum = 9_007_199_254_740_991_u64)]
    pub seed: Option<u64>,
    /// Store every evaluated individual (default false).
    pub record_evaluations: Option<bool>,
    /// The robot (any subset of its fields, the rest from the prototype). Stored specs write
    /// every field.
    pub robot: Option<crate::api::robot::RobotWire>,
    /// The optimiser and its settings (default: the GA; its settings may instead be given as
    /// `ga`, not both).
    pub optimiser: Option<OptimiserDoc>,
    /// What the search optimises (default `{"kind": "height"}`).
    pub objective: Option<ObjectiveDoc>,
}

/// The optimiser of a job: `kind` and that kind's settings (a setting of another kind is
/// refused).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Optimiser)]
pub struct OptimiserDoc {
    /// `ga` (the paper's adaptive GA), `de` (differential evolution), `cmaes` or
    /// `mapelites` (MAP-Elites over the stance's duration, then DE refinement).
    pub kind: OptimiserKindName,
    /// Individuals per generation (GA 2–10 000, the others 4–10 000; default 150).
    #[schema(minimum = 2, maximum = 10000)]
    pub population: Option<u32>,
    /// Generations per trial (default 200).
    #[schema(minimum = 1, maximum = 10000)]
    pub generations: Option<u32>,
    /// GA: elite count χ (default 2).
    #[schema(minimum = 0, maximum = 9999)]
    pub elite: Option<u32>,
    /// GA: crossover fraction in exploration (default 0.5).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_c1: Option<f64>,
    /// GA: crossover fraction in exploitation (default 0.8).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_c2: Option<f64>,
    /// GA: per-gene rate of uniform mutation in exploration (default 0.6).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_m1: Option<f64>,
    /// GA: per-gene rate of Gaussian mutation in exploitation (default 0.5).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_m2: Option<f64>,
    /// GA: diversity threshold γ_min (default 0.05·√d).
    #[schema(minimum = 0.0)]
    pub gamma_min: Option<f64>,
    /// GA: initial Gaussian σ as a fraction of each range (default 0.08).
    #[schema(exclusive_minimum = 0.0, maximum = 10.0)]
    pub sigma_scale: Option<f64>,
    /// GA: linear shrink of σ to k = N (default 1).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub sigma_shrink: Option<f64>,
    /// DE and MAP-Elites: differential weight F (default 0.5).
    #[schema(exclusive_minimum = 0.0, maximum = 2.0)]
    pub f: Option<f64>,
    /// DE and MAP-Elites: crossover probability CR (default 0.9).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub cr: Option<f64>,
    /// DE: `rand1bin` (default), `best1bin` or `currenttobest1bin`.
    pub strategy: Option<DeStrategyName>,
    /// CMA-ES: initial step size σ₀ as a fraction of each range (default 0.3).
    #[schema(exclusive_minimum = 0.0, maximum = 1.0)]
    pub sigma0: Option<f64>,
    /// CMA-ES: `ipop` (default) or `none`.
    pub restarts: Option<RestartsName>,
    /// MAP-Elites: bins of the behaviour, the stance's duration over t_max (default 80).
    #[schema(minimum = 1, maximum = 10000)]
    pub bins: Option<u32>,
    /// MAP-Elites: the fraction of the generations that refine the best elites by
    /// DE/best/1/bin (default 0.25; the first generation always grows the archive).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub refine: Option<f64>,
    /// MAP-Elites: elites drawn for each archive child's parent tournament, the fittest wins
    /// (1 = uniform selection; default by the number of genes d: round(d/5) clamped to 2–4).
    #[schema(minimum = 1, maximum = 100)]
    pub tournament: Option<u32>,
}

/// The optimisers.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum OptimiserKindName {
    /// The paper's adaptive GA.
    Ga,
    /// Differential evolution.
    De,
    /// CMA-ES.
    Cmaes,
    /// MAP-Elites over the stance's duration, then DE refinement.
    Mapelites,
}

/// DE's mutation strategies.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum DeStrategyName {
    /// DE/rand/1/bin.
    Rand1bin,
    /// DE/best/1/bin.
    Best1bin,
    /// DE/current-to-best/1/bin.
    Currenttobest1bin,
}

/// CMA-ES restarts.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum RestartsName {
    /// No restarts.
    None,
    /// IPOP: restart with twice the population when a run stalls.
    Ipop,
}

/// A job's objective (`docs/model.md` §12.1): `height`, `penalised` (with `energy` and
/// `weight`) or `pareto` (with `objectives` and `reference`); a setting of another kind is
/// refused.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Objective)]
pub struct ObjectiveDoc {
    /// `height` (the fitness of Eq. 11–12, the default), `penalised` (F − w·E) or `pareto`
    /// (maximise F and minimise an energy or the peak power at once; GA only).
    pub kind: ObjectiveKindName,
    /// penalised: `elec` (electrical energy drawn, J; default) or `mech` (mechanical work at
    /// the gear outputs, J).
    pub energy: Option<EnergyName>,
    /// penalised: the weight w, m/J (default 0.001).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub weight: Option<f64>,
    /// pareto: `["height", X]`, X one of `energy_elec` (J, default), `energy_mech` (J),
    /// `power_peak` (W).
    #[schema(min_items = 2, max_items = 2)]
    pub objectives: Option<Vec<ObjectiveName>>,
    /// pareto: the hypervolume's reference point [fitness in m, in [−10, 100); cost in J or
    /// W, in (0, 1e9]]. Default [0, V_max·(I_max,hip + I_max,knee)·t_max for energies, or
    /// without t_max for power] (1728 J, 1152 W on the prototype).
    #[schema(min_items = 2, max_items = 2)]
    pub reference: Option<Vec<f64>>,
}

/// The kinds of objective.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum ObjectiveKindName {
    /// The fitness of Eq. 11–12.
    Height,
    /// F − w·E.
    Penalised,
    /// Fitness and a cost at once.
    Pareto,
}

/// The energy a penalised objective charges.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum EnergyName {
    /// Electrical energy drawn from the supply.
    Elec,
    /// Mechanical work at the gear outputs.
    Mech,
}

/// An objective of a Pareto search: `height` first, then one cost.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveName {
    /// The fitness of Eq. 11–12 (maximised).
    Height,
    /// Electrical energy, J (minimised).
    EnergyElec,
    /// Mechanical energy, J (minimised).
    EnergyMech,
    /// Peak electrical power, W (minimised).
    PowerPeak,
}

/// A preset: a filled-in problem reproducing a table of the paper.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
pub enum PresetName {
    /// Table III: y_b0, i_h0, i_k0.
    #[serde(rename = "crouch")]
    Crouch,
    /// Table IV: one current step per motor.
    #[serde(rename = "profile1")]
    Profile1,
    /// One step per motor, the foot position x_f0 free, slip enforced.
    #[serde(rename = "profile1-noslip")]
    Profile1NoSlip,
    /// The alias of `profile1-noslip`.
    #[serde(rename = "profile-noslip")]
    ProfileNoSlip,
    /// Four steps per motor, slip enforced.
    #[serde(rename = "profile4-noslip")]
    Profile4NoSlip,
    /// Tables V–VI: y_b0, ρ, n_h, n_k, K_t, K_s at full current.
    #[serde(rename = "actuator")]
    Actuator,
}

/// What a problem's fitness is.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[schema(as = ProblemKind)]
pub enum ProblemKindName {
    /// The leg: every genome simulated and scored by Eq. 11–12 (every paper problem).
    #[serde(rename = "leg")]
    Leg,
    /// NOT A LEG MODEL, NOT A PAPER PROBLEM: the genome's distance from the middle of its
    /// ranges, almost free to compute, so that a job measures the service's writes
    /// (`scripts/bench-scale`); everything else is any job's path.
    #[serde(rename = "synthetic-write-bench")]
    SyntheticWriteBench,
}

/// The problem part of a request. Omitted fields come from the preset or the defaults
/// (Table II ranges for y_b0 and the profile, the prototype otherwise).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = ProblemRequest)]
pub struct ProblemRequestDoc {
    /// `leg` (the default), or `synthetic-write-bench`: a benchmark of the write path, not a
    /// leg model and not a paper problem.
    pub kind: Option<ProblemKindName>,
    /// Current steps on the hip motor (0 when `full_current`).
    #[schema(minimum = 0, maximum = 8)]
    pub hip_steps: Option<u8>,
    /// Current steps on the knee motor (0 when `full_current`).
    #[schema(minimum = 0, maximum = 8)]
    pub knee_steps: Option<u8>,
    /// No current profile: full extending current from t = 0 (Section V).
    pub full_current: Option<bool>,
    /// Multiply the fitness by the slip factor f1.
    pub enforce_slip: Option<bool>,
    /// Model variant.
    pub model: Option<VariantName>,
    /// Parameter settings by gene name; the group keys `i_h`, `t_h`, `i_k`, `t_k` set every
    /// step of a motor at once, a named step overrides its group. A step gene beyond the
    /// problem's steps is refused. Units: m (y_b0, x_f0), A (i_…), s (t_…, in [0, 1.5],
    /// increasing), 1 (rho ∈ {0, 1}, n_h, n_k > 0), N·m/rad (K_t, K_s > 0). Ranges must lie
    /// within physics: |i_h| ≤ 7.5 A at a rigid hip (12 A when ρ may be 1), |i_k| ≤ 12 A,
    /// 0 < y_b0 < 0.2794 m.
    #[serde(default)]
    pub genes: GenesDoc,
}

/// GA settings; omitted ones take the defaults.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = GaRequest)]
pub struct GaRequestDoc {
    /// Population size S (default 150).
    #[schema(minimum = 2, maximum = 10000)]
    pub population: Option<u32>,
    /// Generations N per trial (default 200).
    #[schema(minimum = 1, maximum = 10000)]
    pub generations: Option<u32>,
    /// Elite count χ, smaller than the population (default 2).
    #[schema(minimum = 0, maximum = 9999)]
    pub elite: Option<u32>,
    /// Crossover fraction in exploration (default 0.5).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_c1: Option<f64>,
    /// Crossover fraction in exploitation (default 0.8).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_c2: Option<f64>,
    /// Per-gene rate of uniform mutation in exploration (default 0.6).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_m1: Option<f64>,
    /// Per-gene rate of Gaussian mutation in exploitation (default 0.5).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub p_m2: Option<f64>,
    /// Diversity threshold γ_min, finite (default 0.05·√d, d = free genes).
    #[schema(minimum = 0.0)]
    pub gamma_min: Option<f64>,
    /// Initial Gaussian σ as a fraction of each range (default 0.08).
    #[schema(exclusive_minimum = 0.0, maximum = 10.0)]
    pub sigma_scale: Option<f64>,
    /// Linear shrink of σ to k = N (default 1).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub sigma_shrink: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every preset's fully explicit spec, as stored, reads as the documented request: the
    /// document names every field the API takes.
    #[test]
    fn every_stored_spec_reads_as_the_documented_job_request() {
        for name in [
            "crouch",
            "profile1",
            "profile1-noslip",
            "profile4-noslip",
            "actuator",
        ] {
            let request = crate::problem::JobRequest {
                preset: Some(name.to_string()),
                ..Default::default()
            };
            let explicit = request.validate(1).expect("valid").to_request();
            let json = serde_json::to_value(&explicit).expect("serialises");
            let documented: Result<JobRequestDoc, _> = serde_json::from_value(json.clone());
            assert!(documented.is_ok(), "{name}: {documented:?}\n{json}");
        }
    }

    /// The published genomes, as the model writes them, read as the documented genome.
    #[test]
    fn the_published_genomes_read_as_the_documented_genome() {
        for name in crate::problem::published::NAMES {
            let genome = crate::problem::published::genome(name).expect("published");
            let json = serde_json::to_value(&genome).expect("serialises");
            let documented: Result<GenomeDoc, _> = serde_json::from_value(json.clone());
            assert!(documented.is_ok(), "{name}: {documented:?}\n{json}");
        }
    }
}
