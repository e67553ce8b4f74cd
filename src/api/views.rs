//! The JSON bodies the API returns (and documents in OpenAPI).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::ga::GenerationRecord;
use crate::problem::{Battery, Evaluation, GeneValue, JobRequest, JumpMode};
use crate::stats::{MannWhitney, Summary};
use crate::store::{JobStatus, TrialRow, TrialStatus};

/// Milliseconds since the Unix epoch as RFC 3339 (UTC, milliseconds).
pub fn timestamp(ms: i64) -> String {
    let time = std::time::UNIX_EPOCH + std::time::Duration::from_millis(ms.max(0) as u64);
    humantime::format_rfc3339_millis(time).to_string()
}

/// Progress of a job over its trials.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Progress {
    /// Trials finished.
    pub trials_done: u32,
    /// Trials leased by a worker.
    pub trials_running: u32,
    /// Trials waiting.
    pub trials_pending: u32,
    /// Trials cancelled.
    pub trials_cancelled: u32,
    /// Trials failed (too many claims ended in an error fatal for them).
    pub trials_failed: u32,
    /// Generation rows written, over all trials.
    pub generations_done: u64,
    /// trials × generations.
    pub generations_total: u64,
    /// generations_done / generations_total.
    pub fraction: f64,
    /// Simulations run.
    pub evaluations: u64,
    /// Simulations per second since the job started (to its end, once finished).
    pub evaluations_per_s: Option<f64>,
    /// Seconds to the end at the rate so far (null when unknown or finished).
    pub eta_s: Option<f64>,
}

/// Links to a job's resources.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobLinks {
    /// This job.
    #[serde(rename = "self")]
    pub this: String,
    /// Its best genome.
    pub best: String,
    /// Its trials.
    pub trials: String,
    /// All generation rows as CSV.
    pub generations_csv: String,
    /// Cancel it (POST).
    pub cancel: String,
}

/// A job with its progress.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobView {
    /// Job id.
    pub id: i64,
    /// Display name.
    pub name: String,
    /// One-line description of the problem and GA size.
    pub summary: String,
    /// The preset it started from, if any.
    pub preset: Option<String>,
    /// Status.
    pub status: JobStatus,
    /// Why it failed.
    pub error: Option<String>,
    /// Job seed.
    pub seed: u64,
    /// Trial count.
    pub trials: u32,
    /// Generations per trial.
    pub generations: u32,
    /// Population size.
    pub population: u32,
    /// Submission time (RFC 3339).
    pub created_at: String,
    /// First claim.
    pub started_at: Option<String>,
    /// End.
    pub finished_at: Option<String>,
    /// Progress.
    pub progress: Progress,
    /// Best fitness so far over all trials.
    pub best_fitness: Option<f64>,
    /// The fully explicit spec (resubmit it to repeat the job).
    #[schema(value_type = super::wire::JobRequestDoc)]
    pub spec: JobRequest,
    /// The robot the job simulates, with what differs from the prototype.
    pub robot: RobotView,
    /// What makes the job pointless though well-formed (e.g. an SEA too stiff for Δt in
    /// every genome, which therefore all score 0); empty for a sound job.
    pub warnings: Vec<String>,
    /// Links.
    pub links: JobLinks,
}

/// A job's robot: what differs from the prototype first, then every value.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct RobotView {
    /// `prototype` when nothing differs, else `custom`.
    pub name: String,
    /// The fields that differ from the prototype (dotted names, e.g. `hip_motor.eta_b`), in
    /// the robot's field order, with both values.
    pub changed: Vec<RobotChange>,
    /// Every field (the `robot` object of the job spec).
    #[schema(value_type = Object)]
    pub values: crate::model::Robot,
}

/// One robot field that differs from the prototype.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct RobotChange {
    /// Dotted field name.
    pub field: String,
    /// This robot's value.
    pub value: f64,
    /// The prototype's value.
    pub prototype: f64,
}

impl RobotView {
    /// The view of `robot`.
    pub fn of(robot: &crate::model::Robot) -> RobotView {
        let changed: Vec<RobotChange> = robot
            .differences(&crate::model::Robot::PROTOTYPE)
            .into_iter()
            .map(|(field, value, prototype)| RobotChange {
                field,
                value,
                prototype,
            })
            .collect();
        RobotView {
            name: if changed.is_empty() {
                "prototype"
            } else {
                "custom"
            }
            .into(),
            changed,
            values: *robot,
        }
    }
}

