//! What a job optimises (`docs/model.md`, "Objectives"): the jump's fitness (Eq. 11–12,
//! the paper's), that fitness penalised by an energy, or the fitness and an energy or power
//! at once (a Pareto search). Also the battery estimate a designer reads beside any jump.

use serde::{Deserialize, Serialize};

use super::evaluation::Evaluation;
use crate::ga::ParetoSettings;
use crate::model::{Jump, Robot};

/// The energy a penalised objective charges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Energy {
    /// Electrical energy drawn from the supply (`energy_elec`).
    Elec,
    /// Mechanical work at the gear outputs (`energy_used`).
    Mech,
}

/// The second objective of a Pareto search (minimised).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Cost {
    /// Electrical energy drawn from the supply, J.
    EnergyElec,
    /// Mechanical work at the gear outputs, J.
    EnergyMech,
    /// Peak electrical power drawn, W.
    PowerPeak,
}

impl Cost {
    /// The name in JSON (`energy_elec`, `energy_mech`, `power_peak`).
    pub fn as_str(self) -> &'static str {
        match self {
            Cost::EnergyElec => "energy_elec",
            Cost::EnergyMech => "energy_mech",
            Cost::PowerPeak => "power_peak",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Cost::EnergyElec | Cost::EnergyMech => "J",
            Cost::PowerPeak => "W",
        }
    }

    /// Every cost, for messages.
    pub const ALL: [Cost; 3] = [Cost::EnergyElec, Cost::EnergyMech, Cost::PowerPeak];

    /// The cost of `name`.
    pub fn parse(name: &str) -> Option<Cost> {
        Cost::ALL.into_iter().find(|c| c.as_str() == name)
    }

    /// Its value for a simulated jump.
    pub fn of_jump(self, jump: &Jump) -> f64 {
        match self {
            Cost::EnergyElec => jump.energy_elec_j,
            Cost::EnergyMech => jump.energy_j,
            Cost::PowerPeak => jump.power_peak_w,
        }
    }

    /// Its value in an evaluation.
    pub fn of(self, evaluation: &Evaluation) -> f64 {
        match self {
            Cost::EnergyElec => evaluation.energy_elec,
            Cost::EnergyMech => evaluation.energy_used,
            Cost::PowerPeak => evaluation.power_peak,
        }
    }

    /// The default reference of a Pareto search on `robot`: the most a jump can cost, so
    /// every jump counts — the supply's power with every motor at its largest current,
    /// V_max·(I_max,hip + I_max,knee), and for energies that power for t_max. The larger of
    /// the two hip motors (rigid and SEA) is used.
    pub fn default_reference(self, robot: &Robot) -> f64 {
        let hip = robot.hip_motor.i_max.max(robot.hip_sea_motor.i_max);
        let power = robot.v_max * (hip + robot.knee_motor.i_max);
        match self {
            Cost::EnergyElec | Cost::EnergyMech => power * robot.t_max,
            Cost::PowerPeak => power,
        }
    }
}

/// A job's objective, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// The fitness F of Eq. 11–12 (the paper's; the default).
    Height,
    /// F − w·E: the fitness less `weight` (m/J) times an energy (J).
    Penalised {
        /// Which energy.
        energy: Energy,
        /// w, m/J (≥ 0).
        weight: f64,
    },
    /// Maximise F and minimise `cost` at once (NSGA-II's ranking in the GA).
    Pareto {
        /// The second objective.
        cost: Cost,
        /// The hypervolume's reference point: (fitness in m, cost in J or W).
        reference: [f64; 2],
    },
}

