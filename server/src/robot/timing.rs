//! Time-parametrisation of a reach: a joint path that would move the arm faster than the limits
//! of the robot it is sent to is slowed down, uniformly, until it fits — before the safety
//! check, which then passes it rather than refusing it.
//!
//! The scaling is uniform: the whole reach (arm and fingers) runs `s` times slower along the
//! same path, so every finite-difference speed falls as `1 / s` and every acceleration as
//! `1 / s²` ([`PeakRates::slowdown`]). It is the simplest time-parametrisation that keeps the
//! path and the preshaping exactly as planned; its price is that the whole reach is as slow as
//! its fastest moment needs (a time-optimal parametrisation would slow only the fast parts).
//! The slowed reach is resampled at the stream's rate, with `s` rounded up so that the last
//! set-point falls on the grasp pose. Where the planned velocity steps (a reach that starts
//! or ends at speed, or a kink between samples), the step keeps its size over one period of the
//! stream, so its finite-difference acceleration falls only as `1 / s`: the fit measures again
//! and slows further by what is left (at most [`FIT_ROUNDS`] times).
//!
//! A reach already within the limits is returned exactly as given (the same set-points at the
//! same times), so results earned with it do not move.

use nalgebra::Isometry3;

use super::reach::{JointPath, resample};
use super::safety::SafetyLimits;
use crate::motion::Plan;

/// How many times [`fit_reach`] measures a slowed reach and slows it further.
pub const FIT_ROUNDS: usize = 8;

/// Relative margin the slowdown keeps below the limits, so that rounding in the times does not
/// put a peak an ulp above its limit (`1e-6`).
const MARGIN: f64 = 1e-6;

/// A reach timed for one robot: set-points at its stream rate, within its speed and
/// acceleration limits when [`fit_reach`] could make it so.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedReach {
    /// Set-point times, s, from the plan's first time.
    pub times: Vec<f64>,
    /// Arm joint angles per set-point, rad.
    pub arm: Vec<Vec<f64>>,
    /// Proximal finger angles per set-point, rad.
    pub fingers: Vec<Vec<f64>>,
    /// The planned palm pose per set-point, world frame.
    pub world_from_hand: Vec<Isometry3<f64>>,
    /// How many times slower than planned the reach runs (`1`: as planned).
    pub slowdown: f64,
}

impl TimedReach {
    /// The reach's duration, s.
    pub fn duration(&self) -> f64 {
        self.times[self.times.len() - 1] - self.times[0]
    }

    /// `plan` retimed as this reach: its times, hand poses and finger angles replaced by the
    /// set-points' (spread, finger goals and task frame kept).
    pub fn plan(&self, plan: &Plan) -> Plan {
        Plan {
            times: self.times.clone(),
            world_from_hand: self.world_from_hand.clone(),
            finger_angles: self.fingers.clone(),
            duration: self.duration(),
            ..plan.clone()
        }
    }

    /// The arm's set-points as a joint path with `path`'s residual.
    pub fn joint_path(&self, path: &JointPath) -> JointPath {
        JointPath {
            q: self.arm.clone(),
            max_residual: path.max_residual,
        }
    }
}

/// `plan`'s reach (`path.q[k]` at `plan.times[k]`) as set-points at `rate` Hz for an arm at rest
/// at `start`, slowed uniformly until its speeds and accelerations fit `limits` (see the module
/// doc). A reach within the limits at `rate` is returned as [`resample`] gives it — for a plan
/// already at `rate`, the plan itself. A reach that still exceeds them after [`FIT_ROUNDS`]
/// (which would take a path the check refuses anyway, e.g. with a jump) is returned as slowed
/// as it got: the safety check names what is left.
pub fn fit_reach(
    limits: &SafetyLimits,
    plan: &Plan,
    path: &JointPath,
    start: &[f64],
    rate: f64,
) -> TimedReach {
    let (times, arm) = resample(&plan.times, &path.q, rate);
    let peak = limits.peak_rates(&times, &arm, start);
    if peak.within() || !peak.slowdown().is_finite() {
        let (_, fingers) = resample(&plan.times, &plan.finger_angles, rate);
        let world_from_hand = if times == plan.times {
            plan.world_from_hand.clone()
        } else {
            poses_at(plan, &times)
        };
        return TimedReach {
            times,
            arm,
            fingers,
            world_from_hand,
            slowdown: 1.0,
        };
    }
    let mut slowdown = peak.slowdown() * (1.0 + MARGIN);
    let mut timed = stretched(plan, path, rate, slowdown);
    for _ in 1..FIT_ROUNDS {
        let peak = limits.peak_rates(&timed.times, &timed.arm, start);
        if peak.within() {
            break;
        }
        // What is left is the interpolation's: a step in the planned velocity (a reach that
        // starts or ends at speed, a kink) stays a step of the same size over one period at
        // the stream's rate, so its acceleration falls only as `1 / s`.
        let left = peak.speed.max(peak.acceleration).max(1.0);
        slowdown = timed.slowdown * left * (1.0 + MARGIN);
        timed = stretched(plan, path, rate, slowdown);
    }
    timed
}

