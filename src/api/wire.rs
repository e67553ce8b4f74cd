//! The API's own wire types for what its OpenAPI document must state exactly: the request
//! bodies with every bound, `additionalProperties: false` and the genome typed field by field.
//! The handlers parse into the domain types (`problem::JobRequest`, `model::Genome`), which
//! stay free of schema concerns; the tests check that both accept the same fields.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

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
    pub robot: Option<super::robot::RobotWire>,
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

/// The model variant (`docs/model.md` §9).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum VariantName {
    /// The corrected equations.
    Default,
    /// The equations as printed in the paper.
    AsPrinted,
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

/// The `genes` map, typed gene by gene: each name's setting with the bounds that hold for
/// every robot (the robot's own — its leg length, its motors' I_max, its t_max — and lo < hi
/// are checked on submission and named in the 422). Written by hand: a derived map type
/// can give all names only one value schema.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct GenesDoc(pub BTreeMap<GeneName, GeneRequestDoc>);

impl GenesDoc {
    /// The JSON Schema of one gene's setting: a range of two numbers within `item`, or a
    /// fixed number within `fixed`.
    fn setting(
        item: serde_json::Value,
        fixed: serde_json::Value,
        description: &str,
    ) -> serde_json::Value {
        serde_json::json!({
            "description": description,
            "oneOf": [
                {
                    "type": "object",
                    "description": "Evolve in [lo, hi], lo < hi.",
                    "required": ["range"],
                    "additionalProperties": false,
                    "properties": {"range": {
                        "type": "array", "minItems": 2, "maxItems": 2, "items": item
                    }}
                },
                {
                    "type": "object",
                    "description": "Hold at this value.",
                    "required": ["fixed"],
                    "additionalProperties": false,
                    "properties": {"fixed": fixed}
                }
            ]
        })
    }

    /// The settings' schemas by class of gene, named for the document's components (each
    /// gene's property refers to its class's).
    fn classes() -> Vec<(&'static str, serde_json::Value)> {
        use serde_json::json;
        let longest_leg = 2.0 * crate::model::LINK_RANGE[1];
        let number = json!({"type": "number", "format": "double"});
        let height = json!({"type": "number", "format": "double",
            "exclusiveMinimum": 0.0, "exclusiveMaximum": longest_leg});
        let offset = json!({"type": "number", "format": "double",
            "exclusiveMinimum": -longest_leg, "exclusiveMaximum": longest_leg});
        let time = json!({"type": "number", "format": "double",
            "minimum": 0.0, "maximum": crate::model::MAX_T_MAX});
        let gear = json!({"type": "number", "format": "double",
            "exclusiveMinimum": 0.0, "maximum": crate::problem::spec::MAX_GEAR});
        let stiff = json!({"type": "number", "format": "double",
            "exclusiveMinimum": 0.0, "maximum": crate::problem::spec::MAX_STIFFNESS});
        let stiff_or_none = json!({"type": "number", "format": "double",
            "minimum": 0.0, "maximum": crate::problem::spec::MAX_STIFFNESS});
        let mut rho = Self::setting(
            json!({"type": "integer"}),
            json!({"type": "integer", "enum": [0, 1]}),
            "Hip type, 1: 0 rigid, 1 SEA; free only as the range [0, 1].",
        );
        // A free rho is the range [0, 1] exactly.
        rho["oneOf"][0]["properties"]["range"] = json!({"type": "array", "enum": [[0, 1]]});
        vec![
            (
                "GeneHeight",
                Self::setting(
                    height.clone(),
                    height,
                    "Initial hip height, m: above 0 and below the robot's l_t + l_s.",
                ),
            ),
            (
                "GeneOffset",
                Self::setting(
                    offset.clone(),
                    offset,
                    "Foot offset, m: within ±(l_t + l_s) of the robot.",
                ),
            ),
            (
                "GeneCurrent",
                Self::setting(
                    number.clone(),
                    number,
                    "Commanded current, A: |i| at most the motor's I_max.",
                ),
            ),
            (
                "GeneTime",
                Self::setting(
                    time.clone(),
                    time,
                    "Current step time, s: in [0, the robot's t_max], increasing along a motor.",
                ),
            ),
            ("GeneRho", rho),
            (
                "GeneGear",
                Self::setting(gear.clone(), gear, "Gear ratio, 1: in (0, 10000]."),
            ),
            (
                "GeneHipSpring",
                Self::setting(
                    stiff.clone(),
                    stiff_or_none,
                    "Hip spring, N·m/rad: in (0, 100000] when free or when rho may be 1.",
                ),
            ),
            (
                "GeneKneeSpring",
                Self::setting(
                    stiff.clone(),
                    stiff,
                    "Knee spring, N·m/rad: in (0, 100000].",
                ),
            ),
        ]
    }

