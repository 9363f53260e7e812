//! The Continuum Gaussian Bandits learner (Algorithm 1): ask for the next action, tell its reward.

use super::bounds::Bounds;
use super::error::{LearnerError, check_finite};
use super::gp::Gp;
use super::hyperparameters::{WidthFit, fit_widths};
use super::mode_search::{Maximum, SearchStats, find_maxima, resume_unconverged_leader};
use super::params::LearnerParams;
use serde::{Deserialize, Serialize};

/// One tried action and its reward.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// The action, in the learner's input coordinates (for grasps: the object frame).
    pub x: Vec<f64>,
    /// The reward, in [0, 1].
    pub reward: f64,
}

/// The learner's answer to "what next?".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Suggestion {
    /// The action with the largest merit found.
    pub x: Vec<f64>,
    /// Posterior mean μ(x).
    pub mean: f64,
    /// Latent standard deviation σ(x) (the uncertainty of the expected reward, without noise).
    pub std: f64,
    /// Merit M(x) = μ(x) + κσ(x) (κ = 1 for CGB).
    pub merit: f64,
    /// Exploitation ratio μ/M (0 when M ≤ 0).
    pub exploitation: f64,
    /// Number of distinct local maxima found.
    pub maxima: usize,
    /// The paper's convergence criterion: `x` is a confirmed local maximum and μ(x) exceeds the
    /// merit of every other distinct maximum (vacuously true when only one maximum was found;
    /// false with no data).
    pub converged: bool,
    /// The distinct maxima, best merit first (the first is `x`).
    pub candidates: Vec<Maximum>,
    /// Statistics of the search.
    pub stats: SearchStats,
}

/// A CGB learner: a GP model of the reward over a box of actions and the mode search on its
/// merit. Pure computation: no IO, every random choice seeded by the caller.
#[derive(Debug, Clone)]
pub struct Learner {
    bounds: Bounds,
    params: LearnerParams,
    gp: Gp,
    observations: Vec<Observation>,
}

impl Learner {
    /// A learner with no data. Checks `params` against `bounds`.
    pub fn new(bounds: Bounds, params: LearnerParams) -> Result<Self, LearnerError> {
        Self::with_observations(bounds, params, Vec::new())
    }

    /// A learner that starts from prior observations (Section 2.6: demonstrated grasps with
    /// their rewards), which count like any other data. Checks everything before building.
    pub fn with_observations(
        bounds: Bounds,
        params: LearnerParams,
        observations: Vec<Observation>,
    ) -> Result<Self, LearnerError> {
        params.validate(&bounds)?;
        for o in &observations {
            check_observation(&bounds, &o.x, o.reward)?;
        }
        let gp = Gp::with_data(
            params.signal_std,
            params.noise_std,
            params.kernel_widths.clone(),
            observations.iter().map(|o| (o.x.as_slice(), o.reward)),
        );
        Ok(Self {
            bounds,
            params,
            gp,
            observations,
        })
    }

    /// Adds an observation (O(N²)). Refuses, changing nothing, a point of the wrong dimension,
    /// outside the bounds or not finite, and a reward outside [0, 1].
    pub fn tell(&mut self, x: &[f64], reward: f64) -> Result<(), LearnerError> {
        check_observation(&self.bounds, x, reward)?;
        self.gp.push(x, reward);
        self.observations.push(Observation {
            x: x.to_vec(),
            reward,
        });
        Ok(())
    }

    /// The next action to try: the best of the local maxima of μ + σ found from every stored
    /// sample. With no data: the centre of the bounds, whose merit is σ_a.
    pub fn ask(&self) -> Suggestion {
        self.ask_with_exploration(self.params.search.exploration)
    }

