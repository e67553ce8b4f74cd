//! JSON input with the failing field named: the one parser every edge (CLI, API) uses.

use serde::de::DeserializeOwned;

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

/// Parse `bytes` as one JSON value of type `T`, naming the failing field.
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, JsonError> {
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut deserializer).map_err(|error| {
        let path = error.path().to_string();
        let inner = error.into_inner();
        let text = inner.to_string();
        let field = field_of(&path, &text);
        let message = match &field {
            Some(field) => format!("{field}: {}", text.replace('\n', " ")),
            None => text.replace('\n', " "),
        };
        JsonError {
            field,
            message,
            syntax: !inner.is_data(),
        }
    })?;
    deserializer.end().map_err(|error| JsonError {
        field: None,
        message: format!("trailing characters after the JSON value: {error}"),
        syntax: true,
    })?;
    Ok(value)
}

/// The dotted path of the failing field. serde reports unknown and missing fields at the
/// enclosing object, naming the field in backticks: append it.
fn field_of(path: &str, message: &str) -> Option<String> {
    let named = if message.starts_with("unknown field") || message.starts_with("missing field") {
        message.find('`').and_then(|start| {
            let rest = &message[start + 1..];
            rest.find('`').map(|end| rest[..end].to_string())
        })
    } else {
        None
    };
    match (path, named) {
        (".", None) => None,
        (".", Some(name)) => Some(name),
        (path, None) => Some(path.to_string()),
        (path, Some(name)) => Some(format!("{path}.{name}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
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
        check(r#"{"inner": {"value": 1}} trailing"#, None, true);
    }
}
