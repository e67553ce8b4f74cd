//! JSON input with the failing field named: the one parser every edge (CLI, API) uses.

use std::marker::PhantomData;

use serde::de::{DeserializeOwned, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};

/// Why a JSON document could not be read into the expected type.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct JsonError {
    /// Dotted path of the failing field, when there is one (`ga.population`, `t_h[0]`).
    pub field: Option<String>,
    /// The parser's message, prefixed by the field.
    pub message: String,
    /// True when the text is not JSON at all (as opposed to JSON of the wrong shape).
    pub syntax: bool,
}

/// Parse `bytes` as one JSON object read into `T`, naming the failing field. Text that is
/// JSON but of the wrong shape is a data error (`syntax: false`), whatever serde calls it.
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, JsonError> {
    // Valid text is parsed once, without tracking the path (which only an error needs; a
    // long `simulate --genomes` batch parses thousands of lines). Text that fails is parsed
    // again with the path tracked, and fails the same way there.
    if let Ok(Object(value)) = serde_json::from_slice(bytes) {
        return Ok(value);
    }
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    // Whether the text is JSON at all is asked only of text that failed (a second pass).
    let value = serde_path_to_error::deserialize(&mut deserializer)
        .map_err(|error| {
            let is_json = serde_json::from_slice::<serde::de::IgnoredAny>(bytes).is_ok();
            shape_error(error, !is_json)
        })
        .map(|Object(value)| value)?;
    deserializer.end().map_err(|error| JsonError {
        field: None,
        message: format!("trailing characters after the JSON value: {error}"),
        syntax: true,
    })?;
    Ok(value)
}

/// [`parse`] as JSON Schema reads numbers: an integer field also takes a number with a zero
/// fraction (`1.0` is the integer 1 to JSON Schema, so to the OpenAPI document). The API's
/// bodies go through this; the CLI's genome lines keep the faster [`parse`].
pub fn parse_schema_numbers<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, JsonError> {
    // Text a JSON value cannot hold (not JSON, or a number past f64 such as 1e999): the
    // typed parse names the field where it can.
    let Ok(mut value) = serde_json::from_slice::<serde_json::Value>(bytes) else {
        return parse(bytes);
    };
    integral_floats_to_integers(&mut value);
    serde_path_to_error::deserialize(value)
        .map_err(|error| shape_error(error, false))
        .map(|Object(value)| value)
}

/// Every float with a zero fraction and an exact integer form (|x| ≤ 2⁵³, not −0) becomes
/// that integer; a float field reads it back as the same bits.
fn integral_floats_to_integers(value: &mut serde_json::Value) {
    use serde_json::Value;
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2⁵³
    match value {
        Value::Number(number) if !number.is_i64() && !number.is_u64() => {
            if let Some(x) = number.as_f64()
                && x.fract() == 0.0
                && x.abs() <= EXACT
                && !(x == 0.0 && x.is_sign_negative())
            {
                // Exact: |x| ≤ 2⁵³ has no fraction and fits an i64.
                *number = serde_json::Number::from(x as i64);
            }
        }
        Value::Array(items) => items.iter_mut().for_each(integral_floats_to_integers),
        Value::Object(fields) => fields.values_mut().for_each(integral_floats_to_integers),
        _ => {}
    }
}

/// A deserialisation error as a [`JsonError`] naming its field.
fn shape_error<E: std::fmt::Display>(
    error: serde_path_to_error::Error<E>,
    syntax: bool,
) -> JsonError {
    let path = error.path().to_string();
    let text = error.into_inner().to_string();
    let field = field_of(&path, &text);
    let message = match &field {
        Some(field) => format!("{field}: {}", text.replace('\n', " ")),
        None => text.replace('\n', " "),
    };
    JsonError {
        field,
        message,
        syntax,
    }
}

