//! The amplitude a of Eq. (3): the standard rule `a = g − y0` and the robust rule of Sec. 3.2.

/// How the amplitude of a DMP is chosen for a new start and goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AmplitudeRule {
    /// `a = g − y0` (Ijspeert et al.): scales and may mirror the learned shape.
    Standard,
    /// `a = |η(g − y0) + (1 − η)(g_T − y0_T)|` (Sec. 3.2), η in [0, 1]; η = 0 is Park et al.'s rule.
    /// The absolute value keeps the approach direction of the demonstration.
    Robust {
        /// Weight η of the new displacement against the training one (default `0.25`).
        eta: f64,
    },
}

impl Default for AmplitudeRule {
    fn default() -> Self {
        Self::Robust { eta: 0.25 }
    }
}

/// Displacements smaller than this (in the DMP's unit, metres or radians) count as no training
/// amplitude: such a DMP keeps the learned forcing term unscaled (a = 1).
pub const MIN_TRAINING_AMPLITUDE: f64 = 1e-3;

impl AmplitudeRule {
    /// The amplitude for a DMP learned with `training_displacement = g_T − y0_T`, run with
    /// `displacement = g − y0`. Weights are learned with `a = |g_T − y0_T|`, so both rules return
    /// that value for the training case; a DMP without training amplitude always gets 1.
    pub fn amplitude(&self, displacement: f64, training_displacement: f64) -> f64 {
        if training_displacement.abs() < MIN_TRAINING_AMPLITUDE {
            return 1.0;
        }
        match *self {
            // Weights carry the sign of the training displacement (they were learned with
            // |g_T − y0_T|), so the standard rule multiplies by that sign.
            Self::Standard => displacement * training_displacement.signum(),
            Self::Robust { eta } => {
                (eta * displacement + (1.0 - eta) * training_displacement).abs()
            }
        }
    }

    /// The amplitude the weights were learned with.
    pub fn training_amplitude(training_displacement: f64) -> f64 {
        if training_displacement.abs() < MIN_TRAINING_AMPLITUDE {
            1.0
        } else {
            training_displacement.abs()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_amplitude_lies_between_training_and_standard_and_never_flips() {
        let rule = AmplitudeRule::Robust { eta: 0.25 };
        assert!((rule.amplitude(0.05, 0.05) - 0.05).abs() < 1e-15);
        let a = rule.amplitude(0.1, 0.05);
        assert!(a > 0.05 && a < 0.1);
        assert!(rule.amplitude(-0.05, 0.05) > 0.0);
        assert!(AmplitudeRule::Standard.amplitude(-0.05, 0.05) < 0.0);
        assert_eq!(rule.amplitude(0.3, 0.0), 1.0);
    }
}
