//! The robot model read from a URDF file: the arm chain from the root link to the palm, and the hand joints.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Unit, Vector3};

use crate::robot::kinematics::{ArmChain, ArmJoint};
use crate::scene::isometry_from_rpy;

/// The link whose frame is the hand frame: the palm centre, z along the palm normal
/// (`grasplab::motion::hand`'s hand frame).
pub const HAND_LINK: &str = "palm";

/// Number of fingers of the Barrett hand.
pub const FINGER_COUNT: usize = 3;

/// Limits of one joint, as the URDF `<limit>` element gives them.
///
/// The PA-10's J5 and J7 span ±255°, wider than a full turn: physics engines treat such joints as
/// unlimited, so the limits are enforced here (by [`JointLimit::clamp`] and the inverse
/// kinematics), not in the physics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// Lowest position (rad); `lower < upper`.
    pub lower: f64,
    /// Highest position (rad).
    pub upper: f64,
    /// Largest speed (rad/s).
    pub velocity: f64,
    /// Largest torque (N m).
    pub effort: f64,
}

impl JointLimit {
    /// `q` (rad) moved into `[lower, upper]`.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }

    /// Whether `q` (rad) lies in `[lower, upper]`.
    pub fn contains(&self, q: f64) -> bool {
        (self.lower..=self.upper).contains(&q)
    }
}

/// The proximal and distal joints of one finger. Both are driven by one motor: the distal joint
/// reads `distal_per_proximal × proximal`.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerJoints {
    /// Name of the proximal (flexion) joint, e.g. `f1_proximal`.
    pub proximal: String,
    /// Limits of the proximal joint (0–140° for the BH8-280).
    pub proximal_limit: JointLimit,
    /// Name of the distal joint, e.g. `f1_distal`; a URDF mimic of the proximal joint.
    pub distal: String,
    /// Limits of the distal joint.
    pub distal_limit: JointLimit,
    /// Distal angle per proximal angle (the `<mimic multiplier>`, 1/3 for the BH8-280).
    pub distal_per_proximal: f64,
}

/// One spread joint, turning a finger's knuckle about the palm normal.
#[derive(Debug, Clone, PartialEq)]
pub struct SpreadJoint {
    /// Joint name, e.g. `f1_spread`.
    pub name: String,
    /// Finger index (0-based) the joint carries.
    pub finger: usize,
    /// Limits (0–180° for the BH8-280).
    pub limit: JointLimit,
    /// The joint this one mimics and its multiplier, or `None` for the driven spread joint.
    pub mimic_of: Option<(String, f64)>,
}

/// The hand's joints: three fingers with a proximal and a (coupled) distal joint each, and the
/// spread joints (the BH8-280 has `f1_spread` driven and `f2_spread` mimicking it; finger 3 has
/// none).
#[derive(Debug, Clone, PartialEq)]
pub struct HandJoints {
    fingers: [FingerJoints; FINGER_COUNT],
    spread: Vec<SpreadJoint>,
}

impl HandJoints {
    /// The fingers' joints, finger 0 (`f1_*`) first.
    pub fn fingers(&self) -> &[FingerJoints; FINGER_COUNT] {
        &self.fingers
    }

    /// The spread joints, in finger order.
    pub fn spread(&self) -> &[SpreadJoint] {
        &self.spread
    }
}

/// Why a URDF file does not give a usable robot model.
#[derive(Debug, thiserror::Error)]
pub enum RobotModelError {
    /// The file could not be read or parsed as URDF.
    #[error("cannot read robot model {path}: {message}")]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// No chain of joints leads from a root link to the hand link.
    #[error("no chain of joints from the root link to link `{link}`")]
    NoChainTo {
        /// The hand link.
        link: String,
    },
    /// A joint on the arm chain is neither revolute nor fixed.
    #[error("joint `{joint}` on the arm chain is {joint_type}, not revolute or fixed")]
    NotRevolute {
        /// The joint.
        joint: String,
        /// Its URDF type.
        joint_type: String,
    },
    /// A movable joint has no usable `<limit>` (urdf-rs reads a missing one as all zeros).
    #[error("joint `{joint}` has no limits (lower {lower}, upper {upper}, velocity {velocity})")]
    MissingLimits {
        /// The joint.
        joint: String,
        /// Lower limit read (rad).
        lower: f64,
        /// Upper limit read (rad).
        upper: f64,
        /// Velocity limit read (rad/s).
        velocity: f64,
    },
    /// A joint axis has zero length.
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A hand joint the model needs is absent.
    #[error("hand joint `{joint}` is missing")]
    MissingHandJoint {
        /// The joint.
        joint: String,
    },
    /// A distal joint does not mimic its finger's proximal joint.
    #[error("distal joint `{joint}` must mimic `{proximal}`")]
    DistalNotCoupled {
        /// The distal joint.
        joint: String,
        /// The proximal joint it should mimic.
        proximal: String,
    },
}

