//! Forward kinematics and the geometric Jacobian of a serial chain of revolute joints.

use nalgebra::{Isometry3, Matrix6xX, Point3, Unit, UnitQuaternion, Vector3};

use crate::robot::model::JointLimit;

/// One revolute joint of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmJoint {
    name: String,
    parent_from_joint: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    limit: JointLimit,
}

impl ArmJoint {
    /// A joint whose frame sits at `parent_from_joint` in the previous joint's frame (the base frame
    /// for the first joint) when its position is 0, turning about `axis` (in its own frame).
    pub fn new(
        name: String,
        parent_from_joint: Isometry3<f64>,
        axis: Unit<Vector3<f64>>,
        limit: JointLimit,
    ) -> ArmJoint {
        ArmJoint {
            name,
            parent_from_joint,
            axis,
            limit,
        }
    }

    /// The URDF joint name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The joint frame in the previous joint's frame at position 0 (fixed joints folded in).
    pub fn parent_from_joint(&self) -> &Isometry3<f64> {
        &self.parent_from_joint
    }

    /// Rotation axis in the joint frame.
    pub fn axis(&self) -> &Unit<Vector3<f64>> {
        &self.axis
    }

    /// Position, speed and torque limits.
    pub fn limit(&self) -> &JointLimit {
        &self.limit
    }

    /// `parent_from_joint` at position `q` (rad).
    fn parent_from_moved_joint(&self, q: f64) -> Isometry3<f64> {
        self.parent_from_joint * UnitQuaternion::from_axis_angle(&self.axis, q)
    }
}

/// A serial chain of revolute joints from the base frame (the URDF root link) to the hand frame
/// (the palm).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmChain {
    joints: Vec<ArmJoint>,
    last_from_hand: Isometry3<f64>,
}

impl ArmChain {
    /// A chain of `joints`, base first, with the hand frame fixed at `last_from_hand` in the last joint's frame.
    pub fn new(joints: Vec<ArmJoint>, last_from_hand: Isometry3<f64>) -> ArmChain {
        ArmChain {
            joints,
            last_from_hand,
        }
    }

    /// Number of joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The joints, base first.
    pub fn joints(&self) -> &[ArmJoint] {
        &self.joints
    }

