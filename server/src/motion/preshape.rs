//! Finger preshaping (Sec. 3.1): a contact plane per finger from nearby ECVDs, turned into a goal
//! angle of the finger through the hand's kinematics, and never closed so far that the finger
//! would meet an edge on the way in.
//!
//! The paper places the fingertip on the contact line `y = p̃_y + tan(φ) x`; its finger "always
//! opened sufficiently to accept the object without colliding with it". Two things stand between
//! the formula and that promise here. The tip is a point while the finger has a thickness, so the
//! line is moved out by half the finger's thickness plus a clearance before the angle is solved.
//! And the line averages every weighted edge, the object's far side and top included, so it can
//! lie inside the near face; a finger closed to it meets the object's rim while the hand comes
//! down. So the goal is also limited to the most closed angle at which the finger, carried along
//! its approach (the finger frame's x, the palm normal), passes every edge in its plane with the
//! clearance to spare.

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::hand::HandKinematics;
use crate::perception::Ecvd;

/// Length constants of the ECVD weights `w_i = exp(−Σ v_i²/σ²)` in the finger frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreshapeParams {
    /// σ_x along the open finger (default `0.12 m`, about the finger's length).
    pub sigma_x: f64,
    /// σ_y along the closing direction (default `0.08 m`).
    pub sigma_y: f64,
    /// σ_z along the flexion axis (default `0.03 m`, about the finger's width).
    pub sigma_z: f64,
    /// Below this total weight no plane is estimated and the fallback angle is kept (default `1e-6`).
    pub min_total_weight: f64,
    /// Largest |φ| of a plane, so that tan φ stays finite (default `1.3 rad`).
    pub max_slope: f64,
    /// Gap left between the finger's surface and the contact line or an edge it passes, m
    /// (default `0.006`, a few pose-estimation errors).
    pub clearance: f64,
    /// Angle step of the sweep for the most closed clear angle, rad (default `0.02`).
    pub sweep_step: f64,
}

impl Default for PreshapeParams {
    fn default() -> Self {
        Self {
            sigma_x: 0.12,
            sigma_y: 0.08,
            sigma_z: 0.03,
            min_total_weight: 1e-6,
            max_slope: 1.3,
            clearance: 0.006,
            sweep_step: 0.02,
        }
    }
}

/// A contact plane as a line `y = p_y + tan(φ) x` in a finger's X–Y plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLine {
    /// p̃_y in metres: where the line crosses the finger's y axis.
    pub p_y: f64,
    /// φ in radians: the weighted mean edge gradient.
    pub phi: f64,
    /// Σ w_i, how much evidence the line rests on.
    pub total_weight: f64,
}

/// The contact line of Sec. 3.1 from ECVDs given in the finger frame, or None when no ECVD is
/// near enough.
pub fn contact_line<'a>(
    ecvds_in_finger: impl IntoIterator<Item = &'a Ecvd>,
    params: &PreshapeParams,
) -> Option<ContactLine> {
    let (mut sw, mut sphi, mut sv) = (0.0, 0.0, 0.0);
    let mut weighted = Vec::new();
    for e in ecvds_in_finger {
        let v = e.position();
        let w = (-(v.x / params.sigma_x).powi(2)
            - (v.y / params.sigma_y).powi(2)
            - (v.z / params.sigma_z).powi(2))
        .exp();
        let d = e.direction();
        // arctan(e_y / e_x) does not depend on the sign of the edge direction; an edge along the
        // flexion axis has no X–Y gradient and counts as φ = 0.
        let phi = if d.x.abs() < 1e-12 && d.y.abs() < 1e-12 {
            0.0
        } else if d.x.abs() < 1e-12 {
            std::f64::consts::FRAC_PI_2 * d.y.signum()
        } else {
            (d.y / d.x).atan()
        };
        sw += w;
        sphi += w * phi;
        weighted.push((w, v.x, v.y));
    }
    if sw < params.min_total_weight {
        return None;
    }
    let phi = (sphi / sw).clamp(-params.max_slope, params.max_slope);
    // p̃_y = Σ (w_i v_iy − tan φ w_i v_ix) / Σ w_i
    let tan = phi.tan();
    for (w, x, y) in weighted {
        sv += w * y - tan * w * x;
    }
    Some(ContactLine {
        p_y: sv / sw,
        phi,
        total_weight: sw,
    })
}