    /// Like [`Learner::ask`] with the merit μ + κσ (GP-UCB uses κ = √β_t).
    pub fn ask_with_exploration(&self, kappa: f64) -> Suggestion {
        let mut search = self.params.search.clone();
        search.exploration = kappa.max(0.0);
        let mut starts: Vec<Vec<f64>> = self.observations.iter().map(|o| o.x.clone()).collect();
        // Repeated actions climb the same path: start once from each distinct one.
        starts.sort_by(|a, b| {
            a.iter()
                .zip(b)
                .map(|(p, q)| p.total_cmp(q))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        starts.dedup();
        if starts.is_empty() {
            let x = self.bounds.centre();
            let (mean, std) = self.gp.predict(&x);
            let merit = mean + search.exploration * std;
            return Suggestion {
                candidates: vec![Maximum {
                    x: x.clone(),
                    mean,
                    std,
                    merit,
                    converged: false,
                    starts: 0,
                }],
                x,
                mean,
                std,
                merit,
                exploitation: ratio(mean, merit),
                maxima: 0,
                converged: false,
                stats: SearchStats::default(),
            };
        }
        let (candidates, mut stats) = find_maxima(&self.gp, &self.bounds, &starts, &search);
        // Algorithm 1 climbs every start "while not converged": a leader stopped by the
        // iteration cap climbs on before it is chosen.
        let candidates =
            resume_unconverged_leader(&self.gp, &self.bounds, candidates, &search, &mut stats);
        let best = candidates[0].clone();
        // The paper's criterion, for a leader that is a confirmed maximum.
        let converged = best.converged && candidates[1..].iter().all(|m| best.mean > m.merit);
        Suggestion {
            x: best.x,
            mean: best.mean,
            std: best.std,
            merit: best.merit,
            exploitation: ratio(best.mean, best.merit),
            maxima: candidates.len(),
            converged,
            candidates,
            stats,
        }
    }

    /// μ and σ at `x` (input coordinates).
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        self.gp.predict(x)
    }

    /// Checks an observation against `bounds` as [`Learner::tell`] would, without telling it.
    pub fn check_observation(bounds: &Bounds, x: &[f64], reward: f64) -> Result<(), LearnerError> {
        check_observation(bounds, x, reward)
    }

    /// The action box.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The settings, with the kernel widths currently in use.
    pub fn params(&self) -> &LearnerParams {
        &self.params
    }

    /// Every observation, in the order told (prior data first).
    pub fn observations(&self) -> &[Observation] {
        &self.observations
    }

    /// The GP model.
    pub fn gp(&self) -> &Gp {
        &self.gp
    }

    /// The observed action with the highest posterior mean (robust to noisy rewards), with its
    /// index and mean.
    pub fn best(&self) -> Option<(usize, &Observation, f64)> {
        // At the training inputs μ = Kα = t − σ_s²α, since (K + σ_s² I)α = t: O(N), where
        // predicting each point would cost O(N³) in all.
        let noise = self.gp.effective_noise_var();
        let (t, alpha) = (self.gp.rewards(), self.gp.alpha());
        self.observations
            .iter()
            .enumerate()
            .map(|(i, o)| (i, o, t[i] - noise * alpha[i]))
            .max_by(|a, b| a.2.total_cmp(&b.2))
    }

    /// Fits the kernel widths to the data by maximising the log marginal likelihood and rebuilds
    /// the model (O(N³) per likelihood evaluation). Returns the log marginal likelihood reached.
    pub fn fit_widths(&mut self, fit: &WidthFit) -> f64 {
        let data: Vec<(Vec<f64>, f64)> = self
            .observations
            .iter()
            .map(|o| (o.x.clone(), o.reward))
            .collect();
        let (widths, lml) = fit_widths(
            &data,
            &self.bounds,
            self.params.signal_std,
            self.params.noise_std,
            &self.params.kernel_widths,
            fit,
        );
        self.params.kernel_widths = widths;
        self.gp = Gp::with_data(
            self.params.signal_std,
            self.params.noise_std,
            self.params.kernel_widths.clone(),
            data.iter().map(|(x, r)| (x.as_slice(), *r)),
        );
        lml
    }
}

fn ratio(mean: f64, merit: f64) -> f64 {
    if merit > 0.0 { mean / merit } else { 0.0 }
}

fn check_observation(bounds: &Bounds, x: &[f64], reward: f64) -> Result<(), LearnerError> {
    bounds.check_point("x", x)?;
    check_finite("reward", &[reward])?;
    if !(0.0..=1.0).contains(&reward) {
        return Err(LearnerError::OutOfRange {
            field: "reward",
            value: reward,
            min: 0.0,
            max: 1.0,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};

    /// Asserts that `tell` would accept every point an answer reports.
    fn assert_all_points_in_bounds(b: &Bounds, s: &Suggestion) {
        assert!(
            b.check_point("x", &s.x).is_ok(),
            "x = {:?} outside {b:?}",
            s.x
        );
        for m in &s.candidates {
            assert!(
                b.check_point("x", &m.x).is_ok(),
                "candidate {:?} outside {b:?}",
                m.x
            );
        }
    }

    #[test]
    fn ask_points_lie_within_ends_that_scaling_cannot_represent() {
        // Issue 13's watering-can bounds: with a kernel width of 0.67 m along x,
        // (0.18 / 0.67) · 0.67 = 0.18000000000000002, one rounding unit past the upper end.
        let b = Bounds::new(vec![
            [-0.16, 0.18],
            [-0.1, 0.1],
            [0.04, 0.25],
            [-0.8, 0.8],
            [-0.8, 0.8],
            [-1.6, 1.6],
        ])
        .unwrap();
        let mut p = LearnerParams::for_bounds(&b);
        p.kernel_widths[0] = 0.67;
        let mut l = Learner::new(b.clone(), p).unwrap();
        // Rewards grow towards the upper end of x and the corner (−0.1, 0.04, −0.8, 0.8, −1.6),
        // so the best maxima sit on the bounds.
        let reward = |x: &[f64]| ((x[0] + 0.16) / 0.34).clamp(0.0, 1.0);
        l.tell(&[0.18, -0.1, 0.04, -0.8, 0.8, -1.6], 1.0).unwrap();
        l.tell(&[0.0, 0.0, 0.1, 0.0, 0.0, 0.0], 0.4).unwrap();
        for _ in 0..20 {
            let s = l.ask();
            assert_all_points_in_bounds(&b, &s);
            l.tell(&s.x, reward(&s.x)).unwrap();
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(13), ..ProptestConfig::default() })]

        #[test]
        fn tell_accepts_every_point_ask_reports(seed in any::<u64>(), d in 1usize..=6, n in 0usize..12) {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            // Ends in hundredths, most of them not exactly representable, at three scales.
            let scale = [1e-3, 1.0, 1e3][rng.random_range(0..3)];
            let intervals: Vec<[f64; 2]> = (0..d)
                .map(|_| {
                    let lo = rng.random_range(-300i32..300) as f64 / 100.0;
                    let hi = lo + rng.random_range(1i32..300) as f64 / 100.0;
                    [lo * scale, hi * scale]
                })
                .collect();
            let b = Bounds::new(intervals).unwrap();
            let mut p = LearnerParams::for_bounds(&b);
            for (i, w) in p.kernel_widths.iter_mut().enumerate() {
                *w = b.range(i) * rng.random_range(0.05..0.8);
            }
            // Samples on the ends and inside, so that maxima reach the bounds.
            let point = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
                (0..d)
                    .map(|i| match rng.random_range(0..3) {
                        0 => b.lo(i),
                        1 => b.hi(i),
                        _ => b.lo(i) + b.range(i) * rng.random::<f64>(),
                    })
                    .collect()
            };
            let prior: Vec<Observation> = (0..n)
                .map(|_| Observation { x: point(&mut rng), reward: rng.random() })
                .collect();
            let mut l = Learner::with_observations(b.clone(), p, prior).unwrap();
            for _ in 0..8 {
                let s = l.ask();
                for x in std::iter::once(&s.x).chain(s.candidates.iter().map(|m| &m.x)) {
                    prop_assert!(b.check_point("x", x).is_ok(), "{:?} outside {:?}", x, b);
                }
                prop_assert!(l.tell(&s.x, rng.random()).is_ok());
            }
        }
    }

