//! Typed query strings. Each route's parameters are one struct (serde for the parser, utoipa's
//! `IntoParams` for the document), read by [`ApiQuery`]; a value that does not parse, or
//! breaks its rule, answers 422 in the one error shape, naming the parameter and its rule.
//!
//! The query string is read as axum's `Query<HashMap<…>>` reads it (a repeated parameter's
//! last value counts, unknown parameters are ignored), and its parameters are parsed in the
//! order the struct declares them, so that of two bad values the same one is always named.

use std::collections::HashMap;
use std::fmt::Display;
use std::marker::PhantomData;

use axum::extract::{FromRequestParts, Query};
use axum::http::request::Parts;
use serde::Deserialize;
use serde::de::value::{Error as ValueError, MapDeserializer, StringDeserializer};
use serde::de::{self, DeserializeOwned, IntoDeserializer, Visitor};
use utoipa::IntoParams;

use super::error::ApiError;
use crate::problem::objective;

/// A query string parsed into `T`.
#[derive(Debug, Clone)]
pub(crate) struct ApiQuery<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiQuery<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, ApiError> {
        let Query(values) = Query::<HashMap<String, String>>::try_from_uri(&parts.uri)
            .map_err(|rejection| ApiError::invalid("query", rejection.body_text()))?;
        parse(values).map(ApiQuery)
    }
}

/// `T` from the query's values, or 422 naming the first parameter (in `T`'s order) whose
/// value does not parse.
fn parse<T: DeserializeOwned>(values: HashMap<String, String>) -> Result<T, ApiError> {
    let texts = values.clone();
    serde_path_to_error::deserialize(Values(values)).map_err(|error| {
        let name = error.path().to_string();
        let text = texts.get(&name).map_or("", String::as_str);
        ApiError::invalid(name.clone(), malformed(&name, text))
    })
}

/// What each query parameter must be, for the messages of the values that break it.
fn rule(name: &str) -> &'static str {
    match name {
        "limit" => "an integer from 1 to 500",
        "offset" | "after" => "a non-negative integer",
        "jumps" => "an integer from 1 to 1000000",
        // From 1 Wh/kg (below any battery's) on, so that the mass stays finite.
        "specific_energy" => "a number of Wh/kg in [1, 1000]",
        "stride" => "an integer from 1 to 1000",
        "fraction" => "a number in (0, 1]",
        _ => "valid",
    }
}

/// The message for a value of `name` that does not parse.
fn malformed(name: &str, text: &str) -> String {
    match name {
        "status" => {
            format!("status must be one of queued, running, done, cancelled, failed; got {text:?}")
        }
        _ => format!("{name} must be {}, got {text:?}", rule(name)),
    }
}

/// 422: the value of `name` parsed but breaks its rule.
pub(crate) fn out_of_range(name: &str, value: impl Display) -> ApiError {
    ApiError::invalid(name, format!("{name} must be {}, got {value}", rule(name)))
}

/// The battery estimate's parameters: `jumps` (1 – 10⁶, default 100) and `specific_energy`
/// (Wh/kg, in [1, 1000], default 150).
pub(crate) fn battery(
    jumps: Option<u32>,
    specific_energy: Option<f64>,
) -> Result<(u32, f64), ApiError> {
    let jumps = jumps.unwrap_or(objective::DEFAULT_JUMPS);
    if !(1..=1_000_000).contains(&jumps) {
        return Err(out_of_range("jumps", jumps));
    }
    let specific = specific_energy.unwrap_or(objective::DEFAULT_SPECIFIC_ENERGY);
    if !(1.0..=1000.0).contains(&specific) {
        return Err(out_of_range("specific_energy", specific));
    }
    Ok((jumps, specific))
}

/// A trajectory's `stride`, 1 to 1000 (default 10). The sample limit is checked once the
/// robot, and so the number of steps, is known.
pub(crate) fn stride(stride: Option<u32>) -> Result<u32, ApiError> {
    stride_in_range(stride.unwrap_or(10))
}

/// `stride` if it is from 1 to 1000.
pub(crate) fn stride_in_range(stride: u32) -> Result<u32, ApiError> {
    if !(1..=1000).contains(&stride) {
        return Err(out_of_range("stride", stride));
    }
    Ok(stride)
}

/// The battery estimate's query (`/best`, `/pareto`).
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct BatteryQuery {
    /// jumps the battery estimate supplies (default 100)
    #[param(minimum = 1, maximum = 1000000)]
    jumps: Option<u32>,
    /// the battery's specific energy, Wh/kg, in [1, 1000] (default 150)
    #[param(minimum = 1, maximum = 1000)]
    specific_energy: Option<f64>,
}

impl BatteryQuery {
    /// The jumps and the specific energy, each in its range.
    pub(crate) fn battery(&self) -> Result<(u32, f64), ApiError> {
        battery(self.jumps, self.specific_energy)
    }
}