/// The preshape goal of every finger (proximal angles, rad) for the hand at `world_from_hand` with
/// spread `spread`, from ECVDs in the world frame; a finger with no nearby ECVD keeps its
/// `fallback` angle. Every goal is at most the finger's [`clear_angle`].
pub fn preshape_angles(
    hand: &dyn HandKinematics,
    spread: f64,
    world_from_hand: &Isometry3<f64>,
    ecvds_in_world: &[Ecvd],
    fallback: &[f64],
    params: &PreshapeParams,
) -> Vec<f64> {
    let offset = hand.finger_half_thickness() + params.clearance;
    // Each finger's goal on its own (a core each while the plan's sums wait for them).
    (0..hand.finger_count())
        .into_par_iter()
        .map(|finger| {
            let finger_from_world =
                (world_from_hand * hand.hand_from_finger(finger, spread)).inverse();
            let in_finger: Vec<Ecvd> = ecvds_in_world
                .iter()
                .map(|e| e.transformed(&finger_from_world))
                .collect();
            let goal = match contact_line(&in_finger, params) {
                // The object lies on the line's +y side (where the finger closes to): the tip's
                // centre stays `offset` short of it, measured across the line.
                Some(line) => {
                    hand.proximal_touching_line(line.p_y - offset / line.phi.cos(), line.phi)
                }
                None => fallback
                    .get(finger)
                    .copied()
                    .unwrap_or(hand.proximal_limits().0),
            };
            goal.min(clear_angle(hand, &in_finger, params))
        })
        .collect()
}

/// The most closed proximal angle (rad) at which the finger, moved along its frame's x axis
/// (the approach) onto its goal, passes every ECVD in its plane (finger frame) with the
/// clearance: no point of the finger within half its thickness plus the clearance of the path an
/// edge sweeps relative to the finger, from deep in front of the palm up to where it ends. The
/// open limit when even the open finger is in the way.
pub fn clear_angle(
    hand: &dyn HandKinematics,
    ecvds_in_finger: &[Ecvd],
    params: &PreshapeParams,
) -> f64 {
    let reach = hand.finger_half_thickness() + params.clearance;
    let slab = hand.finger_half_width() + params.clearance;
    // Only edges in front of the palm and within the finger's width can meet it; sorted by y so
    // that each point of the finger finds the edges level with it by bisection.
    let mut edges: Vec<(f64, f64)> = ecvds_in_finger
        .iter()
        .map(|e| e.position())
        .filter(|v| v.x >= 0.0 && v.z.abs() <= slab)
        .map(|v| (v.x, v.y))
        .collect();
    edges.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (open, closed) = hand.proximal_limits();
    let blocked = |theta: f64| finger_meets_an_edge(hand, theta, &edges, reach);
    if blocked(open) {
        return open;
    }
    let step = params.sweep_step.max(1e-4);
    let mut clear = open;
    while clear < closed {
        let next = (clear + step).min(closed);
        if blocked(next) {
            // Refine between the last clear angle and the first blocked one.
            let (mut a, mut b) = (clear, next);
            for _ in 0..20 {
                let mid = 0.5 * (a + b);
                if blocked(mid) { b = mid } else { a = mid }
            }
            return a;
        }
        clear = next;
    }
    closed
}

/// Whether the finger at proximal angle `theta` lies within `reach` of the path of an edge at
/// finger-frame `(x, y)` moving towards the palm (decreasing x) from far in front of it: a point
/// of the finger at most `reach` from the half-line `{(x + d, y) : d ≥ 0}`. `edges_by_y` is
/// sorted by y.
fn finger_meets_an_edge(
    hand: &dyn HandKinematics,
    theta: f64,
    edges_by_y: &[(f64, f64)],
    reach: f64,
) -> bool {
    finger_points(hand, theta).iter().any(|p| {
        // A point meets only edges level with it within `reach`: `across² < reach²` needs
        // |across| < reach, rounding included (it is monotone). Those edges are one run of the
        // sorted list, so the answer is the one the whole list gives.
        let from = edges_by_y.partition_point(|&(_, y)| p.y - y >= reach);
        let to = edges_by_y.partition_point(|&(_, y)| p.y - y > -reach);
        edges_by_y[from..to.max(from)]
            .iter()
            .any(|&(x, y)| point_meets_edge(p, x, y, reach))
    })
}

