//! What a new session is made of, and the typed ids of sessions and runs.

use serde::{Deserialize, Serialize};

use super::error::SessionError;
use super::robot_factory::{ArmLimits, Backend};

crate::lab::id::typed_id!(
    /// A session's id: 1 to 64 characters from `[A-Za-z0-9_-]`.
    SessionId,
    SessionError,
    not_found_session
);

crate::lab::id::typed_id!(
    /// A background run's id: 1 to 64 characters from `[A-Za-z0-9_-]`.
    RunId,
    SessionError,
    not_found_run
);

fn not_found_session(id: String) -> SessionError {
    SessionError::NotFound(format!("no session with id {id:?}"))
}

fn not_found_run(id: String) -> SessionError {
    SessionError::NotFound(format!("no run with id {id:?}"))
}

/// σ_a of a session's learner unless the session sets it. Section 2.6 calls σ_a the policy's
/// learning rate and chose 0.75 for its robot; a session's learner meets the whole grasp space
/// of a scene (bounds with room around the demonstrations) and 40–55 trials. With 0.5 the
/// paddle's learners never left the exploration: they kept trying the flanks of the good handle
/// grasps, where the GP's mean rises above 1 and σ is still 0.15–0.3, and ended at 41–104 % of
/// the paddle's oracle (seeds 1–9 of `bench grasp --objects paddle`, 6 of 9 below 70 %). With
/// 0.2 a known good grasp outbids every unexplored one (merit 0.2), and the same nine runs end
/// at 88–102 %, the can's and the box's six each at 82–98 % and 85–95 % (77–97 % and 82–99 % with
/// 0.5). 0.3 and 0.25 fell in between, 0.15 stopped short; the README's "bench grasp" has the
/// table.
pub const SESSION_SIGNAL_STD: f64 = 0.2;
/// σ_s of a session's learner unless the session sets it. A grasp at the edge of a good region
/// lifts in some placements and not in others (rewards 0 or 0.8–1.0 for the same grasp), so a
/// trial's reward scatters by far more than the 0.1 of the learner's default; with 0.1 the GP
/// explained each such flip by a steep slope and predicted μ = 1.2–1.5 beside it, where the
/// search then went.
pub const SESSION_NOISE_STD: f64 = 0.2;

/// Overrides of the session learner's GP; unset fields take the defaults below.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnerOptions {
    /// σ_a (default [`SESSION_SIGNAL_STD`], 0.2).
    pub signal_std: Option<f64>,
    /// σ_s (default [`SESSION_NOISE_STD`], 0.2).
    pub noise_std: Option<f64>,
    /// Kernel widths, one per grasp parameter, in its units (default: fitted to the prior data
    /// by marginal likelihood when there is any, and refitted after every trial; else 15 % of
    /// each range).
    pub kernel_widths: Option<Vec<f64>>,
}

/// The options a session was created with, stored with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionSettings {
    /// Learner overrides.
    pub learner: LearnerOptions,
    /// Whether the scene's demonstrated grasps became the learner's prior data.
    pub use_demonstrations: bool,
    /// The uploaded demonstration (`POST /api/demonstrations`) whose skill the session reaches
    /// with; none: the scene's own motion demonstration. Absent in sessions stored before the
    /// option existed, which reach with the scene's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub demonstration: Option<String>,
    /// The driver a `remote` session's robot is behind, `ws://HOST:PORT` (none for `sim`).
    /// Absent in sessions stored before the remote backend existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// The limits a `sim` session's arm is timed to (a `remote` robot's are its driver's).
    /// Absent in sessions stored before the option existed, and when the simulator's own.
    #[serde(default, skip_serializing_if = "ArmLimits::is_simulator")]
    pub limits: ArmLimits,
}

/// A new session: a scene, a backend, a seed and the learner's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionSpec {
    /// The scene's name (shipped or uploaded).
    pub scene: String,
    /// The robot backend.
    pub backend: Backend,
    /// Seed of every trial's placement and sensor noise (trial n uses [`trial_seed`]).
    pub seed: u64,
    /// Learner overrides and whether the demonstrated grasps are prior data.
    pub settings: SessionSettings,
}

/// The placement and sensor-noise seed of trial `n` (from 1) of a session with `seed`: distinct
/// for the first ten thousand trials of every session seed.
pub fn trial_seed(seed: u64, n: u32) -> u64 {
    seed.wrapping_mul(10_000).wrapping_add(u64::from(n))
}
