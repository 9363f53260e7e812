//! `bench grasp` (Section 4.2, Figure 12): several grasp sessions per object run side by side on
//! the hosted [`Sessions`], then aggregated into the per-run table (first and last ten rewards,
//! convergence, clutter contacts, reverse check, the `bench landscape` oracle) and Figure 12.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::error::SessionError;
use super::landscape::mean_std;
use super::robot_factory::{ArmLimits, Backend};
use super::sessions::Sessions;
use super::spec::{
    LearnerOptions, SESSION_NOISE_STD, SESSION_SIGNAL_STD, SessionSettings, SessionSpec,
};
use super::trial_record::TrialRecord;
pub use crate::scene::Oracle;
use crate::store::Store;

/// The objects of Section 4.2 with the paper's runs and trials per run: the paddle three times
/// for 55 trials, the watering can and the wooden box twice for 40.
pub const PAPER_OBJECTS: [(&str, u32, u32); 3] = [
    ("paddle", 3, 55),
    ("watering-can", 2, 40),
    ("wooden-box", 2, 40),
];

/// Runs and trials per run of an object not in [`PAPER_OBJECTS`].
pub const OTHER_OBJECT_PLAN: (u32, u32) = (2, 40);

/// Trials in the "first" and "last" windows of the table and in the running mean of Figure 12.
pub const WINDOW: usize = 10;

/// μ/M at which the paper's Section 4.1 counts a policy as exploiting (97.5 %).
pub const EXPLOITATION_MARK: f64 = 0.975;

/// The sessions of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPlan {
    /// The object's name (`paddle`, `watering-can`, `wooden-box`, …): its plain scene's name
    /// and where its oracle is looked up.
    pub object: String,
    /// The scene the sessions run in (`<object>-clutter` for the paper's setting).
    pub scene: String,
    /// Sessions (runs), each with its own seed.
    pub runs: u32,
    /// Trials per session.
    pub trials: u32,
}

