//! JSON text to [`Scenario`], with errors that carry the path of the offending field, and the
//! JSON Schema of the format.

use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
use serde::de::{Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde_json::error::Category;

use super::json_path::{offset_of, path_at, Subject};
use super::{MatrixSpec, Scenario};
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
    let value = T::deserialize(&mut de).map_err(|e| {
        let mut err = from_json_error(&e);
        let subject = match e.classify() {
            Category::Data if err.message.starts_with("missing field") => Subject::MissingField,
            Category::Data => Subject::Value,
            Category::Syntax => Subject::Syntax,
            Category::Eof | Category::Io => Subject::End,
        };
        err.path =
            offset_of(text, e.line(), e.column()).map_or_else(String::new, |at| path_at(text, at, subject));
        err
    })?;
    de.end().map_err(|e| from_json_error(&e))?;
    Ok(value)
}

fn from_json_error(e: &serde_json::Error) -> Error {
    let message = e.to_string();
    let code = match e.classify() {
        Category::Data => ErrorCode::InvalidField,
        _ if message.contains("number out of range") => ErrorCode::NonFinite,
        _ => ErrorCode::MalformedJson,
    };
    Error::new(code, message)
}

impl<'de> Deserialize<'de> for MatrixSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        deserializer.deserialize_any(MatrixVisitor)
    }
}

/// Reads a [`MatrixSpec`] from either of its forms, so that an error inside it keeps its place.
pub(super) struct MatrixVisitor;

/// `{"diagonal": [...]}`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Diagonal {
    diagonal: Vec<f64>,
}

impl<'de> Visitor<'de> for MatrixVisitor {
    type Value = MatrixSpec;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(MATRIX_HINT)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<MatrixSpec, A::Error> {
        Vec::deserialize(SeqAccessDeserializer::new(seq)).map(MatrixSpec::Rows)
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> std::result::Result<MatrixSpec, A::Error> {
        let Diagonal { diagonal } = Diagonal::deserialize(MapAccessDeserializer::new(map))?;
        Ok(MatrixSpec::Diagonal { diagonal })
    }
}

const MATRIX_HINT: &str = "a matrix: a list of rows of numbers, or {\"diagonal\": [numbers]}";

/// The JSON Schema of the scenario format, generated from the types (pretty-printed).
pub fn schema_json() -> String {
    let schema = schemars::schema_for!(Scenario);
    serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n"
}

/// The checked-in schema (`schema/`, kept equal to [`schema_json`]'s by `tests/schema.rs`)
/// without the whitespace between its tokens, padded with spaces to its length: what the wasm
/// module serves, 334 bytes smaller gzipped than the pretty-printed text.
pub const SCHEMA_MINIFIED: [u8; SCHEMA_TEXT.len()] = minified_json(SCHEMA_TEXT);

const SCHEMA_TEXT: &[u8] = include_bytes!("../../schema/scenario.schema.json");

/// `text` (JSON) without the whitespace outside its strings, then spaces up to `N` (at least
/// its length).
pub const fn minified_json<const N: usize>(text: &[u8]) -> [u8; N] {
    let mut out = [b' '; N];
    let (mut i, mut o, mut in_string, mut escaped) = (0, 0, false, false);
    while i < text.len() {
        let c = text[i];
        let keep = in_string || !matches!(c, b' ' | b'\n' | b'\r' | b'\t');
        if in_string {
            (in_string, escaped) = (escaped || c != b'"', !escaped && c == b'\\');
        } else if c == b'"' {
            in_string = true;
        }
        if keep {
            out[o] = c;
            o += 1;
        }
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minified schema is the same JSON value, in fewer bytes; escaped quotes and
    /// backslashes inside strings keep their spaces.
    #[test]
    fn the_minified_schema_is_the_same_json() {
        let minified = std::str::from_utf8(&SCHEMA_MINIFIED).unwrap();
        let same: serde_json::Value = serde_json::from_str(minified).unwrap();
        let original: serde_json::Value = serde_json::from_slice(SCHEMA_TEXT).unwrap();
        assert_eq!(same, original);
        assert!(minified.trim_end().len() < SCHEMA_TEXT.len() * 2 / 3);
        let text = br#"{ "a \" b": [1, 2],  "c\\": " d " }"#;
        let out: [u8; 40] = minified_json(text);
        assert_eq!(std::str::from_utf8(&out).unwrap().trim_end(), r#"{"a \" b":[1,2],"c\\":" d "}"#);
    }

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
