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
use crate::robot::model::RobotModel;
use crate::robot::reach::{JointPath, ReachTolerance, ik_params, joint_path, unreachable_outcome};
use crate::robot::reward::{LiftMeasurement, reward};
use crate::robot::safety::{ReachMotion, SafetyLimits};
use crate::robot::timing::{bracket, fit_reach, lerp};
use crate::robot::trial::{Phase, PhaseSpan, ReverseCheck, Tracking, TrialOutcome, TrialSample};
use crate::scene::{Scene, SceneInstance};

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
    /// What every motion is checked against before the arm moves.
    pub safety: &'a SafetyLimits,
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

/// Runs one trial of `attempt` in a fresh world built from `setup`: the reach solved into joint
/// set-points, slowed down to the arm's speed and acceleration limits if it is faster
/// ([`fit_reach`]), and checked against the safety limits (a motion that fails is refused with
/// the reason, nothing moves), then [`run_reach`].
pub fn run(setup: &TrialSetup<'_>, attempt: &GraspAttempt) -> Result<TrialOutcome, RobotError> {
    let started = Instant::now();
    let plan = &attempt.plan;
    check_plan(plan, "plan")?;
    if let Some(p) = &attempt.unreactive_plan {
        check_plan(p, "unreactive_plan")?;
    }
    let ik = reach_ik(setup);
    let reverse = reverse_check_of(setup, attempt.unreactive_plan.as_ref())?;
    let base_from_world = setup.scene.world_from_robot_base().inverse();
    let reach = match joint_path(
        setup.model.arm(),
        &base_from_world,
        &plan.world_from_hand,
        setup.home,
        &ik,
        ReachTolerance::of(setup.params),
    ) {
        Ok(path) => path,
        Err(out) => {
            return Ok(unreachable_outcome(
                setup.params.lift_height,
                setup.params.sample_period,
                out,
                reverse,
                started,
            ));
        }
    };
    // Slowed down to the arm's limits when it would move faster (a reach within them stays as
    // planned), before the safety check of `run_reach`.
    let rate = 1.0 / (plan.times[1] - plan.times[0]);
    let timed = fit_reach(setup.safety, plan, &reach, setup.home, rate);
    run_reach(
        setup,
        &timed.plan(plan),
        &timed.joint_path(&reach),
        reverse,
        started,
    )
}

/// The inverse-kinematics settings of a reach in the simulator: [`ik_params`] with the
/// simulator's continuity rule ([`SimParams::reach_max_joint_step`]).
fn reach_ik(setup: &TrialSetup<'_>) -> IkParams {
    IkParams {
        max_sample_jump: setup.params.reach_max_joint_step,
        ..ik_params(setup.home)
    }
}

/// The reverse check of the unreactive plan, when the attempt carries one.
pub fn reverse_check_of(
    setup: &TrialSetup<'_>,
    unreactive: Option<&Plan>,
) -> Result<Option<ReverseCheck>, RobotError> {
    let ik = reach_ik(setup);
    unreactive
        .map(|p| reverse_check(setup, p, &ik))
        .transpose()
        .map_err(|e: WorldError| RobotError::Backend(e.to_string()))
}

/// Runs a trial whose reach is given as joint set-points (`reach.q[k]` at `plan.times[k]`,
/// with `plan`'s finger angles and spread): the safety check, then settle, reach, close, lift,
/// hold and the measurement. The remote driver enters here with the set-points it received.
pub fn run_reach(
    setup: &TrialSetup<'_>,
    plan: &Plan,
    reach: &JointPath,
    reverse: Option<ReverseCheck>,
    started: Instant,
) -> Result<TrialOutcome, RobotError> {
    check_plan(plan, "plan")?;
    setup.safety.check(&ReachMotion {
        times: &plan.times,
        arm: &reach.q,
        start: setup.home,
        world_from_base: setup.scene.world_from_robot_base(),
        chain: setup.model.arm(),
        lift_height: setup.params.lift_height,
    })?;
    let ik = ik_params(setup.home);
    let mut trial = Trial::new(setup, plan)?;
    trial.settle();
    trial.reach(reach);
    trial.close();
    let start = trial.lift(&ik)?;
    trial.hold(&start);
    let lift = trial.measure(&start);
    Ok(trial.finish(lift, reverse, reach.max_residual, started))
}

/// The state of a running trial: the world, the plan, what has been recorded so far.
struct Trial<'a> {
    setup: &'a TrialSetup<'a>,
    plan: &'a Plan,
    world: SimWorld,
    recorder: Recorder,
    contacts: ContactLog,
    tracking: TrackingErrors,
    grip: Grip,
    /// The highest the object rose above its height at the start of the lift, m.
    max_rise: f64,
    /// The arm's angles at the end of the last phase, rad.
    arm: Vec<f64>,
}

