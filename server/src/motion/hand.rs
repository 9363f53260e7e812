//! Hand kinematics shared by the planner, the simulated hand and a real one: finger frames,
//! finger-tip positions and the inverse kinematics the preshaping needs.
//!
//! Frames: the hand (palm) frame has its origin at the palm centre and z along the palm normal,
//! pointing at the object. Each finger frame (Figure 4) has its origin at the finger's proximal
//! joint, x along the palm normal, y towards the palm axis (where the tip moves as the finger
//! closes) and z = x × y, the flexion axis. The tip moves in the finger's X–Y plane. The proximal
//! angle θ is 0 for a fully open Barrett finger, which lies flat in the palm plane pointing away
//! from the palm axis (along −y), and grows as the finger closes: at θ = 90° the proximal link
//! points along the palm normal, beyond it the finger curls in towards the palm axis. An open
//! hand is therefore wider than its knuckle spacing, as the BH8-280's is.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// What the planner needs to know about a hand.
pub trait HandKinematics: Send + Sync {
    /// Number of fingers driven by the planner (one proximal angle each).
    fn finger_count(&self) -> usize;

    /// The pose of finger `finger`'s frame in the hand frame, for a spread angle `spread` (rad).
    fn hand_from_finger(&self, finger: usize, spread: f64) -> Isometry3<f64>;

    /// The finger tip in the finger frame for proximal angle `proximal` (rad); coupled joints
    /// follow from the hand's coupling.
    fn tip_in_finger(&self, proximal: f64) -> Point3<f64>;

    /// The range `(open, closed)` of the proximal angle in radians.
    fn proximal_limits(&self) -> (f64, f64);

    /// The joints along the finger in the finger frame for proximal angle `proximal` (rad), from
    /// the proximal joint to the tip: the finger's links are the segments between them (default:
    /// one link from the origin to the tip).
    fn finger_polyline(&self, proximal: f64) -> Vec<Point3<f64>> {
        vec![Point3::origin(), self.tip_in_finger(proximal)]
    }

    /// Half the finger's thickness in its X–Y (closing) plane, m (default `0`: a line).
    fn finger_half_thickness(&self) -> f64 {
        0.0
    }

    /// Half the finger's width along its flexion axis z, m (default `0`).
    fn finger_half_width(&self) -> f64 {
        0.0
    }

    /// The proximal angle at which the finger tip first touches the line
    /// `y = p_y + tan(φ) x` of the finger's X–Y plane, closing from the open limit; the open limit
    /// if the line is already behind the open tip, the closed limit if the tip never reaches it.
    fn proximal_touching_line(&self, p_y: f64, phi: f64) -> f64 {
        let (open, closed) = self.proximal_limits();
        let side = |theta: f64| {
            let tip = self.tip_in_finger(theta);
            tip.y - phi.tan() * tip.x - p_y
        };
        if side(open) >= 0.0 {
            return open;
        }
        const SCAN: usize = 64;
        let mut lo = open;
        for k in 1..=SCAN {
            let hi = open + (closed - open) * k as f64 / SCAN as f64;
            if side(hi) >= 0.0 {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..40 {
                    let mid = 0.5 * (a + b);
                    if side(mid) >= 0.0 { b = mid } else { a = mid }
                }
                return 0.5 * (a + b);
            }
            lo = hi;
        }
        closed
    }

    /// The proximal angle whose tip lies nearest to `tip_in_finger` (for demonstrations recorded
    /// as finger-tip positions).
    fn proximal_from_tip(&self, tip_in_finger: &Point3<f64>) -> f64 {
        let (open, closed) = self.proximal_limits();
        let dist = |theta: f64| (self.tip_in_finger(theta) - tip_in_finger).norm_squared();
        const SCAN: usize = 256;
        let best = (0..=SCAN)
            .map(|k| open + (closed - open) * k as f64 / SCAN as f64)
            .min_by(|a, b| dist(*a).total_cmp(&dist(*b)))
            .unwrap_or(open);
        // Golden-section refinement in the neighbouring cells.
        let step = (closed - open) / SCAN as f64;
        let (mut a, mut b) = ((best - step).max(open), (best + step).min(closed));
        let r = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..40 {
            let c = b - r * (b - a);
            let d = a + r * (b - a);
            if dist(c) < dist(d) { b = d } else { a = c }
        }
        0.5 * (a + b)
    }
}

/// Kinematic figures of a Barrett BH8-280 hand (published data, see DESIGN.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrettHand {
    /// Offset of fingers 1 and 2 from the palm centre along hand x (default `0.025 m`).
    pub spread_finger_offset: f64,
    /// Offset of finger 3 from the palm centre along hand −y (default `0.05 m`).
    pub fixed_finger_offset: f64,
    /// Length of the proximal link (default `0.070 m`).
    pub proximal_length: f64,
    /// Length of the distal link (default `0.050 m`).
    pub distal_length: f64,
    /// Distal angle relative to the proximal link when the finger is open (default `42° = 0.733 rad`).
    pub distal_offset: f64,
    /// Distal angle gained per radian of proximal angle (default `1/3`).
    pub distal_ratio: f64,
    /// Largest proximal angle (default `140° = 2.443 rad`).
    pub proximal_max: f64,
    /// Thickness of a finger link in its closing plane (default `0.018 m`, the proximal link's).
    pub finger_thickness: f64,
    /// Width of a finger link along its flexion axis (default `0.024 m`, the proximal link's).
    pub finger_width: f64,
}

