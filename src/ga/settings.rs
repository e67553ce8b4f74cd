//! GA settings: the paper's sizes and our documented defaults for the numbers it omits.

use serde::{Deserialize, Serialize};

use super::GeneBounds;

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
/// ours (tuned on the presets, `docs/optimisers.md`), and all of them are settable per job.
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
    /// The paper's S = 150, N = 200 with our defaults for the rest: γ_min = 0.05·√d,
    /// σ = 0.08·range (smaller than MATLAB's Scale 1, which steps over the actuator
    /// optimum's cliff) and per-gene rates p_m1 = 0.6 > p_m2 = 0.5, chosen by a sweep on
    /// the presets (`docs/optimisers.md`).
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
        check_count("population", self.population, 2, 10_000)?;
        check_count("generations", self.generations, 1, 10_000)?;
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

/// Check the budget of DE, CMA-ES or MAP-Elites (`name` in the message): 4–10 000 per
/// generation, 1–10 000 generations.
pub(super) fn check_budget(
    population: u32,
    generations: u32,
    name: &str,
) -> Result<(), SettingsError> {
    if !(4..=10_000).contains(&population) {
        return Err(SettingsError::new(
            "population",
            format!("must be between 4 and 10000 for {name}, got {population}"),
        ));
    }
    check_count("generations", generations, 1, 10_000)
}

/// Check differential variation's F ∈ (0, 2] and CR ∈ [0, 1] (DE and MAP-Elites).
pub(super) fn check_differential(f: f64, cr: f64) -> Result<(), SettingsError> {
    if !(f > 0.0 && f <= 2.0) {
        return Err(SettingsError::new(
            "f",
            format!("must be in (0, 2], got {f}"),
        ));
    }
    check_fraction("cr", cr)
}

/// Check a count: `field` in `lo..=hi`.
pub(super) fn check_count(field: &str, value: u32, lo: u32, hi: u32) -> Result<(), SettingsError> {
    if !(lo..=hi).contains(&value) {
        return Err(SettingsError::new(
            field,
            format!("must be between {lo} and {hi}, got {value}"),
        ));
    }
    Ok(())
}

/// Check a fraction: `field` in [0, 1].
pub(super) fn check_fraction(field: &str, value: f64) -> Result<(), SettingsError> {
    if !(0.0..=1.0).contains(&value) {
        return Err(SettingsError::new(
            field,
            format!("must be in [0, 1], got {value}"),
        ));
    }
    Ok(())
}

/// Check a gene box: at least one gene, each with finite lo ≤ hi.
pub(super) fn check_genes(genes: &[GeneBounds]) -> Result<(), SettingsError> {
    if genes.is_empty() {
        return Err(SettingsError::new(
            "genes",
            "at least one free gene is needed",
        ));
    }
    for (index, gene) in genes.iter().enumerate() {
        if !(gene.lo.is_finite() && gene.hi.is_finite() && gene.lo <= gene.hi) {
            return Err(SettingsError::new(
                format!("genes[{index}]"),
                format!("needs finite lo <= hi, got [{}, {}]", gene.lo, gene.hi),
            ));
        }
    }
    Ok(())
}
