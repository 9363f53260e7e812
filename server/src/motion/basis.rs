//! Gaussian basis functions over the phase and the normalised weighted sum `f(x)` built on them.

/// M Gaussian basis functions `ψ_i(x) = exp(−h_i (x − c_i)²)` with centres spaced evenly in time
/// over `[0, τ]` (so `c_i = exp(−α_x i / (M − 1))`) and widths from the spacing of the centres.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianBasis {
    centres: Vec<f64>,
    widths: Vec<f64>,
}

impl GaussianBasis {
    /// `count` (≥ 2) basis functions for a canonical system with decay `alpha_x`.
    pub fn new(count: usize, alpha_x: f64) -> Self {
        let count = count.max(2);
        let centres: Vec<f64> = (0..count)
            .map(|i| (-alpha_x * i as f64 / (count - 1) as f64).exp())
            .collect();
        // Neighbouring functions cross at about half height (the usual choice of Ijspeert et al.).
        let mut widths: Vec<f64> = centres
            .windows(2)
            .map(|w| 1.0 / ((w[1] - w[0]) * (w[1] - w[0])))
            .collect();
        widths.push(*widths.last().unwrap_or(&1.0));
        Self { centres, widths }
    }

    /// Number of basis functions M.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Always false: a basis has at least two functions.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The centres c_i in phase units.
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// The activations ψ_i(x), written into `out` (length M).
    pub fn activations_into(&self, x: f64, out: &mut [f64]) {
        for ((o, c), h) in out.iter_mut().zip(&self.centres).zip(&self.widths) {
            *o = (-h * (x - c) * (x - c)).exp();
        }
    }

    /// The activations ψ_i(x).
    pub fn activations(&self, x: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.len()];
        self.activations_into(x, &mut out);
        out
    }

    /// The same sum from activations `psi` computed once for phase `x` (the shared clock lets
    /// every DMP of a step reuse them).
    pub fn weighted_sum_from(psi: &[f64], x: f64, weights: &[f64]) -> f64 {
        let den: f64 = psi.iter().sum();
        let num: f64 = psi.iter().zip(weights).map(|(p, w)| p * w).sum();
        if den > 1e-300 { num * x / den } else { 0.0 }
    }

    /// `Σ ψ_j(x) w_j x / Σ ψ_i(x)`: the forcing term of Eq. (3) and the strength v(x) of Sec. 3.3.
    pub fn weighted_sum(&self, x: f64, weights: &[f64]) -> f64 {
        let mut num = 0.0;
        let mut den = 0.0;
        for ((c, h), w) in self.centres.iter().zip(&self.widths).zip(weights) {
            let psi = (-h * (x - c) * (x - c)).exp();
            num += psi * w;
            den += psi;
        }
        if den > 1e-300 { num * x / den } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_span_the_phase_and_constant_weights_give_x() {
        let b = GaussianBasis::new(20, 4.0);
        assert_eq!(b.len(), 20);
        assert!((b.centres()[0] - 1.0).abs() < 1e-15);
        assert!((b.centres()[19] - (-4.0f64).exp()).abs() < 1e-15);
        let w = vec![2.0; 20];
        for x in [1.0, 0.5, 0.1, 0.02] {
            assert!((b.weighted_sum(x, &w) - 2.0 * x).abs() < 1e-12);
            let psi = b.activations(x);
            assert!((GaussianBasis::weighted_sum_from(&psi, x, &w) - 2.0 * x).abs() < 1e-12);
        }
    }
}
