//! The `grasplab grasp` and `grasplab bench sim` commands: one simulated trial for people tuning
//! scenes, and the simulator's speed over a scene's demonstrated grasps.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use super::attempt::{load_scene_skill, plan_attempt};
use crate::motion::PlanParams;
use crate::robot::{Phase, Robot, SimParams, SimRobot, TrialOutcome};
use crate::scene::{Scene, SceneLibrary, SceneName, parse_demonstrated_grasps};
use crate::telemetry::{TrialRecording, write_trial};

/// `x,y,z,rx,ry,rz`: six comma-separated numbers.
pub fn parse_grasp(text: &str) -> Result<[f64; 6], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|e| format!("{v:?}: {e}")))
        .collect::<Result<_, _>>()?;
    let grasp: [f64; 6] = values.try_into().map_err(|v: Vec<f64>| {
        format!("{} numbers given, a grasp has 6 (x,y,z,rx,ry,rz)", v.len())
    })?;
    if grasp.iter().any(|v| !v.is_finite()) {
        return Err("every grasp value must be finite".into());
    }
    Ok(grasp)
}

/// Options of `grasplab grasp`.
#[derive(Debug, Clone, clap::Args)]
pub struct GraspArgs {
    /// The scene (a shipped or uploaded scene name).
    #[arg(long)]
    pub scene: String,
    /// The grasp in the object frame: x,y,z (m), rx,ry,rz (rotation vector, rad).
    #[arg(long, value_parser = parse_grasp, allow_hyphen_values = true)]
    pub grasp: [f64; 6],
    /// Seed of the object placement and the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Plan without detractor fields.
    #[arg(long)]
    pub no_detractors: bool,
    /// Write a Rerun recording of the trial here (.rrd).
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// Print the whole outcome as JSON (trajectories included) instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
    /// Data directory whose uploaded scenes are also looked up.
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
}

/// Loads scene `name` from the shipped scenes (`scenes_dir`, default the repository's) or the
/// uploads of `data_dir`.
pub(crate) fn load_scene(
    name: &str,
    scenes_dir: &Option<PathBuf>,
    data_dir: &Option<PathBuf>,
) -> anyhow::Result<Scene> {
    let dir = scenes_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes"));
    let library = SceneLibrary::new(dir, data_dir.as_deref());
    let name = SceneName::new(name).map_err(|e| anyhow::anyhow!("scene name: {e}"))?;
    Ok(library
        .load(&name)
        .map_err(|e| anyhow::anyhow!("scene {name}: {e}"))?
        .scene)
}

/// One trial of `scene` with the grasp: observed, planned, executed.
pub struct Trial {
    /// The robot it ran on.
    pub robot: SimRobot,
    /// What the robot saw.
    pub observation: crate::robot::SceneObservation,
    /// What it executed.
    pub attempt: crate::robot::GraspAttempt,
    /// What happened.
    pub outcome: TrialOutcome,
}

/// Observes, plans and executes one grasp on a simulated robot.
pub fn run_trial(
    robot: SimRobot,
    skill: &crate::motion::GraspSkill,
    grasp: &[f64; 6],
    params: &PlanParams,
) -> anyhow::Result<Trial> {
    let observation = robot.observe().context("observing the scene")?;
    let planned = plan_attempt(
        robot.scene(),
        skill,
        &observation,
        &robot.world_from_hand_rest(),
        grasp,
        params,
    )?;
    let outcome = robot.execute(&planned.attempt)?;
    Ok(Trial {
        robot,
        observation,
        attempt: planned.attempt,
        outcome,
    })
}

/// Runs `grasplab grasp`; returns what to print.
pub fn grasp(args: &GraspArgs) -> anyhow::Result<String> {
    let scene = load_scene(&args.scene, &args.scenes_dir, &args.data_dir)?;
    let skill = load_scene_skill(&scene)?;
    let robot = SimRobot::new(scene, SimParams::default(), args.seed)?;
    let mut params = PlanParams::default();
    if args.no_detractors {
        params.detractors = None;
    }
    let trial = run_trial(robot, &skill, &args.grasp, &params)?;
    if let Some(path) = &args.rrd {
        let instance = trial.robot.instance();
        write_trial(
            path,
            &TrialRecording {
                scene: trial.robot.scene(),
                instance: &instance,
                model: Some(trial.robot.model()),
                observation: Some(&trial.observation),
                plan: Some(&trial.attempt.plan),
                unreactive_plan: trial.attempt.unreactive_plan.as_ref(),
                outcome: &trial.outcome,
            },
        )
        .with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        return Ok(serde_json::to_string_pretty(&trial.outcome)? + "\n");
    }
    Ok(summary(&trial.outcome))
}

