//! `grasplab bench reach`: how fast the planned reaches move the arm against the robot's real
//! limits — peak joint speed and acceleration, inverse-kinematics branch jumps, the slowdown
//! that makes each reach fit — over the demonstrated and random grasps of each scene.

use std::path::PathBuf;

use grasplab::robot::RobotModel;
use grasplab::session::load_scene;
use grasplab::session::reach_survey::{SurveyParams, report, survey_scene};

/// Options of `grasplab bench reach`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReachBenchArgs {
    /// The scenes, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "wooden-box,wooden-box-clutter,paddle,paddle-clutter,watering-can,watering-can-clutter"
    )]
    pub scenes: Vec<String>,
    /// Uniform random grasps per scene, in its grasp bounds.
    #[arg(long, default_value_t = 300)]
    pub random: usize,
    /// Seed of the random grasps.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Placement seeds (1..=N) the grasps are observed and planned with, in turn.
    #[arg(long, default_value_t = 3)]
    pub placements: u64,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
}

/// Runs the survey and returns the report.
pub fn run(args: &ReachBenchArgs) -> anyhow::Result<String> {
    let params = SurveyParams {
        random: args.random,
        seed: args.seed,
        placements: args.placements,
        ..SurveyParams::default()
    };
    let mut out = format!(
        "grasplab bench reach: {} random grasps per scene (seed {}), placements 1..={}; limits: the URDF speeds, 20 rad/s²\n\n",
        args.random, args.seed, args.placements
    );
    let mut all = Vec::new();
    let mut joints = Vec::new();
    for name in &args.scenes {
        let scene = load_scene(name.trim(), &args.scenes_dir, &None)?;
        joints = RobotModel::of_scene(&scene)?
            .arm()
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let started = std::time::Instant::now();
        let records = survey_scene(&scene, &params)?;
        out += &report(name, &records, &joints);
        out += &format!("({:.1} s)\n\n", started.elapsed().as_secs_f64());
        all.extend(records);
    }
    if args.scenes.len() > 1 {
        out += &report("all scenes", &all, &joints);
    }
    Ok(out)
}
