//! A recorded grasp: timestamps, hand pose and finger joint angles, with velocities and
//! accelerations estimated by smoothed finite differences.

use nalgebra::{Point3, UnitQuaternion, Vector3};

use super::error::MotionError;

/// Samples a demonstration needs at least (to estimate accelerations).
pub const MIN_SAMPLES: usize = 5;

/// One demonstrated grasp. Positions are in metres in the recording's world frame, orientations
/// are `world_from_hand` (hand frame as in [`hand`](super::hand): z along the palm normal), finger
/// angles are proximal joint angles in radians (0 = open), one per finger channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    times: Vec<f64>,
    hand_in_world: Vec<Point3<f64>>,
    world_from_hand: Vec<UnitQuaternion<f64>>,
    finger_angles: Vec<Vec<f64>>,
}

impl Demonstration {
    /// A demonstration from parallel sample vectors; timestamps must increase strictly, values be
    /// finite, and every sample carry the same number of finger angles (possibly zero).
    pub fn new(
        times: Vec<f64>,
        hand_in_world: Vec<Point3<f64>>,
        world_from_hand: Vec<UnitQuaternion<f64>>,
        finger_angles: Vec<Vec<f64>>,
    ) -> Result<Self, MotionError> {
        let n = times.len();
        if n < MIN_SAMPLES {
            return Err(MotionError::TooFewSamples {
                got: n,
                min: MIN_SAMPLES,
            });
        }
        let lengths = [
            hand_in_world.len(),
            world_from_hand.len(),
            finger_angles.len(),
        ];
        if let Some(&got) = lengths.iter().find(|l| **l != n) {
            return Err(MotionError::TooFewSamples {
                got: got.min(n),
                min: n,
            });
        }
        let fingers = finger_angles[0].len();
        for k in 0..n {
            if !times[k].is_finite() {
                return Err(MotionError::NonFinite {
                    field: "t",
                    index: k,
                });
            }
            if k > 0 && times[k] <= times[k - 1] {
                return Err(MotionError::NonIncreasingTime {
                    index: k,
                    time: times[k],
                    previous: times[k - 1],
                });
            }
            if !hand_in_world[k].coords.iter().all(|c| c.is_finite()) {
                return Err(MotionError::NonFinite {
                    field: "position",
                    index: k,
                });
            }
            if !world_from_hand[k].coords.iter().all(|c| c.is_finite()) {
                return Err(MotionError::NonFinite {
                    field: "orientation",
                    index: k,
                });
            }
            if finger_angles[k].len() != fingers {
                return Err(MotionError::FingerCountMismatch {
                    index: k,
                    got: finger_angles[k].len(),
                    expected: fingers,
                });
            }
            if !finger_angles[k].iter().all(|a| a.is_finite()) {
                return Err(MotionError::NonFinite {
                    field: "finger",
                    index: k,
                });
            }
        }
        // Keep neighbouring quaternions in one hemisphere so that differences are short turns.
        let mut world_from_hand = world_from_hand;
        for k in 1..n {
            if world_from_hand[k]
                .coords
                .dot(&world_from_hand[k - 1].coords)
                < 0.0
            {
                world_from_hand[k] =
                    UnitQuaternion::new_unchecked(-world_from_hand[k].into_inner());
            }
        }
        Ok(Self {
            times,
            hand_in_world,
            world_from_hand,
            finger_angles,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a demonstration has at least [`MIN_SAMPLES`] samples.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Timestamps in seconds.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Duration from the first to the last sample, seconds.
    pub fn duration(&self) -> f64 {
        self.times[self.len() - 1] - self.times[0]
    }

    /// Hand (palm centre) positions in the world frame, metres.
    pub fn hand_in_world(&self) -> &[Point3<f64>] {
        &self.hand_in_world
    }

    /// Hand orientations, world_from_hand.
    pub fn world_from_hand(&self) -> &[UnitQuaternion<f64>] {
        &self.world_from_hand
    }

    /// Finger proximal angles per sample, radians.
    pub fn finger_angles(&self) -> &[Vec<f64>] {
        &self.finger_angles
    }

    /// Number of finger channels.
    pub fn finger_count(&self) -> usize {
        self.finger_angles[0].len()
    }

    /// Velocity and acceleration of a scalar channel (see [`smoothed_derivatives`]).
    pub fn derivatives(&self, values: &[f64]) -> (Vec<f64>, Vec<f64>) {
        smoothed_derivatives(&self.times, values)
    }

    /// Angular velocities (rad/s, world frame) and their derivatives, by finite differences of
    /// the orientations then the same smoothing as the positions.
    pub fn angular_derivatives(&self) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let n = self.len();
        let mut omega = vec![Vector3::zeros(); n];
        for (k, w) in omega.iter_mut().enumerate() {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let turn = (self.world_from_hand[b] * self.world_from_hand[a].inverse()).scaled_axis();
            *w = turn / (self.times[b] - self.times[a]);
        }
        // The estimate above is a velocity already: only smooth it and differentiate once.
        let mut smooth = vec![Vector3::zeros(); n];
        let mut accel = vec![Vector3::zeros(); n];
        for axis in 0..3 {
            let channel: Vec<f64> = omega.iter().map(|w| w[axis]).collect();
            let s = smooth_channel(&channel);
            let d = smooth_channel(&central_differences(&self.times, &s));
            for k in 0..n {
                smooth[k][axis] = s[k];
                accel[k][axis] = d[k];
            }
        }
        // The demonstrated hand starts and ends at rest.
        smooth[0] = Vector3::zeros();
        smooth[n - 1] = Vector3::zeros();
        (smooth, accel)
    }
}

/// Half-width of the smoothing window, in samples.
const SMOOTHING_HALF_WIDTH: usize = 2;

/// A binomial moving average (weights 1 4 6 4 1) whose window shrinks at the ends; the first and
/// last values are kept.
fn smooth_channel(values: &[f64]) -> Vec<f64> {
    const W: [f64; 5] = [1.0, 4.0, 6.0, 4.0, 1.0];
    let n = values.len();
    (0..n)
        .map(|k| {
            let h = SMOOTHING_HALF_WIDTH.min(k).min(n - 1 - k);
            let (mut s, mut ws) = (0.0, 0.0);
            for j in (k - h)..=(k + h) {
                let w = W[j + SMOOTHING_HALF_WIDTH - k];
                s += w * values[j];
                ws += w;
            }
            s / ws
        })
        .collect()
}

/// Central differences on a non-uniform grid (one-sided at the ends).
fn central_differences(times: &[f64], values: &[f64]) -> Vec<f64> {
    let n = values.len();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (values[b] - values[a]) / (times[b] - times[a])
        })
        .collect()
}

