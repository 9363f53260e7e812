//! Telemetry: trials, plans and ECVD clouds as Rerun recordings (.rrd files or a live viewer):
//! one trial at a time, or a whole grasp session in one recording.

mod session_recording;
mod trial_recording;

pub use session_recording::{LearnerFrame, SessionRecording, SessionTrialFrame};
pub use trial_recording::{TrialRecording, write_trial};
