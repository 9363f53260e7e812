//! Hyperparameters of the GP model and settings of the mode search, each with unit and default.

use super::bounds::Bounds;
use super::error::{LearnerError, check_finite};
use serde::{Deserialize, Serialize};

/// Settings of the CGB learner: the GP's hyperparameters and the mode search's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerParams {
    /// Prior standard deviation of the reward, σ_a (default: `0.75`, Section 2.6: with rewards in
    /// [0, 1] it encourages exploration yet converges at a reasonable rate). It is also the merit
    /// of an action far from all data.
    pub signal_std: f64,
    /// Standard deviation of the observation noise, σ_s (default: `0.1`, in reward units).
    pub noise_std: f64,
    /// Kernel width per dimension, in the units of that dimension: `W = diag(1 / width²)`
    /// (default: 15 % of each dimension's range).
    pub kernel_widths: Vec<f64>,
    /// Settings of the mode search.
    pub search: SearchParams,
}

/// Settings of the monotone mode search of Sections 2.3–2.5. Lengths are in kernel widths, that
/// is in the scaled coordinates `z_i = x_i / width_i` in which the kernel is isotropic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchParams {
    /// Maximum length of a bound-guaranteed step, m (default: `0.5` kernel widths).
    pub max_step: f64,
    /// Largest factor by which a step may be stretched beyond the guaranteed step when the
    /// stretched step keeps raising the merit (default: `256`; `1` gives the paper's plain rule).
    pub max_stretch: f64,
    /// A start has converged when the projected merit gradient is below this
    /// (default: `1e-4` merit per kernel width: near a maximum whose curvature is c this places
    /// it within about 1e-4 / c kernel widths, and it stays above the rounding noise of the
    /// gradient with a thousand samples).
    pub gradient_tolerance: f64,
    /// Cap on the number of steps per start (default: `500`).
    pub max_iterations: usize,
    /// Maxima closer than this are merged into one (default: `0.02` kernel widths).
    pub merge_radius: f64,
    /// Side of the grid cells in which ascents meet: a start that shares a cell with a start of
    /// higher merit, or enters a cell another ascent passed through at a merit at least its own,
    /// joins that ascent (default: `0.3` kernel widths, where a kernel value between two points
    /// of one cell is at least e^(−0.045 d); see `learner/PERFORMANCE.md` for what it buys).
    pub join_radius: f64,
    /// Distance of the probes that test whether a stationary point is a maximum
    /// (default: `0.01` kernel widths).
    pub escape_probe: f64,
    /// Most probing moves per start (default: `4`).
    pub max_escapes: usize,
    /// Weight κ of σ in the merit `μ + κσ` (default: `1`, the paper's merit; GP-UCB uses √β_t).
    pub exploration: f64,
}

impl Default for SearchParams {
    fn default() -> Self {
        Self {
            max_step: 0.5,
            max_stretch: 256.0,
            gradient_tolerance: 1e-4,
            max_iterations: 500,
            merge_radius: 0.02,
            join_radius: 0.3,
            escape_probe: 0.01,
            max_escapes: 4,
            exploration: 1.0,
        }
    }
}

/// Default σ_a (Section 2.6).
pub const DEFAULT_SIGNAL_STD: f64 = 0.75;
/// Default σ_s.
pub const DEFAULT_NOISE_STD: f64 = 0.1;
/// Default kernel width as a fraction of each dimension's range.
pub const DEFAULT_WIDTH_FRACTION: f64 = 0.15;

impl LearnerParams {
    /// The defaults for a problem with these bounds.
    pub fn for_bounds(bounds: &Bounds) -> Self {
        Self {
            signal_std: DEFAULT_SIGNAL_STD,
            noise_std: DEFAULT_NOISE_STD,
            kernel_widths: (0..bounds.dim())
                .map(|i| DEFAULT_WIDTH_FRACTION * bounds.range(i))
                .collect(),
            search: SearchParams::default(),
        }
    }

    /// Checks every field against the bounds' dimension and its allowed range.
    pub fn validate(&self, bounds: &Bounds) -> Result<(), LearnerError> {
        positive("signal_std", self.signal_std, 1e-6, 1e6)?;
        positive("noise_std", self.noise_std, 1e-4, 1e6)?;
        if self.kernel_widths.len() != bounds.dim() {
            return Err(LearnerError::WrongDimension {
                field: "kernel_widths",
                expected: bounds.dim(),
                got: self.kernel_widths.len(),
            });
        }
        check_finite("kernel_widths", &self.kernel_widths)?;
        for &w in &self.kernel_widths {
            positive("kernel_widths", w, 1e-9, 1e9)?;
        }
        let s = &self.search;
        positive("search.max_step", s.max_step, 1e-6, 100.0)?;
        positive("search.max_stretch", s.max_stretch, 1.0, 1e6)?;
        positive(
            "search.gradient_tolerance",
            s.gradient_tolerance,
            1e-14,
            1.0,
        )?;
        positive("search.merge_radius", s.merge_radius, 1e-9, 10.0)?;
        positive("search.join_radius", s.join_radius, 1e-9, 10.0)?;
        positive("search.escape_probe", s.escape_probe, 1e-9, 10.0)?;
        positive("search.exploration", s.exploration, 0.0, 1e3)?;
        if s.max_iterations == 0 || s.max_iterations > 100_000 {
            return Err(LearnerError::OutOfRange {
                field: "search.max_iterations",
                value: s.max_iterations as f64,
                min: 1.0,
                max: 100_000.0,
            });
        }
        Ok(())
    }
}

fn positive(field: &'static str, value: f64, min: f64, max: f64) -> Result<(), LearnerError> {
    check_finite(field, &[value])?;
    if value < min || value > max {
        return Err(LearnerError::OutOfRange {
            field,
            value,
            min,
            max,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_fields_are_named() {
        let b = Bounds::new(vec![[0.0, 2.0]]).unwrap();
        let p = LearnerParams::for_bounds(&b);
        assert_eq!(p.validate(&b), Ok(()));
        assert!((p.kernel_widths[0] - 0.3).abs() < 1e-12);
        let mut bad = p.clone();
        bad.kernel_widths = vec![0.1, 0.1];
        assert!(matches!(
            bad.validate(&b),
            Err(LearnerError::WrongDimension {
                field: "kernel_widths",
                ..
            })
        ));
        let mut bad = p;
        bad.noise_std = f64::NAN;
        assert!(matches!(
            bad.validate(&b),
            Err(LearnerError::NotFinite {
                field: "noise_std",
                ..
            })
        ));
    }
}
