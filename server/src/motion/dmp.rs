//! A discrete one-dimensional DMP (Eq. 3), learned from a demonstration by locally weighted
//! regression in closed form (Sec. 3.1).
//!
//! With τ the duration (see [`canonical`](super::canonical)), one step integrates
//! `τ² ÿ = α_z(β_z(g − y) − τ ẏ) + a f(x) + u`, where `u = −u_a` is the detractor term of Sec. 3.3.

use super::amplitude::AmplitudeRule;
use super::basis::GaussianBasis;

/// Gains and sizes of the transformation and canonical systems.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmpParams {
    /// Spring gain α_z (default `25`).
    pub alpha_z: f64,
    /// Spring ratio β_z; `α_z / 4` is critically damped (default `6.25`).
    pub beta_z: f64,
    /// Phase decay α_x: the phase at `t = τ` is `exp(−α_x)` (default `4.6`, about 0.01).
    pub alpha_x: f64,
    /// Number M of Gaussian basis functions (default `30`).
    pub basis_count: usize,
}

impl Default for DmpParams {
    fn default() -> Self {
        Self {
            alpha_z: 25.0,
            beta_z: 6.25,
            alpha_x: 4.6,
            basis_count: 30,
        }
    }
}

/// Position, velocity and acceleration of one DMP at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DmpState {
    /// Position y.
    pub y: f64,
    /// Velocity ẏ per second.
    pub yd: f64,
    /// Acceleration ÿ per second squared (of the last step).
    pub ydd: f64,
}

/// One learned DMP: the weights w of f(x) and the start and goal of its training data.
#[derive(Debug, Clone, PartialEq)]
pub struct Dmp {
    weights: Vec<f64>,
    training_start: f64,
    training_goal: f64,
}

impl Dmp {
    /// A DMP with given weights (one per basis function) and training start and goal.
    pub fn from_weights(weights: Vec<f64>, training_start: f64, training_goal: f64) -> Self {
        Self {
            weights,
            training_start,
            training_goal,
        }
    }

    /// Learns the weights from samples at phases `phases` (one per sample) of a motion of
    /// duration `tau`: positions `q`, velocities `qd`, accelerations `qdd`. The goal is the last
    /// position and the start the first (Sec. 3.1):
    /// `w_i = (Σ ψ_i x² )⁻¹ Σ ψ_i x (τ² q̈ − α_z(β_z(g − q) − τ q̇)) a⁻¹`.
    pub fn learn(
        basis: &GaussianBasis,
        params: &DmpParams,
        tau: f64,
        phases: &[f64],
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
    ) -> Self {
        let start = q[0];
        let goal = q[q.len() - 1];
        let a = AmplitudeRule::training_amplitude(goal - start);
        let mut num = vec![0.0; basis.len()];
        let mut den = vec![0.0; basis.len()];
        let mut psi = vec![0.0; basis.len()];
        for k in 0..phases.len() {
            let x = phases[k];
            let target = (tau * tau * qdd[k]
                - params.alpha_z * (params.beta_z * (goal - q[k]) - tau * qd[k]))
                / a;
            basis.activations_into(x, &mut psi);
            for i in 0..basis.len() {
                num[i] += psi[i] * x * target;
                den[i] += psi[i] * x * x;
            }
        }
        let weights = num
            .iter()
            .zip(&den)
            .map(|(n, d)| if *d > 1e-12 { n / d } else { 0.0 })
            .collect();
        Self {
            weights,
            training_start: start,
            training_goal: goal,
        }
    }

    /// The weights w of the forcing term.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The first position of the training data, y0_T.
    pub fn training_start(&self) -> f64 {
        self.training_start
    }

    /// The last position of the training data, g_T.
    pub fn training_goal(&self) -> f64 {
        self.training_goal
    }

    /// The amplitude for a new start and goal under `rule`.
    pub fn amplitude(&self, rule: AmplitudeRule, start: f64, goal: f64) -> f64 {
        rule.amplitude(goal - start, self.training_goal - self.training_start)
    }

