//! Measures pose estimation against ground truth over seeded placements of a scene.

use serde::Serialize;

use super::model::object_model;
use super::observation::Observation;
use super::pose_estimation::{PoseEstimationParams, estimate_pose};
use crate::scene::Scene;

/// Success thresholds of the issue: within 5 mm and 3° of the true pose.
pub const POSITION_TOLERANCE: f64 = 0.005;
/// Rotation tolerance, radians (3°).
pub const ROTATION_TOLERANCE: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// The outcome over many placements.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseEvaluation {
    /// Placements tried.
    pub trials: usize,
    /// Placements estimated within both tolerances.
    pub successes: usize,
    /// Position error of each trial, metres (infinite when the registration failed).
    pub position_errors: Vec<f64>,
    /// Rotation error of each trial, radians (infinite when the registration failed).
    pub rotation_errors: Vec<f64>,
}

impl PoseEvaluation {
    /// Fraction of placements within tolerance.
    pub fn success_rate(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
    }
    /// Median position error, metres.
    pub fn median_position_error(&self) -> f64 {
        median(&self.position_errors)
    }
    /// Median rotation error, radians.
    pub fn median_rotation_error(&self) -> f64 {
        median(&self.rotation_errors)
    }
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// For each seed: place the scene with `scene.instance(seed)`, observe it with the cameras at
/// `camera_indices` (noise seeded by the same seed), and register the target's model starting
/// from the nominal placement (the coarse initial guess).
pub fn evaluate_pose_estimation(
    scene: &Scene,
    seeds: std::ops::Range<u64>,
    camera_indices: &[usize],
    params: &PoseEstimationParams,
) -> PoseEvaluation {
    let model = object_model(scene.target(), scene.ecvd());
    let initial = scene.nominal_instance().world_from_target();
    let mut evaluation = PoseEvaluation {
        trials: 0,
        successes: 0,
        position_errors: Vec::new(),
        rotation_errors: Vec::new(),
    };
    for seed in seeds {
        let instance = scene.instance(seed);
        let mut observation = Observation::new();
        for &camera in camera_indices {
            observation.add_view(scene, &instance, camera, seed);
        }
        let truth = instance.world_from_target();
        let (dp, dr) = match estimate_pose(&model, &observation.cloud_in_world(), &initial, params)
        {
            Ok(estimate) => (
                (estimate.world_from_object.translation.vector - truth.translation.vector).norm(),
                estimate
                    .world_from_object
                    .rotation
                    .angle_to(&truth.rotation),
            ),
            Err(_) => (f64::INFINITY, f64::INFINITY),
        };
        evaluation.trials += 1;
        if dp <= POSITION_TOLERANCE && dr <= ROTATION_TOLERANCE {
            evaluation.successes += 1;
        }
        evaluation.position_errors.push(dp);
        evaluation.rotation_errors.push(dr);
    }
    evaluation
}

#[cfg(test)]
mod tests {
    use super::super::test_scenes;
    use super::*;

    /// The target: within 5 mm and 3° in at least 90 % of seeded placements, for every
    /// shipped cluttered scene, from the front camera alone and from both cameras.
    #[test]
    fn pose_estimation_meets_its_target_in_every_cluttered_scene() {
        for name in [
            "paddle-clutter",
            "watering-can-clutter",
            "wooden-box-clutter",
        ] {
            let scene = test_scenes::shipped(name);
            for cameras in [&[0usize][..], &[0, 1][..]] {
                let e = evaluate_pose_estimation(
                    &scene,
                    0..20,
                    cameras,
                    &PoseEstimationParams::default(),
                );
                eprintln!(
                    "{name} cameras {cameras:?}: {}/{} within 5 mm and 3°; median {:.2} mm, {:.2}°",
                    e.successes,
                    e.trials,
                    e.median_position_error() * 1e3,
                    e.median_rotation_error().to_degrees()
                );
                assert!(e.success_rate() >= 0.9, "{name} {cameras:?}: {e:?}");
            }
        }
    }
}
