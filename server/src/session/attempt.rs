//! One trial's plans: the grasp (6 parameters in the object frame) placed with the observed
//! object pose, the reactive plan from the robot's rest pose, and the same approach planned
//! without detractors or preshaping for the reverse check.

use nalgebra::Isometry3;

use crate::motion::{
    BarrettHand, DemonstrationFormat, DmpParams, GraspSkill, PlanParams, PlanRequest, formats, plan,
};
use crate::robot::{GraspAttempt, SceneObservation};
use crate::scene::Scene;

/// Why a trial could not be planned.
#[derive(Debug, thiserror::Error)]
pub enum AttemptError {
    /// The grasp lies outside the scene's grasp space.
    #[error("grasp {:?} lies outside the scene's grasp space [{:?}, {:?}]", .0.params, .0.lo, .0.hi)]
    OutsideGraspSpace(Box<OutsideGraspSpace>),
    /// The scene's motion demonstration is missing or unreadable.
    #[error("motion demonstration: {0}")]
    Demonstration(String),
    /// The planner refused the request.
    #[error("planning: {0}")]
    Plan(String),
}

/// A grasp and the bounds it violates.
#[derive(Debug, Clone, PartialEq)]
pub struct OutsideGraspSpace {
    /// The grasp.
    pub params: [f64; 6],
    /// Lower bounds.
    pub lo: [f64; 6],
    /// Upper bounds.
    pub hi: [f64; 6],
}

/// The plans of one trial and where they aim.
#[derive(Debug, Clone)]
pub struct PlannedGrasp {
    /// The grasp pose, world frame (estimated object pose × grasp).
    pub world_from_hand_grasp: Isometry3<f64>,
    /// What the robot executes.
    pub attempt: GraspAttempt,
}

/// Learns the skill of the scene's motion demonstration (`motion.demonstration`).
pub fn load_scene_skill(scene: &Scene) -> Result<GraspSkill, AttemptError> {
    let reference = scene.motion_demonstration();
    let path = scene
        .resolve(reference)
        .ok_or_else(|| AttemptError::Demonstration(format!("{} not found", reference.as_str())))?;
    let name = path.to_string_lossy().into_owned();
    let format = DemonstrationFormat::from_file_name(&name)
        .ok_or_else(|| AttemptError::Demonstration(format!("{name}: unknown format")))?;
    let bytes =
        std::fs::read(&path).map_err(|e| AttemptError::Demonstration(format!("{name}: {e}")))?;
    let demo = formats::parse(format, &bytes, &BarrettHand::default())
        .map_err(|e| AttemptError::Demonstration(format!("{name}: {e}")))?;
    GraspSkill::learn(&demo, &DmpParams::default())
        .map_err(|e| AttemptError::Demonstration(format!("{name}: {e}")))
}

/// Plans grasp `params` (object frame, the scene's parametrisation) from `world_from_hand_rest`
/// with `skill` among the observed ECVDs; `params` are the reactive plan's settings.
pub fn plan_attempt(
    scene: &Scene,
    skill: &GraspSkill,
    observation: &SceneObservation,
    world_from_hand_rest: &Isometry3<f64>,
    grasp: &[f64; 6],
    params: &PlanParams,
) -> Result<PlannedGrasp, AttemptError> {
    let space = scene.grasp_space();
    if !space.contains(grasp) {
        return Err(AttemptError::OutsideGraspSpace(Box::new(
            OutsideGraspSpace {
                params: *grasp,
                lo: space.lo(),
                hi: space.hi(),
            },
        )));
    }
    let world_from_hand_grasp = observation.world_from_object * space.object_from_hand(grasp);
    let hand = BarrettHand::default();
    let request = PlanRequest {
        world_from_hand_start: *world_from_hand_rest,
        world_from_hand_grasp,
        ecvds_in_world: &observation.ecvds_in_world,
        clutter: &observation.clutter,
        finger_start: None,
    };
    let reactive =
        plan(skill, &request, params, &hand).map_err(|e| AttemptError::Plan(e.to_string()))?;
    let unreactive = plan(skill, &request, &unreactive_params(skill, params), &hand)
        .map_err(|e| AttemptError::Plan(e.to_string()))?;
    Ok(PlannedGrasp {
        world_from_hand_grasp,
        attempt: GraspAttempt {
            plan: reactive,
            unreactive_plan: Some(unreactive),
        },
    })
}

/// The reactive settings without detractor fields and without preshaping: the fingers go to the
/// demonstration's final angles.
fn unreactive_params(skill: &GraspSkill, params: &PlanParams) -> PlanParams {
    let (_, demonstrated_goal) = skill.training_finger_angles();
    PlanParams {
        detractors: None,
        finger_goals: Some(demonstrated_goal),
        ..params.clone()
    }
}
