//! How fast the planned reaches move the arm: the shipped demonstrated grasps and uniform random
//! grasps of each scene planned as `grasplab grasp` plans them (observe → plan), solved into
//! joint paths, and measured against the robot's real limits (the URDF speeds and
//! [`SafetyParams::default`]'s acceleration): peak speed and acceleration, inverse-kinematics
//! branch jumps, and the slowdown that makes each reach fit. `grasplab bench reach` prints it.

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::attempt::{load_scene_skill, plan_attempt};
use crate::motion::PlanParams;
use crate::robot::ik::IkParams;
use crate::robot::reach::{ReachTolerance, ik_params, joint_path};
use crate::robot::safety::PeakRates;
use crate::robot::timing::fit_reach;
use crate::robot::{Robot, SafetyLimits, SafetyParams, SimParams, SimRobot};
use crate::scene::{Scene, parse_demonstrated_grasps};

/// What to survey. Every field has a default.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyParams {
    /// Uniform random grasps per scene, in its grasp bounds (default `300`).
    pub random: usize,
    /// Seed of the random grasps (default `1`).
    pub seed: u64,
    /// Placement seeds the grasps are observed and planned with, in turn (default `3`: seeds
    /// 1, 2, 3).
    pub placements: u64,
    /// A joint step between consecutive samples larger than this counts as a branch jump, rad
    /// (default `0.1`: 10 rad/s at 100 Hz, [`crate::robot::ik::IkParams::max_sample_jump`]).
    pub jump: f64,
}

impl Default for SurveyParams {
    fn default() -> Self {
        Self {
            random: 300,
            seed: 1,
            placements: 3,
            jump: 0.1,
        }
    }
}

/// Where a surveyed grasp came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspSource {
    /// The scene's demonstrated-grasps CSV.
    Demonstrated,
    /// Uniform in the scene's grasp bounds.
    Random,
}

/// One surveyed reach.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyedReach {
    /// The grasp.
    pub grasp: [f64; 6],
    /// Where it came from.
    pub source: GraspSource,
    /// What its reach came to solved sample by sample without the continuity rule
    /// (`max_sample_jump = ∞`, as before it); `Err` says why it has no joint path.
    pub unbounded: Result<ReachFigures, String>,
    /// … and as [`joint_path`] solves it, with the continuity rule.
    pub continuous: Result<ReachFigures, String>,
}

/// The figures of one reach with a joint path.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachFigures {
    /// Peak rates of the joint path as planned, relative to the real limits.
    pub peak: PeakRates,
    /// The peak acceleration, rad/s².
    pub peak_acceleration: f64,
    /// Samples (the first from the rest posture included) where a joint steps more than
    /// [`SurveyParams::jump`].
    pub jumps: usize,
    /// The largest joint step between consecutive samples, rad.
    pub max_step: f64,
    /// The planned reach's duration, s.
    pub duration: f64,
    /// How many times longer than planned the reach takes once timed to the real limits (1: it
    /// fits as planned).
    pub slowdown: f64,
    /// Its duration once fitted, s.
    pub fitted_duration: f64,
    /// Whether the fitted reach passes the real limits' check (joint ranges and workspace too).
    pub passes: bool,
    /// Why it does not, when it does not: the check's violation.
    pub refusal: Option<String>,
    /// The number of set-points (the step of the final stop in [`PeakRates::acceleration_step`]).
    pub samples: usize,
}

