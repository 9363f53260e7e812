//! A camera of the scene: where the stereo edge system looks from and what it can see.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A validated camera. The camera frame has z along the optical axis, x to the image's right
/// and y down (the computer-vision convention).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub(super) name: String,
    pub(super) world_from_camera: Isometry3<f64>,
    pub(super) fov: f64,
    pub(super) aspect: f64,
    pub(super) range: [f64; 2],
}

impl Camera {
    /// Builds the camera frame from an eye point, a target and an up direction; `None` when the
    /// eye and target coincide or up is parallel to the optical axis.
    pub(super) fn look_at(
        name: String,
        eye: Point3<f64>,
        target: Point3<f64>,
        up: Vector3<f64>,
        fov: f64,
        aspect: f64,
        range: [f64; 2],
    ) -> Option<Self> {
        let z = (target - eye).try_normalize(1e-9)?;
        let x = z.cross(&up).try_normalize(1e-9)?;
        let y = z.cross(&x);
        let rotation = Rotation3::from_basis_unchecked(&[x, y, z]);
        Some(Self {
            name,
            world_from_camera: Isometry3::from_parts(
                Translation3::from(eye.coords),
                UnitQuaternion::from_rotation_matrix(&rotation),
            ),
            fov,
            aspect,
            range,
        })
    }

    /// Unique name within the scene.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Pose of the camera frame in the world.
    pub fn world_from_camera(&self) -> Isometry3<f64> {
        self.world_from_camera
    }
    /// Optical centre in the world, metres.
    pub fn position_in_world(&self) -> Point3<f64> {
        Point3::from(self.world_from_camera.translation.vector)
    }
    /// Horizontal field of view, radians.
    pub fn fov(&self) -> f64 {
        self.fov
    }
    /// Near and far limits along the optical axis, metres.
    pub fn range(&self) -> [f64; 2] {
        self.range
    }

    /// Whether a world point lies inside the view frustum (not whether it is occluded).
    pub fn sees(&self, point_in_world: &Point3<f64>) -> bool {
        let p = self
            .world_from_camera
            .inverse_transform_point(point_in_world);
        if p.z < self.range[0] || p.z > self.range[1] {
            return false;
        }
        let tan_h = (self.fov / 2.0).tan();
        let tan_v = tan_h / self.aspect;
        p.x.abs() <= p.z * tan_h && p.y.abs() <= p.z * tan_v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_along_z_with_y_down() {
        let cam = Camera::look_at(
            "c".into(),
            Point3::new(0.0, -1.0, 0.0),
            Point3::origin(),
            Vector3::z(),
            1.0,
            1.0,
            [0.1, 3.0],
        )
        .unwrap();
        let r = cam.world_from_camera().rotation;
        assert!((r * Vector3::z() - Vector3::y()).norm() < 1e-12);
        assert!((r * Vector3::y() + Vector3::z()).norm() < 1e-12);
        assert!(cam.sees(&Point3::origin()));
        assert!(!cam.sees(&Point3::new(0.0, -2.0, 0.0)));
        assert!(!cam.sees(&Point3::new(2.0, 0.0, 0.0)));
    }
}
