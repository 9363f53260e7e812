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

/// A planned sample the arm cannot reach.
#[derive(Debug, Clone, Copy)]
pub struct OutOfReach {
    /// Index of the sample.
    pub sample: usize,
    /// Inverse-kinematics position residual there, m.
    pub position_error: f64,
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
pub fn joint_path(
    chain: &ArmChain,
    base_from_world: &Isometry3<f64>,
    world_from_hand: &[Isometry3<f64>],
    start: &[f64],
    ik: &IkParams,
    tolerance: ReachTolerance,
) -> Result<JointPath, OutOfReach> {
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
        if position_error > tolerance.position || orientation_error > tolerance.orientation {
            return Err(OutOfReach {
                sample: index,
                position_error,
            });
        }
        max_residual = max_residual.max(position_error);
        q = solution;
        path.push(q.clone());
    }
    Ok(JointPath {
        q: path,
        max_residual,
    })
}

/// The outcome of a trial whose reach left the arm's workspace: reward 0, nothing moved.
/// `lift_height` (m) and `sample_period` (s) are the backend's, recorded as a real trial's.
pub fn unreachable_outcome(
    lift_height: f64,
    sample_period: f64,
    out: OutOfReach,
    reverse_check: Option<ReverseCheck>,
    started: Instant,
) -> TrialOutcome {
    TrialOutcome {
        reward: 0.0,
        lift: LiftMeasurement::nothing(lift_height),
        abort: Some(Abort::Unreachable {
            sample: out.sample,
            position_error: out.position_error,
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
