//! Physical constants of the prototype leg and its motors (`model-spec.md` §1).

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
/// Number of Euler steps that fit in `T_MAX` (the loop visits `k = 0..=STEPS`).
pub const STEPS: u32 = 15_000;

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

/// A brushless motor with its gearbox and amplifier (Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motor {
    /// Rotor and gearbox inertia, kg·m².
    pub inertia: f64,
    /// Rotor and gearbox damping, kg·m²/s.
    pub damping: f64,
    /// Forward gear efficiency η_f.
    pub eta_forward: f64,
    /// The η used when the gearbox is back-driven: 1/η_b with η_b = η_f/2, i.e. 2/η_f.
    pub eta_back: f64,
    /// Torque constant K = K_τ, N·m/A.
    pub torque_constant: f64,
    /// Winding resistance, Ω.
    pub resistance: f64,
    /// Amplifier current limit, A.
    pub i_max: f64,
}

impl Motor {
    /// Maxon EC 40: the knee motor, and the hip motor of a hip SEA (ρ = 1).
    pub const EC40: Motor = Motor {
        inertia: 9.44e-6,
        damping: 8.60e-6,
        eta_forward: 0.75,
        eta_back: 2.0 / 0.75,
        torque_constant: 0.043,
        resistance: 1.69,
        i_max: 12.0,
    };

    /// Maxon EC 32: the hip motor of the rigid ("direct-drive") hip (ρ = 0).
    pub const EC32: Motor = Motor {
        inertia: 3.00e-6,
        damping: 5.10e-6,
        eta_forward: 0.70,
        eta_back: 2.0 / 0.70,
        torque_constant: 0.040,
        resistance: 5.50,
        i_max: 7.5,
    };
}

/// The fixed, non-evolved physical parameters of the leg: the paper's prototype by default.
/// Tests and studies may change them (a heavier body, lossless gearboxes, …).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// Body mass lumped at the hip, kg.
    pub body_mass: f64,
    /// Knee motor.
    pub knee: Motor,
    /// Hip motor of the rigid hip (ρ = 0).
    pub hip_rigid: Motor,
    /// Hip motor of the hip SEA (ρ = 1).
    pub hip_sea: Motor,
}

impl Plant {
    /// The prototype of Table I: EC 40 at the knee, EC 32 at a rigid hip, EC 40 at a hip SEA.
    pub const PROTOTYPE: Plant = Plant {
        body_mass: M_B,
        knee: Motor::EC40,
        hip_rigid: Motor::EC32,
        hip_sea: Motor::EC40,
    };

    /// The hip motor for a given ρ.
    pub fn hip(&self, rho: u8) -> Motor {
        if rho == 1 {
            self.hip_sea
        } else {
            self.hip_rigid
        }
    }
}

impl Default for Plant {
    fn default() -> Self {
        Plant::PROTOTYPE
    }
}

/// Hip height at which the knee reaches its hard stop with the foot under the hip, m.
pub fn knee_stop_height() -> f64 {
    // Ψ = π − 2γ = Ψ_min  ⇒  γ = (π − Ψ_min)/2, y = 2l·cos γ.
    2.0 * L * ((std::f64::consts::PI - PSI_MIN) / 2.0).cos()
}