/// Surveys `scene`'s demonstrated grasps and `params.random` random grasps.
pub fn survey_scene(scene: &Scene, params: &SurveyParams) -> anyhow::Result<Vec<SurveyedReach>> {
    let skill = load_scene_skill(scene)?;
    let grasps_path = scene
        .resolve(scene.grasp_demonstrations())
        .context("the scene's demonstrated grasps are missing")?;
    let demonstrated = parse_demonstrated_grasps(&std::fs::read_to_string(&grasps_path)?)?;
    let space = scene.grasp_space().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let random = (0..params.random).map(|_| {
        let (lo, hi) = (space.lo(), space.hi());
        std::array::from_fn(|i| rng.random_range(lo[i]..=hi[i]))
    });
    let grasps: Vec<([f64; 6], GraspSource)> = demonstrated
        .iter()
        .map(|g| (g.params, GraspSource::Demonstrated))
        .chain(random.map(|g| (g, GraspSource::Random)))
        .collect();
    let sim = SimParams::default();
    let mut robots = Vec::new();
    for seed in 1..=params.placements.max(1) {
        let robot = SimRobot::new(scene.clone(), sim.clone(), seed)?;
        let observation = robot.observe().context("observing the scene")?;
        robots.push((robot, observation));
    }
    let limits = |robot: &SimRobot| {
        SafetyLimits::new(robot.model().arm(), robot.scene(), &SafetyParams::default())
    };
    let real = limits(&robots[0].0);
    let mut out = Vec::with_capacity(grasps.len());
    for (k, (grasp, source)) in grasps.into_iter().enumerate() {
        let (robot, observation) = &robots[k % robots.len()];
        let survey =
            |ik: &IkParams| survey_grasp(robot, &skill, observation, &grasp, ik, &real, params);
        let ik = ik_params(robot.home());
        out.push(SurveyedReach {
            grasp,
            source,
            unbounded: survey(&IkParams {
                max_sample_jump: f64::INFINITY,
                ..ik.clone()
            }),
            continuous: survey(&ik),
        });
    }
    Ok(out)
}