impl ObjectPlan {
    /// The paper's runs and trials for `object` ([`OTHER_OBJECT_PLAN`] for another), in its
    /// cluttered scene when `clutter`; `runs` and `trials` override the paper's numbers.
    pub fn new(object: &str, clutter: bool, runs: Option<u32>, trials: Option<u32>) -> Self {
        let (paper_runs, paper_trials) = PAPER_OBJECTS
            .iter()
            .find(|(name, _, _)| *name == object)
            .map_or(OTHER_OBJECT_PLAN, |&(_, r, t)| (r, t));
        Self {
            object: object.to_owned(),
            scene: if clutter {
                format!("{object}-clutter")
            } else {
                object.to_owned()
            },
            runs: runs.unwrap_or(paper_runs),
            trials: trials.unwrap_or(paper_trials),
        }
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchmarkParams {
    /// The objects, in table and legend order.
    pub objects: Vec<ObjectPlan>,
    /// Sessions run at the same time (default 2: the paper's machine ran one robot, this one has
    /// two cores).
    pub threads: usize,
    /// Seed of every object's first run; run k (from 0) uses `seed + k` (default 1).
    pub seed: u64,
    /// The sessions' learner overrides (default: none, the sessions' defaults).
    pub learner: LearnerOptions,
}

/// Why the benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum GraspBenchmarkError {
    /// Bad parameters.
    #[error("{0}")]
    Invalid(String),
    /// A session could not be created or a trial failed.
    #[error("{scene} run with seed {seed}: {source}")]
    Session {
        /// The run's scene.
        scene: String,
        /// The run's seed.
        seed: u64,
        /// What failed.
        source: SessionError,
    },
    /// The stored sessions cannot be read back.
    #[error("reading the stored sessions: {0}")]
    Stored(String),
    /// An oracle file exists but cannot be read.
    #[error("oracle {path}: {reason}")]
    Oracle {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// An output could not be written or drawn.
    #[error("{path}: {reason}")]
    Output {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// One session's trials.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The session's seed.
    pub seed: u64,
    /// The session's id.
    pub session: String,
    /// Its trials in order.
    pub trials: Vec<TrialRecord>,
    /// Wall-clock time of the session from creation to its last trial, s.
    pub wall: f64,
    /// The σ_a its learner used: the merit of a point far from all data.
    pub signal_std: f64,
    /// The σ_s its learner used.
    pub noise_std: f64,
}

/// The table's figures of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunFigures {
    /// Mean reward of the first [`WINDOW`] trials.
    pub first: f64,
    /// Mean reward of the last [`WINDOW`] trials.
    pub last: f64,
    /// The trial of convergence: the first from which every later selection met the paper's
    /// criterion (μ of the selected grasp above the merit of every other maximum found); none if
    /// the last did not. The criterion alone holds on and off from the first trial on, when the
    /// demonstrations leave a single maximum.
    pub converged_at: Option<u32>,
    /// The first trial whose selection met the criterion.
    pub first_converged: Option<u32>,
    /// The first trial whose selection had μ/M ≥ [`EXPLOITATION_MARK`].
    pub exploiting_at: Option<u32>,
    /// Share of trials whose reactive reach touched clutter.
    pub contact_rate: f64,
    /// Share of reverse-checked trials whose unreactive approach would have hit clutter (none
    /// when no trial was checked: a scene without clutter).
    pub reverse_rate: Option<f64>,
}

impl RunResult {
    /// The run's table figures (NaN means for a run without trials).
    pub fn figures(&self) -> RunFigures {
        let t = &self.trials;
        let k = t.len().min(WINDOW);
        let mean = |ts: &[TrialRecord]| ts.iter().map(|t| t.reward).sum::<f64>() / ts.len() as f64;
        let checked: Vec<bool> = t.iter().filter_map(|t| t.reverse_check_hit).collect();
        RunFigures {
            first: mean(&t[..k]),
            last: mean(&t[t.len() - k..]),
            converged_at: t
                .iter()
                .rposition(|t| !t.selection.converged)
                .map_or(t.first(), |i| t.get(i + 1))
                .map(|t| t.n),
            first_converged: t.iter().find(|t| t.selection.converged).map(|t| t.n),
            exploiting_at: t
                .iter()
                .find(|t| t.selection.exploitation >= EXPLOITATION_MARK)
                .map(|t| t.n),
            contact_rate: t.iter().filter(|t| t.clutter_contacts > 0).count() as f64
                / t.len() as f64,
            reverse_rate: (!checked.is_empty())
                .then(|| checked.iter().filter(|&&h| h).count() as f64 / checked.len() as f64),
        }
    }
}

/// Reads the oracle of `plan` from `dir`: `<dir>/<scene>/reevaluated.csv` if that exists, else
/// the plain scene's `<dir>/<object>/reevaluated.csv` (the grasps are in the object frame, so
/// the plain scene's best grasp is one in the clutter scene too), else none.
///
/// # Errors
/// If a file exists but has no `mean` column or an unparsable mean.
pub fn read_oracle(dir: &Path, plan: &ObjectPlan) -> Result<Option<Oracle>, GraspBenchmarkError> {
    crate::scene::read_oracle(dir, &[&plan.scene, &plan.object]).map_err(|e| {
        GraspBenchmarkError::Oracle {
            path: e.path,
            reason: e.reason,
        }
    })
}

/// One object's runs and its oracle.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectResult {
    /// What was run.
    pub plan: ObjectPlan,
    /// The runs in seed order.
    pub runs: Vec<RunResult>,
    /// The best re-evaluated mean reward of `bench landscape`, if one was found.
    pub oracle: Option<Oracle>,
}

/// The curves of Figure 12 for one object: per trial, mean and sample std over the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    /// Trial numbers, from 1 (as many as the shortest run has).
    pub trials: Vec<u32>,
    /// The learner's expected reward μ of the selected grasp at selection: mean over runs.
    pub mu_mean: Vec<f64>,
    /// Its standard deviation over runs.
    pub mu_std: Vec<f64>,
    /// The measured reward's running mean over the last [`WINDOW`] trials: mean over runs.
    pub reward_mean: Vec<f64>,
    /// Its standard deviation over runs.
    pub reward_std: Vec<f64>,
}

/// The running mean of `values` over trailing windows of up to [`WINDOW`] values.
pub fn trailing_mean(values: &[f64]) -> Vec<f64> {
    (0..values.len())
        .map(|i| {
            let lo = (i + 1).saturating_sub(WINDOW);
            values[lo..=i].iter().sum::<f64>() / (i + 1 - lo) as f64
        })
        .collect()
}

