//! `grasplab bench bandits`: runs the benchmark with a progress bar, prints Table 1 and writes
//! the curves and Figure 8.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use grasplab::bandit::harness::{self, BenchmarkParams};
use grasplab::bandit::{output, summary};

/// Options of `grasplab bench bandits`.
#[derive(Debug, Clone, clap::Args)]
pub struct BanditBenchArgs {
    /// Number of random reward functions [default: 100 in 1-D, 20 in 6-D].
    #[arg(long)]
    pub functions: Option<usize>,
    /// Pulls of every policy.
    #[arg(long, default_value_t = 55)]
    pub trials: usize,
    /// Pulls of UCBC, CAB1 and Zooming [default: 1000 in 1-D, none beyond --trials in 6-D].
    #[arg(long)]
    pub long_trials: Option<usize>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 2010)]
    pub seed: u64,
    /// Dimensions of the arm space: 1 (the paper's splines) or 6 (Gaussian bumps).
    #[arg(long, default_value_t = 1, value_parser = parse_dims)]
    pub dims: usize,
    /// Run UCBC, CAB1 and Zooming with their authors' constants instead of the tuned ones.
    #[arg(long)]
    pub textbook_baselines: bool,
    /// Directory for the CSV, JSON, table and figures.
    #[arg(long, default_value = "bench-bandits")]
    pub out: PathBuf,
}

/// `--dims`: 1 or 6.
fn parse_dims(s: &str) -> Result<usize, String> {
    match s {
        "1" => Ok(1),
        "6" => Ok(6),
        _ => Err(format!("{s} is not 1 or 6")),
    }
}

/// The benchmark parameters the options select.
pub fn params_from(args: &BanditBenchArgs) -> BenchmarkParams {
    let mut p = if args.dims == 1 {
        BenchmarkParams::one_dimensional()
    } else {
        BenchmarkParams::multi_dimensional(args.dims)
    };
    if let Some(f) = args.functions {
        p.functions = f;
    }
    p.trials = args.trials;
    p.table_pulls = p.table_pulls.min(args.trials);
    if let Some(l) = args.long_trials {
        p.long_trials = l;
    }
    p.seed = args.seed;
    if args.textbook_baselines {
        p.policy = p.policy.with_textbook_baselines();
    }
    p
}

/// Runs the command, drawing a progress bar on standard error, and returns the text for standard
/// output: Table 1 in Markdown and the files written.
///
/// # Errors
/// If the benchmark fails or its output cannot be written.
pub fn run(args: &BanditBenchArgs) -> anyhow::Result<String> {
    let params = params_from(args);
    let total = (params.functions * params.policies.len()) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs  {msg}",
        )?
        .progress_chars("=> "),
    );
    let started = Instant::now();
    let result = harness::run(&params, &mut |policy, function| {
        bar.set_message(format!("{} on function {}", policy.label(), function + 1));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let rows = summary::summarise(&result);
    let table = summary::markdown_table(&result, &rows);
    let written = output::write_all(&args.out, &result, &rows, &table)?;
    let mut report = format!("{table}\nBenchmark ran in {elapsed:.1} s. Wrote:\n");
    for p in written.paths {
        report.push_str(&format!("  {}\n", p.display()));
    }
    Ok(report)
}
