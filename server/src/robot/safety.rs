//! The safety check every motion passes before it is sent to an arm, simulated or real: joint
//! position, velocity and acceleration limits, and a workspace box for the palm. A motion that
//! fails is refused whole with the first violation, which carries the numbers.
//!
//! Velocities and accelerations are finite differences of the set-points: `v_k = (q_{k+1} −
//! q_k) / (t_{k+1} − t_k)` and `a_k = (v_k − v_{k−1}) / ((t_{k+1} − t_{k−1}) / 2)`. The arm is
//! at rest at `start` before the first set-point and after the last, so a first set-point away
//! from where the arm stands is a jump, and the final stop counts as a deceleration.

use nalgebra::{Isometry3, Point3};

use super::kinematics::ArmChain;
use crate::scene::Scene;

/// The settings the limits are built with. Every field has a default.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyParams {
    /// Multiplier of the URDF's joint speed limits (default `1`: the published PA-10 speeds).
    pub velocity_scale: f64,
    /// Largest joint acceleration, rad/s², for every arm joint (the URDF has none; default
    /// `20`).
    pub acceleration: f64,
    /// Height of the workspace box above the table top, m (default `1.0`).
    pub workspace_height: f64,
    /// How far the workspace box reaches beyond the table's edges, m (default `0.25`: the
    /// reaches swing out over the edge of the paddle scenes' smaller table).
    pub workspace_margin: f64,
    /// How far below the table top the palm may go, m (default `0.0`: the palm centre never
    /// goes below the table top).
    pub below_table: f64,
}

impl Default for SafetyParams {
    fn default() -> Self {
        Self {
            velocity_scale: 1.0,
            acceleration: 20.0,
            workspace_height: 1.0,
            workspace_margin: 0.25,
            below_table: 0.0,
        }
    }
}

impl SafetyParams {
    /// The simulated arm's limits: its servo follows any set-point, so speed and acceleration
    /// are bounded only against wild jumps (100 × the URDF speeds, 10⁴ rad/s²). Joint ranges
    /// and the workspace are checked as for a real arm. Not the real limits by default, because
    /// none of the planned reaches fits them as planned: over the demonstrated and 300 random
    /// grasps of each shipped scene (`grasplab bench reach`), the peak speed is 1.5–5.4 × the
    /// URDF's (median per scene, J2 mostly) and the peak acceleration 85–296 rad/s² against
    /// 20, so timing them to the real limits ([`crate::robot::timing`]) slows the median reach
    /// 2.2–3.0 × (box, can) and 6.8–6.9 × (paddle) and would move every learned result. A
    /// session with [`crate::session::ArmLimits::Real`] (`grasplab bench sim --real-limits`,
    /// `grasplab run --real-limits`) runs the simulator at the real ones. Before the continuity
    /// rule of [`crate::robot::reach::joint_path`], single steps reached 83 × a joint's limit
    /// and 7.9·10³ rad/s² where the inverse kinematics changed branch (the paddle scenes).
    pub fn simulated() -> Self {
        Self {
            velocity_scale: 100.0,
            acceleration: 1e4,
            ..Self::default()
        }
    }

    /// Positions and workspace only: speeds and accelerations are left to what a driver
    /// declares in its hello (the server's check then holds every motion to them).
    pub fn positions_only() -> Self {
        Self {
            velocity_scale: f64::INFINITY,
            acceleration: f64::INFINITY,
            ..Self::default()
        }
    }
}

/// The limits of one arm joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSafety {
    /// The joint's URDF name.
    pub name: String,
    /// Lowest position, rad.
    pub lower: f64,
    /// Highest position, rad.
    pub upper: f64,
    /// Largest speed, rad/s.
    pub velocity: f64,
    /// Largest acceleration, rad/s².
    pub acceleration: f64,
}

