//! The reach as joint set-points: a planned hand path solved into arm angles (each sample from
//! the previous) — the one path from a plan to a motion that every backend takes, so that the
//! safety check ([`super::safety`]) sees every motion before any robot moves.

use std::time::Instant;

use nalgebra::Isometry3;

use super::ik::{IkError, IkParams, solve};
use super::kinematics::ArmChain;
use super::reward::LiftMeasurement;
use super::sim::SimParams;
use super::trial::{Abort, ReachTouch, ReverseCheck, Tracking, TrialOutcome};

/// The inverse-kinematics settings of every trial: the rest posture as the null-space goal.
pub fn ik_params(home: &[f64]) -> IkParams {
    IkParams {
        posture: Some(home.to_vec()),
        ..IkParams::default()
    }
}

/// Why a hand path has no joint path.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PathError {
    /// A planned sample the arm cannot reach.
    #[error("sample {sample} is out of the arm's reach (position residual {position_error:.4} m)")]
    OutOfReach {
        /// Index of the sample.
        sample: usize,
        /// Inverse-kinematics position residual there, m.
        position_error: f64,
    },
    /// A planned sample the arm reaches only by jumping a joint from the previous sample's
    /// angles — another inverse-kinematics branch — which no arm can follow.
    #[error(
        "sample {sample} is reachable only by a jump of joint {joint} by {jump:.3} rad from the previous sample (more than {limit:.3} rad)"
    )]
    BranchJump {
        /// Index of the sample.
        sample: usize,
        /// Index of the joint (chain order).
        joint: usize,
        /// The jump the unbounded solution needs, rad.
        jump: f64,
        /// [`IkParams::max_sample_jump`], rad.
        limit: f64,
    },
}

impl PathError {
    /// The index of the sample the path stops at.
    pub fn sample(&self) -> usize {
        match self {
            Self::OutOfReach { sample, .. } | Self::BranchJump { sample, .. } => *sample,
        }
    }
}

/// The arm's joint targets for a hand path.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPath {
    /// Joint angles j1..j7 per sample of the hand path, rad.
    pub q: Vec<Vec<f64>>,
    /// The largest inverse-kinematics position residual over the samples, m.
    pub max_residual: f64,
}

/// Tolerances of [`joint_path`]: the largest position (m) and orientation (rad) residual a
/// reachable sample may have.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachTolerance {
    /// Largest position residual, m.
    pub position: f64,
    /// Largest orientation residual, rad.
    pub orientation: f64,
}

impl ReachTolerance {
    /// The tolerances `params` sets.
    pub fn of(params: &SimParams) -> Self {
        Self {
            position: params.reach_position_tolerance,
            orientation: params.reach_orientation_tolerance,
        }
    }
}

/// Joint targets for a world-frame hand path, each solved from the previous.
///
/// Continuity: a sample whose solution moves some joint more than [`IkParams::max_sample_jump`]
/// from the previous sample's angles (from `start` for the first) has jumped to another branch of
/// the inverse kinematics — typically the null-space posture pull crossing over to another
/// self-motion, or a wrist flip. It is solved again from the previous angles with every joint
/// held within `max_sample_jump` of them and without the posture pull (damped least squares
/// continuation: the least joint motion that reaches the pose), the step from the previous
/// pose cut into up to 16 parts when one is too long (a fast but continuous motion, e.g. near
/// a singularity; the timing slows it down). If no division reaches the pose within
/// `tolerance`, the path cannot be followed continuously and is refused
/// ([`PathError::BranchJump`]). A sample without a jump is solved exactly as before, so a path
/// that never jumps is unchanged. `max_sample_jump = ∞` turns the continuation off.
pub fn joint_path(
    chain: &ArmChain,
    base_from_world: &Isometry3<f64>,
    world_from_hand: &[Isometry3<f64>],
    start: &[f64],
    ik: &IkParams,
    tolerance: ReachTolerance,
) -> Result<JointPath, PathError> {
    let bounded = IkParams {
        posture: None,
        max_seed_distance: Some(ik.max_sample_jump),
        ..ik.clone()
    };
    let mut q = start.to_vec();
    let mut path = Vec::with_capacity(world_from_hand.len());
    let mut max_residual: f64 = 0.0;
    for (index, pose) in world_from_hand.iter().enumerate() {
        let target = base_from_world * pose;
        let mut sample = solve_sample(chain, &target, &q, ik, index)?;
        if !sample.within(tolerance) {
            return Err(PathError::OutOfReach {
                sample: index,
                position_error: sample.position_error,
            });
        }
        if let Some((joint, jump)) = largest_step(&q, &sample.q)
            && jump > ik.max_sample_jump
        {
            let from = chain.base_from_hand(&q);
            sample = continued(chain, &from, &target, &q, &bounded, tolerance, index)?.ok_or(
                PathError::BranchJump {
                    sample: index,
                    joint,
                    jump,
                    limit: ik.max_sample_jump,
                },
            )?;
        }
        max_residual = max_residual.max(sample.position_error);
        q = sample.q;
        path.push(q.clone());
    }
    Ok(JointPath {
        q: path,
        max_residual,
    })
}

