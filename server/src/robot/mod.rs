//! Robots behind one trait ([`Robot`]): the rapier simulation ([`sim`]), a fast deterministic
//! [`dummy`] for tests, and later a real robot; plus the robot model, arm kinematics and inverse
//! kinematics they share, the trial record and the reward.

pub mod dummy;
pub mod ik;
pub mod interface;
pub mod kinematics;
pub mod model;
pub mod reward;
pub mod sim;
pub mod trial;

pub use dummy::DummyRobot;
pub use interface::{GraspAttempt, Robot, RobotError, RobotKind, SceneObservation};
pub use model::RobotModel;
pub use reward::{LiftMeasurement, RewardParams, reward};
pub use sim::{SimParams, SimRobot};
pub use trial::{Phase, TrialOutcome};
