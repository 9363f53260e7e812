//! One simulated trial (Section 4.2.1, Figure 9): the arm follows the planned reach while the
//! fingers preshape, the fingers close at the same rate until each stalls, the hand lifts the
//! object and holds it, and the reward is read from how little the fingers moved meanwhile.

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};

use super::contacts::ContactLog;
use super::params::SimParams;
use super::reverse_check::reverse_check;
use super::world::{Owner, SimWorld, WorldError};
use crate::motion::Plan;
use crate::robot::ik::{IkError, IkParams, solve};
use crate::robot::interface::{GraspAttempt, RobotError};
use crate::robot::kinematics::ArmChain;
use crate::robot::model::RobotModel;
use crate::robot::reward::{LiftMeasurement, reward};
use crate::robot::trial::{Abort, Phase, PhaseSpan, Tracking, TrialOutcome, TrialSample};
use crate::scene::{Scene, SceneInstance};

/// A planned sample counts as reachable when inverse kinematics gets this close (m).
pub const REACH_POSITION_TOLERANCE: f64 = 0.005;
/// … and this close in orientation (rad).
pub const REACH_ORIENTATION_TOLERANCE: f64 = 0.05;

/// Everything a trial runs on besides the attempt.
#[derive(Clone, Copy)]
pub struct TrialSetup<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Where its objects are this trial.
    pub instance: &'a SceneInstance,
    /// The robot.
    pub model: &'a RobotModel,
    /// The arm's rest posture, rad.
    pub home: &'a [f64],
    /// Simulation settings.
    pub params: &'a SimParams,
}

/// The inverse-kinematics settings of every trial: the rest posture as the null-space goal.
pub fn ik_params(home: &[f64]) -> IkParams {
    IkParams {
        posture: Some(home.to_vec()),
        ..IkParams::default()
    }
}

/// A planned sample the arm cannot reach.
#[derive(Debug, Clone, Copy)]
pub struct OutOfReach {
    /// Index of the sample.
    pub sample: usize,
    /// Inverse-kinematics position residual there, m.
    pub position_error: f64,
}

/// Joint targets for a world-frame hand path, each solved from the previous, with the largest
/// inverse-kinematics position residual (m).
pub fn joint_path(
    chain: &ArmChain,
    base_from_world: &Isometry3<f64>,
    world_from_hand: &[Isometry3<f64>],
    start: &[f64],
    ik: &IkParams,
) -> Result<(Vec<Vec<f64>>, f64), OutOfReach> {
    let mut q = start.to_vec();
    let mut path = Vec::with_capacity(world_from_hand.len());
    let mut max_residual: f64 = 0.0;
    for (index, pose) in world_from_hand.iter().enumerate() {
        let target = base_from_world * pose;
        let (solution, position_error, orientation_error) = match solve(chain, &target, &q, ik) {
            Ok(s) => {
                let (p, o) = (s.position_error, s.orientation_error);
                (s.q, p, o)
            }
            Err(IkError::NotConverged {
                best_q,
                position_error,
                orientation_error,
                ..
            }) => (best_q, position_error, orientation_error),
            Err(_) => {
                return Err(OutOfReach {
                    sample: index,
                    position_error: f64::INFINITY,
                });
            }
        };
        if position_error > REACH_POSITION_TOLERANCE
            || orientation_error > REACH_ORIENTATION_TOLERANCE
        {
            return Err(OutOfReach {
                sample: index,
                position_error,
            });
        }
        max_residual = max_residual.max(position_error);
        q = solution;
        path.push(q.clone());
    }
    Ok((path, max_residual))
}

