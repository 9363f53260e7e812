//! `grasplab run`: a headless grasp session — the same loop the server runs — with a progress
//! bar, committed to a data directory, recorded for Rerun and summarised as a table.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use grasplab::lab::{Demonstrations, Learners};
use grasplab::scene::SceneLibrary;
use grasplab::session::{
    ArmLimits, Backend, BackendFactory, LearnerOptions, SessionSettings, SessionSpec, Sessions,
    TrialRecord,
};
use grasplab::store::Store;
use grasplab::telemetry::{RecordingSinks, ViewerUrl};

/// Options of `grasplab run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The scene (a shipped or uploaded scene name).
    #[arg(long)]
    pub scene: String,
    /// Trials to run.
    #[arg(long, default_value_t = 55)]
    pub trials: u32,
    /// The session's seed (trial n's placement and sensor seed is seed · 10000 + n).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Start the learner without the scene's demonstrated grasps as prior data.
    #[arg(long)]
    pub no_demonstrations: bool,
    /// Time and check the arm's reaches against the real PA-10's limits (the URDF speeds,
    /// 20 rad/s²) instead of the simulator's 100 × ones: the session runs as the lab's arm would.
    #[arg(long)]
    pub real_limits: bool,
    /// Data directory the session, its learner and its trials are committed to (the server's
    /// `--data-dir` shows them later; do not share it with a server that is running, whose runs
    /// this command would mark interrupted at start).
    #[arg(long, default_value = "./lab-data")]
    pub data_dir: PathBuf,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
    /// Also stream the session to the running Rerun viewer at this address
    /// (`rerun+http://127.0.0.1:9876/proxy` for a native `rerun` on its default port).
    #[arg(long)]
    pub rerun_connect: Option<ViewerUrl>,
}

/// The sessions hosted on `data_dir` with simulated robots, as the server would host them
/// (`scenes_dir` default: the repository's scenes/).
pub fn open_sessions(
    data_dir: &std::path::Path,
    scenes_dir: Option<PathBuf>,
) -> anyhow::Result<Sessions> {
    open_sessions_with_sinks(data_dir, scenes_dir, RecordingSinks::default())
}

/// Like [`open_sessions`], the recordings also streaming to `sinks`.
pub fn open_sessions_with_sinks(
    data_dir: &std::path::Path,
    scenes_dir: Option<PathBuf>,
    sinks: RecordingSinks,
) -> anyhow::Result<Sessions> {
    let store = Arc::new(
        Store::open(data_dir)
            .with_context(|| format!("opening the database in {}", data_dir.display()))?,
    );
    let learners = Arc::new(
        Learners::load(store.clone()).map_err(|e| anyhow::anyhow!("loading learners: {e}"))?,
    );
    let scenes_dir = SceneLibrary::dir_or_shipped(scenes_dir);
    let demonstrations = Arc::new(
        Demonstrations::load(store.clone())
            .map_err(|e| anyhow::anyhow!("loading demonstrations: {e}"))?,
    );
    Ok(Sessions::load_with_sinks(
        store,
        learners,
        demonstrations,
        Arc::new(
            SceneLibrary::new(scenes_dir, Some(data_dir))
                .with_oracle_dir(SceneLibrary::shipped_oracle_dir()),
        ),
        Arc::new(BackendFactory::default()),
        sinks,
    )?)
}

/// Runs the session and returns the report: one row per trial and the summary.
pub fn run(args: &RunArgs) -> anyhow::Result<String> {
    if args.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let sinks = RecordingSinks::new(None, args.rerun_connect.clone());
    let sessions = open_sessions_with_sinks(&args.data_dir, args.scenes_dir.clone(), sinks)?;
    let session = sessions.create(SessionSpec {
        scene: args.scene.clone(),
        backend: Backend::Sim,
        seed: args.seed,
        settings: SessionSettings {
            learner: LearnerOptions::default(),
            use_demonstrations: !args.no_demonstrations,
            demonstration: None,
            driver: None,
            limits: if args.real_limits {
                ArmLimits::Real
            } else {
                ArmLimits::Simulator
            },
        },
    })?;
    let bar = ProgressBar::new(u64::from(args.trials));
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} trials  {msg}",
        )?
        .progress_chars("=> "),
    );
    let mut report = format!(
        "grasplab run: session {} (learner {}), scene {}, seed {}, {} trials\n\n\
         | trial | reward | μ | σ | μ/M | converged | clutter contacts | reverse check hit | wall s |\n\
         |---:|---:|---:|---:|---:|---|---:|---|---:|\n",
        session.id(),
        session.learner(),
        args.scene,
        args.seed,
        args.trials
    );
    let mut trials: Vec<TrialRecord> = Vec::new();
    for _ in 0..args.trials {
        let t = session
            .run_one()
            .with_context(|| format!("trial {}", trials.len() + 1))?;
        let s = &t.selection;
        bar.set_message(format!(
            "reward {:.2}, μ {:.2}, σ {:.2}, μ/M {:.2}",
            t.reward, s.mean, s.std, s.exploitation
        ));
        bar.inc(1);
        report += &format!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {:.1} |\n",
            t.n,
            t.reward,
            s.mean,
            s.std,
            s.exploitation,
            if s.converged { "yes" } else { "no" },
            t.clutter_contacts,
            match t.reverse_check_hit {
                Some(true) => "yes",
                Some(false) => "no",
                None => "–",
            },
            t.timings.total
        );
        trials.push(t);
    }
    bar.finish_and_clear();
    report += &summary(&trials);
    if let Some(path) = session.view().recording {
        report += &format!("Rerun recording: {}\n", path.display());
    }
    Ok(report)
}

/// Mean reward of the first and last ten trials, contact rates, first converged trial.
fn summary(trials: &[TrialRecord]) -> String {
    let mean = |ts: &[TrialRecord]| ts.iter().map(|t| t.reward).sum::<f64>() / ts.len() as f64;
    let k = trials.len().min(10);
    let n = trials.len() as f64;
    let contact = trials.iter().filter(|t| t.clutter_contacts > 0).count() as f64 / n;
    let checked: Vec<bool> = trials.iter().filter_map(|t| t.reverse_check_hit).collect();
    let reverse = checked.iter().filter(|&&hit| hit).count() as f64 / checked.len().max(1) as f64;
    let converged = trials
        .iter()
        .find(|t| t.selection.converged)
        .map_or("never".to_owned(), |t| format!("trial {}", t.n));
    let wall: f64 = trials.iter().map(|t| t.timings.total).sum();
    format!(
        "\nmean reward: first {k} {:.3}, last {k} {:.3}; clutter contact in {:.0} % of reactive reaches, \
         {:.0} % of unreactive ones (reverse check); converged first at {converged}; {wall:.0} s of trials\n",
        mean(&trials[..k]),
        mean(&trials[trials.len() - k..]),
        contact * 100.0,
        reverse * 100.0,
    )
}
