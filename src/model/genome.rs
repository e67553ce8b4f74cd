//! The model's input — one genome in its JSON form (`docs/model.md`, "The genome") — and its validation.
//!
//! [`Genome`] is the raw, user-facing form; [`super::Leg::new`] turns it into a validated,
//! precomputed leg or a [`GenomeError`] naming the field.

use serde::{Deserialize, Serialize};

use super::error::GenomeError;
use super::robot::{MAX_T_MAX, Motor, Robot, RobotInput};

/// Which reading of the paper's actuator equations to simulate (`docs/model.md`, "Variants").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// Sign-symmetric voltage limit, efficiency from the effective motor torque.
    #[default]
    Default,
    /// Eq. 1/3/4 exactly as printed: the voltage limit only above +θ̇*.
    AsPrinted,
}

impl Variant {
    /// The name used on the command line and in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Variant::Default => "default",
            Variant::AsPrinted => "as_printed",
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "default" => Ok(Variant::Default),
            "as_printed" => Ok(Variant::AsPrinted),
            other => Err(format!(
                "unknown model variant {other:?}: expected default or as_printed"
            )),
        }
    }
}

/// One vector of evolvable parameters in the JSON form of `docs/model.md`, "The genome".
///
/// Missing `i_h`/`i_k` mean full extending current from t = 0; missing `t_h`/`t_k` mean no
/// steps. Unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Genome {
    /// Initial hip height, m.
    pub y_b0: f64,
    /// Foot position relative to the hip, m (0 = under the hip).
    #[serde(default)]
    pub x_f0: f64,
    /// Hip current profile, A: `i_h[0]` from t = 0, `i_h[j]` from `t_h[j−1]` on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_h: Option<Vec<f64>>,
    /// Hip time stamps, s.
    #[serde(default)]
    pub t_h: Vec<f64>,
    /// Knee current profile, A.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_k: Option<Vec<f64>>,
    /// Knee time stamps, s.
    #[serde(default)]
    pub t_k: Vec<f64>,
    /// 1 = SEA at the hip (EC 40 motor, 12 A amplifier), 0 = rigid hip (EC 32).
    #[serde(default)]
    pub rho: u8,
    /// Hip gear ratio.
    #[serde(default = "default_n_h")]
    pub n_h: f64,
    /// Knee gear ratio.
    #[serde(default = "default_n_k")]
    pub n_k: f64,
    /// Hip SEA spring stiffness, N·m/rad (used when ρ = 1).
    #[serde(default, rename = "K_t")]
    pub k_t: f64,
    /// Knee SEA spring stiffness, N·m/rad.
    #[serde(default = "default_k_s", rename = "K_s")]
    pub k_s: f64,
    /// The robot (any subset of its fields, the rest from the prototype); none = the
    /// prototype.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::json::optional_object"
    )]
    pub robot: Option<RobotInput>,
}

fn default_n_h() -> f64 {
    super::params::N_H_PROTOTYPE
}
fn default_n_k() -> f64 {
    super::params::N_K_PROTOTYPE
}
fn default_k_s() -> f64 {
    super::params::K_S_PROTOTYPE
}

impl Genome {
    /// The prototype leg at `y_b0` with full current from t = 0.
    pub fn prototype(y_b0: f64) -> Genome {
        Genome {
            y_b0,
            x_f0: 0.0,
            i_h: None,
            t_h: Vec::new(),
            i_k: None,
            t_k: Vec::new(),
            rho: 0,
            n_h: default_n_h(),
            n_k: default_n_k(),
            k_t: 0.0,
            k_s: default_k_s(),
            robot: None,
        }
    }

    /// The genome's own robot, resolved over the prototype (errors name `robot.…`).
    pub fn robot(&self) -> Result<Robot, GenomeError> {
        match &self.robot {
            None => Ok(Robot::PROTOTYPE),
            Some(input) => input.resolve("robot."),
        }
    }
}

fn finite(field: &str, value: f64) -> Result<f64, GenomeError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(GenomeError::new(
            field,
            format!("must be a finite number, got {value}"),
        ))
    }
}

fn positive(field: &str, value: f64) -> Result<f64, GenomeError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(GenomeError::new(
            field,
            format!("must be greater than 0, got {value}"),
        ))
    }
}

/// Largest gear ratio the model accepts (beyond it n² overflows the step's arithmetic long
/// before it means anything physical).
pub const MAX_GEAR_RATIO: f64 = 1.0e6;

