//! What a session keeps of each trial: the summary the trial list shows (grasp, the learner's
//! view at selection, reward and its figures, contacts, reverse check, timings) and, apart from
//! it, the planned and executed trajectories.

use serde::{Deserialize, Serialize};

use crate::motion::Plan;
use crate::robot::TrialOutcome;

/// The learner's view of the grasp when it chose it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Expected reward μ(x).
    pub mean: f64,
    /// Latent standard deviation σ(x) of the expected reward.
    pub std: f64,
    /// Merit M(x) = μ(x) + σ(x).
    pub merit: f64,
    /// μ / M.
    pub exploitation: f64,
    /// The paper's convergence criterion held at selection.
    pub converged: bool,
    /// Distinct local maxima of the merit found.
    pub maxima: usize,
}

/// Wall-clock time of each step of a trial, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// The learner's mode search.
    pub ask: f64,
    /// Observing the scene (rendering, edge extraction, pose estimation).
    pub observe: f64,
    /// Planning the reactive and the unreactive approach.
    pub plan: f64,
    /// The robot's execution (simulation and reverse check).
    pub execute: f64,
    /// Telling the learner and committing the trial.
    pub commit: f64,
    /// The whole trial.
    pub total: f64,
    /// Simulated (or, on a real robot, elapsed) trial time.
    pub trial_time: f64,
}

/// One committed trial of a session, without trajectories.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// The trial's number in the session, from 1.
    pub n: u32,
    /// The run it belonged to (none for a single trial).
    pub run: Option<String>,
    /// Seed of the object placement and the sensor noise.
    pub seed: u64,
    /// The grasp `[x, y, z, rx, ry, rz]` in the object frame (m, rad).
    pub grasp: [f64; 6],
    /// The learner's view when it chose the grasp (for an uploaded grasp: μ and σ there).
    pub selection: Selection,
    /// Whether the grasp was uploaded to be measured rather than chosen by the learner.
    #[serde(default)]
    pub uploaded: bool,
    /// The reward in [0, 1].
    pub reward: f64,
    /// Whether the object rose and was held at the end of the hold.
    pub lifted: bool,
    /// How far the object rose, m.
    pub object_rise: f64,
    /// Whether the object was in the hand at the end.
    pub held_at_end: bool,
    /// Whether the object was dropped during the lift or hold.
    pub dropped: bool,
    /// Whether the reach stopped before grasping (out of the arm's reach).
    pub aborted: bool,
    /// Robot–clutter contacts during the reactive reach.
    pub clutter_contacts: usize,
    /// The clutter objects touched.
    pub clutter_objects: Vec<String>,
    /// Whether the same approach without detractors and preshaping would have hit clutter.
    pub reverse_check_hit: Option<bool>,
    /// Support of the pose estimate (sum of its matches' Tukey weights, a robust inlier count).
    pub pose_support: f64,
    /// Sequence number of the learner observation the trial told.
    pub observation_seq: i64,
    /// Wall-clock and trial time.
    pub timings: Timings,
    /// When it was committed, RFC 3339 UTC.
    pub created_at: String,
    /// Why the trial failed, when a robot fault interrupted it or the safety check refused its
    /// motion: the learner was not told, and `reward` and the measurements are 0 / false by
    /// convention. Absent in trials stored before failed trials were kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// Whether the trial waits for the operator's reward: the robot measured none (a driver's
    /// `result` with `reward: null`), so `reward` is 0 and the learner is not told until the
    /// operator enters it. Absent (false) for every other trial.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub awaiting_reward: bool,
    /// When the operator entered the reward, RFC 3339 UTC; absent when the robot measured it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_entered_at: Option<String>,
}

/// A hand path: time stamps, palm positions (world, m) and orientations (world, unit
/// quaternions `[w, x, y, z]`), and the proximal finger angles (rad), all single precision —
/// a millimetre's hundredth is far below what the simulator resolves.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HandPath {
    /// Time stamps, s.
    pub times: Vec<f32>,
    /// Palm positions, world frame, m.
    pub positions_in_world: Vec<[f32; 3]>,
    /// Palm orientations, world frame, `[w, x, y, z]`.
    pub world_from_hand_rotations: Vec<[f32; 4]>,
    /// Proximal finger angles per sample, rad.
    pub fingers: Vec<Vec<f32>>,
}

/// The trajectories of one trial, stored apart from its summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialTrajectories {
    /// The reactive plan the robot executed.
    pub planned: HandPath,
    /// The same approach without detractors or preshaping (the reverse check's).
    pub unreactive: Option<HandPath>,
    /// What the hand did: the executed samples (fingers: spread, then the proximal angles).
    pub executed: HandPath,
    /// The phase of each executed sample.
    pub executed_phases: Vec<String>,
    /// The target object's position per executed sample, world frame, m.
    pub object_in_world: Vec<[f32; 3]>,
}

/// The encoding of stored trajectories.
pub const TRAJECTORY_ENCODING: &str = "json-f32";

fn rotation(q: &nalgebra::UnitQuaternion<f64>) -> [f32; 4] {
    [q.w as f32, q.i as f32, q.j as f32, q.k as f32]
}

fn position(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

impl HandPath {
    /// A plan's hand path.
    pub fn of_plan(plan: &Plan) -> Self {
        Self {
            times: f32s(&plan.times),
            positions_in_world: plan
                .world_from_hand
                .iter()
                .map(|p| position(&p.translation.vector))
                .collect(),
            world_from_hand_rotations: plan
                .world_from_hand
                .iter()
                .map(|p| rotation(&p.rotation))
                .collect(),
            fingers: plan.finger_angles.iter().map(|f| f32s(f)).collect(),
        }
    }
}

impl TrialTrajectories {
    /// The trajectories of an executed attempt.
    pub fn new(plan: &Plan, unreactive: Option<&Plan>, outcome: &TrialOutcome) -> Self {
        let s = &outcome.samples;
        Self {
            planned: HandPath::of_plan(plan),
            unreactive: unreactive.map(HandPath::of_plan),
            executed: HandPath {
                times: s.iter().map(|x| x.time as f32).collect(),
                positions_in_world: s
                    .iter()
                    .map(|x| position(&x.world_from_hand.translation.vector))
                    .collect(),
                world_from_hand_rotations: s
                    .iter()
                    .map(|x| rotation(&x.world_from_hand.rotation))
                    .collect(),
                fingers: s.iter().map(|x| f32s(&x.fingers)).collect(),
            },
            executed_phases: s.iter().map(|x| x.phase.as_str().to_owned()).collect(),
            object_in_world: s
                .iter()
                .map(|x| position(&x.world_from_object.translation.vector))
                .collect(),
        }
    }

    /// The stored form ([`TRAJECTORY_ENCODING`]).
    pub fn encode(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("plain data serialises")
    }

    /// Reads the stored form back.
    pub fn decode(bytes: &[u8]) -> Result<Self, serde_json::Error> {
        serde_json::from_slice(bytes)
    }
}
