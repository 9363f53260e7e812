//! Detractor fields from ECVDs (Sec. 3.3): the Nadaraya–Watson blend of per-edge forces that
//! pushes the hand away from edges and opens the fingers around them, with a strength v(x) tied to
//! the phase so that it vanishes before the goal.
//!
//! The term enters each DMP as `−τ⁻² u_a` (see [`dmp`](super::dmp)); this module returns
//! `−u_a = v(x) Σ r_i c_i / Σ r_i`. For the hand it is a vector pointing away from the edges; for
//! a finger it is a scalar in the opening direction (the planner subtracts it from the proximal
//! angle), each edge's term signed by its gain: the target's edges open the finger, the
//! clutter's close it.
//!
//! [`reaching_field`] and [`finger_field`] are the reference sums, written as the paper writes
//! them; the planner evaluates the same fields with
//! [`DetractorEdges`](super::detractor_edges::DetractorEdges), whose tests compare the two.

use nalgebra::{Matrix3, Point3, Vector3};

use super::basis::GaussianBasis;
use super::canonical::CanonicalSystem;
use crate::perception::Ecvd;

/// Gains and length scales of both detractor fields. Forces are in the units of `a f(x)` in
/// Eq. (3) (metres, or radians for fingers, times the spring gain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetractorParams {
    /// h of the reaching weights `r_i = exp(−h |v_i − q|²)`, 1/m² (default `100`, i.e. 0.1 m).
    pub reach_weight_scale: f64,
    /// ϱ, scale of the reaching potential `ϱ exp(−½ d²/σ_d²)`, m² (default `2`).
    pub reach_scale: f64,
    /// σ_d, width of the reaching potential around an edge, m (default `0.05`).
    pub reach_width: f64,
    /// h of the finger weights along the finger frame's x, y, z, 1/m² (default `[400, 400, 1100]`).
    pub finger_weight_scales: [f64; 3],
    /// ρ, scale of the finger sigmoid, rad (default `200`).
    pub finger_scale: f64,
    /// σ_c² of the finger sigmoid `ρ(1 + exp(d/σ_c²))⁻¹`, m (default `0.02`).
    pub finger_edge_length: f64,
    /// Gain of the closing field near clutter edges relative to the opening one, 1 (default `8`).
    ///
    /// Measured with `grasplab demonstrations grasps --scene paddle-clutter --shipped --seeds 1
    /// --detractor ...` and a wine bottle in the approach corridor: with both gains at 1 the
    /// reactive reach touched it in 21 of 25 trials (the reverse check in 23), at 4 in 6, at 8 in
    /// none, with the demonstrations' mean reward 0.04, 0.18 and 0.13; raising the palm's
    /// `reach_scale` instead also avoided it but pushed the hand off the target (mean 0.03–0.06).
    pub clutter_closing: f64,
    /// Gain of the target's opening field while the hand reaches, with the reach's strength, 1
    /// (default `16`): the fingers' field then is `v_r (16 · target − 8 · clutter) + v_f · target`
    /// (each edge's term in one blend, see [`finger_field`]).
    ///
    /// The paper turns the fingers' field on for the last 30 % of the motion only, when its
    /// robot's fingers neared the object. The shipped reach covers most of its path in the first
    /// half: a thumb closed by the clutter field while it passed a wine bottle was still closed
    /// when the hand came down beside the paddle's handle at 45 % of the reach, pressed it with up
    /// to 577 N and knocked it off the table, and the late opening field could not open it in
    /// time. Measured by re-running the 165, 80 and 80 grasps of the three clutter scenes'
    /// learning runs (`grasplab bench grasp`, each trial again with `grasplab grasp --scene S
    /// --grasp=... --seed S·10000+n --json`): the paddle's mean reward 0.524 at 0, 0.540 at 4,
    /// 0.615 at 8, 0.659 at 16 and 0.641 at 32, with a press of more than 20 N on the target
    /// before the close in 15.8, 12.1, 11.5, 9.7 and 6.7 % of them (an experiment build; these
    /// sums give 0.656 at 16); at 16 the can 0.818 → 0.789 and the box 0.834 → 0.871 (presses 30
    /// → 29 % and 47 → 31 %), clutter contacts the same but for one of the box's 80 trials.
    /// Summing the target's and the clutter's fields apart instead of in one blend, the fingers
    /// opened into the clutter: contacts 22 → 26 % on the paddle's grasps at 16.
    pub reach_opening: f64,
    /// Gain of the reaching field of clutter evaluated at each fingertip, 1 (default `8`, see
    /// `clutter_closing`).
    pub tip_gain: f64,
    /// σ_d of the reaching field of clutter at the fingertips, m (default `0.05`, as at the palm).
    pub tip_width: f64,
    /// Largest acceleration the hand's detractor may add to the reach, m/s² (default `40`); a
    /// stronger push is scaled down to it, keeping its direction.
    ///
    /// The clutter gains above push hard where the open fingers pass close to clutter. Uncapped,
    /// a wine bottle beside the hand's rest pose kicked the planned hand to 1.7 m/s within 60 ms;
    /// the arm lagged its plan by up to 28 cm and the late, swinging hand knocked the watering
    /// can (a rim grasp scored 0 in 3 of 6 seeds). Measured with `grasplab grasp --scene
    /// watering-can-clutter --grasp=-0.027,-0.016,0.177,-0.030,-0.007,0.800 --seed 1..6
    /// --detractor max_acceleration=A` and `grasplab demonstrations grasps --scene paddle-clutter
    /// --shipped --seeds 3 --detractor max_acceleration=A`: at 4 and 8 the fingers touched the
    /// bottle in most trials; at 15–40 the arm tracks its plan within 2.7 mm, the rim grasp scores
    /// 0.46–0.78 in every seed without touching clutter, and the paddle's demonstrations touch
    /// clutter in 4 % of trials (2.7 % uncapped, 43 % at 20); at 80 the arm lags by 9–12 cm again.
    /// (Measured before the simulator's four Gauss–Seidel sweeps and before the can's bottle was
    /// moved to its place of today, `scenes/README.md` "Dense clutter"; the rim grasp's figures
    /// are of that scene, and the cap was not re-derived since.)
    pub max_acceleration: f64,
}

