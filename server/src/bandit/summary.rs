//! Table 1: per-policy mean reward, computation time per pull, and CGB's convergence pulls.

use std::fmt::Write as _;

use super::harness::{BenchmarkResult, PolicyRuns, RunRecord};
use super::policy::Convergence;
use super::policy_kind::PolicyKind;

/// The pull at which runs first met a convergence measure.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FirstPull {
    /// Mean over the runs that met it of the first pull (1-based, the initial pulls counted).
    pub mean_pull: f64,
    /// Runs that met it within the horizon.
    pub reached: usize,
    /// Runs.
    pub runs: usize,
}

/// One row of Table 1.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PolicySummary {
    /// The policy.
    pub policy: PolicyKind,
    /// Pulls per run.
    pub horizon: usize,
    /// Mean expected reward over the first `table_pulls` pulls of every run.
    pub mean_reward_table: f64,
    /// Mean expected reward over all `horizon` pulls, when that is longer.
    pub mean_reward_long: Option<f64>,
    /// Mean expected reward of the last pull of the short run (pull `trials`).
    pub final_reward: f64,
    /// Mean computation time of `ask` + `tell` over the first `table_pulls` pulls, in seconds.
    pub seconds_per_pull: f64,
    /// First pull with an exploitation `μ/(μ + σ)` of at least 97.5 % (CGB only).
    pub exploitation_975: Option<FirstPull>,
    /// First pull meeting the paper's convergence criterion (CGB only).
    pub converged: Option<FirstPull>,
    /// First pull from which the convergence criterion holds at every later ask of the run
    /// (CGB only): the learner's criterion holds vacuously while it finds a single maximum, so
    /// its first occurrence can come early.
    pub converged_for_good: Option<FirstPull>,
}

/// Summarises a benchmark result, one row per policy.
pub fn summarise(result: &BenchmarkResult) -> Vec<PolicySummary> {
    let p = &result.params;
    result
        .policies
        .iter()
        .map(|runs| summarise_policy(runs, p.table_pulls, p.trials))
        .collect()
}

fn summarise_policy(runs: &PolicyRuns, table_pulls: usize, trials: usize) -> PolicySummary {
    let n = runs.runs.len().max(1) as f64;
    let has_convergence = runs
        .runs
        .iter()
        .any(|r| r.convergence.iter().any(Option::is_some));
    let first = |test: &dyn Fn(&Convergence) -> bool| {
        let pulls: Vec<usize> = runs
            .runs
            .iter()
            .filter_map(|r| {
                r.convergence
                    .iter()
                    .position(|c| c.as_ref().is_some_and(test))
                    .map(|i| i + 1)
            })
            .collect();
        first_pull(&pulls, runs.runs.len())
    };
    let for_good: Vec<usize> = runs
        .runs
        .iter()
        .filter_map(|r| {
            let last_open = r
                .convergence
                .iter()
                .rposition(|c| c.as_ref().is_some_and(|c| !c.converged));
            let first_model = r.convergence.iter().position(Option::is_some)?;
            match last_open {
                Some(i) if i + 1 == r.convergence.len() => None,
                Some(i) => Some(i + 2),
                None => Some(first_model + 1),
            }
        })
        .collect();
    PolicySummary {
        policy: runs.policy,
        horizon: runs.horizon,
        mean_reward_table: mean_prefix(&runs.runs, table_pulls, |r| &r.expected),
        mean_reward_long: (runs.horizon > trials)
            .then(|| mean_prefix(&runs.runs, runs.horizon, |r| &r.expected)),
        final_reward: runs
            .runs
            .iter()
            .map(|r| r.expected[trials - 1])
            .sum::<f64>()
            / n,
        seconds_per_pull: mean_prefix(&runs.runs, table_pulls, |r| &r.compute_seconds),
        exploitation_975: has_convergence.then(|| first(&|c| c.exploitation >= 0.975)),
        converged: has_convergence.then(|| first(&|c| c.converged)),
        converged_for_good: has_convergence.then(|| first_pull(&for_good, runs.runs.len())),
    }
}

fn first_pull(pulls: &[usize], runs: usize) -> FirstPull {
    FirstPull {
        mean_pull: pulls.iter().sum::<usize>() as f64 / pulls.len().max(1) as f64,
        reached: pulls.len(),
        runs,
    }
}

/// The mean over runs of the mean of the first `pulls` entries of `field`.
fn mean_prefix(runs: &[RunRecord], pulls: usize, field: impl Fn(&RunRecord) -> &[f64]) -> f64 {
    let n = runs.len().max(1) as f64;
    runs.iter()
        .map(|r| field(r)[..pulls].iter().sum::<f64>() / pulls as f64)
        .sum::<f64>()
        / n
}

/// Table 1 as a Markdown table.
pub fn markdown_table(result: &BenchmarkResult, rows: &[PolicySummary]) -> String {
    let p = &result.params;
    let long = rows
        .iter()
        .find_map(|r| r.mean_reward_long.map(|_| r.horizon));
    let mut s = String::new();
    let _ = write!(
        s,
        "| Policy | Mean expected reward, pulls 1–{} | Expected reward at pull {} |",
        p.table_pulls, p.trials
    );
    if let Some(h) = long {
        let _ = write!(s, " Mean expected reward, pulls 1–{h} |");
    }
    s.push_str(
        " Computation time per pull | 97.5 % exploitation at pull | Converged at pull (first) | Converged for good at pull |\n",
    );
    s.push_str("|---|---:|---:|");
    if long.is_some() {
        s.push_str("---:|");
    }
    s.push_str("---:|---:|---:|---:|\n");
    for r in rows {
        let _ = write!(
            s,
            "| {} | {:.4} | {:.4} |",
            r.policy.label(),
            r.mean_reward_table,
            r.final_reward
        );
        if long.is_some() {
            match r.mean_reward_long {
                Some(v) => {
                    let _ = write!(s, " {v:.4} |");
                }
                None => s.push_str(" — |"),
            }
        }
        let _ = writeln!(
            s,
            " {} | {} | {} | {} |",
            format_seconds(r.seconds_per_pull),
            format_first(r.exploitation_975),
            format_first(r.converged),
            format_first(r.converged_for_good)
        );
    }
    let _ = writeln!(
        s,
        "\n{} reward functions in {} D, seed {}; maximum expected reward {:.4}.",
        p.functions, p.dims, p.seed, result.max_expected
    );
    s
}

fn format_first(first: Option<FirstPull>) -> String {
    match first {
        None => "—".to_string(),
        Some(f) if f.reached == 0 => format!("never (0/{})", f.runs),
        Some(f) => format!("{:.1} ({}/{})", f.mean_pull, f.reached, f.runs),
    }
}

/// A duration in the unit that keeps three significant digits readable.
pub fn format_seconds(s: f64) -> String {
    if s >= 1.0 {
        format!("{s:.2} s")
    } else if s >= 1e-3 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{:.1} µs", s * 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_pick_a_readable_unit() {
        assert_eq!(format_seconds(2.5), "2.50 s");
        assert_eq!(format_seconds(0.0042), "4.20 ms");
        assert_eq!(format_seconds(4.6e-5), "46.0 µs");
    }
}
