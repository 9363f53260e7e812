//! Robots behind one trait ([`Robot`]): the rapier simulation ([`sim`]), a real robot behind
//! the driver protocol ([`remote`]) and a fast deterministic [`dummy`] for tests; plus the robot
//! model, arm kinematics and inverse kinematics they share, the reach as joint set-points and
//! the safety check every motion passes, the trial record and the reward.

pub mod dummy;
pub mod ik;
pub mod interface;
pub mod kinematics;
pub mod model;
pub mod reach;
pub mod remote;
pub mod reward;
pub mod safety;
pub mod scene_estimate;
pub mod sim;
pub mod timing;
pub mod trial;

pub use dummy::DummyRobot;
pub use interface::{GraspAttempt, Robot, RobotError, RobotKind, SceneObservation};
pub use model::RobotModel;
pub use remote::RemoteRobot;
pub use reward::{LiftMeasurement, RewardParams, reward};
pub use safety::{SafetyLimits, SafetyParams, SafetyViolation};
pub use sim::{SimParams, SimRobot};
pub use trial::{Phase, TrialOutcome};
