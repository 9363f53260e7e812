//! Where an object lies in the world, and the uniform randomisation around that pose.

use nalgebra::{Isometry3, Vector3};
use rand::Rng;

use super::pose::isometry_from_rpy;

/// A nominal `world_from_object` with uniform half-widths on position and roll-pitch-yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    pub(super) position: [f64; 3],
    pub(super) rpy: [f64; 3],
    pub(super) position_halfwidth: [f64; 3],
    pub(super) rpy_halfwidth: [f64; 3],
}

impl Placement {
    /// The nominal pose, `world_from_object`.
    pub fn nominal(&self) -> Isometry3<f64> {
        isometry_from_rpy(self.position, self.rpy)
    }

    /// Half-widths of the position perturbation per world axis, metres.
    pub fn position_halfwidth(&self) -> Vector3<f64> {
        Vector3::from(self.position_halfwidth)
    }

    /// Half-widths of the roll, pitch, yaw perturbation, radians.
    pub fn rpy_halfwidth(&self) -> Vector3<f64> {
        Vector3::from(self.rpy_halfwidth)
    }

    /// A random `world_from_object`: each coordinate of position and rpy drawn uniformly
    /// within its half-width of the nominal value (the nominal one when all widths are 0).
    pub fn sample(&self, rng: &mut impl Rng) -> Isometry3<f64> {
        let mut draw = |c: f64, w: f64| {
            if w > 0.0 {
                c + rng.random_range(-w..=w)
            } else {
                c
            }
        };
        let position = std::array::from_fn(|i| draw(self.position[i], self.position_halfwidth[i]));
        let rpy = std::array::from_fn(|i| draw(self.rpy[i], self.rpy_halfwidth[i]));
        isometry_from_rpy(position, rpy)
    }
}
