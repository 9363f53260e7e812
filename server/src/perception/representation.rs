//! The scene representation the reactive controller works on: observed descriptors plus the
//! object model projected with the estimated pose (Section 3 and 4.2.1 of the paper).

use nalgebra::Isometry3;

use super::cloud::EcvdCloud;
use super::ecvd::Ecvd;

/// Observed scene descriptors and the projected object model, both in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRepresentation {
    scene_in_world: EcvdCloud,
    object_in_world: EcvdCloud,
    world_from_object: Isometry3<f64>,
}

impl SceneRepresentation {
    /// Projects `model_in_object` with `world_from_object` beside the observed descriptors.
    pub fn new(
        scene_in_world: EcvdCloud,
        model_in_object: &EcvdCloud,
        world_from_object: Isometry3<f64>,
    ) -> Self {
        Self {
            scene_in_world,
            object_in_world: model_in_object.transformed(&world_from_object),
            world_from_object,
        }
    }
    /// What the cameras saw: object and clutter alike, world frame.
    pub fn scene_in_world(&self) -> &EcvdCloud {
        &self.scene_in_world
    }
    /// The object model placed at the estimated pose, world frame; it includes the sides the
    /// cameras did not see.
    pub fn object_in_world(&self) -> &EcvdCloud {
        &self.object_in_world
    }
    /// The estimated pose the model was projected with.
    pub fn world_from_object(&self) -> Isometry3<f64> {
        self.world_from_object
    }
    /// Every descriptor, object model first, each flagged `true` when it belongs to the object
    /// model (the detractor field treats object and scene edges differently, Section 3.3).
    pub fn all(&self) -> impl Iterator<Item = (&Ecvd, bool)> {
        self.object_in_world
            .ecvds()
            .iter()
            .map(|e| (e, true))
            .chain(self.scene_in_world.ecvds().iter().map(|e| (e, false)))
    }
}
