//! `grasplab bench sim`: the simulator's speed over a scene's demonstrated grasps, per phase
//! and in all, with the reward's spread.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use super::grasp::parse_grasp;
use grasplab::motion::PlanParams;
use grasplab::robot::{Phase, SimParams, SimRobot};
use grasplab::scene::parse_demonstrated_grasps;
use grasplab::session::{load_scene, load_scene_skill, run_trial};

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
    /// Time and check the reaches against the real PA-10's limits (the URDF speeds, 20 rad/s²)
    /// instead of the simulator's 100 × ones.
    #[arg(long)]
    pub real_limits: bool,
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
        "grasplab bench sim: scene {}, {} trials, one thread\n\n| trial | seed | grasp | reward | lifted | reach touch N | tracking max / rms mm | clutter touches | reverse hit | simulated s | wall s | × real time | steps | µs/step |\n|---:|---:|---|---:|---|---:|---:|---:|---|---:|---:|---:|---:|---:|\n",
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
        let params = SimParams::at_limits(args.real_limits);
        let robot = SimRobot::new(scene.clone(), params, seed)?;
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
            "| {} | {} | {} | {:.3} | {} | {:.1} | {:.2} / {:.2} | {} | {} | {:.2} | {:.3} | {:.1} | {} | {:.0} |\n",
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
            o.tracking.max_position_error * 1e3,
            o.tracking.rms_position_error * 1e3,
            o.clutter_contacts.len(),
            match &o.reverse_check {
                Some(r) if r.would_hit => "yes",
                Some(_) => "no",
                None => "–",
            },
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