impl ObjectResult {
    /// The object's curves for Figure 12.
    pub fn curves(&self) -> Curves {
        let len = self.runs.iter().map(|r| r.trials.len()).min().unwrap_or(0);
        let mus: Vec<Vec<f64>> = self
            .runs
            .iter()
            .map(|r| r.trials[..len].iter().map(|t| t.selection.mean).collect())
            .collect();
        let rewards: Vec<Vec<f64>> = self
            .runs
            .iter()
            .map(|r| {
                let v: Vec<f64> = r.trials[..len].iter().map(|t| t.reward).collect();
                trailing_mean(&v)
            })
            .collect();
        let column =
            |rows: &[Vec<f64>], i: usize| mean_std(&rows.iter().map(|r| r[i]).collect::<Vec<_>>());
        let (mu_mean, mu_std) = (0..len).map(|i| column(&mus, i)).unzip();
        let (reward_mean, reward_std) = (0..len).map(|i| column(&rewards, i)).unzip();
        Curves {
            trials: (1..=len as u32).collect(),
            mu_mean,
            mu_std,
            reward_mean,
            reward_std,
        }
    }
}

/// Everything `bench grasp` measured.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchmarkResult {
    /// The parameters it ran with.
    pub params: BenchmarkParams,
    /// Per object, in the order asked.
    pub objects: Vec<ObjectResult>,
    /// Wall-clock time of all runs, s (rebuilt: the sum of the trials' times).
    pub wall: f64,
    /// Whether it was rebuilt from stored sessions ([`from_store`]) rather than run.
    pub rebuilt: bool,
}