/// A page of jobs.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobList {
    /// The jobs, newest first.
    pub jobs: Vec<JobView>,
    /// Jobs matching the filter.
    pub total: u64,
    /// Page size.
    pub limit: u32,
    /// Offset of this page.
    pub offset: u64,
}

/// The best genome of a job (or trial) and its jump.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BestGenome {
    /// Trial that found it.
    pub trial: u32,
    /// Generation that found it.
    pub generation: u32,
    /// Fitness (Eq. 11).
    pub fitness: f64,
    /// Body height at the top of flight, m.
    pub height: f64,
    /// Every parameter with its unit and range (null range = fixed).
    pub genome: Vec<GeneValue>,
    /// The genome in the model's JSON form (`POST /simulate`, `evojump simulate`).
    #[schema(value_type = super::wire::GenomeDoc)]
    pub model_genome: crate::model::Genome,
    /// The simulated jump.
    pub evaluation: Evaluation,
    /// Its jump mode (`docs/model.md`, "Jump modes").
    pub mode: JumpMode,
    /// What a battery for this jump weighs (`?jumps=` and `?specific_energy=`).
    pub battery: Battery,
}

/// `GET /jobs/{id}/best`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BestView {
    /// Job id.
    pub job_id: i64,
    /// Job status (poll until `done`).
    pub status: JobStatus,
    /// The best so far; null until the first generation is written.
    pub best: Option<BestGenome>,
}

/// A trial.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct TrialView {
    /// Trial index.
    pub trial: u32,
    /// Status.
    pub status: TrialStatus,
    /// Claims so far (more than 1 after a worker was lost or restarted).
    pub attempts: u32,
    /// Generations written.
    pub generations_done: u32,
    /// Simulations run.
    pub evaluations: u64,
    /// Best fitness so far.
    pub best_fitness: Option<f64>,
    /// Generation that found the best.
    pub best_generation: Option<u32>,
    /// Worker holding the lease.
    pub lease_owner: Option<String>,
    /// First claim.
    pub started_at: Option<String>,
    /// Completion.
    pub finished_at: Option<String>,
    /// Claims that ended in an error fatal for the trial (a panic, a spec or checkpoint
    /// that could not be used); `--max-attempts` of them make it `failed`.
    pub failures: u32,
    /// The last such error: why the trial failed, once `failed`.
    pub error: Option<String>,
    /// A Pareto job: the hypervolume of the trial's front so far (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hypervolume: Option<f64>,
}

impl From<&TrialRow> for TrialView {
    fn from(row: &TrialRow) -> Self {
        TrialView {
            trial: row.trial,
            status: row.status,
            attempts: row.attempt,
            generations_done: row.generations_done,
            evaluations: row.evaluations,
            best_fitness: row.best_fitness,
            best_generation: row.best_generation,
            lease_owner: row.lease_owner.clone(),
            started_at: row.started_at.map(timestamp),
            finished_at: row.finished_at.map(timestamp),
            failures: row.failures,
            error: row.error.clone(),
            hypervolume: row.hypervolume,
        }
    }
}

/// One generation row.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct GenerationView {
    /// Generation index k.
    pub generation: u32,
    /// Best fitness of the population.
    pub best_fitness: f64,
    /// Mean fitness.
    pub mean_fitness: f64,
    /// Worst fitness.
    pub worst_fitness: f64,
    /// Diversity γ(k).
    pub diversity: f64,
    /// `explore` or `exploit` (chosen at k for breeding k + 1).
    pub mode: String,
    /// Crossover fraction used.
    pub p_c: f64,
    /// Per-gene mutation rate used.
    pub p_m: f64,
    /// Gaussian σ_k (fraction of range).
    pub sigma: f64,
    /// Best genome of the population (free genes in order).
    pub best_genome: Vec<f64>,
    /// Simulations so far in this trial.
    pub evaluations: u64,
    /// A Pareto job: the size of the trial's front after this generation (absent
    /// otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub front_size: Option<u32>,
    /// A Pareto job: that front's hypervolume up to the job's reference point (absent
    /// otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hypervolume: Option<f64>,
}

impl From<&GenerationRecord> for GenerationView {
    fn from(r: &GenerationRecord) -> Self {
        GenerationView {
            generation: r.generation,
            best_fitness: r.best_fitness,
            mean_fitness: r.mean_fitness,
            worst_fitness: r.worst_fitness,
            diversity: r.diversity,
            mode: r.mode.as_str().to_string(),
            p_c: r.p_c,
            p_m: r.p_m,
            sigma: r.sigma,
            best_genome: r.best_genome.clone(),
            evaluations: r.evaluations,
            front_size: r.front_size,
            hypervolume: r.hypervolume,
        }
    }
}