/// Most sub-steps [`continued`] divides one sample's step into.
const MAX_SUBSTEPS: usize = 16;

/// The angles that reach `target` from `q` (at the pose `from`) continuously: the pose step cut
/// into 1, 2, 4, … [`MAX_SUBSTEPS`] equal parts, each solved from the previous part's angles with
/// `bounded` (every joint within its step bound of them, no posture pull); `None` when no
/// division reaches every part within `tolerance`.
fn continued(
    chain: &ArmChain,
    from: &Isometry3<f64>,
    target: &Isometry3<f64>,
    q: &[f64],
    bounded: &IkParams,
    tolerance: ReachTolerance,
    index: usize,
) -> Result<Option<SampleSolution>, PathError> {
    let mut parts = 1;
    while parts <= MAX_SUBSTEPS {
        let mut at = SampleSolution {
            q: q.to_vec(),
            position_error: 0.0,
            orientation_error: 0.0,
        };
        let mut followed = true;
        for part in 1..=parts {
            let pose = from.lerp_slerp(target, part as f64 / parts as f64);
            at = solve_sample(chain, &pose, &at.q, bounded, index)?;
            if !at.within(tolerance) {
                followed = false;
                break;
            }
        }
        if followed {
            return Ok(Some(at));
        }
        parts *= 2;
    }
    Ok(None)
}

/// One sample's inverse kinematics: the solution, or the best iterate when it did not converge.
struct SampleSolution {
    q: Vec<f64>,
    position_error: f64,
    orientation_error: f64,
}

impl SampleSolution {
    fn within(&self, tolerance: ReachTolerance) -> bool {
        self.position_error <= tolerance.position && self.orientation_error <= tolerance.orientation
    }
}

fn solve_sample(
    chain: &ArmChain,
    target: &Isometry3<f64>,
    seed: &[f64],
    ik: &IkParams,
    index: usize,
) -> Result<SampleSolution, PathError> {
    match solve(chain, target, seed, ik) {
        Ok(s) => Ok(SampleSolution {
            q: s.q,
            position_error: s.position_error,
            orientation_error: s.orientation_error,
        }),
        Err(IkError::NotConverged {
            best_q,
            position_error,
            orientation_error,
            ..
        }) => Ok(SampleSolution {
            q: best_q,
            position_error,
            orientation_error,
        }),
        Err(_) => Err(PathError::OutOfReach {
            sample: index,
            position_error: f64::INFINITY,
        }),
    }
}

/// The joint that moves most from `a` to `b`, and by how much (rad).
fn largest_step(a: &[f64], b: &[f64]) -> Option<(usize, f64)> {
    a.iter()
        .zip(b)
        .map(|(a, b)| (b - a).abs())
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(&y.1))
}

/// The outcome of a trial whose reach has no joint path (out of the arm's reach, or only with a
/// branch jump): reward 0, nothing moved.
/// `lift_height` (m) and `sample_period` (s) are the backend's, recorded as a real trial's.
pub fn unreachable_outcome(
    lift_height: f64,
    sample_period: f64,
    out: PathError,
    reverse_check: Option<ReverseCheck>,
    started: Instant,
) -> TrialOutcome {
    TrialOutcome {
        reward: 0.0,
        lift: LiftMeasurement::nothing(lift_height),
        abort: Some(match out {
            PathError::OutOfReach {
                sample,
                position_error,
            } => Abort::Unreachable {
                sample,
                position_error,
            },
            PathError::BranchJump {
                sample,
                joint,
                jump,
                limit,
            } => Abort::BranchJump {
                sample,
                joint,
                jump,
                limit,
            },
        }),
        stalled: vec![false; 3],
        clutter_contacts: Vec::new(),
        reach_touch: ReachTouch::default(),
        reverse_check,
        tracking: Tracking::default(),
        phases: Vec::new(),
        link_names: Vec::new(),
        sample_period,
        samples: Vec::new(),
        trial_time: 0.0,
        wall_time: started.elapsed().as_secs_f64(),
        steps: 0,
        awaits_operator: false,
    }
}

