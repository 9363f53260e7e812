//! The lab: the learners and demonstrations the server hosts. A grasp session's learner is one
//! of these learners, told through the same commit-first path as a REST tell.
//!
//! Each change is committed to the store before it touches the in-memory state, so an answer
//! the caller receives always describes durable data.

mod demonstrations;
pub(crate) mod id;
mod learners;

pub use demonstrations::{
    DemonstrationId, DemonstrationLabError, DemonstrationView, Demonstrations,
};
pub use learners::{CreateLearner, LabError, LearnerId, LearnerView, Learners};
