//! The benchmark's pull model: uniform noise added to the reward function, clipped to [0, 1].

use rand::Rng;

/// Additive uniform noise `u ~ U(-half_width, half_width)` on a pull, the result clipped to [0, 1].
///
/// Section 4.1 of the paper: "uniform noise of width 0.1, but restricted to a range of [0, 1]".
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PullNoise {
    /// Half the width of the uniform noise, in reward units (default: `0.05`, a width of 0.1).
    half_width: f64,
}

impl Default for PullNoise {
    fn default() -> Self {
        Self { half_width: 0.05 }
    }
}

impl PullNoise {
    /// Noise of the given half width; `None` unless `0 < half_width <= 0.5`.
    pub fn new(half_width: f64) -> Option<Self> {
        (half_width > 0.0 && half_width <= 0.5).then_some(Self { half_width })
    }

    /// Half the width of the uniform noise.
    pub fn half_width(&self) -> f64 {
        self.half_width
    }

    /// Standard deviation of the noise before clipping, `half_width / sqrt(3)`.
    pub fn std(&self) -> f64 {
        self.half_width / 3f64.sqrt()
    }

    /// One noisy pull `clip(f + u, 0, 1)` of an arm whose noise-free reward is `f`.
    pub fn pull(&self, f: f64, rng: &mut impl Rng) -> f64 {
        let u = rng.random_range(-self.half_width..self.half_width);
        (f + u).clamp(0.0, 1.0)
    }

    /// The expected pull `E[clip(f + u, 0, 1)]`, the benchmark's figure of merit.
    ///
    /// With `G` the antiderivative of `clip(v, 0, 1)` that vanishes for `v <= 0`, the expectation
    /// is `(G(f + a) - G(f - a)) / 2a` for the half width `a`.
    pub fn expected(&self, f: f64) -> f64 {
        let a = self.half_width;
        (clip_antiderivative(f + a) - clip_antiderivative(f - a)) / (2.0 * a)
    }

    /// The largest expected pull of any arm of a function whose maximum is 1: `1 - a/4`, the
    /// dashed line of Figure 8.
    pub fn max_expected(&self) -> f64 {
        self.expected(1.0)
    }
}

/// `G(v) = ∫_0^v clip(t, 0, 1) dt` for `v >= 0`, and 0 below.
fn clip_antiderivative(v: f64) -> f64 {
    if v <= 0.0 {
        0.0
    } else if v <= 1.0 {
        0.5 * v * v
    } else {
        0.5 + (v - 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn max_expected_is_one_minus_a_quarter_of_the_half_width() {
        let noise = PullNoise::default();
        assert!((noise.max_expected() - 0.9875).abs() < 1e-12);
        // Away from the clipping edges the noise averages out.
        assert!((noise.expected(0.5) - 0.5).abs() < 1e-12);
        // At 0 the clipping lifts the mean by a/4.
        assert!((noise.expected(0.0) - 0.0125).abs() < 1e-12);
    }

    #[test]
    fn expected_matches_the_sample_mean() {
        let noise = PullNoise::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for f in [0.0, 0.02, 0.5, 0.97, 1.0] {
            let n = 200_000;
            let mean = (0..n).map(|_| noise.pull(f, &mut rng)).sum::<f64>() / n as f64;
            assert!((mean - noise.expected(f)).abs() < 1e-3, "f = {f}: {mean}");
        }
    }

    #[test]
    fn half_width_is_checked() {
        assert!(PullNoise::new(0.0).is_none());
        assert!(PullNoise::new(0.6).is_none());
        assert_eq!(PullNoise::new(0.05), Some(PullNoise::default()));
    }
}
