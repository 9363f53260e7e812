//! The zooming algorithm (Kleinberg, Slivkins & Upfal 2008, "Multi-armed bandits in metric
//! spaces"): arms activated where the confidence balls leave space uncovered, phases of doubling
//! length that restart from no arms.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::policy::{Policy, PolicyError};

/// Parameters of the zooming algorithm.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ZoomingParams {
    /// Constant `c` of the confidence radius `r(v) = sqrt(c i / (2 + n(v)))` in phase `i`
    /// (default: `0.2`, tuned from 0.05–8; Kleinberg et al. prove their bound for `c = 8`,
    /// which earns about 0.15 less in the first 50 pulls here).
    pub radius_constant: f64,
    /// Lipschitz constant `L` of the metric `D(x, y) = L ‖x − y‖_∞` in which the confidence balls
    /// are measured, in reward per unit of arm (default: `5`, tuned from 1–80): a ball covers the
    /// arms within `r(v) / L` of `v`.
    pub lipschitz: f64,
    /// Number `i` of the first phase, which lasts `2^i` pulls (default: `5`, tuned from 3–6); phase `i + 1`
    /// lasts twice as long and restarts with no active arms.
    pub first_phase: u32,
    /// Random candidate arms tested for coverage at each pull (default: `1000`): an uncovered
    /// candidate, if any, is activated. Exact coverage tests are impractical beyond 1-D.
    pub candidates: usize,
}

impl Default for ZoomingParams {
    fn default() -> Self {
        Self {
            radius_constant: 0.2,
            lipschitz: 5.0,
            first_phase: 5,
            candidates: 1000,
        }
    }
}

#[derive(Debug, Clone)]
struct Arm {
    x: Vec<f64>,
    count: u32,
    sum: f64,
}

/// The zooming policy.
#[derive(Debug)]
pub struct Zooming {
    params: ZoomingParams,
    dims: usize,
    phase: u32,
    pulls_in_phase: u64,
    arms: Vec<Arm>,
    last: usize,
    rng: ChaCha8Rng,
}

impl Zooming {
    /// The zooming algorithm on `[0, 1]^dims`.
    ///
    /// # Panics
    /// If `dims` is 0 or the phase would last more than 2^62 pulls (a bug in the caller).
    pub fn new(dims: usize, params: &ZoomingParams, rng: ChaCha8Rng) -> Self {
        assert!(dims > 0 && params.first_phase < 62);
        Self {
            params: *params,
            dims,
            phase: params.first_phase,
            pulls_in_phase: 0,
            arms: Vec::new(),
            last: 0,
            rng,
        }
    }

    /// Number of active arms in the current phase.
    pub fn active_arms(&self) -> usize {
        self.arms.len()
    }

    fn radius(&self, count: u32) -> f64 {
        (self.params.radius_constant * f64::from(self.phase) / (2.0 + f64::from(count))).sqrt()
    }

    fn covered(&self, x: &[f64]) -> bool {
        self.arms.iter().any(|a| {
            let d =
                a.x.iter()
                    .zip(x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
            self.params.lipschitz * d <= self.radius(a.count)
        })
    }
}

impl Policy for Zooming {
    fn ask(&mut self) -> Vec<f64> {
        if self.pulls_in_phase == 1u64 << self.phase {
            self.phase += 1;
            self.pulls_in_phase = 0;
            self.arms.clear();
        }
        // Activation rule: if some arm is not covered by a confidence ball, activate it.
        for _ in 0..self.params.candidates {
            let x: Vec<f64> = (0..self.dims).map(|_| self.rng.random()).collect();
            if !self.covered(&x) {
                self.arms.push(Arm {
                    x,
                    count: 0,
                    sum: 0.0,
                });
                break;
            }
        }
        // Selection rule: play the active arm with the largest index μ(v) + 2 r(v).
        let mut best = (f64::NEG_INFINITY, 0);
        for (i, a) in self.arms.iter().enumerate() {
            let mean = if a.count == 0 {
                0.0
            } else {
                a.sum / f64::from(a.count)
            };
            let index = mean + 2.0 * self.radius(a.count);
            if index > best.0 {
                best = (index, i);
            }
        }
        self.last = best.1;
        self.arms[self.last].x.clone()
    }

    fn tell(&mut self, _x: &[f64], reward: f64) -> Result<(), PolicyError> {
        let arm = &mut self.arms[self.last];
        arm.count += 1;
        arm.sum += reward;
        self.pulls_in_phase += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn zooming_activates_arms_and_restarts_each_phase() {
        let params = ZoomingParams::default();
        let mut p = Zooming::new(1, &params, ChaCha8Rng::seed_from_u64(9));
        let first = 1usize << params.first_phase;
        for _ in 0..first {
            let x = p.ask();
            p.tell(&x, 1.0 - (x[0] - 0.3).abs()).unwrap();
        }
        assert!(p.active_arms() > 1);
        let x = p.ask();
        // A new phase starts with the one arm activated by this ask.
        assert_eq!(p.active_arms(), 1);
        p.tell(&x, 0.5).unwrap();
    }

    #[test]
    fn zooming_zooms_in_on_the_peak() {
        let mut p = Zooming::new(1, &ZoomingParams::default(), ChaCha8Rng::seed_from_u64(2));
        let mut late = vec![];
        for t in 0..1000 {
            let x = p.ask();
            if t > 900 {
                late.push(x[0]);
            }
            p.tell(&x, (1.0 - 3.0 * (x[0] - 0.3).abs()).max(0.0))
                .unwrap();
        }
        let mean_distance = late.iter().map(|x| (x - 0.3).abs()).sum::<f64>() / late.len() as f64;
        assert!(mean_distance < 0.1, "{mean_distance}");
    }
}
