//! The orientation DMP of Ude et al. (2014): the quaternion form of Eq. (3) that turns the hand
//! smoothly to the grasp orientation.
//!
//! With τ the duration and ω the angular velocity in the world frame:
//! `τ² ω̇ = α_z(β_z log(g q⁻¹) − τ ω) + f(x)`, `q(t + dt) = exp(ω dt) q(t)`, where `log` returns
//! the rotation vector (axis times angle). The forcing term is learned in the task frame of the
//! demonstration and replayed in the task frame of the new reach, and it is not scaled (a = 1):
//! the rotation of a grasp does not grow with the size of the reach.

use nalgebra::{UnitQuaternion, Vector3};

use super::basis::GaussianBasis;
use super::dmp::DmpParams;

/// A learned orientation DMP: three weight vectors (one per rotation-vector axis, task frame).
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationDmp {
    weights: [Vec<f64>; 3],
}

/// Orientation and angular velocity (rad/s, world frame) of the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationState {
    /// The orientation, world_from_hand.
    pub world_from_hand: UnitQuaternion<f64>,
    /// The angular velocity in the world frame, rad/s.
    pub omega_in_world: Vector3<f64>,
}

impl OrientationDmp {
    /// An orientation DMP with no forcing term: a critically damped turn to the goal.
    pub fn unforced(basis: &GaussianBasis) -> Self {
        let zero = vec![0.0; basis.len()];
        Self {
            weights: [zero.clone(), zero.clone(), zero],
        }
    }

    /// Learns the forcing weights from orientations `q`, angular velocities `omega` and angular
    /// accelerations `omega_dot`, all already rotated into the demonstration's task frame.
    pub fn learn(
        basis: &GaussianBasis,
        params: &DmpParams,
        tau: f64,
        phases: &[f64],
        q: &[UnitQuaternion<f64>],
        omega: &[Vector3<f64>],
        omega_dot: &[Vector3<f64>],
    ) -> Self {
        let goal = q[q.len() - 1];
        let m = basis.len();
        let mut num = [vec![0.0; m], vec![0.0; m], vec![0.0; m]];
        let mut den = vec![0.0; m];
        let mut psi = vec![0.0; m];
        for k in 0..phases.len() {
            let x = phases[k];
            let error = (goal * q[k].inverse()).scaled_axis();
            let target = omega_dot[k] * tau * tau
                - (error * params.beta_z - omega[k] * tau) * params.alpha_z;
            basis.activations_into(x, &mut psi);
            for i in 0..m {
                den[i] += psi[i] * x * x;
                for (axis, n) in num.iter_mut().enumerate() {
                    n[i] += psi[i] * x * target[axis];
                }
            }
        }
        let solve = |n: &Vec<f64>| -> Vec<f64> {
            n.iter()
                .zip(&den)
                .map(|(n, d)| if *d > 1e-12 { n / d } else { 0.0 })
                .collect()
        };
        Self {
            weights: [solve(&num[0]), solve(&num[1]), solve(&num[2])],
        }
    }

    /// The weights, one vector per task axis.
    pub fn weights(&self) -> &[Vec<f64>; 3] {
        &self.weights
    }

    /// The forcing term at phase `x`, in the task frame.
    pub fn forcing_in_task(&self, basis: &GaussianBasis, x: f64) -> Vector3<f64> {
        Vector3::new(
            basis.weighted_sum(x, &self.weights[0]),
            basis.weighted_sum(x, &self.weights[1]),
            basis.weighted_sum(x, &self.weights[2]),
        )
    }

    /// The forcing term from activations `psi` of phase `x`, in the task frame.
    pub fn forcing_in_task_from(&self, psi: &[f64], x: f64) -> Vector3<f64> {
        Vector3::new(
            GaussianBasis::weighted_sum_from(psi, x, &self.weights[0]),
            GaussianBasis::weighted_sum_from(psi, x, &self.weights[1]),
            GaussianBasis::weighted_sum_from(psi, x, &self.weights[2]),
        )
    }

    /// One fixed step of `dt` seconds towards `goal` with the forcing term `forcing_in_world`.
    pub fn step(
        params: &DmpParams,
        state: OrientationState,
        tau: f64,
        goal: &UnitQuaternion<f64>,
        forcing_in_world: &Vector3<f64>,
        dt: f64,
    ) -> OrientationState {
        let error = (goal * state.world_from_hand.inverse()).scaled_axis();
        let omega_dot = ((error * params.beta_z - state.omega_in_world * tau) * params.alpha_z
            + forcing_in_world)
            / (tau * tau);
        let omega = state.omega_in_world + omega_dot * dt;
        let q = UnitQuaternion::from_scaled_axis(omega * dt) * state.world_from_hand;
        OrientationState {
            world_from_hand: q,
            omega_in_world: omega,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unforced_orientation_dmp_reaches_its_goal_smoothly() {
        let params = DmpParams::default();
        let goal = UnitQuaternion::from_euler_angles(0.5, -1.0, 2.0);
        let mut state = OrientationState {
            world_from_hand: UnitQuaternion::identity(),
            omega_in_world: Vector3::zeros(),
        };
        let mut max_step: f64 = 0.0;
        for _ in 0..1500 {
            let next = OrientationDmp::step(&params, state, 1.0, &goal, &Vector3::zeros(), 0.001);
            max_step = max_step.max(next.world_from_hand.angle_to(&state.world_from_hand));
            state = next;
        }
        assert!(state.world_from_hand.angle_to(&goal) < 1e-3);
        assert!(max_step < 0.02, "largest turn in one ms: {max_step} rad");
    }
}
