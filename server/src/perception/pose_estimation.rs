//! Pose estimation: registers an object's ECVD model to observed scene descriptors by ICP.
//!
//! Each iteration matches every observed descriptor near the current estimate to the model
//! descriptor that is closest in position and direction (edges are unsigned, so `d` and `-d`
//! agree), then solves a Gauss–Newton step minimising the point-to-line distances of the
//! matches (an observed sample may sit anywhere along the model edge). Clutter is rejected by
//! a matching gate that shrinks from `initial_gate` to `final_gate`, a direction gate, and
//! Tukey weights within the gate.
//!
//! Objects resting on a table are most uncertain in yaw, and a yaw error can trap ICP in a
//! local minimum (the paddle's blade is round, only its handle fixes the yaw, and matching one
//! handle edge to the other is a minimum 12° off). So registration starts from the initial guess
//! and from guesses turned about the world's vertical axis, and keeps the result that explains
//! the most observed descriptors (the largest sum of Tukey weights at the final gate).

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6,
};

use super::cloud::EcvdCloud;
use super::neighbour_grid::NeighbourGrid;

/// Parameters of the registration.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseEstimationParams {
    /// Matching radius of the first iteration, metres (default `0.04`); it must cover the error
    /// of the initial guess at the object's extremities.
    pub initial_gate: f64,
    /// Matching radius the gate shrinks to, metres (default `0.008`).
    pub final_gate: f64,
    /// Factor by which the gate shrinks per iteration (default `0.85`).
    pub gate_decay: f64,
    /// Largest angle between matched edge directions, radians (default `0.5`).
    pub max_angle: f64,
    /// Metres one radian of direction disagreement counts as when choosing a match
    /// (default `0.01`).
    pub direction_weight: f64,
    /// Weight of the along-edge component of a match's offset relative to the across-edge one
    /// (default `0.05`): small, since samples along an edge are interchangeable, but not zero,
    /// so a lone straight edge cannot slide away.
    pub along_edge_weight: f64,
    /// Number of initial guesses: the given one and guesses turned by ±k·`yaw_step` about the
    /// world's vertical axis through the guessed origin (default `5`; odd numbers are symmetric).
    pub yaw_hypotheses: usize,
    /// Angle between neighbouring yaw hypotheses, radians (default `0.12`).
    pub yaw_step: f64,
    /// Iteration limit per hypothesis (default `60`).
    pub max_iterations: usize,
    /// Stop when a step moves less than this, metres or radians (default `1e-5`), once the gate
    /// has reached its final size.
    pub tolerance: f64,
}

impl Default for PoseEstimationParams {
    fn default() -> Self {
        Self {
            initial_gate: 0.04,
            final_gate: 0.008,
            gate_decay: 0.85,
            max_angle: 0.5,
            direction_weight: 0.01,
            along_edge_weight: 0.05,
            yaw_hypotheses: 5,
            yaw_step: 0.12,
            max_iterations: 60,
            tolerance: 1e-5,
        }
    }
}

/// The result of a registration.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseEstimate {
    /// The estimated pose of the object in the world.
    pub world_from_object: Isometry3<f64>,
    /// Root mean square point-to-line distance of the final matches, metres.
    pub residual: f64,
    /// Number of observed descriptors matched to the model at the final gate.
    pub inliers: usize,
    /// Sum of the matches' Tukey weights at the final gate (a robust inlier count).
    pub support: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Why a registration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseEstimationError {
    /// Too few observed descriptors matched the model to fix six degrees of freedom.
    #[error(
        "only {matched} scene descriptors matched the model near the initial guess; need at least {needed}"
    )]
    TooFewMatches {
        /// Matches found.
        matched: usize,
        /// Matches needed.
        needed: usize,
    },
}

const MIN_MATCHES: usize = 12;

struct Match {
    observed_in_object: Point3<f64>,
    model: usize,
    distance: f64,
}