/// A human-readable account of a trial.
pub fn summary(o: &TrialOutcome) -> String {
    let mut s = String::new();
    let lift = &o.lift;
    s += &format!("reward          {:.3}\n", o.reward);
    if let Some(abort) = &o.abort {
        s += &format!("aborted         {abort:?}\n");
    }
    s += &format!(
        "lift            rose {:.1} mm of {:.0} mm, held at end: {}, dropped: {}\n",
        lift.object_rise * 1e3,
        lift.lift_height * 1e3,
        lift.held_at_end,
        lift.dropped
    );
    s += &format!(
        "fingers         moved {:.3} rad during the lift; stalled on contact: {:?}; object slipped {:.1} mm\n",
        lift.finger_motion,
        o.stalled,
        lift.slip * 1e3
    );
    s += &format!(
        "tracking        palm within {:.2} mm (rms {:.2} mm) and {:.2}° of the plan; IK residual ≤ {:.2} mm\n",
        o.tracking.max_position_error * 1e3,
        o.tracking.rms_position_error * 1e3,
        o.tracking.max_orientation_error.to_degrees(),
        o.tracking.max_ik_residual * 1e3
    );
    s += &format!(
        "reach touch     hardest press on the target before the close {:.1} N{}\n",
        o.reach_touch.peak_force,
        match (&o.reach_touch.robot_link, o.reach_touch.time) {
            (Some(link), Some(t)) => format!(" ({link} at {t:.2} s)"),
            _ => String::new(),
        }
    );
    if o.clutter_contacts.is_empty() {
        s += "clutter         no contact during the reach\n";
    }
    for c in &o.clutter_contacts {
        s += &format!(
            "clutter         {} touched {} at {:.2}–{:.2} s, impulse {:.4} N s, peak {:.1} N\n",
            c.robot_link, c.object, c.first_time, c.last_time, c.total_impulse, c.peak_force
        );
    }
    match &o.reverse_check {
        Some(r) if r.would_hit => {
            s += &format!(
                "reverse check   without detractors and preshaping the approach would hit {:?} (with {:?}) at {:.2} s\n",
                r.objects,
                r.robot_links,
                r.first_hit_time.unwrap_or(f64::NAN)
            )
        }
        Some(r) => {
            s += &format!(
                "reverse check   without detractors and preshaping the approach stays clear ({} samples)\n",
                r.samples
            )
        }
        None => {}
    }
    let phases: Vec<String> = o
        .phases
        .iter()
        .map(|p| format!("{} {:.2}–{:.2}", p.phase.as_str(), p.start, p.end))
        .collect();
    s += &format!("phases          {}\n", phases.join(", "));
    s += &format!(
        "timing          {:.2} s simulated in {:.3} s wall ({:.1}× real time, {} steps)\n",
        o.trial_time,
        o.wall_time,
        o.real_time_factor(),
        o.steps
    );
    s
}

/// Options of `grasplab bench sim`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimBenchArgs {
    /// The scene whose demonstrated grasps are run.
    #[arg(long, default_value = "wooden-box")]
    pub scene: String,
    /// Trials (demonstrated grasps in turn, placement seeds 1, 2, …).
    #[arg(long, default_value_t = 7)]
    pub trials: usize,
    /// Run this grasp (x,y,z,rx,ry,rz) in every trial instead of the demonstrated ones.
    #[arg(long, value_parser = parse_grasp, allow_hyphen_values = true)]
    pub grasp: Option<[f64; 6]>,
    /// Use this placement and sensor seed in every trial instead of 1, 2, … (with `--jitter`,
    /// how much the reward moves under small grasp changes on one scene instance).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Shift each trial's grasp position by a uniform random offset of at most this many metres
    /// per axis (trial 1 unshifted).
    #[arg(long, default_value_t = 0.0)]
    pub jitter: f64,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
}

/// Simulated and wall-clock time of one phase, summed over trials.
#[derive(Default, Clone, Copy)]
struct PhaseTotals {
    simulated: f64,
    wall: f64,
}