    fn learner_1d() -> Learner {
        let b = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let mut p = LearnerParams::for_bounds(&b);
        p.kernel_widths = vec![0.08];
        Learner::new(b, p).unwrap()
    }

    #[test]
    fn empty_learner_asks_for_the_centre_with_merit_sigma_a() {
        let s = learner_1d().ask();
        assert_eq!(s.x, vec![0.5]);
        assert!((s.merit - 0.75).abs() < 1e-12);
        assert_eq!(s.maxima, 0);
        assert!(!s.converged);
    }

    #[test]
    fn bad_tells_change_nothing() {
        let mut l = learner_1d();
        l.tell(&[0.2], 0.5).unwrap();
        assert!(l.tell(&[0.2, 0.3], 0.5).is_err());
        assert!(l.tell(&[f64::NAN], 0.5).is_err());
        assert!(l.tell(&[0.2], 1.5).is_err());
        assert!(l.tell(&[1.2], 0.5).is_err());
        assert_eq!(l.observations().len(), 1);
        assert_eq!(l.gp().len(), 1);
    }

    #[test]
    fn learner_converges_on_the_peak_of_a_noiseless_bandit() {
        let mut l = learner_1d();
        let f = |x: f64| (-((x - 0.7) / 0.12).powi(2)).exp() * 0.9 + 0.05;
        for x in [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0] {
            l.tell(&[x], f(x)).unwrap();
        }
        for _ in 0..40 {
            let s = l.ask();
            l.tell(&s.x, f(s.x[0])).unwrap();
        }
        let s = l.ask();
        assert!((s.x[0] - 0.7).abs() < 0.03, "{s:?}");
        assert!(s.exploitation > 0.8, "{}", s.exploitation);
        let (i, best, mean) = l.best().unwrap();
        assert!((best.x[0] - 0.7).abs() < 0.05);
        assert!((mean - l.predict(&l.observations()[i].x).0).abs() < 1e-9);
    }