    /// The class (a name of [`GenesDoc::classes`]) of a gene's setting.
    fn class(name: GeneName) -> &'static str {
        match name.as_str() {
            "y_b0" => "GeneHeight",
            "x_f0" => "GeneOffset",
            "rho" => "GeneRho",
            "n_h" | "n_k" => "GeneGear",
            "K_t" => "GeneHipSpring",
            "K_s" => "GeneKneeSpring",
            t if t.starts_with("t_") => "GeneTime",
            _ => "GeneCurrent",
        }
    }

    /// The class schemas as the document's components.
    pub fn components() -> Vec<(
        String,
        utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>,
    )> {
        Self::classes()
            .into_iter()
            .filter_map(|(name, json)| Some((name.to_string(), serde_json::from_value(json).ok()?)))
            .collect()
    }

    /// The whole map's schema as JSON.
    fn json() -> serde_json::Value {
        let properties: serde_json::Map<String, serde_json::Value> = GeneName::ALL
            .iter()
            .map(|&name| {
                let target = format!("#/components/schemas/{}", Self::class(name));
                (
                    name.as_str().to_string(),
                    serde_json::json!({"$ref": target}),
                )
            })
            .collect();
        serde_json::json!({
            "type": "object",
            "description": "Parameter settings by gene name; the group keys `i_h`, `t_h`, `i_k`, \
                `t_k` set every step of a motor at once, a named step overrides its group. A \
                step gene beyond the problem's steps is refused. Ranges must lie within the \
                robot's physics: |i_h| ≤ 7.5 A at the prototype's rigid hip (12 A when ρ may \
                be 1), |i_k| ≤ 12 A, 0 < y_b0 < 0.2794 m.",
            "additionalProperties": false,
            "properties": properties,
        })
    }
}

impl utoipa::PartialSchema for GenesDoc {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        // The JSON above is a fixed, well-formed schema (a test reads it back); should it
        // ever fail to convert, the document says only "an object" rather than panic.
        serde_json::from_value(Self::json()).unwrap_or_else(|_| {
            utoipa::openapi::schema::ObjectBuilder::new()
                .schema_type(utoipa::openapi::schema::Type::Object)
                .into()
        })
    }
}

impl ToSchema for GenesDoc {
    fn name() -> std::borrow::Cow<'static, str> {
        "Genes".into()
    }
}

/// A parameter's setting: evolve it in a range, or hold it fixed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
#[schema(as = GeneRequest)]
pub enum GeneRequestDoc {
    /// Evolve in [lo, hi].
    Range(GeneRange),
    /// Hold at this value.
    Fixed(GeneFixed),
}

/// `{"range": [lo, hi]}`, lo ≤ hi, both finite, in the gene's unit.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GeneRange {
    /// [lo, hi].
    #[schema(min_items = 2, max_items = 2)]
    pub range: Vec<f64>,
}

/// `{"fixed": value}`, finite, in the gene's unit.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GeneFixed {
    /// The value.
    pub fixed: f64,
}

/// The name of a gene, or of a group of genes (`i_h`, `t_h`, `i_k`, `t_k`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, ToSchema)]
#[allow(non_camel_case_types, missing_docs)]
pub enum GeneName {
    y_b0,
    x_f0,
    i_h,
    t_h,
    i_k,
    t_k,
    i_h0,
    i_h1,
    i_h2,
    i_h3,
    i_h4,
    i_h5,
    i_h6,
    i_h7,
    i_h8,
    t_h1,
    t_h2,
    t_h3,
    t_h4,
    t_h5,
    t_h6,
    t_h7,
    t_h8,
    i_k0,
    i_k1,
    i_k2,
    i_k3,
    i_k4,
    i_k5,
    i_k6,
    i_k7,
    i_k8,
    t_k1,
    t_k2,
    t_k3,
    t_k4,
    t_k5,
    t_k6,
    t_k7,
    t_k8,
    rho,
    n_h,
    n_k,
    K_t,
    K_s,
}

