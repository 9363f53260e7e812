//! The benchmark run: every policy on the same reward functions and noise streams, each pull's
//! expected reward and computation time recorded.

use std::time::Instant;

use thiserror::Error;

use super::bumps::{BumpFunction, BumpParams};
use super::noise::PullNoise;
use super::policy::{Convergence, PolicyError};
use super::policy_kind::{PolicyKind, PolicyParams};
use super::reward_function::RewardFunction;
use super::seeds::{Stream, rng_for};
use super::spline::{SplineFunction, SplineParams};
use crate::learner::{DEFAULT_NOISE_STD, DEFAULT_WIDTH_FRACTION};

/// What the benchmark runs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchmarkParams {
    /// Number of arm coordinates: 1 (splines) or more (Gaussian bumps) (default: `1`).
    pub dims: usize,
    /// Number of random reward functions (default: `100`, as in the paper).
    pub functions: usize,
    /// Pulls of every policy (default: `55`, as in Figure 8).
    pub trials: usize,
    /// Pulls of the policies in `long_policies` (default: `1000` in 1-D, as in Figure 8). Their
    /// first `trials` pulls are the short run: no policy knows the horizon, so a longer run
    /// starts exactly as the short one.
    pub long_trials: usize,
    /// Policies run for `long_trials` (default: UCBC, CAB1, Zooming).
    pub long_policies: Vec<PolicyKind>,
    /// Policies run (default: all six).
    pub policies: Vec<PolicyKind>,
    /// Pulls averaged for Table 1's mean reward and time per pull (default: `50`).
    pub table_pulls: usize,
    /// Seed of every random stream (default: `2010`).
    pub seed: u64,
    /// The pull noise (default: uniform of half width 0.05).
    pub noise: PullNoise,
    /// The 1-D reward functions.
    pub spline: SplineParams,
    /// The multi-dimensional reward functions (`dims` is overridden by the field above).
    pub bumps: BumpParams,
    /// The policies' parameters.
    pub policy: PolicyParams,
}

impl BenchmarkParams {
    /// The paper's 1-D benchmark (Section 4.1). CGB and GP-UCB use the learner's default GP:
    /// σ_a = 0.75, σ_s = 0.1 and a kernel width of 15 % of the range, untuned.
    pub fn one_dimensional() -> Self {
        let spline = SplineParams::default();
        let noise = PullNoise::default();
        Self {
            dims: 1,
            functions: 100,
            trials: 55,
            long_trials: 1000,
            long_policies: vec![PolicyKind::Ucbc, PolicyKind::Cab1, PolicyKind::Zooming],
            policies: PolicyKind::ALL.to_vec(),
            table_pulls: 50,
            seed: 2010,
            noise,
            spline,
            bumps: BumpParams::default(),
            policy: PolicyParams::for_gp(1, DEFAULT_WIDTH_FRACTION, DEFAULT_NOISE_STD),
        }
    }

    /// The multi-dimensional variant on `[0, 1]^dims` with Gaussian-bump reward functions, 20
    /// of them; the long runs are off (UCBC alone has 10^dims cells). The GP policies use the
    /// bumps' mean standard deviation as kernel width: the 15 % default suits the 1-D splines,
    /// but in 6-D it leaves σ at its prior almost everywhere.
    pub fn multi_dimensional(dims: usize) -> Self {
        let bumps = BumpParams {
            dims,
            ..BumpParams::default()
        };
        let width = 0.5 * (bumps.width[0] + bumps.width[1]);
        Self {
            dims,
            functions: 20,
            long_trials: 0,
            bumps,
            policy: PolicyParams::for_gp(dims, width, DEFAULT_NOISE_STD),
            ..Self::one_dimensional()
        }
    }

    /// Pulls of `kind`.
    pub fn horizon(&self, kind: PolicyKind) -> usize {
        if self.long_policies.contains(&kind) {
            self.trials.max(self.long_trials)
        } else {
            self.trials
        }
    }

    /// Reward function number `index`.
    pub fn function(&self, index: usize) -> Box<dyn RewardFunction> {
        let mut rng = rng_for(self.seed, Stream::Function, index as u64);
        if self.dims == 1 {
            Box::new(SplineFunction::random(&self.spline, &mut rng))
        } else {
            let params = BumpParams {
                dims: self.dims,
                ..self.bumps
            };
            Box::new(BumpFunction::random(&params, &mut rng))
        }
    }
}