/// An axis-aligned box in the world frame the palm (hand frame origin) must stay inside, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lowest corner, world frame, m.
    pub lo_in_world: [f64; 3],
    /// Highest corner, world frame, m.
    pub hi_in_world: [f64; 3],
}

impl Workspace {
    /// The box over `scene`'s table: its footprint grown by `params.workspace_margin`, from
    /// `params.below_table` under the top to `params.workspace_height` above it.
    pub fn of_scene(scene: &Scene, params: &SafetyParams) -> Self {
        let half = scene.table().half_extents();
        let m = params.workspace_margin;
        Self {
            lo_in_world: [-half.x - m, -half.y - m, -params.below_table],
            hi_in_world: [half.x + m, half.y + m, params.workspace_height],
        }
    }

    /// Whether `p` (world frame) lies inside.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| (self.lo_in_world[i]..=self.hi_in_world[i]).contains(&p[i]))
    }
}

/// A reach to check: arm set-points at increasing times, from an arm at rest at `start`.
pub struct ReachMotion<'a> {
    /// Set-point times, s (increasing).
    pub times: &'a [f64],
    /// Arm joint angles per set-point, rad.
    pub arm: &'a [Vec<f64>],
    /// Where the arm stands before the first set-point, rad.
    pub start: &'a [f64],
    /// The arm's base in the world.
    pub world_from_base: Isometry3<f64>,
    /// The arm's kinematics, for the palm positions.
    pub chain: &'a ArmChain,
    /// How high the hand lifts after the reach, m: the top of the lift must be inside too.
    pub lift_height: f64,
}

/// Why a motion was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SafetyViolation {
    /// The motion's arrays do not fit together or hold a non-finite value.
    #[error("malformed motion: {0}")]
    Malformed(String),
    /// A set-point lies outside a joint's range.
    #[error(
        "joint {joint} at set-point {sample} (t = {time:.3} s): {position:.4} rad is outside [{lower:.4}, {upper:.4}]"
    )]
    Position {
        /// The joint.
        joint: String,
        /// The set-point's index.
        sample: usize,
        /// Its time, s.
        time: f64,
        /// The commanded angle, rad.
        position: f64,
        /// Lowest allowed, rad.
        lower: f64,
        /// Highest allowed, rad.
        upper: f64,
    },
    /// A joint would move faster than its limit.
    #[error(
        "joint {joint} at set-point {sample} (t = {time:.3} s): speed {velocity:.3} rad/s exceeds {limit:.3} rad/s"
    )]
    Velocity {
        /// The joint.
        joint: String,
        /// The set-point's index.
        sample: usize,
        /// Its time, s.
        time: f64,
        /// The speed, rad/s (absolute).
        velocity: f64,
        /// The limit, rad/s.
        limit: f64,
    },
    /// A joint would accelerate harder than its limit.
    #[error(
        "joint {joint} at set-point {sample} (t = {time:.3} s): acceleration {acceleration:.2} rad/s² exceeds {limit:.2} rad/s²"
    )]
    Acceleration {
        /// The joint.
        joint: String,
        /// The set-point's index.
        sample: usize,
        /// Its time, s.
        time: f64,
        /// The acceleration, rad/s² (absolute).
        acceleration: f64,
        /// The limit, rad/s².
        limit: f64,
    },
    /// The palm would leave the workspace box.
    #[error(
        "the palm at set-point {sample} (t = {time:.3} s) is at ({:.3}, {:.3}, {:.3}) m, outside the workspace box {lo:?}–{hi:?} m",
        .point[0], .point[1], .point[2]
    )]
    Workspace {
        /// The set-point's index (the number of set-points for the top of the lift).
        sample: usize,
        /// Its time, s.
        time: f64,
        /// The palm position, world frame, m.
        point: [f64; 3],
        /// The box's lowest corner, m.
        lo: [f64; 3],
        /// The box's highest corner, m.
        hi: [f64; 3],
    },
}

/// What every motion of one arm is checked against.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyLimits {
    joints: Vec<JointSafety>,
    workspace: Workspace,
}

