//! JSON text to [`Scenario`], with errors that carry the path of the offending field, and the
//! JSON Schema of the format.

use super::Scenario;
use crate::error::{Error, ErrorCode, Result};
use crate::limits;

/// Parses a scenario from JSON text. Syntax errors are `malformed_json`; missing, unknown or
/// mistyped fields are `invalid_field` with the field's path. Values are not validated here;
/// see [`super::prepare`].
pub fn parse_scenario(text: &str) -> Result<Scenario> {
    if text.len() > limits::MAX_INPUT_BYTES {
        return Err(Error::new(
            ErrorCode::LimitExceeded,
            format!("the scenario is {} bytes; the limit is {}", text.len(), limits::MAX_INPUT_BYTES),
        ));
    }
    parse_json(text)
}

/// Parses any JSON value type, with the same error codes and field paths as scenarios.
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = match e.path().to_string() {
            // serde_path_to_error writes "." for the root and "?" where a syntax error left no path.
            p if p == "." || p == "?" => String::new(),
            p => p,
        };
        let mut err = from_json_error(e.inner());
        err.path = path;
        err
    })?;
    de.end().map_err(|e| from_json_error(&e))?;
    Ok(value)
}

fn from_json_error(e: &serde_json::Error) -> Error {
    use serde_json::error::Category;
    let message = e.to_string();
    let code = match e.classify() {
        Category::Data => ErrorCode::InvalidField,
        _ if message.contains("number out of range") => ErrorCode::NonFinite,
        _ => ErrorCode::MalformedJson,
    };
    let hint = if message.contains("untagged enum MatrixSpec") {
        "expected a matrix: a list of rows of numbers, or {\"diagonal\": [numbers]}".to_string()
    } else {
        message
    };
    Error::new(code, hint)
}

/// The JSON Schema of the scenario format, generated from the types (pretty-printed).
pub fn schema_json() -> String {
    let schema = schemars::schema_for!(Scenario);
    serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_field() {
        let err =
            parse_scenario(r#"{"horizon": 1, "samples": 10, "separation": 1, "aircraft": [{"name": "A"}]}"#)
                .unwrap_err();
        assert_eq!(err.code, ErrorCode::InvalidField);
        assert_eq!(err.path, "aircraft[0]");
        assert!(err.message.contains("model"), "{}", err.message);
        let err = parse_scenario("{\"horizon\": 1,").unwrap_err();
        assert_eq!(err.code, ErrorCode::MalformedJson);
        let err = parse_scenario(r#"{"horizon": 1e999}"#).unwrap_err();
        assert_eq!(err.code, ErrorCode::NonFinite);
    }
}
