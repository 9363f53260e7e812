//! The one interface every robot backend implements — observe the scene, execute a planned
//! grasp, reset — shared by the simulator, the dummy and a real robot.

use nalgebra::Isometry3;
use serde::Serialize;

use super::trial::TrialOutcome;
use crate::motion::Plan;
use crate::perception::Ecvd;

/// What the robot's cameras and pose estimation report about the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObservation {
    /// The estimated pose of the target object, world frame; grasps in the object frame are
    /// placed with it.
    pub world_from_object: Isometry3<f64>,
    /// The descriptors the controller plans with, world frame: the object model projected with
    /// the estimated pose, followed by what the cameras saw (object and clutter).
    pub ecvds_in_world: Vec<Ecvd>,
    /// How many of `ecvds_in_world` (the last ones) were observed.
    pub observed: usize,
    /// Per descriptor of `ecvds_in_world`: whether it is clutter, an observed edge of neither the
    /// target nor the table ([`SceneRepresentation::clutter_flags`](crate::perception::SceneRepresentation::clutter_flags)).
    pub clutter: Vec<bool>,
    /// How well the estimate is supported: the sum of its matches' Tukey weights, a robust count
    /// of the observed descriptors it explains (≥ 0; the pose estimate's `support`).
    pub support: f64,
}

/// A grasp to execute: the reactive plan, and optionally the same approach planned without
/// detractor fields and preshaping for the reverse check.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspAttempt {
    /// The plan to execute (hand and finger trajectory from the rest pose to the grasp pose).
    pub plan: Plan,
    /// The same start and grasp planned without detractors or preshaping; the backend checks
    /// whether that motion would have hit clutter.
    pub unreactive_plan: Option<Plan>,
}

/// Which backend a robot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    /// The rapier simulation ([`super::sim::SimRobot`]).
    Sim,
    /// The fast deterministic stand-in for tests ([`super::dummy::DummyRobot`]).
    Dummy,
    /// A physical robot behind the network.
    Remote,
}

/// Errors a robot backend reports; bad plans are the caller's, the rest the backend's.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The plan cannot be executed as given.
    #[error("invalid plan: {0}")]
    InvalidPlan(String),
    /// Pose estimation found no object.
    #[error("observation failed: {0}")]
    Observation(String),
    /// The backend itself failed (model, simulator, connection).
    #[error("robot backend: {0}")]
    Backend(String),
    /// The safety check refused the motion before anything moved.
    #[error("motion refused: {0}")]
    Refused(super::safety::SafetyViolation),
    /// The trial was interrupted: the driver went silent or away, reported an error, sent
    /// something the protocol does not allow, or the arm was stopped.
    #[error("trial interrupted: {0}")]
    Fault(String),
}

// Not `#[from]`: that would make the violation the error's source too, and every report of the
// chain (`{:#}`) would repeat it.
impl From<super::safety::SafetyViolation> for RobotError {
    fn from(v: super::safety::SafetyViolation) -> Self {
        RobotError::Refused(v)
    }
}

/// A robot that grasps: simulated, dummy or real. Methods take `&self` so one robot can be
/// shared as `Arc<dyn Robot>`; backends serialise their own state.
pub trait Robot: Send + Sync {
    /// Which backend this is.
    fn kind(&self) -> RobotKind;

    /// The hand pose at rest, world frame: where every planned grasp starts.
    fn world_from_hand_rest(&self) -> Isometry3<f64>;

    /// Looks at the scene: estimated object pose and ECVDs.
    fn observe(&self) -> Result<SceneObservation, RobotError>;

    /// Runs one trial: reach along the plan, close, lift, hold, then the reverse check.
    fn execute(&self, attempt: &GraspAttempt) -> Result<TrialOutcome, RobotError>;

    /// Puts the scene back for a new trial; `seed` draws the object placement (and, in
    /// simulation, the sensor noise).
    fn reset(&self, seed: u64) -> Result<(), RobotError>;

    /// The robot's kinematic model, when the backend has one: telemetry draws its links from it
    /// without knowing the backend. (The ground truth of a trial — link and object poses over
    /// time — is in its [`TrialOutcome`]'s samples.)
    fn robot_model(&self) -> Option<&super::model::RobotModel> {
        None
    }
}
