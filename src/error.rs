//! The one error type of the engine: a machine-readable code, a message for people, and the path
//! of the offending field in the scenario (empty when the error is not tied to one field).
//!
//! Solver and certification outcomes are *not* errors; they are data in the results.

use serde::Serialize;

/// What went wrong, as a stable machine-readable code (serialised in `snake_case`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The input is not syntactically valid JSON.
    MalformedJson,
    /// A field is missing, unknown, or of the wrong type.
    InvalidField,
    /// A vector or matrix has the wrong size for the model it belongs to.
    DimensionMismatch,
    /// A shape matrix is not symmetric within tolerance.
    NotSymmetric,
    /// A shape matrix has a negative eigenvalue beyond tolerance.
    NotPositiveSemidefinite,
    /// A number is NaN or infinite.
    NonFinite,
    /// A number is outside its allowed range (a negative horizon, a zero mass, ...).
    OutOfRange,
    /// The problem is larger than the documented resource limits.
    LimitExceeded,
    /// A numerical computation failed (for example a trim that does not converge).
    Numerical,
    /// The engine cannot run the call at all: a thread of the threaded wasm build's pool
    /// stopped (an engine bug), so the module has to be loaded again. Never caused by input.
    Internal,
    /// A file or stream could not be read or written (the command lines only: the engine
    /// itself does no I/O).
    Io,
}

impl ErrorCode {
    /// The code as it appears in JSON (`"not_positive_semidefinite"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorCode::MalformedJson => "malformed_json",
            ErrorCode::InvalidField => "invalid_field",
            ErrorCode::DimensionMismatch => "dimension_mismatch",
            ErrorCode::NotSymmetric => "not_symmetric",
            ErrorCode::NotPositiveSemidefinite => "not_positive_semidefinite",
            ErrorCode::NonFinite => "non_finite",
            ErrorCode::OutOfRange => "out_of_range",
            ErrorCode::LimitExceeded => "limit_exceeded",
            ErrorCode::Numerical => "numerical",
            ErrorCode::Internal => "internal",
            ErrorCode::Io => "io",
        }
    }
}

/// A structured error: `code`, human `message`, and `path` of the offending input field.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[error("{}", self.render())]
pub struct Error {
    /// Machine-readable class of the error.
    pub code: ErrorCode,
    /// Explanation for a person.
    pub message: String,
    /// Where in the input, e.g. `aircraft[1].controlSet.shape`; empty if not tied to a field.
    pub path: String,
}

impl Error {
    /// An error with the given code and message and no path yet.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Error { code, message: message.into(), path: String::new() }
    }

    /// Places the error under `prefix` in the input: `shape` under `controlSet` becomes
    /// `controlSet.shape`. Index prefixes (`[1]`) join without a dot.
    #[must_use]
    pub fn at(mut self, prefix: &str) -> Self {
        self.path = join_path(prefix, &self.path);
        self
    }

    fn render(&self) -> String {
        if self.path.is_empty() {
            format!("{}: {}", self.code.as_str(), self.message)
        } else {
            format!("{}: {}: {}", self.code.as_str(), self.path, self.message)
        }
    }
}

/// Joins two path segments the way the error paths are written (`a.b`, `a[1]`, `a[1].b`).
pub fn join_path(prefix: &str, rest: &str) -> String {
    match (prefix.is_empty(), rest.is_empty()) {
        (true, _) => rest.to_string(),
        (false, true) => prefix.to_string(),
        (false, false) if rest.starts_with('[') => format!("{prefix}{rest}"),
        (false, false) => format!("{prefix}.{rest}"),
    }
}

/// Shorthand for results of the engine.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_join_like_the_input_is_written() {
        let e = Error::new(ErrorCode::NotPositiveSemidefinite, "negative eigenvalue")
            .at("shape")
            .at("controlSet")
            .at("[1]")
            .at("aircraft");
        assert_eq!(e.path, "aircraft[1].controlSet.shape");
        assert_eq!(
            e.to_string(),
            "not_positive_semidefinite: aircraft[1].controlSet.shape: negative eigenvalue"
        );
    }
}
