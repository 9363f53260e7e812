//! Kernel widths fitted to the data (Section 2.6): the most probable widths under the GP's
//! marginal likelihood and a log-normal prior on each width.
//!
//! The paper fits the widths to the demonstrated grasps alone: 7–25 points in six dimensions.
//! There the marginal likelihood keeps rising as the kernels widen, and a plain maximum put every
//! width of every shipped scene at the cap of the whole range; a GP that smooth extrapolates the
//! demonstrations' rewards to the far corners of the bounds (μ ≈ 0.6 in the watering can's),
//! and the learner spent its first 25 trials there. The prior, log(w / range) ~ N(log 0.3, 0.5²),
//! keeps the fit where a handful of grasps can say something: it gave the demonstrations widths
//! of 0.3–0.4 of each range for the box and the can and 0.45–0.65 for the paddle, whose
//! demonstrations do favour wider kernels.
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
    /// Largest allowed width as a fraction of the range (default: `1`: wider kernels are not
    /// identifiable from data inside the box, and few demonstrations otherwise drive the
    /// likelihood to ever wider kernels).
    pub max_fraction: f64,
    /// Median of the log-normal prior on each width, as a fraction of its range (default `0.3`;
    /// `None`: no prior, the plain maximum of the marginal likelihood).
    pub prior_fraction: Option<f64>,
    /// Standard deviation of the prior's log width (default `0.5`: a width within a factor of
    /// e^±0.5 ≈ 0.6–1.65 of the median is one standard deviation away).
    pub prior_log_std: f64,
}

impl Default for WidthFit {
    fn default() -> Self {
        Self {
            start_fractions: vec![0.05, 0.15, 0.4],
            iterations: 60,
            min_fraction: 1e-3,
            max_fraction: 1.0,
            prior_fraction: Some(0.3),
            prior_log_std: 0.5,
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

/// The log prior density of log widths `log_w` (up to a constant) and its gradient, for the
/// prior of `fit` over `bounds`; zero without one.
fn log_prior(log_w: &[f64], bounds: &Bounds, fit: &WidthFit) -> (f64, Vec<f64>) {
    let Some(fraction) = fit.prior_fraction else {
        return (0.0, vec![0.0; log_w.len()]);
    };
    let var = fit.prior_log_std * fit.prior_log_std;
    let mut value = 0.0;
    let grad = log_w
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let d = l - (fraction * bounds.range(i)).ln();
            value -= 0.5 * d * d / var;
            -d / var
        })
        .collect();
    (value, grad)
}

/// Kernel widths (input units) that maximise the log marginal likelihood of the observations
/// plus the log prior of `fit`, and that sum.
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
    let objective = |log_w: &[f64]| {
        let (lml, mut grad) = log_marginal_likelihood(&build(log_w));
        let (prior, prior_grad) = log_prior(log_w, bounds, fit);
        for (g, p) in grad.iter_mut().zip(prior_grad) {
            *g += p;
        }
        (lml + prior, grad)
    };
    let mut best = (current.to_vec(), f64::NEG_INFINITY);
    for mut theta in starts {
        clamp(&mut theta);
        let (mut value, mut grad) = objective(&theta);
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
                let (v, gr) = objective(&next);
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

    /// The watering can's ten demonstrated grasps (scenes/grasps/watering-can.csv) in its bounds.
    fn can_demonstrations() -> (Vec<(Vec<f64>, f64)>, Bounds) {
        let rows = [
            [-0.0748, -0.0419, 0.1740, -0.1352, -0.0401, 0.0921, 0.157],
            [-0.0744, -0.0370, 0.1937, 0.1477, -0.0066, 0.0147, 0.110],
            [-0.0946, -0.0324, 0.1691, -0.1288, 0.1007, 0.2828, 0.195],
            [-0.0550, -0.0325, 0.1616, -0.0036, -0.0201, -0.2145, 0.040],
            [-0.0930, -0.0325, 0.1712, -0.0447, -0.2173, -0.2620, 0.000],
            [-0.0623, -0.0191, 0.1626, 0.0259, 0.0967, 0.0184, 0.154],
            [-0.0038, -0.0009, 0.1639, 0.0523, 0.1090, 0.0602, 0.427],
            [0.0234, -0.0317, 0.1784, 0.2646, -0.0338, 0.0671, 0.372],
            [-0.0069, -0.0325, 0.1831, 0.1601, -0.0373, 0.1357, 0.112],
            [0.0234, -0.0101, 0.1895, 0.0016, 0.0314, 0.0295, 0.494],
        ];
        let bounds = Bounds::new(vec![
            [-0.11, 0.05],
            [-0.06, 0.02],
            [0.15, 0.21],
            [-0.3, 0.3],
            [-0.3, 0.3],
            [-0.8, 0.8],
        ])
        .unwrap();
        let obs = rows.iter().map(|r| (r[..6].to_vec(), r[6])).collect();
        (obs, bounds)
    }

    #[test]
    fn the_width_prior_keeps_a_few_demonstrations_from_widening_every_kernel_to_the_cap() {
        let (obs, bounds) = can_demonstrations();
        let start: Vec<f64> = (0..6).map(|i| 0.15 * bounds.range(i)).collect();
        let fractions = |fit: &WidthFit| -> Vec<f64> {
            let (w, _) = fit_widths(&obs, &bounds, 0.75, 0.1, &start, fit);
            (0..6).map(|i| w[i] / bounds.range(i)).collect()
        };
        let plain = fractions(&WidthFit {
            prior_fraction: None,
            ..WidthFit::default()
        });
        assert!(plain.iter().all(|f| *f > 0.9), "plain maximum {plain:?}");
        let with_prior = fractions(&WidthFit::default());
        assert!(
            with_prior.iter().all(|f| (0.2..0.6).contains(f)),
            "with the prior {with_prior:?}"
        );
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
