//! The simulated robot: a rapier world built from the scene, the PA-10 + Barrett URDF as a
//! multibody, and the trial of Section 4.2.1 run in it. Only this module knows rapier.

mod contacts;
mod convert;
mod params;
mod reverse_check;
mod robot_body;
mod trial_runner;
mod world;

use std::sync::Mutex;

use nalgebra::Isometry3;

pub use params::SimParams;

use super::ik::home_posture;
use super::interface::{GraspAttempt, Robot, RobotError, RobotKind, SceneObservation};
use super::model::RobotModel;
use super::reach::JointPath;
use super::safety::SafetyLimits;
use super::trial::TrialOutcome;
use crate::motion::Plan;
use crate::perception::{EcvdCloud, Observation};
use crate::scene::{Scene, SceneInstance};
use trial_runner::TrialSetup;

/// The robot and scene in simulation; `reset` draws a new object placement.
pub struct SimRobot {
    scene: Scene,
    model: RobotModel,
    params: SimParams,
    home: Vec<f64>,
    safety: SafetyLimits,
    state: Mutex<State>,
}

struct State {
    seed: u64,
    instance: SceneInstance,
}

impl SimRobot {
    /// The scene's robot (its `robot.urdf`) in the scene, objects placed for `seed`.
    pub fn new(scene: Scene, params: SimParams, seed: u64) -> Result<Self, RobotError> {
        let model = RobotModel::of_scene(&scene)?;
        Ok(Self::with_model(scene, model, params, seed))
    }

    /// A simulated `model` in `scene`, objects placed for `seed`.
    pub fn with_model(scene: Scene, model: RobotModel, params: SimParams, seed: u64) -> Self {
        let instance = scene.instance(seed);
        let safety = SafetyLimits::new(model.arm(), &scene, &params.safety);
        Self {
            scene,
            model,
            params,
            home: home_posture(),
            safety,
            state: Mutex::new(State { seed, instance }),
        }
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The simulation settings.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// What every motion is checked against before the arm moves.
    pub fn safety(&self) -> &SafetyLimits {
        &self.safety
    }

    /// The arm's rest posture, rad: where every reach starts.
    pub fn home(&self) -> &[f64] {
        &self.home
    }

    /// Runs a trial whose reach is given as joint set-points: `reach.q[k]` at `plan.times[k]`
    /// with `plan`'s finger angles and spread (its hand poses are what the tracking compares
    /// with), after the same safety check as [`Robot::execute`]; `unreactive`, when given, is
    /// reverse-checked. This is how the reference driver executes what a server streamed.
    pub fn execute_setpoints(
        &self,
        plan: &Plan,
        reach: &JointPath,
        unreactive: Option<&Plan>,
    ) -> Result<TrialOutcome, RobotError> {
        let started = std::time::Instant::now();
        let instance = self.lock().instance.clone();
        let setup = self.setup(&instance);
        let reverse = trial_runner::reverse_check_of(&setup, unreactive)?;
        trial_runner::run_reach(&setup, plan, reach, reverse, started)
    }

    fn setup<'a>(&'a self, instance: &'a SceneInstance) -> TrialSetup<'a> {
        TrialSetup {
            scene: &self.scene,
            instance,
            model: &self.model,
            home: &self.home,
            params: &self.params,
            safety: &self.safety,
        }
    }

    /// Where the objects are this trial (the ground truth pose estimation aims for).
    pub fn instance(&self) -> SceneInstance {
        self.lock().instance.clone()
    }

    /// What every camera reports of the scene as placed now, world frame: the raw ECVDs the
    /// pose is estimated from (the simulated cameras' noise drawn from the last reset's seed).
    pub fn camera_cloud(&self) -> EcvdCloud {
        let (seed, instance) = {
            let state = self.lock();
            (state.seed, state.instance.clone())
        };
        Observation::all_cameras(&self.scene, &instance, seed).cloud_in_world()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic inside a trial leaves no partial state behind: the world is rebuilt per trial.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Robot for SimRobot {
    fn kind(&self) -> RobotKind {
        RobotKind::Sim
    }

    fn world_from_hand_rest(&self) -> Isometry3<f64> {
        self.scene.world_from_robot_base() * self.model.arm().base_from_hand(&self.home)
    }

    fn observe(&self) -> Result<SceneObservation, RobotError> {
        super::scene_estimate::estimate_scene(&self.scene, self.camera_cloud())
    }

    fn execute(&self, attempt: &GraspAttempt) -> Result<TrialOutcome, RobotError> {
        let instance = self.lock().instance.clone();
        trial_runner::run(&self.setup(&instance), attempt)
    }

    fn robot_model(&self) -> Option<&RobotModel> {
        Some(&self.model)
    }

    fn reset(&self, seed: u64) -> Result<(), RobotError> {
        let mut state = self.lock();
        state.seed = seed;
        state.instance = self.scene.instance(seed);
        Ok(())
    }
}

#[cfg(test)]
mod tests;
