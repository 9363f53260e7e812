//! Settings of the simulated trial: physics step, finger drives, closing, lifting, holding, and
//! the sample periods and tolerances the trial works with.

use crate::robot::reward::RewardParams;
use crate::robot::safety::SafetyParams;

/// How the simulator runs a trial. Every field has a default that the tests and benchmarks use.
#[derive(Debug, Clone, PartialEq)]
pub struct SimParams {
    /// Fixed physics time step, s (default `1/400`).
    pub dt: f64,
    /// Solver iterations per step; rapier runs them as substeps of `dt` (default `4`).
    pub solver_iterations: usize,
    /// Gauss–Seidel sweeps of the velocity solve within each substep (rapier's
    /// `num_internal_pgs_iterations`, default `4`; rapier's own default is 1). One sweep leaves
    /// the friction of a squeezed light object unconverged: with it the 90 g paddle slid and
    /// rolled 2–14 cm in a three-finger grip that holds it (the fingers press 15–30 N against
    /// 0.9 N of weight) and its handle grasps scored 0.03–0.2; with 40 substeps, the converged
    /// reference, the same grasps score 0.53–0.81, and 4 sweeps give that level (mean 0.66
    /// against 0.66 over 8 grasps × 5 seeds, 0.13 with one sweep) for little time:
    /// `grasplab bench sim --scene wooden-box` ran its 7 trials at 8.7–9.1× real time with 4
    /// sweeps and at 9.4× with one (single runs, the rewards not the same trial for trial),
    /// where 40 substeps cost 10× the wall time of 4.
    pub solver_pgs_iterations: usize,
    /// Time the objects settle on the table before the reach, s (default `0.2`).
    pub settle_time: f64,
    /// A planned hand pose counts as reachable when inverse kinematics gets this close, m
    /// (default `0.005`); a farther sample aborts the trial as unreachable.
    pub reach_position_tolerance: f64,
    /// … and this close in orientation, rad (default `0.05`).
    pub reach_orientation_tolerance: f64,
    /// Largest joint step between two samples of a reach before [`crate::robot::reach::joint_path`]
    /// re-solves the sample continuously from the previous one, rad (default `∞`: off). The
    /// remote backend always applies the rule (0.1 rad) to what it sends a real arm; the
    /// simulated arm follows inverse-kinematics branch changes as it did before the rule, since
    /// with it the paddle's random grasps lift in 23 % instead of 40 % of the trials (`bench
    /// landscape --scene paddle`), for reasons not yet found, and its learned results sank.
    pub reach_max_joint_step: f64,
    /// Arm servo stiffness per unit inertia, 1/s² (default `(2π · 150 Hz)² ≈ 8.9e5`).
    pub arm_stiffness: f64,
    /// Arm servo damping per unit inertia, 1/s (default `2 · 2π · 150 Hz ≈ 1885`, critical).
    pub arm_damping: f64,
    /// Proximal finger drive stiffness, N m/rad (default `30`).
    pub finger_stiffness: f64,
    /// Proximal finger drive damping, N m s/rad (default `0.6`).
    pub finger_damping: f64,
    /// Largest proximal finger torque (the stall torque), N m (default `1.5`; about 15 N at a
    /// fingertip 0.1 m out, the BH8-280's rated fingertip force).
    pub finger_max_torque: f64,
    /// Spread drive stiffness, N m/rad (default `40`).
    pub spread_stiffness: f64,
    /// Largest spread torque, N m (default `3`).
    pub spread_max_torque: f64,
    /// Coulomb friction of the robot's surfaces (default `1.0`, rubber finger pads; a contact
    /// uses the average of its two surfaces' coefficients, rapier's default rule).
    pub hand_friction: f64,
    /// Rate at which all fingers close, rad/s (default `1.2`).
    pub close_rate: f64,
    /// A finger counts as stalled once its target leads its angle by this much, rad
    /// (default `0.08`).
    pub stall_lag: f64,
    /// A finger within this of its closed limit counts as closed on nothing, rad (default `0.02`).
    pub closed_margin: f64,
    /// After stalling, the target is held this far beyond the stall angle so the motor keeps
    /// squeezing at its torque limit, rad (default `0.3`). A stopped finger cannot be pushed
    /// open (the worm gear's ratchet, see the trial runner's `Grip`).
    pub squeeze: f64,
    /// Longest closing phase, s (default `2.5`).
    pub close_timeout: f64,
    /// Time after the last finger stalls before the lift starts, s (default `0.2`).
    pub close_settle: f64,
    /// Lift height, m (default `0.12`).
    pub lift_height: f64,
    /// Lift duration, s (default `1.0`).
    pub lift_duration: f64,
    /// Period of the lift's joint-space path, solved by inverse kinematics and interpolated
    /// between samples, s (default `0.01`, the plan's period).
    pub lift_sample_period: f64,
    /// Hold duration, s (default `1.0`).
    pub hold_duration: f64,
    /// Period of the recorded trajectory samples, s (default `0.02`).
    pub sample_period: f64,
    /// Reward formula parameters.
    pub reward: RewardParams,
    /// The limits every reach is timed to and checked against (default
    /// [`SafetyParams::simulated`]; [`SafetyParams::default`] for the real PA-10's).
    pub safety: SafetyParams,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt: 1.0 / 400.0,
            solver_iterations: 4,
            solver_pgs_iterations: 4,
            settle_time: 0.2,
            reach_position_tolerance: 0.005,
            reach_orientation_tolerance: 0.05,
            reach_max_joint_step: f64::INFINITY,
            arm_stiffness: (2.0 * std::f64::consts::PI * 150.0).powi(2),
            arm_damping: 2.0 * 2.0 * std::f64::consts::PI * 150.0,
            finger_stiffness: 30.0,
            finger_damping: 0.6,
            finger_max_torque: 1.5,
            spread_stiffness: 40.0,
            spread_max_torque: 3.0,
            hand_friction: 1.0,
            close_rate: 1.2,
            stall_lag: 0.08,
            closed_margin: 0.02,
            squeeze: 0.3,
            close_timeout: 2.5,
            close_settle: 0.2,
            lift_height: 0.12,
            lift_duration: 1.0,
            lift_sample_period: 0.01,
            hold_duration: 1.0,
            sample_period: 0.02,
            reward: RewardParams::default(),
            safety: SafetyParams::simulated(),
        }
    }
}

impl SimParams {
    /// The defaults, with the arm held to the real PA-10's limits (`SafetyParams::default()`:
    /// the URDF speeds, 20 rad/s²) when `real`, to the simulator's own otherwise.
    pub fn at_limits(real: bool) -> Self {
        Self {
            safety: if real {
                SafetyParams::default()
            } else {
                SafetyParams::simulated()
            },
            ..Self::default()
        }
    }
}
