//! The 1-D benchmark's reward functions: degree-7 B-splines through random control points.

use rand::Rng;

use super::reward_function::RewardFunction;

/// How the random splines of the 1-D benchmark are drawn.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SplineParams {
    /// Polynomial degree of the B-spline (default: `7`, the paper's "7th order spline").
    pub degree: usize,
    /// Number of control points, drawn uniformly in [0, 1] (default: `8`, the fewest for degree
    /// 7: a single degree-7 polynomial piece, a Bézier curve, with one to three local maxima on
    /// most draws). With a clamped uniform knot vector the curve has `control_points - degree`
    /// polynomial pieces; more pieces make more local maxima (see the benchmark's notes).
    pub control_points: usize,
    /// Number of grid points on which the spline's range is found before it is rescaled to
    /// span [0, 1] (default: `4097`); the extremes are then refined by golden-section search.
    pub range_grid: usize,
}

impl Default for SplineParams {
    fn default() -> Self {
        Self {
            degree: 7,
            control_points: 8,
            range_grid: 4097,
        }
    }
}

impl SplineParams {
    /// The correlation length of the random splines at the centre of the interval: the distance
    /// `d` at which the prior correlation of `f(1/2)` and `f(1/2 + d)` falls to `exp(-1/2)`, the
    /// correlation of a Gaussian kernel one length scale apart.
    ///
    /// With independent, identically distributed control points the spline's covariance is
    /// proportional to `Σ_i B_i(x) B_i(y)`, so this depends on the generator only, never on the
    /// function a run is on. It is the natural kernel width for a GP policy on these functions.
    pub fn correlation_length(&self) -> f64 {
        let basis = |x: f64| -> Vec<f64> {
            (0..self.control_points)
                .map(|i| {
                    let mut control = vec![0.0; self.control_points];
                    control[i] = 1.0;
                    raw_spline(
                        self.degree,
                        &clamped_knots(self.degree, self.control_points),
                        &control,
                        x,
                    )
                })
                .collect()
        };
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
        let centre = basis(0.5);
        let target = (-0.5f64).exp();
        let correlation = |d: f64| {
            let other = basis(0.5 + d);
            dot(&centre, &other) / (dot(&centre, &centre) * dot(&other, &other)).sqrt()
        };
        // The correlation falls monotonically from 1 near the centre: bisect on [0, 1/2].
        let (mut lo, mut hi) = (0.0, 0.5);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if correlation(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// The clamped uniform knot vector of a degree-`p` B-spline with `n` control points.
fn clamped_knots(p: usize, n: usize) -> Vec<f64> {
    let spans = n - p;
    let mut knots = vec![0.0; p + 1];
    knots.extend((1..spans).map(|i| i as f64 / spans as f64));
    knots.extend(std::iter::repeat_n(1.0, p + 1));
    knots
}

/// A degree-`p` B-spline with these knots and control values at `x`, by de Boor's algorithm.
fn raw_spline(p: usize, knots: &[f64], control: &[f64], x: f64) -> f64 {
    let n = control.len();
    let x = x.clamp(0.0, 1.0);
    // The knot span k with knots[k] <= x < knots[k + 1], the last span closed at 1.
    let k = (p..n).rev().find(|&k| knots[k] <= x).unwrap_or(p);
    let mut d: Vec<f64> = (0..=p).map(|j| control[j + k - p]).collect();
    for r in 1..=p {
        for j in (r..=p).rev() {
            let left = knots[j + k - p];
            let right = knots[j + 1 + k - r];
            let alpha = (x - left) / (right - left);
            d[j] = (1.0 - alpha) * d[j - 1] + alpha * d[j];
        }
    }
    d[p]
}

/// A clamped uniform B-spline on [0, 1], affinely rescaled so that its minimum is 0 and its
/// maximum 1.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineFunction {
    degree: usize,
    knots: Vec<f64>,
    control: Vec<f64>,
    lo: f64,
    hi: f64,
    argmax: f64,
}

impl SplineFunction {
    /// Draws control points uniformly in [0, 1] and rescales the spline to span [0, 1].
    ///
    /// # Panics
    /// If `params.control_points <= params.degree` or `params.range_grid < 3` (a bug in the caller).
    pub fn random(params: &SplineParams, rng: &mut impl Rng) -> Self {
        assert!(params.control_points > params.degree && params.range_grid >= 3);
        loop {
            let control: Vec<f64> = (0..params.control_points).map(|_| rng.random()).collect();
            if let Some(f) = Self::from_control_points(params, control) {
                return f;
            }
        }
    }

    /// The rescaled spline through `control`, or `None` if the curve is (numerically) flat.
    pub fn from_control_points(params: &SplineParams, control: Vec<f64>) -> Option<Self> {
        let p = params.degree;
        let knots = clamped_knots(p, control.len());
        let mut f = Self {
            degree: p,
            knots,
            control,
            lo: 0.0,
            hi: 1.0,
            argmax: 0.0,
        };
        let grid = params.range_grid;
        let step = 1.0 / (grid - 1) as f64;
        let (mut i_min, mut i_max) = (0, 0);
        let (mut v_min, mut v_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..grid {
            let v = f.raw(i as f64 * step);
            if v < v_min {
                (v_min, i_min) = (v, i);
            }
            if v > v_max {
                (v_max, i_max) = (v, i);
            }
        }
        let (x_min, v_min) = refine(|x| -f.raw(x), i_min as f64 * step, step);
        let (x_max, v_max) = refine(|x| f.raw(x), i_max as f64 * step, step);
        let (lo, hi) = (-v_min, v_max);
        debug_assert!(x_min >= 0.0);
        if hi - lo < 1e-9 {
            return None;
        }
        f.lo = lo;
        f.hi = hi;
        f.argmax = x_max;
        Some(f)
    }

    /// The spline before rescaling.
    fn raw(&self, x: f64) -> f64 {
        raw_spline(self.degree, &self.knots, &self.control, x)
    }
}

/// Golden-section search for the maximum of `g` in `[x0 - step, x0 + step] ∩ [0, 1]`, returning
/// the best of the bracket's result and `x0` itself.
fn refine(g: impl Fn(f64) -> f64, x0: f64, step: f64) -> (f64, f64) {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = ((x0 - step).max(0.0), (x0 + step).min(1.0));
    for _ in 0..60 {
        let c = b - ratio * (b - a);
        let d = a + ratio * (b - a);
        if g(c) > g(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let x = 0.5 * (a + b);
    if g(x) >= g(x0) {
        (x, g(x))
    } else {
        (x0, g(x0))
    }
}

impl RewardFunction for SplineFunction {
    fn dims(&self) -> usize {
        1
    }

    fn value(&self, x: &[f64]) -> f64 {
        ((self.raw(x[0]) - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    fn argmax(&self) -> Vec<f64> {
        vec![self.argmax]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn spline_spans_zero_to_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let f = SplineFunction::random(&SplineParams::default(), &mut rng);
            let values: Vec<f64> = (0..=1000).map(|i| f.value(&[i as f64 / 1000.0])).collect();
            let max = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let min = values.iter().cloned().fold(f64::INFINITY, f64::min);
            assert!(max > 0.999 && max <= 1.0, "max {max}");
            assert!((0.0..0.001).contains(&min), "min {min}");
            assert!(f.value(&f.argmax()) > 0.999_999);
        }
    }

    #[test]
    fn correlation_length_matches_the_gaussian_approximation_for_many_pieces() {
        // With many pieces the basis functions are nearly Gaussian, and the correlation length
        // approaches h sqrt((p + 1) / 6): a degree-p basis function is close to a Gaussian of
        // variance (p + 1) h² / 12, and the covariance is their convolution.
        let params = SplineParams {
            control_points: 16,
            ..SplineParams::default()
        };
        let h = 1.0 / 9.0;
        let approx = h * (8.0f64 / 6.0).sqrt();
        let exact = params.correlation_length();
        assert!((exact - approx).abs() < 0.1 * approx, "{exact} vs {approx}");
    }

    #[test]
    fn constant_control_points_give_a_constant_spline_and_are_rejected() {
        let params = SplineParams::default();
        assert!(SplineFunction::from_control_points(&params, vec![0.3; 8]).is_none());
    }

    #[test]
    fn clamped_spline_interpolates_its_end_control_points() {
        let params = SplineParams::default();
        let mut control = vec![0.5; 8];
        control[0] = 0.0;
        control[7] = 1.0;
        let f = SplineFunction::from_control_points(&params, control).unwrap();
        // The raw spline starts at the first and ends at the last control point.
        assert!(f.raw(0.0).abs() < 1e-12);
        assert!((f.raw(1.0) - 1.0).abs() < 1e-12);
    }
}
