//! Poses as scene files write them: a position and roll-pitch-yaw angles (URDF convention).

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// `parent_from_child` for a child frame at `position` (metres) turned by `rpy` (radians):
/// R = Rz(yaw) · Ry(pitch) · Rx(roll), as in URDF.
pub fn isometry_from_rpy(position: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn rpy_follows_the_urdf_convention() {
        // Yaw of 90° turns x into y; roll of 90° turns y into z.
        let yaw = isometry_from_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        assert!((yaw * Vector3::x() - Vector3::y()).norm() < 1e-12);
        let roll = isometry_from_rpy([1.0, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
        assert!((roll * Vector3::y() - Vector3::z()).norm() < 1e-12);
        assert!((roll.translation.vector - Vector3::x()).norm() < 1e-12);
    }
}