/// Checks the attempt's plans for what the simulator needs.
fn check_plan(plan: &Plan, name: &str) -> Result<(), RobotError> {
    let n = plan.times.len();
    if n < 2 || plan.world_from_hand.len() != n || plan.finger_angles.len() != n {
        return Err(RobotError::InvalidPlan(format!(
            "{name}: {n} times, {} poses and {} finger samples (need the same number, at least 2)",
            plan.world_from_hand.len(),
            plan.finger_angles.len()
        )));
    }
    if let Some(i) = plan.finger_angles.iter().position(|f| f.len() != 3) {
        return Err(RobotError::InvalidPlan(format!(
            "{name}: sample {i} has {} finger angles, the hand has 3",
            plan.finger_angles[i].len()
        )));
    }
    let finite = plan.times.iter().all(|t| t.is_finite())
        && plan.spread.is_finite()
        && plan.finger_angles.iter().flatten().all(|a| a.is_finite())
        && plan.world_from_hand.iter().all(|p| {
            p.translation.vector.iter().all(|v| v.is_finite())
                && p.rotation.coords.iter().all(|v| v.is_finite())
        });
    if !finite {
        return Err(RobotError::InvalidPlan(format!(
            "{name}: contains a non-finite value"
        )));
    }
    if plan.times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(RobotError::InvalidPlan(format!(
            "{name}: times must increase"
        )));
    }
    Ok(())
}

