//! The reward functions a benchmark bandit pulls: noise-free expected rewards on the unit cube.

/// A noise-free reward function on `[0, 1]^dims` whose values lie in [0, 1] and reach 1.
pub trait RewardFunction: Send + Sync {
    /// Number of arm coordinates.
    fn dims(&self) -> usize;
    /// The noise-free reward at arm `x` (length `dims`, each coordinate in [0, 1]).
    fn value(&self, x: &[f64]) -> f64;
    /// An arm where the reward is (numerically) largest.
    fn argmax(&self) -> Vec<f64>;
}