/// One policy's pulls on one reward function.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunRecord {
    /// Index of the reward function.
    pub function: usize,
    /// The arm of each pull.
    pub arms: Vec<Vec<f64>>,
    /// The noisy, clipped reward each pull returned.
    pub rewards: Vec<f64>,
    /// The expected reward `E[clip(f(x) + u, 0, 1)]` of each pull: the figure of merit.
    pub expected: Vec<f64>,
    /// Wall-clock time of each pull's `ask` plus `tell`, in seconds. Not reproducible.
    #[serde(skip)]
    pub compute_seconds: Vec<f64>,
    /// The policy's convergence measures at each ask, where it has them.
    pub convergence: Vec<Option<Convergence>>,
}

/// Every run of one policy.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PolicyRuns {
    /// The policy.
    pub policy: PolicyKind,
    /// Pulls per run.
    pub horizon: usize,
    /// One run per reward function, in function order.
    pub runs: Vec<RunRecord>,
}

impl PolicyRuns {
    /// The expected reward of each pull, averaged over the reward functions.
    pub fn mean_curve(&self) -> Vec<f64> {
        let n = self.runs.len().max(1) as f64;
        (0..self.horizon)
            .map(|t| self.runs.iter().map(|r| r.expected[t]).sum::<f64>() / n)
            .collect()
    }
}

/// The result of a benchmark.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchmarkResult {
    /// What was run.
    pub params: BenchmarkParams,
    /// The largest expected reward of any arm, the same for every function: the dashed line.
    pub max_expected: f64,
    /// One entry per policy, in the order of `params.policies`.
    pub policies: Vec<PolicyRuns>,
}

/// Why the benchmark stopped.
#[derive(Debug, Error)]
pub enum BenchError {
    /// A policy failed on a reward function.
    #[error("{policy} on function {function}, pull {pull}: {source}")]
    Policy {
        /// The policy's label.
        policy: &'static str,
        /// Index of the reward function.
        function: usize,
        /// The pull (1-based) that failed.
        pull: usize,
        /// What went wrong.
        source: PolicyError,
    },
    /// The parameters ask for nothing or for something impossible.
    #[error("invalid benchmark parameters: {0}")]
    Params(String),
}

/// Runs every policy of `params` on every reward function, calling `on_run(policy, function)`
/// after each run (for a progress bar).
///
/// # Errors
/// If the parameters are empty or a policy fails.
pub fn run(
    params: &BenchmarkParams,
    on_run: &mut dyn FnMut(PolicyKind, usize),
) -> Result<BenchmarkResult, BenchError> {
    if params.dims == 0 || params.functions == 0 || params.trials == 0 {
        return Err(BenchError::Params(format!(
            "dims {}, functions {} and trials {} must all be positive",
            params.dims, params.functions, params.trials
        )));
    }
    if params.table_pulls > params.trials {
        return Err(BenchError::Params(format!(
            "table_pulls {} exceeds trials {}",
            params.table_pulls, params.trials
        )));
    }
    let mut policies: Vec<PolicyRuns> = params
        .policies
        .iter()
        .map(|&policy| PolicyRuns {
            policy,
            horizon: params.horizon(policy),
            runs: Vec::with_capacity(params.functions),
        })
        .collect();
    for function in 0..params.functions {
        let f = params.function(function);
        for runs in &mut policies {
            let record = run_one(params, runs.policy, runs.horizon, function, f.as_ref())?;
            runs.runs.push(record);
            on_run(runs.policy, function);
        }
    }
    Ok(BenchmarkResult {
        params: params.clone(),
        max_expected: params.noise.max_expected(),
        policies,
    })
}

