//! One instance of a scene: every object placed at a concrete pose drawn from its randomisation.

use nalgebra::Isometry3;
use serde::Serialize;

/// `world_from_object` for every object of a scene, in the scene's object order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneInstance {
    pub(super) world_from_objects: Vec<Isometry3<f64>>,
    pub(super) target: usize,
}

impl SceneInstance {
    /// Pose of each object in the world, in the scene's object order.
    pub fn world_from_objects(&self) -> &[Isometry3<f64>] {
        &self.world_from_objects
    }
    /// Pose of the target object in the world (the ground truth pose estimation aims for).
    pub fn world_from_target(&self) -> Isometry3<f64> {
        self.world_from_objects[self.target]
    }
}
