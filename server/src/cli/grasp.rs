//! `grasplab grasp`: one simulated trial for people tuning scenes, printed as a summary or JSON
//! and optionally recorded for Rerun.

use std::path::PathBuf;

use anyhow::Context;

use grasplab::motion::PlanParams;
use grasplab::robot::{SimParams, SimRobot, TrialOutcome};
use grasplab::session::{load_scene, load_scene_skill, run_trial};
use grasplab::telemetry::{TrialRecording, write_trial};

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
    /// Override a detractor parameter of the reactive plan, NAME=VALUE (repeatable; names as in
    /// `DetractorParams`, e.g. `max_acceleration=2`), for tuning the reactive controller.
    #[arg(long = "detractor", value_parser = grasplab::session::task_command::parse_detractor)]
    pub detractor: Vec<(String, f64)>,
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

/// Runs `grasplab grasp`; returns what to print.
pub fn grasp(args: &GraspArgs) -> anyhow::Result<String> {
    let scene = load_scene(&args.scene, &args.scenes_dir, &args.data_dir)?;
    let skill = load_scene_skill(&scene)?;
    let robot = SimRobot::new(scene, SimParams::default(), args.seed)?;
    let mut params = PlanParams::default();
    if args.no_detractors {
        params.detractors = None;
    } else {
        params
            .override_detractors(&args.detractor)
            .map_err(anyhow::Error::msg)?;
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
