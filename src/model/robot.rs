//! The robot: every constant of the leg (`docs/model.md`, "The robot"), validated once.
//!
//! [`Robot`] is the resolved, trusted form the model simulates; [`RobotInput`] is what a user
//! writes — any subset of the fields, motors by name (`"EC40"`, `"EC32"`) or by their numbers
//! (again any subset, the rest from the prototype's motor in that place).
//! [`RobotInput::resolve`] turns one into the other or names the field and the rule broken.

use std::fmt;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use super::error::GenomeError;
use super::params;

/// A brushless motor with its gearbox and amplifier (Table I). JSON names in brackets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Motor {
    /// Rotor and gearbox inertia `J`, kg·m².
    #[serde(rename = "J")]
    pub inertia: f64,
    /// Rotor and gearbox damping `B`, kg·m²/s.
    #[serde(rename = "B")]
    pub damping: f64,
    /// Forward gear efficiency `eta_f`, in (0, 1].
    #[serde(rename = "eta_f")]
    pub eta_forward: f64,
    /// Back-drive efficiency of the gearbox `eta_b`, in (0, 1]: a back-driven gearbox uses
    /// η = 1/η_b (the prototype's motors: η_b = η_f/2).
    #[serde(rename = "eta_b")]
    pub eta_backdrive: f64,
    /// Torque constant `K` = K_τ, N·m/A.
    #[serde(rename = "K")]
    pub torque_constant: f64,
    /// Winding resistance `R`, Ω.
    #[serde(rename = "R")]
    pub resistance: f64,
    /// Amplifier current limit `I_max`, A.
    #[serde(rename = "I_max")]
    pub i_max: f64,
}

impl Motor {
    /// Maxon EC 40: the prototype's knee motor, and the hip motor of its hip SEA (ρ = 1).
    pub const EC40: Motor = Motor {
        inertia: 9.44e-6,
        damping: 8.60e-6,
        eta_forward: 0.75,
        eta_backdrive: 0.75 / 2.0,
        torque_constant: 0.043,
        resistance: 1.69,
        i_max: 12.0,
    };

    /// Maxon EC 32: the prototype's hip motor of the rigid ("direct-drive") hip (ρ = 0).
    pub const EC32: Motor = Motor {
        inertia: 3.00e-6,
        damping: 5.10e-6,
        eta_forward: 0.70,
        eta_backdrive: 0.70 / 2.0,
        torque_constant: 0.040,
        resistance: 5.50,
        i_max: 7.5,
    };

    /// The motors a robot may name.
    pub const NAMED: [(&'static str, Motor); 2] = [("EC40", Motor::EC40), ("EC32", Motor::EC32)];

    /// The η of a back-driven gearbox, 1/η_b.
    pub fn eta_back(&self) -> f64 {
        1.0 / self.eta_backdrive
    }
}

/// Every constant of the leg: the prototype of Table I by default. Built by
/// [`RobotInput::resolve`] (validated) or from the prototype in code.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Robot {
    /// Body mass lumped at the hip, kg.
    pub m_b: f64,
    /// Thigh length (hip to knee), m.
    pub l_t: f64,
    /// Shank length (knee to foot), m.
    pub l_s: f64,
    /// Amplifier supply voltage, V.
    #[serde(rename = "V_max")]
    pub v_max: f64,
    /// Static friction coefficient of the foot (slip test only).
    pub mu: f64,
    /// Knee hard stop: smallest interior knee angle Ψ_min, rad.
    pub psi_min: f64,
    /// Largest thigh angle θ_max before the knee pulley meets the body, rad.
    pub theta_max: f64,
    /// Smallest shank angle θ_min before the knee pulley meets the ground, rad.
    pub theta_min: f64,
    /// The knee motor.
    pub knee_motor: Motor,
    /// The hip motor of the rigid hip (ρ = 0).
    pub hip_motor: Motor,
    /// The hip motor of the hip SEA (ρ = 1).
    pub hip_sea_motor: Motor,
    /// Integration step Δt, s.
    pub dt: f64,
    /// Longest simulated stance t_max, s.
    pub t_max: f64,
    /// The amplifier returns braking power to the battery: the electrical energy counts
    /// Σ P instead of Σ max(P, 0) (`docs/model.md`, "Energy and power"). Default false.
    #[serde(default)]
    pub regeneration: bool,
}

impl Robot {
    /// The paper's prototype (Table I).
    pub const PROTOTYPE: Robot = Robot {
        m_b: params::M_B,
        l_t: params::L,
        l_s: params::L,
        v_max: params::V_MAX,
        mu: params::MU,
        psi_min: params::PSI_MIN,
        theta_max: params::THETA_MAX,
        theta_min: params::THETA_MIN,
        knee_motor: Motor::EC40,
        hip_motor: Motor::EC32,
        hip_sea_motor: Motor::EC40,
        dt: params::DT,
        t_max: params::T_MAX,
        regeneration: false,
    };

