//! Why a motion could not be learned or planned.

/// Errors of the motion module; each variant carries the numbers that explain it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A demonstration needs enough samples to estimate accelerations.
    #[error("a demonstration needs at least {min} samples, got {got}")]
    TooFewSamples {
        /// Samples found.
        got: usize,
        /// Samples required.
        min: usize,
    },
    /// Timestamps must increase strictly.
    #[error("timestamp {time} s at sample {index} does not increase on {previous} s")]
    NonIncreasingTime {
        /// Index of the offending sample.
        index: usize,
        /// Its timestamp in seconds.
        time: f64,
        /// The previous timestamp in seconds.
        previous: f64,
    },
    /// A value that must be finite was NaN or infinite.
    #[error("{field} at sample {index} is not finite")]
    NonFinite {
        /// Name of the field.
        field: &'static str,
        /// Index of the sample.
        index: usize,
    },
    /// Every sample must have the same number of finger values.
    #[error("sample {index} has {got} finger values, expected {expected}")]
    FingerCountMismatch {
        /// Index of the sample.
        index: usize,
        /// Finger values found.
        got: usize,
        /// Finger values expected.
        expected: usize,
    },
    /// The demonstration's finger channels cannot drive this hand.
    #[error("the demonstration has {demonstrated} finger channels, the hand has {hand} fingers")]
    HandMismatch {
        /// Finger channels in the demonstration.
        demonstrated: usize,
        /// Fingers of the hand model.
        hand: usize,
    },
    /// A parameter is outside its valid range.
    #[error("parameter {name} = {value} is outside {valid}")]
    BadParameter {
        /// Name of the parameter.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The valid range, in words.
        valid: &'static str,
    },
}