impl GeneName {
    /// Every name, in the document's order.
    pub const ALL: [GeneName; 45] = [
        GeneName::y_b0,
        GeneName::x_f0,
        GeneName::i_h,
        GeneName::t_h,
        GeneName::i_k,
        GeneName::t_k,
        GeneName::i_h0,
        GeneName::i_h1,
        GeneName::i_h2,
        GeneName::i_h3,
        GeneName::i_h4,
        GeneName::i_h5,
        GeneName::i_h6,
        GeneName::i_h7,
        GeneName::i_h8,
        GeneName::t_h1,
        GeneName::t_h2,
        GeneName::t_h3,
        GeneName::t_h4,
        GeneName::t_h5,
        GeneName::t_h6,
        GeneName::t_h7,
        GeneName::t_h8,
        GeneName::i_k0,
        GeneName::i_k1,
        GeneName::i_k2,
        GeneName::i_k3,
        GeneName::i_k4,
        GeneName::i_k5,
        GeneName::i_k6,
        GeneName::i_k7,
        GeneName::i_k8,
        GeneName::t_k1,
        GeneName::t_k2,
        GeneName::t_k3,
        GeneName::t_k4,
        GeneName::t_k5,
        GeneName::t_k6,
        GeneName::t_k7,
        GeneName::t_k8,
        GeneName::rho,
        GeneName::n_h,
        GeneName::n_k,
        GeneName::K_t,
        GeneName::K_s,
    ];

    /// The name as JSON writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            GeneName::y_b0 => "y_b0",
            GeneName::x_f0 => "x_f0",
            GeneName::i_h => "i_h",
            GeneName::t_h => "t_h",
            GeneName::i_k => "i_k",
            GeneName::t_k => "t_k",
            GeneName::i_h0 => "i_h0",
            GeneName::i_h1 => "i_h1",
            GeneName::i_h2 => "i_h2",
            GeneName::i_h3 => "i_h3",
            GeneName::i_h4 => "i_h4",
            GeneName::i_h5 => "i_h5",
            GeneName::i_h6 => "i_h6",
            GeneName::i_h7 => "i_h7",
            GeneName::i_h8 => "i_h8",
            GeneName::t_h1 => "t_h1",
            GeneName::t_h2 => "t_h2",
            GeneName::t_h3 => "t_h3",
            GeneName::t_h4 => "t_h4",
            GeneName::t_h5 => "t_h5",
            GeneName::t_h6 => "t_h6",
            GeneName::t_h7 => "t_h7",
            GeneName::t_h8 => "t_h8",
            GeneName::i_k0 => "i_k0",
            GeneName::i_k1 => "i_k1",
            GeneName::i_k2 => "i_k2",
            GeneName::i_k3 => "i_k3",
            GeneName::i_k4 => "i_k4",
            GeneName::i_k5 => "i_k5",
            GeneName::i_k6 => "i_k6",
            GeneName::i_k7 => "i_k7",
            GeneName::i_k8 => "i_k8",
            GeneName::t_k1 => "t_k1",
            GeneName::t_k2 => "t_k2",
            GeneName::t_k3 => "t_k3",
            GeneName::t_k4 => "t_k4",
            GeneName::t_k5 => "t_k5",
            GeneName::t_k6 => "t_k6",
            GeneName::t_k7 => "t_k7",
            GeneName::t_k8 => "t_k8",
            GeneName::rho => "rho",
            GeneName::n_h => "n_h",
            GeneName::n_k => "n_k",
            GeneName::K_t => "K_t",
            GeneName::K_s => "K_s",
        }
    }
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

/// A current step's time stamp, s: in [0, 10] (the longest t_max) here, and at most the
/// robot's t_max for the leg to simulate.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TimeStampDoc(pub f64);

impl utoipa::PartialSchema for TimeStampDoc {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{KnownFormat, ObjectBuilder, SchemaFormat, Type};
        ObjectBuilder::new()
            .schema_type(Type::Number)
            .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
            .minimum(Some(0.0))
            .maximum(Some(crate::model::MAX_T_MAX))
            .into()
    }
}

impl ToSchema for TimeStampDoc {
    fn name() -> std::borrow::Cow<'static, str> {
        "TimeStamp".into()
    }
}

