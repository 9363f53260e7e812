//! Telemetry: trials, plans and ECVD clouds as Rerun recordings (.rrd files or a live viewer).

mod trial_recording;

pub use trial_recording::{TrialRecording, write_trial};