    #[test]
    fn an_unconverged_leader_climbs_on_and_is_never_called_converged() {
        // Issue 13: ask returned candidates[0] without checking that its ascent converged, and
        // with one maximum found the paper's criterion held vacuously.
        let b = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let mut p = LearnerParams::for_bounds(&b);
        p.kernel_widths = vec![0.1];
        p.search.max_iterations = 1;
        p.search.max_stretch = 1.0;
        let mut l = Learner::new(b.clone(), p.clone()).unwrap();
        l.tell(&[0.2], 0.3).unwrap();
        l.tell(&[0.5], 0.9).unwrap();
        let s = l.ask();
        let (raw, _) = find_maxima(l.gp(), &b, &[vec![0.2], vec![0.5]], &p.search);
        assert!(!raw[0].converged);
        // The leader climbed on: more steps than the single one each start had.
        assert!(s.stats.steps > 2 && s.merit >= raw[0].merit, "{s:?}");
        assert!(!s.converged || s.candidates[0].converged, "{s:?}");
        // With the default budget the same data converge: the leader is a confirmed maximum,
        // and `converged` is the paper's criterion over the maxima found (the lone sample at
        // 0.5 has a maximum of the merit on either side; the search may find both).
        p.search = crate::learner::SearchParams::default();
        let l = Learner::with_observations(b, p, l.observations().to_vec()).unwrap();
        let s = l.ask();
        assert!(s.candidates.iter().all(|m| m.converged), "{s:?}");
        let criterion = s.candidates[1..].iter().all(|m| s.mean > m.merit);
        assert_eq!(s.converged, criterion, "{s:?}");
    }

    #[test]
    fn prior_observations_count_like_any_data() {
        let b = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let p = LearnerParams::for_bounds(&b);
        let obs = vec![
            Observation {
                x: vec![0.3],
                reward: 0.9,
            },
            Observation {
                x: vec![0.8],
                reward: 0.1,
            },
        ];
        let mut told = Learner::new(b.clone(), p.clone()).unwrap();
        for o in &obs {
            told.tell(&o.x, o.reward).unwrap();
        }
        let prior = Learner::with_observations(b, p, obs).unwrap();
        // Incremental and one-shot factorisations agree up to rounding.
        assert!((told.ask().x[0] - prior.ask().x[0]).abs() < 1e-9);
        assert!(prior.ask().x[0] < 0.55);
    }
}