fn survey_grasp(
    robot: &SimRobot,
    skill: &crate::motion::GraspSkill,
    observation: &crate::robot::SceneObservation,
    grasp: &[f64; 6],
    ik: &IkParams,
    real: &SafetyLimits,
    params: &SurveyParams,
) -> Result<ReachFigures, String> {
    let planned = plan_attempt(
        robot.scene(),
        skill,
        observation,
        &robot.world_from_hand_rest(),
        grasp,
        &PlanParams::default(),
    )
    .map_err(|e| e.to_string())?;
    let plan = &planned.attempt.plan;
    let home = robot.home();
    let path = joint_path(
        robot.model().arm(),
        &robot.scene().world_from_robot_base().inverse(),
        &plan.world_from_hand,
        home,
        ik,
        ReachTolerance::of(robot.params()),
    )
    .map_err(|e| e.to_string())?;
    let peak = real.peak_rates(&plan.times, &path.q, home);
    let mut rows: Vec<&[f64]> = vec![home];
    rows.extend(path.q.iter().map(Vec::as_slice));
    let steps: Vec<f64> = rows
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(w[1])
                .map(|(a, b)| (b - a).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let duration = plan.times[plan.times.len() - 1] - plan.times[0];
    let period = plan.times[1] - plan.times[0];
    let fitted = fit_reach(real, plan, &path, home, 1.0 / period);
    let motion = crate::robot::safety::ReachMotion {
        times: &fitted.times,
        arm: &fitted.arm,
        start: home,
        world_from_base: robot.scene().world_from_robot_base(),
        chain: robot.model().arm(),
        lift_height: robot.params().lift_height,
    };
    Ok(ReachFigures {
        peak,
        peak_acceleration: peak.acceleration * real.joints()[peak.acceleration_joint].acceleration,
        jumps: steps.iter().filter(|s| **s > params.jump).count(),
        max_step: steps.iter().copied().fold(0.0, f64::max),
        duration,
        slowdown: fitted.slowdown,
        fitted_duration: fitted.times[fitted.times.len() - 1] - fitted.times[0],
        passes: real.check(&motion).is_ok(),
        refusal: real.check(&motion).err().map(|e| e.to_string()),
        samples: plan.times.len(),
    })
}

/// The `q`-quantile (0..=1, nearest rank) of `values`; NaN for none.
fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// A markdown table row of the distribution of `values`: min, median, p90, p99, max.
fn distribution(name: &str, values: &[f64]) -> String {
    let q = |p| quantile(values, p);
    format!(
        "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
        q(0.0),
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    )
}

/// The report of one scene's survey (or of several scenes' records together).
pub fn report(name: &str, records: &[SurveyedReach], joint_names: &[String]) -> String {
    let demonstrated = records
        .iter()
        .filter(|r| r.source == GraspSource::Demonstrated)
        .count();
    let mut out = format!(
        "### {name}\n\n{} grasps ({demonstrated} demonstrated, {} random)\n\n",
        records.len(),
        records.len() - demonstrated,
    );
    let unbounded: Vec<&Result<ReachFigures, String>> =
        records.iter().map(|r| &r.unbounded).collect();
    let continuous: Vec<&Result<ReachFigures, String>> =
        records.iter().map(|r| &r.continuous).collect();
    out += &solver_report(
        "solved sample by sample without the continuity rule (before)",
        &unbounded,
        joint_names,
    );
    out += &solver_report("with the continuity rule", &continuous, joint_names);
    out
}

fn solver_report(
    title: &str,
    reaches: &[&Result<ReachFigures, String>],
    joint_names: &[String],
) -> String {
    let figures: Vec<&ReachFigures> = reaches.iter().filter_map(|r| r.as_ref().ok()).collect();
    let refused_jump = reaches
        .iter()
        .filter(|r| r.as_ref().is_err_and(|e| e.contains("jump")))
        .count();
    let of = |f: fn(&ReachFigures) -> f64| figures.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let mut out = format!(
        "#### {title}\n\n{} with a joint path, {} without ({refused_jump} of them refused for a branch jump)\n\n",
        figures.len(),
        reaches.len() - figures.len()
    );
    out += "| figure | min | median | p90 | p99 | max |\n|---|---:|---:|---:|---:|---:|\n";
    out += &distribution("peak speed / URDF limit", &of(|r| r.peak.speed));
    out += &distribution("peak acceleration, rad/s²", &of(|r| r.peak_acceleration));
    out += &distribution("peak acceleration / limit", &of(|r| r.peak.acceleration));
    out += &distribution("largest joint step per sample, rad", &of(|r| r.max_step));
    out += &distribution("slowdown to fit", &of(|r| r.slowdown));
    out += &distribution("reach duration planned, s", &of(|r| r.duration));
    out += &distribution("reach duration fitted, s", &of(|r| r.fitted_duration));
    let mut at_peak = vec![0usize; joint_names.len()];
    for r in &figures {
        at_peak[r.peak.speed_joint] += 1;
    }
    let with_jumps = figures.iter().filter(|r| r.jumps > 0).count();
    let jump_samples: usize = figures.iter().map(|r| r.jumps).sum();
    let fit = figures.iter().filter(|r| r.peak.within()).count();
    let passes = figures.iter().filter(|r| r.passes).count();
    out += &format!(
        "\nwithin the real limits as planned: {fit} of {}; after fitting, {passes} pass the check\n",
        figures.len()
    );
    out += &format!("reaches with a branch jump: {with_jumps} ({jump_samples} samples in all)\n");
    let at_start = figures
        .iter()
        .filter(|r| r.peak.acceleration_step <= 1)
        .count();
    let at_stop = figures
        .iter()
        .filter(|r| r.peak.acceleration_step + 1 >= r.samples)
        .count();
    out += &format!(
        "peak acceleration at the start (first two steps): {at_start}, at the final stop (last two): {at_stop}, in between: {}\n",
        figures.len() - at_start - at_stop
    );
    let mut refusals: Vec<String> = figures.iter().filter_map(|r| r.refusal.clone()).collect();
    refusals.truncate(3);
    for r in refusals {
        out += &format!("- refused after fitting: {r}\n");
    }
    let peaks: Vec<String> = joint_names
        .iter()
        .zip(&at_peak)
        .filter(|(_, n)| **n > 0)
        .map(|(j, n)| format!("{j} {n}"))
        .collect();
    out += &format!("joint of the peak speed: {}\n\n", peaks.join(", "));
    out
}