/// Velocity and acceleration of `values` sampled at `times`: central differences of the values
/// smoothed by a five-sample binomial window, then the same again for the acceleration. The
/// first and last velocities are set to zero (a demonstration starts and ends at rest).
pub fn smoothed_derivatives(times: &[f64], values: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut vel = smooth_channel(&central_differences(times, &smooth_channel(values)));
    let n = vel.len();
    vel[0] = 0.0;
    vel[n - 1] = 0.0;
    let acc = smooth_channel(&central_differences(times, &vel));
    (vel, acc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_of_a_parabola() {
        let times: Vec<f64> = (0..101).map(|k| k as f64 * 0.01).collect();
        let values: Vec<f64> = times.iter().map(|t| 0.5 * 3.0 * t * t).collect();
        let (v, a) = smoothed_derivatives(&times, &values);
        assert!((v[50] - 1.5).abs() < 1e-6);
        assert!((a[50] - 3.0).abs() < 1e-6);
    }

    #[test]
    fn bad_samples_are_rejected_with_their_index() {
        let p = vec![Point3::origin(); 6];
        let q = vec![UnitQuaternion::identity(); 6];
        let f = vec![vec![0.0]; 6];
        let t = vec![0.0, 0.1, 0.2, 0.2, 0.4, 0.5];
        assert!(matches!(
            Demonstration::new(t, p.clone(), q.clone(), f.clone()),
            Err(MotionError::NonIncreasingTime { index: 3, .. })
        ));
        let mut f2 = f.clone();
        f2[4] = vec![0.0, 1.0];
        let t = vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
        assert!(matches!(
            Demonstration::new(t, p, q, f2),
            Err(MotionError::FingerCountMismatch {
                index: 4,
                got: 2,
                expected: 1
            })
        ));
    }
}
