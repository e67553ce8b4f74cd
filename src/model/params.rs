//! Physical constants of the prototype leg (Table I), from which [`super::Robot::PROTOTYPE`]
//! is built, and the model's fixed numerical thresholds.

/// Gravitational acceleration, m/s².
pub const G: f64 = 9.81;
/// Whole-leg mass lumped at the hip, kg.
pub const M_B: f64 = 4.019;
/// Thigh and shank length, m.
pub const L: f64 = 0.1397;
/// Amplifier supply voltage, V.
pub const V_MAX: f64 = 48.0;
/// Static friction coefficient of the foot (slip test only).
pub const MU: f64 = 0.51;
/// Knee hard stop: smallest interior knee angle, rad (50.5°).
pub const PSI_MIN: f64 = 50.5 * std::f64::consts::PI / 180.0;
/// Largest thigh angle before the knee pulley meets the body, rad (+70.5°).
pub const THETA_MAX: f64 = 70.5 * std::f64::consts::PI / 180.0;
/// Smallest shank angle before the knee pulley meets the ground, rad (−70.5°).
pub const THETA_MIN: f64 = -70.5 * std::f64::consts::PI / 180.0;

/// Integration step, s (the paper's 0.1 ms).
pub const DT: f64 = 1.0e-4;
/// Longest simulated stance, s.
pub const T_MAX: f64 = 1.5;
/// Lower bound of the valid `c = d/2l`: below it the leg has collapsed.
pub const C_COLLAPSE: f64 = 1.0e-3;
/// Upper bound of the valid `c = d/2l`: at or above it the leg is fully extended.
pub const C_EXTENDED: f64 = 1.0 - 1.0e-4;

/// Prototype hip gear ratio.
pub const N_H_PROTOTYPE: f64 = 33.0;
/// Prototype knee gear ratio.
pub const N_K_PROTOTYPE: f64 = 66.0;
/// Prototype knee spring stiffness, N·m/rad.
pub const K_S_PROTOTYPE: f64 = 16.54;