    /// Joint names, base first.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(ArmJoint::name).collect()
    }

    /// Joint limits, base first.
    pub fn limits(&self) -> Vec<JointLimit> {
        self.joints.iter().map(|j| j.limit).collect()
    }

    /// The hand (palm) frame in the last joint's frame (the fixed palm mount).
    pub fn last_from_hand(&self) -> &Isometry3<f64> {
        &self.last_from_hand
    }

    /// `q` (rad) with every joint clamped into its limits.
    pub fn clamp(&self, q: &[f64]) -> Vec<f64> {
        self.joints
            .iter()
            .zip(q)
            .map(|(j, &q)| j.limit.clamp(q))
            .collect()
    }

    /// Whether every joint of `q` (rad) lies within its limits.
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof() && self.joints.iter().zip(q).all(|(j, &q)| j.limit.contains(q))
    }

    /// The hand (palm) frame in the base frame at joint positions `q` (rad).
    ///
    /// Panics if `q.len() != self.dof()` (a bug in the caller).
    pub fn base_from_hand(&self, q: &[f64]) -> Isometry3<f64> {
        self.assert_len(q);
        let base_from_last = self
            .joints
            .iter()
            .zip(q)
            .fold(Isometry3::identity(), |acc, (j, &q)| {
                acc * j.parent_from_moved_joint(q)
            });
        base_from_last * self.last_from_hand
    }

    /// Every joint's (= its child link's) frame in the base frame at `q` (rad), base first; for
    /// drawing. The hand frame is [`ArmChain::base_from_hand`].
    pub fn base_from_joint_frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        self.assert_len(q);
        let mut base_from_joint = Isometry3::identity();
        self.joints
            .iter()
            .zip(q)
            .map(|(j, &q)| {
                base_from_joint *= j.parent_from_moved_joint(q);
                base_from_joint
            })
            .collect()
    }

    /// The geometric Jacobian at the hand origin in the base frame: column i maps joint i's speed
    /// (rad/s) to the hand's linear velocity (m/s, rows 0..3) and angular velocity (rad/s,
    /// rows 3..6), both in base coordinates.
    pub fn jacobian(&self, q: &[f64]) -> Matrix6xX<f64> {
        let frames = self.base_from_joint_frames(q);
        let hand_in_base = match frames.last() {
            Some(last) => (last * self.last_from_hand).translation.vector,
            None => self.last_from_hand.translation.vector,
        };
        let mut jacobian = Matrix6xX::zeros(self.dof());
        for (i, (frame, joint)) in frames.iter().zip(&self.joints).enumerate() {
            let axis_in_base = frame.rotation * joint.axis.into_inner();
            let joint_in_base = frame.transform_point(&Point3::origin()).coords;
            let linear = axis_in_base.cross(&(hand_in_base - joint_in_base));
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jacobian
                .fixed_view_mut::<3, 1>(3, i)
                .copy_from(&axis_in_base);
        }
        jacobian
    }

    fn assert_len(&self, q: &[f64]) {
        assert_eq!(
            q.len(),
            self.dof(),
            "joint vector of length {} for a {}-joint chain",
            q.len(),
            self.dof()
        );
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::robot::model::RobotModel;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::path::Path;

    /// The shipped PA-10 + Barrett arm chain.
    pub(crate) fn pa10() -> ArmChain {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenes/robots/pa10-barrett.urdf"
        );
        RobotModel::from_file(Path::new(path))
            .expect("shipped URDF loads")
            .arm()
            .clone()
    }

    /// Joint positions drawn uniformly within `fraction` of each joint's limits.
    pub(crate) fn random_q(chain: &ArmChain, rng: &mut ChaCha8Rng, fraction: f64) -> Vec<f64> {
        chain
            .limits()
            .iter()
            .map(|l| {
                let mid = 0.5 * (l.lower + l.upper);
                let half = 0.5 * (l.upper - l.lower) * fraction;
                rng.random_range(mid - half..=mid + half)
            })
            .collect()
    }

    #[test]
    fn zero_pose_puts_the_palm_straight_above_the_base_at_the_summed_height() {
        let chain = pa10();
        let base_from_hand = chain.base_from_hand(&[0.0; 7]);
        let height = 0.2 + 0.115 + 0.28 + 0.17 + 0.25 + 0.25 + 0.08 + 0.115;
        let expected = Vector3::new(-0.0025, 0.0, height);
        assert!(
            (base_from_hand.translation.vector - expected).norm() < 1e-9,
            "{}",
            base_from_hand.translation.vector
        );
        assert!(base_from_hand.rotation.angle() < 1e-9);
    }

    #[test]
    fn joint_frames_end_at_the_last_joint_before_the_palm_mount() {
        let chain = pa10();
        let q = [0.3, -0.4, 0.5, 1.0, -0.7, 0.9, 0.2];
        let frames = chain.base_from_joint_frames(&q);
        assert_eq!(frames.len(), 7);
        let hand = frames[6] * chain.last_from_hand();
        assert!((hand.to_homogeneous() - chain.base_from_hand(&q).to_homogeneous()).norm() < 1e-12);
        // The first joint sits 0.2 m above the base whatever q is.
        assert!((frames[0].translation.vector - Vector3::new(0.0, 0.0, 0.2)).norm() < 1e-12);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(3), ..ProptestConfig::default() })]

        #[test]
        fn jacobian_matches_central_finite_differences(seed in any::<u64>()) {
            let chain = pa10();
            let q = random_q(&chain, &mut ChaCha8Rng::seed_from_u64(seed), 1.0);
            let jacobian = chain.jacobian(&q);
            let h = 1e-6;
            for i in 0..chain.dof() {
                let mut plus = q.clone();
                let mut minus = q.clone();
                plus[i] += h;
                minus[i] -= h;
                let (tp, tm) = (chain.base_from_hand(&plus), chain.base_from_hand(&minus));
                let linear = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                // Angular velocity from the rotation between the two poses, in base coordinates.
                let angular = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
                let column = jacobian.column(i);
                prop_assert!((column.fixed_rows::<3>(0) - linear).norm() < 1e-6, "linear column {i}");
                prop_assert!((column.fixed_rows::<3>(3) - angular).norm() < 1e-6, "angular column {i}");
            }
        }
    }
}