/// A trajectory's query (a best jump's, a trial's).
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct StrideQuery {
    /// steps between samples, in [1, 1000] (default 10); the robot's steps (t_max / Δt, 15 000 on the prototype) / stride + 2 must not exceed max_trajectory_samples, else 403 (8000 by default: stride ≥ 2 on the prototype)
    #[param(minimum = 1, maximum = 1000)]
    stride: Option<u32>,
}

impl StrideQuery {
    /// The stride, from 1 to 1000.
    pub(crate) fn stride(&self) -> Result<u32, ApiError> {
        stride(self.stride)
    }
}

/// The query's values as a serde deserializer: a struct takes its fields in declared order.
struct Values(HashMap<String, String>);

impl<'de> de::Deserializer<'de> for Values {
    type Error = ValueError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, ValueError> {
        visitor.visit_map(MapDeserializer::new(
            self.0
                .into_iter()
                .map(|(name, text)| (name, Text::new(text))),
        ))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, ValueError> {
        let mut values = self.0;
        let ordered = fields
            .iter()
            .filter_map(|field| values.remove_entry(*field))
            .map(|(name, text)| (name, Text::new(text)));
        visitor.visit_map(MapDeserializer::new(ordered))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// One query value: a string that numbers are parsed from (as `str::parse` parses them).
struct Text<E> {
    text: String,
    error: PhantomData<E>,
}

impl<E> Text<E> {
    fn new(text: String) -> Text<E> {
        Text {
            text,
            error: PhantomData,
        }
    }

    fn number<T: std::str::FromStr>(&self) -> Result<T, E>
    where
        E: de::Error,
    {
        self.text
            .parse()
            .map_err(|_| E::custom(format!("not a number: {:?}", self.text)))
    }
}

impl<'de, E: de::Error> IntoDeserializer<'de, E> for Text<E> {
    type Deserializer = Text<E>;

    fn into_deserializer(self) -> Text<E> {
        self
    }
}

/// `deserialize_…` methods that parse the text as a number of their type.
macro_rules! numbers {
    ($($method:ident => $visit:ident: $type:ty),* $(,)?) => {
        $(
            fn $method<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, E> {
                visitor.$visit(self.number::<$type>()?)
            }
        )*
    };
}

impl<'de, E: de::Error> de::Deserializer<'de> for Text<E> {
    type Error = E;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, E> {
        visitor.visit_string(self.text)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, E> {
        visitor.visit_some(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, E> {
        StringDeserializer::<E>::new(self.text).deserialize_enum(name, variants, visitor)
    }

    numbers! {
        deserialize_u8 => visit_u8: u8,
        deserialize_u16 => visit_u16: u16,
        deserialize_u32 => visit_u32: u32,
        deserialize_u64 => visit_u64: u64,
        deserialize_i8 => visit_i8: i8,
        deserialize_i16 => visit_i16: i16,
        deserialize_i32 => visit_i32: i32,
        deserialize_i64 => visit_i64: i64,
        deserialize_f32 => visit_f32: f32,
        deserialize_f64 => visit_f64: f64,
        deserialize_bool => visit_bool: bool,
    }

    serde::forward_to_deserialize_any! {
        i128 u128 char str string bytes byte_buf unit unit_struct newtype_struct seq tuple
        tuple_struct map struct identifier ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct Sample {
        limit: Option<u32>,
        fraction: Option<f64>,
        status: Option<crate::store::JobStatus>,
    }

    type Parsed = (Option<u32>, Option<f64>, Option<crate::store::JobStatus>);

    fn check(query: &[(&str, &str)], expected: Result<Parsed, &str>) {
        let values = query
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let got = parse::<Sample>(values);
        match (got, expected) {
            (Ok(sample), Ok(expected)) => {
                assert_eq!((sample.limit, sample.fraction, sample.status), expected);
            }
            (Err(error), Err(message)) => assert_eq!(error.to_string(), message),
            (got, expected) => panic!("{query:?}: got {got:?}, expected {expected:?}"),
        }
    }

    #[test]
    fn values_parse_as_their_types_and_a_bad_one_is_named_with_its_rule() {
        check(&[], Ok((None, None, None)));
        check(
            &[("limit", "7"), ("fraction", "0.5"), ("status", "done")],
            Ok((Some(7), Some(0.5), Some(crate::store::JobStatus::Done))),
        );
        check(&[("unknown", "x")], Ok((None, None, None)));
        check(
            &[("limit", "-5")],
            Err(r#"limit must be an integer from 1 to 500, got "-5""#),
        );
        check(
            &[("fraction", "")],
            Err(r#"fraction must be a number in (0, 1], got """#),
        );
        check(
            &[("status", "nope")],
            Err(r#"status must be one of queued, running, done, cancelled, failed; got "nope""#),
        );
    }

    #[test]
    fn of_two_bad_values_the_first_declared_is_named() {
        for _ in 0..20 {
            check(
                &[("status", "x"), ("fraction", "y"), ("limit", "z")],
                Err(r#"limit must be an integer from 1 to 500, got "z""#),
            );
        }
    }
}