/// `path` (one row of joint angles per time of `times`) resampled at `rate` Hz from
/// `times[0]` by linear interpolation, with the new times; returned as given when `times` are
/// already spaced at `1 / rate` (within 1 µs), so a plan at the driver's rate reaches the
/// robot sample for sample.
pub fn resample(times: &[f64], path: &[Vec<f64>], rate: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let period = 1.0 / rate;
    let uniform = times
        .windows(2)
        .all(|w| ((w[1] - w[0]) - period).abs() < 1e-6);
    if uniform || times.len() < 2 {
        return (times.to_vec(), path.to_vec());
    }
    let (t0, t_end) = (times[0], times[times.len() - 1]);
    let count = ((t_end - t0) / period).round() as usize + 1;
    let mut out_times = Vec::with_capacity(count);
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let t = (t0 + k as f64 * period).min(t_end);
        let i = times
            .partition_point(|x| *x <= t)
            .saturating_sub(1)
            .min(times.len() - 2);
        let s = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
        out_times.push(t);
        out.push(
            path[i]
                .iter()
                .zip(&path[i + 1])
                .map(|(a, b)| a + (b - a) * s)
                .collect(),
        );
    }
    (out_times, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::ik::home_posture;
    use crate::robot::kinematics::tests::pa10;

    const TOLERANCE: ReachTolerance = ReachTolerance {
        position: 0.005,
        orientation: 0.05,
    };

    /// The largest joint step between consecutive rows of `q`, the first from `start`.
    fn largest_jump(start: &[f64], q: &[Vec<f64>]) -> f64 {
        std::iter::once(start)
            .chain(q.iter().map(Vec::as_slice))
            .collect::<Vec<_>>()
            .windows(2)
            .filter_map(|w| largest_step(w[0], w[1]))
            .map(|(_, jump)| jump)
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_sample_whose_solution_would_jump_branch_is_followed_continuously() {
        let chain = pa10();
        let home = home_posture();
        // The palm stays where home puts it, while the posture the null space pulls towards
        // lies far along the arm's self-motion: solved freely, the first sample swings the
        // redundant joints there in one step.
        let mut posture = home.clone();
        posture[0] += 1.0;
        posture[2] -= 1.0;
        let ik = IkParams {
            posture: Some(posture),
            ..IkParams::default()
        };
        let path = vec![chain.base_from_hand(&home); 20];
        let free = IkParams {
            max_sample_jump: f64::INFINITY,
            ..ik.clone()
        };
        let jumped = joint_path(
            &chain,
            &Isometry3::identity(),
            &path,
            &home,
            &free,
            TOLERANCE,
        )
        .expect("reachable");
        assert!(largest_jump(&home, &jumped.q) > ik.max_sample_jump);

        let continuous = joint_path(&chain, &Isometry3::identity(), &path, &home, &ik, TOLERANCE)
            .expect("followed continuously");
        assert!(largest_jump(&home, &continuous.q) <= ik.max_sample_jump + 1e-12);
        assert!(continuous.max_residual <= TOLERANCE.position);
        for q in &continuous.q {
            let error =
                (chain.base_from_hand(q).translation.vector - path[0].translation.vector).norm();
            assert!(error < 2e-3, "{error}");
        }
    }

    #[test]
    fn a_path_that_cannot_be_followed_without_a_jump_is_refused_by_name() {
        let chain = pa10();
        let home = home_posture();
        // The palm turned by 3 rad about its axis from one sample to the next: only j7 jumping
        // reaches it (even cut into 16 parts, each is more than a 0.1 rad step).
        let mut turned = home.clone();
        turned[6] += 3.0;
        let path = [chain.base_from_hand(&home), chain.base_from_hand(&turned)];
        let ik = IkParams {
            posture: Some(home.clone()),
            ..IkParams::default()
        };
        let result = joint_path(&chain, &Isometry3::identity(), &path, &home, &ik, TOLERANCE);
        match result {
            Err(e @ PathError::BranchJump { sample: 1, .. }) => {
                let PathError::BranchJump { jump, limit, .. } = e else {
                    unreachable!()
                };
                assert!(jump > 0.5 && limit == ik.max_sample_jump, "{e}");
                assert!(e.to_string().contains("jump"), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn resampling_keeps_a_path_already_at_the_rate() {
        let times = [0.0, 0.01, 0.02];
        let path = vec![vec![0.0], vec![1.0], vec![2.0]];
        assert_eq!(resample(&times, &path, 100.0), (times.to_vec(), path));
    }

    #[test]
    fn resampling_interpolates_at_the_new_rate() {
        let times = [0.0, 0.1];
        let path = vec![vec![0.0], vec![1.0]];
        let (t, q) = resample(&times, &path, 20.0);
        assert_eq!(t.len(), 3);
        assert!((q[1][0] - 0.5).abs() < 1e-12 && (q[2][0] - 1.0).abs() < 1e-12);
    }
}