/// Runs every object's sessions on `sessions` (sim backend, the scene's demonstrated grasps as
/// prior data, default learner), `params.threads` sessions at a time, calling `on_trial` after
/// each committed trial with the object's plan. The oracles are left unset ([`read_oracle`]).
/// The first failure stops the other runs after their current trial.
///
/// # Errors
/// Bad parameters, or the first session that could not be created or trial that failed.
pub fn run(
    sessions: &Sessions,
    params: &BenchmarkParams,
    on_trial: &(dyn Fn(&ObjectPlan, &TrialRecord) + Sync),
) -> Result<BenchmarkResult, GraspBenchmarkError> {
    if params.objects.is_empty() {
        return Err(GraspBenchmarkError::Invalid("no objects to run".into()));
    }
    if params.threads == 0 {
        return Err(GraspBenchmarkError::Invalid(
            "threads must be at least 1".into(),
        ));
    }
    for p in &params.objects {
        if p.runs == 0 || p.trials == 0 {
            return Err(GraspBenchmarkError::Invalid(format!(
                "{}: runs and trials must be at least 1 (got {} × {})",
                p.object, p.runs, p.trials
            )));
        }
    }
    // Longest objects first, so the last runs to finish are the short ones.
    let mut jobs: Vec<(usize, u32)> = params
        .objects
        .iter()
        .enumerate()
        .flat_map(|(o, p)| (0..p.runs).map(move |k| (o, k)))
        .collect();
    jobs.sort_by_key(|&(o, _)| std::cmp::Reverse(params.objects[o].trials));
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let done: Mutex<Vec<(usize, RunResult)>> = Mutex::new(Vec::new());
    let error: Mutex<Option<GraspBenchmarkError>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..params.threads.min(jobs.len()) {
            scope.spawn(|| {
                while !failed.load(Ordering::SeqCst) {
                    let Some(&(o, k)) = jobs.get(next.fetch_add(1, Ordering::SeqCst)) else {
                        break;
                    };
                    let plan = &params.objects[o];
                    let seed = params.seed + u64::from(k);
                    match run_session(sessions, plan, &params.learner, seed, &failed, on_trial) {
                        Ok(Some(result)) => lock(&done).push((o, result)),
                        Ok(None) => break,
                        Err(source) => {
                            failed.store(true, Ordering::SeqCst);
                            lock(&error).get_or_insert(GraspBenchmarkError::Session {
                                scene: plan.scene.clone(),
                                seed,
                                source,
                            });
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let mut done = done.into_inner().unwrap_or_else(|e| e.into_inner());
    done.sort_by_key(|(o, r)| (*o, r.seed));
    let objects = params
        .objects
        .iter()
        .enumerate()
        .map(|(o, plan)| ObjectResult {
            plan: plan.clone(),
            runs: done
                .iter()
                .filter(|(i, _)| *i == o)
                .map(|(_, r)| r.clone())
                .collect(),
            oracle: None,
        })
        .collect();
    Ok(BenchmarkResult {
        params: params.clone(),
        objects,
        wall: started.elapsed().as_secs_f64(),
        rebuilt: false,
    })
}

/// One session of `plan` with `seed`, trial by trial through [`GraspSession::run_one`]; none if
/// another run failed meanwhile.
///
/// [`GraspSession::run_one`]: super::GraspSession::run_one
fn run_session(
    sessions: &Sessions,
    plan: &ObjectPlan,
    learner: &LearnerOptions,
    seed: u64,
    failed: &AtomicBool,
    on_trial: &(dyn Fn(&ObjectPlan, &TrialRecord) + Sync),
) -> Result<Option<RunResult>, SessionError> {
    let started = Instant::now();
    let session = sessions.create(SessionSpec {
        scene: plan.scene.clone(),
        backend: Backend::Sim,
        seed,
        settings: SessionSettings {
            learner: learner.clone(),
            use_demonstrations: true,
            demonstration: None,
            driver: None,
            limits: ArmLimits::Simulator,
        },
    })?;
    tracing::info!(session = %session.id(), scene = %plan.scene, seed, "bench grasp run started");
    let mut trials = Vec::with_capacity(plan.trials as usize);
    for _ in 0..plan.trials {
        if failed.load(Ordering::SeqCst) {
            return Ok(None);
        }
        let t = session.run_one()?;
        on_trial(plan, &t);
        trials.push(t);
    }
    Ok(Some(RunResult {
        seed,
        session: session.id().to_string(),
        trials,
        wall: started.elapsed().as_secs_f64(),
        signal_std: learner.signal_std.unwrap_or(SESSION_SIGNAL_STD),
        noise_std: learner.noise_std.unwrap_or(SESSION_NOISE_STD),
    }))
}

/// The result of an earlier `bench grasp` rebuilt from the sessions committed to `store`: per
/// object the newest session of each of its seeds (`params.seed` to `params.seed + runs − 1`)
/// in its scene, with every trial it committed (an interrupted run counts with what it has; a
/// seed without a session is left out). Run wall times are the sums of the trials' times.
///
/// # Errors
/// If the store cannot be read or a stored trial is corrupt.
pub fn from_store(
    store: &Store,
    params: &BenchmarkParams,
) -> Result<BenchmarkResult, GraspBenchmarkError> {
    let stored = |e: String| GraspBenchmarkError::Stored(e);
    let records = store.sessions().map_err(|e| stored(e.to_string()))?;
    let mut objects = Vec::new();
    let mut wall = 0.0;
    for plan in &params.objects {
        let mut runs = Vec::new();
        for seed in (0..u64::from(plan.runs)).map(|k| params.seed + k) {
            let Some(record) = records
                .iter()
                .filter(|r| r.scene == plan.scene && r.seed == seed)
                .max_by(|a, b| a.created_at.cmp(&b.created_at))
            else {
                continue;
            };
            let trials = store
                .trials(&record.id, 0, u32::MAX)
                .map_err(|e| stored(e.to_string()))?
                .iter()
                .map(|row| {
                    serde_json::from_str::<TrialRecord>(&row.summary)
                        .map_err(|e| stored(format!("session {} trial {}: {e}", record.id, row.n)))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let run_wall: f64 = trials.iter().map(|t| t.timings.total).sum();
            wall += run_wall;
            let settings: SessionSettings = serde_json::from_str(&record.settings)
                .map_err(|e| stored(format!("session {} settings: {e}", record.id)))?;
            runs.push(RunResult {
                seed,
                session: record.id.clone(),
                trials,
                wall: run_wall,
                signal_std: settings.learner.signal_std.unwrap_or(SESSION_SIGNAL_STD),
                noise_std: settings.learner.noise_std.unwrap_or(SESSION_NOISE_STD),
            });
        }
        objects.push(ObjectResult {
            plan: plan.clone(),
            runs,
            oracle: None,
        });
    }
    Ok(BenchmarkResult {
        params: params.clone(),
        objects,
        wall,
        rebuilt: true,
    })
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.filter(|v| v.is_finite())
        .map_or("–".into(), |v| format!("{v:.digits$}"))
}

fn trial_cell(t: Option<u32>) -> String {
    t.map_or("never".into(), |n| n.to_string())
}

fn percent(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite())
        .map_or("–".into(), |v| format!("{:.0} %", 100.0 * v))
}

impl BenchmarkResult {
    /// The runs' learner settings, `σ_a 0.2, σ_s 0.2` (each distinct pair once).
    fn learner_settings(&self) -> String {
        let mut pairs: Vec<(f64, f64)> = self
            .objects
            .iter()
            .flat_map(|o| o.runs.iter().map(|r| (r.signal_std, r.noise_std)))
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        pairs.dedup();
        pairs
            .iter()
            .map(|(a, s)| format!("σ_a {a}, σ_s {s}"))
            .collect::<Vec<_>>()
            .join(" / ")
    }

    /// The tables as Markdown: per object one row per run and one of means over the runs.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let p = &self.params;
        let _ = writeln!(
            s,
            "# bench grasp (Section 4.2, Figure 12)\n\n{}, seeds from {}, the scenes' \
             demonstrated grasps as prior data, learner {}; {}.\n\n\
             first/last {WINDOW}: mean reward of the run's first and last {WINDOW} trials. \
             converged from: the trial of convergence, the first from which every later \
             selection met the paper's criterion (μ of the selected grasp above the merit μ + σ \
             of every other maximum found), and in brackets the first trial that met it at all. μ/M ≥ 97.5 %: \
             the first trial selected with that share of exploitation. contact: share of \
             trials whose reactive reach touched clutter; reverse: share of trials whose \
             unreactive approach (the reverse check) would have hit it. oracle: the best \
             re-evaluated mean reward of `bench landscape`.\n",
            if self.rebuilt {
                "Rebuilt from the stored sessions".to_owned()
            } else {
                format!("{} session(s) at a time", p.threads)
            },
            p.seed,
            self.learner_settings(),
            if self.rebuilt {
                format!("their trials took {:.0} s", self.wall)
            } else {
                format!("{:.0} s wall in all", self.wall)
            }
        );
        for o in &self.objects {
            let oracle = o.oracle.as_ref();
            let _ = writeln!(
                s,
                "## {} ({} × {} trials, scene {})\n",
                o.plan.object,
                o.runs.len(),
                o.plan.trials,
                o.plan.scene
            );
            s += "| run (seed) | first 10 | last 10 | converged from (first) | μ/M ≥ 97.5 % at | contact | reverse | oracle | last 10 / oracle | wall s |\n\
                  |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
            let ratio = |last: f64| oracle.map(|or| last / or.mean);
            let figures: Vec<RunFigures> = o.runs.iter().map(RunResult::figures).collect();
            for (r, f) in o.runs.iter().zip(&figures) {
                let _ = writeln!(
                    s,
                    "| {} | {:.3} | {:.3} | {} ({}) | {} | {} | {} | {} | {} | {:.0} |",
                    r.seed,
                    f.first,
                    f.last,
                    trial_cell(f.converged_at),
                    trial_cell(f.first_converged),
                    trial_cell(f.exploiting_at),
                    percent(Some(f.contact_rate)),
                    percent(f.reverse_rate),
                    cell(oracle.map(|or| or.mean), 3),
                    percent(ratio(f.last)),
                    r.wall
                );
            }
            let avg = |g: &dyn Fn(&RunFigures) -> Option<f64>| {
                let v: Vec<f64> = figures.iter().filter_map(g).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            };
            let last = avg(&|f| Some(f.last));
            let converged = figures.iter().filter(|f| f.converged_at.is_some()).count();
            let _ = writeln!(
                s,
                "| mean | {} | {} | {} | {} | {} | {} | {} | {} | |\n",
                cell(avg(&|f| Some(f.first)), 3),
                cell(last, 3),
                format_args!(
                    "{} ({converged} of {})",
                    cell(avg(&|f| f.converged_at.map(f64::from)), 1),
                    figures.len()
                ),
                cell(avg(&|f| f.exploiting_at.map(f64::from)), 1),
                percent(avg(&|f| Some(f.contact_rate))),
                percent(avg(&|f| f.reverse_rate)),
                cell(oracle.map(|or| or.mean), 3),
                percent(last.and_then(ratio)),
            );
            match oracle {
                Some(or) => {
                    let _ = writeln!(
                        s,
                        "Oracle {:.3} ± {:.3} from `{}`.\n",
                        or.mean,
                        or.std,
                        or.source.display()
                    );
                }
                None => s += "No `bench landscape` oracle found for this object.\n\n",
            }
        }
        s
    }

    /// Every trial of every run as CSV.
    pub fn trials_csv(&self) -> String {
        let mut s = String::from(
            "object,scene,seed,session,trial,x,y,z,rx,ry,rz,mu,sigma,merit,exploitation,converged,reward,lifted,clutter_contacts,reverse_check_hit,wall_s\n",
        );
        for o in &self.objects {
            for r in &o.runs {
                for t in &r.trials {
                    let sel = &t.selection;
                    let _ = writeln!(
                        s,
                        "{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.4},{},{:.4},{},{},{},{:.2}",
                        o.plan.object,
                        o.plan.scene,
                        r.seed,
                        r.session,
                        t.n,
                        t.grasp.map(|v| format!("{v:.5}")).join(","),
                        sel.mean,
                        sel.std,
                        sel.merit,
                        sel.exploitation,
                        sel.converged,
                        t.reward,
                        t.lifted,
                        t.clutter_contacts,
                        t.reverse_check_hit.map_or(String::new(), |h| h.to_string()),
                        t.timings.total
                    );
                }
            }
        }
        s
    }
}

/// Line colours of the objects, in order.
const COLOURS: [RGBColor; 6] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 90, 200),
    RGBColor(40, 150, 60),
    RGBColor(230, 140, 0),
    RGBColor(140, 60, 170),
    RGBColor(90, 90, 90),
];

/// Lowest value of Figure 12's reward axis (mean − 2 std can be below 0).
const Y_MIN: f64 = -0.1;

/// Draws Figure 12 on `area`: per object the learner's expected reward μ of the selected grasp
/// (mean over runs, solid, with a ± 2 std band), the measured reward's running mean over
/// [`WINDOW`] trials (dashed), the oracle (dotted) and, as in the paper, the merit of a point
/// far from all data, σ_a (black dashed).
///
/// # Errors
/// If the backend fails to draw.
pub fn draw_figure12<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    result: &BenchmarkResult,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&WHITE)?;
    // The key goes beside the plot: inside it would hide the curves' ends.
    let width = area.dim_in_pixel().0;
    let (plot, key) = area.split_horizontally(width.saturating_sub(KEY_WIDTH));
    let mut entries: Vec<KeyEntry> = Vec::new();
    let curves: Vec<Curves> = result.objects.iter().map(ObjectResult::curves).collect();
    let horizon = curves
        .iter()
        .map(|c| c.trials.len())
        .max()
        .unwrap_or(1)
        .max(2) as f64;
    let runs: Vec<String> = result
        .objects
        .iter()
        .map(|o| format!("{} × {}", o.runs.len(), o.plan.object))
        .collect();
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            format!(
                "Attempted grasps ({}): mean ± 2 std over runs",
                runs.join(", ")
            ),
            ("sans-serif", 18),
        )
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(60)
        .build_cartesian_2d(0.5f64..horizon + 0.5, Y_MIN..1.05f64)?;
    chart
        .configure_mesh()
        .x_desc("Trial")
        .y_desc("Expected reward μ at selection / reward")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.1}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()?;
    let clamp = |v: f64| v.clamp(Y_MIN, 1.05);
    for (i, (o, c)) in result.objects.iter().zip(&curves).enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let x = |k: usize| f64::from(c.trials[k]);
        let upper = (0..c.trials.len()).map(|k| (x(k), clamp(c.mu_mean[k] + 2.0 * c.mu_std[k])));
        let lower = (0..c.trials.len())
            .rev()
            .map(|k| (x(k), clamp(c.mu_mean[k] - 2.0 * c.mu_std[k])));
        chart.draw_series(std::iter::once(Polygon::new(
            upper.chain(lower).collect::<Vec<_>>(),
            colour.mix(0.15).filled(),
        )))?;
        chart.draw_series(LineSeries::new(
            (0..c.trials.len()).map(|k| (x(k), clamp(c.mu_mean[k]))),
            colour.stroke_width(3),
        ))?;
        entries.push((
            format!("{}: μ of the selected grasp", o.plan.scene),
            colour,
            3,
            None,
        ));
        chart.draw_series(DashedLineSeries::new(
            (0..c.trials.len()).map(|k| (x(k), clamp(c.reward_mean[k]))),
            6,
            4,
            colour.stroke_width(2),
        ))?;
        entries.push((
            format!("{}: reward, mean of last {WINDOW}", o.plan.scene),
            colour,
            2,
            Some((6, 4)),
        ));
        if let Some(or) = &o.oracle {
            chart.draw_series(DashedLineSeries::new(
                [(0.5, or.mean), (horizon + 0.5, or.mean)],
                2,
                4,
                colour.stroke_width(1),
            ))?;
            entries.push((
                format!("{}: oracle {:.3}", o.plan.object, or.mean),
                colour,
                1,
                Some((2, 4)),
            ));
        }
    }
    // One line per σ_a the runs used (one unless sessions of other settings were rebuilt).
    let mut far: Vec<f64> = result
        .objects
        .iter()
        .flat_map(|o| o.runs.iter().map(|r| r.signal_std))
        .collect();
    far.sort_by(f64::total_cmp);
    far.dedup();
    for ucb in far {
        chart.draw_series(DashedLineSeries::new(
            [(0.5, ucb), (horizon + 0.5, ucb)],
            8,
            6,
            BLACK.stroke_width(2),
        ))?;
        entries.push((
            format!("merit far from all data (σ_a = {ucb})"),
            BLACK,
            2,
            Some((8, 6)),
        ));
    }
    // An empty chart whose series draw nothing but their key entries.
    let mut key_chart = ChartBuilder::on(&key)
        .margin(8)
        .margin_top(56)
        .build_cartesian_2d(0f64..1f64, 0f64..1f64)?;
    for (label, colour, line, dash) in entries {
        let style = colour.stroke_width(line);
        let series = key_chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(label);
        match dash {
            None => {
                series.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
            }
            Some((on, off)) => {
                series.legend(move |(x, y)| {
                    plotters::element::DashedPathElement::new(
                        vec![(x, y), (x + 24, y)],
                        on,
                        off,
                        style,
                    )
                });
            }
        }
    }
    key_chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE)
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 13))
        .draw()?;
    area.present()?;
    Ok(())
}

