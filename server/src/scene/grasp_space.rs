//! The grasp parameter space of a target: six bounded numbers and what pose they mean.
//!
//! A grasp is `[x, y, z, rx, ry, rz]`: the palm centre in the object frame (metres), then a
//! rotation vector (axis · angle, radians) relative to a nominal hand orientation:
//! `object_from_hand = Translation(x, y, z) · R_nominal · exp([rx, ry, rz]×)`. The rotation vector
//! is expressed in the nominal hand frame, so `[0, 0, θ]` turns the hand by θ about its approach
//! axis (the palm normal, hand z) and small `rx`, `ry` tilt the approach. Near the nominal
//! orientation the parametrisation is smooth and free of gimbal lock, which suits the learner's
//! Gaussian kernels; bounds on `|r|` well below π keep it one-to-one.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Validated bounds (lo < hi per coordinate) and the nominal hand orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSpace {
    pub(super) lo: [f64; 6],
    pub(super) hi: [f64; 6],
    pub(super) object_from_nominal_hand: UnitQuaternion<f64>,
}

impl GraspSpace {
    /// Lower bounds of `[x, y, z, rx, ry, rz]` (metres, radians).
    pub fn lo(&self) -> [f64; 6] {
        self.lo
    }
    /// Upper bounds of `[x, y, z, rx, ry, rz]` (metres, radians).
    pub fn hi(&self) -> [f64; 6] {
        self.hi
    }
    /// Hand orientation in the object frame at zero rotation vector.
    pub fn object_from_nominal_hand(&self) -> UnitQuaternion<f64> {
        self.object_from_nominal_hand
    }
    /// Whether every coordinate lies within its bounds.
    pub fn contains(&self, params: &[f64; 6]) -> bool {
        (0..6).all(|i| (self.lo[i]..=self.hi[i]).contains(&params[i]))
    }
    /// The hand (palm) pose in the object frame for grasp parameters `params`.
    pub fn object_from_hand(&self, params: &[f64; 6]) -> Isometry3<f64> {
        let rotation = self.object_from_nominal_hand
            * UnitQuaternion::from_scaled_axis(Vector3::new(params[3], params[4], params[5]));
        Isometry3::from_parts(Translation3::new(params[0], params[1], params[2]), rotation)
    }
    /// The grasp parameters of a hand pose in the object frame (inverse of `object_from_hand`).
    pub fn params_of(&self, object_from_hand: &Isometry3<f64>) -> [f64; 6] {
        let t = object_from_hand.translation.vector;
        let r = (self.object_from_nominal_hand.inverse() * object_from_hand.rotation).scaled_axis();
        [t.x, t.y, t.z, r.x, r.y, r.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_rotation_is_the_nominal_top_grasp_and_params_invert() {
        let space = GraspSpace {
            lo: [-1.0; 6],
            hi: [1.0; 6],
            object_from_nominal_hand: UnitQuaternion::from_euler_angles(
                std::f64::consts::PI,
                0.0,
                0.0,
            ),
        };
        let hand = space.object_from_hand(&[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]);
        // The palm normal (hand z) points down the object's z: a grasp from above.
        assert!((hand.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
        let p = [0.01, -0.02, 0.1, 0.2, -0.1, 0.5];
        let back = space.params_of(&space.object_from_hand(&p));
        for i in 0..6 {
            assert!((back[i] - p[i]).abs() < 1e-9);
        }
        assert!(space.contains(&p));
        assert!(!space.contains(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
    }
}
