//! Perception: early-cognitive-vision edge descriptors (ECVDs) and what is computed from them.

mod cloud;
mod ecvd;
mod edge_point;
mod extract;
mod mesh_edges;
mod model;
mod neighbour_grid;
mod noise;
mod observation;
mod occlusion;
mod ply;
mod pose_estimation;
mod pose_evaluation;
mod representation;
mod shape_edges;
mod target_pose;
#[cfg(test)]
mod test_scenes;

pub use cloud::{CloudView, EcvdCloud, EcvdView};
pub use ecvd::{Ecvd, EcvdError};
pub use edge_point::{EdgeKind, EdgePoint};
pub use extract::{ExtractError, LabelledEcvd, extract, extract_labelled, visible_edges};
pub use model::object_model;
pub use observation::Observation;
pub use occlusion::{Occluders, Owner};
pub use ply::{PlyError, PlyFormat, read_ply, write_ply};
pub use pose_estimation::{PoseEstimate, PoseEstimationError, PoseEstimationParams, estimate_pose};
pub use pose_evaluation::{
    POSITION_TOLERANCE, PoseEvaluation, ROTATION_TOLERANCE, evaluate_pose_estimation,
};
pub use representation::{ClutterParams, SceneRepresentation};
pub use target_pose::{TargetLocation, locate_target};
