//! Why a learner refused an input: every variant names the field and carries the numbers.

/// An input the learner refuses; nothing was changed when one of these is returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearnerError {
    /// No dimensions were given.
    #[error("bounds: at least one dimension is required")]
    NoDimensions,
    /// A bound is not finite or its low end is not below its high end.
    #[error("bounds[{dim}]: need finite lo < hi, got [{lo}, {hi}]")]
    BadBound {
        /// Index of the dimension.
        dim: usize,
        /// Low end given.
        lo: f64,
        /// High end given.
        hi: f64,
    },
    /// A vector has the wrong number of components.
    #[error("{field}: expected {expected} values, got {got}")]
    WrongDimension {
        /// Name of the field.
        field: &'static str,
        /// Number the learner's bounds require.
        expected: usize,
        /// Number given.
        got: usize,
    },
    /// A number is NaN or infinite.
    #[error("{field}[{index}]: {value} is not a finite number")]
    NotFinite {
        /// Name of the field.
        field: &'static str,
        /// Index in the field (0 for scalars).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A number lies outside its allowed range.
    #[error("{field}: {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Name of the field.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Lowest allowed value.
        min: f64,
        /// Highest allowed value.
        max: f64,
    },
    /// A point lies outside the learner's action bounds.
    #[error("{field}[{dim}]: {value} is outside the bounds [{lo}, {hi}]")]
    OutOfBounds {
        /// Name of the field.
        field: &'static str,
        /// Index of the dimension.
        dim: usize,
        /// The value given.
        value: f64,
        /// Low end of the bound.
        lo: f64,
        /// High end of the bound.
        hi: f64,
    },
}

/// Checks that every value of `values` is finite, naming `field` otherwise.
pub(crate) fn check_finite(field: &'static str, values: &[f64]) -> Result<(), LearnerError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(LearnerError::NotFinite {
            field,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}