    /// `paper-fit`: the prototype with the body mass, supply voltage and rigid-hip motor
    /// fitted so that the four published genomes give the paper's heights at once
    /// (`docs/model.md`, "The paper-fit robot"). A fit, not a measurement; it goes with the
    /// rigid hip's gear ratio [`PAPER_FIT_N_H`].
    pub const PAPER_FIT: Robot = Robot {
        m_b: 3.869,
        v_max: 46.69,
        hip_motor: Motor {
            inertia: 4.142e-6,
            eta_forward: 0.9161,
            eta_backdrive: 0.7241,
            torque_constant: 0.03292,
            resistance: 3.603,
            ..Motor::EC32
        },
        ..Robot::PROTOTYPE
    };

    /// The robots a user may name (`--robot prototype`, `--robot paper-fit`), each with the
    /// rigid hip's gear ratio n_h it goes with (a genome gene, not a robot field).
    pub const NAMED: [NamedRobot; 2] = [
        NamedRobot {
            name: "prototype",
            robot: Robot::PROTOTYPE,
            n_h: params::N_H_PROTOTYPE,
        },
        NamedRobot {
            name: "paper-fit",
            robot: Robot::PAPER_FIT,
            n_h: PAPER_FIT_N_H,
        },
    ];

    /// A named robot by name.
    pub fn named(name: &str) -> Option<NamedRobot> {
        Robot::NAMED.into_iter().find(|named| named.name == name)
    }

    /// The hip motor for a given ρ.
    pub fn hip(&self, rho: u8) -> Motor {
        if rho == 1 {
            self.hip_sea_motor
        } else {
            self.hip_motor
        }
    }

    /// The fully extended leg's length l_t + l_s, m.
    pub fn leg_length(&self) -> f64 {
        self.l_t + self.l_s
    }

    /// Whether thigh and shank are equally long (the paper's leg; the kernel then uses the
    /// equal-link kinematics, and the trig-free form with the foot under the hip).
    pub fn equal_links(&self) -> bool {
        self.l_t == self.l_s
    }

    /// Euler steps in t_max: the loop visits k = 0..=steps and times out after the last.
    pub fn steps(&self) -> u32 {
        // t_max/Δt ≤ 10⁷ by validation.
        (self.t_max / self.dt).round() as u32
    }

    /// Hip height at which the knee reaches its hard stop with the foot under the hip, m.
    pub fn knee_stop_height(&self) -> f64 {
        // Law of cosines with the interior knee angle Ψ_min.
        let (l_t, l_s) = (self.l_t, self.l_s);
        if self.equal_links() {
            // Ψ = π − 2γ = Ψ_min ⇒ γ = (π − Ψ_min)/2, y = 2l·cos γ.
            2.0 * l_t * ((std::f64::consts::PI - self.psi_min) / 2.0).cos()
        } else {
            (l_t * l_t + l_s * l_s - 2.0 * l_t * l_s * self.psi_min.cos()).sqrt()
        }
    }

    /// The fully explicit input form of this robot (every field written out; motors by
    /// their numbers), for stored specs: resolving it gives this robot bit for bit.
    pub fn to_input(&self) -> RobotInput {
        let motor = |m: Motor| {
            Some(MotorInput::Fields(MotorFields {
                inertia: Some(m.inertia),
                damping: Some(m.damping),
                eta_forward: Some(m.eta_forward),
                eta_backdrive: Some(m.eta_backdrive),
                torque_constant: Some(m.torque_constant),
                resistance: Some(m.resistance),
                i_max: Some(m.i_max),
            }))
        };
        RobotInput {
            m_b: Some(self.m_b),
            l_t: Some(self.l_t),
            l_s: Some(self.l_s),
            v_max: Some(self.v_max),
            mu: Some(self.mu),
            psi_min: Some(self.psi_min),
            theta_max: Some(self.theta_max),
            theta_min: Some(self.theta_min),
            knee_motor: motor(self.knee_motor),
            hip_motor: motor(self.hip_motor),
            hip_sea_motor: motor(self.hip_sea_motor),
            dt: Some(self.dt),
            t_max: Some(self.t_max),
            // Written only when on, so robots stored before the switch read the same.
            regeneration: self.regeneration.then_some(true),
        }
    }

