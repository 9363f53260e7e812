//! GP-UCB (Srinivas, Krause, Kakade & Seeger 2010, "Gaussian process optimization in the bandit
//! setting") on the project's Gaussian process, with the β_t schedule of their Theorem 1.

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;

use super::cgb::unit_cube_learner;
use super::initial_design::equispaced;
use super::policy::{Policy, PolicyError};
use crate::learner::Learner;

/// Parameters of GP-UCB.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GpUcbParams {
    /// Equispaced arms pulled first, the same as CGB's so the two differ only in their merit
    /// (default: `4`).
    pub initial_points: usize,
    /// Kernel length scale per coordinate (default: CGB's).
    pub kernel_widths: Vec<f64>,
    /// The GP's noise standard deviation (default: CGB's).
    pub noise_std: f64,
    /// Failure probability δ of the confidence bound (default: `0.1`).
    pub delta: f64,
    /// Size `|D|` of the discretisation that Theorem 1 assumes, per coordinate (default: `1000`).
    pub grid_per_dim: f64,
    /// Divisor of β_t (default: `5`, as in the experiments of Srinivas et al., who found the
    /// theoretical β_t too conservative).
    pub beta_divisor: f64,
}

impl GpUcbParams {
    /// `β_t = 2 ln(|D| t² π² / 6δ) / beta_divisor` for the `t`-th pull, `|D| = grid_per_dim^dims`.
    pub fn beta(&self, dims: usize, t: usize) -> f64 {
        let t = t.max(1) as f64;
        let log_d = dims as f64 * self.grid_per_dim.ln();
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        2.0 * (log_d + (t * t * pi2 / (6.0 * self.delta)).ln()) / self.beta_divisor
    }
}

/// The GP-UCB policy: the initial arms, then the maximum of `μ + sqrt(β_t) σ`.
#[derive(Debug)]
pub struct GpUcb {
    params: GpUcbParams,
    dims: usize,
    learner: Learner,
    pending: VecDeque<Vec<f64>>,
    told: usize,
}

impl GpUcb {
    /// GP-UCB on `[0, 1]^dims`.
    ///
    /// # Errors
    /// If the learner rejects the bounds or the parameters.
    pub fn new(
        dims: usize,
        params: &GpUcbParams,
        mut rng: ChaCha8Rng,
    ) -> Result<Self, PolicyError> {
        Ok(Self {
            params: params.clone(),
            dims,
            learner: unit_cube_learner(dims, &params.kernel_widths, params.noise_std)?,
            pending: equispaced(dims, params.initial_points, &mut rng).into(),
            told: 0,
        })
    }
}

impl Policy for GpUcb {
    fn ask(&mut self) -> Vec<f64> {
        if let Some(x) = self.pending.pop_front() {
            return x;
        }
        let kappa = self.params.beta(self.dims, self.told + 1).sqrt();
        self.learner.ask_with_exploration(kappa).x
    }

    fn tell(&mut self, x: &[f64], reward: f64) -> Result<(), PolicyError> {
        self.learner.tell(x, reward)?;
        self.told += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_grows_logarithmically() {
        let p = GpUcbParams {
            initial_points: 4,
            kernel_widths: vec![0.1],
            noise_std: 0.03,
            delta: 0.1,
            grid_per_dim: 1000.0,
            beta_divisor: 5.0,
        };
        let b1 = p.beta(1, 1);
        let b10 = p.beta(1, 10);
        let b100 = p.beta(1, 100);
        assert!(b1 > 0.0 && b10 > b1);
        // Each factor of 10 in t adds 4 ln 10 / 5 to β.
        assert!(((b100 - b10) - (b10 - b1)).abs() < 1e-9);
    }
}
