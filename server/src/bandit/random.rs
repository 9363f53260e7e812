//! Uniform random arms: the trivial reference policy.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::policy::{Policy, PolicyError};

/// Pulls an arm drawn uniformly from the unit cube, ignoring every reward.
#[derive(Debug)]
pub struct UniformRandom {
    dims: usize,
    rng: ChaCha8Rng,
}

impl UniformRandom {
    /// Uniform random arms in `[0, 1]^dims`.
    pub fn new(dims: usize, rng: ChaCha8Rng) -> Self {
        Self { dims, rng }
    }
}

impl Policy for UniformRandom {
    fn ask(&mut self) -> Vec<f64> {
        (0..self.dims).map(|_| self.rng.random()).collect()
    }

    fn tell(&mut self, _x: &[f64], _reward: f64) -> Result<(), PolicyError> {
        Ok(())
    }
}
