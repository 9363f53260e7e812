//! Continuum Gaussian Bandits (Kroemer et al., Algorithm 1) as a benchmark policy, on the
//! project's learner.

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;

use super::initial_design::equispaced;
use super::policy::{Convergence, Policy, PolicyError};
use crate::learner::{Bounds, Learner, LearnerParams, Suggestion};

/// Parameters of the CGB policy; the learner's other parameters keep their defaults
/// (`signal_std` σ_a = 0.75 as in Section 2.6, the mode search's settings).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CgbParams {
    /// Equispaced arms pulled before the first `ask` (default: `4`, as in Section 4.1.1).
    pub initial_points: usize,
    /// Kernel length scale per coordinate, `W_ii = 1 / width²` (default: `0.15`, the learner's
    /// default of 15 % of the range). The splines' prior correlation length
    /// ([`SplineParams::correlation_length`], 0.245) is the principled alternative; on the
    /// tuning seed it earned 0.906 against 0.920 for 0.15.
    ///
    /// [`SplineParams::correlation_length`]: super::spline::SplineParams::correlation_length
    pub kernel_widths: Vec<f64>,
    /// The GP's noise standard deviation σ_s, in reward units (default: `0.1`, the learner's).
    /// The pull noise's own standard deviation is 0.029; with it CGB's σ shrinks three times
    /// faster, it reaches 97.5 % exploitation by pull 8 and locks onto local maxima more often.
    pub noise_std: f64,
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
        let learner = unit_cube_learner(dims, &params.kernel_widths, params.noise_std)?;
        Ok(Self {
            learner,
            pending: equispaced(dims, params.initial_points, &mut rng).into(),
            last: None,
        })
    }
}

/// A learner on `[0, 1]^dims` with the given kernel widths and noise, default other parameters.
pub(super) fn unit_cube_learner(
    dims: usize,
    widths: &[f64],
    noise_std: f64,
) -> Result<Learner, PolicyError> {
    let bounds = Bounds::new(vec![[0.0, 1.0]; dims])?;
    let mut params = LearnerParams::for_bounds(&bounds);
    params.kernel_widths = widths.to_vec();
    params.noise_std = noise_std;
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
