//! The lab: the learners (and, later, controllers and robot sessions) the server hosts.
//!
//! Each change is committed to the store before it touches the in-memory state, so an answer
//! the caller receives always describes durable data.

mod demonstrations;
mod id;
mod learners;

pub use demonstrations::{
    DemonstrationId, DemonstrationLabError, DemonstrationView, Demonstrations,
};
pub use learners::{CreateLearner, LabError, LearnerId, LearnerView, Learners};
