//! The remote backend: a [`Robot`] whose scene and arm are behind a driver speaking the driver
//! protocol. The server plans, solves the reach into joint set-points and checks them
//! ([`crate::robot::safety`]) before it streams them; the driver moves, closes, lifts, holds and
//! measures. A lost connection is re-made at the next trial's reset, never inside a trial.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use nalgebra::Isometry3;

use super::drivers::Drivers;
use super::link::{Link, LinkParams};
use super::protocol::{
    DriverMessage, ExecuteMsg, HandPathMsg, Hello, Observed, PoseMsg, ServerMessage, Setpoint,
};
use crate::motion::Plan;
use crate::robot::ik::home_posture;
use crate::robot::interface::{GraspAttempt, Robot, RobotError, RobotKind, SceneObservation};
use crate::robot::model::RobotModel;
use crate::robot::reach::{ReachTolerance, ik_params, joint_path, unreachable_outcome};
use crate::robot::safety::{JointSafety, ReachMotion, SafetyLimits, SafetyParams};
use crate::robot::timing::{TimedReach, fit_reach};
use crate::robot::trial::TrialOutcome;
use crate::scene::Scene;

/// How the remote backend talks to its driver. Every field has a default.
#[derive(Debug, Clone, PartialEq)]
pub struct RemoteParams {
    /// Connection and watchdog timing ([`LinkParams::default`]).
    pub link: LinkParams,
    /// Longest wait for `ready` after `reset`, s (default `60`).
    pub reset_timeout: f64,
    /// Longest wait for the `observation`, s (default `60`).
    pub observe_timeout: f64,
    /// Longest wait for an `ack` or the `result`, s (default `300`: a real trial's reach, close,
    /// lift and hold; the silence watchdog ends a dead driver's trial long before).
    pub execute_timeout: f64,
    /// Set-points per `setpoints` chunk (default `50`).
    pub chunk: usize,
    /// Chunks sent ahead of their acknowledgements (default `4`).
    pub window: usize,
    /// How close every reach sample must be solved (default as the simulator's: 5 mm, 0.05 rad).
    pub reach: ReachTolerance,
    /// The server's own safety settings, narrowed by the driver's hello (default
    /// [`SafetyParams::positions_only`]: the scene URDF's joint ranges and the scene's
    /// workspace, speeds and accelerations as the driver declares them).
    pub safety: SafetyParams,
    /// Period of the `samples` of an unreachable trial's outcome, s (default `0.02`).
    pub sample_period: f64,
}

impl Default for RemoteParams {
    fn default() -> Self {
        Self {
            link: LinkParams::default(),
            reset_timeout: 60.0,
            observe_timeout: 60.0,
            execute_timeout: 300.0,
            chunk: 50,
            window: 4,
            reach: ReachTolerance {
                position: 0.005,
                orientation: 0.05,
            },
            safety: SafetyParams::positions_only(),
            sample_period: 0.02,
        }
    }
}

/// A robot behind a driver at a `ws://` URL.
pub struct RemoteRobot {
    url: String,
    scene: Scene,
    model: RobotModel,
    safety: SafetyLimits,
    params: RemoteParams,
    drivers: Arc<Drivers>,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    link: Option<Arc<Link>>,
    trials: u64,
}

impl RemoteRobot {
    /// A remote robot in `scene` (whose `robot.urdf` the driver's robot must match) behind the
    /// driver at `url`; it connects at the first reset. Its links are registered in `drivers`.
    pub fn new(
        url: &str,
        scene: Scene,
        params: RemoteParams,
        drivers: Arc<Drivers>,
    ) -> Result<Self, RobotError> {
        check_url(url).map_err(RobotError::Backend)?;
        let model = RobotModel::of_scene(&scene)?;
        let safety = SafetyLimits::new(model.arm(), &scene, &params.safety);
        Ok(Self {
            url: url.to_owned(),
            scene,
            model,
            safety,
            params,
            drivers,
            state: Mutex::new(State::default()),
        })
    }

