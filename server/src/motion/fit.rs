//! How well a learned skill reproduces its own demonstration.

use nalgebra::{Isometry3, Translation3};

use super::demonstration::Demonstration;
use super::error::MotionError;
use super::hand::HandKinematics;
use super::planner::{Plan, PlanParams, PlanRequest, plan};
use super::skill::GraspSkill;

/// Root-mean-square differences between a demonstration and its reproduction, sampled at the
/// demonstration's time stamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitError {
    /// Hand position RMSE, m.
    pub position_rmse: f64,
    /// Hand orientation RMSE (angle between orientations), rad.
    pub orientation_rmse: f64,
    /// Finger angle RMSE over all fingers, rad (0 without finger channels).
    pub finger_rmse: f64,
}

/// Integration step of reproductions, s.
const REPRODUCTION_DT: f64 = 0.002;

/// The skill run from its demonstrated start to its demonstrated goal, over the demonstrated
/// duration, without detractors (the fingers go to their demonstrated goals).
pub fn reproduce(skill: &GraspSkill, hand: &dyn HandKinematics) -> Result<Plan, MotionError> {
    let [start, goal] = skill.training_positions();
    let [q0, q1] = skill.training_orientations();
    let (finger_start, finger_goal) = skill.training_finger_angles();
    let request = PlanRequest {
        world_from_hand_start: Isometry3::from_parts(Translation3::from(start.coords), q0),
        world_from_hand_grasp: Isometry3::from_parts(Translation3::from(goal.coords), q1),
        ecvds_in_world: &[],
        clutter: &[],
        finger_start: Some(&finger_start),
    };
    let params = PlanParams {
        dt: REPRODUCTION_DT,
        horizon: 1.0,
        detractors: None,
        finger_goals: Some(finger_goal),
        ..PlanParams::default()
    };
    plan(skill, &request, &params, hand)
}

/// The fit error of `skill` on `demo` (the demonstration it was learned from).
pub fn fit_error(
    skill: &GraspSkill,
    demo: &Demonstration,
    hand: &dyn HandKinematics,
) -> Result<FitError, MotionError> {
    let plan = reproduce(skill, hand)?;
    let t0 = demo.times()[0];
    let n = demo.len();
    let last = plan.times.len() - 1;
    let (mut sp, mut so, mut sf, mut nf) = (0.0, 0.0, 0.0, 0usize);
    for k in 0..n {
        let i = (((demo.times()[k] - t0) / REPRODUCTION_DT).round() as usize).min(last);
        let pose = &plan.world_from_hand[i];
        sp += (pose.translation.vector - demo.hand_in_world()[k].coords).norm_squared();
        so += pose.rotation.angle_to(&demo.world_from_hand()[k]).powi(2);
        for (f, a) in demo.finger_angles()[k].iter().enumerate() {
            if let Some(p) = plan.finger_angles[i].get(f) {
                sf += (p - a).powi(2);
                nf += 1;
            }
        }
    }
    Ok(FitError {
        position_rmse: (sp / n as f64).sqrt(),
        orientation_rmse: (so / n as f64).sqrt(),
        finger_rmse: if nf > 0 { (sf / nf as f64).sqrt() } else { 0.0 },
    })
}
