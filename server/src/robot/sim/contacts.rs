//! Robot contacts during the reach read from the narrow phase after every step: touches of
//! clutter aggregated per (robot link, clutter object) pair, and the hand's hardest press on the
//! target.

use std::collections::BTreeMap;

use super::convert::to_point;
use super::world::{Owner, SimWorld};
use crate::robot::trial::{ClutterContact, ReachTouch};

/// Accumulates contacts between the robot and every object but the target, and the peak force
/// between the hand and the target.
#[derive(Debug, Default)]
pub struct ContactLog {
    pairs: BTreeMap<(usize, usize), ClutterContact>,
    target: ReachTouch,
}

impl ContactLog {
    /// Reads the contacts of the last step.
    pub fn record(&mut self, world: &SimWorld) {
        let dt = world.physics.integration_parameters.dt as f64;
        for pair in world.physics.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (a, b) = match (world.owner(pair.collider1), world.owner(pair.collider2)) {
                (Some(a), Some(b)) => (a, b),
                _ => continue,
            };
            let (link, object) = match (a, b) {
                (Owner::Robot(l), Owner::Object(o)) | (Owner::Object(o), Owner::Robot(l)) => (l, o),
                _ => continue,
            };
            let impulse = pair.total_impulse_magnitude() as f64;
            if impulse <= 0.0 {
                continue;
            }
            if object == world.target {
                if impulse / dt > self.target.peak_force {
                    self.target = ReachTouch {
                        peak_force: impulse / dt,
                        robot_link: Some(world.robot.link_names()[link].clone()),
                        time: Some(world.time),
                    };
                }
                continue;
            }
            let point = pair
                .find_deepest_contact()
                .map(|(_, contact)| {
                    // The contact point is in the first collider's local frame.
                    let collider = &world.physics.colliders[pair.collider1];
                    to_point(collider.position().transform_point(contact.local_p1))
                })
                .map(|p| [p.x, p.y, p.z])
                .unwrap_or([f64::NAN; 3]);
            let entry = self
                .pairs
                .entry((link, object))
                .or_insert_with(|| ClutterContact {
                    robot_link: world.robot.link_names()[link].clone(),
                    object: world.objects[object].name.clone(),
                    first_time: world.time,
                    last_time: world.time,
                    total_impulse: 0.0,
                    peak_force: 0.0,
                    first_point_in_world: point,
                });
            entry.last_time = world.time;
            entry.total_impulse += impulse;
            entry.peak_force = entry.peak_force.max(impulse / dt);
        }
    }

    /// The clutter contacts, ordered by first touch, and the hardest press on the target.
    pub fn finish(self) -> (Vec<ClutterContact>, ReachTouch) {
        let mut contacts: Vec<_> = self.pairs.into_values().collect();
        contacts.sort_by(|a, b| a.first_time.total_cmp(&b.first_time));
        (contacts, self.target)
    }
}