impl Default for DetractorParams {
    fn default() -> Self {
        Self {
            reach_weight_scale: 100.0,
            reach_scale: 2.0,
            reach_width: 0.05,
            finger_weight_scales: [400.0, 400.0, 1100.0],
            finger_scale: 200.0,
            finger_edge_length: 0.02,
            clutter_closing: 8.0,
            reach_opening: 16.0,
            tip_gain: 8.0,
            tip_width: 0.05,
            max_acceleration: 40.0,
        }
    }
}

impl DetractorParams {
    /// Sets the scalar parameter `name` (a field name) to `value`, for tuning from the CLI;
    /// refuses unknown names and non-finite or negative values.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        if !value.is_finite() || value < 0.0 {
            return Err(format!(
                "detractor {name}: {value} is not a finite value ≥ 0"
            ));
        }
        let field = match name {
            "reach_weight_scale" => &mut self.reach_weight_scale,
            "reach_scale" => &mut self.reach_scale,
            "reach_width" => &mut self.reach_width,
            "finger_scale" => &mut self.finger_scale,
            "finger_edge_length" => &mut self.finger_edge_length,
            "clutter_closing" => &mut self.clutter_closing,
            "reach_opening" => &mut self.reach_opening,
            "tip_gain" => &mut self.tip_gain,
            "tip_width" => &mut self.tip_width,
            "max_acceleration" => &mut self.max_acceleration,
            _ => {
                return Err(format!(
                    "unknown detractor parameter {name:?} (reach_weight_scale, reach_scale, \
                     reach_width, finger_scale, finger_edge_length, clutter_closing, \
                     reach_opening, tip_gain, tip_width, max_acceleration)"
                ));
            }
        };
        *field = value;
        Ok(())
    }
}

/// Log-weights below the largest by more than this are dropped (their weight is below e⁻²⁵,
/// about 1e-11 of the nearest edge's). The planner's sums ([`DetractorEdges`]) drop the same.
///
/// [`DetractorEdges`]: super::detractor_edges::DetractorEdges
pub(crate) const LOG_WEIGHT_CUTOFF: f64 = 25.0;

/// Below this strength v(x) a field is not evaluated: its push would be under 1e-4 of full.
pub const MIN_STRENGTH: f64 = 1e-4;

/// The strength v(x) = Σ ψ_i w_i x / Σ ψ_i of Sec. 3.3, with weights chosen so that v follows a
/// profile over the progress t/τ of the motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Strength {
    weights: Vec<f64>,
}

impl Strength {
    /// Strength for the reach: full during the first 70 % of the motion, fading to zero by 90 %.
    pub fn reaching(basis: &GaussianBasis, clock: &CanonicalSystem) -> Self {
        Self::from_profile(basis, clock, |p| 1.0 - smooth_step((p - 0.7) / 0.2))
    }

    /// Strength for the fingers: off during the first half of the motion, rising to full by 70 %,
    /// full during the last 30 % of the motion and back to zero at its end.
    pub fn fingers(basis: &GaussianBasis, clock: &CanonicalSystem) -> Self {
        Self::from_profile(basis, clock, |p| {
            smooth_step((p - 0.5) / 0.2) - smooth_step((p - 0.9) / 0.1)
        })
    }

