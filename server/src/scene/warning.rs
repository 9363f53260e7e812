//! Validation findings: errors that reject a scene and warnings that do not, both naming a field.

use std::fmt;

use serde::Serialize;

/// A problem with one field of a scene file, e.g. `objects[2].mass: must be > 0`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FieldIssue {
    /// Path of the field in the file, e.g. `objects[2].parts[0].radius`.
    pub field: String,
    /// What is wrong, in words.
    pub message: String,
}

impl FieldIssue {
    pub(super) fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for FieldIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Why a scene was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The text is not TOML, or a field has the wrong type, is missing or unknown.
    #[error("{field}: {message}")]
    Parse {
        /// Path of the field (`.` for the document itself).
        field: String,
        /// What the parser reported.
        message: String,
    },
    /// The document parses but some values are invalid; every problem is listed.
    #[error("{}", issues.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Invalid {
        /// One entry per invalid field.
        issues: Vec<FieldIssue>,
    },
}