/// `GET /jobs/{id}/trials`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct TrialList {
    /// Job id.
    pub job_id: i64,
    /// Names of the free genes (the order of every `best_genome` array).
    pub genes: Vec<String>,
    /// Diversity threshold γ_min of the job (the GA's; DE and CMA-ES jobs: the GA's
    /// default 0.05·√d, for reference).
    pub gamma_min: f64,
    /// The trials.
    pub trials: Vec<TrialView>,
}

/// `GET /jobs/{id}/trials/{t}`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct TrialDetail {
    /// Job id.
    pub job_id: i64,
    /// Names of the free genes.
    pub genes: Vec<String>,
    /// Diversity threshold γ_min of the job (the GA's; DE and CMA-ES jobs: the GA's
    /// default 0.05·√d, for reference).
    pub gamma_min: f64,
    /// The trial.
    pub trial: TrialView,
    /// Its best genome and jump, once it has one.
    pub best: Option<BestGenome>,
    /// Generation rows (only those after `?after=k` when given).
    pub generations: Vec<GenerationView>,
}

/// A simulated time series, column by column (see `evojump simulate --trajectory`).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct TrajectoryView {
    /// Integration steps between samples.
    pub stride: u32,
    /// Column names in order: t, y, y_dot, theta_t, theta_s, theta_k, theta_h, tau_t,
    /// tau_s, f_x, f_y, i_h_cmd, i_h, i_k_cmd, i_k (SI units, radians).
    pub columns: Vec<String>,
    /// One array per column.
    pub data: Vec<Vec<f64>>,
    /// Friction coefficient μ of the slip test (|f_x| ≤ μ·f_y).
    pub mu: f64,
    /// Thigh length l_t, m.
    pub l_t: f64,
    /// Shank length l_s, m.
    pub l_s: f64,
    /// Knee hard stop Ψ_min, rad.
    pub psi_min: f64,
    /// Foot offset x_f0, m.
    pub x_f0: f64,
}

/// `GET /jobs/{id}/best/trajectory`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BestTrajectory {
    /// Job id.
    pub job_id: i64,
    /// The genome and its jump.
    pub best: BestGenome,
    /// Its time series.
    pub trajectory: TrajectoryView,
}

/// `POST /simulate` body (documented as [`super::wire::SimulateRequestDoc`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// The genome (`docs/model.md`, "The genome").
    #[serde(deserialize_with = "crate::json::object")]
    pub genome: crate::model::Genome,
    /// Model variant (default `default`).
    #[serde(default)]
    pub model: Option<crate::model::Variant>,
    /// Multiply the fitness by f1.
    #[serde(default)]
    pub enforce_slip: bool,
    /// Also return the time series.
    #[serde(default)]
    pub trajectory: bool,
    /// Steps between samples (default 10).
    #[serde(default)]
    pub stride: Option<u32>,
}

/// `POST /simulate` response: the jump, or why the model cannot simulate this leg.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SimulateResponse {
    /// The jump; null when the genome is `rejected`.
    pub evaluation: Option<Evaluation>,
    /// Its time series, when asked for (null when the genome is `rejected`).
    pub trajectory: Option<TrajectoryView>,
    /// Present when a rule across fields rules the leg out (it cannot stand at its start,
    /// an SEA is too stiff for Δt, a profile's currents and time stamps do not pair up, a
    /// time stamp lies beyond t_max, K_t = 0 at a hip SEA): the model's verdict on a
    /// well-formed request, which a search scores 0. Rules on one field are in the request
    /// schema and a request that breaks one gets 422.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rejected: Option<Rejection>,
}

/// Why the model cannot simulate a genome.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Rejection {
    /// The field the rule is reported on, as a dotted path (`genome.y_b0`, `genome.K_s`).
    pub field: String,
    /// The rule and the values that break it.
    pub message: String,
}

/// One point of a median convergence curve.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ConvergencePoint {
    /// Generation k.
    pub generation: u32,
    /// Median over trials of the evaluations run by the end of generation k (the x axis
    /// on which optimisers of different population sizes compare).
    pub evaluations: f64,
    /// Median over trials of the best fitness so far at k.
    pub median: f64,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
    /// Trials that reached k.
    pub trials: usize,
}

