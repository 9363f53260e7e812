//! The paper's check of the reactive controller: would the same approach, planned without
//! detractor fields and preshaping, have hit clutter? Every sample of that motion is posed
//! kinematically in a fresh world of the trial's scene instance and tested for intersections
//! between the robot's links and every object but the target.

use rapier3d::parry::bounding_volume::BoundingVolume;
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::*;

use super::trial_runner::TrialSetup;
use super::world::{Owner, SimWorld, WorldError};
use crate::motion::Plan;
use crate::robot::ik::IkParams;
use crate::robot::reach::{ReachTolerance, joint_path};
use crate::robot::trial::ReverseCheck;

/// Checks `unreactive` (the approach planned without detractors or preshaping) against the
/// clutter of `setup`'s scene instance. Samples out of the arm's reach end the check there.
pub fn reverse_check(
    setup: &TrialSetup<'_>,
    unreactive: &Plan,
    ik: &IkParams,
) -> Result<ReverseCheck, WorldError> {
    let mut world = SimWorld::build(
        setup.scene,
        setup.instance,
        setup.model,
        setup.home,
        setup.params,
    )?;
    let base_from_world = setup.scene.world_from_robot_base().inverse();
    let tolerance = ReachTolerance::of(setup.params);
    let path = match joint_path(
        setup.model.arm(),
        &base_from_world,
        &unreactive.world_from_hand,
        setup.home,
        ik,
        tolerance,
    ) {
        Ok(path) => path.q,
        Err(out) => {
            // Check the reachable part of the motion only.
            let reachable = &unreactive.world_from_hand[..out.sample()];
            joint_path(
                setup.model.arm(),
                &base_from_world,
                reachable,
                setup.home,
                ik,
                tolerance,
            )
            .map(|p| p.q)
            .unwrap_or_default()
        }
    };

    // Clutter colliders and their bounding boxes (the clutter does not move in this check).
    let clutter: Vec<(ColliderHandle, usize)> = world
        .physics
        .colliders
        .iter()
        .filter_map(|(h, _)| match world.owner(h) {
            Some(Owner::Object(o)) if o != world.target => Some((h, o)),
            _ => None,
        })
        .collect();
    let clutter_boxes: Vec<_> = clutter
        .iter()
        .map(|(h, _)| world.physics.colliders[*h].compute_aabb())
        .collect();

    let mut check = ReverseCheck {
        would_hit: false,
        first_hit_time: None,
        objects: Vec::new(),
        robot_links: Vec::new(),
        samples: path.len(),
    };
    let link_colliders = world.robot.link_colliders().to_vec();
    for (i, q) in path.iter().enumerate() {
        let f = &unreactive.finger_angles[i];
        world.robot.pose_kinematically(
            &mut world.physics,
            q,
            &[f[0], f[1], f[2]],
            unreactive.spread,
        );
        for (link, handles) in link_colliders.iter().enumerate() {
            for handle in handles {
                let collider = &world.physics.colliders[*handle];
                let Some(parent) = collider.parent() else {
                    continue;
                };
                let pose = world.physics.bodies[parent].position()
                    * collider.position_wrt_parent().copied().unwrap_or_default();
                let aabb = collider.shape().compute_aabb(&pose);
                for ((other, object), other_box) in clutter.iter().zip(&clutter_boxes) {
                    if !aabb.intersects(other_box) {
                        continue;
                    }
                    let other_collider = &world.physics.colliders[*other];
                    let hit = intersection_test(
                        &pose,
                        collider.shape(),
                        other_collider.position(),
                        other_collider.shape(),
                    )
                    .is_ok_and(|i| i.intersecting);
                    if hit {
                        check.would_hit = true;
                        check.first_hit_time.get_or_insert(unreactive.times[i]);
                        let name = &world.objects[*object].name;
                        if !check.objects.contains(name) {
                            check.objects.push(name.clone());
                        }
                        let link_name = &world.robot.link_names()[link];
                        if !check.robot_links.contains(link_name) {
                            check.robot_links.push(link_name.clone());
                        }
                    }
                }
            }
        }
    }
    Ok(check)
}
