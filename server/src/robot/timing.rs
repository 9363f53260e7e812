//! Time-parametrisation of a reach: a joint path that would move the arm faster than the limits
//! of the robot it is sent to is slowed down until it fits — before the safety check, which
//! then passes it rather than refusing it. The path (arm, palm and the fingers' preshaping along
//! it) stays exactly as planned; only when each point of it is reached changes.
//!
//! Two timings are tried, and the shorter that fits is sent:
//! - **Uniform**: the whole reach runs `s` times slower, so every finite-difference speed falls
//!   as `1 / s` and every acceleration as `1 / s²` ([`PeakRates::slowdown`]); the whole reach is
//!   as slow as its fastest moment needs.
//! - **Along the path** ([`path_profile`]): the time-optimal speed along the path under the
//!   joints' speed and acceleration limits (the classic phase-plane construction: the largest
//!   path speed at each sample that a forward pass at the largest acceleration and a backward
//!   pass at the largest deceleration allow, from rest to rest), computed for limits a little
//!   inside the real ones. It slows only the fast parts, and it leaves the rest pose and arrives
//!   at the grasp at rest, where a planned reach starts and ends at speed.
//!
//! Either is resampled at the stream's rate with its duration rounded up so that the last
//! set-point falls on the grasp pose, then measured by the same finite differences as the
//! check. What the sampling leaves above a limit (a velocity step keeps its size over one
//! period of the stream, so its acceleration falls only as `1 / s`) is taken out by slowing
//! that timing uniformly by what is left (at most [`FIT_ROUNDS`] times).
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
    /// How many times longer than planned the reach takes (`1`: as planned).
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
/// at `start`, slowed until its speeds and accelerations fit `limits`: uniformly or along the
/// path, whichever fitting timing is shorter (see the module doc). A reach within the limits at
/// `rate` is returned as [`resample`] gives it — for a plan already at `rate`, the plan itself.
/// A reach that still exceeds them after [`FIT_ROUNDS`] (which would take a path the check
/// refuses anyway, e.g. with a jump) is returned as slowed as it got: the safety check names
/// what is left.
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
    let planned = plan.times[plan.times.len() - 1] - plan.times[0];
    let uniform = fit_rounds(
        limits,
        start,
        peak.slowdown() * (1.0 + MARGIN),
        planned,
        |slowdown| stretched(plan, path, rate, slowdown),
    );
    let planned_rate = (plan.times.len() - 1) as f64 / planned;
    let along =
        path_profile(limits, &path.q, planned_rate, rate, PROFILE_SHARE).and_then(|times| {
            // The profile's own start: as fast as it is, then slower by what the sampling leaves.
            let first = warped(plan, path, rate, &times, 1.0);
            let peak = limits.peak_rates(&first.times, &first.arm, start);
            let timed = if peak.within() {
                first
            } else {
                let profile = times[times.len() - 1];
                fit_rounds(
                    limits,
                    start,
                    peak.slowdown() * (1.0 + MARGIN),
                    profile,
                    |factor| warped(plan, path, rate, &times, factor),
                )
            };
            limits
                .peak_rates(&timed.times, &timed.arm, start)
                .within()
                .then_some(timed)
        });
    match along {
        Some(a) if a.duration() < uniform.duration() => a,
        _ => uniform,
    }
}

/// Share of each joint's speed and acceleration limit the profile along the path plans with:
/// the rest is room for the sampling at the stream's rate (`0.9`).
const PROFILE_SHARE: f64 = 0.9;

/// `timing(factor)` (a timing `factor` times longer than `base` s, rounded up to whole periods)
/// from `factor` on, slowed further by what is left above the limits, at most [`FIT_ROUNDS`]
/// times; the last one tried. Each round scales the duration the last one actually had, so a
/// factor that rounds to the same number of periods is not tried twice.
fn fit_rounds(
    limits: &SafetyLimits,
    start: &[f64],
    factor: f64,
    base: f64,
    timing: impl Fn(f64) -> TimedReach,
) -> TimedReach {
    let mut timed = timing(factor);
    for _ in 1..FIT_ROUNDS {
        let peak = limits.peak_rates(&timed.times, &timed.arm, start);
        if peak.within() {
            break;
        }
        // What is left is the interpolation's: a step in the velocity (a reach that starts or
        // ends at speed, a kink) stays a step of the same size over one period at the stream's
        // rate, so its acceleration falls only as `1 / s`.
        let left = peak.speed.max(peak.acceleration).max(1.0);
        timed = timing(timed.duration() / base * left * (1.0 + MARGIN));
    }
    timed
}