    /// The fields whose values differ from `other`'s, in JSON order: (dotted JSON name,
    /// this robot's value, `other`'s).
    pub fn differences(&self, other: &Robot) -> Vec<(String, f64, f64)> {
        let mut out = Vec::new();
        let mut scalar = |name: &str, a: f64, b: f64| {
            if a.to_bits() != b.to_bits() {
                out.push((name.to_string(), a, b));
            }
        };
        scalar("m_b", self.m_b, other.m_b);
        scalar("l_t", self.l_t, other.l_t);
        scalar("l_s", self.l_s, other.l_s);
        scalar("V_max", self.v_max, other.v_max);
        scalar("mu", self.mu, other.mu);
        scalar("psi_min", self.psi_min, other.psi_min);
        scalar("theta_max", self.theta_max, other.theta_max);
        scalar("theta_min", self.theta_min, other.theta_min);
        for (name, a, b) in [
            ("knee_motor", self.knee_motor, other.knee_motor),
            ("hip_motor", self.hip_motor, other.hip_motor),
            ("hip_sea_motor", self.hip_sea_motor, other.hip_sea_motor),
        ] {
            for (field, x, y) in [
                ("J", a.inertia, b.inertia),
                ("B", a.damping, b.damping),
                ("eta_f", a.eta_forward, b.eta_forward),
                ("eta_b", a.eta_backdrive, b.eta_backdrive),
                ("K", a.torque_constant, b.torque_constant),
                ("R", a.resistance, b.resistance),
                ("I_max", a.i_max, b.i_max),
            ] {
                scalar(&format!("{name}.{field}"), x, y);
            }
        }
        scalar("dt", self.dt, other.dt);
        scalar("t_max", self.t_max, other.t_max);
        let flag = |on: bool| if on { 1.0 } else { 0.0 };
        scalar(
            "regeneration",
            flag(self.regeneration),
            flag(other.regeneration),
        );
        out
    }
}

/// The rigid hip's gear ratio fitted with [`Robot::PAPER_FIT`] (the prototype's is 33).
pub const PAPER_FIT_N_H: f64 = 31.54;

/// A robot with a name, and the rigid hip's gear ratio n_h that goes with it: the default
/// n_h of genomes simulated and searched on it (a genome or a search that sets n_h keeps
/// its own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NamedRobot {
    /// `prototype` or `paper-fit`.
    pub name: &'static str,
    /// Its constants.
    pub robot: Robot,
    /// The rigid hip's gear ratio it goes with.
    pub n_h: f64,
}

impl Default for Robot {
    fn default() -> Self {
        Robot::PROTOTYPE
    }
}

/// A motor as a user writes it: a name or any subset of its numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MotorInput {
    /// `"EC40"` or `"EC32"`.
    Named(MotorName),
    /// Numbers; the missing ones from the prototype's motor in this place.
    Fields(MotorFields),
}

/// A motor named in [`Motor::NAMED`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotorName(&'static str);

impl Serialize for MotorName {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.0)
    }
}

/// A motor's numbers, each optional. JSON names as in [`Motor`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorFields {
    /// `J`, kg·m².
    #[serde(rename = "J", default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// `B`, kg·m²/s.
    #[serde(rename = "B", default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// `eta_f`.
    #[serde(rename = "eta_f", default, skip_serializing_if = "Option::is_none")]
    pub eta_forward: Option<f64>,
    /// `eta_b`.
    #[serde(rename = "eta_b", default, skip_serializing_if = "Option::is_none")]
    pub eta_backdrive: Option<f64>,
    /// `K`, N·m/A.
    #[serde(rename = "K", default, skip_serializing_if = "Option::is_none")]
    pub torque_constant: Option<f64>,
    /// `R`, Ω.
    #[serde(rename = "R", default, skip_serializing_if = "Option::is_none")]
    pub resistance: Option<f64>,
    /// `I_max`, A.
    #[serde(rename = "I_max", default, skip_serializing_if = "Option::is_none")]
    pub i_max: Option<f64>,
}

impl<'de> Deserialize<'de> for MotorInput {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MotorVisitor;