/// Runs one trial of `attempt` in a fresh world built from `setup`.
pub fn run(setup: &TrialSetup<'_>, attempt: &GraspAttempt) -> Result<TrialOutcome, RobotError> {
    let started = Instant::now();
    let plan = &attempt.plan;
    check_plan(plan, "plan")?;
    if let Some(p) = &attempt.unreactive_plan {
        check_plan(p, "unreactive_plan")?;
    }
    let params = setup.params;
    let chain = setup.model.arm();
    let base_from_world = setup.scene.world_from_robot_base().inverse();
    let ik = ik_params(setup.home);
    let reverse = attempt
        .unreactive_plan
        .as_ref()
        .map(|p| reverse_check(setup, p, &ik))
        .transpose()
        .map_err(|e: WorldError| RobotError::Backend(e.to_string()))?;

    let (reach, max_ik_residual) = match joint_path(
        chain,
        &base_from_world,
        &plan.world_from_hand,
        setup.home,
        &ik,
    ) {
        Ok(path) => path,
        Err(OutOfReach {
            sample,
            position_error,
        }) => {
            let mut outcome = empty_outcome(params, started);
            outcome.abort = Some(Abort::Unreachable {
                sample,
                position_error,
            });
            outcome.reverse_check = reverse;
            return Ok(outcome);
        }
    };

    let mut world = SimWorld::build(setup.scene, setup.instance, setup.model, setup.home, params)
        .map_err(|e| RobotError::Backend(e.to_string()))?;
    let dt = params.dt;
    let mut run = Run::new(&world, params.sample_period);
    let spread = plan.spread;
    let still = vec![0.0; chain.dof()];

    // Settle: the objects come to rest, the fingers take their first planned angles.
    let fingers_start = fingers_of(&plan.finger_angles[0]);
    run.begin(Phase::Settle, &world);
    while world.time < params.settle_time - 1e-9 {
        world
            .robot
            .drive_arm(&mut world.physics, setup.home, &still);
        world
            .robot
            .drive_fingers(&mut world.physics, &fingers_start, spread);
        run.step(&mut world, Phase::Settle, None);
    }

    // Reach: joint targets and finger angles interpolated between the plan's samples.
    run.begin(Phase::Reach, &world);
    let plan_end = plan.times[plan.times.len() - 1] - plan.times[0];
    let steps = (plan_end / dt).round() as usize;
    let mut contacts = ContactLog::default();
    let mut errors = Errors::default();
    for k in 1..=steps {
        let t = plan.times[0] + k as f64 * dt;
        let (i, s) = bracket(&plan.times, t);
        let q = lerp_vec(&reach[i], &reach[i + 1], s);
        let v = rate(&reach[i], &reach[i + 1], plan.times[i + 1] - plan.times[i]);
        let f = lerp_vec(&plan.finger_angles[i], &plan.finger_angles[i + 1], s);
        world.robot.drive_arm(&mut world.physics, &q, &v);
        world
            .robot
            .drive_fingers(&mut world.physics, &fingers_of(&f), spread);
        run.step(&mut world, Phase::Reach, Some(&mut contacts));
        let planned = plan.world_from_hand[i].lerp_slerp(&plan.world_from_hand[i + 1], s);
        errors.add(&planned, &world.robot.world_from_hand(&world.physics));
    }
    let reach_end = reach[reach.len() - 1].clone();

    // Close: every finger's target advances at the same rate until the finger lags behind it
    // (the motor is at its torque limit against the object: it stalls) or reaches its limit.
    run.begin(Phase::Close, &world);
    let (_, closed_limit) = world.robot.proximal_limits();
    let mut targets = world.robot.proximal_angles(&world.physics);
    let mut done = [false; 3];
    let mut stalled = [false; 3];
    let mut grip = Grip::default();
    let close_start = world.time;
    let mut all_done_at = None;
    while world.time - close_start < params.close_timeout {
        let angles = world.robot.proximal_angles(&world.physics);
        for f in 0..3 {
            if done[f] {
                continue;
            }
            if angles[f] >= closed_limit - 0.02 {
                done[f] = true;
            } else if targets[f] - angles[f] > params.stall_lag {
                done[f] = true;
                stalled[f] = true;
                targets[f] = angles[f] + params.squeeze;
            } else {
                targets[f] += params.close_rate * dt;
            }
        }
        world
            .robot
            .drive_arm(&mut world.physics, &reach_end, &still);
        let (t, torques) = grip.command(&angles, &targets, &done, params);
        world
            .robot
            .drive_fingers_with(&mut world.physics, &t, Some(&torques), spread);
        run.step(&mut world, Phase::Close, None);
        if done.iter().all(|d| *d) {
            let at = *all_done_at.get_or_insert(world.time);
            if world.time - at >= params.close_settle {
                break;
            }
        }
    }

    // Lift: the palm rises straight up with a minimum-jerk profile, then holds.
    run.begin(Phase::Lift, &world);
    let world_from_base = setup.scene.world_from_robot_base();
    let q_now = world.robot.arm_angles(&world.physics);
    let world_from_hand_0 = world_from_base * chain.base_from_tool(&q_now);
    let lift_samples = (params.lift_duration / 0.01).ceil().max(1.0) as usize;
    let mut lift_path = Vec::with_capacity(lift_samples + 1);
    let mut seed = q_now.clone();
    for j in 0..=lift_samples {
        let s = minimum_jerk(j as f64 / lift_samples as f64);
        let mut pose = world_from_hand_0;
        pose.translation.vector += Vector3::z() * (params.lift_height * s);
        let q = match solve(chain, &(base_from_world * pose), &seed, &ik) {
            Ok(sol) => sol.q,
            Err(IkError::NotConverged { best_q, .. }) => best_q,
            Err(e) => return Err(RobotError::Backend(e.to_string())),
        };
        seed = q.clone();
        lift_path.push(q);
    }
    let z0 = world.world_from_target().translation.vector.z;
    let fingers0 = world.robot.proximal_angles(&world.physics);
    let hand_from_object0 =
        world.robot.world_from_hand(&world.physics).inverse() * world.world_from_target();
    let lift_steps = (params.lift_duration / dt).round() as usize;
    let mut max_rise: f64 = 0.0;
    for k in 1..=lift_steps {
        let u = (k as f64 * dt / 0.01).min(lift_samples as f64);
        let i = (u.floor() as usize).min(lift_samples - 1);
        let q = lerp_vec(&lift_path[i], &lift_path[i + 1], u - i as f64);
        let v = rate(&lift_path[i], &lift_path[i + 1], 0.01);
        world.robot.drive_arm(&mut world.physics, &q, &v);
        grip.drive(&mut world, &targets, &done, params, spread);
        run.step(&mut world, Phase::Lift, None);
        max_rise = max_rise.max(world.world_from_target().translation.vector.z - z0);
    }
    run.begin(Phase::Hold, &world);
    let lifted_q = lift_path[lift_samples].clone();
    let hold_start = world.time;
    while world.time - hold_start < params.hold_duration - 1e-9 {
        world.robot.drive_arm(&mut world.physics, &lifted_q, &still);
        grip.drive(&mut world, &targets, &done, params, spread);
        run.step(&mut world, Phase::Hold, None);
        max_rise = max_rise.max(world.world_from_target().translation.vector.z - z0);
    }
    run.finish(&world);

    // Measure.
    let fingers1 = world.robot.proximal_angles(&world.physics);
    let finger_motion: f64 = fingers0
        .iter()
        .zip(&fingers1)
        .map(|(a, b)| (b - a).abs())
        .sum();
    let hand_from_object1 =
        world.robot.world_from_hand(&world.physics).inverse() * world.world_from_target();
    let held_at_end = hand_touches_target(&world);
    let rise = world.world_from_target().translation.vector.z - z0;
    let half = params.reward.min_rise_fraction * params.lift_height;
    let lift = LiftMeasurement {
        lift_height: params.lift_height,
        object_rise: rise,
        finger_motion,
        slip: (hand_from_object1.translation.vector - hand_from_object0.translation.vector).norm(),
        held_at_end,
        dropped: max_rise >= half && !(held_at_end && rise >= half),
    };
    Ok(TrialOutcome {
        reward: reward(&lift, &params.reward),
        lift,
        abort: None,
        stalled: stalled.to_vec(),
        clutter_contacts: contacts.into_contacts(),
        reverse_check: reverse,
        tracking: errors.finish(max_ik_residual),
        phases: run.phases,
        link_names: world.robot.link_names().to_vec(),
        sample_period: params.sample_period,
        samples: run.samples,
        trial_time: world.time,
        wall_time: started.elapsed().as_secs_f64(),
        steps: world.steps,
    })
}