/// What the lift starts from, for the measurement at the end of the hold.
struct LiftStart {
    object_height: f64,
    fingers: [f64; 3],
    hand_from_object: Isometry3<f64>,
    /// The arm's joint angles at the top of the lift, rad.
    lifted: Vec<f64>,
}

impl<'a> Trial<'a> {
    fn new(setup: &'a TrialSetup<'a>, plan: &'a Plan) -> Result<Self, RobotError> {
        let world = SimWorld::build(
            setup.scene,
            setup.instance,
            setup.model,
            setup.home,
            setup.params,
        )
        .map_err(|e| RobotError::Backend(e.to_string()))?;
        let recorder = Recorder::new(&world, setup.params.sample_period);
        Ok(Self {
            setup,
            plan,
            world,
            recorder,
            contacts: ContactLog::default(),
            tracking: TrackingErrors::default(),
            grip: Grip::default(),
            max_rise: 0.0,
            arm: setup.home.to_vec(),
        })
    }

    fn params(&self) -> &'a SimParams {
        self.setup.params
    }

    /// Settle: the objects come to rest while the fingers take their first planned angles.
    fn settle(&mut self) {
        self.recorder.begin(Phase::Settle, &self.world);
        let fingers = fingers_of(&self.plan.finger_angles[0]);
        let still = vec![0.0; self.arm.len()];
        while self.world.time < self.params().settle_time - 1e-9 {
            self.world
                .robot
                .drive_arm(&mut self.world.physics, self.setup.home, &still);
            self.world
                .robot
                .drive_fingers(&mut self.world.physics, &fingers, self.plan.spread);
            self.recorder.step(&mut self.world, Phase::Settle, None);
        }
    }

    /// Reach: joint targets and finger angles interpolated between the plan's samples.
    fn reach(&mut self, path: &JointPath) {
        self.recorder.begin(Phase::Reach, &self.world);
        let plan = self.plan;
        let dt = self.params().dt;
        let plan_end = plan.times[plan.times.len() - 1] - plan.times[0];
        let steps = (plan_end / dt).round() as usize;
        for k in 1..=steps {
            let t = plan.times[0] + k as f64 * dt;
            let (i, s) = bracket(&plan.times, t);
            let q = lerp(&path.q[i], &path.q[i + 1], s);
            let v = rate(
                &path.q[i],
                &path.q[i + 1],
                plan.times[i + 1] - plan.times[i],
            );
            let f = lerp(&plan.finger_angles[i], &plan.finger_angles[i + 1], s);
            self.world.robot.drive_arm(&mut self.world.physics, &q, &v);
            self.world
                .robot
                .drive_fingers(&mut self.world.physics, &fingers_of(&f), plan.spread);
            self.recorder
                .step(&mut self.world, Phase::Reach, Some(&mut self.contacts));
            let planned = plan.world_from_hand[i].lerp_slerp(&plan.world_from_hand[i + 1], s);
            let actual = self.world.robot.world_from_hand(&self.world.physics);
            self.tracking.add(&planned, &actual);
        }
        self.arm = path.q[path.q.len() - 1].clone();
    }

    /// Close: every finger's target advances at the same rate until the finger lags behind it
    /// (the motor is at its torque limit against the object: it stalls) or reaches its limit.
    fn close(&mut self) {
        self.recorder.begin(Phase::Close, &self.world);
        let params = self.params();
        let (_, closed_limit) = self.world.robot.proximal_limits();
        let still = vec![0.0; self.arm.len()];
        let mut targets = self.world.robot.proximal_angles(&self.world.physics);
        let close_start = self.world.time;
        let mut all_done_at = None;
        while self.world.time - close_start < params.close_timeout {
            let angles = self.world.robot.proximal_angles(&self.world.physics);
            for f in 0..3 {
                if self.grip.done[f] {
                    continue;
                }
                if angles[f] >= closed_limit - params.closed_margin {
                    self.grip.done[f] = true;
                } else if targets[f] - angles[f] > params.stall_lag {
                    self.grip.done[f] = true;
                    self.grip.stalled[f] = true;
                    targets[f] = angles[f] + params.squeeze;
                } else {
                    targets[f] += params.close_rate * params.dt;
                }
            }
            self.grip.targets = targets;
            self.world
                .robot
                .drive_arm(&mut self.world.physics, &self.arm, &still);
            self.grip.drive(&mut self.world, params, self.plan.spread);
            self.recorder.step(&mut self.world, Phase::Close, None);
            if self.grip.done.iter().all(|d| *d) {
                let at = *all_done_at.get_or_insert(self.world.time);
                if self.world.time - at >= params.close_settle {
                    break;
                }
            }
        }
    }

    /// Lift: the palm rises straight up with a minimum-jerk profile; returns what the
    /// measurement compares the end of the hold with.
    fn lift(&mut self, ik: &IkParams) -> Result<LiftStart, RobotError> {
        self.recorder.begin(Phase::Lift, &self.world);
        let params = self.params();
        let path = self.lift_path(ik)?;
        let start = LiftStart {
            object_height: self.world.world_from_target().translation.vector.z,
            fingers: self.world.robot.proximal_angles(&self.world.physics),
            hand_from_object: self.hand_from_object(),
            lifted: path[path.len() - 1].clone(),
        };
        let samples = path.len() - 1;
        let period = params.lift_sample_period;
        let steps = (params.lift_duration / params.dt).round() as usize;
        for k in 1..=steps {
            let u = (k as f64 * params.dt / period).min(samples as f64);
            let i = (u.floor() as usize).min(samples - 1);
            let q = lerp(&path[i], &path[i + 1], u - i as f64);
            let v = rate(&path[i], &path[i + 1], period);
            self.world.robot.drive_arm(&mut self.world.physics, &q, &v);
            self.grip.drive(&mut self.world, params, self.plan.spread);
            self.recorder.step(&mut self.world, Phase::Lift, None);
            self.track_rise(start.object_height);
        }
        self.arm = start.lifted.clone();
        Ok(start)
    }

    /// The lift's joint-space path: the present palm pose raised by the lift height along a
    /// minimum-jerk profile, one inverse-kinematics sample per lift sample period.
    fn lift_path(&self, ik: &IkParams) -> Result<Vec<Vec<f64>>, RobotError> {
        let params = self.params();
        let chain = self.setup.model.arm();
        let world_from_base = self.setup.scene.world_from_robot_base();
        let base_from_world = world_from_base.inverse();
        let q_now = self.world.robot.arm_angles(&self.world.physics);
        let world_from_hand_0 = world_from_base * chain.base_from_hand(&q_now);
        let samples = (params.lift_duration / params.lift_sample_period)
            .ceil()
            .max(1.0) as usize;
        let mut path = Vec::with_capacity(samples + 1);
        let mut seed = q_now;
        for j in 0..=samples {
            let s = minimum_jerk(j as f64 / samples as f64);
            let mut pose = world_from_hand_0;
            pose.translation.vector += Vector3::z() * (params.lift_height * s);
            let q = match solve(chain, &(base_from_world * pose), &seed, ik) {
                Ok(sol) => sol.q,
                Err(IkError::NotConverged { best_q, .. }) => best_q,
                Err(e) => return Err(RobotError::Backend(e.to_string())),
            };
            seed = q.clone();
            path.push(q);
        }
        Ok(path)
    }

    /// Hold: the hand keeps the object still in the air.
    fn hold(&mut self, start: &LiftStart) {
        self.recorder.begin(Phase::Hold, &self.world);
        let params = self.params();
        let still = vec![0.0; self.arm.len()];
        let hold_start = self.world.time;
        while self.world.time - hold_start < params.hold_duration - 1e-9 {
            self.world
                .robot
                .drive_arm(&mut self.world.physics, &self.arm, &still);
            self.grip.drive(&mut self.world, params, self.plan.spread);
            self.recorder.step(&mut self.world, Phase::Hold, None);
            self.track_rise(start.object_height);
        }
        self.recorder.finish(&self.world);
    }

    fn track_rise(&mut self, object_height: f64) {
        let rise = self.world.world_from_target().translation.vector.z - object_height;
        self.max_rise = self.max_rise.max(rise);
    }

    fn hand_from_object(&self) -> Isometry3<f64> {
        self.world
            .robot
            .world_from_hand(&self.world.physics)
            .inverse()
            * self.world.world_from_target()
    }

    /// What the reward is computed from: the object's rise, the fingers' motion and the slip
    /// since `start`, and whether the hand still holds the object.
    fn measure(&self, start: &LiftStart) -> LiftMeasurement {
        let params = self.params();
        let fingers = self.world.robot.proximal_angles(&self.world.physics);
        let finger_motion: f64 = start
            .fingers
            .iter()
            .zip(&fingers)
            .map(|(a, b)| (b - a).abs())
            .sum();
        let held_at_end = hand_touches_target(&self.world);
        let rise = self.world.world_from_target().translation.vector.z - start.object_height;
        let half = params.reward.min_rise_fraction * params.lift_height;
        let slip =
            self.hand_from_object().translation.vector - start.hand_from_object.translation.vector;
        LiftMeasurement {
            lift_height: params.lift_height,
            object_rise: rise,
            finger_motion,
            slip: slip.norm(),
            held_at_end,
            dropped: self.max_rise >= half && !(held_at_end && rise >= half),
        }
    }

    fn finish(
        self,
        lift: LiftMeasurement,
        reverse: Option<ReverseCheck>,
        max_ik_residual: f64,
        started: Instant,
    ) -> TrialOutcome {
        let params = self.params();
        let (clutter_contacts, reach_touch) = self.contacts.finish();
        TrialOutcome {
            reward: reward(&lift, &params.reward),
            lift,
            abort: None,
            stalled: self.grip.stalled.to_vec(),
            clutter_contacts,
            reach_touch,
            reverse_check: reverse,
            tracking: self.tracking.finish(max_ik_residual),
            phases: self.recorder.phases,
            link_names: self.world.robot.link_names().to_vec(),
            sample_period: params.sample_period,
            samples: self.recorder.samples,
            trial_time: self.world.time,
            wall_time: started.elapsed().as_secs_f64(),
            awaits_operator: false,
            steps: self.world.steps,
        }
    }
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