/// The time-optimal timing of joint path `q` (one sample after the other, linear between them)
/// under `share` of each joint's speed and acceleration limit, from rest to rest, never passing
/// more than `planned_rate` samples a second (the plan's own pace: no part of the reach runs
/// faster than planned) and streamed at `stream_rate` Hz: the time at which each sample is
/// reached, from 0. None for a path of fewer than two samples or one that does not move.
///
/// With the path parameter `s` counted in samples, a joint moves as `q̇ = q′ ṡ` and
/// `q̈ = q′ s̈ + q″ ṡ²`, with `q′` and `q″` the path's central differences at a sample. Writing
/// `x = ṡ²` (so `s̈ = ½ dx/ds`), every joint's limits bound `x` at each sample (speed: `q′² x ≤
/// v²`) and bound `s̈` in an interval that depends on `x`. The path bends at every sample (it is
/// linear between them), and below one sample per period of the stream the whole change of
/// velocity `q″ ṡ` falls into one period: its finite-difference acceleration `|q″| ṡ / h` must
/// stay within the limit too, which caps `ṡ` at `a h / |q″|`. A forward pass from rest takes
/// the largest `s̈` the limits allow at each sample, a backward pass from rest at the end the
/// largest deceleration; the profile is the smaller of the two and of the caps, and each sample
/// follows the one before after `2 / (ṡ_k + ṡ_{k+1})`.
pub fn path_profile(
    limits: &SafetyLimits,
    q: &[Vec<f64>],
    planned_rate: f64,
    stream_rate: f64,
    share: f64,
) -> Option<Vec<f64>> {
    let n = q.len();
    if n < 2 {
        return None;
    }
    if q.windows(2).all(|w| w[0] == w[1]) {
        return None;
    }
    let joints = limits.joints();
    let dof = joints.len().min(q[0].len());
    let h = 1.0 / stream_rate;
    let at = |k: usize, j: usize| q[k.min(n - 1)][j];
    // Central first and second differences per sample (one-sided at the ends).
    let d1 = |k: usize, j: usize| {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        (at(b, j) - at(a, j)) / (b - a) as f64
    };
    let d2 = |k: usize, j: usize| {
        if k == 0 || k == n - 1 {
            0.0
        } else {
            at(k + 1, j) - 2.0 * at(k, j) + at(k - 1, j)
        }
    };
    // The largest x = ṡ² each sample allows on its own.
    let cap: Vec<f64> = (0..n)
        .map(|k| {
            (0..dof)
                .map(|j| {
                    let (v, a) = (share * joints[j].velocity, share * joints[j].acceleration);
                    let (p, c) = (d1(k, j).abs(), d2(k, j).abs());
                    let speed = if p > 0.0 { v / p } else { f64::INFINITY };
                    let bend = if c > 0.0 {
                        if a * h * h <= c {
                            a * h / c
                        } else {
                            (a / c).sqrt()
                        }
                    } else {
                        f64::INFINITY
                    };
                    speed.min(bend)
                })
                .fold(planned_rate, f64::min)
                .powi(2)
        })
        .collect();
    // The interval of s̈ the limits allow at sample k moving at x.
    let accel_range = |k: usize, x: f64| -> (f64, f64) {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (j, joint) in joints.iter().enumerate().take(dof) {
            let a = share * joint.acceleration;
            let (p, c) = (d1(k, j), d2(k, j));
            if p.abs() < 1e-12 {
                continue;
            }
            // −a ≤ p s̈ + c x ≤ a.
            let (u1, u2) = ((-a - c * x) / p, (a - c * x) / p);
            lo = lo.max(u1.min(u2));
            hi = hi.min(u1.max(u2));
        }
        (lo, hi)
    };
    let mut x = vec![0.0; n];
    for k in 0..n - 1 {
        let (_, hi) = accel_range(k, x[k]);
        x[k + 1] = (x[k] + 2.0 * hi.max(0.0)).min(cap[k + 1]);
    }
    x[n - 1] = 0.0;
    for k in (0..n - 1).rev() {
        let (lo, _) = accel_range(k + 1, x[k + 1]);
        x[k] = x[k].min(x[k + 1] - 2.0 * lo.min(0.0));
    }
    let mut times = Vec::with_capacity(n);
    times.push(0.0);
    for k in 0..n - 1 {
        let speed = x[k].max(0.0).sqrt() + x[k + 1].max(0.0).sqrt();
        if speed <= 0.0 || !speed.is_finite() {
            return None;
        }
        times.push(times[k] + 2.0 / speed);
    }
    Some(times)
}