/// A robot read from URDF: the arm chain to the palm (the hand frame) and the hand joints.
#[derive(Debug, Clone)]
pub struct RobotModel {
    urdf: urdf_rs::Robot,
    arm: ArmChain,
    hand: HandJoints,
    movable_joint_count: usize,
}

impl RobotModel {
    /// The robot of `scene`: the URDF its `robot.urdf` names, resolved against the scene's
    /// directory. Every backend reads its model this way.
    pub fn of_scene(scene: &crate::scene::Scene) -> Result<RobotModel, crate::robot::RobotError> {
        use crate::robot::RobotError;
        let path = scene.resolve(scene.robot_urdf()).ok_or_else(|| {
            RobotError::Backend(format!(
                "robot model {} not found",
                scene.robot_urdf().as_str()
            ))
        })?;
        RobotModel::from_file(&path).map_err(|e| RobotError::Backend(e.to_string()))
    }

    /// Reads and checks the URDF file at `path`.
    pub fn from_file(path: &Path) -> Result<RobotModel, RobotModelError> {
        let robot = urdf_rs::read_file(path).map_err(|e| RobotModelError::Unreadable {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        RobotModel::from_urdf(robot)
    }

    /// Checks a parsed URDF robot and extracts the arm chain and the hand joints.
    pub fn from_urdf(robot: urdf_rs::Robot) -> Result<RobotModel, RobotModelError> {
        let arm = arm_chain(&robot)?;
        let hand = hand_joints(&robot)?;
        let movable_joint_count = robot
            .joints
            .iter()
            .filter(|j| j.joint_type != urdf_rs::JointType::Fixed)
            .count();
        Ok(RobotModel {
            urdf: robot,
            arm,
            hand,
            movable_joint_count,
        })
    }

    /// The arm: revolute joints from the root link to the palm, base frame = the URDF root link.
    pub fn arm(&self) -> &ArmChain {
        &self.arm
    }

    /// The hand's joints.
    pub fn hand(&self) -> &HandJoints {
        &self.hand
    }

    /// The parsed URDF (for the physics backend).
    pub fn urdf(&self) -> &urdf_rs::Robot {
        &self.urdf
    }

    /// Number of non-fixed joints in the whole robot (arm and hand, mimics included).
    pub fn movable_joint_count(&self) -> usize {
        self.movable_joint_count
    }
}

fn origin(joint: &urdf_rs::Joint) -> Isometry3<f64> {
    isometry_from_rpy(*joint.origin.xyz, *joint.origin.rpy)
}

fn checked_limit(joint: &urdf_rs::Joint) -> Result<JointLimit, RobotModelError> {
    let l = &joint.limit;
    // NaN limits are unusable too, hence the positive form of the test.
    let usable = l.lower < l.upper && l.velocity > 0.0;
    if !usable {
        return Err(RobotModelError::MissingLimits {
            joint: joint.name.clone(),
            lower: l.lower,
            upper: l.upper,
            velocity: l.velocity,
        });
    }
    Ok(JointLimit {
        lower: l.lower,
        upper: l.upper,
        velocity: l.velocity,
        effort: l.effort,
    })
}

/// The joints from the root link down to [`HAND_LINK`], root first.
fn joints_to_hand(robot: &urdf_rs::Robot) -> Result<Vec<&urdf_rs::Joint>, RobotModelError> {
    let no_chain = || RobotModelError::NoChainTo {
        link: HAND_LINK.to_owned(),
    };
    if !robot.links.iter().any(|l| l.name == HAND_LINK) {
        return Err(no_chain());
    }
    let by_child: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let mut chain = Vec::new();
    let mut link = HAND_LINK;
    while let Some(joint) = by_child.get(link) {
        // A tree has at most one joint per link; more steps than joints means a cycle.
        if chain.len() > robot.joints.len() {
            return Err(no_chain());
        }
        chain.push(*joint);
        link = joint.parent.link.as_str();
    }
    if chain.is_empty() {
        return Err(no_chain());
    }
    chain.reverse();
    Ok(chain)
}

fn arm_chain(robot: &urdf_rs::Robot) -> Result<ArmChain, RobotModelError> {
    let mut joints = Vec::new();
    // Fixed joints since the last movable joint, folded into the next transform.
    let mut pending = Isometry3::identity();
    for joint in joints_to_hand(robot)? {
        match joint.joint_type {
            urdf_rs::JointType::Fixed => pending *= origin(joint),
            urdf_rs::JointType::Revolute => {
                let axis =
                    Unit::try_new(Vector3::from(*joint.axis.xyz), 1e-9).ok_or_else(|| {
                        RobotModelError::ZeroAxis {
                            joint: joint.name.clone(),
                        }
                    })?;
                joints.push(ArmJoint::new(
                    joint.name.clone(),
                    pending * origin(joint),
                    axis,
                    checked_limit(joint)?,
                ));
                pending = Isometry3::identity();
            }
            ref other => {
                return Err(RobotModelError::NotRevolute {
                    joint: joint.name.clone(),
                    joint_type: format!("{other:?}").to_lowercase(),
                });
            }
        }
    }
    Ok(ArmChain::new(joints, pending))
}

fn hand_joints(robot: &urdf_rs::Robot) -> Result<HandJoints, RobotModelError> {
    let find = |name: &str| robot.joints.iter().find(|j| j.name == name);
    let require = |name: &str| {
        find(name).ok_or_else(|| RobotModelError::MissingHandJoint {
            joint: name.to_owned(),
        })
    };
    let mut fingers = Vec::with_capacity(FINGER_COUNT);
    let mut spread = Vec::new();
    for finger in 0..FINGER_COUNT {
        let proximal = require(&format!("f{}_proximal", finger + 1))?;
        let distal = require(&format!("f{}_distal", finger + 1))?;
        let coupling = distal
            .mimic
            .as_ref()
            .filter(|m| m.joint == proximal.name)
            .ok_or_else(|| RobotModelError::DistalNotCoupled {
                joint: distal.name.clone(),
                proximal: proximal.name.clone(),
            })?;
        fingers.push(FingerJoints {
            proximal: proximal.name.clone(),
            proximal_limit: checked_limit(proximal)?,
            distal: distal.name.clone(),
            distal_limit: checked_limit(distal)?,
            distal_per_proximal: coupling.multiplier.unwrap_or(1.0),
        });
        if let Some(joint) = find(&format!("f{}_spread", finger + 1)) {
            spread.push(SpreadJoint {
                name: joint.name.clone(),
                finger,
                limit: checked_limit(joint)?,
                mimic_of: joint
                    .mimic
                    .as_ref()
                    .map(|m| (m.joint.clone(), m.multiplier.unwrap_or(1.0))),
            });
        }
    }
    let fingers: [FingerJoints; FINGER_COUNT] = fingers
        .try_into()
        .unwrap_or_else(|_| unreachable!("one entry per finger"));
    Ok(HandJoints { fingers, spread })
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const SHIPPED_URDF: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/robots/pa10-barrett.urdf"
    );

    fn shipped() -> RobotModel {
        RobotModel::from_file(Path::new(SHIPPED_URDF)).expect("shipped URDF loads")
    }

    #[test]
    fn shipped_urdf_has_fifteen_movable_joints_and_a_seven_joint_arm() {
        let model = shipped();
        assert_eq!(model.movable_joint_count(), 15);
        assert_eq!(
            model.arm().joint_names(),
            ["j1", "j2", "j3", "j4", "j5", "j6", "j7"]
        );
        assert_eq!(model.urdf().name, "pa10-barrett");
    }

    #[test]
    fn arm_limits_are_the_published_pa10_limits() {
        let model = shipped();
        let degrees = [177.0, 94.0, 174.0, 137.0, 255.0, 165.0, 255.0];
        for (limit, deg) in model.arm().limits().iter().zip(degrees) {
            let rad = f64::to_radians(deg);
            assert!((limit.upper - rad).abs() < 1e-4, "{limit:?} vs ±{deg}°");
            assert!((limit.lower + rad).abs() < 1e-4, "{limit:?} vs ±{deg}°");
        }
    }

    #[test]
    fn fingers_flex_to_140_degrees_with_distal_coupled_by_a_third() {
        let model = shipped();
        let hand = model.hand();
        for (i, finger) in hand.fingers().iter().enumerate() {
            assert_eq!(finger.proximal, format!("f{}_proximal", i + 1));
            assert_eq!(finger.distal, format!("f{}_distal", i + 1));
            assert_eq!(finger.proximal_limit.lower, 0.0);
            assert!((finger.proximal_limit.upper - 140f64.to_radians()).abs() < 1e-4);
            assert!((finger.distal_per_proximal - 1.0 / 3.0).abs() < 1e-12);
        }
        let spread = hand.spread();
        assert_eq!(spread.len(), 2);
        assert_eq!(spread[0].name, "f1_spread");
        assert_eq!(spread[0].mimic_of, None);
        assert_eq!(spread[1].finger, 1);
        assert_eq!(spread[1].mimic_of, Some(("f1_spread".to_owned(), 1.0)));
        assert!((spread[0].limit.upper - std::f64::consts::PI).abs() < 1e-4);
    }

    #[test]
    fn clamp_keeps_positions_inside_the_limits() {
        let limit = JointLimit {
            lower: -1.0,
            upper: 2.0,
            velocity: 1.0,
            effort: 1.0,
        };
        assert_eq!(limit.clamp(-3.0), -1.0);
        assert_eq!(limit.clamp(0.5), 0.5);
        assert_eq!(limit.clamp(7.0), 2.0);
        assert!(limit.contains(2.0) && !limit.contains(2.1));
    }

    fn shipped_text() -> String {
        std::fs::read_to_string(SHIPPED_URDF).expect("shipped URDF readable")
    }

    fn from_text(text: &str) -> Result<RobotModel, RobotModelError> {
        RobotModel::from_urdf(urdf_rs::read_from_string(text).expect("still valid URDF"))
    }

    #[test]
    fn a_prismatic_joint_on_the_chain_is_named_in_the_error() {
        let text = shipped_text().replacen(
            r#"<joint name="j3" type="revolute">"#,
            r#"<joint name="j3" type="prismatic">"#,
            1,
        );
        match from_text(&text) {
            Err(RobotModelError::NotRevolute { joint, joint_type }) => {
                assert_eq!(joint, "j3");
                assert_eq!(joint_type, "prismatic");
            }
            other => panic!("expected NotRevolute, got {other:?}"),
        }
    }

    #[test]
    fn missing_limits_are_named_in_the_error() {
        let text = shipped_text().replacen(
            r#"<limit lower="-2.3911" upper="2.3911" effort="100" velocity="2.0"/>"#,
            "",
            1,
        );
        match from_text(&text) {
            Err(RobotModelError::MissingLimits { joint, .. }) => assert_eq!(joint, "j4"),
            other => panic!("expected MissingLimits, got {other:?}"),
        }
    }

    #[test]
    fn a_robot_without_a_palm_has_no_chain() {
        let text = shipped_text()
            .replace(r#"link="palm""#, r#"link="hand""#)
            .replace(r#"<link name="palm">"#, r#"<link name="hand">"#);
        match from_text(&text) {
            Err(RobotModelError::NoChainTo { link }) => assert_eq!(link, "palm"),
            other => panic!("expected NoChainTo, got {other:?}"),
        }
    }

    #[test]
    fn an_unreadable_file_names_the_path() {
        let path = Path::new("/nonexistent/robot.urdf");
        match RobotModel::from_file(path) {
            Err(RobotModelError::Unreadable { path: p, .. }) => assert_eq!(p, path),
            other => panic!("expected Unreadable, got {other:?}"),
        }
    }
}
