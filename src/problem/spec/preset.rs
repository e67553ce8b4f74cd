//! The paper's problems by name: each a filled-in problem request that the user's fields
//! override.

use serde::{Deserialize, Serialize};

use super::request::{GeneRequest, ProblemRequest};
use super::{FOOT_RANGE, GEAR_RANGE, STIFFNESS_RANGE};

/// A named problem of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub enum Preset {
    /// Table III, Eq. 14: [y_b0, i_h0, i_k0], no profile steps, slip ignored.
    #[serde(rename = "crouch")]
    Crouch,
    /// Table IV, Eq. 15: one step per motor, slip ignored.
    #[serde(rename = "profile1")]
    Profile1,
    /// Section IV "Eliminating slip": φ2 + x_f0, slip enforced.
    #[serde(rename = "profile1-noslip", alias = "profile-noslip")]
    Profile1NoSlip,
    /// The same with four steps per motor.
    #[serde(rename = "profile4-noslip")]
    Profile4NoSlip,
    /// Tables V–VI, Eq. 16: [y_b0, ρ, n_h, n_k, K_t, K_s], full current from t = 0.
    #[serde(rename = "actuator")]
    Actuator,
}

impl Preset {
    /// Every preset, in paper order.
    pub const ALL: [Preset; 5] = [
        Preset::Crouch,
        Preset::Profile1,
        Preset::Profile1NoSlip,
        Preset::Profile4NoSlip,
        Preset::Actuator,
    ];

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Crouch => "crouch",
            Preset::Profile1 => "profile1",
            Preset::Profile1NoSlip => "profile1-noslip",
            Preset::Profile4NoSlip => "profile4-noslip",
            Preset::Actuator => "actuator",
        }
    }

    /// Parse a preset name (also the design's alias `profile-noslip`).
    pub fn parse(name: &str) -> Option<Preset> {
        match name {
            "profile-noslip" => Some(Preset::Profile1NoSlip),
            other => Preset::ALL.into_iter().find(|p| p.name() == other),
        }
    }

    /// The preset as a problem request: the base that user fields override.
    pub fn problem(self) -> ProblemRequest {
        let range = |r: [f64; 2]| GeneRequest::Range(r);
        let (steps, genes, enforce_slip, full_current) = match self {
            Preset::Crouch => (0, vec![], false, false),
            Preset::Profile1 => (1, vec![], false, false),
            Preset::Profile1NoSlip => (1, vec![("x_f0", range(FOOT_RANGE))], true, false),
            Preset::Profile4NoSlip => (4, vec![("x_f0", range(FOOT_RANGE))], true, false),
            Preset::Actuator => (
                0,
                vec![
                    ("rho", range([0.0, 1.0])),
                    ("n_h", range(GEAR_RANGE)),
                    ("n_k", range(GEAR_RANGE)),
                    ("K_t", range(STIFFNESS_RANGE)),
                    ("K_s", range(STIFFNESS_RANGE)),
                ],
                false,
                true,
            ),
        };
        ProblemRequest {
            kind: None,
            hip_steps: Some(steps),
            knee_steps: Some(steps),
            full_current: Some(full_current),
            enforce_slip: Some(enforce_slip),
            model: None,
            genes: genes
                .into_iter()
                .map(|(name, gene)| (name.to_string(), gene))
                .collect(),
        }
    }
}
