//! The typed events a session broadcasts while it works: small frames for live views (no
//! trajectories), delivered to every subscriber that keeps up.

use serde::Serialize;

use super::trial_record::TrialRecord;

/// Events buffered per subscriber; one that falls further behind is dropped by its reader.
pub const EVENT_BUFFER: usize = 256;

/// Something that happened in a session.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum SessionEvent {
    /// A trial began.
    TrialStarted {
        /// The session.
        session: String,
        /// The trial's number.
        n: u32,
        /// The run it belongs to.
        run: Option<String>,
    },
    /// A trial was committed.
    TrialFinished {
        /// The session.
        session: String,
        /// The committed trial.
        trial: Box<TrialRecord>,
    },
    /// A trial was committed without a reward: the robot measured none, and the trial awaits
    /// the operator's (`POST /api/sessions/{id}/trials/{n}/reward`); the learner is told then,
    /// and `trial_finished` follows.
    TrialAwaitingReward {
        /// The session.
        session: String,
        /// The committed trial: what the robot measured, `awaiting_reward` set.
        trial: Box<TrialRecord>,
    },
    /// A trial could not run (observation or planning failed); nothing was committed.
    TrialFailed {
        /// The session.
        session: String,
        /// The trial number it would have had.
        n: u32,
        /// Why.
        error: String,
    },
    /// The learner was told a trial's reward.
    LearnerUpdated {
        /// The session.
        session: String,
        /// The hosted learner.
        learner: String,
        /// Its observations now (prior and told).
        observations: usize,
        /// The best posterior mean among them.
        best_mean: Option<f64>,
    },
    /// A background run advanced or ended.
    RunProgress {
        /// The session.
        session: String,
        /// The run.
        run: String,
        /// Trials committed so far.
        completed: u32,
        /// Trials asked for.
        requested: u32,
        /// `running`, `finished`, `stopped` or `failed`.
        state: String,
        /// The trial a running run waits for the operator's reward of, while it does.
        awaiting_reward: Option<u32>,
    },
    /// The session became busy or idle.
    SessionState {
        /// The session.
        session: String,
        /// `running` (a background run is active) or `idle`.
        state: String,
    },
}