/// Points along every link of the finger at proximal angle `theta`, a few millimetres apart.
fn finger_points(hand: &dyn HandKinematics, theta: f64) -> Vec<nalgebra::Point3<f64>> {
    let joints = hand.finger_polyline(theta);
    let mut points = Vec::new();
    for pair in joints.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let n = (((b - a).norm() / 0.004).ceil() as usize).max(1);
        for k in 0..=n {
            points.push(a + (b - a) * (k as f64 / n as f64));
        }
    }
    points
}

/// Whether the finger point `p` lies within `reach` of the path of the edge at `(x, y)`.
fn point_meets_edge(p: &nalgebra::Point3<f64>, x: f64, y: f64, reach: f64) -> bool {
    let along = (x - p.x).max(0.0);
    let across = p.y - y;
    along * along + across * across < reach * reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::hand::BarrettHand;
    use nalgebra::{Point3, Vector3};

    /// ECVDs of a flat face at finger-frame y = `y`, along the open finger.
    fn face_at(y: f64) -> Vec<Ecvd> {
        (0..20)
            .map(|k| {
                let x = 0.01 + 0.005 * k as f64;
                Ecvd::new(Point3::new(x, y, 0.0), Vector3::new(1.0, 0.0, 0.0)).unwrap()
            })
            .collect()
    }

    #[test]
    fn pruning_by_y_finds_every_edge_the_whole_list_finds() {
        use rand::{Rng, SeedableRng};
        let hand = BarrettHand::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let reach = hand.finger_half_thickness() + PreshapeParams::default().clearance;
        let (mut met, mut missed) = (0, 0);
        for _ in 0..300 {
            let n = rng.random_range(1..60);
            let mut edges: Vec<(f64, f64)> = (0..n)
                .map(|_| (rng.random_range(0.0..0.15), rng.random_range(-0.15..0.1)))
                .collect();
            edges.sort_by(|a, b| a.1.total_cmp(&b.1));
            let theta = rng.random_range(0.0..hand.proximal_limits().1);
            let whole_list = finger_points(&hand, theta)
                .iter()
                .any(|p| edges.iter().any(|&(x, y)| point_meets_edge(p, x, y, reach)));
            assert_eq!(
                finger_meets_an_edge(&hand, theta, &edges, reach),
                whole_list
            );
            if whole_list { met += 1 } else { missed += 1 }
        }
        assert!(met > 30 && missed > 30, "{met} met, {missed} missed");
    }

    #[test]
    fn contact_line_of_a_flat_face_is_that_face() {
        let line = contact_line(&face_at(0.05), &PreshapeParams::default()).unwrap();
        assert!((line.p_y - 0.05).abs() < 1e-12);
        assert!(line.phi.abs() < 1e-12);
        assert!(contact_line(&[], &PreshapeParams::default()).is_none());
    }

    #[test]
    fn preshaping_opens_a_finger_wider_in_front_of_a_nearer_plane() {
        let hand = BarrettHand::default();
        let params = PreshapeParams::default();
        let world_from_hand = Isometry3::identity();
        let world_from_finger = hand.hand_from_finger(2, 0.0);
        let angle = |y: f64| {
            let ecvds: Vec<Ecvd> = face_at(y)
                .iter()
                .map(|e| e.transformed(&world_from_finger))
                .collect();
            preshape_angles(&hand, 0.0, &world_from_hand, &ecvds, &[0.5; 3], &params)[2]
        };
        let near = angle(0.045);
        let far = angle(0.08);
        assert!(
            near < far - 0.05,
            "near plane {near} rad, far plane {far} rad"
        );
        // The tip's centre stays half a finger thickness plus the clearance short of the plane.
        let tip = hand.tip_in_finger(near);
        let offset = hand.finger_half_thickness() + params.clearance;
        assert!(
            tip.y <= 0.045 - offset + 1e-6,
            "the tip at {} m stays clear",
            tip.y
        );
    }
}
