//! Behaviour of the simulated robot: lifting a good grasp, a light object that does not slide
//! in the grip, missing the object, determinism, tracking, and fingers that stall on the object
//! instead of passing through it.

use nalgebra::{Isometry3, Vector3};

use super::*;
use crate::motion::{GraspSkill, PlanParams};
use crate::robot::{Phase, Robot};
use crate::scene::{SceneLibrary, SceneName};
use crate::session::{load_scene_skill, plan_attempt};

fn scene(name: &str) -> Scene {
    SceneLibrary::shipped()
        .load(&SceneName::new(name).unwrap())
        .unwrap()
        .scene
}

fn trial(robot: &SimRobot, skill: &GraspSkill, grasp: [f64; 6]) -> TrialOutcome {
    let observation = robot.observe().unwrap();
    let planned = plan_attempt(
        robot.scene(),
        skill,
        &observation,
        &robot.world_from_hand_rest(),
        &grasp,
        &PlanParams::default(),
    )
    .unwrap();
    robot.execute(&planned.attempt).unwrap()
}

/// Across the box's 10 cm width, from above, the pinch centred on the box: fingers 1 and 2 on
/// the −y side, finger 3 on +y, the palm 5.5 cm above the lid.
const GOOD_BOX_GRASP: [f64; 6] = [0.0, -0.025, 0.14, 0.0, 0.0, 0.0];

#[test]
fn a_good_grasp_of_the_box_lifts_it_with_a_high_reward() {
    let scene = scene("wooden-box");
    let skill = load_scene_skill(&scene).unwrap();
    let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
    let outcome = trial(&robot, &skill, GOOD_BOX_GRASP);
    assert!(outcome.abort.is_none(), "{:?}", outcome.abort);
    assert!(
        outcome.lift.object_rise > 0.1,
        "the box rose {} m",
        outcome.lift.object_rise
    );
    assert!(
        outcome.reward > 0.5,
        "reward {} ({:?})",
        outcome.reward,
        outcome.lift
    );
    assert_eq!(
        outcome.stalled,
        vec![true; 3],
        "every finger stalled on the box"
    );
}

/// Three fingers round the paddle's overhanging handle, the palm 4.5 cm above the blade's plane.
const PADDLE_HANDLE_GRASP: [f64; 6] = [-0.13, -0.04, 0.045, 0.0, 0.0, 0.0];

/// The paddle weighs 90 g and the fingers press it with 15–30 N: a grip that holds it many times
/// over must not let it slide. With one Gauss–Seidel sweep per substep (rapier's default) its
/// friction did not converge and it slid centimetres in the fingers.
#[test]
fn a_light_object_gripped_by_three_fingers_does_not_slide_in_them() {
    let scene = scene("paddle");
    let skill = load_scene_skill(&scene).unwrap();
    let slip = |params: SimParams, seed| {
        let reward_params = params.reward;
        let robot = SimRobot::new(scene.clone(), params, seed).unwrap();
        let outcome = trial(&robot, &skill, PADDLE_HANDLE_GRASP);
        assert!(outcome.abort.is_none(), "{:?}", outcome.abort);
        assert!(outcome.lift.lifted(&reward_params), "{:?}", outcome.lift);
        (outcome.lift.slip, outcome.reward)
    };
    for seed in [2, 3] {
        let (slip, reward) = slip(SimParams::default(), seed);
        assert!(
            slip < 0.005 && reward > 0.5,
            "seed {seed}: slipped {slip} m, reward {reward}"
        );
    }
    let one_sweep = SimParams {
        solver_pgs_iterations: 1,
        ..SimParams::default()
    };
    let (slip, reward) = slip(one_sweep, 2);
    assert!(
        slip > 0.01,
        "one sweep: slipped only {slip} m (reward {reward})"
    );
}

#[test]
fn a_grasp_beside_the_object_scores_zero() {
    let scene = scene("wooden-box");
    let skill = load_scene_skill(&scene).unwrap();
    let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
    // The grasp bounds' corner, palm highest: beside the lid's corner, the fingers close on
    // nothing.
    let outcome = trial(&robot, &skill, [0.10, 0.08, 0.19, 0.0, 0.0, 0.0]);
    assert_eq!(outcome.reward, 0.0, "{:?}", outcome.lift);
    assert!(outcome.lift.object_rise.abs() < 0.01);
}

