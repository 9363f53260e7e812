//! `grasplab bench grasp`: Section 4.2 / Figure 12 — grasp sessions per object in the cluttered
//! scenes, two at a time, with a progress bar over all trials; prints the tables and writes them
//! with Figure 12 and every trial.

use std::path::PathBuf;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use grasplab::session::LearnerOptions;
use grasplab::session::grasp_benchmark::{
    self, BenchmarkParams, BenchmarkResult, ObjectPlan, read_oracle, write_outputs,
};
use grasplab::store::Store;

use super::run::open_sessions;

/// Options of `grasplab bench grasp`.
#[derive(Debug, Clone, clap::Args)]
pub struct GraspBenchArgs {
    /// The objects, comma-separated (each runs in `<object>-clutter`, or in `<object>` with
    /// `--clutter false`).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "paddle,watering-can,wooden-box"
    )]
    pub objects: Vec<String>,
    /// Sessions per object (default: the paper's, paddle 3, watering can and wooden box 2;
    /// another object 2).
    #[arg(long)]
    pub runs: Option<u32>,
    /// Trials per session (default: the paper's, paddle 55, watering can and wooden box 40;
    /// another object 40).
    #[arg(long)]
    pub trials: Option<u32>,
    /// Run in the cluttered scenes (the paper's setting), with the reverse check.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub clutter: bool,
    /// Sessions run at the same time.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Seed of each object's first session; session k (from 0) uses seed + k.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory for grasp-bench.md, trials.csv, figure12.png and figure12.svg.
    #[arg(long, default_value = "grasp-bench")]
    pub out: PathBuf,
    /// Data directory the sessions are committed to (default: `<out>/lab-data`; a server on it
    /// shows them later).
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
    /// Where the `bench landscape` outputs are: `<dir>/<scene or object>/reevaluated.csv`
    /// (default: the repository's server/docs/landscapes).
    #[arg(long)]
    pub oracle_dir: Option<PathBuf>,
    /// Run nothing: rebuild the tables and the figure from the sessions an earlier `bench grasp`
    /// committed to the data directory (the newest session per scene and seed).
    #[arg(long)]
    pub report_only: bool,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
    /// σ_a of every session's learner (default: the sessions', 0.2).
    #[arg(long)]
    pub signal_std: Option<f64>,
    /// σ_s of every session's learner (default: the sessions', 0.2).
    #[arg(long)]
    pub noise_std: Option<f64>,
}

/// Runs the benchmark, writes its files and returns the tables and the written paths.
pub fn run(args: &GraspBenchArgs) -> anyhow::Result<String> {
    let params = BenchmarkParams {
        objects: args
            .objects
            .iter()
            .map(|o| ObjectPlan::new(o.trim(), args.clutter, args.runs, args.trials))
            .collect(),
        threads: args.threads,
        seed: args.seed,
        learner: LearnerOptions {
            signal_std: args.signal_std,
            noise_std: args.noise_std,
            kernel_widths: None,
        },
    };
    let oracle_dir = args
        .oracle_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/landscapes"));
    // Read before the runs, so a broken oracle file fails in a second, not after an hour.
    let oracles = params
        .objects
        .iter()
        .map(|p| read_oracle(&oracle_dir, p))
        .collect::<Result<Vec<_>, _>>()?;
    let data_dir = args
        .data_dir
        .clone()
        .unwrap_or_else(|| args.out.join("lab-data"));
    std::fs::create_dir_all(&data_dir)
        .with_context(|| format!("creating {}", data_dir.display()))?;
    let mut result = if args.report_only {
        let store = Store::open(&data_dir)
            .with_context(|| format!("opening the database in {}", data_dir.display()))?;
        let result = grasp_benchmark::from_store(&store, &params)?;
        if result.objects.iter().all(|o| o.runs.is_empty()) {
            bail!(
                "no stored session of these scenes and seeds in {}",
                data_dir.display()
            );
        }
        result
    } else {
        run_sessions(&data_dir, args, &params)?
    };
    for (object, oracle) in result.objects.iter_mut().zip(oracles) {
        object.oracle = oracle;
    }
    let written = write_outputs(&result, &args.out)?;
    let mut report = result.markdown();
    report += &format!("Sessions in {}. Written:\n", data_dir.display());
    for path in written {
        report += &format!("  {}\n", path.display());
    }
    Ok(report)
}

/// Runs the sessions on `data_dir` with a progress bar over all trials.
fn run_sessions(
    data_dir: &std::path::Path,
    args: &GraspBenchArgs,
    params: &BenchmarkParams,
) -> anyhow::Result<BenchmarkResult> {
    let sessions = open_sessions(data_dir, args.scenes_dir.clone())?;
    let total: u64 = params
        .objects
        .iter()
        .map(|p| u64::from(p.runs) * u64::from(p.trials))
        .sum();
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} trials (eta {eta})  {msg}",
        )?
        .progress_chars("=> "),
    );
    let result = grasp_benchmark::run(&sessions, params, &|plan, t| {
        bar.set_message(format!(
            "{} seed {} trial {}: reward {:.2}, μ {:.2}",
            plan.scene,
            t.seed / 10_000,
            t.n,
            t.reward,
            t.selection.mean
        ));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    Ok(result)
}
