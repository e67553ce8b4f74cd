//! The `genes` map of a problem, typed gene by gene: a schema written by hand, and a class
//! schema per kind of gene with its bounds.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The `genes` map, typed gene by gene: each name's setting with the bounds that hold for
/// every robot (the robot's own — its leg length, its motors' I_max, its t_max — and lo < hi
/// are checked on submission and named in the 422). Written by hand: a derived map type
/// can give all names only one value schema.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct GenesDoc(pub BTreeMap<GeneName, GeneRequestDoc>);

impl GenesDoc {
    /// The JSON Schema of one gene's setting: a range of two numbers within `item`, or a
    /// fixed number within `fixed`.
    fn setting(
        item: serde_json::Value,
        fixed: serde_json::Value,
        description: &str,
    ) -> serde_json::Value {
        serde_json::json!({
            "description": description,
            "oneOf": [
                {
                    "type": "object",
                    "description": "Evolve in [lo, hi], lo < hi.",
                    "required": ["range"],
                    "additionalProperties": false,
                    "properties": {"range": {
                        "type": "array", "minItems": 2, "maxItems": 2, "items": item
                    }}
                },
                {
                    "type": "object",
                    "description": "Hold at this value.",
                    "required": ["fixed"],
                    "additionalProperties": false,
                    "properties": {"fixed": fixed}
                }
            ]
        })
    }

    /// The settings' schemas by class of gene, named for the document's components (each
    /// gene's property refers to its class's).
    fn classes() -> Vec<(&'static str, serde_json::Value)> {
        use serde_json::json;
        let longest_leg = 2.0 * crate::model::LINK_RANGE[1];
        let number = json!({"type": "number", "format": "double"});
        let height = json!({"type": "number", "format": "double",
            "exclusiveMinimum": 0.0, "exclusiveMaximum": longest_leg});
        let offset = json!({"type": "number", "format": "double",
            "exclusiveMinimum": -longest_leg, "exclusiveMaximum": longest_leg});
        let time = json!({"type": "number", "format": "double",
            "minimum": 0.0, "maximum": crate::model::MAX_T_MAX});
        let gear = json!({"type": "number", "format": "double",
            "exclusiveMinimum": 0.0, "maximum": crate::problem::spec::MAX_GEAR});
        let stiff = json!({"type": "number", "format": "double",
            "exclusiveMinimum": 0.0, "maximum": crate::problem::spec::MAX_STIFFNESS});
        let stiff_or_none = json!({"type": "number", "format": "double",
            "minimum": 0.0, "maximum": crate::problem::spec::MAX_STIFFNESS});
        let mut rho = Self::setting(
            json!({"type": "integer"}),
            json!({"type": "integer", "enum": [0, 1]}),
            "Hip type, 1: 0 rigid, 1 SEA; free only as the range [0, 1].",
        );
        // A free rho is the range [0, 1] exactly.
        rho["oneOf"][0]["properties"]["range"] = json!({"type": "array", "enum": [[0, 1]]});
        vec![
            (
                "GeneHeight",
                Self::setting(
                    height.clone(),
                    height,
                    "Initial hip height, m: above 0 and below the robot's l_t + l_s.",
                ),
            ),
            (
                "GeneOffset",
                Self::setting(
                    offset.clone(),
                    offset,
                    "Foot offset, m: within ±(l_t + l_s) of the robot.",
                ),
            ),
            (
                "GeneCurrent",
                Self::setting(
                    number.clone(),
                    number,
                    "Commanded current, A: |i| at most the motor's I_max.",
                ),
            ),
            (
                "GeneTime",
                Self::setting(
                    time.clone(),
                    time,
                    "Current step time, s: in [0, the robot's t_max], increasing along a motor.",
                ),
            ),
            ("GeneRho", rho),
            (
                "GeneGear",
                Self::setting(gear.clone(), gear, "Gear ratio, 1: in (0, 10000]."),
            ),
            (
                "GeneHipSpring",
                Self::setting(
                    stiff.clone(),
                    stiff_or_none,
                    "Hip spring, N·m/rad: in (0, 100000] when free or when rho may be 1.",
                ),
            ),
            (
                "GeneKneeSpring",
                Self::setting(
                    stiff.clone(),
                    stiff,
                    "Knee spring, N·m/rad: in (0, 100000].",
                ),
            ),
        ]
    }