#[test]
fn the_same_seed_gives_the_same_trial() {
    let scene = scene("wooden-box");
    let skill = load_scene_skill(&scene).unwrap();
    let a = SimRobot::new(scene.clone(), SimParams::default(), 3).unwrap();
    let b = SimRobot::new(scene, SimParams::default(), 3).unwrap();
    let (oa, ob) = (
        trial(&a, &skill, GOOD_BOX_GRASP),
        trial(&b, &skill, GOOD_BOX_GRASP),
    );
    assert_eq!(oa.reward, ob.reward);
    assert_eq!(oa.lift, ob.lift);
    assert_eq!(oa.samples.len(), ob.samples.len());
    let last = |o: &TrialOutcome| o.samples.last().unwrap().world_from_object;
    assert_eq!(last(&oa), last(&ob));
}

#[test]
fn the_arm_tracks_the_planned_reach_within_two_millimetres() {
    let scene = scene("wooden-box");
    let skill = load_scene_skill(&scene).unwrap();
    let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
    let outcome = trial(&robot, &skill, GOOD_BOX_GRASP);
    // The stiff servo (150 Hz, velocity feed-forward) lags its targets by about a millimetre
    // at the reach's top speed, plus the IK residual and rapier's f32 poses.
    assert!(
        outcome.tracking.max_position_error < 2e-3,
        "{:?}",
        outcome.tracking
    );
    assert!(outcome.tracking.max_orientation_error < 0.01);
}

/// Timed to slow limits (a quarter of the PA-10's speeds, 5 rad/s²) the same reach takes several
/// times as long and lingers where the planned hand pauses above the lid. The arm used to fall
/// asleep there (rapier sleeps an island that moved slowly for 2 s, and a sleeping multibody
/// ignores its motors): timed uniformly to the real limits it stopped 28 mm above its grasp with
/// the fingers frozen open, and every demonstrated box grasp scored 0.
#[test]
fn a_reach_slowed_to_the_arms_limits_tracks_its_plan_and_lifts() {
    let scene = scene("wooden-box");
    let skill = load_scene_skill(&scene).unwrap();
    let params = SimParams {
        safety: crate::robot::SafetyParams {
            velocity_scale: 0.25,
            acceleration: 5.0,
            ..crate::robot::SafetyParams::default()
        },
        ..SimParams::default()
    };
    let robot = SimRobot::new(scene, params, 1).unwrap();
    let outcome = trial(&robot, &skill, GOOD_BOX_GRASP);
    let reach = outcome
        .phases
        .iter()
        .find(|p| p.phase == Phase::Reach)
        .unwrap();
    assert!(
        reach.end - reach.start > 5.0,
        "the reach was not slowed: {:.2} s",
        reach.end - reach.start
    );
    assert!(
        outcome.tracking.max_position_error < 2e-3,
        "{:?}",
        outcome.tracking
    );
    assert!(
        outcome.lift.object_rise > 0.1 && outcome.reward > 0.5,
        "reward {} ({:?})",
        outcome.reward,
        outcome.lift
    );
}

#[test]
fn fingers_stall_on_the_object_instead_of_passing_through() {
    let scene = scene("wooden-box");
    let skill = load_scene_skill(&scene).unwrap();
    let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
    let outcome = trial(&robot, &skill, GOOD_BOX_GRASP);
    let close_end = outcome
        .phases
        .iter()
        .find(|p| p.phase == Phase::Close)
        .unwrap()
        .end;
    let sample = outcome
        .samples
        .iter()
        .rev()
        .find(|s| s.time <= close_end)
        .unwrap();
    // The box's sides stop every finger well short of its closed limit (2.44 rad).
    for f in 1..4 {
        assert!(
            sample.fingers[f] < 2.0,
            "finger {f} at {} rad",
            sample.fingers[f]
        );
    }
    // And the fingertips are outside the box: the palm-frame distance between the tips of
    // finger 3 and fingers 1/2 is at least the box's width minus contact penetration.
    let hand = crate::motion::BarrettHand::default();
    use crate::motion::HandKinematics;
    let tip = |f: usize| hand.hand_from_finger(f, 0.0) * hand.tip_in_finger(sample.fingers[f + 1]);
    let gap = (tip(0).y - tip(2).y).abs();
    assert!(gap > 0.08, "tips {gap} m apart across a 0.10 m box");
}

