//! Sessions: the layer between `http` (and the CLI) and the parts. A grasp session is a scene,
//! a robot of its own, a hosted learner and the scene's skill working through the hybrid loop
//! trial by trial ([`GraspSession`]), every trial committed before it is reported; [`Sessions`]
//! hosts them. Below them: turning a grasp in the object frame into the plans a robot executes
//! ([`plan_attempt`]), one observe → plan → execute pass on any robot ([`observe_plan_execute`]),
//! the task batches of `bench landscape` and `demonstrations grasps`, and `bench grasp`'s
//! sessions side by side ([`grasp_benchmark`]).

mod attempt;
pub mod demonstrated_grasps;
mod error;
mod events;
pub mod grasp_benchmark;
mod grasp_session;
pub mod landscape;
pub mod landscape_figures;
mod prior;
pub mod reach_survey;
mod robot_factory;
mod sessions;
mod single_trial;
mod spec;
pub mod task_command;
pub mod trial_batch;
mod trial_record;

pub use attempt::{AttemptError, PlannedGrasp, load_scene_skill, plan_attempt};
pub use error::SessionError;
pub use events::{EVENT_BUFFER, SessionEvent};
pub use grasp_session::{GraspSession, GraspUpload, RunState, RunView, SessionView, UploadedGrasp};
pub use prior::{PriorError, prior_observations, scene_demonstrated_grasps};
pub use robot_factory::{ArmLimits, Backend, BackendFactory, RobotFactory};
pub use sessions::{EmergencyStop, RECORDINGS_DIR, Sessions};
pub use single_trial::{Executed, Trial, load_scene, observe_plan_execute, run_trial};
pub use spec::{LearnerOptions, RunId, SessionId, SessionSettings, SessionSpec, trial_seed};
pub use trial_record::{
    HandPath, Selection, TRAJECTORY_ENCODING, Timings, TrialRecord, TrialTrajectories,
};

#[cfg(test)]
mod tests;
