//! Runs only CGB on the bandit benchmark's README settings (1-D: 100 functions, 6-D: 20, seed
//! 2010, 55 pulls) and prints its table row: a quick check of the learner's quality after a
//! change to the search, without the baselines (every policy sees the same functions and noise,
//! so CGB's figures are those of the full `bench bandits` run).
//!
//! `bandit_cgb [DIMS]` (1 or 6; both when omitted).
use grasplab::bandit::harness::{self, BenchmarkParams};
use grasplab::bandit::policy_kind::PolicyKind;
use grasplab::bandit::summary;

fn main() {
    let dims: Vec<usize> = match std::env::args().nth(1) {
        Some(d) => vec![d.parse().expect("DIMS is 1 or 6")],
        None => vec![1, 6],
    };
    for d in dims {
        let mut params = if d == 1 {
            BenchmarkParams::one_dimensional()
        } else {
            BenchmarkParams::multi_dimensional(d)
        };
        params.policies = vec![PolicyKind::Cgb];
        params.long_policies.clear();
        let started = std::time::Instant::now();
        let result = harness::run(&params, &mut |_, _| {}).expect("the benchmark runs");
        let rows = summary::summarise(&result);
        println!("{} D, {:.1} s:", d, started.elapsed().as_secs_f64());
        println!("{}", summary::markdown_table(&result, &rows));
    }
}