/// Registers `model_in_object` to `scene_in_world`, starting from `initial_world_from_object`
/// and its yaw hypotheses; returns the best-supported estimate.
pub fn estimate_pose(
    model_in_object: &EcvdCloud,
    scene_in_world: &EcvdCloud,
    initial_world_from_object: &Isometry3<f64>,
    params: &PoseEstimationParams,
) -> Result<PoseEstimate, PoseEstimationError> {
    // Coarse phase: every hypothesis runs until its gate has shrunk to the final size, plus a
    // few iterations; only the best-supported one is refined to convergence.
    let shrink_steps = (params.final_gate / params.initial_gate).ln() / params.gate_decay.ln();
    let coarse_iterations = (shrink_steps.max(0.0).ceil() as usize + 3).min(params.max_iterations);
    let mut best: Option<Result<PoseEstimate, PoseEstimationError>> = None;
    for k in 0..params.yaw_hypotheses.max(1) {
        // Offsets 0, +1, -1, +2, -2, ... steps.
        let steps = k.div_ceil(2) as f64 * if k % 2 == 1 { 1.0 } else { -1.0 };
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), steps * params.yaw_step);
        let mut guess = *initial_world_from_object;
        guess.rotation = yaw * guess.rotation;
        let result = register(
            model_in_object,
            scene_in_world,
            &guess,
            params.initial_gate,
            coarse_iterations,
            params,
        );
        best = Some(match (best, result) {
            (Some(Ok(b)), Ok(r)) => Ok(if r.support > b.support { r } else { b }),
            (Some(Ok(b)), Err(_)) => Ok(b),
            (_, r) => r,
        });
    }
    let coarse = best.expect("at least one hypothesis")?;
    let mut fine = register(
        model_in_object,
        scene_in_world,
        &coarse.world_from_object,
        params.final_gate,
        params.max_iterations - coarse_iterations,
        params,
    )?;
    fine.iterations += coarse.iterations;
    Ok(fine)
}

