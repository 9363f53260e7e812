//! UCBC (Auer, Ortner & Szepesvári 2007, "Improved rates for the stochastic continuum-armed
//! bandit problem"): UCB1 over regular intervals, a uniform pull inside the chosen one.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::grid::Grid;
use super::policy::{Policy, PolicyError};
use super::ucb1::Ucb1;

/// Parameters of UCBC.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct UcbcParams {
    /// Intervals per coordinate (default: `10`, the paper's tuned value; Auer et al. choose it
    /// from the horizon, which no policy here is told). In 6-D this makes 10⁶ cells.
    pub intervals: usize,
    /// UCB1 exploration constant `c` of `sqrt(c ln t / n)` (default: `0.01`, tuned for the mean
    /// reward of the first 50 pulls on 40 functions of a separate seed, from 0.01–2; UCB1's
    /// `c = 2` earns about 0.05 less there). The noise is small (±0.05), so little exploration
    /// beyond the first round pays.
    pub exploration: f64,
}

impl Default for UcbcParams {
    fn default() -> Self {
        Self {
            intervals: 10,
            exploration: 0.01,
        }
    }
}

/// The UCBC policy.
#[derive(Debug)]
pub struct Ucbc {
    grid: Grid,
    ucb: Ucb1,
    last: usize,
    rng: ChaCha8Rng,
}

impl Ucbc {
    /// UCBC on `[0, 1]^dims`.
    ///
    /// # Panics
    /// If the grid has no cells or too many to index (a bug in the parameters).
    pub fn new(dims: usize, params: &UcbcParams, mut rng: ChaCha8Rng) -> Self {
        let grid = Grid::new(dims, params.intervals).expect("UCBC grid size");
        let ucb = Ucb1::new(grid.cells(), params.exploration, &mut rng);
        Self {
            grid,
            ucb,
            last: 0,
            rng,
        }
    }
}

impl Policy for Ucbc {
    fn ask(&mut self) -> Vec<f64> {
        self.last = self.ucb.select();
        let u: Vec<f64> = (0..self.grid.dims()).map(|_| self.rng.random()).collect();
        self.grid.point(self.last, |j| u[j])
    }

    fn tell(&mut self, _x: &[f64], reward: f64) -> Result<(), PolicyError> {
        self.ucb.update(self.last, reward);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ucbc_pulls_inside_the_interval_it_chose() {
        let params = UcbcParams {
            exploration: 2.0,
            ..UcbcParams::default()
        };
        let mut p = Ucbc::new(1, &params, ChaCha8Rng::seed_from_u64(4));
        for _ in 0..1000 {
            let x = p.ask();
            let cell = (x[0] * 10.0).floor().min(9.0) as usize;
            assert_eq!(cell, p.last);
            // Reward the interval [0.7, 0.8) so that UCB1 settles there.
            p.tell(&x, if cell == 7 { 0.9 } else { 0.1 }).unwrap();
        }
        assert!(p.ucb.count(7) > 600);
    }
}