/// Largest ω·Δt of an SEA's spring–rotor oscillation the explicit Euler step is allowed.
/// Table V's extremes (n = 5, K = 500 N·m/rad) give 0.15; beyond ~1 the integration blows
/// up and reports fake jumps of tens of metres.
pub const MAX_OSCILLATION_STEP: f64 = 0.5;

/// ω·Δt of an SEA's spring–rotor oscillation, ω = √(K/(J·n²)): at most
/// [`MAX_OSCILLATION_STEP`] for a simulable SEA.
pub fn oscillation_step(stiffness: f64, ratio: f64, inertia: f64, dt: f64) -> f64 {
    (stiffness / (inertia * ratio * ratio)).sqrt() * dt
}

/// Reject an SEA whose spring and reflected rotor inertia oscillate too fast for Δt.
fn stable(
    field: &str,
    joint: &str,
    stiffness: f64,
    ratio: f64,
    inertia: f64,
    dt: f64,
) -> Result<(), GenomeError> {
    let step = oscillation_step(stiffness, ratio, inertia, dt);
    let omega = step / dt;
    if step <= MAX_OSCILLATION_STEP {
        Ok(())
    } else {
        Err(GenomeError::across(
            field,
            format!(
                "the {joint} SEA (stiffness {stiffness} N·m/rad, gear ratio {ratio}) oscillates at \
                 ω = {omega:.0} rad/s; ω·Δt = {step:.3} exceeds {MAX_OSCILLATION_STEP}, beyond \
                 what the Euler step Δt = {dt} s can simulate (stiffer springs need higher gear \
                 ratios, a smaller robot.dt or more rotor inertia)"
            ),
        ))
    }
}

impl Checked {
    /// The rules across the scalars ([`Scope::Leg`](super::Scope::Leg)): a hip SEA has a spring, and each SEA
    /// is stable at Δt.
    pub(crate) fn check_springs(&self, robot: &Robot) -> Result<(), GenomeError> {
        if self.rho == 1 && self.k_t <= 0.0 {
            return Err(GenomeError::across(
                "K_t",
                format!(
                    "must be greater than 0 when rho = 1 (hip SEA), got {}",
                    self.k_t
                ),
            ));
        }
        stable(
            "K_s",
            "knee",
            self.k_s,
            self.n_k,
            robot.knee_motor.inertia,
            robot.dt,
        )?;
        if self.rho == 1 {
            stable("K_t", "hip", self.k_t, self.n_h, self.hip.inertia, robot.dt)?;
        }
        Ok(())
    }
}

/// Most current steps per motor (time stamps; one more current): the bound of a problem's
/// `hip_steps`/`knee_steps` and of a genome's profile.
pub const MAX_PROFILE_STEPS: usize = 8;

/// A current profile sorted by time stamp, currents clipped to the amplifier limit.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Step times, s, ascending; `currents[j + 1]` applies from `times[j]` on.
    pub times: Vec<f64>,
    /// Commanded currents, A, already clipped to ±I_max; one more than `times`.
    pub currents: Vec<f64>,
}

impl Profile {
    /// The rules on each field of one motor's profile alone ([`Scope::Field`](super::Scope::Field)): counts,
    /// finite currents, time stamps in [0, the longest t_max]. A missing `currents` is the
    /// default single current.
    pub(crate) fn check_fields(
        name: &str,
        currents: Option<&[f64]>,
        times: &[f64],
    ) -> Result<(), GenomeError> {
        let currents = currents.unwrap_or(&[0.0]);
        if times.len() > MAX_PROFILE_STEPS {
            return Err(GenomeError::new(
                format!("t_{name}"),
                format!(
                    "has at most {MAX_PROFILE_STEPS} time stamps, got {}",
                    times.len()
                ),
            ));
        }
        if currents.len() > MAX_PROFILE_STEPS + 1 {
            return Err(GenomeError::new(
                format!("i_{name}"),
                format!(
                    "has at most {} currents, got {}",
                    MAX_PROFILE_STEPS + 1,
                    currents.len()
                ),
            ));
        }
        if currents.is_empty() {
            return Err(GenomeError::new(
                format!("i_{name}"),
                "needs at least one current (from t = 0)",
            ));
        }
        for (j, &current) in currents.iter().enumerate() {
            if !current.is_finite() {
                return Err(GenomeError::new(
                    format!("i_{name}[{j}]"),
                    format!("must be a finite number, got {current}"),
                ));
            }
        }
        for (j, &time) in times.iter().enumerate() {
            if !time.is_finite() {
                return Err(GenomeError::new(
                    format!("t_{name}[{j}]"),
                    format!("must be a finite number, got {time}"),
                ));
            }
            if !(0.0..=MAX_T_MAX).contains(&time) {
                return Err(GenomeError::new(
                    format!("t_{name}[{j}]"),
                    format!("must lie in [0, {MAX_T_MAX}] s (the longest t_max), got {time}"),
                ));
            }
        }
        Ok(())
    }

