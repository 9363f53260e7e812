//! Motion: the reactive grasp controller of Sec. 3 — DMPs learned from one demonstration, the
//! task frame and amplitude rule, detractor fields from ECVDs, finger preshaping — as pure
//! library code (no IO, no async, no logging).

pub mod amplitude;
pub mod basis;
pub mod canonical;
pub mod demonstration;
pub mod detractor;
pub mod detractor_edges;
pub mod dmp;
mod error;
pub mod figures;
pub mod fit;
pub mod formats;
pub mod generator;
pub mod hand;
pub mod orientation_dmp;
pub mod planner;
pub mod preshape;
pub mod skill;
pub mod task_frame;

pub use amplitude::AmplitudeRule;
pub use demonstration::Demonstration;
pub use detractor::DetractorParams;
pub use dmp::{Dmp, DmpParams};
pub use error::MotionError;
pub use fit::{FitError, fit_error, reproduce};
pub use formats::{DemonstrationError, DemonstrationFormat};
pub use hand::{BarrettHand, HandKinematics};
pub use planner::{Plan, PlanParams, PlanRequest, plan};
pub use preshape::PreshapeParams;
pub use skill::GraspSkill;
pub use task_frame::TaskFrame;
