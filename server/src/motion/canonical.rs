//! The canonical system: the phase clock shared by every DMP of one motion.
//!
//! Convention (stated once for the whole module): τ is the duration of the motion in seconds and
//! the phase obeys `τ ẋ = −α_x x`, so `x(t) = exp(−α_x t / τ)` runs from 1 at the start to
//! `exp(−α_x)` at `t = τ`. The paper writes `ẋ = −τx` with τ as a rate; with τ as a duration the
//! transformation system of Eq. (3) reads `τ² ÿ = α_z(β_z(g − y) − τ ẏ) + a f(x)`, which is
//! Eq. (3) multiplied by τ² with the same meaning of every other symbol.

/// A phase clock `x(t) = exp(−α_x t / τ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CanonicalSystem {
    alpha_x: f64,
    tau: f64,
}

impl CanonicalSystem {
    /// A clock for a motion of duration `tau` (seconds, > 0) with decay `alpha_x` (> 0).
    ///
    /// Panics if either is not positive and finite: callers validate parameters first.
    pub fn new(alpha_x: f64, tau: f64) -> Self {
        assert!(
            alpha_x > 0.0 && alpha_x.is_finite(),
            "alpha_x must be positive"
        );
        assert!(tau > 0.0 && tau.is_finite(), "tau must be positive");
        Self { alpha_x, tau }
    }

    /// The phase decay constant α_x.
    pub fn alpha_x(&self) -> f64 {
        self.alpha_x
    }

    /// The duration τ in seconds.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// The phase at time `t` seconds after the start.
    pub fn phase(&self, t: f64) -> f64 {
        (-self.alpha_x * t / self.tau).exp()
    }

    /// The phase factor of one fixed step of `dt` seconds: `x(t + dt) = x(t) * step_factor(dt)`.
    pub fn step_factor(&self, dt: f64) -> f64 {
        (-self.alpha_x * dt / self.tau).exp()
    }

    /// The fraction of the motion `t / τ` at which the phase equals `x` (the inverse of
    /// [`phase`](Self::phase), in units of τ).
    pub fn progress_at_phase(&self, x: f64) -> f64 {
        -x.ln() / self.alpha_x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_runs_from_one_and_scales_with_tau() {
        let slow = CanonicalSystem::new(4.0, 2.0);
        let fast = CanonicalSystem::new(4.0, 1.0);
        assert_eq!(slow.phase(0.0), 1.0);
        assert!((slow.phase(2.0) - fast.phase(1.0)).abs() < 1e-15);
        let x = slow.phase(0.3) * slow.step_factor(0.1);
        assert!((x - slow.phase(0.4)).abs() < 1e-15);
        assert!((slow.progress_at_phase(slow.phase(1.0)) - 0.5).abs() < 1e-12);
    }
}