/// The reach run at least `slowdown` times slower, sampled at `rate` Hz: the slowdown rounded
/// up to a whole number of periods, so the last set-point is the plan's last sample.
fn stretched(plan: &Plan, path: &JointPath, rate: f64, slowdown: f64) -> TimedReach {
    let t0 = plan.times[0];
    let planned = plan.times[plan.times.len() - 1] - t0;
    let periods = (slowdown * planned * rate - 1e-9).ceil().max(1.0) as usize;
    let slowdown = periods as f64 / (planned * rate);
    let times: Vec<f64> = (0..=periods).map(|k| t0 + k as f64 / rate).collect();
    // The planned time each set-point shows, reaching the last sample exactly at the end.
    let planned_at = |k: usize| t0 + planned * (k as f64 / periods as f64);
    let mut arm = Vec::with_capacity(times.len());
    let mut fingers = Vec::with_capacity(times.len());
    let mut world_from_hand = Vec::with_capacity(times.len());
    for k in 0..=periods {
        let (i, s) = bracket(&plan.times, planned_at(k));
        arm.push(lerp(&path.q[i], &path.q[i + 1], s));
        fingers.push(lerp(&plan.finger_angles[i], &plan.finger_angles[i + 1], s));
        world_from_hand.push(plan.world_from_hand[i].lerp_slerp(&plan.world_from_hand[i + 1], s));
    }
    TimedReach {
        times,
        arm,
        fingers,
        world_from_hand,
        slowdown,
    }
}

/// The plan's palm poses at `times`.
fn poses_at(plan: &Plan, times: &[f64]) -> Vec<Isometry3<f64>> {
    times
        .iter()
        .map(|t| {
            let (i, s) = bracket(&plan.times, *t);
            plan.world_from_hand[i].lerp_slerp(&plan.world_from_hand[i + 1], s)
        })
        .collect()
}

/// The interval `[times[i], times[i + 1]]` holding `t` and the fraction of the way through it.
pub(crate) fn bracket(times: &[f64], t: f64) -> (usize, f64) {
    let last = times.len() - 2;
    let i = times
        .partition_point(|x| *x <= t)
        .saturating_sub(1)
        .min(last);
    let s = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
    (i, s)
}