/// One policy on one reward function.
fn run_one(
    params: &BenchmarkParams,
    kind: PolicyKind,
    horizon: usize,
    function: usize,
    f: &dyn RewardFunction,
) -> Result<RunRecord, BenchError> {
    let fail = |pull: usize| {
        move |source| BenchError::Policy {
            policy: kind.label(),
            function,
            pull,
            source,
        }
    };
    let policy_rng = rng_for(params.seed, Stream::Policy(kind.stream()), function as u64);
    let mut policy = params
        .policy
        .build(kind, params.dims, policy_rng)
        .map_err(fail(0))?;
    // Every policy replays the same noise: pull t draws the t-th number of this stream.
    let mut noise_rng = rng_for(params.seed, Stream::Noise, function as u64);
    let mut record = RunRecord {
        function,
        arms: Vec::with_capacity(horizon),
        rewards: Vec::with_capacity(horizon),
        expected: Vec::with_capacity(horizon),
        compute_seconds: Vec::with_capacity(horizon),
        convergence: Vec::with_capacity(horizon),
    };
    for pull in 1..=horizon {
        let started = Instant::now();
        let mut x = policy.ask();
        let mut elapsed = started.elapsed().as_secs_f64();
        for xi in &mut x {
            *xi = xi.clamp(0.0, 1.0);
        }
        let value = f.value(&x);
        let reward = params.noise.pull(value, &mut noise_rng);
        let started = Instant::now();
        policy.tell(&x, reward).map_err(fail(pull))?;
        elapsed += started.elapsed().as_secs_f64();
        record.convergence.push(policy.convergence());
        record.expected.push(params.noise.expected(value));
        record.rewards.push(reward);
        record.arms.push(x);
        record.compute_seconds.push(elapsed);
    }
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small 1-D benchmark: 2 functions, 25 pulls, every policy, the long runs off.
    fn small(seed: u64) -> BenchmarkParams {
        BenchmarkParams {
            functions: 2,
            trials: 25,
            long_trials: 0,
            table_pulls: 25,
            seed,
            ..BenchmarkParams::one_dimensional()
        }
    }

    /// Per policy: the expected reward and the arm of every pull of every run.
    type Curves = Vec<(PolicyKind, Vec<Vec<f64>>, Vec<Vec<Vec<f64>>>)>;

    fn curves(result: &BenchmarkResult) -> Curves {
        result
            .policies
            .iter()
            .map(|p| {
                (
                    p.policy,
                    p.runs.iter().map(|r| r.expected.clone()).collect(),
                    p.runs.iter().map(|r| r.arms.clone()).collect(),
                )
            })
            .collect()
    }

    #[test]
    fn same_seed_gives_identical_curves_and_another_seed_does_not() {
        let a = run(&small(11), &mut |_, _| {}).unwrap();
        let b = run(&small(11), &mut |_, _| {}).unwrap();
        let c = run(&small(12), &mut |_, _| {}).unwrap();
        assert_eq!(curves(&a), curves(&b));
        assert_ne!(curves(&a), curves(&c));
    }

    #[test]
    fn every_policy_sees_the_same_noise() {
        // Pull t of every policy on a function draws the t-th number of the same stream, so two
        // policies that pull an arm of the same value get the same reward.
        let params = small(5);
        let result = run(&params, &mut |_, _| {}).unwrap();
        let noise = params.noise;
        for p in &result.policies {
            for r in &p.runs {
                let mut rng = rng_for(params.seed, Stream::Noise, r.function as u64);
                let f = params.function(r.function);
                for (x, reward) in r.arms.iter().zip(&r.rewards) {
                    assert_eq!(*reward, noise.pull(f.value(x), &mut rng));
                }
            }
        }
    }

    /// CGB must beat uniform random arms, and must do at least as well, once past its first
    /// pulls, as a policy that pulled its four equispaced arms and then stayed on the best of
    /// them: CGB's merit at that arm is at least its mean, so it only leaves it for arms whose
    /// merit is higher, and the monotone mode search climbs from it. On the paper's benchmark
    /// CGB ends far above this floor (0.91 vs about 0.75), so a failure means a broken learner
    /// or harness, not bad luck.
    #[test]
    fn cgb_beats_random_and_its_best_initial_arm() {
        let params = BenchmarkParams {
            functions: 4,
            trials: 40,
            long_trials: 0,
            table_pulls: 40,
            policies: vec![PolicyKind::Cgb, PolicyKind::Random],
            seed: 77,
            ..BenchmarkParams::one_dimensional()
        };
        let result = run(&params, &mut |_, _| {}).unwrap();
        let mean = |runs: &PolicyRuns, pulls: std::ops::Range<usize>| {
            runs.runs
                .iter()
                .map(|r| r.expected[pulls.clone()].iter().sum::<f64>() / pulls.len() as f64)
                .sum::<f64>()
                / runs.runs.len() as f64
        };
        let cgb = &result.policies[0];
        let random = &result.policies[1];
        let best_initial = cgb
            .runs
            .iter()
            .map(|r| r.expected[..4].iter().cloned().fold(0.0, f64::max))
            .sum::<f64>()
            / cgb.runs.len() as f64;
        let cgb_all = mean(cgb, 0..40);
        let cgb_late = mean(cgb, 20..40);
        assert!(cgb_all > mean(random, 0..40) + 0.1, "CGB {cgb_all}");
        assert!(
            cgb_late >= best_initial,
            "CGB {cgb_late} below {best_initial}"
        );
    }
}