impl SafetyLimits {
    /// The limits of `chain` (its URDF positions and speeds, `params.acceleration`) in `scene`
    /// (its workspace box).
    pub fn new(chain: &ArmChain, scene: &Scene, params: &SafetyParams) -> Self {
        let joints = chain
            .joints()
            .iter()
            .map(|j| JointSafety {
                name: j.name().to_owned(),
                lower: j.limit().lower,
                upper: j.limit().upper,
                velocity: j.limit().velocity * params.velocity_scale,
                acceleration: params.acceleration,
            })
            .collect();
        Self {
            joints,
            workspace: Workspace::of_scene(scene, params),
        }
    }

    /// Limits from explicit parts (for tests and drivers).
    pub fn from_parts(joints: Vec<JointSafety>, workspace: Workspace) -> Self {
        Self { joints, workspace }
    }

    /// These limits narrowed by `other`'s, joint by joint (by name; a joint `other` does not
    /// name keeps its limits): what a server and a driver both allow.
    pub fn narrowed(&self, other: &[JointSafety]) -> Self {
        let joints = self
            .joints
            .iter()
            .map(|j| match other.iter().find(|o| o.name == j.name) {
                Some(o) => JointSafety {
                    name: j.name.clone(),
                    lower: j.lower.max(o.lower),
                    upper: j.upper.min(o.upper),
                    velocity: j.velocity.min(o.velocity),
                    acceleration: j.acceleration.min(o.acceleration),
                },
                None => j.clone(),
            })
            .collect();
        Self {
            joints,
            workspace: self.workspace,
        }
    }

    /// The joints' limits, in chain order.
    pub fn joints(&self) -> &[JointSafety] {
        &self.joints
    }

    /// The workspace box.
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// Checks `motion`; the first violation refuses it.
    pub fn check(&self, motion: &ReachMotion<'_>) -> Result<(), SafetyViolation> {
        self.check_shape(motion)?;
        self.check_positions(motion)?;
        self.check_rates(motion)?;
        self.check_workspace(motion)
    }