/// One ICP run from one initial guess.
fn register(
    model_in_object: &EcvdCloud,
    scene_in_world: &EcvdCloud,
    initial_world_from_object: &Isometry3<f64>,
    initial_gate: f64,
    max_iterations: usize,
    params: &PoseEstimationParams,
) -> Result<PoseEstimate, PoseEstimationError> {
    let model = model_in_object.ecvds();
    let model_radius = model
        .iter()
        .map(|e| e.position().coords.norm())
        .fold(0.0, f64::max);
    // Only descriptors that can possibly match take part: a sphere around the initial guess.
    let reach = model_radius + params.initial_gate * 2.0;
    let centre = initial_world_from_object.translation.vector;
    let nearby: Vec<_> = scene_in_world
        .ecvds()
        .iter()
        .filter(|e| (e.position().coords - centre).norm() <= reach)
        .collect();
    let cos_max_angle = params.max_angle.cos();
    let mut object_from_world = initial_world_from_object.inverse();
    let mut gate = initial_gate;
    let mut grid_gate = f64::NAN;
    let mut grid = NeighbourGrid::new(std::iter::empty(), 1.0);
    let mut matches: Vec<Match> = Vec::new();
    let mut iterations = 0;
    for iteration in 0..max_iterations.max(1) {
        iterations = iteration + 1;
        if grid_gate != gate {
            grid = NeighbourGrid::new(model.iter().map(|e| e.position()), gate);
            grid_gate = gate;
        }
        matches.clear();
        for e in &nearby {
            let p = object_from_world * e.position();
            let d = object_from_world.rotation * e.direction().into_inner();
            let mut best: Option<(f64, usize, f64)> = None;
            grid.for_each_near(&p, gate, |j| {
                let m = &model[j];
                let distance = (p - m.position()).norm();
                let cos = m.direction().dot(&d).abs();
                if distance > gate || cos < cos_max_angle {
                    return;
                }
                let sin2 = 1.0 - cos * cos;
                let score = distance * distance + params.direction_weight.powi(2) * sin2;
                if best.is_none_or(|(s, _, _)| score < s) {
                    best = Some((score, j, distance));
                }
            });
            if let Some((_, model_index, distance)) = best {
                matches.push(Match {
                    observed_in_object: p,
                    model: model_index,
                    distance,
                });
            }
        }
        if matches.len() < MIN_MATCHES {
            return Err(PoseEstimationError::TooFewMatches {
                matched: matches.len(),
                needed: MIN_MATCHES,
            });
        }
        // Gauss–Newton on the point-to-line residuals, with the step applied in the object
        // frame: p' = exp(ω) p + t ≈ p + ω × p + t.
        let mut h = Matrix6::<f64>::zeros();
        let mut g = Vector6::<f64>::zeros();
        for m in &matches {
            let e = model[m.model].direction().into_inner();
            let projector =
                Matrix3::identity() - (1.0 - params.along_edge_weight) * e * e.transpose();
            let p = m.observed_in_object;
            let r0 = projector * (p - model[m.model].position());
            let u = m.distance / gate;
            let w = (1.0 - u * u).max(0.0).powi(2);
            let mut jac = nalgebra::Matrix3x6::<f64>::zeros();
            jac.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(-projector * p.coords.cross_matrix()));
            jac.fixed_view_mut::<3, 3>(0, 3).copy_from(&projector);
            h += w * jac.transpose() * jac;
            g += w * jac.transpose() * r0;
        }
        // A tiny damping term keeps the step defined when a direction is unconstrained.
        h += Matrix6::identity() * 1e-9;
        let Some(step) = h.cholesky().map(|c| -c.solve(&g)) else {
            break;
        };
        let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(step[0], step[1], step[2]));
        let translation = Translation3::new(step[3], step[4], step[5]);
        object_from_world = Isometry3::from_parts(translation, rotation) * object_from_world;
        let moved = step
            .fixed_rows::<3>(0)
            .norm()
            .max(step.fixed_rows::<3>(3).norm());
        let at_final = gate <= params.final_gate;
        if at_final && moved < params.tolerance {
            break;
        }
        gate = (gate * params.gate_decay).max(params.final_gate);
    }
    let residual = (matches
        .iter()
        .map(|m| {
            let e = model[m.model].direction().into_inner();
            let offset = m.observed_in_object - model[m.model].position();
            (offset - e * e.dot(&offset)).norm_squared()
        })
        .sum::<f64>()
        / matches.len() as f64)
        .sqrt();
    let support = matches
        .iter()
        .map(|m| (1.0 - (m.distance / gate).powi(2)).max(0.0).powi(2))
        .sum();
    Ok(PoseEstimate {
        world_from_object: object_from_world.inverse(),
        residual,
        support,
        inliers: matches.len(),
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::super::ecvd::Ecvd;
    use super::*;

    #[test]
    fn a_cloud_far_from_the_guess_is_reported_not_fitted() {
        let model = EcvdCloud::new(
            (0..50)
                .map(|i| Ecvd::new(Point3::new(i as f64 * 0.005, 0.0, 0.0), Vector3::x()).unwrap())
                .collect(),
        );
        let far = model.transformed(&Isometry3::translation(1.0, 0.0, 0.0));
        let result = estimate_pose(
            &model,
            &far,
            &Isometry3::identity(),
            &PoseEstimationParams::default(),
        );
        assert!(matches!(
            result,
            Err(PoseEstimationError::TooFewMatches { matched: 0, .. })
        ));
    }

    #[test]
    fn a_known_offset_of_a_box_frame_is_recovered() {
        // Edges of an L-shaped wire frame in three directions fix all six degrees of freedom.
        let mut ecvds = Vec::new();
        for i in 0..40 {
            let t = i as f64 * 0.005;
            ecvds.push(Ecvd::new(Point3::new(t, 0.0, 0.0), Vector3::x()).unwrap());
            ecvds.push(Ecvd::new(Point3::new(0.0, t * 0.5, 0.0), Vector3::y()).unwrap());
            ecvds.push(Ecvd::new(Point3::new(0.0, 0.0, t * 0.7), Vector3::z()).unwrap());
            ecvds.push(Ecvd::new(Point3::new(t, 0.1, 0.0), Vector3::x()).unwrap());
        }
        let model = EcvdCloud::new(ecvds);
        let truth = Isometry3::new(
            Vector3::new(0.3, 0.2, 0.05),
            Vector3::new(0.02, -0.03, 0.15),
        );
        let scene = model.transformed(&truth);
        let guess = Isometry3::new(
            Vector3::new(0.315, 0.19, 0.05),
            Vector3::new(0.0, 0.0, 0.05),
        );
        let e = estimate_pose(&model, &scene, &guess, &PoseEstimationParams::default()).unwrap();
        let dp = (e.world_from_object.translation.vector - truth.translation.vector).norm();
        let dr = e.world_from_object.rotation.angle_to(&truth.rotation);
        assert!(dp < 1e-4 && dr < 1e-3, "{dp} m, {dr} rad");
        assert!(e.residual < 1e-4);
        assert_eq!(e.inliers, scene.len());
    }
}