/// One genome of the model (`docs/model.md` §2), SI units. A missing `i_h`/`i_k` is full
/// extending current from t = 0. Rules across fields, which this schema cannot state, are
/// the model's verdict, not a malformed request: `i_h` has one more entry than `t_h` (and
/// `i_k` than `t_k`), every time stamp is at most the robot's t_max, `K_t` > 0 when
/// `rho` = 1, the leg can stand at (x_f0, y_b0) and each SEA is stable at Δt.
/// `POST /simulate` answers such a genome with 200 and `rejected` (the rule and its field);
/// a search scores it 0.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Genome)]
pub struct GenomeDoc {
    /// Initial hip height, m: the leg must be neither collapsed nor extended,
    /// |l_t − l_s| + 10⁻³·(l_t + l_s) < √(x_f0² + y_b0²) < (1 − 10⁻⁴)·(l_t + l_s), on the
    /// prototype (l_t = l_s = 0.1397 m) 0.0002794 < y_b0 < 0.27937206 at x_f0 = 0.
    #[schema(exclusive_minimum = 0.0)]
    pub y_b0: f64,
    /// Foot position relative to the hip, m (default 0: under the hip); see y_b0.
    #[serde(default)]
    pub x_f0: f64,
    /// Hip current profile, A: `i_h[0]` from t = 0, `i_h[j]` from `t_h[j−1]` on.
    #[schema(min_items = 1, max_items = 9)]
    pub i_h: Option<Vec<f64>>,
    /// Hip time stamps, s, each in [0, t_max] (1.5 s on the prototype).
    #[serde(default)]
    #[schema(max_items = 8)]
    pub t_h: Vec<TimeStampDoc>,
    /// Knee current profile, A.
    #[schema(min_items = 1, max_items = 9)]
    pub i_k: Option<Vec<f64>>,
    /// Knee time stamps, s, each in [0, t_max].
    #[serde(default)]
    #[schema(max_items = 8)]
    pub t_k: Vec<TimeStampDoc>,
    /// 1 = SEA at the hip (EC 40 motor, 12 A amplifier), 0 = rigid hip (EC 32).
    #[serde(default)]
    #[schema(minimum = 0, maximum = 1)]
    pub rho: u8,
    /// Hip gear ratio (default 33).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0, maximum = 1.0e6)]
    pub n_h: f64,
    /// Knee gear ratio (default 66).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0, maximum = 1.0e6)]
    pub n_k: f64,
    /// Hip SEA spring stiffness, N·m/rad (> 0 when rho = 1; default 0).
    #[serde(default, rename = "K_t")]
    #[schema(minimum = 0.0)]
    pub k_t: f64,
    /// Knee SEA spring stiffness, N·m/rad (default 16.54).
    #[serde(default, rename = "K_s")]
    #[schema(exclusive_minimum = 0.0)]
    pub k_s: f64,
    /// The robot this genome is simulated on (any subset of its fields, the rest from the
    /// prototype; default the prototype).
    pub robot: Option<super::robot::RobotWire>,
}

/// `POST /simulate` body.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = SimulateRequest)]
pub struct SimulateRequestDoc {
    /// The genome.
    pub genome: GenomeDoc,
    /// Model variant (default `default`).
    pub model: Option<VariantName>,
    /// Multiply the fitness by f1 (default false).
    #[serde(default)]
    pub enforce_slip: bool,
    /// Also return the time series (default false).
    #[serde(default)]
    pub trajectory: bool,
    /// Steps between samples (default 10); the robot's steps (t_max / Δt, 15 000 on the
    /// prototype) / stride + 2 must not exceed the server's `max_trajectory_samples`, else
    /// 403 (8000 by default: stride ≥ 2 on the prototype).
    #[schema(minimum = 1, maximum = 1000)]
    pub stride: Option<u32>,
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

    /// The hand-written genes schema is a well-formed schema (not the fallback), names every
    /// gene, refers each to a class schema that converts too, and states the
    /// robot-independent bounds.
    #[test]
    fn the_genes_schema_reads_back_with_every_gene() {
        let json = GenesDoc::json();
        let schema: Result<utoipa::openapi::schema::Schema, _> =
            serde_json::from_value(json.clone());
        let error = schema.as_ref().err().map(ToString::to_string);
        assert!(schema.is_ok(), "{error:?}");
        let back = serde_json::to_value(schema.ok()).unwrap_or_default();
        let classes = GenesDoc::classes();
        assert_eq!(GenesDoc::components().len(), classes.len());
        for name in GeneName::ALL {
            let target = &back["properties"][name.as_str()]["$ref"];
            let class = GenesDoc::class(name);
            assert_eq!(
                *target,
                format!("#/components/schemas/{class}"),
                "{}",
                name.as_str()
            );
            assert!(classes.iter().any(|(c, _)| *c == class));
        }
        let height = &classes[0];
        assert_eq!(height.0, "GeneHeight");
        let fixed = &height.1["oneOf"][1]["properties"]["fixed"];
        assert_eq!(fixed["exclusiveMinimum"], 0.0, "{fixed}");
        assert_eq!(back["additionalProperties"], false);
    }
}
