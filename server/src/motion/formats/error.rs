//! Why a demonstration file could not be read, with where in the file.

use crate::motion::MotionError;

/// A demonstration file error. Lines and columns count from 1; for C3D files the "line" is the
/// frame number and the "column" the marker's index.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemonstrationError {
    /// A value could not be read.
    #[error("line {line}, column {column}, field `{field}`: {message}")]
    Parse {
        /// Line (or frame) of the problem.
        line: usize,
        /// Column (or marker index) of the problem; 0 when the whole line is at fault.
        column: usize,
        /// Name of the field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A required field or column is absent.
    #[error("missing field `{field}`")]
    MissingField {
        /// Name of the field.
        field: String,
    },
    /// The values were read but do not form a demonstration.
    #[error("{0}")]
    Invalid(#[from] MotionError),
}

impl DemonstrationError {
    /// The line, column and field of the problem, when the file format can tell them.
    pub fn location(&self) -> Option<(usize, usize, &str)> {
        match self {
            Self::Parse {
                line,
                column,
                field,
                ..
            } => Some((*line, *column, field)),
            _ => None,
        }
    }
}
