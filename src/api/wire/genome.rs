//! The genome of the model on the wire, and the `POST /simulate` body.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The model variant (`docs/model.md` §9).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum VariantName {
    /// The corrected equations.
    Default,
    /// The equations as printed in the paper.
    AsPrinted,
}

/// A current step's time stamp, s: in [0, 10] (the longest t_max) here, and at most the
/// robot's t_max for the leg to simulate.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TimeStampDoc(pub f64);

impl utoipa::PartialSchema for TimeStampDoc {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{KnownFormat, ObjectBuilder, SchemaFormat, Type};
        ObjectBuilder::new()
            .schema_type(Type::Number)
            .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
            .minimum(Some(0.0))
            .maximum(Some(crate::model::MAX_T_MAX))
            .into()
    }
}

impl ToSchema for TimeStampDoc {
    fn name() -> std::borrow::Cow<'static, str> {
        "TimeStamp".into()
    }
}

/// One genome of the model (`docs/model.md` §2), SI units. A missing `i_h`/`i_k` is full
/// extending current from t = 0. Rules across fields, which this schema cannot state, are
/// the model's verdict, not a malformed request: `i_h` has one more entry than `t_h` (and
/// `i_k` than `t_k`), every time stamp is at most the robot's t_max, `K_t` > 0 when
/// `rho` = 1, the leg can stand at (x_f0, y_b0) and each SEA is stable at Δt.
/// `POST /simulate` answers such a genome with 200 and `rejected` (the rule and its field);
/// a search scores it 0.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Genome)]
pub struct GenomeDoc {
    /// Initial hip height, m: the leg must be neither collapsed nor extended,
    /// |l_t − l_s| + 10⁻³·(l_t + l_s) < √(x_f0² + y_b0²) < (1 − 10⁻⁴)·(l_t + l_s), on the
    /// prototype (l_t = l_s = 0.1397 m) 0.0002794 < y_b0 < 0.27937206 at x_f0 = 0.
    #[schema(exclusive_minimum = 0.0)]
    pub y_b0: f64,
    /// Foot position relative to the hip, m (default 0: under the hip); see y_b0.
    #[serde(default)]
    pub x_f0: f64,
    /// Hip current profile, A: `i_h[0]` from t = 0, `i_h[j]` from `t_h[j−1]` on.
    #[schema(min_items = 1, max_items = 9)]
    pub i_h: Option<Vec<f64>>,
    /// Hip time stamps, s, each in [0, t_max] (1.5 s on the prototype).
    #[serde(default)]
    #[schema(max_items = 8)]
    pub t_h: Vec<TimeStampDoc>,
    /// Knee current profile, A.
    #[schema(min_items = 1, max_items = 9)]
    pub i_k: Option<Vec<f64>>,
    /// Knee time stamps, s, each in [0, t_max].
    #[serde(default)]
    #[schema(max_items = 8)]
    pub t_k: Vec<TimeStampDoc>,
    /// 1 = SEA at the hip (EC 40 motor, 12 A amplifier), 0 = rigid hip (EC 32).
    #[serde(default)]
    #[schema(minimum = 0, maximum = 1)]
    pub rho: u8,
    /// Hip gear ratio (default 33).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0, maximum = 1.0e6)]
    pub n_h: f64,
    /// Knee gear ratio (default 66).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0, maximum = 1.0e6)]
    pub n_k: f64,
    /// Hip SEA spring stiffness, N·m/rad (> 0 when rho = 1; default 0).
    #[serde(default, rename = "K_t")]
    #[schema(minimum = 0.0)]
    pub k_t: f64,
    /// Knee SEA spring stiffness, N·m/rad (default 16.54).
    #[serde(default, rename = "K_s")]
    #[schema(exclusive_minimum = 0.0)]
    pub k_s: f64,
    /// The robot this genome is simulated on (any subset of its fields, the rest from the
    /// prototype; default the prototype).
    pub robot: Option<crate::api::robot::RobotWire>,
}

/// `POST /simulate` body.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = SimulateRequest)]
pub struct SimulateRequestDoc {
    /// The genome.
    pub genome: GenomeDoc,
    /// Model variant (default `default`).
    pub model: Option<VariantName>,
    /// Multiply the fitness by f1 (default false).
    #[serde(default)]
    pub enforce_slip: bool,
    /// Also return the time series (default false).
    #[serde(default)]
    pub trajectory: bool,
    /// Steps between samples (default 10); the robot's steps (t_max / Δt, 15 000 on the
    /// prototype) / stride + 2 must not exceed the server's `max_trajectory_samples`, else
    /// 403 (8000 by default: stride ≥ 2 on the prototype).
    #[schema(minimum = 1, maximum = 1000)]
    pub stride: Option<u32>,
}
