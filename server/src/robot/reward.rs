//! The grasp reward: how little the fingers moved while the hand lifted and held the object
//! (Section 4.2.1 of the paper), 0 when the object was not lifted or dropped.
//!
//! The paper rewards a trial "depending on how little the fingers moved while lifting the
//! object": a stable grasp holds the object where the fingers stalled, while a poor one lets it
//! slip or twist and the still-squeezing fingers close further. The formula:
//!
//! ```text
//! m = Σ_f |θ_f(end of hold) − θ_f(start of lift)|        (the three proximal angles, rad)
//! reward = exp(−max(0, m − settle_allowance) / motion_scale)
//!                                   if the object rose by ≥ min_rise_fraction · lift height
//!                                   and is still held at the end,
//!          0                        otherwise.
//! ```
//!
//! The scale, 0.5 rad, is set by what the simulated hand does (its fingers ratchet: a stopped
//! finger can close further but not be pushed open, as the BH8's worm gears). Measured with
//! `grasplab grasp --scene wooden-box` over seeds 1–10: the fingers of a firm grasp close by
//! 0.1–0.2 rad in total as the object's weight comes on, a centred but off-balance grasp by
//! about 0.3 rad; among random grasps that lift, objects that slip or twist in the hand drag the
//! squeezing fingers 0.6–1.4 rad.
//!
//! The allowance, 0.1 rad, is that settling: the motion every firm grasp shows as the object's
//! weight loads the fingers is not instability, so it costs nothing (firm grasps score
//! 1.0–0.82, the off-balance one 0.67, slipping ones 0.37–0.07). It also sets the reward's scale
//! against the learner's exploration rate: CGB converges on a grasp once its merit μ + σ beats
//! the merit σ_a = 0.75 of unexplored grasps (Section 2.6 sets σ_a = 0.75 "with the rewards in
//! the grasping task set to be within the range 0 to 1", and Figure 12's curves climb above that
//! line), and without the allowance the watering can's most stable grasps earned 0.77 on
//! average, level with σ_a, so its sessions kept exploring to the end. (Sessions now run with
//! σ_a = 0.2 unless they set it, which firm grasps beat by more.) The allowance is
//! monotone in m: it reorders no two grasps (`server/docs/landscapes/` measures both).

use serde::{Deserialize, Serialize};

/// Parameters of the reward formula.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RewardParams {
    /// Finger motion beyond the allowance that scales the reward down to e⁻¹, rad (default
    /// `0.5`).
    pub motion_scale: f64,
    /// Finger motion that costs nothing: the settling of a firm grasp as the object's weight
    /// comes on, rad (default `0.1`).
    pub settle_allowance: f64,
    /// Fraction of the commanded lift height the object must rise to count as lifted
    /// (default `0.5`).
    pub min_rise_fraction: f64,
}

impl Default for RewardParams {
    fn default() -> Self {
        Self {
            motion_scale: 0.5,
            settle_allowance: 0.1,
            min_rise_fraction: 0.5,
        }
    }
}

/// What a trial measured during the lift and hold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LiftMeasurement {
    /// The commanded lift height, m.
    pub lift_height: f64,
    /// How far the object's origin rose from before the lift to the end of the hold, m.
    pub object_rise: f64,
    /// Total proximal finger motion from the start of the lift to the end of the hold, rad.
    pub finger_motion: f64,
    /// How far the object moved relative to the palm over the same span, m.
    pub slip: f64,
    /// Whether the object was touching the hand at the end of the hold.
    pub held_at_end: bool,
    /// Whether the object rose by at least half the lift at some point and was not held at the end.
    pub dropped: bool,
}

impl LiftMeasurement {
    /// A trial that never lifted anything (aborted, or the hand closed on nothing).
    pub fn nothing(lift_height: f64) -> Self {
        Self {
            lift_height,
            object_rise: 0.0,
            finger_motion: 0.0,
            slip: 0.0,
            held_at_end: false,
            dropped: false,
        }
    }

    /// Whether the object counts as lifted under `params`.
    pub fn lifted(&self, params: &RewardParams) -> bool {
        self.held_at_end && self.object_rise >= params.min_rise_fraction * self.lift_height
    }
}

/// The reward in [0, 1] of a lift (formula in the module documentation).
pub fn reward(lift: &LiftMeasurement, params: &RewardParams) -> f64 {
    if !lift.lifted(params) || !lift.finger_motion.is_finite() {
        return 0.0;
    }
    (-(lift.finger_motion - params.settle_allowance).max(0.0) / params.motion_scale)
        .exp()
        .clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn held(rise: f64, motion: f64) -> LiftMeasurement {
        LiftMeasurement {
            lift_height: 0.12,
            object_rise: rise,
            finger_motion: motion,
            slip: 0.0,
            held_at_end: true,
            dropped: false,
        }
    }

    #[test]
    fn a_still_grasp_scores_one_and_motion_lowers_it() {
        let p = RewardParams::default();
        assert_eq!(reward(&held(0.12, 0.0), &p), 1.0);
        let a = reward(&held(0.12, 0.15), &p);
        let b = reward(&held(0.12, 0.3), &p);
        assert!(1.0 > a && a > b && b > 0.0, "{a} {b}");
    }

    #[test]
    fn settling_within_the_allowance_costs_nothing_and_beyond_it_costs_as_before() {
        let p = RewardParams::default();
        assert_eq!(reward(&held(0.12, p.settle_allowance), &p), 1.0);
        assert_eq!(reward(&held(0.12, 0.5 * p.settle_allowance), &p), 1.0);
        let beyond = reward(&held(0.12, p.settle_allowance + p.motion_scale), &p);
        assert!((beyond - (-1.0f64).exp()).abs() < 1e-12, "{beyond}");
    }

    #[test]
    fn not_lifted_or_dropped_scores_zero() {
        let p = RewardParams::default();
        assert_eq!(
            reward(&held(0.03, 0.0), &p),
            0.0,
            "rose less than half the lift"
        );
        let mut dropped = held(0.0, 0.0);
        dropped.held_at_end = false;
        dropped.dropped = true;
        assert_eq!(reward(&dropped, &p), 0.0);
        assert_eq!(reward(&LiftMeasurement::nothing(0.12), &p), 0.0);
    }
}
