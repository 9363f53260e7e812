//! What one grasp trial produced: reward, lift measurements, contacts, the reverse check,
//! trajectories and timing — the record every robot backend returns.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use super::reward::LiftMeasurement;

/// The phases of a trial, in order (Section 4.2.1 of the paper, Figure 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The objects settle on the table before the robot moves.
    Settle,
    /// The hand follows the planned reach while the fingers preshape.
    Reach,
    /// The fingers close at the same rate until each stalls on contact.
    Close,
    /// The hand lifts the object.
    Lift,
    /// The hand holds the object still in the air.
    Hold,
}

impl Phase {
    /// The phase's name as written in records.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Settle => "settle",
            Phase::Reach => "reach",
            Phase::Close => "close",
            Phase::Lift => "lift",
            Phase::Hold => "hold",
        }
    }
}

/// When a phase started and ended, in trial time (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhaseSpan {
    /// The phase.
    pub phase: Phase,
    /// Start, s since the trial began.
    pub start: f64,
    /// End, s since the trial began.
    pub end: f64,
    /// Wall-clock time the backend spent simulating the phase, s.
    pub wall_time: f64,
}

impl PhaseSpan {
    /// How many times faster than real time the phase ran.
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_time > 0.0 {
            (self.end - self.start) / self.wall_time
        } else {
            f64::INFINITY
        }
    }
}

/// The hardest the hand pressed on the target during the reach, before the fingers closed: a
/// preshape that lets the fingers arrive beside the object keeps it near zero (the paper: "the
/// fingers always opened sufficiently to accept the object without colliding with it").
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReachTouch {
    /// Largest normal contact impulse of one step between a hand link and the target, divided by
    /// the step, N (0 when the hand did not touch the target).
    pub peak_force: f64,
    /// The hand link (URDF link name) that pressed hardest.
    pub robot_link: Option<String>,
    /// When it did, s.
    pub time: Option<f64>,
}

/// A touch of the robot on a clutter object during the reach, aggregated over the steps it lasted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClutterContact {
    /// The robot link (URDF link name) that touched.
    pub robot_link: String,
    /// The clutter object (scene object name) it touched.
    pub object: String,
    /// First step with a contact impulse, s.
    pub first_time: f64,
    /// Last step with a contact impulse, s.
    pub last_time: f64,
    /// Sum of the normal contact impulses over every step, N s.
    pub total_impulse: f64,
    /// Largest normal impulse of one step divided by the step, N (a peak force).
    pub peak_force: f64,
    /// Where the deepest contact point was at the first touch, world frame, m.
    pub first_point_in_world: [f64; 3],
}

/// Whether the same approach without detractor fields and preshaping would have hit clutter
/// (the paper's check: 8.3 % of reactive grasps against 85.4 % without).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReverseCheck {
    /// True if any robot link would have intersected a clutter object.
    pub would_hit: bool,
    /// The first sample along the approach (from the start) with an intersection, s.
    pub first_hit_time: Option<f64>,
    /// The clutter objects that would have been hit.
    pub objects: Vec<String>,
    /// The robot links that would have hit them.
    pub robot_links: Vec<String>,
    /// Samples checked.
    pub samples: usize,
}

/// How well the arm followed its joint targets during the reach.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    /// Largest distance between the planned and the actual palm position, m.
    pub max_position_error: f64,
    /// Root-mean-square distance between planned and actual palm positions, m.
    pub rms_position_error: f64,
    /// Largest angle between the planned and the actual palm orientation, rad.
    pub max_orientation_error: f64,
    /// Largest inverse-kinematics residual of a planned sample, m.
    pub max_ik_residual: f64,
}

/// One sample of the trial's trajectories (every [`TrialOutcome::sample_period`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSample {
    /// Trial time, s.
    pub time: f64,
    /// The phase the trial was in.
    pub phase: Phase,
    /// Arm joint angles j1..j7, rad.
    pub arm: Vec<f64>,
    /// Hand joint angles: spread, then the three proximal angles, rad.
    pub fingers: Vec<f64>,
    /// The palm (hand frame) in the world.
    #[serde(
        serialize_with = "crate::robot::trial::serialize_pose",
        deserialize_with = "crate::robot::trial::deserialize_pose"
    )]
    pub world_from_hand: Isometry3<f64>,
    /// The target object in the world.
    #[serde(
        serialize_with = "crate::robot::trial::serialize_pose",
        deserialize_with = "crate::robot::trial::deserialize_pose"
    )]
    pub world_from_object: Isometry3<f64>,
    /// Every robot link, by the order of [`TrialOutcome::link_names`], in the world (not in
    /// the JSON record).
    #[serde(skip)]
    pub world_from_links: Vec<Isometry3<f64>>,
    /// Every scene object (scene order, clutter included), in the world.
    #[serde(skip)]
    pub world_from_objects: Vec<Isometry3<f64>>,
}

