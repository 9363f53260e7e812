//! Continuum Gaussian Bandits (Kroemer et al., Algorithm 1) as a benchmark policy, on the
//! project's learner.

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;

use super::initial_design::equispaced;
use super::policy::{Convergence, Policy, PolicyError};
use crate::learner::{Bounds, Learner, LearnerParams, Suggestion};

/// Parameters of the CGB policy; the learner's other parameters keep their defaults
/// (`signal_std` 0.75 as in Section 2.6, `noise_std` 0.1).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CgbParams {
    /// Equispaced arms pulled before the first `ask` (default: `4`, as in Section 4.1.1).
    pub initial_points: usize,
    /// Kernel length scale per coordinate, `W_ii = 1 / width²` (default: see
    /// [`spline_kernel_width`] for the 1-D benchmark).
    pub kernel_widths: Vec<f64>,
}

/// The Gaussian kernel length scale that matches the covariance of the random splines.
///
/// A spline `Σ c_i B_i(x)` with independent control points has covariance
/// `Σ_i B_i(x) B_i(y)`. A degree-`p` B-spline basis function on knots `h` apart is close to a
/// Gaussian of variance `(p + 1) h² / 12`, so the covariance is close to a Gaussian in `x − y` of
/// variance `(p + 1) h² / 6`: the length scale `h sqrt((p + 1) / 6)`. For degree 7 and 16 control
/// points (`h = 1/9`) this is 0.128. It uses only the generator's parameters, never the function
/// a run is on.
pub fn spline_kernel_width(degree: usize, control_points: usize) -> f64 {
    let h = 1.0 / (control_points - degree) as f64;
    h * ((degree as f64 + 1.0) / 6.0).sqrt()
}

/// The CGB policy: the initial arms, then [`Learner::ask`].
#[derive(Debug)]
pub struct Cgb {
    learner: Learner,
    pending: VecDeque<Vec<f64>>,
    last: Option<Suggestion>,
}

impl Cgb {
    /// CGB on `[0, 1]^dims`.
    ///
    /// # Errors
    /// If the learner rejects the bounds or the parameters.
    pub fn new(dims: usize, params: &CgbParams, mut rng: ChaCha8Rng) -> Result<Self, PolicyError> {
        let learner = unit_cube_learner(dims, &params.kernel_widths)?;
        Ok(Self {
            learner,
            pending: equispaced(dims, params.initial_points, &mut rng).into(),
            last: None,
        })
    }
}

/// A learner on `[0, 1]^dims` with the given kernel widths and default other parameters.
pub(super) fn unit_cube_learner(dims: usize, widths: &[f64]) -> Result<Learner, PolicyError> {
    let bounds = Bounds::new(vec![[0.0, 1.0]; dims])?;
    let mut params = LearnerParams::for_bounds(&bounds);
    params.kernel_widths = widths.to_vec();
    Ok(Learner::new(bounds, params)?)
}

impl Policy for Cgb {
    fn ask(&mut self) -> Vec<f64> {
        if let Some(x) = self.pending.pop_front() {
            self.last = None;
            return x;
        }
        let s = self.learner.ask();
        let x = s.x.clone();
        self.last = Some(s);
        x
    }

    fn tell(&mut self, x: &[f64], reward: f64) -> Result<(), PolicyError> {
        self.learner.tell(x, reward)?;
        Ok(())
    }

    fn convergence(&self) -> Option<Convergence> {
        self.last.as_ref().map(|s| Convergence {
            exploitation: s.exploitation,
            converged: s.converged,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_kernel_width_for_the_default_splines() {
        let w = spline_kernel_width(7, 16);
        assert!((w - 0.1283).abs() < 1e-4, "{w}");
    }
}