        impl<'de> Visitor<'de> for MotorVisitor {
            type Value = MotorInput;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a motor name (\"EC40\" or \"EC32\") or an object of its numbers")
            }

            fn visit_str<E: de::Error>(self, name: &str) -> Result<MotorInput, E> {
                Motor::NAMED
                    .iter()
                    .find(|(known, _)| *known == name)
                    .map(|(known, _)| MotorInput::Named(MotorName(known)))
                    .ok_or_else(|| {
                        E::custom(format!(
                            "unknown motor {name:?}: expected \"EC40\", \"EC32\" or an object \
                             {{\"J\", \"B\", \"eta_f\", \"eta_b\", \"K\", \"R\", \"I_max\"}}"
                        ))
                    })
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<MotorInput, A::Error> {
                MotorFields::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(MotorInput::Fields)
            }
        }

        deserializer.deserialize_any(MotorVisitor)
    }
}

/// A robot as a user writes it: any subset of [`Robot`]'s fields, the rest from the
/// prototype. Unknown fields are refused.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotInput {
    /// Body mass, kg (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_b: Option<f64>,
    /// Thigh length, m, in [0.01, 10].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_t: Option<f64>,
    /// Shank length, m, in [0.01, 10].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_s: Option<f64>,
    /// Supply voltage, V (> 0).
    #[serde(rename = "V_max", default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<f64>,
    /// Static friction coefficient (≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// Knee hard stop, rad, in [0, π).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi_min: Option<f64>,
    /// Thigh limit, rad, in (0, π].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_max: Option<f64>,
    /// Shank limit, rad, in [−π, 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_min: Option<f64>,
    /// Knee motor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knee_motor: Option<MotorInput>,
    /// Rigid-hip motor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip_motor: Option<MotorInput>,
    /// Hip-SEA motor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip_sea_motor: Option<MotorInput>,
    /// Integration step, s, in [1e-6, 1e-3].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Longest stance, s, in [10⁻³, 10] (at least the longest Δt).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_max: Option<f64>,
    /// The amplifier regenerates: braking power returns to the battery (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regeneration: Option<bool>,
}

/// Bounds of the integration step, s.
pub const DT_RANGE: [f64; 2] = [1.0e-6, 1.0e-3];
/// Longest t_max a robot may ask for, s.
pub const MAX_T_MAX: f64 = 10.0;
/// Shortest t_max, s: the longest Δt, so that a stance always has a step whatever Δt is.
pub const MIN_T_MAX: f64 = DT_RANGE[1];
/// Bounds of a link length (l_t, l_s), m. Within them a leg can always stand somewhere: its
/// shorter link is at least 1/1000 of the longer, so the default y_b0 range
/// (|l_t − l_s| + 10⁻³·(l_t + l_s), (1 − 10⁻⁴)·(l_t + l_s)) is never empty.
pub const LINK_RANGE: [f64; 2] = [0.01, 10.0];

/// How a number must lie; the message says it with the value.
#[derive(Clone, Copy)]
enum Rule {
    /// > 0.
    Positive,
    /// ≥ 0.
    NonNegative,
    /// In (0, 1].
    Efficiency,
    /// In [lo, hi] (`closed`) or with the ends as marked.
    Within(f64, f64, bool, bool),
}

fn check(prefix: &str, name: &str, value: f64, rule: Rule, unit: &str) -> Result<f64, GenomeError> {
    let field = || format!("{prefix}{name}");
    if !value.is_finite() {
        return Err(GenomeError::new(
            field(),
            format!("must be a finite number, got {value}"),
        ));
    }
    // " kg", or nothing for a dimensionless number.
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let (ok, what) = match rule {
        Rule::Positive => (value > 0.0, "must be greater than 0".to_string()),
        Rule::NonNegative => (value >= 0.0, "must not be negative".to_string()),
        Rule::Efficiency => (
            value > 0.0 && value <= 1.0,
            "an efficiency must lie in (0, 1]".to_string(),
        ),
        Rule::Within(lo, hi, lo_closed, hi_closed) => (
            (if lo_closed { value >= lo } else { value > lo })
                && (if hi_closed { value <= hi } else { value < hi }),
            format!(
                "must lie in {}{lo}, {hi}{}{unit}",
                if lo_closed { "[" } else { "(" },
                if hi_closed { "]" } else { ")" },
            ),
        ),
    };
    if ok {
        Ok(value)
    } else {
        Err(GenomeError::new(
            field(),
            format!("{what}, got {value}{unit}"),
        ))
    }
}