    /// One fixed step of `dt` seconds at phase `x` (semi-implicit Euler): returns the new state.
    /// `external` is the detractor term `u = −u_a` in the same units as `a f(x)`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        basis: &GaussianBasis,
        params: &DmpParams,
        state: DmpState,
        x: f64,
        tau: f64,
        goal: f64,
        amplitude: f64,
        external: f64,
        dt: f64,
    ) -> DmpState {
        let psi = basis.activations(x);
        self.step_with(params, &psi, state, x, tau, goal, amplitude, external, dt)
    }

    /// One fixed step like [`step`](Self::step), with the activations `psi` of phase `x`
    /// computed once for every DMP of the motion.
    #[allow(clippy::too_many_arguments)]
    pub fn step_with(
        &self,
        params: &DmpParams,
        psi: &[f64],
        state: DmpState,
        x: f64,
        tau: f64,
        goal: f64,
        amplitude: f64,
        external: f64,
        dt: f64,
    ) -> DmpState {
        let f = GaussianBasis::weighted_sum_from(psi, x, &self.weights);
        let ydd = (params.alpha_z * (params.beta_z * (goal - state.y) - tau * state.yd)
            + amplitude * f
            + external)
            / (tau * tau);
        let yd = state.yd + ydd * dt;
        DmpState {
            y: state.y + yd * dt,
            yd,
            ydd,
        }
    }

    /// Integrates from `start` (at rest) to `goal` over `steps` fixed steps of `dt` seconds with
    /// no detractor; returns the positions at `t = 0, dt, …, steps·dt`.
    #[allow(clippy::too_many_arguments)]
    pub fn rollout(
        &self,
        basis: &GaussianBasis,
        params: &DmpParams,
        rule: AmplitudeRule,
        tau: f64,
        start: f64,
        goal: f64,
        dt: f64,
        steps: usize,
    ) -> Vec<f64> {
        let clock = super::canonical::CanonicalSystem::new(params.alpha_x, tau);
        let factor = clock.step_factor(dt);
        let a = self.amplitude(rule, start, goal);
        let mut state = DmpState {
            y: start,
            ..DmpState::default()
        };
        let mut x = 1.0;
        let mut out = Vec::with_capacity(steps + 1);
        out.push(start);
        for _ in 0..steps {
            state = self.step(basis, params, state, x, tau, goal, a, 0.0, dt);
            x *= factor;
            out.push(state.y);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::canonical::CanonicalSystem;

    /// A minimum-jerk motion 0 → 1 over one second with a bump, sampled finely.
    fn demo() -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = 501;
        let dt = 1.0 / (n - 1) as f64;
        let mut q = Vec::new();
        for k in 0..n {
            let s = k as f64 * dt;
            let mj = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            q.push(mj + 0.2 * (std::f64::consts::PI * s).sin().powi(2));
        }
        let diff = |v: &[f64]| -> Vec<f64> {
            (0..v.len())
                .map(|k| {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(v.len() - 1));
                    (v[b] - v[a]) / ((b - a) as f64 * dt)
                })
                .collect()
        };
        let qd = diff(&q);
        let qdd = diff(&qd);
        let t = (0..n).map(|k| k as f64 * dt).collect();
        (t, q, qd, qdd)
    }

    #[test]
    fn learned_dmp_reproduces_its_demonstration() {
        let params = DmpParams::default();
        let basis = GaussianBasis::new(params.basis_count, params.alpha_x);
        let (t, q, qd, qdd) = demo();
        let clock = CanonicalSystem::new(params.alpha_x, 1.0);
        let phases: Vec<f64> = t.iter().map(|t| clock.phase(*t)).collect();
        let dmp = Dmp::learn(&basis, &params, 1.0, &phases, &q, &qd, &qdd);
        let path = dmp.rollout(
            &basis,
            &params,
            AmplitudeRule::default(),
            1.0,
            0.0,
            1.0,
            0.002,
            500,
        );
        let rmse = (path
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / q.len() as f64)
            .sqrt();
        assert!(rmse < 0.01, "rmse {rmse}");
    }

    #[test]
    fn doubling_tau_doubles_the_duration() {
        let params = DmpParams::default();
        let basis = GaussianBasis::new(params.basis_count, params.alpha_x);
        let (t, q, qd, qdd) = demo();
        let clock = CanonicalSystem::new(params.alpha_x, 1.0);
        let phases: Vec<f64> = t.iter().map(|t| clock.phase(*t)).collect();
        let dmp = Dmp::learn(&basis, &params, 1.0, &phases, &q, &qd, &qdd);
        let rule = AmplitudeRule::default();
        let fast = dmp.rollout(&basis, &params, rule, 1.0, 0.0, 1.0, 0.001, 1000);
        let slow = dmp.rollout(&basis, &params, rule, 2.0, 0.0, 1.0, 0.001, 2000);
        for k in (0..=1000).step_by(50) {
            assert!(
                (fast[k] - slow[2 * k]).abs() < 5e-3,
                "at {k}: {} vs {}",
                fast[k],
                slow[2 * k]
            );
        }
    }
}