/// Whether any hand link touches the target.
fn hand_touches_target(world: &SimWorld) -> bool {
    world.physics.narrow_phase.contact_pairs().any(|pair| {
        if !pair.has_any_active_contact() {
            return false;
        }
        match (world.owner(pair.collider1), world.owner(pair.collider2)) {
            (Some(Owner::Robot(l)), Some(Owner::Object(o)))
            | (Some(Owner::Object(o)), Some(Owner::Robot(l))) => {
                o == world.target && world.robot.is_hand_link(l)
            }
            _ => false,
        }
    })
}

fn empty_outcome(params: &SimParams, started: Instant) -> TrialOutcome {
    TrialOutcome {
        reward: 0.0,
        lift: LiftMeasurement::nothing(params.lift_height),
        abort: None,
        stalled: vec![false; 3],
        clutter_contacts: Vec::new(),
        reverse_check: None,
        tracking: Tracking::default(),
        phases: Vec::new(),
        link_names: Vec::new(),
        sample_period: params.sample_period,
        samples: Vec::new(),
        trial_time: 0.0,
        wall_time: started.elapsed().as_secs_f64(),
        steps: 0,
    }
}

/// The hand's grip once fingers stop: a stopped finger keeps squeezing with its drive torque
/// and may close further, but resists opening with the holding torque (a worm gear does not
/// backdrive), ratcheting on the most closed angle it has reached.
#[derive(Default)]
struct Grip {
    most_closed: [Option<f64>; 3],
}

impl Grip {
    /// Motor targets and torque limits for fingers at `angles` whose closing targets are
    /// `targets`; fingers with `done[f]` hold.
    fn command(
        &mut self,
        angles: &[f64; 3],
        targets: &[f64; 3],
        done: &[bool; 3],
        params: &SimParams,
    ) -> ([f64; 3], [f64; 3]) {
        let mut t = *targets;
        let mut torques = [params.finger_max_torque; 3];
        for f in 0..3 {
            if !done[f] {
                continue;
            }
            let held = self.most_closed[f].get_or_insert(angles[f]);
            *held = held.max(angles[f]);
            if angles[f] < *held - 0.005 {
                // Pushed open: the gear holds.
                t[f] = *held;
                torques[f] = params.finger_holding_torque;
            } else {
                t[f] = *held + params.squeeze;
            }
        }
        (t, torques)
    }
}

impl Grip {
    /// Commands the fingers of `world` as [`Grip::command`] says.
    fn drive(
        &mut self,
        world: &mut SimWorld,
        targets: &[f64; 3],
        done: &[bool; 3],
        params: &SimParams,
        spread: f64,
    ) {
        let angles = world.robot.proximal_angles(&world.physics);
        let (t, torques) = self.command(&angles, targets, done, params);
        world
            .robot
            .drive_fingers_with(&mut world.physics, &t, Some(&torques), spread);
    }
}