impl Objective {
    /// `height`, `penalised` or `pareto`.
    pub fn kind(&self) -> &'static str {
        match self {
            Objective::Height => "height",
            Objective::Penalised { .. } => "penalised",
            Objective::Pareto { .. } => "pareto",
        }
    }

    /// The GA's fitness of a jump whose Eq. 11–12 fitness is `fitness`.
    pub fn fitness(&self, fitness: f64, jump: &Jump) -> f64 {
        match *self {
            Objective::Height | Objective::Pareto { .. } => fitness,
            Objective::Penalised { energy, weight } => {
                let e = match energy {
                    Energy::Elec => jump.energy_elec_j,
                    Energy::Mech => jump.energy_j,
                };
                fitness - weight * e
            }
        }
    }

    /// The cost of a jump (0 unless a Pareto search).
    pub fn cost(&self, jump: &Jump) -> f64 {
        match self {
            Objective::Pareto { cost, .. } => cost.of_jump(jump),
            _ => 0.0,
        }
    }

    /// The GA's two-objective settings, for a Pareto search.
    pub fn pareto(&self) -> Option<ParetoSettings> {
        match *self {
            Objective::Pareto { reference, .. } => Some(ParetoSettings { reference }),
            _ => None,
        }
    }

    /// Whether the objective reads a jump's electrical totals (electrical energy, peak
    /// power); a search that does not simulates without them (`model::simulate_batch_mechanical`).
    pub fn needs_electrical(&self) -> bool {
        match *self {
            Objective::Height => false,
            Objective::Penalised { energy, .. } => energy == Energy::Elec,
            Objective::Pareto { cost, .. } => cost != Cost::EnergyMech,
        }
    }

    /// The Pareto search's cost, if any.
    pub fn pareto_cost(&self) -> Option<Cost> {
        match *self {
            Objective::Pareto { cost, .. } => Some(cost),
            _ => None,
        }
    }
}

/// An objective as a request writes it: `{"kind": "height"}`, `{"kind": "penalised",
/// "energy": "elec" | "mech", "weight": w}` (w in m/J) or `{"kind": "pareto", "objectives":
/// ["height", "energy_elec" | "energy_mech" | "power_peak"], "reference": [F_ref, C_ref]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveRequest {
    /// `height` (the fitness of Eq. 11–12, the default), `penalised` (F − w·E) or `pareto`
    /// (maximise F and minimise an energy or power at once).
    #[schema(value_type = String)]
    pub kind: ObjectiveKind,
    /// penalised: `elec` (electrical energy drawn, no regeneration unless the robot says
    /// so) or `mech` (mechanical work at the gear outputs). Default `elec`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub energy: Option<Energy>,
    /// penalised: the weight w, m/J, in [0, 1] (default 0.001: 1 mm of fitness per J).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    /// pareto: `["height", X]` with X one of `energy_elec` (default), `energy_mech`,
    /// `power_peak`; the first is the fitness of Eq. 11–12 (maximised), the second is
    /// minimised.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objectives: Option<Vec<String>>,
    /// pareto: the hypervolume's reference point, in the objectives' order: [fitness in m,
    /// cost in J or W]. Only points with a higher fitness and a lower cost enter a front.
    /// Default: [0, the most a jump can cost on the job's robot — V_max·(I_max,hip +
    /// I_max,knee), times t_max for energies].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<[f64; 2]>,
}

/// The kinds of objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum ObjectiveKind {
    /// The fitness of Eq. 11–12.
    Height,
    /// F − w·E.
    Penalised,
    /// Fitness and a cost at once.
    Pareto,
}

/// The largest penalty weight a request may give, m/J.
pub const MAX_WEIGHT: f64 = 1.0;
/// The default penalty weight, m/J.
pub const DEFAULT_WEIGHT: f64 = 0.001;