    /// Strength following `profile(t/τ)`: each basis weight is the profile at its centre divided by
    /// the phase there, so that v ≈ profile where the bases are dense; the factor x in v makes it
    /// vanish as the phase decays after the motion.
    pub fn from_profile(
        basis: &GaussianBasis,
        clock: &CanonicalSystem,
        profile: impl Fn(f64) -> f64,
    ) -> Self {
        let weights = basis
            .centres()
            .iter()
            .map(|c| profile(clock.progress_at_phase(*c)).max(0.0) / c)
            .collect();
        Self { weights }
    }

    /// v(x).
    pub fn at(&self, basis: &GaussianBasis, x: f64) -> f64 {
        basis.weighted_sum(x, &self.weights)
    }

    /// v(x) from activations `psi` of phase `x`.
    pub fn at_from(&self, psi: &[f64], x: f64) -> f64 {
        GaussianBasis::weighted_sum_from(psi, x, &self.weights)
    }
}

/// 0 below 0, 1 above 1, a cubic in between.
fn smooth_step(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The part of `p − v` orthogonal to the edge through `v` along `e`: the vector from the edge to p.
fn from_edge(p: &Point3<f64>, e: &Ecvd) -> Vector3<f64> {
    let r = p - e.position();
    let dir = e.direction().into_inner();
    r - dir * r.dot(&dir)
}

/// Scratch space reused between steps so that a plan allocates once.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    log_weights: Vec<f64>,
}

/// `Σ r_i c_hi / Σ r_i` at the hand position `q` (world frame), without the strength: the radial
/// push of Sec. 3.3, `c_hi = ϱ d_i σ_d⁻² exp(−½ d_iᵀd_i σ_d⁻²)`, as a world-frame vector.
pub fn reaching_field(
    q: &Point3<f64>,
    ecvds_in_world: &[Ecvd],
    params: &DetractorParams,
    scratch: &mut Scratch,
) -> Vector3<f64> {
    if ecvds_in_world.is_empty() {
        return Vector3::zeros();
    }
    let lw = &mut scratch.log_weights;
    lw.clear();
    let mut max = f64::NEG_INFINITY;
    for e in ecvds_in_world {
        let l = -params.reach_weight_scale * (e.position() - q).norm_squared();
        max = max.max(l);
        lw.push(l);
    }
    let inv_var = 1.0 / (params.reach_width * params.reach_width);
    let (mut num, mut den) = (Vector3::zeros(), 0.0);
    for (e, l) in ecvds_in_world.iter().zip(lw.iter()) {
        if *l < max - LOG_WEIGHT_CUTOFF {
            continue;
        }
        let r = (l - max).exp();
        let d = from_edge(q, e);
        let c = d * (params.reach_scale * inv_var * (-0.5 * d.norm_squared() * inv_var).exp());
        num += c * r;
        den += r;
    }
    num / den
}

