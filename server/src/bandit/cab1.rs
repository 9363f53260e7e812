//! CAB1 (Kleinberg 2004, "Nearly tight bounds for the continuum-armed bandit problem"): UCB1 over
//! uniform grid points, restarted on a doubling schedule with a denser grid.

use rand_chacha::ChaCha8Rng;

use super::grid::Grid;
use super::policy::{Policy, PolicyError};
use super::ucb1::Ucb1;

/// Parameters of CAB1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Cab1Params {
    /// Length of the first phase, in pulls (default: `16`, tuned from 4, 8, 16); each later phase
    /// is twice as long.
    /// This is the doubling trick that makes CAB1 independent of the horizon.
    pub first_phase: usize,
    /// Scale `c` of the grid size `K = ceil(c (T / ln T)^(1 / (d + 2)))` points per coordinate
    /// for a phase of length `T` in `d` dimensions (default: `2`, tuned from 1–4; Kleinberg's rule
    /// for Lipschitz rewards is `c = 1`, which gives 3 points in the first 64 pulls).
    pub grid_scale: f64,
    /// UCB1 exploration constant (default: `0.01`, tuned from 0.01–2 as UCBC's).
    pub exploration: f64,
    /// Upper bound on the grid points of a phase (default: `1_000_000`), to keep memory finite.
    pub max_points: usize,
}

impl Default for Cab1Params {
    fn default() -> Self {
        Self {
            first_phase: 16,
            grid_scale: 2.0,
            exploration: 0.01,
            max_points: 1_000_000,
        }
    }
}

/// The CAB1 policy.
#[derive(Debug)]
pub struct Cab1 {
    params: Cab1Params,
    dims: usize,
    phase_length: usize,
    pulls_in_phase: usize,
    grid: Grid,
    ucb: Ucb1,
    last: usize,
    rng: ChaCha8Rng,
}

impl Cab1 {
    /// CAB1 on `[0, 1]^dims`.
    ///
    /// # Panics
    /// If `dims` or `params.first_phase` is 0 (a bug in the caller).
    pub fn new(dims: usize, params: &Cab1Params, mut rng: ChaCha8Rng) -> Self {
        assert!(dims > 0 && params.first_phase > 0);
        let grid = phase_grid(dims, params, params.first_phase);
        let ucb = Ucb1::new(grid.cells(), params.exploration, &mut rng);
        Self {
            params: *params,
            dims,
            phase_length: params.first_phase,
            pulls_in_phase: 0,
            grid,
            ucb,
            last: 0,
            rng,
        }
    }

    /// Grid points per coordinate in the current phase.
    pub fn points_per_dim(&self) -> usize {
        self.grid.per_dim()
    }
}

/// The grid of a phase of `length` pulls.
fn phase_grid(dims: usize, params: &Cab1Params, length: usize) -> Grid {
    let t = length.max(3) as f64;
    let ideal = (params.grid_scale * (t / t.ln()).powf(1.0 / (dims as f64 + 2.0))).ceil();
    let cap = (params.max_points as f64)
        .powf(1.0 / dims as f64)
        .floor()
        .max(1.0);
    let per_dim = ideal.clamp(1.0, cap) as usize;
    Grid::new(dims, per_dim).expect("CAB1 grid within max_points")
}

impl Policy for Cab1 {
    fn ask(&mut self) -> Vec<f64> {
        if self.pulls_in_phase == self.phase_length {
            self.phase_length *= 2;
            self.pulls_in_phase = 0;
            self.grid = phase_grid(self.dims, &self.params, self.phase_length);
            self.ucb = Ucb1::new(self.grid.cells(), self.params.exploration, &mut self.rng);
        }
        self.last = self.ucb.select();
        self.grid.point(self.last, |_| 0.5)
    }

    fn tell(&mut self, _x: &[f64], reward: f64) -> Result<(), PolicyError> {
        self.ucb.update(self.last, reward);
        self.pulls_in_phase += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn cab1_grid_gets_denser_in_later_phases() {
        let mut p = Cab1::new(1, &Cab1Params::default(), ChaCha8Rng::seed_from_u64(1));
        let first = p.points_per_dim();
        for _ in 0..500 {
            let x = p.ask();
            p.tell(&x, x[0]).unwrap();
        }
        assert!(p.points_per_dim() > first);
        // Grid points are cell centres.
        let x = p.ask();
        let k = p.points_per_dim() as f64;
        assert!(((x[0] * k - 0.5).round() - (x[0] * k - 0.5)).abs() < 1e-9);
    }
}
