//! The table every scene stands on: a box whose top face is the world plane z = 0.

use nalgebra::{Isometry3, Translation3, Vector3};

/// A validated table (all extents > 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub(super) size: [f64; 3],
    pub(super) friction: f64,
}

impl Table {
    /// Half extents of the table box, metres.
    pub fn half_extents(&self) -> Vector3<f64> {
        Vector3::from(self.size) / 2.0
    }
    /// Pose of the table box's centre in the world (its top face is z = 0).
    pub fn world_from_table(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -self.size[2] / 2.0),
            nalgebra::UnitQuaternion::identity(),
        )
    }
    /// Coulomb friction coefficient of the top.
    pub fn friction(&self) -> f64 {
        self.friction
    }
}