/// The dotted path of the failing field. The path already ends with an unknown field's name;
/// a missing field is reported at its enclosing object, named in backticks: append it. `?`
/// marks a position the parser could not name.
fn field_of(path: &str, message: &str) -> Option<String> {
    let missing = if message.starts_with("missing field") {
        message.find('`').and_then(|start| {
            let rest = &message[start + 1..];
            rest.find('`').map(|end| rest[..end].to_string())
        })
    } else {
        None
    };
    let path = match path.strip_suffix(".?") {
        Some(parent) => parent,
        None if path == "?" => ".",
        None => path,
    };
    match (path, missing) {
        (".", None) => None,
        (".", Some(name)) => Some(name),
        (path, None) => Some(path.to_string()),
        (path, Some(name)) => Some(format!("{path}.{name}")),
    }
}

/// A value that must be written as a JSON object. serde's derived structs also accept a JSON
/// array of their fields in order; request types must not.
#[derive(Debug, Clone, PartialEq)]
pub struct Object<T>(pub T);

struct ObjectVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for ObjectVisitor<T> {
    type Value = T;

    fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
        formatter.write_str("a JSON object")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(serde::de::value::MapAccessDeserializer::new(map))
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Object<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer
            .deserialize_map(ObjectVisitor(PhantomData))
            .map(Object)
    }
}

/// `#[serde(deserialize_with = "crate::json::object")]`: the field must be a JSON object.
pub fn object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<T, D::Error> {
    Object::<T>::deserialize(deserializer).map(|Object(value)| value)
}

/// [`object`] for an optional field (`null` or absent is `None`).
pub fn optional_object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Option<T>, D::Error> {
    Option::<Object<T>>::deserialize(deserializer).map(|value| value.map(|Object(v)| v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        #[serde(deserialize_with = "crate::json::object")]
        inner: Inner,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        value: f64,
    }

    fn check(text: &str, field: Option<&str>, syntax: bool) {
        let error = parse::<Outer>(text.as_bytes()).unwrap_err();
        assert_eq!(error.field.as_deref(), field, "{text}: {error}");
        assert_eq!(error.syntax, syntax, "{text}: {error}");
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Counted {
        count: u8,
        x: f64,
    }

    #[test]
    fn schema_numbers_read_an_integral_float_as_an_integer_and_nothing_else() {
        let read = |text: &str| parse_schema_numbers::<Counted>(text.as_bytes());
        let counted = read(r#"{"count": 1.0, "x": -0.0}"#).expect("1.0 is an integer");
        assert_eq!(counted.count, 1);
        assert_eq!(
            counted.x.to_bits(),
            (-0.0f64).to_bits(),
            "−0 keeps its sign"
        );
        assert_eq!(read(r#"{"count": 2, "x": 3.0}"#).expect("ints").x, 3.0);
        let error = read(r#"{"count": 1.5, "x": 0}"#).unwrap_err();
        assert_eq!(error.field.as_deref(), Some("count"), "{error}");
        assert!(!error.syntax);
        let error = read(r#"{"count": 1, "x": 1e999}"#).unwrap_err();
        assert_eq!(error.field.as_deref(), Some("x"), "{error}");
        let error = read(r#"{"count": 1, "x": 0} trailing"#).unwrap_err();
        assert!(error.syntax, "{error}");
    }

    #[test]
    fn errors_name_the_failing_field() {
        check(r#"{"inner": {"value": NaN}}"#, Some("inner.value"), true);
        check(r#"{"inner": {"value": "x"}}"#, Some("inner.value"), false);
        check(
            r#"{"inner": {"value": 1, "extra": 2}}"#,
            Some("inner.extra"),
            false,
        );
        check(r#"{"inner": {}}"#, Some("inner.value"), false);
        check(r#"{"other": 1}"#, Some("other"), false);
        check("not json", None, true);
        check("[]", None, false);
        check(r#"{"inner": [1]}"#, Some("inner"), false);
        check(r#"{"inner": {"value": 1}"#, None, true);
        check(r#"{"inner": {"value": 1}} trailing"#, None, true);
    }
}