/// Phase bookkeeping and trajectory samples.
struct Run {
    phases: Vec<PhaseSpan>,
    samples: Vec<TrialSample>,
    period: f64,
    next_sample: f64,
}

impl Run {
    fn new(world: &SimWorld, period: f64) -> Self {
        Self {
            phases: Vec::new(),
            samples: Vec::new(),
            period,
            next_sample: world.time,
        }
    }

    fn begin(&mut self, phase: Phase, world: &SimWorld) {
        if let Some(last) = self.phases.last_mut() {
            last.end = world.time;
        }
        self.phases.push(PhaseSpan {
            phase,
            start: world.time,
            end: world.time,
        });
        if self.samples.is_empty() {
            self.sample(world, phase);
        }
    }

    fn finish(&mut self, world: &SimWorld) {
        if let Some(last) = self.phases.last_mut() {
            last.end = world.time;
        }
    }

    fn step(&mut self, world: &mut SimWorld, phase: Phase, contacts: Option<&mut ContactLog>) {
        world.step();
        if let Some(log) = contacts {
            log.record(world);
        }
        if world.time + 1e-9 >= self.next_sample {
            self.sample(world, phase);
        }
    }

    fn sample(&mut self, world: &SimWorld, phase: Phase) {
        let physics = &world.physics;
        let mut fingers = vec![world.robot.spread_angle(physics)];
        fingers.extend(world.robot.proximal_angles(physics));
        self.samples.push(TrialSample {
            time: world.time,
            phase,
            arm: world.robot.arm_angles(physics),
            fingers,
            world_from_hand: world.robot.world_from_hand(physics),
            world_from_object: world.world_from_target(),
            world_from_links: world.robot.world_from_links(physics),
            world_from_objects: (0..world.objects.len())
                .map(|i| world.world_from_object(i))
                .collect(),
        });
        self.next_sample = world.time + self.period;
    }
}

/// Planned-versus-actual palm pose errors during the reach.
#[derive(Default)]
struct Errors {
    max_position: f64,
    sum_squares: f64,
    count: usize,
    max_orientation: f64,
}

impl Errors {
    fn add(&mut self, planned: &Isometry3<f64>, actual: &Isometry3<f64>) {
        let e = (planned.translation.vector - actual.translation.vector).norm();
        self.max_position = self.max_position.max(e);
        self.sum_squares += e * e;
        self.count += 1;
        self.max_orientation = self
            .max_orientation
            .max(planned.rotation.angle_to(&actual.rotation));
    }

    fn finish(self, max_ik_residual: f64) -> Tracking {
        Tracking {
            max_position_error: self.max_position,
            rms_position_error: (self.sum_squares / self.count.max(1) as f64).sqrt(),
            max_orientation_error: self.max_orientation,
            max_ik_residual,
        }
    }
}

/// The interval `[times[i], times[i + 1]]` holding `t` and the fraction of the way through it.
fn bracket(times: &[f64], t: f64) -> (usize, f64) {
    let last = times.len() - 2;
    let i = times
        .partition_point(|x| *x <= t)
        .saturating_sub(1)
        .min(last);
    let s = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
    (i, s)
}

fn lerp_vec(a: &[f64], b: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
}

/// The joint velocities that move from `a` to `b` in `dt`.
fn rate(a: &[f64], b: &[f64], dt: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| (y - x) / dt).collect()
}

fn fingers_of(angles: &[f64]) -> [f64; 3] {
    [angles[0], angles[1], angles[2]]
}

/// The minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ on [0, 1].
fn minimum_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bracket_finds_the_interval_and_fraction() {
        let times = [0.0, 0.01, 0.02, 0.03];
        assert_eq!(bracket(&times, 0.0), (0, 0.0));
        let (i, s) = bracket(&times, 0.015);
        assert_eq!(i, 1);
        assert!((s - 0.5).abs() < 1e-9);
        assert_eq!(bracket(&times, 0.05), (2, 1.0));
    }

    #[test]
    fn minimum_jerk_runs_from_zero_to_one_smoothly() {
        assert_eq!(minimum_jerk(0.0), 0.0);
        assert_eq!(minimum_jerk(1.0), 1.0);
        assert!((minimum_jerk(0.5) - 0.5).abs() < 1e-12);
    }
}