/// `Σ r_i g_i c_fi / Σ r_i` for a finger tip at `tip` (world frame) whose finger frame has
/// rotation `world_from_finger`, without the strength: `c_fi = ρ(1 + exp(d_i/σ_c²))⁻² exp(d_i/σ_c²)`,
/// the slope of the logistic sigmoid about each edge, and `g_i = gains[i]` the signed gain of the
/// i-th edge (positive opens the finger, negative closes it; 1 for every edge is the paper's sum).
/// One blend over every edge, so the edges nearest the tip decide whether it opens or closes.
///
/// # Panics
/// If `gains` and `ecvds_in_world` differ in length.
pub fn finger_field(
    tip: &Point3<f64>,
    world_from_finger: &Matrix3<f64>,
    ecvds_in_world: &[Ecvd],
    gains: &[f64],
    params: &DetractorParams,
    scratch: &mut Scratch,
) -> f64 {
    assert_eq!(gains.len(), ecvds_in_world.len(), "one gain per edge");
    if ecvds_in_world.is_empty() {
        return 0.0;
    }
    // r_i = exp(−(v_i − p)ᵀ H (v_i − p)) with H diagonal in the finger frame: H_world = R H Rᵀ.
    let h = Matrix3::from_diagonal(&Vector3::from(params.finger_weight_scales));
    let h_world = world_from_finger * h * world_from_finger.transpose();
    let lw = &mut scratch.log_weights;
    lw.clear();
    let mut max = f64::NEG_INFINITY;
    for e in ecvds_in_world {
        let r = e.position() - tip;
        let l = -r.dot(&(h_world * r));
        max = max.max(l);
        lw.push(l);
    }
    let (mut num, mut den) = (0.0, 0.0);
    for ((e, l), g) in ecvds_in_world.iter().zip(lw.iter()).zip(gains) {
        if *l < max - LOG_WEIGHT_CUTOFF {
            continue;
        }
        let r = (l - max).exp();
        let d = from_edge(tip, e).norm() / params.finger_edge_length;
        // ρ eᵈ/(1 + eᵈ)² written with e⁻ᵈ so that it cannot overflow for distant edges.
        let en = (-d).exp();
        let c = params.finger_scale * en / ((1.0 + en) * (1.0 + en));
        num += g * c * r;
        den += r;
    }
    num / den
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaching_field_points_away_from_the_edge_and_decays() {
        let edge = [Ecvd::new(Point3::origin(), Vector3::z()).unwrap()];
        let params = DetractorParams::default();
        let mut scratch = Scratch::default();
        let near = reaching_field(&Point3::new(0.03, 0.0, 0.0), &edge, &params, &mut scratch);
        let far = reaching_field(&Point3::new(0.3, 0.0, 0.0), &edge, &params, &mut scratch);
        assert!(near.x > 0.0 && near.y.abs() < 1e-12);
        assert!(far.norm() < 1e-3 * near.norm());
    }

    #[test]
    fn set_changes_one_named_field_and_refuses_the_rest() {
        let mut p = DetractorParams::default();
        p.set("tip_gain", 3.0).unwrap();
        assert_eq!(p.tip_gain, 3.0);
        assert_eq!(
            DetractorParams {
                tip_gain: DetractorParams::default().tip_gain,
                ..p
            },
            DetractorParams::default()
        );
        assert!(p.set("tip_gian", 1.0).unwrap_err().contains("tip_gain"));
        assert!(p.set("reach_scale", f64::NAN).is_err());
        assert!(p.set("reach_scale", -1.0).is_err());
    }

    #[test]
    fn finger_field_is_largest_on_the_edge() {
        let edge = [Ecvd::new(Point3::origin(), Vector3::z()).unwrap()];
        let params = DetractorParams::default();
        let mut s = Scratch::default();
        let r = Matrix3::identity();
        let on = finger_field(&Point3::origin(), &r, &edge, &[1.0], &params, &mut s);
        let off = finger_field(
            &Point3::new(0.1, 0.0, 0.0),
            &r,
            &edge,
            &[1.0],
            &params,
            &mut s,
        );
        assert!((on - params.finger_scale / 4.0).abs() < 1e-9);
        assert!(off > 0.0 && off < 0.1 * on);
    }

    #[test]
    fn finger_field_follows_the_nearer_edge_where_gains_differ_in_sign() {
        // An opening edge at x = 0 and a closing one at x = 0.06, both along z.
        let edges = [
            Ecvd::new(Point3::origin(), Vector3::z()).unwrap(),
            Ecvd::new(Point3::new(0.06, 0.0, 0.0), Vector3::z()).unwrap(),
        ];
        let gains = [1.0, -8.0];
        let params = DetractorParams::default();
        let mut s = Scratch::default();
        let r = Matrix3::identity();
        let at = |x: f64, s: &mut Scratch| {
            finger_field(&Point3::new(x, 0.0, 0.0), &r, &edges, &gains, &params, s)
        };
        assert!(
            at(0.005, &mut s) > 0.0,
            "beside the opening edge the finger opens"
        );
        assert!(at(0.055, &mut s) < 0.0, "beside the closing edge it closes");
        // Two separate blends, one per sign, would close it beside the opening edge.
        let tip = Point3::new(0.005, 0.0, 0.0);
        let apart = finger_field(&tip, &r, &edges[..1], &gains[..1], &params, &mut s)
            + finger_field(&tip, &r, &edges[1..], &gains[1..], &params, &mut s);
        assert!(apart < 0.0, "{apart}");
    }

    #[test]
    fn strengths_follow_the_papers_timing() {
        let basis = GaussianBasis::new(30, 4.6);
        let clock = CanonicalSystem::new(4.6, 1.0);
        let reach = Strength::reaching(&basis, &clock);
        let fingers = Strength::fingers(&basis, &clock);
        let at = |s: &Strength, p: f64| s.at(&basis, clock.phase(p));
        assert!(at(&reach, 0.3) > 0.8 && at(&reach, 0.95) < 0.1);
        assert!(at(&fingers, 0.8) > 0.8 && at(&fingers, 0.3) < 0.3);
        assert!(at(&reach, 1.3) < 1e-3 && at(&fingers, 1.3) < 1e-3);
    }
}