/// The hand's grip from the close on: fingers still closing follow their targets; a stopped
/// finger keeps squeezing with its drive torque and may close further, but resists opening with
/// the holding torque (a worm gear does not backdrive), ratcheting on the most closed angle it
/// has reached.
#[derive(Default)]
struct Grip {
    /// Each finger's closing target, rad.
    targets: [f64; 3],
    /// Whether each finger has stopped (stalled or closed to its limit).
    done: [bool; 3],
    /// Whether each finger stalled on contact.
    stalled: [bool; 3],
    /// The most closed angle each stopped finger has reached, rad: its gear's ratchet.
    most_closed: [Option<f64>; 3],
}

impl Grip {
    /// Motor targets for fingers at `angles`, and how far each may open (the ratchets).
    ///
    /// The BH8's worm gears do not backdrive: once a finger has stopped, another finger pushing
    /// the object against it cannot open it, while its motor keeps squeezing at the torque limit
    /// and closes it further if the object slips. A motor that merely held its angle would
    /// yield by stiffness × deflection (30 N m/rad lets two fingers push the third open by
    /// 0.1 rad), and that yield, not the grasp, would decide the reward.
    fn command(&mut self, angles: &[f64; 3], params: &SimParams) -> ([f64; 3], [Option<f64>; 3]) {
        let mut t = self.targets;
        for f in 0..3 {
            if !self.done[f] {
                continue;
            }
            let held = self.most_closed[f].get_or_insert(angles[f]);
            *held = held.max(angles[f]);
            t[f] = *held + params.squeeze;
        }
        (t, self.most_closed)
    }

