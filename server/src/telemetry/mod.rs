//! Telemetry: trials, plans and ECVD clouds as Rerun recordings (.rrd files, a gRPC server per
//! session that viewers connect to, or a push to a running viewer): one trial at a time, or a
//! whole grasp session in one recording with its blueprint.

mod recording_sinks;
mod session_blueprint;
mod session_recording;
mod trial_recording;

pub use recording_sinks::{GrpcLease, GrpcOptions, PORT_SPAN, RecordingSinks, ViewerUrl};
pub use session_blueprint::session_blueprint;
pub use session_recording::{LearnerFrame, SessionRecording, SessionTrialFrame};
pub use trial_recording::{TrialRecording, write_trial};
