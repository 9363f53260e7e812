//! The scene as the planner needs it, from a raw ECVD cloud: the target's pose estimated against
//! the scene's object model, the model projected with it, the clutter flags. The simulator's
//! cameras and a driver that sends raw ECVDs both go through it.

use super::interface::{RobotError, SceneObservation};
use crate::perception::{
    ClutterParams, EcvdCloud, PoseEstimationParams, SceneRepresentation, estimate_pose,
    object_model,
};
use crate::scene::Scene;

/// The observation of `scene` whose cameras reported `cloud_in_world` (world frame): the pose
/// estimated from the scene's nominal target pose, `ecvds_in_world` the model at the estimate
/// followed by the cloud. An error when the estimator finds no pose.
pub fn estimate_scene(
    scene: &Scene,
    cloud_in_world: EcvdCloud,
) -> Result<SceneObservation, RobotError> {
    let model = object_model(scene.target(), scene.ecvd());
    let initial = scene.nominal_instance().world_from_target();
    let estimate = estimate_pose(
        &model,
        &cloud_in_world,
        &initial,
        &PoseEstimationParams::default(),
    )
    .map_err(|e| RobotError::Observation(e.to_string()))?;
    let observed = cloud_in_world.len();
    let representation =
        SceneRepresentation::new(cloud_in_world, &model, estimate.world_from_object);
    Ok(SceneObservation {
        world_from_object: representation.world_from_object(),
        ecvds_in_world: representation.all().map(|(e, _)| *e).collect(),
        observed,
        clutter: representation.clutter_flags(&ClutterParams::default()),
        support: estimate.support,
    })
}
