//! One trial on any robot: observe the scene, place and plan the grasp, execute it — the path
//! `grasplab grasp`, the task batches and the sessions' loop all run.

use std::path::PathBuf;

use anyhow::Context;

use super::attempt::{PlannedGrasp, plan_attempt};
use crate::motion::{GraspSkill, PlanParams};
use crate::robot::{GraspAttempt, Robot, SceneObservation, SimRobot, TrialOutcome};
use crate::scene::{Scene, SceneLibrary, SceneName};

/// Loads scene `name` from the shipped scenes (`scenes_dir`, default the repository's) or the
/// uploads of `data_dir`.
pub fn load_scene(
    name: &str,
    scenes_dir: &Option<PathBuf>,
    data_dir: &Option<PathBuf>,
) -> anyhow::Result<Scene> {
    let dir = SceneLibrary::dir_or_shipped(scenes_dir.clone());
    let library = SceneLibrary::new(dir, data_dir.as_deref());
    let name = SceneName::new(name).map_err(|e| anyhow::anyhow!("scene name: {e}"))?;
    Ok(library
        .load(&name)
        .map_err(|e| anyhow::anyhow!("scene {name}: {e}"))?
        .scene)
}

/// What one observe → plan → execute pass produced, with the wall time of each step.
pub struct Executed {
    /// What the robot saw.
    pub observation: SceneObservation,
    /// The grasp pose and the plans executed.
    pub planned: PlannedGrasp,
    /// What happened.
    pub outcome: TrialOutcome,
    /// Wall time of the observation (rendering and pose estimation), s.
    pub observe_time: f64,
    /// Wall time of planning the reactive and the unreactive approach, s.
    pub plan_time: f64,
}

/// Observes the scene with `robot`, plans `grasp` (object frame) with `skill` from the robot's
/// rest pose, and executes it.
pub fn observe_plan_execute(
    robot: &dyn Robot,
    scene: &Scene,
    skill: &GraspSkill,
    grasp: &[f64; 6],
    params: &PlanParams,
) -> anyhow::Result<Executed> {
    let t0 = std::time::Instant::now();
    let observation = robot.observe().context("observing the scene")?;
    let observe_time = t0.elapsed().as_secs_f64();
    let observed = std::time::Instant::now();
    let planned = plan_attempt(
        scene,
        skill,
        &observation,
        &robot.world_from_hand_rest(),
        grasp,
        params,
    )?;
    let plan_time = observed.elapsed().as_secs_f64();
    let outcome = robot.execute(&planned.attempt)?;
    Ok(Executed {
        observation,
        planned,
        outcome,
        observe_time,
        plan_time,
    })
}

/// One trial of a scene with a grasp on a simulated robot: observed, planned, executed.
pub struct Trial {
    /// The robot it ran on.
    pub robot: SimRobot,
    /// What the robot saw.
    pub observation: SceneObservation,
    /// What it executed.
    pub attempt: GraspAttempt,
    /// What happened.
    pub outcome: TrialOutcome,
}

/// Observes, plans and executes one grasp on a simulated robot.
pub fn run_trial(
    robot: SimRobot,
    skill: &GraspSkill,
    grasp: &[f64; 6],
    params: &PlanParams,
) -> anyhow::Result<Trial> {
    let executed = observe_plan_execute(&robot, robot.scene(), skill, grasp, params)?;
    Ok(Trial {
        robot,
        observation: executed.observation,
        attempt: executed.planned.attempt,
        outcome: executed.outcome,
    })
}