/// Why a trial ended without a real attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Abort {
    /// The planned hand path leaves the arm's reach; the trial scores 0.
    Unreachable {
        /// The planned sample that could not be reached.
        sample: usize,
        /// Its inverse-kinematics position residual, m.
        position_error: f64,
    },
    /// The planned hand path can be followed only with a joint jumping between two samples
    /// (an inverse-kinematics branch change); the trial scores 0, as out of reach.
    BranchJump {
        /// The planned sample the jump leads to.
        sample: usize,
        /// The joint (chain index).
        joint: usize,
        /// The jump, rad.
        jump: f64,
        /// The largest step a sample may take, rad.
        limit: f64,
    },
}

/// Everything one trial produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialOutcome {
    /// The reward in [0, 1] ([`super::reward`]).
    pub reward: f64,
    /// What the reward was computed from.
    pub lift: LiftMeasurement,
    /// Set when the trial stopped before grasping.
    pub abort: Option<Abort>,
    /// Whether each finger stalled on contact (true) or closed to its limit (false).
    pub stalled: Vec<bool>,
    /// Robot contacts with clutter during the reach.
    pub clutter_contacts: Vec<ClutterContact>,
    /// The hand's hardest press on the target during the reach.
    pub reach_touch: ReachTouch,
    /// The reverse check, when the attempt carried the plan to check.
    pub reverse_check: Option<ReverseCheck>,
    /// Reach tracking accuracy.
    pub tracking: Tracking,
    /// When each phase ran.
    pub phases: Vec<PhaseSpan>,
    /// Names of the robot links whose poses each sample carries.
    pub link_names: Vec<String>,
    /// The period of `samples`, s.
    pub sample_period: f64,
    /// Trajectories of the arm, hand, fingers and object.
    pub samples: Vec<TrialSample>,
    /// Simulated (or, on a real robot, elapsed) trial time, s.
    pub trial_time: f64,
    /// Wall-clock time the backend took, s.
    pub wall_time: f64,
    /// Physics steps taken (0 for backends without physics).
    pub steps: usize,
    /// The backend measured no reward: a person judges the trial and enters it (a driver's
    /// `result` with `reward: null`); `reward` is 0 until then. The measurements (`lift`, …)
    /// are what the backend did measure.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub awaits_operator: bool,
}

impl TrialOutcome {
    /// How many times faster than real time the trial ran.
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_time > 0.0 {
            self.trial_time / self.wall_time
        } else {
            f64::INFINITY
        }
    }
}

/// A pose as `{"position": [x, y, z], "orientation": [w, x, y, z]}`.
pub(crate) fn serialize_pose<S: serde::Serializer>(
    pose: &Isometry3<f64>,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeStruct;
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    let mut s = serializer.serialize_struct("Pose", 2)?;
    s.serialize_field("position", &[t.x, t.y, t.z])?;
    s.serialize_field("orientation", &[q.w, q.i, q.j, q.k])?;
    s.end()
}

/// A pose written by [`serialize_pose`] (orientation renormalised).
pub(crate) fn deserialize_pose<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Isometry3<f64>, D::Error> {
    #[derive(Deserialize)]
    struct Pose {
        position: [f64; 3],
        orientation: [f64; 4],
    }
    let p = Pose::deserialize(deserializer)?;
    let [w, x, y, z] = p.orientation;
    let q = nalgebra::Quaternion::new(w, x, y, z);
    // A NaN or infinite component makes the norm NaN or infinite: refused with the rest.
    let norm = q.norm();
    if !norm.is_finite() || norm <= 1e-9 || p.position.iter().any(|v| !v.is_finite()) {
        return Err(serde::de::Error::custom(
            "a pose needs a finite position and a non-zero orientation quaternion",
        ));
    }
    Ok(Isometry3::from_parts(
        nalgebra::Translation3::new(p.position[0], p.position[1], p.position[2]),
        nalgebra::UnitQuaternion::from_quaternion(q),
    ))
}
