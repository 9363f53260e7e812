//! Why a session operation failed; each variant says whose fault it is.

use crate::lab::LabError;
use crate::store::StoreError;

/// A session operation's failure.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// No session, run or trial with this id or number.
    #[error("{0}")]
    NotFound(String),
    /// The request was read but a value is not acceptable; nothing changed.
    #[error("{0}")]
    Invalid(String),
    /// The session is busy (a background run is active, or a trial is running); nothing changed.
    #[error("{0}")]
    Busy(String),
    /// The request does not fit the state of what it names (a reward for a trial that has one
    /// already, or that failed); nothing changed.
    #[error("{0}")]
    Conflict(String),
    /// A trial could not run (the robot failed to observe, or the planner refused); nothing was
    /// committed.
    #[error("trial failed: {0}")]
    Trial(String),
    /// The learner refused or failed.
    #[error(transparent)]
    Lab(#[from] LabError),
    /// The store failed; nothing was acknowledged.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The session's robot or skill could not be built.
    #[error("session setup: {0}")]
    Setup(String),
}