    /// The driver's URL.
    pub fn url(&self) -> &str {
        &self.url
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The live link, connecting anew when there is none or it was lost and `reconnect` is set.
    fn link(&self, reconnect: bool) -> Result<Arc<Link>, RobotError> {
        let mut state = self.lock();
        if let Some(link) = state.link.as_ref().filter(|l| l.is_alive()) {
            return Ok(link.clone());
        }
        if !reconnect {
            return Err(RobotError::Fault(format!(
                "the connection to the driver at {} was lost",
                self.url
            )));
        }
        let link = Link::connect(&self.url, &self.params.link, |h| self.check_hello(h))
            .map_err(RobotError::Fault)?;
        let link = Arc::new(link);
        tracing::info!(driver = %self.url, robot = %link.hello().robot, "driver connected");
        self.drivers.register(&link);
        state.link = Some(link.clone());
        Ok(link)
    }

    /// Whether the driver's robot is the scene's: the same arm joints in the same order, a
    /// usable URDF, a rest posture within the limits, sensible rates.
    fn check_hello(&self, h: &Hello) -> Result<(), String> {
        let ours = self.model.arm().joint_names();
        let theirs: Vec<&str> = h.arm_joints.iter().map(|j| j.name.as_str()).collect();
        if ours != theirs {
            return Err(format!(
                "the driver's arm has joints {theirs:?}; the scene's robot has {ours:?}"
            ));
        }
        let urdf = urdf_rs::read_from_string(&h.urdf)
            .map_err(|e| format!("the driver's URDF does not parse: {e}"))?;
        let model = RobotModel::from_urdf(urdf)
            .map_err(|e| format!("the driver's URDF is not a usable robot: {e}"))?;
        if model.arm().joint_names() != ours {
            return Err("the driver's URDF and its arm_joints name different joints".into());
        }
        if !(h.setpoint_rate > 0.0 && h.setpoint_rate <= 1000.0) {
            return Err(format!(
                "setpoint_rate {} Hz is not in (0, 1000]",
                h.setpoint_rate
            ));
        }
        if !(h.heartbeat_period > 0.0 && h.heartbeat_period < self.params.link.silence_timeout) {
            return Err(format!(
                "heartbeat_period {} s must be positive and below the server's watchdog of {} s",
                h.heartbeat_period, self.params.link.silence_timeout
            ));
        }
        if !(h.lift_height.is_finite() && h.lift_height >= 0.0) {
            return Err(format!("lift_height {} m is not ≥ 0", h.lift_height));
        }
        let limits = self.limits(h);
        if h.home.len() != ours.len()
            || h.home
                .iter()
                .zip(limits.joints())
                .any(|(q, l)| !(l.lower..=l.upper).contains(q))
        {
            return Err(format!(
                "the driver's home posture {:?} is not within the arm's limits",
                h.home
            ));
        }
        Ok(())
    }

    /// The server's limits narrowed by what the driver declared.
    fn limits(&self, h: &Hello) -> SafetyLimits {
        let theirs: Vec<JointSafety> = h.arm_joints.iter().map(JointSafety::from).collect();
        self.safety.narrowed(&theirs)
    }

    fn home(&self) -> Vec<f64> {
        self.lock()
            .link
            .as_ref()
            .map_or_else(home_posture, |l| l.hello().home.clone())
    }

    /// Sends `request` and waits for the answer `pick` accepts; a `stopped` or an `error` ends
    /// the wait with a fault.
    fn exchange<T>(
        &self,
        link: &Link,
        request: ServerMessage,
        timeout: f64,
        what: &str,
        mut pick: impl FnMut(DriverMessage) -> Option<T>,
    ) -> Result<T, RobotError> {
        link.drain().map_err(RobotError::Fault)?;
        link.send(request).map_err(RobotError::Fault)?;
        let deadline = Instant::now() + Duration::from_secs_f64(timeout);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let m = link
                .recv(left)
                .map_err(|e| RobotError::Fault(format!("{what}: {e}")))?;
            if let Some(fault) = fault_of(&m) {
                return Err(RobotError::Fault(format!("{what}: {fault}")));
            }
            if let Some(t) = pick(m) {
                return Ok(t);
            }
        }
    }