    /// Commands the fingers of `world` as [`Grip::command`] says.
    fn drive(&mut self, world: &mut SimWorld, params: &SimParams, spread: f64) {
        let angles = world.robot.proximal_angles(&world.physics);
        let (t, floors) = self.command(&angles, params);
        world.robot.set_proximal_floors(&mut world.physics, &floors);
        world.robot.drive_fingers(&mut world.physics, &t, spread);
    }
}

/// Phase bookkeeping (simulated and wall-clock spans) and trajectory samples.
struct Recorder {
    phases: Vec<PhaseSpan>,
    samples: Vec<TrialSample>,
    period: f64,
    next_sample: f64,
    phase_started: Instant,
}

impl Recorder {
    fn new(world: &SimWorld, period: f64) -> Self {
        Self {
            phases: Vec::new(),
            samples: Vec::new(),
            period,
            next_sample: world.time,
            phase_started: Instant::now(),
        }
    }

    fn end_phase(&mut self, world: &SimWorld) {
        if let Some(last) = self.phases.last_mut() {
            last.end = world.time;
            last.wall_time = self.phase_started.elapsed().as_secs_f64();
        }
    }

    fn begin(&mut self, phase: Phase, world: &SimWorld) {
        self.end_phase(world);
        self.phases.push(PhaseSpan {
            phase,
            start: world.time,
            end: world.time,
            wall_time: 0.0,
        });
        self.phase_started = Instant::now();
        if self.samples.is_empty() {
            self.sample(world, phase);
        }
    }

    fn finish(&mut self, world: &SimWorld) {
        self.end_phase(world);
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
struct TrackingErrors {
    max_position: f64,
    sum_squares: f64,
    count: usize,
    max_orientation: f64,
}

impl TrackingErrors {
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
    fn minimum_jerk_runs_from_zero_to_one_smoothly() {
        assert_eq!(minimum_jerk(0.0), 0.0);
        assert_eq!(minimum_jerk(1.0), 1.0);
        assert!((minimum_jerk(0.5) - 0.5).abs() < 1e-12);
    }
}