/// One job in a comparison.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct CompareJob {
    /// Job id.
    pub id: i64,
    /// Name.
    pub name: String,
    /// Summary.
    pub summary: String,
    /// Status.
    pub status: JobStatus,
    /// Best fitness over trials.
    pub best: Option<f64>,
    /// Each trial's best fitness (trials with at least one generation).
    pub trial_bests: Vec<f64>,
    /// Statistics of the trial bests.
    pub stats: Option<Summary>,
    /// The job's optimiser: `ga`, `de`, `cmaes` or `mapelites`.
    pub optimiser: String,
    /// Median convergence per generation, with the IQR.
    pub convergence: Vec<ConvergencePoint>,
    /// Evaluations its trials took to reach the comparison's target.
    pub reach: Reach,
}

/// How many evaluations a job's trials took to reach a target fitness.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Reach {
    /// Trials whose best so far reached the target.
    pub trials_reached: usize,
    /// Trials with at least one generation.
    pub trials: usize,
    /// Statistics of the evaluations at the end of the generation that first reached it,
    /// over the trials that did (null if none did).
    pub evaluations: Option<Summary>,
}

/// A pairwise test.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ComparePair {
    /// First job id.
    pub a: i64,
    /// Second job id.
    pub b: i64,
    /// Two-sided Mann–Whitney U test on the trial bests (null if either has none).
    pub mann_whitney: Option<MannWhitney>,
}

/// `GET /compare`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct CompareView {
    /// What `trial_bests`, `stats`, `best`, the convergence and `reach` measure:
    /// `best_fitness` (each trial's best fitness), or `hypervolume` when every compared job
    /// is a Pareto search of the same objectives and reference point (each trial's final
    /// hypervolume, in fitness × cost units, e.g. m·J).
    pub metric: String,
    /// The jobs, in the order asked.
    pub jobs: Vec<CompareJob>,
    /// The fraction of the best that `reach` counts (`?fraction=`, default 0.99).
    pub fraction: f64,
    /// The target of `reach`: `fraction` × the best trial best over the compared jobs
    /// (null while no job has one).
    pub target: Option<f64>,
    /// Every pair.
    pub pairs: Vec<ComparePair>,
}

/// One point of a Pareto job's merged front.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ParetoPoint {
    /// Trial that found it.
    pub trial: u32,
    /// Generation that first evaluated it.
    pub generation: u32,
    /// Fitness of Eq. 11–12, m (the first objective, maximised).
    pub fitness: f64,
    /// The second objective (minimised), in its unit (`cost_unit` of the view).
    pub cost: f64,
    /// Body height at the top of flight, m.
    pub height: f64,
    /// Every parameter with its unit and range (null range = fixed).
    pub genome: Vec<GeneValue>,
    /// The genome in the model's JSON form (`POST /simulate` gives its jump view).
    #[schema(value_type = super::wire::GenomeDoc)]
    pub model_genome: crate::model::Genome,
    /// The simulated jump: height, fitness, `energy_used`, `energy_elec`, `energy_copper`,
    /// `power_peak`, …
    pub evaluation: Evaluation,
    /// What a battery for this jump weighs.
    pub battery: Battery,
}

/// One trial's share of a Pareto job.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ParetoTrial {
    /// Trial index.
    pub trial: u32,
    /// Points in its stored non-dominated set.
    pub front_size: usize,
    /// The hypervolume of that set (fitness × cost units).
    pub hypervolume: Option<f64>,
}

/// `GET /jobs/{id}/pareto`: the job's merged front — the non-dominated points of every
/// trial's front — sorted by cost.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ParetoView {
    /// Job id.
    pub job_id: i64,
    /// Job status.
    pub status: JobStatus,
    /// `["height", cost]`: the fitness of Eq. 11–12 (maximised) and the cost (minimised).
    pub objectives: Vec<String>,
    /// The cost's unit (`J` or `W`).
    pub cost_unit: String,
    /// The hypervolume's reference point, [fitness in m, cost].
    pub reference: [f64; 2],
    /// The merged front's hypervolume (m × cost unit).
    pub hypervolume: f64,
    /// The merged front, cost ascending.
    pub points: Vec<ParetoPoint>,
    /// Every trial's front size and hypervolume.
    pub trials: Vec<ParetoTrial>,
}

/// `GET /healthz`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Health {
    /// `ok`, or `degraded` while this process's workers retry a store failure (a full
    /// disk, an unreachable database): then `reason` says which.
    pub status: String,
    /// Why the status is `degraded`; absent when `ok`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Crate version.
    pub version: String,
}