/// Size of Figure 12, pixels.
pub const FIGURE_SIZE: (u32, u32) = (1260, 620);

/// Width of the key beside Figure 12's plot, pixels.
const KEY_WIDTH: u32 = 330;

/// A key entry of Figure 12: label, colour, line width and dash (length, gap).
type KeyEntry = (String, RGBColor, u32, Option<(i32, i32)>);

/// Writes `grasp-bench.md`, `trials.csv`, `figure12.png` and `figure12.svg` into `out_dir`
/// (created if missing) and returns their paths.
///
/// # Errors
/// If a file cannot be written or the figure drawn.
pub fn write_outputs(
    result: &BenchmarkResult,
    out_dir: &Path,
) -> Result<Vec<PathBuf>, GraspBenchmarkError> {
    let failed = |path: &Path| {
        let path = path.to_path_buf();
        move |e: String| GraspBenchmarkError::Output { path, reason: e }
    };
    std::fs::create_dir_all(out_dir).map_err(|e| failed(out_dir)(e.to_string()))?;
    crate::bandit::figure::register_embedded_font().map_err(failed(out_dir))?;
    let md = out_dir.join("grasp-bench.md");
    std::fs::write(&md, result.markdown()).map_err(|e| failed(&md)(e.to_string()))?;
    let csv = out_dir.join("trials.csv");
    std::fs::write(&csv, result.trials_csv()).map_err(|e| failed(&csv)(e.to_string()))?;
    let png = out_dir.join("figure12.png");
    {
        let area = BitMapBackend::new(&png, FIGURE_SIZE).into_drawing_area();
        draw_figure12(&area, result).map_err(|e| failed(&png)(e.to_string()))?;
    }
    let svg = out_dir.join("figure12.svg");
    {
        let area = SVGBackend::new(&svg, FIGURE_SIZE).into_drawing_area();
        draw_figure12(&area, result).map_err(|e| failed(&svg)(e.to_string()))?;
    }
    Ok(vec![md, csv, png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{Selection, Timings};

    fn trial(n: u32, reward: f64, mean: f64, converged: bool, contacts: usize) -> TrialRecord {
        TrialRecord {
            n,
            run: None,
            seed: n.into(),
            grasp: [0.0; 6],
            selection: Selection {
                mean,
                std: 0.1,
                merit: mean + 0.1,
                exploitation: mean / (mean + 0.1),
                converged,
                maxima: 1,
            },
            uploaded: false,
            reward,
            lifted: reward > 0.0,
            object_rise: 0.1,
            held_at_end: reward > 0.0,
            dropped: false,
            aborted: false,
            clutter_contacts: contacts,
            clutter_objects: Vec::new(),
            reverse_check_hit: Some(n.is_multiple_of(2)),
            pose_support: 1.0,
            observation_seq: n.into(),
            timings: Timings {
                ask: 0.0,
                observe: 0.0,
                plan: 0.0,
                execute: 0.0,
                commit: 0.0,
                total: 1.0,
                trial_time: 4.0,
            },
            created_at: String::new(),
            failure: None,
            awaiting_reward: false,
            reward_entered_at: None,
        }
    }

    fn run_of(seed: u64, rewards: &[f64], converged_from: u32) -> RunResult {
        RunResult {
            seed,
            session: format!("s{seed}"),
            trials: rewards
                .iter()
                .enumerate()
                .map(|(i, &r)| {
                    let n = i as u32 + 1;
                    trial(n, r, r, n >= converged_from, usize::from(n == 3))
                })
                .collect(),
            wall: 1.0,
            signal_std: SESSION_SIGNAL_STD,
            noise_std: SESSION_NOISE_STD,
        }
    }

    #[test]
    fn figures_take_the_first_and_last_ten_and_the_first_converged_trial() {
        let rewards: Vec<f64> = (0..20).map(|i| if i < 10 { 0.1 } else { 0.6 }).collect();
        let f = run_of(1, &rewards, 14).figures();
        assert!((f.first - 0.1).abs() < 1e-12 && (f.last - 0.6).abs() < 1e-12);
        assert_eq!((f.converged_at, f.first_converged), (Some(14), Some(14)));
        // Converged at trial 2, not at 3, then from 4 on: the trial of convergence is 4.
        let mut flip = run_of(1, &rewards, 4);
        flip.trials[1].selection.converged = true;
        let f = flip.figures();
        assert_eq!((f.converged_at, f.first_converged), (Some(4), Some(2)));
        // Not converged at the end: never.
        flip.trials[19].selection.converged = false;
        assert_eq!(flip.figures().converged_at, None);
        assert!(
            (f.contact_rate - 0.05).abs() < 1e-12,
            "one trial of 20 touched"
        );
        assert_eq!(f.reverse_rate, Some(0.5));
        // μ/M = 0.6 / 0.7 stays below 97.5 %.
        assert_eq!(f.exploiting_at, None);
        // Fewer than ten trials: both windows are the whole run.
        let short = run_of(1, &[0.2, 0.4], 99).figures();
        assert!((short.first - 0.3).abs() < 1e-12 && (short.last - 0.3).abs() < 1e-12);
        assert_eq!(short.converged_at, None);
    }

    #[test]
    fn trailing_mean_averages_up_to_ten_trials() {
        let v: Vec<f64> = (1..=12).map(f64::from).collect();
        let m = trailing_mean(&v);
        assert_eq!(m[0], 1.0);
        assert_eq!(m[1], 1.5);
        assert_eq!(m[9], 5.5);
        assert_eq!(m[11], 7.5, "trials 3–12");
    }

    #[test]
    fn curves_are_mean_and_std_over_runs_up_to_the_shortest_run() {
        let o = ObjectResult {
            plan: ObjectPlan::new("paddle", true, None, None),
            runs: vec![run_of(1, &[0.2, 0.4, 0.6], 9), run_of(2, &[0.4, 0.6], 9)],
            oracle: None,
        };
        let c = o.curves();
        assert_eq!(c.trials, vec![1, 2]);
        assert!((c.mu_mean[0] - 0.3).abs() < 1e-12);
        assert!((c.mu_std[0] - (0.02f64).sqrt()).abs() < 1e-12);
        assert!((c.reward_mean[1] - 0.4).abs() < 1e-12, "(0.3 + 0.5) / 2");
    }

    #[test]
    fn the_paper_plan_and_overrides() {
        let p = ObjectPlan::new("paddle", true, None, None);
        assert_eq!(
            (p.scene.as_str(), p.runs, p.trials),
            ("paddle-clutter", 3, 55)
        );
        let w = ObjectPlan::new("wooden-box", false, Some(1), None);
        assert_eq!((w.scene.as_str(), w.runs, w.trials), ("wooden-box", 1, 40));
    }
}