    /// Streams the set-points in chunks with at most `window` unacknowledged, then waits for the
    /// result.
    fn stream(
        &self,
        link: &Link,
        header: ExecuteMsg,
        points: Vec<Setpoint>,
    ) -> Result<TrialOutcome, RobotError> {
        let trial = header.trial;
        let timeout = Duration::from_secs_f64(self.params.execute_timeout);
        link.drain().map_err(RobotError::Fault)?;
        link.send(ServerMessage::Execute(header))
            .map_err(RobotError::Fault)?;
        let chunks: Vec<&[Setpoint]> = points.chunks(self.params.chunk.max(1)).collect();
        let mut sent = 0;
        let mut acked = 0;
        let fault = |e: String| RobotError::Fault(format!("executing: {e}"));
        loop {
            while sent < chunks.len() && sent - acked < self.params.window.max(1) {
                link.send(ServerMessage::Setpoints {
                    trial,
                    seq: sent as u64,
                    points: chunks[sent].to_vec(),
                    last: sent + 1 == chunks.len(),
                })
                .map_err(fault)?;
                sent += 1;
            }
            let m = link.recv(timeout).map_err(fault)?;
            if let Some(f) = fault_of(&m) {
                return Err(fault(f));
            }
            match m {
                DriverMessage::Ack { trial: t, seq } if t == trial && seq == acked as u64 => {
                    acked += 1;
                }
                DriverMessage::Ack { trial: t, seq } => {
                    return Err(fault(format!(
                        "the driver acknowledged chunk {seq} of trial {t}; expected chunk {acked} of trial {trial}"
                    )));
                }
                DriverMessage::Result { trial: t, outcome } if t == trial => {
                    if acked < chunks.len() {
                        return Err(fault(format!(
                            "the driver sent a result after {acked} of {} chunks",
                            chunks.len()
                        )));
                    }
                    check_outcome(&outcome).map_err(fault)?;
                    return Ok(*outcome);
                }
                other => {
                    return Err(fault(format!(
                        "unexpected message during a motion: {}",
                        other.to_text()
                    )));
                }
            }
        }
    }
}

/// The fault a `stopped` or `error` message reports.
fn fault_of(m: &DriverMessage) -> Option<String> {
    match m {
        DriverMessage::Stopped { reason } => Some(format!("the arm was stopped: {reason}")),
        DriverMessage::Error { message, .. } => Some(format!("the driver reported: {message}")),
        _ => None,
    }
}

/// Whether `url` is a `ws://HOST:PORT[/PATH]` URL; the error names the field.
pub fn check_url(url: &str) -> Result<(), String> {
    let rest = url
        .strip_prefix("ws://")
        .ok_or_else(|| format!("driver: {url:?} is not a ws://HOST:PORT URL"))?;
    let host_port = rest.split('/').next().unwrap_or_default();
    match host_port.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(()),
        _ => Err(format!("driver: {url:?} is not a ws://HOST:PORT URL")),
    }
}

/// The checks a driver's outcome must pass before the learner may be told its reward. An
/// outcome that awaits the operator has no reward to check (the session asks for it).
fn check_outcome(o: &TrialOutcome) -> Result<(), String> {
    if o.awaits_operator {
        return Ok(());
    }
    if !(o.reward.is_finite() && (0.0..=1.0).contains(&o.reward)) {
        return Err(format!("the driver's reward {} is not in [0, 1]", o.reward));
    }
    Ok(())
}

fn plan_shape(plan: &Plan, name: &str) -> Result<(), RobotError> {
    let n = plan.times.len();
    if n < 2
        || plan.world_from_hand.len() != n
        || plan.finger_angles.len() != n
        || plan.finger_angles.iter().any(|f| f.len() != 3)
    {
        return Err(RobotError::InvalidPlan(format!(
            "{name}: {n} times, {} poses, {} finger samples of 3 angles needed",
            plan.world_from_hand.len(),
            plan.finger_angles.len()
        )));
    }
    Ok(())
}

fn hand_path(plan: &Plan) -> HandPathMsg {
    HandPathMsg {
        times: plan.times.clone(),
        world_from_hand: plan.world_from_hand.iter().map(PoseMsg::of).collect(),
        fingers: plan
            .finger_angles
            .iter()
            .map(|f| [f[0], f[1], f[2]])
            .collect(),
        spread: plan.spread,
    }
}

impl Robot for RemoteRobot {
    fn kind(&self) -> RobotKind {
        RobotKind::Remote
    }

    fn world_from_hand_rest(&self) -> Isometry3<f64> {
        self.scene.world_from_robot_base() * self.model.arm().base_from_hand(&self.home())
    }

