//! The rapier world of one trial: the table, the scene's objects at their instance poses with
//! their mass and friction, and the robot ([`super::robot_body`]), with a fixed time step.

use std::collections::HashMap;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use super::convert::{from_pose, to_pose};
use super::params::SimParams;
use super::robot_body::RobotBody;
use crate::robot::model::RobotModel;
use crate::scene::{Scene, SceneInstance, Shape};

/// Who a collider belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    /// The table.
    Table,
    /// Scene object `i` (scene order).
    Object(usize),
    /// Robot link `i` (order of [`RobotBody::link_names`]).
    Robot(usize),
}

/// A scene object's body.
#[derive(Debug, Clone)]
pub struct ObjectBody {
    /// The scene object's name.
    pub name: String,
    /// Its rigid body.
    pub body: RigidBodyHandle,
}

/// A rapier world built from a scene instance.
pub struct SimWorld {
    /// All rapier state.
    pub physics: PhysicsWorld,
    /// The scene's objects, in scene order.
    pub objects: Vec<ObjectBody>,
    /// Index of the target in `objects`.
    pub target: usize,
    /// The robot.
    pub robot: RobotBody,
    owners: HashMap<ColliderHandle, Owner>,
    /// Simulated time since the world was built, s.
    pub time: f64,
    /// Steps taken.
    pub steps: usize,
}

/// Why a world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// A mesh part had no usable convex hull.
    #[error("object {object}: part {part} has no convex hull")]
    DegenerateMesh {
        /// Object name.
        object: String,
        /// Part index.
        part: usize,
    },
    /// The robot model did not map onto the multibody.
    #[error("robot model: {0}")]
    Robot(String),
}

impl SimWorld {
    /// Builds the world for `instance` of `scene`, the robot at `arm_posture` (rad) with open
    /// fingers.
    pub fn build(
        scene: &Scene,
        instance: &SceneInstance,
        model: &RobotModel,
        arm_posture: &[f64],
        params: &SimParams,
    ) -> Result<Self, WorldError> {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let ip = &mut physics.integration_parameters;
        ip.dt = params.dt as Real;
        ip.num_solver_iterations = params.solver_iterations;
        ip.num_internal_pgs_iterations = params.solver_pgs_iterations;
        ip.friction_model = FrictionModel::Coulomb;
        let mut owners = HashMap::new();

        let table = scene.table();
        let half = table.half_extents();
        let table_body = physics
            .bodies
            .insert(RigidBodyBuilder::fixed().pose(to_pose(&table.world_from_table())));
        let table_collider =
            ColliderBuilder::cuboid(half.x as Real, half.y as Real, half.z as Real)
                .friction(table.friction() as Real)
                .friction_combine_rule(CoefficientCombineRule::Average);
        let handle =
            physics
                .colliders
                .insert_with_parent(table_collider, table_body, &mut physics.bodies);
        owners.insert(handle, Owner::Table);

        let mut objects = Vec::new();
        for (index, (object, world_from_object)) in scene
            .objects()
            .iter()
            .zip(instance.world_from_objects())
            .enumerate()
        {
            let body = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(world_from_object))
                    .can_sleep(false),
            );
            let mut colliders = Vec::new();
            for (p, part) in object.parts().iter().enumerate() {
                let builder =
                    part_collider(&part.shape, &part.object_from_part).ok_or_else(|| {
                        WorldError::DegenerateMesh {
                            object: object.name().to_owned(),
                            part: p,
                        }
                    })?;
                colliders.push(builder);
            }
            // Spread the object's mass over its parts by volume.
            let volume: f64 = colliders
                .iter()
                .map(|c| c.shape.mass_properties(1.0).mass() as f64)
                .sum();
            let density = object.mass() / volume.max(1e-12);
            for builder in colliders {
                let collider = builder
                    .density(density as Real)
                    .friction(object.friction() as Real)
                    .friction_combine_rule(CoefficientCombineRule::Average);
                let handle =
                    physics
                        .colliders
                        .insert_with_parent(collider, body, &mut physics.bodies);
                owners.insert(handle, Owner::Object(index));
            }
            objects.push(ObjectBody {
                name: object.name().to_owned(),
                body,
            });
        }

        let robot = RobotBody::insert(
            &mut physics,
            model,
            &scene.world_from_robot_base(),
            arm_posture,
            params,
        )
        .map_err(WorldError::Robot)?;
        for (link, handles) in robot.link_colliders().iter().enumerate() {
            for handle in handles {
                owners.insert(*handle, Owner::Robot(link));
            }
        }
        Ok(Self {
            physics,
            objects,
            target: scene.target_index(),
            robot,
            owners,
            time: 0.0,
            steps: 0,
        })
    }

    /// Advances the world by one fixed step.
    pub fn step(&mut self) {
        self.physics.step();
        self.time += self.physics.integration_parameters.dt as f64;
        self.steps += 1;
    }

    /// Who owns `collider`.
    pub fn owner(&self, collider: ColliderHandle) -> Option<Owner> {
        self.owners.get(&collider).copied()
    }

    /// The pose of scene object `index`, world frame.
    pub fn world_from_object(&self, index: usize) -> Isometry3<f64> {
        from_pose(self.physics.bodies[self.objects[index].body].position())
    }

    /// The pose of the target object, world frame.
    pub fn world_from_target(&self) -> Isometry3<f64> {
        self.world_from_object(self.target)
    }
}

/// A collider for one part; cylinders are along z in our scenes and along y in parry.
fn part_collider(shape: &Shape, object_from_part: &Isometry3<f64>) -> Option<ColliderBuilder> {
    let builder = match shape {
        Shape::Box { half_extents } => ColliderBuilder::cuboid(
            half_extents.x as Real,
            half_extents.y as Real,
            half_extents.z as Real,
        ),
        Shape::Cylinder {
            radius,
            half_length,
        } => {
            let y_to_z =
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            let pose = object_from_part * Isometry3::from_parts(Default::default(), y_to_z);
            return Some(
                ColliderBuilder::cylinder(*half_length as Real, *radius as Real)
                    .position(to_pose(&pose)),
            );
        }
        Shape::Capsule {
            radius,
            half_length,
        } => ColliderBuilder::capsule_z(*half_length as Real, *radius as Real),
        Shape::Sphere { radius } => ColliderBuilder::ball(*radius as Real),
        // Dynamic bodies need solid shapes: a mesh part is simulated as its convex hull.
        Shape::Mesh(mesh) => {
            let points: Vec<Vector> = mesh
                .vertices()
                .iter()
                .map(|v| Vector::new(v.x as Real, v.y as Real, v.z as Real))
                .collect();
            ColliderBuilder::convex_hull(&points)?
        }
    };
    Some(builder.position(to_pose(object_from_part)))
}