/// The point a fraction `s` of the way from `a` to `b`.
pub(crate) fn lerp(a: &[f64], b: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotModel;
    use crate::robot::ik::home_posture;
    use crate::robot::safety::{ReachMotion, SafetyParams, SafetyViolation, Workspace};
    use crate::scene::{Scene, SceneLibrary, SceneName};

    struct Fixture {
        scene: Scene,
        model: RobotModel,
        limits: SafetyLimits,
    }

    fn fixture() -> Fixture {
        let scene = SceneLibrary::shipped()
            .load(&SceneName::new("wooden-box").unwrap())
            .unwrap()
            .scene;
        let model = RobotModel::of_scene(&scene).unwrap();
        // The real limits, in a workspace box that holds every palm the tests' motions reach.
        let real = SafetyLimits::new(model.arm(), &scene, &SafetyParams::default());
        let everywhere = Workspace {
            lo_in_world: [-10.0; 3],
            hi_in_world: [10.0; 3],
        };
        let limits = SafetyLimits::from_parts(real.joints().to_vec(), everywhere);
        Fixture {
            scene,
            model,
            limits,
        }
    }

    /// A reach of joint `joint` from home by `delta` rad in `duration` s at 100 Hz along a
    /// minimum-jerk profile, with the palm poses of its set-points and fingers closing a little.
    fn reach(f: &Fixture, joint: usize, delta: f64, duration: f64) -> (Plan, JointPath) {
        let home = home_posture();
        let n = (duration * 100.0).round() as usize;
        let times: Vec<f64> = (0..=n).map(|k| k as f64 * 0.01).collect();
        let q: Vec<Vec<f64>> = (0..=n)
            .map(|k| {
                let s = k as f64 / n as f64;
                let s = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
                let mut q = home.clone();
                q[joint] += delta * s;
                q
            })
            .collect();
        let world_from_base = f.scene.world_from_robot_base();
        let plan = Plan {
            world_from_hand: q
                .iter()
                .map(|q| world_from_base * f.model.arm().base_from_hand(q))
                .collect(),
            finger_angles: (0..=n)
                .map(|k| vec![0.3 * k as f64 / n as f64; 3])
                .collect(),
            finger_goals: vec![0.3; 3],
            spread: 0.0,
            world_from_task: nalgebra::Rotation3::identity(),
            duration,
            times,
        };
        let path = JointPath {
            q,
            max_residual: 0.0,
        };
        (plan, path)
    }

    fn check(f: &Fixture, times: &[f64], arm: &[Vec<f64>]) -> Result<(), SafetyViolation> {
        f.limits.check(&ReachMotion {
            times,
            arm,
            start: &home_posture(),
            world_from_base: f.scene.world_from_robot_base(),
            chain: f.model.arm(),
            lift_height: 0.12,
        })
    }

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
    fn a_reach_within_the_limits_is_sent_exactly_as_planned() {
        let f = fixture();
        // j1 (1 rad/s) turned 0.5 rad in 2 s: 0.47 rad/s at most.
        let (plan, path) = reach(&f, 0, 0.5, 2.0);
        let timed = fit_reach(&f.limits, &plan, &path, &home_posture(), 100.0);
        assert_eq!(timed.slowdown, 1.0);
        assert_eq!(timed.times, plan.times);
        assert_eq!(timed.arm, path.q);
        assert_eq!(timed.fingers, plan.finger_angles);
        assert_eq!(timed.world_from_hand, plan.world_from_hand);
        assert_eq!(timed.plan(&plan).times, plan.times);
    }

    #[test]
    fn a_reach_faster_than_the_speed_limit_is_slowed_until_it_passes_the_check() {
        let f = fixture();
        // j1 (1 rad/s) turned 3 rad in 2 s: 1.875 × 3 / 2 = 2.81 rad/s at the middle of the
        // profile.
        let (plan, path) = reach(&f, 0, 3.0, 2.0);
        assert!(matches!(
            check(&f, &plan.times, &path.q),
            Err(SafetyViolation::Velocity { .. })
        ));
        let timed = fit_reach(&f.limits, &plan, &path, &home_posture(), 100.0);
        check(&f, &timed.times, &timed.arm).unwrap();
        // Uniform: about 2.81 × slower, on the planned path, ending on its last sample.
        assert!(
            (2.8125..2.83).contains(&timed.slowdown),
            "{}",
            timed.slowdown
        );
        assert!((timed.duration() - 2.0 * timed.slowdown).abs() < 1e-9);
        assert_eq!(timed.arm.last(), path.q.last());
        assert_eq!(timed.fingers.last(), plan.finger_angles.last());
        assert!(
            timed
                .times
                .windows(2)
                .all(|w| (w[1] - w[0] - 0.01).abs() < 1e-9)
        );
    }

    #[test]
    fn a_reach_beyond_the_acceleration_limit_is_slowed_by_the_square_root() {
        let f = fixture();
        // j5 (6.3 rad/s) turned 0.5 rad in 0.2 s: 5.8 rad/s² · 0.5 / 0.04 ≈ 72 rad/s² peak.
        let (plan, path) = reach(&f, 4, 0.5, 0.2);
        assert!(matches!(
            check(&f, &plan.times, &path.q),
            Err(SafetyViolation::Acceleration { .. })
        ));
        let peak = f.limits.peak_rates(&plan.times, &path.q, &home_posture());
        let timed = fit_reach(&f.limits, &plan, &path, &home_posture(), 100.0);
        check(&f, &timed.times, &timed.arm).unwrap();
        assert!(
            timed.slowdown >= peak.acceleration.sqrt() && timed.slowdown < peak.acceleration,
            "{} for {peak:?}",
            timed.slowdown
        );
    }

    #[test]
    fn a_reach_slowed_for_a_driver_at_another_rate_passes_at_that_rate() {
        let f = fixture();
        let (plan, path) = reach(&f, 0, 2.5, 2.0);
        for rate in [50.0, 125.0, 500.0] {
            let timed = fit_reach(&f.limits, &plan, &path, &home_posture(), rate);
            assert!(timed.slowdown > 1.0);
            assert!(
                timed
                    .times
                    .windows(2)
                    .all(|w| (w[1] - w[0] - 1.0 / rate).abs() < 1e-9)
            );
            check(&f, &timed.times, &timed.arm).unwrap_or_else(|e| panic!("{rate} Hz: {e}"));
        }
    }
}
