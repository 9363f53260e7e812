//! The 6-D benchmark's reward functions: random sums of isotropic Gaussian bumps, peak 1.

use rand::Rng;

use super::reward_function::RewardFunction;

/// How the random bump functions of the multi-dimensional benchmark are drawn.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BumpParams {
    /// Number of arm coordinates (default: `6`, the grasp space of the paper).
    pub dims: usize,
    /// Number of Gaussian bumps (default: `6`).
    pub bumps: usize,
    /// Range of the bump heights before normalisation (default: `[0.3, 1.0]`).
    pub height: [f64; 2],
    /// Range of the bump standard deviations, per coordinate (default: `[0.25, 0.5]`): in 6-D a
    /// random arm is about 1 from a bump centre, so narrower bumps leave almost the whole cube at
    /// zero reward and no policy learns anything in 55 pulls; with these a random arm earns
    /// about 0.1 and the good regions are still a small part of the cube, as in grasping.
    pub width: [f64; 2],
}

impl Default for BumpParams {
    fn default() -> Self {
        Self {
            dims: 6,
            bumps: 6,
            height: [0.3, 1.0],
            width: [0.25, 0.5],
        }
    }
}

/// `f(x) = Σ_k h_k exp(-|x - c_k|² / 2 s_k²) / g_max`, with centres `c_k` uniform in the cube,
/// heights `h_k` and widths `s_k` uniform in their ranges, and `g_max` the largest value of the
/// sum, found by mean-shift from every centre. The infimum of the sum is 0, so the function spans
/// (0, 1] on the cube without a further offset.
#[derive(Debug, Clone, PartialEq)]
pub struct BumpFunction {
    centres: Vec<Vec<f64>>,
    heights: Vec<f64>,
    inv_two_var: Vec<f64>,
    peak: f64,
    argmax: Vec<f64>,
}

impl BumpFunction {
    /// Draws a bump function.
    ///
    /// # Panics
    /// If `params.dims` or `params.bumps` is 0 (a bug in the caller).
    pub fn random(params: &BumpParams, rng: &mut impl Rng) -> Self {
        assert!(params.dims > 0 && params.bumps > 0);
        let centres: Vec<Vec<f64>> = (0..params.bumps)
            .map(|_| (0..params.dims).map(|_| rng.random()).collect())
            .collect();
        let heights: Vec<f64> = (0..params.bumps)
            .map(|_| rng.random_range(params.height[0]..=params.height[1]))
            .collect();
        let inv_two_var: Vec<f64> = (0..params.bumps)
            .map(|_| {
                let s: f64 = rng.random_range(params.width[0]..=params.width[1]);
                1.0 / (2.0 * s * s)
            })
            .collect();
        let mut f = Self {
            centres,
            heights,
            inv_two_var,
            peak: 1.0,
            argmax: vec![],
        };
        let mut best = (f64::NEG_INFINITY, vec![]);
        for c in &f.centres {
            let x = f.mean_shift(c.clone());
            let v = f.raw(&x);
            if v > best.0 {
                best = (v, x);
            }
        }
        f.peak = best.0;
        f.argmax = best.1;
        f
    }

    fn raw(&self, x: &[f64]) -> f64 {
        self.centres
            .iter()
            .zip(&self.heights)
            .zip(&self.inv_two_var)
            .map(|((c, h), w)| h * (-w * dist2(x, c)).exp())
            .sum()
    }

    /// Fixed-point iteration of the stationarity condition `∇g = 0`: `x ← Σ ω_k c_k / Σ ω_k` with
    /// `ω_k = h_k w_k exp(-w_k |x - c_k|²)`; this is Gaussian mean-shift, which climbs
    /// monotonically. The result is kept in the cube.
    fn mean_shift(&self, mut x: Vec<f64>) -> Vec<f64> {
        for _ in 0..200 {
            let mut num = vec![0.0; x.len()];
            let mut den = 0.0;
            for ((c, h), w) in self
                .centres
                .iter()
                .zip(&self.heights)
                .zip(&self.inv_two_var)
            {
                let omega = h * w * (-w * dist2(&x, c)).exp();
                den += omega;
                for (n, ci) in num.iter_mut().zip(c) {
                    *n += omega * ci;
                }
            }
            let next: Vec<f64> = num.iter().map(|n| (n / den).clamp(0.0, 1.0)).collect();
            let moved = dist2(&next, &x);
            x = next;
            if moved < 1e-24 {
                break;
            }
        }
        x
    }
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b) * (a - b)).sum()
}

impl RewardFunction for BumpFunction {
    fn dims(&self) -> usize {
        self.centres[0].len()
    }

    fn value(&self, x: &[f64]) -> f64 {
        (self.raw(x) / self.peak).clamp(0.0, 1.0)
    }

    fn argmax(&self) -> Vec<f64> {
        self.argmax.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn bump_function_peaks_at_one_and_random_arms_are_lower() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..10 {
            let f = BumpFunction::random(&BumpParams::default(), &mut rng);
            assert!((f.value(&f.argmax()) - 1.0).abs() < 1e-12);
            for _ in 0..2000 {
                let x: Vec<f64> = (0..6).map(|_| rng.random()).collect();
                // Mean-shift may stop a hair below a peak; allow a tiny excess.
                assert!(f.value(&x) <= 1.0);
                assert!(f.raw(&x) <= f.peak * (1.0 + 1e-6));
            }
        }
    }
}
