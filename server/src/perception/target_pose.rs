//! Where a scene's target stands, found from an observed ECVD cloud: the target's all-around
//! model registered to the cloud, starting from the scene's nominal placement.

use super::cloud::EcvdCloud;
use super::model::object_model;
use super::pose_estimation::{
    PoseEstimate, PoseEstimationError, PoseEstimationParams, estimate_pose,
};
use crate::scene::Scene;

/// The target's model and its estimated pose.
#[derive(Debug, Clone)]
pub struct TargetLocation {
    /// The target's noise-free, all-around ECVD model, in the object frame.
    pub model_in_object: EcvdCloud,
    /// The estimated `world_from_object` of the target, with its fit figures.
    pub estimate: PoseEstimate,
}

/// Locates `scene`'s target in `cloud_in_world` (world frame) with the default pose-estimation
/// settings, starting from the target's nominal placement (the centre of its randomisation).
pub fn locate_target(
    scene: &Scene,
    cloud_in_world: &EcvdCloud,
) -> Result<TargetLocation, PoseEstimationError> {
    let model_in_object = object_model(scene.target(), scene.ecvd());
    let initial = scene.nominal_instance().world_from_target();
    let estimate = estimate_pose(
        &model_in_object,
        cloud_in_world,
        &initial,
        &PoseEstimationParams::default(),
    )?;
    Ok(TargetLocation {
        model_in_object,
        estimate,
    })
}