impl Default for BarrettHand {
    fn default() -> Self {
        Self {
            spread_finger_offset: 0.025,
            fixed_finger_offset: 0.05,
            proximal_length: 0.070,
            distal_length: 0.050,
            distal_offset: 42f64.to_radians(),
            distal_ratio: 1.0 / 3.0,
            proximal_max: 140f64.to_radians(),
            finger_thickness: 0.018,
            finger_width: 0.024,
        }
    }
}

impl BarrettHand {
    /// The coupled distal angle (rad, relative to the proximal link) for a proximal angle.
    pub fn distal_from_proximal(&self, proximal: f64) -> f64 {
        self.distal_offset + self.distal_ratio * proximal
    }

    /// The proximal joint, the distal joint and the tip in the finger frame for proximal angle
    /// `proximal` (rad).
    fn joints_in_finger(&self, proximal: f64) -> [Point3<f64>; 3] {
        // Link directions are measured from the open (flat) direction, −y of the finger frame.
        let link = proximal - FRAC_PI_2;
        let total = link + self.distal_from_proximal(proximal);
        let distal = Point3::new(
            self.proximal_length * link.cos(),
            self.proximal_length * link.sin(),
            0.0,
        );
        let tip = distal + Vector3::new(total.cos(), total.sin(), 0.0) * self.distal_length;
        [Point3::origin(), distal, tip]
    }
}

impl HandKinematics for BarrettHand {
    fn finger_count(&self) -> usize {
        3
    }

    /// Fingers 1 and 2 sit at x = ±offset and turn with the spread (0 = side by side, opposite
    /// finger 3; π/2 = facing each other); finger 3 sits at y = −offset and closes towards +y.
    fn hand_from_finger(&self, finger: usize, spread: f64) -> Isometry3<f64> {
        let (base_in_hand, inward_in_hand) = match finger {
            0 => (
                Vector3::new(self.spread_finger_offset, 0.0, 0.0),
                Rotation3::from_axis_angle(&Vector3::z_axis(), -spread) * -Vector3::y(),
            ),
            1 => (
                Vector3::new(-self.spread_finger_offset, 0.0, 0.0),
                Rotation3::from_axis_angle(&Vector3::z_axis(), spread) * -Vector3::y(),
            ),
            _ => (
                Vector3::new(0.0, -self.fixed_finger_offset, 0.0),
                Vector3::y(),
            ),
        };
        let x_f = Vector3::z();
        let y_f = inward_in_hand;
        let z_f = x_f.cross(&y_f);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x_f, y_f, z_f]));
        Isometry3::from_parts(
            Translation3::from(base_in_hand),
            UnitQuaternion::from_rotation_matrix(&rotation),
        )
    }

    fn tip_in_finger(&self, proximal: f64) -> Point3<f64> {
        let [_, _, tip] = self.joints_in_finger(proximal);
        tip
    }

    fn proximal_limits(&self) -> (f64, f64) {
        (0.0, self.proximal_max)
    }

    fn finger_polyline(&self, proximal: f64) -> Vec<Point3<f64>> {
        self.joints_in_finger(proximal).to_vec()
    }

    fn finger_half_thickness(&self) -> f64 {
        0.5 * self.finger_thickness
    }

    fn finger_half_width(&self) -> f64 {
        0.5 * self.finger_width
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barrett_fingers_close_towards_the_palm_axis() {
        let hand = BarrettHand::default();
        for finger in 0..3 {
            let hand_from_finger = hand.hand_from_finger(finger, 0.0);
            let knuckle = hand_from_finger * Point3::origin();
            let open = hand_from_finger * hand.tip_in_finger(0.0);
            let upright = hand_from_finger * hand.tip_in_finger(FRAC_PI_2);
            let closed = hand_from_finger * hand.tip_in_finger(2.4);
            // Distance from the knuckle towards the palm axis (finger 3 closes along +y,
            // fingers 1 and 2 along -y at spread 0).
            let inward = |p: Point3<f64>| {
                let d = p - knuckle;
                if finger == 2 { d.y } else { -d.y }
            };
            assert!(
                inward(open) < -0.09,
                "an open finger lies flat, pointing outwards"
            );
            assert!(
                open.z.abs() < 0.04,
                "flat, its distal link tipped up by 42 deg"
            );
            assert!(
                upright.z > 0.06,
                "at 90 deg the proximal link points at the object"
            );
            assert!(
                inward(closed) > 0.05,
                "a closed finger curls in past its knuckle"
            );
        }
        // The open hand is much wider than the knuckle spacing of 50 mm.
        let f1 = hand.hand_from_finger(0, 0.0) * hand.tip_in_finger(0.0);
        let f3 = hand.hand_from_finger(2, 0.0) * hand.tip_in_finger(0.0);
        assert!((f1.y - f3.y).abs() > 0.2);
        // Spread π/2: fingers 1 and 2 face each other along x.
        let f1 = hand.hand_from_finger(0, std::f64::consts::FRAC_PI_2);
        assert!((f1.rotation * Vector3::y() - -Vector3::x()).norm() < 1e-12);
    }

    #[test]
    fn inverse_kinematics_round_trips() {
        let hand = BarrettHand::default();
        for theta in [0.1, 0.4, 0.7] {
            let tip = hand.tip_in_finger(theta);
            assert!((hand.proximal_from_tip(&tip) - theta).abs() < 1e-6);
            let touching = hand.proximal_touching_line(tip.y, 0.0);
            assert!((touching - theta).abs() < 1e-6, "{touching} vs {theta}");
        }
    }
}