#[test]
fn reset_moves_the_object_and_observation_finds_it() {
    let scene = scene("wooden-box");
    let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
    let first = robot.instance().world_from_target();
    robot.reset(2).unwrap();
    let second = robot.instance().world_from_target();
    assert!((first.translation.vector - second.translation.vector).norm() > 1e-3);
    let estimate = robot.observe().unwrap().world_from_object;
    assert!((estimate.translation.vector - second.translation.vector).norm() < 0.01);
}

#[test]
fn invalid_plans_are_refused() {
    let scene = scene("wooden-box");
    let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
    let pose = Isometry3::new(Vector3::new(0.0, -0.25, 0.4), Vector3::zeros());
    let plan = crate::motion::Plan {
        times: vec![0.0, 0.01],
        world_from_hand: vec![pose],
        finger_angles: vec![vec![0.5; 3]; 2],
        finger_goals: vec![0.5; 3],
        spread: 0.0,
        world_from_task: nalgebra::Rotation3::identity(),
        duration: 0.01,
    };
    let attempt = crate::robot::GraspAttempt {
        plan,
        unreactive_plan: None,
    };
    assert!(matches!(
        robot.execute(&attempt),
        Err(crate::robot::RobotError::InvalidPlan(_))
    ));
}

#[test]
fn the_reaches_of_grasps_across_the_grasp_space_fit_the_real_arms_limits_once_timed() {
    use crate::robot::reach::{ReachTolerance, ik_params, joint_path};
    use crate::robot::safety::ReachMotion;
    use crate::robot::timing::fit_reach;
    let mut slowest: f64 = 1.0;
    let mut reachable = 0;
    for name in ["wooden-box", "paddle-clutter"] {
        let scene = scene(name);
        let skill = load_scene_skill(&scene).unwrap();
        let robot = SimRobot::new(scene, SimParams::default(), 1).unwrap();
        let observation = robot.observe().unwrap();
        let space = robot.scene().grasp_space().clone();
        let real = crate::robot::SafetyLimits::new(
            robot.model().arm(),
            robot.scene(),
            &crate::robot::SafetyParams::default(),
        );
        // A seeded walk over the grasp space.
        let mut state: u64 = 7;
        for _ in 0..12 {
            let grasp: [f64; 6] = std::array::from_fn(|i| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                space.lo()[i] + u * (space.hi()[i] - space.lo()[i])
            });
            let planned = plan_attempt(
                robot.scene(),
                &skill,
                &observation,
                &robot.world_from_hand_rest(),
                &grasp,
                &PlanParams::default(),
            )
            .unwrap();
            let plan = &planned.attempt.plan;
            let Ok(path) = joint_path(
                robot.model().arm(),
                &robot.scene().world_from_robot_base().inverse(),
                &plan.world_from_hand,
                robot.home(),
                &ik_params(robot.home()),
                ReachTolerance::of(robot.params()),
            ) else {
                continue;
            };
            reachable += 1;
            let timed = fit_reach(&real, plan, &path, robot.home(), 100.0);
            slowest = slowest.max(timed.slowdown);
            real.check(&ReachMotion {
                times: &timed.times,
                arm: &timed.arm,
                start: robot.home(),
                world_from_base: robot.scene().world_from_robot_base(),
                chain: robot.model().arm(),
                lift_height: robot.params().lift_height,
            })
            .unwrap_or_else(|e| panic!("{name} {grasp:?}: {e}"));
        }
    }
    println!("{reachable} reachable reaches, the slowest slowed {slowest:.2} × to fit");
    assert!(reachable >= 12, "{reachable}");
}