/// The grasp of trial `k` (0-based): `grasp` shifted by a seeded uniform offset of at most
/// `jitter` metres per position axis; trial 0 is unshifted.
fn jittered(grasp: [f64; 6], jitter: f64, k: usize) -> [f64; 6] {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    if jitter <= 0.0 || k == 0 {
        return grasp;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(k as u64);
    let mut shifted = grasp;
    for v in shifted.iter_mut().take(3) {
        *v += rng.random_range(-jitter..=jitter);
    }
    shifted
}

/// Runs `grasplab bench sim`: every trial's simulated and wall time, per phase and in all, and
/// the reward's spread; returns the report.
pub fn bench(args: &SimBenchArgs) -> anyhow::Result<String> {
    if args.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if !(args.jitter.is_finite() && args.jitter >= 0.0) {
        bail!("--jitter must be a non-negative number of metres");
    }
    let scene = load_scene(&args.scene, &args.scenes_dir, &None)?;
    let skill = load_scene_skill(&scene)?;
    let grasps_path = scene
        .resolve(scene.grasp_demonstrations())
        .context("the scene's demonstrated grasps are missing")?;
    let grasps = parse_demonstrated_grasps(&std::fs::read_to_string(&grasps_path)?)?;
    if grasps.is_empty() {
        bail!("{} has no grasps", grasps_path.display());
    }
    let bar = ProgressBar::new(args.trials as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} trials  {msg}",
        )?
        .progress_chars("=> "),
    );
    let started = Instant::now();
    let mut report = format!(
        "grasplab bench sim: scene {}, {} trials, one thread\n\n| trial | seed | grasp | reward | lifted | reach touch N | simulated s | wall s | × real time | steps | µs/step |\n|---:|---:|---|---:|---|---:|---:|---:|---:|---:|---:|\n",
        args.scene, args.trials
    );
    let mut factors = Vec::new();
    let mut rewards = Vec::new();
    let mut phases: Vec<(Phase, PhaseTotals)> = Vec::new();
    let (mut simulated, mut wall) = (0.0, 0.0);
    for k in 0..args.trials {
        let base = args.grasp.unwrap_or(grasps[k % grasps.len()].params);
        let grasp = jittered(base, args.jitter, k);
        let seed = args.seed.unwrap_or(k as u64 + 1);
        bar.set_message(format!("trial {}", k + 1));
        let robot = SimRobot::new(scene.clone(), SimParams::default(), seed)?;
        let trial = run_trial(robot, &skill, &grasp, &PlanParams::default())?;
        let o = &trial.outcome;
        factors.push(o.real_time_factor());
        rewards.push(o.reward);
        simulated += o.trial_time;
        wall += o.wall_time;
        for span in &o.phases {
            let totals = match phases.iter_mut().find(|(p, _)| *p == span.phase) {
                Some((_, t)) => t,
                None => {
                    phases.push((span.phase, PhaseTotals::default()));
                    &mut phases.last_mut().expect("just pushed").1
                }
            };
            totals.simulated += span.end - span.start;
            totals.wall += span.wall_time;
        }
        report += &format!(
            "| {} | {} | {} | {:.3} | {} | {:.1} | {:.2} | {:.3} | {:.1} | {} | {:.0} |\n",
            k + 1,
            seed,
            grasp.map(|v| format!("{v:.4}")).join(","),
            o.reward,
            if o.lift.lifted(&SimParams::default().reward) {
                "yes"
            } else {
                "no"
            },
            o.reach_touch.peak_force,
            o.trial_time,
            o.wall_time,
            o.real_time_factor(),
            o.steps,
            o.wall_time / o.steps.max(1) as f64 * 1e6
        );
        bar.inc(1);
    }
    bar.finish_and_clear();
    factors.sort_by(f64::total_cmp);
    let n = rewards.len() as f64;
    let mean = rewards.iter().sum::<f64>() / n;
    let std = (rewards.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    report += &format!(
        "\nreward: mean {mean:.3}, std {std:.3} (population), min {:.3}, max {:.3}\n",
        rewards.iter().copied().fold(f64::INFINITY, f64::min),
        rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    report += "\n| phase | simulated s | wall s | × real time |\n|---|---:|---:|---:|\n";
    for (phase, t) in &phases {
        report += &format!(
            "| {} | {:.2} | {:.3} | {:.1} |\n",
            phase.as_str(),
            t.simulated,
            t.wall,
            t.simulated / t.wall.max(1e-12)
        );
    }
    report += &format!(
        "\nall trials: {simulated:.1} s simulated in {wall:.2} s of trial execution ({:.1}× real time); median {:.1}×, slowest {:.1}×; {:.1} s in all with observation and planning\n",
        simulated / wall.max(1e-12),
        factors[factors.len() / 2],
        factors[0],
        started.elapsed().as_secs_f64()
    );
    Ok(report)
}