    /// The class (a name of [`GenesDoc::classes`]) of a gene's setting.
    fn class(name: GeneName) -> &'static str {
        match name.as_str() {
            "y_b0" => "GeneHeight",
            "x_f0" => "GeneOffset",
            "rho" => "GeneRho",
            "n_h" | "n_k" => "GeneGear",
            "K_t" => "GeneHipSpring",
            "K_s" => "GeneKneeSpring",
            t if t.starts_with("t_") => "GeneTime",
            _ => "GeneCurrent",
        }
    }

    /// The class schemas as the document's components.
    pub fn components() -> Vec<(
        String,
        utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>,
    )> {
        Self::classes()
            .into_iter()
            .filter_map(|(name, json)| Some((name.to_string(), serde_json::from_value(json).ok()?)))
            .collect()
    }

    /// The whole map's schema as JSON.
    fn json() -> serde_json::Value {
        let properties: serde_json::Map<String, serde_json::Value> = GeneName::ALL
            .iter()
            .map(|&name| {
                let target = format!("#/components/schemas/{}", Self::class(name));
                (
                    name.as_str().to_string(),
                    serde_json::json!({"$ref": target}),
                )
            })
            .collect();
        serde_json::json!({
            "type": "object",
            "description": "Parameter settings by gene name; the group keys `i_h`, `t_h`, `i_k`, \
                `t_k` set every step of a motor at once, a named step overrides its group. A \
                step gene beyond the problem's steps is refused. Ranges must lie within the \
                robot's physics: |i_h| ≤ 7.5 A at the prototype's rigid hip (12 A when ρ may \
                be 1), |i_k| ≤ 12 A, 0 < y_b0 < 0.2794 m.",
            "additionalProperties": false,
            "properties": properties,
        })
    }
}

impl utoipa::PartialSchema for GenesDoc {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        // The JSON above is a fixed, well-formed schema (a test reads it back); should it
        // ever fail to convert, the document says only "an object" rather than panic.
        serde_json::from_value(Self::json()).unwrap_or_else(|_| {
            utoipa::openapi::schema::ObjectBuilder::new()
                .schema_type(utoipa::openapi::schema::Type::Object)
                .into()
        })
    }
}

impl ToSchema for GenesDoc {
    fn name() -> std::borrow::Cow<'static, str> {
        "Genes".into()
    }
}

/// A parameter's setting: evolve it in a range, or hold it fixed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
#[schema(as = GeneRequest)]
pub enum GeneRequestDoc {
    /// Evolve in [lo, hi].
    Range(GeneRange),
    /// Hold at this value.
    Fixed(GeneFixed),
}

/// `{"range": [lo, hi]}`, lo ≤ hi, both finite, in the gene's unit.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GeneRange {
    /// [lo, hi].
    #[schema(min_items = 2, max_items = 2)]
    pub range: Vec<f64>,
}

/// `{"fixed": value}`, finite, in the gene's unit.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GeneFixed {
    /// The value.
    pub fixed: f64,
}

/// The name of a gene, or of a group of genes (`i_h`, `t_h`, `i_k`, `t_k`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, ToSchema)]
#[allow(non_camel_case_types, missing_docs)]
pub enum GeneName {
    y_b0,
    x_f0,
    i_h,
    t_h,
    i_k,
    t_k,
    i_h0,
    i_h1,
    i_h2,
    i_h3,
    i_h4,
    i_h5,
    i_h6,
    i_h7,
    i_h8,
    t_h1,
    t_h2,
    t_h3,
    t_h4,
    t_h5,
    t_h6,
    t_h7,
    t_h8,
    i_k0,
    i_k1,
    i_k2,
    i_k3,
    i_k4,
    i_k5,
    i_k6,
    i_k7,
    i_k8,
    t_k1,
    t_k2,
    t_k3,
    t_k4,
    t_k5,
    t_k6,
    t_k7,
    t_k8,
    rho,
    n_h,
    n_k,
    K_t,
    K_s,
}

