//! The search space: an ordered list of named model parameters, each free in a range or
//! fixed, and the decoding of a GA genome (the free values, in order) into a model genome.

use serde::{Deserialize, Serialize};

use super::evaluation::Evaluation;
use super::objective::Objective;
use crate::ga::{Fitness, GeneBounds, Score};
use crate::model::{self, Genome, Robot, Variant};

/// A model parameter that a search can evolve or fix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    /// Initial hip height y_b0.
    YB0,
    /// Foot offset x_f0.
    XF0,
    /// Hip current i_h{j} (j = 0 from t = 0).
    HipCurrent(u8),
    /// Hip time stamp t_h{j} (j ≥ 1).
    HipTime(u8),
    /// Knee current i_k{j}.
    KneeCurrent(u8),
    /// Knee time stamp t_k{j} (j ≥ 1).
    KneeTime(u8),
    /// ρ: 1 = hip SEA, 0 = rigid hip.
    Rho,
    /// Hip gear ratio n_h.
    NH,
    /// Knee gear ratio n_k.
    NK,
    /// Hip SEA stiffness K_t.
    KT,
    /// Knee SEA stiffness K_s.
    KS,
}

impl Param {
    /// The gene's name in specs, results and the dashboard (the paper's notation).
    pub fn name(&self) -> String {
        match self {
            Param::YB0 => "y_b0".into(),
            Param::XF0 => "x_f0".into(),
            Param::HipCurrent(j) => format!("i_h{j}"),
            Param::HipTime(j) => format!("t_h{j}"),
            Param::KneeCurrent(j) => format!("i_k{j}"),
            Param::KneeTime(j) => format!("t_k{j}"),
            Param::Rho => "rho".into(),
            Param::NH => "n_h".into(),
            Param::NK => "n_k".into(),
            Param::KT => "K_t".into(),
            Param::KS => "K_s".into(),
        }
    }

    /// SI unit of the value.
    pub fn unit(&self) -> &'static str {
        match self {
            Param::YB0 | Param::XF0 => "m",
            Param::HipCurrent(_) | Param::KneeCurrent(_) => "A",
            Param::HipTime(_) | Param::KneeTime(_) => "s",
            Param::Rho | Param::NH | Param::NK => "",
            Param::KT | Param::KS => "N·m/rad",
        }
    }

    /// The family a group key (`i_h`, `t_h`, `i_k`, `t_k`) sets for every step at once.
    pub fn group(&self) -> Option<&'static str> {
        match self {
            Param::HipCurrent(_) => Some("i_h"),
            Param::HipTime(_) => Some("t_h"),
            Param::KneeCurrent(_) => Some("i_k"),
            Param::KneeTime(_) => Some("t_k"),
            _ => None,
        }
    }

    /// True for integer-valued parameters (ρ).
    pub fn is_integer(&self) -> bool {
        matches!(self, Param::Rho)
    }

    /// Every parameter of a problem with these profile sizes, in canonical (paper) order:
    /// y_b0, x_f0, i_h0, t_h1, i_h1, …, i_k0, t_k1, i_k1, …, ρ, n_h, n_k, K_t, K_s.
    pub fn all(hip_steps: u8, knee_steps: u8, full_current: bool) -> Vec<Param> {
        let mut params = vec![Param::YB0, Param::XF0];
        if !full_current {
            params.push(Param::HipCurrent(0));
            for j in 1..=hip_steps {
                params.extend([Param::HipTime(j), Param::HipCurrent(j)]);
            }
            params.push(Param::KneeCurrent(0));
            for j in 1..=knee_steps {
                params.extend([Param::KneeTime(j), Param::KneeCurrent(j)]);
            }
        }
        params.extend([Param::Rho, Param::NH, Param::NK, Param::KT, Param::KS]);
        params
    }
}

/// How a parameter enters the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    /// Evolved in [lo, hi].
    Free {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Held at this value.
    Fixed(f64),
}

/// One parameter of a problem with its setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gene {
    /// Which parameter.
    pub param: Param,
    /// Free or fixed.
    pub setting: Setting,
}

/// What a problem's fitness is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub enum ProblemKind {
    /// The leg: every genome is simulated and scored by Eq. 11–12 (every paper problem).
    #[default]
    #[serde(rename = "leg")]
    Leg,
    /// NOT A LEG MODEL, NOT A PAPER PROBLEM: a synthetic benchmark of the write path. The
    /// fitness costs almost nothing (a few operations per gene: how close the genome is to
    /// the middle of its ranges), so a job of it measures what the service spends storing
    /// generations (`scripts/bench-scale`). Everything else is the normal path: the search
    /// space, the optimiser, the generation rows, checkpoints and bests are those of any
    /// job. Its genomes still decode into the problem's leg genes (`/best` shows the jump
    /// one would make), but their fitness says nothing about jumping.
    #[serde(rename = "synthetic-write-bench")]
    SyntheticWriteBench,
}

