//! Kernel widths fitted by maximising the GP's log marginal likelihood (Section 2.6).
//!
//! The search runs in log-width space by gradient ascent with backtracking, from several
//! starts (the current widths and fixed fractions of each range); σ_a and σ_s stay fixed, since
//! σ_a is the learner's exploration rate rather than a property of the data.

use super::bounds::Bounds;
use super::gp::Gp;

/// Settings of the width fit.
#[derive(Debug, Clone, PartialEq)]
pub struct WidthFit {
    /// Fractions of each dimension's range tried as starting widths, besides the current ones
    /// (default: `[0.05, 0.15, 0.4]`).
    pub start_fractions: Vec<f64>,
    /// Gradient steps per start (default: `60`).
    pub iterations: usize,
    /// Smallest allowed width as a fraction of the range (default: `1e-3`).
    pub min_fraction: f64,
    /// Largest allowed width as a fraction of the range (default: `0.5`). A width at the whole
    /// range says the reward does not depend on that dimension; few demonstrations that barely
    /// vary in it (the grasps' tilts) drive the likelihood there, and the mode search then runs
    /// to that dimension's bounds at no predicted cost. In the grasp sessions of `bench grasp`
    /// a cap of the whole range left the learners exploring at the bounds of the tilts and the
    /// turn; with half the range, and the widths refitted after every trial, the last 10 trials
    /// of 3 runs per object scored 0.52 / 0.69 / 0.74 (paddle, can, box) instead of 0.54 / 0.66
    /// / 0.57, and refitted without the cap 0.27 / 0.33 / 0.36 (the README's "bench grasp").
    pub max_fraction: f64,
}

impl Default for WidthFit {
    fn default() -> Self {
        Self {
            start_fractions: vec![0.05, 0.15, 0.4],
            iterations: 60,
            min_fraction: 1e-3,
            max_fraction: 0.5,
        }
    }
}

/// Log marginal likelihood of a model and its gradient with respect to the log widths.
pub fn log_marginal_likelihood(gp: &Gp) -> (f64, Vec<f64>) {
    let n = gp.len();
    let alpha = gp.alpha();
    let lml = -0.5 * alpha.dot(gp.rewards())
        - gp.chol_diagonal().iter().map(|d| d.ln()).sum::<f64>()
        - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    let k = gp.gram();
    let a = gp.precision();
    let z = gp.scaled_inputs();
    let mut grad = vec![0.0; gp.dim()];
    // ∂K/∂log w_i = K ∘ (z_i − z_i')²; ∂LML = ½ tr((ααᵀ − A) ∂K).
    for j in 0..n {
        for l in 0..n {
            let c = (alpha[j] * alpha[l] - a[(j, l)]) * k[(j, l)];
            if c == 0.0 {
                continue;
            }
            for (i, g) in grad.iter_mut().enumerate() {
                let diff = z[(i, j)] - z[(i, l)];
                *g += 0.5 * c * diff * diff;
            }
        }
    }
    (lml, grad)
}

/// Kernel widths (input units) that maximise the log marginal likelihood of the observations,
/// and that likelihood.
pub fn fit_widths(
    observations: &[(Vec<f64>, f64)],
    bounds: &Bounds,
    signal_std: f64,
    noise_std: f64,
    current: &[f64],
    fit: &WidthFit,
) -> (Vec<f64>, f64) {
    let d = bounds.dim();
    let build = |log_w: &[f64]| {
        let widths: Vec<f64> = log_w.iter().map(|l| l.exp()).collect();
        Gp::with_data(
            signal_std,
            noise_std,
            widths,
            observations.iter().map(|(x, r)| (x.as_slice(), *r)),
        )
    };
    let lo: Vec<f64> = (0..d)
        .map(|i| (fit.min_fraction * bounds.range(i)).ln())
        .collect();
    let hi: Vec<f64> = (0..d)
        .map(|i| (fit.max_fraction * bounds.range(i)).ln())
        .collect();
    let clamp = |v: &mut Vec<f64>| {
        for i in 0..d {
            v[i] = v[i].clamp(lo[i], hi[i]);
        }
    };
    let mut starts: Vec<Vec<f64>> = vec![current.iter().map(|w| w.ln()).collect()];
    for f in &fit.start_fractions {
        starts.push((0..d).map(|i| (f * bounds.range(i)).ln()).collect());
    }
    let mut best = (current.to_vec(), f64::NEG_INFINITY);
    for mut theta in starts {
        clamp(&mut theta);
        let (mut value, mut grad) = log_marginal_likelihood(&build(&theta));
        let mut rate = 0.1;
        for _ in 0..fit.iterations {
            let g_norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            if g_norm < 1e-6 {
                break;
            }
            let mut improved = false;
            while rate > 1e-6 {
                let mut next: Vec<f64> = theta
                    .iter()
                    .zip(&grad)
                    .map(|(t, g)| t + rate * g / g_norm)
                    .collect();
                clamp(&mut next);
                let (v, gr) = log_marginal_likelihood(&build(&next));
                if v.is_finite() && v > value {
                    theta = next;
                    value = v;
                    grad = gr;
                    rate *= 2.0;
                    improved = true;
                    break;
                }
                rate *= 0.5;
            }
            if !improved {
                break;
            }
        }
        if value > best.1 {
            best = (theta.iter().map(|t| t.exp()).collect(), value);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lml_gradient_matches_finite_differences() {
        let obs: Vec<(Vec<f64>, f64)> = (0..15)
            .map(|i| {
                let x = i as f64 / 14.0;
                (
                    vec![x, (x * 7.0).sin() * 0.5 + 0.5],
                    (x * 6.0).sin() * 0.5 + 0.5,
                )
            })
            .collect();
        let gp_at = |w: [f64; 2]| {
            Gp::with_data(
                0.75,
                0.1,
                w.to_vec(),
                obs.iter().map(|(x, r)| (x.as_slice(), *r)),
            )
        };
        let w = [0.2, 0.3];
        let (_, g) = log_marginal_likelihood(&gp_at(w));
        let h: f64 = 1e-5;
        for i in 0..2 {
            let mut wp = w;
            wp[i] *= h.exp();
            let mut wm = w;
            wm[i] *= (-h).exp();
            let fd = (log_marginal_likelihood(&gp_at(wp)).0
                - log_marginal_likelihood(&gp_at(wm)).0)
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-4 * (1.0 + fd.abs()),
                "{fd} vs {}",
                g[i]
            );
        }
    }

    #[test]
    fn fitted_width_tracks_the_data_scale() {
        // A smooth function gets a wider kernel than a wiggly one.
        let bounds = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let make = |freq: f64| -> Vec<(Vec<f64>, f64)> {
            (0..40)
                .map(|i| {
                    let x = i as f64 / 39.0;
                    (vec![x], 0.5 + 0.4 * (freq * x).sin())
                })
                .collect()
        };
        let fit = WidthFit::default();
        let (smooth, _) = fit_widths(&make(3.0), &bounds, 0.75, 0.05, &[0.15], &fit);
        let (wiggly, _) = fit_widths(&make(25.0), &bounds, 0.75, 0.05, &[0.15], &fit);
        assert!(
            smooth[0] > 2.0 * wiggly[0],
            "smooth {smooth:?} wiggly {wiggly:?}"
        );
    }
}