/// The reach with its samples reached at `sample_times` (from 0, one per sample of `plan`)
/// stretched by `factor`, sampled at `rate` Hz: the duration rounded up to a whole number of
/// periods, so the last set-point is the plan's last sample.
fn warped(
    plan: &Plan,
    path: &JointPath,
    rate: f64,
    sample_times: &[f64],
    factor: f64,
) -> TimedReach {
    let t0 = plan.times[0];
    let planned = plan.times[plan.times.len() - 1] - t0;
    let profile = sample_times[sample_times.len() - 1];
    let periods = (factor * profile * rate - 1e-9).ceil().max(1.0) as usize;
    let scale = periods as f64 / rate / profile;
    let times: Vec<f64> = (0..=periods).map(|k| t0 + k as f64 / rate).collect();
    let mut arm = Vec::with_capacity(times.len());
    let mut fingers = Vec::with_capacity(times.len());
    let mut world_from_hand = Vec::with_capacity(times.len());
    for k in 0..=periods {
        let at = (k as f64 / rate / scale).min(profile);
        let (i, s) = bracket(sample_times, at);
        arm.push(lerp(&path.q[i], &path.q[i + 1], s));
        fingers.push(lerp(&plan.finger_angles[i], &plan.finger_angles[i + 1], s));
        world_from_hand.push(plan.world_from_hand[i].lerp_slerp(&plan.world_from_hand[i + 1], s));
    }
    TimedReach {
        times,
        arm,
        fingers,
        world_from_hand,
        slowdown: periods as f64 / rate / planned,
    }
}

/// The reach run at least `slowdown` times slower, sampled at `rate` Hz: the slowdown rounded
/// up to a whole number of periods, so the last set-point is the plan's last sample.
fn stretched(plan: &Plan, path: &JointPath, rate: f64, slowdown: f64) -> TimedReach {
    let as_planned: Vec<f64> = plan.times.iter().map(|t| t - plan.times[0]).collect();
    warped(plan, path, rate, &as_planned, slowdown)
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
        let uniform = f
            .limits
            .peak_rates(&plan.times, &path.q, &home_posture())
            .slowdown();
        assert!((2.81..2.82).contains(&uniform), "{uniform}");
        let timed = fit_reach(&f.limits, &plan, &path, &home_posture(), 100.0);
        check(&f, &timed.times, &timed.arm).unwrap();
        // Along the path: only the middle, where the planned speed passes the limit, is slowed,
        // so the reach takes less than the uniform 2.81 × and no less than 3 rad at 1 rad/s.
        assert!(
            (1.5..2.5).contains(&timed.slowdown),
            "{} (uniform {uniform})",
            timed.slowdown
        );
        assert!((timed.duration() - 2.0 * timed.slowdown).abs() < 1e-9);
        // On the planned path, ending on its last sample, at the stream's period.
        assert_eq!(timed.arm.last(), path.q.last());
        assert_eq!(timed.fingers.last(), plan.finger_angles.last());
        assert!(
            timed
                .times
                .windows(2)
                .all(|w| (w[1] - w[0] - 0.01).abs() < 1e-9)
        );
        for q in &timed.arm {
            let s = (q[0] - home_posture()[0]) / 3.0;
            let on_path: Vec<f64> = path.q[0]
                .iter()
                .zip(&path.q[path.q.len() - 1])
                .map(|(a, b)| a + (b - a) * s)
                .collect();
            assert!(q.iter().zip(&on_path).all(|(a, b)| (a - b).abs() < 1e-9));
        }
    }

    /// A DMP reach leaves the rest pose at speed: the velocity steps from 0 in one period. Slowed
    /// uniformly, that step's acceleration falls only as `1 / s`, so the whole reach ran
    /// 2.5 × slower for its first 10 ms; along the path the arm is eased out of the rest pose
    /// and the rest runs as planned.
    #[test]
    fn a_reach_that_starts_at_speed_is_eased_out_of_rest_not_slowed_throughout() {
        let f = fixture();
        // j1 turned 0.5 rad at a constant 0.5 rad/s: a step of 0.5 rad/s at the start, 50 rad/s²
        // over one period against 20, and the same stop at the end.
        let home = home_posture();
        let n = 100;
        let (mut plan, mut path) = reach(&f, 0, 0.5, 1.0);
        for k in 0..=n {
            path.q[k] = home.clone();
            path.q[k][0] += 0.5 * k as f64 / n as f64;
        }
        plan.world_from_hand = path
            .q
            .iter()
            .map(|q| f.scene.world_from_robot_base() * f.model.arm().base_from_hand(q))
            .collect();
        let peak = f.limits.peak_rates(&plan.times, &path.q, &home);
        assert!((2.4..2.6).contains(&peak.acceleration), "{peak:?}");
        let uniform = fit_rounds(
            &f.limits,
            &home,
            peak.slowdown() * (1.0 + MARGIN),
            plan.duration,
            |s| stretched(&plan, &path, 100.0, s),
        );
        check(&f, &uniform.times, &uniform.arm).unwrap();
        let timed = fit_reach(&f.limits, &plan, &path, &home, 100.0);
        check(&f, &timed.times, &timed.arm).unwrap();
        // Speeding up to 0.5 rad/s at 18 rad/s² takes 28 ms, and as long to stop.
        assert!(
            timed.slowdown <= 1.15 && uniform.slowdown >= 2.5,
            "{} (uniformly {})",
            timed.slowdown,
            uniform.slowdown
        );
        let v0 = (timed.arm[0][0] - home[0]) / 0.01;
        assert!(v0.abs() < 0.2, "the first set-point moves at {v0} rad/s");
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