impl ObjectiveRequest {
    /// Validate on `robot`; errors are (field relative to `objective`, message).
    pub fn resolve(&self, robot: &Robot) -> Result<Objective, (String, String)> {
        let err = |field: &str, message: String| Err((field.to_string(), message));
        let given = |name: &'static str, is: bool| is.then_some(name);
        let penalised_only = [
            given("energy", self.energy.is_some()),
            given("weight", self.weight.is_some()),
        ];
        let pareto_only = [
            given("objectives", self.objectives.is_some()),
            given("reference", self.reference.is_some()),
        ];
        let foreign: Vec<&str> = match self.kind {
            ObjectiveKind::Height => penalised_only
                .into_iter()
                .chain(pareto_only)
                .flatten()
                .collect(),
            ObjectiveKind::Penalised => pareto_only.into_iter().flatten().collect(),
            ObjectiveKind::Pareto => penalised_only.into_iter().flatten().collect(),
        };
        if let Some(field) = foreign.first() {
            let kind = match self.kind {
                ObjectiveKind::Height => "height",
                ObjectiveKind::Penalised => "penalised",
                ObjectiveKind::Pareto => "pareto",
            };
            return err(
                field,
                format!("is not a setting of objective.kind = {kind}"),
            );
        }
        match self.kind {
            ObjectiveKind::Height => Ok(Objective::Height),
            ObjectiveKind::Penalised => {
                let weight = self.weight.unwrap_or(DEFAULT_WEIGHT);
                if !(weight.is_finite() && (0.0..=MAX_WEIGHT).contains(&weight)) {
                    return err(
                        "weight",
                        format!("must be between 0 and {MAX_WEIGHT} m/J, got {weight}"),
                    );
                }
                Ok(Objective::Penalised {
                    energy: self.energy.unwrap_or(Energy::Elec),
                    weight,
                })
            }
            ObjectiveKind::Pareto => {
                let names = self
                    .objectives
                    .clone()
                    .unwrap_or_else(|| vec!["height".into(), "energy_elec".into()]);
                let expected = Cost::ALL.map(Cost::as_str).join(", ");
                if names.len() != 2 || names[0] != "height" {
                    return err(
                        "objectives",
                        format!("must be [\"height\", X] with X one of {expected}, got {names:?}"),
                    );
                }
                let Some(cost) = Cost::parse(&names[1]) else {
                    return err(
                        "objectives[1]",
                        format!(
                            "unknown objective {:?}: expected one of {expected}",
                            names[1]
                        ),
                    );
                };
                let reference = self
                    .reference
                    .unwrap_or([0.0, cost.default_reference(robot)]);
                if !(reference[0].is_finite() && reference[0] >= -10.0 && reference[0] < 100.0) {
                    return err(
                        "reference[0]",
                        format!(
                            "the fitness reference must be in [-10, 100) m, got {}",
                            reference[0]
                        ),
                    );
                }
                if !(reference[1].is_finite() && reference[1] > 0.0 && reference[1] <= 1e9) {
                    return err(
                        "reference[1]",
                        format!(
                            "the {} reference must be in (0, 1e9] {}, got {}",
                            cost.as_str(),
                            cost.unit(),
                            reference[1]
                        ),
                    );
                }
                Ok(Objective::Pareto { cost, reference })
            }
        }
    }
}

impl Objective {
    /// The fully explicit request of this objective (what a stored spec writes).
    pub fn to_request(&self) -> ObjectiveRequest {
        let base = |kind| ObjectiveRequest {
            kind,
            energy: None,
            weight: None,
            objectives: None,
            reference: None,
        };
        match *self {
            Objective::Height => base(ObjectiveKind::Height),
            Objective::Penalised { energy, weight } => ObjectiveRequest {
                energy: Some(energy),
                weight: Some(weight),
                ..base(ObjectiveKind::Penalised)
            },
            Objective::Pareto { cost, reference } => ObjectiveRequest {
                objectives: Some(vec!["height".into(), cost.as_str().into()]),
                reference: Some(reference),
                ..base(ObjectiveKind::Pareto)
            },
        }
    }
}

/// The default specific energy of a battery pack, Wh/kg (a lithium-ion pack with its
/// casing and electronics; cells alone reach 250).
pub const DEFAULT_SPECIFIC_ENERGY: f64 = 150.0;
/// The default number of jumps a battery must supply.
pub const DEFAULT_JUMPS: u32 = 100;

/// A battery estimate for one jump: the electrical energy in J and Wh, and the mass of a
/// battery that supplies `jumps` such jumps at `specific_energy`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Battery {
    /// Electrical energy of one jump, J.
    pub energy_elec_j: f64,
    /// The same in Wh.
    pub energy_elec_wh: f64,
    /// Jumps the battery supplies.
    pub jumps: u32,
    /// The battery's specific energy, Wh/kg.
    pub specific_energy_wh_per_kg: f64,
    /// Battery mass for that many jumps, kg: jumps · energy_elec_wh / specific energy.
    pub mass_kg: f64,
}

impl Battery {
    /// The estimate for a jump drawing `energy_elec_j`.
    pub fn of(energy_elec_j: f64, jumps: u32, specific_energy: f64) -> Battery {
        let wh = energy_elec_j / 3600.0;
        Battery {
            energy_elec_j,
            energy_elec_wh: wh,
            jumps,
            specific_energy_wh_per_kg: specific_energy,
            mass_kg: f64::from(jumps) * wh / specific_energy,
        }
    }
}