impl GeneName {
    /// Every name, in the document's order.
    pub const ALL: [GeneName; 45] = [
        GeneName::y_b0,
        GeneName::x_f0,
        GeneName::i_h,
        GeneName::t_h,
        GeneName::i_k,
        GeneName::t_k,
        GeneName::i_h0,
        GeneName::i_h1,
        GeneName::i_h2,
        GeneName::i_h3,
        GeneName::i_h4,
        GeneName::i_h5,
        GeneName::i_h6,
        GeneName::i_h7,
        GeneName::i_h8,
        GeneName::t_h1,
        GeneName::t_h2,
        GeneName::t_h3,
        GeneName::t_h4,
        GeneName::t_h5,
        GeneName::t_h6,
        GeneName::t_h7,
        GeneName::t_h8,
        GeneName::i_k0,
        GeneName::i_k1,
        GeneName::i_k2,
        GeneName::i_k3,
        GeneName::i_k4,
        GeneName::i_k5,
        GeneName::i_k6,
        GeneName::i_k7,
        GeneName::i_k8,
        GeneName::t_k1,
        GeneName::t_k2,
        GeneName::t_k3,
        GeneName::t_k4,
        GeneName::t_k5,
        GeneName::t_k6,
        GeneName::t_k7,
        GeneName::t_k8,
        GeneName::rho,
        GeneName::n_h,
        GeneName::n_k,
        GeneName::K_t,
        GeneName::K_s,
    ];

    /// The name as JSON writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            GeneName::y_b0 => "y_b0",
            GeneName::x_f0 => "x_f0",
            GeneName::i_h => "i_h",
            GeneName::t_h => "t_h",
            GeneName::i_k => "i_k",
            GeneName::t_k => "t_k",
            GeneName::i_h0 => "i_h0",
            GeneName::i_h1 => "i_h1",
            GeneName::i_h2 => "i_h2",
            GeneName::i_h3 => "i_h3",
            GeneName::i_h4 => "i_h4",
            GeneName::i_h5 => "i_h5",
            GeneName::i_h6 => "i_h6",
            GeneName::i_h7 => "i_h7",
            GeneName::i_h8 => "i_h8",
            GeneName::t_h1 => "t_h1",
            GeneName::t_h2 => "t_h2",
            GeneName::t_h3 => "t_h3",
            GeneName::t_h4 => "t_h4",
            GeneName::t_h5 => "t_h5",
            GeneName::t_h6 => "t_h6",
            GeneName::t_h7 => "t_h7",
            GeneName::t_h8 => "t_h8",
            GeneName::i_k0 => "i_k0",
            GeneName::i_k1 => "i_k1",
            GeneName::i_k2 => "i_k2",
            GeneName::i_k3 => "i_k3",
            GeneName::i_k4 => "i_k4",
            GeneName::i_k5 => "i_k5",
            GeneName::i_k6 => "i_k6",
            GeneName::i_k7 => "i_k7",
            GeneName::i_k8 => "i_k8",
            GeneName::t_k1 => "t_k1",
            GeneName::t_k2 => "t_k2",
            GeneName::t_k3 => "t_k3",
            GeneName::t_k4 => "t_k4",
            GeneName::t_k5 => "t_k5",
            GeneName::t_k6 => "t_k6",
            GeneName::t_k7 => "t_k7",
            GeneName::t_k8 => "t_k8",
            GeneName::rho => "rho",
            GeneName::n_h => "n_h",
            GeneName::n_k => "n_k",
            GeneName::K_t => "K_t",
            GeneName::K_s => "K_s",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-written genes schema is a well-formed schema (not the fallback), names every
    /// gene, refers each to a class schema that converts too, and states the
    /// robot-independent bounds.
    #[test]
    fn the_genes_schema_reads_back_with_every_gene() {
        let json = GenesDoc::json();
        let schema: Result<utoipa::openapi::schema::Schema, _> =
            serde_json::from_value(json.clone());
        let error = schema.as_ref().err().map(ToString::to_string);
        assert!(schema.is_ok(), "{error:?}");
        let back = serde_json::to_value(schema.ok()).unwrap_or_default();
        let classes = GenesDoc::classes();
        assert_eq!(GenesDoc::components().len(), classes.len());
        for name in GeneName::ALL {
            let target = &back["properties"][name.as_str()]["$ref"];
            let class = GenesDoc::class(name);
            assert_eq!(
                *target,
                format!("#/components/schemas/{class}"),
                "{}",
                name.as_str()
            );
            assert!(classes.iter().any(|(c, _)| *c == class));
        }
        let height = &classes[0];
        assert_eq!(height.0, "GeneHeight");
        let fixed = &height.1["oneOf"][1]["properties"]["fixed"];
        assert_eq!(fixed["exclusiveMinimum"], 0.0, "{fixed}");
        assert_eq!(back["additionalProperties"], false);
    }
}