    /// Validate and sort one motor's profile. `name` is `h` or `k`.
    pub(crate) fn parse(
        name: &str,
        currents: Option<&[f64]>,
        times: &[f64],
        default_current: f64,
        i_max: f64,
        t_max: f64,
    ) -> Result<Profile, GenomeError> {
        // Field names are only built for an error: this runs once per GA evaluation.
        let default = [default_current];
        let currents = currents.unwrap_or(&default);
        Profile::check_fields(name, Some(currents), times)?;
        if currents.len() != times.len() + 1 {
            return Err(GenomeError::across(
                format!("i_{name}"),
                format!(
                    "needs exactly one more entry than t_{name}: got {} currents and {} time stamps",
                    currents.len(),
                    times.len()
                ),
            ));
        }
        if let Some((j, &time)) = times.iter().enumerate().find(|&(_, &time)| time > t_max) {
            return Err(GenomeError::across(
                format!("t_{name}[{j}]"),
                format!("must lie in [0, t_max = {t_max}] s, got {time}"),
            ));
        }
        // Sort the (stamp, current) pairs by stamp; each current moves with its stamp and
        // the sort is stable, so ties keep their order. i[0] always applies from t = 0.
        let mut steps: Vec<(f64, f64)> = times
            .iter()
            .copied()
            .zip(currents[1..].iter().copied())
            .collect();
        steps.sort_by(|a, b| a.0.total_cmp(&b.0));
        let clip = |i: f64| i.clamp(-i_max, i_max);
        let mut sorted_currents = Vec::with_capacity(currents.len());
        sorted_currents.push(clip(currents[0]));
        sorted_currents.extend(steps.iter().map(|&(_, i)| clip(i)));
        Ok(Profile {
            times: steps.iter().map(|&(t, _)| t).collect(),
            currents: sorted_currents,
        })
    }
}

/// Validated scalar parameters of a genome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Checked {
    pub y_b0: f64,
    pub x_f0: f64,
    pub rho: u8,
    pub n_h: f64,
    pub n_k: f64,
    pub k_t: f64,
    pub k_s: f64,
    pub hip: Motor,
}

impl Genome {
    /// Check every scalar field alone ([`Scope::Field`](super::Scope::Field)); the rules across them are
    /// [`Checked::check_springs`] and the leg's pose.
    pub(crate) fn check_scalars(&self, robot: &Robot) -> Result<Checked, GenomeError> {
        let y_b0 = positive("y_b0", self.y_b0)?;
        let x_f0 = finite("x_f0", self.x_f0)?;
        if self.rho > 1 {
            return Err(GenomeError::new(
                "rho",
                format!("must be 0 (rigid hip) or 1 (hip SEA), got {}", self.rho),
            ));
        }
        let n_h = positive("n_h", self.n_h)?;
        let n_k = positive("n_k", self.n_k)?;
        let k_s = positive("K_s", self.k_s)?;
        let k_t = finite("K_t", self.k_t)?;
        if k_t < 0.0 {
            return Err(GenomeError::new(
                "K_t",
                format!("must not be negative, got {k_t}"),
            ));
        }
        if n_h > MAX_GEAR_RATIO {
            return Err(GenomeError::new(
                "n_h",
                format!("must be at most {MAX_GEAR_RATIO:e}, got {n_h}"),
            ));
        }
        if n_k > MAX_GEAR_RATIO {
            return Err(GenomeError::new(
                "n_k",
                format!("must be at most {MAX_GEAR_RATIO:e}, got {n_k}"),
            ));
        }
        let hip = robot.hip(self.rho);
        Ok(Checked {
            y_b0,
            x_f0,
            rho: self.rho,
            n_h,
            n_k,
            k_t,
            k_s,
            hip,
        })
    }
}