fn resolve_motor(
    prefix: &str,
    name: &str,
    input: Option<&MotorInput>,
    base: Motor,
) -> Result<Motor, GenomeError> {
    let fields = match input {
        None => return Ok(base),
        Some(MotorInput::Named(MotorName(named))) => {
            return Ok(Motor::NAMED
                .iter()
                .find(|(known, _)| known == named)
                .map(|&(_, motor)| motor)
                .unwrap_or(base));
        }
        Some(MotorInput::Fields(fields)) => fields,
    };
    let at = format!("{prefix}{name}.");
    let pick = |value: Option<f64>, default: f64| value.unwrap_or(default);
    Ok(Motor {
        inertia: check(
            &at,
            "J",
            pick(fields.inertia, base.inertia),
            Rule::Positive,
            "kg·m²",
        )?,
        damping: check(
            &at,
            "B",
            pick(fields.damping, base.damping),
            Rule::NonNegative,
            "kg·m²/s",
        )?,
        eta_forward: check(
            &at,
            "eta_f",
            pick(fields.eta_forward, base.eta_forward),
            Rule::Efficiency,
            "",
        )?,
        eta_backdrive: check(
            &at,
            "eta_b",
            pick(fields.eta_backdrive, base.eta_backdrive),
            Rule::Efficiency,
            "",
        )?,
        torque_constant: check(
            &at,
            "K",
            pick(fields.torque_constant, base.torque_constant),
            Rule::Positive,
            "N·m/A",
        )?,
        resistance: check(
            &at,
            "R",
            pick(fields.resistance, base.resistance),
            Rule::Positive,
            "Ω",
        )?,
        i_max: check(
            &at,
            "I_max",
            pick(fields.i_max, base.i_max),
            Rule::Positive,
            "A",
        )?,
    })
}

impl RobotInput {
    /// The robot over the prototype: every field checked, errors named `{prefix}field`
    /// (`prefix` is `robot.` in a genome or a job spec).
    pub fn resolve(&self, prefix: &str) -> Result<Robot, GenomeError> {
        use std::f64::consts::PI;
        let base = Robot::PROTOTYPE;
        let p = prefix;
        let link = Rule::Within(LINK_RANGE[0], LINK_RANGE[1], true, true);
        let robot = Robot {
            m_b: check(p, "m_b", self.m_b.unwrap_or(base.m_b), Rule::Positive, "kg")?,
            l_t: check(p, "l_t", self.l_t.unwrap_or(base.l_t), link, "m")?,
            l_s: check(p, "l_s", self.l_s.unwrap_or(base.l_s), link, "m")?,
            v_max: check(
                p,
                "V_max",
                self.v_max.unwrap_or(base.v_max),
                Rule::Positive,
                "V",
            )?,
            mu: check(p, "mu", self.mu.unwrap_or(base.mu), Rule::NonNegative, "")?,
            psi_min: check(
                p,
                "psi_min",
                self.psi_min.unwrap_or(base.psi_min),
                Rule::Within(0.0, PI, true, false),
                "rad",
            )?,
            theta_max: check(
                p,
                "theta_max",
                self.theta_max.unwrap_or(base.theta_max),
                Rule::Within(0.0, PI, false, true),
                "rad",
            )?,
            theta_min: check(
                p,
                "theta_min",
                self.theta_min.unwrap_or(base.theta_min),
                Rule::Within(-PI, 0.0, true, false),
                "rad",
            )?,
            knee_motor: resolve_motor(p, "knee_motor", self.knee_motor.as_ref(), base.knee_motor)?,
            hip_motor: resolve_motor(p, "hip_motor", self.hip_motor.as_ref(), base.hip_motor)?,
            hip_sea_motor: resolve_motor(
                p,
                "hip_sea_motor",
                self.hip_sea_motor.as_ref(),
                base.hip_sea_motor,
            )?,
            dt: check(
                p,
                "dt",
                self.dt.unwrap_or(base.dt),
                Rule::Within(DT_RANGE[0], DT_RANGE[1], true, true),
                "s",
            )?,
            t_max: check(
                p,
                "t_max",
                self.t_max.unwrap_or(base.t_max),
                Rule::Within(MIN_T_MAX, MAX_T_MAX, true, true),
                "s",
            )?,
            regeneration: self.regeneration.unwrap_or(base.regeneration),
        };
        // t_max ≥ MIN_T_MAX ≥ dt: every stance has a step.
        Ok(robot)
    }
}
