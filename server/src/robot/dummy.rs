//! A fast deterministic robot for tests of the layers above: no physics, the true object pose
//! as its observation, and a smooth reward landscape around the scene's demonstrated grasps.

use std::sync::Mutex;
use std::time::Instant;

use nalgebra::Isometry3;

use super::interface::{GraspAttempt, Robot, RobotError, RobotKind, SceneObservation};
use super::reward::LiftMeasurement;
use super::trial::{Phase, PhaseSpan, ReachTouch, Tracking, TrialOutcome, TrialSample};
use crate::perception::object_model;
use crate::scene::{DemonstratedGrasp, Scene, SceneInstance};

/// Metres of palm distance equivalent to one radian of orientation difference (default `0.05`).
const METRES_PER_RADIAN: f64 = 0.05;

/// A robot whose trial reward is `max_i reward_i · exp(−d_i² / (2 w²))` over reward sites in the
/// object frame, `d_i` the distance of the planned grasp (the plan's last hand pose) from site
/// `i` (position in m plus orientation at [`METRES_PER_RADIAN`]); `w` is the site width.
pub struct DummyRobot {
    scene: Scene,
    sites: Vec<(Isometry3<f64>, f64)>,
    width: f64,
    world_from_hand_rest: Isometry3<f64>,
    state: Mutex<SceneInstance>,
}

impl DummyRobot {
    /// A dummy in `scene` whose reward sites are the given demonstrated grasps, `width` metres
    /// wide (default choice: `0.03`), objects placed for `seed`.
    pub fn new(scene: Scene, sites: &[DemonstratedGrasp], width: f64, seed: u64) -> Self {
        let space = scene.grasp_space();
        let sites = sites
            .iter()
            .map(|g| (space.object_from_hand(&g.params), g.reward))
            .collect();
        let instance = scene.instance(seed);
        // Rest above the front of the table, palm down, as the simulated arm's home posture.
        let world_from_hand_rest = Isometry3::new(
            nalgebra::Vector3::new(0.0, -0.25, 0.4),
            nalgebra::Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        );
        Self {
            scene,
            sites,
            width,
            world_from_hand_rest,
            state: Mutex::new(instance),
        }
    }

    /// The reward the dummy gives a grasp at `object_from_hand`.
    pub fn reward_at(&self, object_from_hand: &Isometry3<f64>) -> f64 {
        self.sites
            .iter()
            .map(|(site, peak)| {
                let d_position =
                    (site.translation.vector - object_from_hand.translation.vector).norm();
                let d_angle =
                    site.rotation.angle_to(&object_from_hand.rotation) * METRES_PER_RADIAN;
                let d2 = d_position * d_position + d_angle * d_angle;
                peak * (-d2 / (2.0 * self.width * self.width)).exp()
            })
            .fold(0.0, f64::max)
            .clamp(0.0, 1.0)
    }

    fn instance(&self) -> SceneInstance {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

impl Robot for DummyRobot {
    fn kind(&self) -> RobotKind {
        RobotKind::Dummy
    }

    fn world_from_hand_rest(&self) -> Isometry3<f64> {
        self.world_from_hand_rest
    }

    fn observe(&self) -> Result<SceneObservation, RobotError> {
        let world_from_object = self.instance().world_from_target();
        let model = object_model(self.scene.target(), self.scene.ecvd());
        let ecvds_in_world = model.transformed(&world_from_object).ecvds().to_vec();
        Ok(SceneObservation {
            world_from_object,
            clutter: vec![false; ecvds_in_world.len()],
            ecvds_in_world,
            observed: 0,
            support: 1.0,
        })
    }

    fn execute(&self, attempt: &GraspAttempt) -> Result<TrialOutcome, RobotError> {
        let started = Instant::now();
        let plan = &attempt.plan;
        let (Some(last), Some(t_end)) = (plan.world_from_hand.last(), plan.times.last()) else {
            return Err(RobotError::InvalidPlan("the plan has no samples".into()));
        };
        let instance = self.instance();
        let world_from_object = instance.world_from_target();
        let reward = self.reward_at(&(world_from_object.inverse() * last));
        let samples = plan
            .times
            .iter()
            .zip(&plan.world_from_hand)
            .zip(&plan.finger_angles)
            .map(|((t, pose), fingers)| TrialSample {
                time: *t,
                phase: Phase::Reach,
                arm: Vec::new(),
                fingers: std::iter::once(plan.spread)
                    .chain(fingers.iter().copied())
                    .collect(),
                world_from_hand: *pose,
                world_from_object,
                world_from_links: Vec::new(),
                world_from_objects: instance.world_from_objects().to_vec(),
            })
            .collect();
        let lift_height = 0.12;
        Ok(TrialOutcome {
            reward,
            lift: LiftMeasurement {
                lift_height,
                object_rise: if reward > 0.0 { lift_height } else { 0.0 },
                finger_motion: 0.0,
                slip: 0.0,
                held_at_end: reward > 0.0,
                dropped: false,
            },
            abort: None,
            stalled: vec![reward > 0.0; 3],
            clutter_contacts: Vec::new(),
            reach_touch: ReachTouch::default(),
            reverse_check: None,
            tracking: Tracking::default(),
            phases: vec![PhaseSpan {
                phase: Phase::Reach,
                start: plan.times[0],
                end: *t_end,
                wall_time: 0.0,
            }],
            link_names: Vec::new(),
            sample_period: plan.times.get(1).map_or(0.0, |t1| t1 - plan.times[0]),
            samples,
            trial_time: t_end - plan.times[0],
            wall_time: started.elapsed().as_secs_f64(),
            steps: 0,
            awaits_operator: false,
        })
    }

    fn reset(&self, seed: u64) -> Result<(), RobotError> {
        *self.state.lock().unwrap_or_else(|e| e.into_inner()) = self.scene.instance(seed);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{SceneLibrary, SceneName};

    fn dummy() -> DummyRobot {
        let scene = SceneLibrary::shipped()
            .load(&SceneName::new("wooden-box").unwrap())
            .unwrap()
            .scene;
        let sites = [DemonstratedGrasp {
            params: [0.0, -0.025, 0.14, 0.0, 0.0, 0.0],
            reward: 0.9,
        }];
        DummyRobot::new(scene, &sites, 0.03, 1)
    }

    #[test]
    fn the_dummy_reward_peaks_at_its_site_and_falls_away() {
        let robot = dummy();
        let space = robot.scene.grasp_space().clone();
        let at = |p: [f64; 6]| robot.reward_at(&space.object_from_hand(&p));
        assert!((at([0.0, -0.025, 0.14, 0.0, 0.0, 0.0]) - 0.9).abs() < 1e-12);
        let near = at([0.01, -0.025, 0.14, 0.0, 0.0, 0.0]);
        let far = at([0.1, -0.025, 0.14, 0.0, 0.0, 0.0]);
        assert!(0.9 > near && near > far && far >= 0.0, "{near} {far}");
    }

    #[test]
    fn the_dummy_observes_the_true_pose_and_resets_deterministically() {
        let robot = dummy();
        let a = robot.observe().unwrap().world_from_object;
        robot.reset(5).unwrap();
        let b = robot.observe().unwrap().world_from_object;
        robot.reset(1).unwrap();
        let c = robot.observe().unwrap().world_from_object;
        assert_ne!(a, b);
        assert_eq!(a, c);
        assert!(!robot.observe().unwrap().ecvds_in_world.is_empty());
    }
}