    fn check_shape(&self, m: &ReachMotion<'_>) -> Result<(), SafetyViolation> {
        let dof = self.joints.len();
        if m.times.is_empty() || m.times.len() != m.arm.len() {
            return Err(SafetyViolation::Malformed(format!(
                "{} times for {} set-points (need the same number, at least 1)",
                m.times.len(),
                m.arm.len()
            )));
        }
        if m.start.len() != dof {
            return Err(SafetyViolation::Malformed(format!(
                "the start posture has {} angles, the arm {dof} joints",
                m.start.len()
            )));
        }
        if let Some(k) = m.arm.iter().position(|q| q.len() != dof) {
            return Err(SafetyViolation::Malformed(format!(
                "set-point {k} has {} angles, the arm {dof} joints",
                m.arm[k].len()
            )));
        }
        let finite = m.times.iter().chain(m.arm.iter().flatten()).chain(m.start);
        if !finite.into_iter().all(|v| v.is_finite()) {
            return Err(SafetyViolation::Malformed("a non-finite value".into()));
        }
        if let Some(k) = m.times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(SafetyViolation::Malformed(format!(
                "times must increase (set-point {})",
                k + 1
            )));
        }
        Ok(())
    }

    fn check_positions(&self, m: &ReachMotion<'_>) -> Result<(), SafetyViolation> {
        for (k, q) in m.arm.iter().enumerate() {
            for (j, (angle, limit)) in q.iter().zip(&self.joints).enumerate() {
                if !(limit.lower..=limit.upper).contains(angle) {
                    return Err(SafetyViolation::Position {
                        joint: self.joints[j].name.clone(),
                        sample: k,
                        time: m.times[k],
                        position: *angle,
                        lower: limit.lower,
                        upper: limit.upper,
                    });
                }
            }
        }
        Ok(())
    }

    fn check_rates(&self, m: &ReachMotion<'_>) -> Result<(), SafetyViolation> {
        for r in rates(m.times, m.arm, m.start, self.joints.len()) {
            let limit = &self.joints[r.joint];
            if r.velocity.abs() > limit.velocity {
                return Err(SafetyViolation::Velocity {
                    joint: limit.name.clone(),
                    sample: r.sample,
                    time: r.time,
                    velocity: r.velocity.abs(),
                    limit: limit.velocity,
                });
            }
            if r.acceleration.abs() > limit.acceleration {
                return Err(SafetyViolation::Acceleration {
                    joint: limit.name.clone(),
                    sample: r.sample,
                    time: r.time,
                    acceleration: r.acceleration.abs(),
                    limit: limit.acceleration,
                });
            }
        }
        Ok(())
    }

    /// The peak speed and acceleration of set-points `arm` at `times` from an arm at rest at
    /// `start`, relative to these limits, by the finite differences the check uses (the arrays
    /// must fit together as [`SafetyLimits::check`] requires).
    pub fn peak_rates(&self, times: &[f64], arm: &[Vec<f64>], start: &[f64]) -> PeakRates {
        let mut peak = PeakRates::default();
        for r in rates(times, arm, start, self.joints.len()) {
            let limit = &self.joints[r.joint];
            let speed = r.velocity.abs() / limit.velocity;
            if speed > peak.speed {
                peak.speed = speed;
                peak.speed_joint = r.joint;
            }
            let acceleration = r.acceleration.abs() / limit.acceleration;
            if acceleration > peak.acceleration {
                peak.acceleration = acceleration;
                peak.acceleration_joint = r.joint;
                peak.acceleration_step = r.step;
            }
        }
        peak
    }

    fn check_workspace(&self, m: &ReachMotion<'_>) -> Result<(), SafetyViolation> {
        let palm = |q: &[f64]| m.world_from_base * m.chain.base_from_hand(q) * Point3::origin();
        let violation = |sample: usize, time: f64, p: Point3<f64>| SafetyViolation::Workspace {
            sample,
            time,
            point: [p.x, p.y, p.z],
            lo: self.workspace.lo_in_world,
            hi: self.workspace.hi_in_world,
        };
        for (k, q) in m.arm.iter().enumerate() {
            let p = palm(q);
            if !self.workspace.contains(&p) {
                return Err(violation(k, m.times[k], p));
            }
        }
        let last = m.arm.len() - 1;
        let mut top = palm(&m.arm[last]);
        top.z += m.lift_height;
        if !self.workspace.contains(&top) {
            return Err(violation(m.arm.len(), m.times[last], top));
        }
        Ok(())
    }
}

/// The peak rates of a motion relative to its limits ([`SafetyLimits::peak_rates`]): a value
/// above 1 is a violation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PeakRates {
    /// The largest `|v| / velocity limit` over joints and set-points.
    pub speed: f64,
    /// The joint (chain index) where it is reached.
    pub speed_joint: usize,
    /// The largest `|a| / acceleration limit` over joints and set-points.
    pub acceleration: f64,
    /// The joint (chain index) where it is reached.
    pub acceleration_joint: usize,
    /// The step where it is reached: `0` into the first set-point from the start, `n` (the
    /// number of set-points) the final stop.
    pub acceleration_step: usize,
}

impl PeakRates {
    /// Whether both peaks are within their limits.
    pub fn within(&self) -> bool {
        self.speed <= 1.0 && self.acceleration <= 1.0
    }

    /// The least uniform slowdown (factor on every interval of time) that brings both peaks
    /// within their limits, ≥ 1: speeds fall as `1 / s` and accelerations as `1 / s²` when
    /// every interval, the rest periods before and after included, is stretched by `s`.
    pub fn slowdown(&self) -> f64 {
        self.speed.max(self.acceleration.sqrt()).max(1.0)
    }
}