    fn observe(&self) -> Result<SceneObservation, RobotError> {
        let link = self.link(false)?;
        let msg = self.exchange(
            &link,
            ServerMessage::Observe,
            self.params.observe_timeout,
            "observing",
            |m| match m {
                DriverMessage::Observation(o) => Some(o),
                _ => None,
            },
        )?;
        let observed = msg
            .observation()
            .map_err(|e| RobotError::Fault(format!("the driver's observation: {e}")))?;
        match observed {
            Observed::Estimated(o) => Ok(o),
            // Raw ECVDs: the pose is estimated here, as the simulator's cameras' are.
            Observed::Raw(cloud_in_world) => {
                crate::robot::scene_estimate::estimate_scene(&self.scene, cloud_in_world)
            }
        }
    }

    fn execute(&self, attempt: &GraspAttempt) -> Result<TrialOutcome, RobotError> {
        let started = Instant::now();
        let plan = &attempt.plan;
        plan_shape(plan, "plan")?;
        if let Some(p) = &attempt.unreactive_plan {
            plan_shape(p, "unreactive_plan")?;
        }
        let link = self.link(false)?;
        let hello = link.hello().clone();
        let home = hello.home.clone();
        let base_from_world = self.scene.world_from_robot_base().inverse();
        let reach = match joint_path(
            self.model.arm(),
            &base_from_world,
            &plan.world_from_hand,
            &home,
            &ik_params(&home),
            self.params.reach,
        ) {
            Ok(path) => path,
            // As in simulation: a reach out of the arm's workspace scores 0 without moving.
            Err(out) => {
                return Ok(unreachable_outcome(
                    hello.lift_height,
                    self.params.sample_period,
                    out,
                    None,
                    started,
                ));
            }
        };
        // At the driver's rate, slowed down to the limits both sides allow when it would move
        // faster (a reach within them is sent as planned), then checked.
        let limits = self.limits(&hello);
        let timed = fit_reach(&limits, plan, &reach, &home, hello.setpoint_rate);
        let TimedReach {
            times,
            arm,
            fingers,
            ..
        } = timed;
        limits.check(&ReachMotion {
            times: &times,
            arm: &arm,
            start: &home,
            world_from_base: self.scene.world_from_robot_base(),
            chain: self.model.arm(),
            lift_height: hello.lift_height,
        })?;
        let t0 = times[0];
        let points: Vec<Setpoint> = times
            .iter()
            .zip(arm)
            .zip(&fingers)
            .map(|((t, arm), f)| Setpoint {
                t: t - t0,
                arm,
                hand: [plan.spread, f[0], f[1], f[2]],
            })
            .collect();
        let trial = {
            let mut state = self.lock();
            state.trials += 1;
            state.trials
        };
        let header = ExecuteMsg {
            trial,
            rate: hello.setpoint_rate,
            count: points.len(),
            unreactive: attempt.unreactive_plan.as_ref().map(hand_path),
        };
        let mut outcome = self.stream(&link, header, points)?;
        outcome.tracking.max_ik_residual = reach.max_residual;
        outcome.wall_time = started.elapsed().as_secs_f64();
        Ok(outcome)
    }

    fn reset(&self, seed: u64) -> Result<(), RobotError> {
        let link = self.link(true)?;
        self.exchange(
            &link,
            ServerMessage::Reset { seed },
            self.params.reset_timeout,
            "resetting",
            |m| matches!(m, DriverMessage::Ready { seed: s } if s == seed).then_some(()),
        )
    }

    fn robot_model(&self) -> Option<&RobotModel> {
        Some(&self.model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_driver_url_must_be_ws_host_port() {
        assert!(check_url("ws://127.0.0.1:9000").is_ok());
        assert!(check_url("ws://robot.lab:9000/arm").is_ok());
        for bad in ["http://x:1", "ws://x", "ws://:80", "ws://x:99999", "x"] {
            assert!(check_url(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_reward_outside_the_unit_interval_is_refused() {
        let mut o = crate::robot::reach::unreachable_outcome(
            0.12,
            0.02,
            crate::robot::reach::PathError::OutOfReach {
                sample: 0,
                position_error: 1.0,
            },
            None,
            Instant::now(),
        );
        assert!(check_outcome(&o).is_ok());
        o.reward = 1.5;
        assert!(check_outcome(&o).is_err());
        o.reward = f64::NAN;
        assert!(check_outcome(&o).is_err());
        // No measured reward is no reward to refuse: the operator enters it.
        o.awaits_operator = true;
        assert!(check_outcome(&o).is_ok());
    }
}