impl ProblemKind {
    /// The name in specs.
    pub fn as_str(self) -> &'static str {
        match self {
            ProblemKind::Leg => "leg",
            ProblemKind::SyntheticWriteBench => "synthetic-write-bench",
        }
    }
}

/// A search problem: the search space, the fixed model parameters and the fitness rules.
/// Built only by [`super::spec`] validation, so it is always consistent.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The leg (the default), or the synthetic write benchmark.
    pub kind: ProblemKind,
    /// Current steps per motor on the hip (0–8).
    pub hip_steps: u8,
    /// Current steps per motor on the knee (0–8).
    pub knee_steps: u8,
    /// No profile at all: full extending current from t = 0 (the actuator search).
    pub full_current: bool,
    /// Every parameter, in canonical order.
    pub genes: Vec<Gene>,
    /// Multiply the fitness by the slip factor f1.
    pub enforce_slip: bool,
    /// Model variant.
    pub model: Variant,
    /// The robot every genome is simulated on.
    pub robot: Robot,
    /// What the search optimises.
    pub objective: Objective,
}

/// One decoded gene of a result, with its unit and how it was searched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct GeneValue {
    /// Gene name (`y_b0`, `i_h1`, …).
    pub name: String,
    /// Value in SI units.
    pub value: f64,
    /// Unit (empty for dimensionless).
    pub unit: String,
    /// The searched range, or null for a fixed parameter.
    pub range: Option<[f64; 2]>,
}

/// A batch is simulated by [`model::simulate_batch`] (vector lanes); each fitness is the
/// same bits as [`Problem::fitness`] alone.
impl Fitness for Problem {
    fn fitness_batch(&self, genomes: &[&[f64]]) -> Vec<f64> {
        self.score_batch(genomes)
            .into_iter()
            .map(|score| score.fitness)
            .collect()
    }

    /// The objective's fitness and cost, and the jump's behaviour: its stance's duration
    /// (the time it ended, however it ended) over [`Problem::behaviour_span`], at most 1. A
    /// genome the model rejects scores 0 at an infinite cost (never on a front) and has no
    /// behaviour.
    fn score_batch(&self, genomes: &[&[f64]]) -> Vec<Score> {
        let span = self.behaviour_span();
        let rejected = Score {
            fitness: 0.0,
            cost: f64::INFINITY,
            behaviour: f64::NAN,
        };
        if self.kind == ProblemKind::SyntheticWriteBench {
            return genomes
                .iter()
                .map(|genome| Score::of(self.synthetic_fitness(genome)))
                .collect();
        }
        let mut scores = vec![rejected; genomes.len()];
        let mut legs = Vec::with_capacity(genomes.len());
        let mut simulated = Vec::with_capacity(genomes.len());
        for (index, genome) in genomes.iter().enumerate() {
            if let Ok(leg) = model::Leg::with_robot(&self.decode(genome), self.model, &self.robot) {
                legs.push(leg);
                simulated.push(index);
            }
        }
        // The electrical totals cost kernel time: measured only when the objective reads them.
        let jumps = if self.objective.needs_electrical() {
            model::simulate_batch(&legs)
        } else {
            model::simulate_batch_mechanical(&legs)
        };
        for (index, jump) in simulated.into_iter().zip(jumps) {
            scores[index] = Score {
                fitness: self
                    .objective
                    .fitness(jump.fitness(self.enforce_slip), &jump),
                cost: self.objective.cost(&jump),
                behaviour: (jump.end_time_s / span).clamp(0.0, 1.0),
            };
        }
        scores
    }
}

impl Problem {
    /// The free genes' ranges in genome order, for the GA.
    pub fn bounds(&self) -> Vec<GeneBounds> {
        self.free_genes()
            .map(|(gene, lo, hi)| {
                if gene.param.is_integer() {
                    GeneBounds::integer(lo, hi)
                } else {
                    GeneBounds::real(lo, hi)
                }
            })
            .collect()
    }

    /// Names of the free genes, in genome order.
    pub fn free_names(&self) -> Vec<String> {
        self.free_genes()
            .map(|(gene, _, _)| gene.param.name())
            .collect()
    }

    fn free_genes(&self) -> impl Iterator<Item = (&Gene, f64, f64)> {
        self.genes.iter().filter_map(|gene| match gene.setting {
            Setting::Free { lo, hi } => Some((gene, lo, hi)),
            Setting::Fixed(_) => None,
        })
    }

