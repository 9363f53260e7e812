//! The ask/tell interface shared by every continuum-armed bandit policy of the benchmark.

use thiserror::Error;

use crate::learner::LearnerError;

/// A continuum-armed bandit policy on the unit cube `[0, 1]^dims`.
///
/// The harness alternates `ask` and `tell`; no policy is told the horizon.
pub trait Policy {
    /// The arm to pull next (length `dims`, each coordinate in [0, 1]).
    fn ask(&mut self) -> Vec<f64>;

    /// The observed (noisy, clipped) reward in [0, 1] of pulling arm `x`, the arm the last
    /// `ask` returned.
    ///
    /// # Errors
    /// If the policy's model rejects the observation.
    fn tell(&mut self, x: &[f64], reward: f64) -> Result<(), PolicyError>;

    /// For a policy with a merit model (CGB), how converged the last `ask` was.
    fn convergence(&self) -> Option<Convergence> {
        None
    }
}

/// The convergence measures of Section 4.1.2 at one ask.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Convergence {
    /// The merit's percentage of exploitation `μ(x*) / (μ(x*) + σ(x*))`, as a fraction.
    pub exploitation: f64,
    /// Whether `μ(x*)` exceeds the merit `μ + σ` of every other candidate maximum.
    pub converged: bool,
}

/// Why a policy could not take an observation or make a suggestion.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// The Gaussian-process learner behind CGB or GP-UCB rejected a call.
    #[error("learner: {0}")]
    Learner(#[from] LearnerError),
}
