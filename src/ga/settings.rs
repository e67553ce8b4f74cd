//! GA settings: the paper's sizes and our documented defaults for the numbers it omits.

use serde::{Deserialize, Serialize};

/// Why GA settings are unusable. `field` is relative to the `ga` object of a job spec.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SettingsError {
    /// The field, e.g. `population`.
    pub field: String,
    /// The rule it breaks, with the value.
    pub message: String,
}

impl SettingsError {
    /// A new error about `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        SettingsError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Every number of the adaptive GA. The paper gives S, N and the trial count; the rates are
/// ours (tuned on the presets, see the README), and all of them are settable per job.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaSettings {
    /// Population size S (2–10 000).
    pub population: u32,
    /// Generations N per trial (1–10 000).
    pub generations: u32,
    /// Elite count χ, carried over unchanged (0 ≤ χ < S).
    pub elite: u32,
    /// Crossover fraction in exploration (p_c1 < p_c2 in the paper).
    pub p_c1: f64,
    /// Crossover fraction in exploitation.
    pub p_c2: f64,
    /// Per-gene mutation rate of uniform mutation in exploration (p_m1 > p_m2).
    pub p_m1: f64,
    /// Per-gene mutation rate of Gaussian mutation in exploitation.
    pub p_m2: f64,
    /// Diversity threshold γ_min (0 ≤ γ ≤ √d, d = number of free genes).
    pub gamma_min: f64,
    /// Initial Gaussian σ as a fraction of each gene's range (MATLAB's Scale).
    pub sigma_scale: f64,
    /// How much σ shrinks by the last generation (MATLAB's Shrink; 1 = linearly to 0).
    pub sigma_shrink: f64,
}

impl GaSettings {
    /// The paper's S = 150, N = 200 with our defaults for the rest; γ_min = 0.05·√d.
    ///
    /// The rates were chosen by a sweep on the `crouch`, `profile1` and `actuator` presets
    /// (4 trials × 60 generations × 60, seeds 1–8): σ = 0.5·range (closer to MATLAB's
    /// Scale 1) rarely found the actuator optimum next to its cliff; σ = 0.08·range with
    /// per-gene rates p_m1 = 0.6 > p_m2 = 0.5 found every preset's optimum within 2 %.
    pub fn paper(free_genes: usize) -> GaSettings {
        GaSettings {
            population: 150,
            generations: 200,
            elite: 2,
            p_c1: 0.5,
            p_c2: 0.8,
            p_m1: 0.6,
            p_m2: 0.5,
            gamma_min: Self::default_gamma_min(free_genes),
            sigma_scale: 0.08,
            sigma_shrink: 1.0,
        }
    }

    /// The default diversity threshold for `free_genes` genes: 0.05·√d. A uniform random
    /// population has γ ≈ 0.41·√d; 0.05·√d means the population has collapsed to a few
    /// percent of the box.
    pub fn default_gamma_min(free_genes: usize) -> f64 {
        0.05 * (free_genes.max(1) as f64).sqrt()
    }

    /// Check every bound; the error names the field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(2..=10_000).contains(&self.population) {
            return Err(SettingsError::new(
                "population",
                format!("must be between 2 and 10000, got {}", self.population),
            ));
        }
        if !(1..=10_000).contains(&self.generations) {
            return Err(SettingsError::new(
                "generations",
                format!("must be between 1 and 10000, got {}", self.generations),
            ));
        }
        if self.elite >= self.population {
            return Err(SettingsError::new(
                "elite",
                format!(
                    "must be smaller than the population ({}), got {}",
                    self.population, self.elite
                ),
            ));
        }
        for (field, value) in [
            ("p_c1", self.p_c1),
            ("p_c2", self.p_c2),
            ("p_m1", self.p_m1),
            ("p_m2", self.p_m2),
            ("sigma_shrink", self.sigma_shrink),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(SettingsError::new(
                    field,
                    format!("must be a number in [0, 1], got {value}"),
                ));
            }
        }
        if !(self.gamma_min.is_finite() && self.gamma_min >= 0.0) {
            return Err(SettingsError::new(
                "gamma_min",
                format!("must be a finite number >= 0, got {}", self.gamma_min),
            ));
        }
        if !(self.sigma_scale.is_finite() && self.sigma_scale > 0.0 && self.sigma_scale <= 10.0) {
            return Err(SettingsError::new(
                "sigma_scale",
                format!("must be a number in (0, 10], got {}", self.sigma_scale),
            ));
        }
        Ok(())
    }
}