    /// The fitness of [`ProblemKind::SyntheticWriteBench`]: 1 minus the mean squared
    /// distance of the free genes from the middle of their ranges (as fractions of the
    /// range), in [0.75, 1]; summed in gene order, so the same bits everywhere.
    fn synthetic_fitness(&self, genome: &[f64]) -> f64 {
        let (mut sum, mut genes) = (0.0, 0.0);
        for ((_, lo, hi), value) in self.free_genes().zip(genome) {
            let offset = (value - lo) / (hi - lo) - 0.5;
            sum += offset * offset;
            genes += 1.0;
        }
        if genes > 0.0 { 1.0 - sum / genes } else { 0.0 }
    }

    /// Every parameter's value for a GA genome (free values in order, fixed ones inserted).
    /// A short genome leaves the remaining free genes at their lower bound.
    fn values<'a>(&'a self, genome: &'a [f64]) -> impl Iterator<Item = (&'a Gene, f64)> + 'a {
        let mut free = genome.iter().copied();
        self.genes.iter().map(move |gene| match gene.setting {
            Setting::Fixed(value) => (gene, value),
            Setting::Free { lo, .. } => (gene, free.next().unwrap_or(lo)),
        })
    }

    /// The stance duration that MAP-Elites's behaviour spans (s): the latest time stamp the
    /// problem's profiles may step at (a free time gene's upper end, a fixed one's value), or
    /// the robot's t_max without time stamps. The profile shapes a jump up to then; stances
    /// that last longer share the last bin.
    pub fn behaviour_span(&self) -> f64 {
        let latest = self
            .genes
            .iter()
            .filter(|gene| matches!(gene.param, Param::HipTime(_) | Param::KneeTime(_)))
            .map(|gene| match gene.setting {
                Setting::Free { hi, .. } => hi,
                Setting::Fixed(value) => value,
            })
            .fold(0.0, f64::max);
        if latest > 0.0 && latest < self.robot.t_max {
            latest
        } else {
            self.robot.t_max
        }
    }

    /// The model genome of a GA genome. Time stamps are sorted per motor by the model.
    pub fn decode(&self, genome: &[f64]) -> Genome {
        let mut out = Genome::prototype(0.0);
        let mut i_h = vec![0.0; usize::from(self.hip_steps) + 1];
        let mut t_h = vec![0.0; usize::from(self.hip_steps)];
        let mut i_k = vec![0.0; usize::from(self.knee_steps) + 1];
        let mut t_k = vec![0.0; usize::from(self.knee_steps)];
        for (gene, value) in self.values(genome) {
            match gene.param {
                Param::YB0 => out.y_b0 = value,
                Param::XF0 => out.x_f0 = value,
                Param::HipCurrent(j) => i_h[usize::from(j)] = value,
                Param::HipTime(j) => t_h[usize::from(j) - 1] = value,
                Param::KneeCurrent(j) => i_k[usize::from(j)] = value,
                Param::KneeTime(j) => t_k[usize::from(j) - 1] = value,
                // ρ is an integer gene; the GA rounds it, decoding makes sure.
                Param::Rho => out.rho = if value.round() >= 1.0 { 1 } else { 0 },
                Param::NH => out.n_h = value,
                Param::NK => out.n_k = value,
                Param::KT => out.k_t = value,
                Param::KS => out.k_s = value,
            }
        }
        if !self.full_current {
            out.i_h = Some(i_h);
            out.t_h = t_h;
            out.i_k = Some(i_k);
            out.t_k = t_k;
        }
        out
    }

    /// Simulate a GA genome and report the jump with its mode.
    pub fn evaluate(&self, genome: &[f64]) -> Result<Evaluation, model::GenomeError> {
        Ok(Evaluation::simulate(&self.leg(genome)?, self.enforce_slip))
    }

    /// The validated leg of a GA genome on the problem's robot.
    pub fn leg(&self, genome: &[f64]) -> Result<model::Leg, model::GenomeError> {
        model::Leg::with_robot(&self.decode(genome), self.model, &self.robot)
    }

    /// The GA's fitness: Eq. 11 of the simulated jump, 0 for a genome the model rejects
    /// (e.g. a start height at which the leg is already fully extended).
    pub fn fitness(&self, genome: &[f64]) -> f64 {
        self.fitness_batch(&[genome])[0]
    }

    /// Every parameter of a GA genome with its unit and range, for results.
    pub fn describe(&self, genome: &[f64]) -> Vec<GeneValue> {
        self.values(genome)
            .filter(|(gene, _)| !(gene.param == Param::KT && self.rho_is_fixed_zero()))
            .map(|(gene, value)| GeneValue {
                name: gene.param.name(),
                value,
                unit: gene.param.unit().to_string(),
                range: match gene.setting {
                    Setting::Free { lo, hi } => Some([lo, hi]),
                    Setting::Fixed(_) => None,
                },
            })
            .collect()
    }

    fn rho_is_fixed_zero(&self) -> bool {
        self.genes
            .iter()
            .any(|g| g.param == Param::Rho && g.setting == Setting::Fixed(0.0))
    }
}
