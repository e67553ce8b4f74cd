//! The OpenAPI schema of the robot object (`model::RobotInput` on the wire): every field with
//! its unit and bounds, for `wire.rs`'s job request and genome. The model's types stay free of
//! HTTP; this module only describes them.

#![allow(
    clippy::approx_constant,
    reason = "utoipa's bounds take literals: π to the digits the document prints"
)]

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The leg's constants (Table I and `docs/model.md`, "The robot"). Every field is optional:
/// the missing ones are the prototype's (`evojump robot` prints them all). Unknown fields are
/// refused. Angles in radians.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Robot)]
pub struct RobotWire {
    /// Body mass lumped at the hip, kg (> 0; prototype 4.019).
    #[schema(exclusive_minimum = 0.0)]
    m_b: Option<f64>,
    /// Thigh length hip–knee, m, in [0.01, 10] (prototype 0.1397).
    #[schema(minimum = 0.01, maximum = 10.0)]
    l_t: Option<f64>,
    /// Shank length knee–foot, m, in [0.01, 10] (prototype 0.1397).
    #[schema(minimum = 0.01, maximum = 10.0)]
    l_s: Option<f64>,
    /// Amplifier supply voltage, V (> 0; prototype 48).
    #[serde(rename = "V_max")]
    #[schema(exclusive_minimum = 0.0)]
    v_max: Option<f64>,
    /// Static friction coefficient of the foot, for the slip test (≥ 0; prototype 0.51).
    #[schema(minimum = 0.0)]
    mu: Option<f64>,
    /// Knee hard stop: the smallest interior knee angle Ψ_min, rad, in [0, π) (prototype
    /// 50.5° = 0.8814).
    #[schema(minimum = 0.0, exclusive_maximum = 3.141592653589793)]
    psi_min: Option<f64>,
    /// Largest thigh angle θ_max, rad, in (0, π] (prototype 70.5° = 1.2305).
    #[schema(exclusive_minimum = 0.0, maximum = 3.141592653589793)]
    theta_max: Option<f64>,
    /// Smallest shank angle θ_min, rad, in [−π, 0) (prototype −70.5°).
    #[schema(minimum = -3.141592653589793, exclusive_maximum = 0.0)]
    theta_min: Option<f64>,
    /// The knee motor (prototype EC40).
    knee_motor: Option<MotorWire>,
    /// The hip motor of the rigid hip, ρ = 0 (prototype EC32).
    hip_motor: Option<MotorWire>,
    /// The hip motor of the hip SEA, ρ = 1 (prototype EC40).
    hip_sea_motor: Option<MotorWire>,
    /// Euler integration step Δt, s, in [1e-6, 1e-3] (prototype 1e-4). An SEA whose
    /// ω·Δt = √(K/(J·n²))·Δt exceeds 0.5 is refused.
    #[schema(minimum = 1.0e-6, maximum = 1.0e-3)]
    dt: Option<f64>,
    /// Longest simulated stance t_max, s, in [0.001, 10] (prototype 1.5): at least the
    /// longest Δt. Current time stamps must lie in [0, t_max].
    #[schema(minimum = 0.001, maximum = 10.0)]
    t_max: Option<f64>,
    /// The amplifier regenerates: braking power returns to the battery, so `energy_elec`
    /// sums the armature power P instead of max(P, 0) (default false).
    regeneration: Option<bool>,
}

/// A motor: `"EC40"`, `"EC32"`, or its numbers (any subset; the rest from the prototype's
/// motor in that place).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
#[schema(as = Motor)]
pub enum MotorWire {
    /// A motor of Table I by name.
    Named(MotorNameWire),
    /// The motor's numbers.
    Fields(MotorFieldsWire),
}

/// A motor of Table I.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[schema(as = MotorName)]
pub enum MotorNameWire {
    /// Maxon EC 40: J 9.44e-6 kg·m², B 8.6e-6 kg·m²/s, η_f 0.75, η_b 0.375, K 0.043 N·m/A,
    /// R 1.69 Ω, I_max 12 A.
    EC40,
    /// Maxon EC 32: J 3.0e-6 kg·m², B 5.1e-6 kg·m²/s, η_f 0.70, η_b 0.35, K 0.040 N·m/A,
    /// R 5.5 Ω, I_max 7.5 A.
    EC32,
}

/// A motor with its gearbox and amplifier, by its numbers.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = MotorFields)]
pub struct MotorFieldsWire {
    /// Rotor and gearbox inertia, kg·m² (> 0).
    #[serde(rename = "J")]
    #[schema(exclusive_minimum = 0.0)]
    j: Option<f64>,
    /// Rotor and gearbox viscous damping, kg·m²/s (≥ 0).
    #[serde(rename = "B")]
    #[schema(minimum = 0.0)]
    b: Option<f64>,
    /// Forward gear efficiency η_f, in (0, 1].
    #[schema(exclusive_minimum = 0.0, maximum = 1.0)]
    eta_f: Option<f64>,
    /// Back-drive efficiency η_b of the gearbox, in (0, 1]: a back-driven gearbox uses
    /// η = 1/η_b (the prototype: η_f/2).
    #[schema(exclusive_minimum = 0.0, maximum = 1.0)]
    eta_b: Option<f64>,
    /// Torque constant K = K_τ, N·m/A (> 0).
    #[serde(rename = "K")]
    #[schema(exclusive_minimum = 0.0)]
    k: Option<f64>,
    /// Winding resistance, Ω (> 0).
    #[serde(rename = "R")]
    #[schema(exclusive_minimum = 0.0)]
    r: Option<f64>,
    /// Amplifier current limit, A (> 0). Gene ranges of this motor's currents must lie in
    /// [−I_max, I_max]; the default ranges scale Table II's by I_max.
    #[serde(rename = "I_max")]
    #[schema(exclusive_minimum = 0.0)]
    i_max: Option<f64>,
}
