//! The simulated robot: its model (URDF), arm kinematics and inverse kinematics.

pub mod ik;
pub mod kinematics;
pub mod model;

pub use ik::{IkError, IkParams, IkSolution, home_posture, solve, track};
pub use kinematics::{ArmChain, ArmJoint};
pub use model::{FingerJoints, HandJoints, JointLimit, RobotModel, RobotModelError, SpreadJoint};