/// One joint's finite-difference rates at one step of a motion (see the module doc).
struct Rate {
    joint: usize,
    /// The step: `0` from the start into the first set-point, `n` the final stop.
    step: usize,
    /// Set-point index of the velocity's end (clamped into the stream).
    sample: usize,
    /// Its time, s (clamped into the stream).
    time: f64,
    /// rad/s.
    velocity: f64,
    /// rad/s².
    acceleration: f64,
}

/// Every joint's velocity and acceleration, joint by joint and in time order, of set-points
/// `arm` at `times` from an arm at rest at `start`, with postures at rest one period before the
/// first set-point and after the last (the period of the stream: the first interval, or 1 s for
/// a single set-point).
fn rates<'a>(
    times: &'a [f64],
    arm: &'a [Vec<f64>],
    start: &'a [f64],
    dof: usize,
) -> impl Iterator<Item = Rate> + 'a {
    let n = times.len();
    let period = if n > 1 { times[1] - times[0] } else { 1.0 };
    let mut t = Vec::with_capacity(n + 2);
    t.push(times[0] - period);
    t.extend_from_slice(times);
    t.push(times[n - 1] + period);
    let mut q: Vec<&[f64]> = Vec::with_capacity(n + 2);
    q.push(start);
    q.extend(arm.iter().map(Vec::as_slice));
    q.push(&arm[n - 1]);
    (0..dof).flat_map(move |j| {
        let (t, q) = (t.clone(), q.clone());
        // At rest before the start.
        let mut previous = 0.0;
        (0..t.len() - 1).map(move |k| {
            let dt = t[k + 1] - t[k];
            let v = (q[k + 1][j] - q[k][j]) / dt;
            let span = if k == 0 {
                dt
            } else {
                (t[k + 1] - t[k - 1]) / 2.0
            };
            let a = (v - previous) / span;
            previous = v;
            Rate {
                joint: j,
                step: k,
                sample: k.min(n - 1),
                time: t[k + 1].min(times[n - 1]),
                velocity: v,
                acceleration: a,
            }
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotModel;
    use crate::robot::ik::home_posture;
    use crate::scene::{SceneLibrary, SceneName};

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
        let model = RobotModel::from_file(&scene.resolve(scene.robot_urdf()).unwrap()).unwrap();
        let limits = SafetyLimits::new(model.arm(), &scene, &SafetyParams::default());
        Fixture {
            scene,
            model,
            limits,
        }
    }

    /// A slow motion of joint `joint` from home by `delta` rad over 2 s at 100 Hz, smooth
    /// (minimum jerk) so that it starts and ends at rest.
    fn motion(delta: f64, joint: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
        let home = home_posture();
        let n = 201;
        let times: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let arm = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                let s = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
                let mut q = home.clone();
                q[joint] += delta * s;
                q
            })
            .collect();
        (times, arm)
    }

    fn check(f: &Fixture, times: &[f64], arm: &[Vec<f64>]) -> Result<(), SafetyViolation> {
        check_with(&f.limits, f, times, arm)
    }

    /// [`check`] against other `limits`, in the fixture's scene.
    fn check_with(
        limits: &SafetyLimits,
        f: &Fixture,
        times: &[f64],
        arm: &[Vec<f64>],
    ) -> Result<(), SafetyViolation> {
        limits.check(&ReachMotion {
            times,
            arm,
            start: &home_posture(),
            world_from_base: f.scene.world_from_robot_base(),
            chain: f.model.arm(),
            lift_height: 0.12,
        })
    }

    #[test]
    fn a_slow_motion_inside_every_limit_passes() {
        let f = fixture();
        let (times, arm) = motion(0.2, 0);
        check(&f, &times, &arm).unwrap();
    }

    #[test]
    fn a_set_point_beyond_a_joint_limit_is_refused_with_the_joint_and_angle() {
        let f = fixture();
        let (times, mut arm) = motion(0.0, 0);
        arm[150][1] = 1.7;
        match check(&f, &times, &arm) {
            Err(SafetyViolation::Position {
                joint,
                sample,
                position,
                ..
            }) => {
                assert_eq!((joint.as_str(), sample, position), ("j2", 150, 1.7));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_motion_faster_than_a_joint_speed_limit_is_refused_with_the_speed() {
        let f = fixture();
        // j1 (1 rad/s) turned 3 rad in 2 s: 1.875 rad/s at the middle of the profile.
        let (times, arm) = motion(3.0, 0);
        match check(&f, &times, &arm) {
            Err(SafetyViolation::Velocity {
                joint,
                velocity,
                limit,
                ..
            }) => {
                assert_eq!((joint.as_str(), limit), ("j1", 1.0));
                assert!(velocity > 1.0, "{velocity}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_jump_from_where_the_arm_stands_is_refused_as_an_acceleration() {
        let f = fixture();
        // Every set-point 0.05 rad off the start: 5 rad/s² in the first period, then still.
        let (times, mut arm) = motion(0.0, 4);
        for q in &mut arm {
            q[4] += 0.05;
        }
        let narrow = f.limits.narrowed(&[JointSafety {
            name: "j5".into(),
            lower: -4.0,
            upper: 4.0,
            velocity: 10.0,
            acceleration: 1.0,
        }]);
        let result = check_with(&narrow, &f, &times, &arm);
        match result {
            Err(SafetyViolation::Acceleration {
                joint,
                sample,
                limit,
                ..
            }) => assert_eq!((joint.as_str(), sample, limit), ("j5", 0, 1.0)),
            other => panic!("{other:?}"),
        }
        // The default limit (20 rad/s²) still refuses 500 rad/s².
        assert!(matches!(
            check(&f, &times, &arm),
            Err(SafetyViolation::Acceleration { .. })
        ));
    }

    #[test]
    fn a_palm_outside_the_workspace_box_is_refused_with_the_point() {
        let f = fixture();
        let (times, arm) = motion(0.0, 0);
        let tight = SafetyLimits::from_parts(
            f.limits.joints().to_vec(),
            Workspace {
                lo_in_world: [-0.1, -0.1, 0.0],
                hi_in_world: [0.1, 0.1, 0.2],
            },
        );
        let result = check_with(&tight, &f, &times, &arm);
        match result {
            Err(e @ SafetyViolation::Workspace { sample: 0, .. }) => {
                assert!(e.to_string().contains("workspace box"), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_top_of_the_lift_counts_for_the_workspace() {
        let f = fixture();
        let (times, arm) = motion(0.0, 0);
        let p = f.scene.world_from_robot_base()
            * f.model.arm().base_from_hand(&home_posture())
            * Point3::origin();
        // A box that holds the rest pose but ends 5 cm above it.
        let tight = SafetyLimits::from_parts(
            f.limits.joints().to_vec(),
            Workspace {
                lo_in_world: [p.x - 0.1, p.y - 0.1, 0.0],
                hi_in_world: [p.x + 0.1, p.y + 0.1, p.z + 0.05],
            },
        );
        let result = check_with(&tight, &f, &times, &arm);
        assert!(
            matches!(result, Err(SafetyViolation::Workspace { sample: 201, .. })),
            "{result:?}"
        );
    }

    #[test]
    fn narrowing_keeps_the_tighter_of_both_limits() {
        let f = fixture();
        let narrowed = f.limits.narrowed(&[JointSafety {
            name: "j1".into(),
            lower: -1.0,
            upper: 5.0,
            velocity: 0.5,
            acceleration: 100.0,
        }]);
        let j1 = &narrowed.joints()[0];
        assert_eq!(
            (j1.lower, j1.upper, j1.velocity, j1.acceleration),
            (-1.0, f.limits.joints()[0].upper, 0.5, 20.0)
        );
    }
}
