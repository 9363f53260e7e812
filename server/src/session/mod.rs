//! Sessions: a learner, a controller and a robot working through trials. For now the pieces
//! every trial needs — turning a grasp in the object frame into the plans a robot executes — and
//! the commands that run single simulated trials.

mod attempt;
pub mod command;
pub mod demonstrated_grasps;
pub mod landscape;
pub mod landscape_figures;
pub mod task_command;
pub mod trial_batch;

pub use attempt::{AttemptError, PlannedGrasp, load_scene_skill, plan_attempt};
