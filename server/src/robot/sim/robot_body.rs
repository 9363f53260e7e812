//! The robot inside the rapier world: the URDF loaded through rapier3d-urdf as one multibody of
//! dynamic joints. The arm joints have stiff position servos with velocity feed-forward and
//! gravity compensation (the PA-10's industrial servo loop); the hand joints have soft,
//! force-limited position motors, the Barrett distal coupling and the mirrored spread.
//!
//! rapier 0.36 can make multibody joints kinematic, but its joint motor and limit constraints
//! then solve against a mass matrix of the wrong size (a panic in `LU::solve_mut`), so the arm is
//! dynamic and servoed instead.

use std::path::Path;

use nalgebra::Isometry3;
use rapier3d::dynamics::{
    JointAxesMask, JointAxis, MotorModel, Multibody, MultibodyDofCoupling, MultibodyJointHandle,
};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};

use super::convert::{from_pose, to_pose};
use super::params::SimParams;
use crate::robot::model::RobotModel;

/// Index of a revolute joint's coordinate in rapier's spatial coordinate vector (AngX).
const ANG_X: usize = 3;

/// A joint of the multibody: its link id and its (single) generalized coordinate index.
#[derive(Debug, Clone, Copy)]
struct JointRef {
    link: usize,
    dof: usize,
}

/// The robot's bodies, colliders and joints in a rapier world.
pub struct RobotBody {
    link_names: Vec<String>,
    link_bodies: Vec<RigidBodyHandle>,
    link_colliders: Vec<Vec<ColliderHandle>>,
    palm: RigidBodyHandle,
    handle: MultibodyJointHandle,
    arm: Vec<JointRef>,
    arm_velocity_limits: Vec<f64>,
    arm_limits: Vec<(f64, f64)>,
    spread: [JointRef; 2],
    proximal: [JointRef; 3],
    distal: [JointRef; 3],
    distal_ratios: [f64; 3],
    proximal_limits: (f64, f64),
    spread_limits: (f64, f64),
}

impl RobotBody {
    /// Inserts `model` into `physics` with its base at `world_from_base` and the arm at
    /// `arm_posture` (rad), fingers open.
    pub fn insert(
        physics: &mut PhysicsWorld,
        model: &RobotModel,
        world_from_base: &Isometry3<f64>,
        arm_posture: &[f64],
        params: &SimParams,
    ) -> Result<Self, String> {
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            shift: to_pose(world_from_base),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(params.hand_friction as Real)
                .friction_combine_rule(CoefficientCombineRule::Average),
            ..Default::default()
        };
        let urdf = model.urdf();
        let loaded = UrdfRobot::from_robot(urdf, options, Path::new("."));
        let arm_names: Vec<String> = model
            .arm()
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect();

        // Bodies and colliders, in the loader's link order.
        let mut link_names = Vec::new();
        let mut link_bodies = Vec::new();
        let mut link_colliders = Vec::new();
        for link in loaded.links {
            link_names.push(urdf.links[link.urdf_link_index].name.clone());
            let body = physics.bodies.insert(link.body);
            let colliders = link
                .colliders
                .into_iter()
                .map(|c| {
                    physics
                        .colliders
                        .insert_with_parent(c.collider, body, &mut physics.bodies)
                })
                .collect();
            link_bodies.push(body);
            link_colliders.push(colliders);
        }
        // The servo controllers compensate the robot's own weight; the object's weight still
        // reaches the joints through the contacts.
        // A robot never sleeps: rapier puts an island to sleep once its bodies have moved slower
        // than a threshold for 2 s, and a sleeping multibody ignores its motors' new targets.
        // A reach slowed to the real arm's limits (`SafetyParams::default()`) lingers that long
        // where the planned hand pauses before its descent, and the arm then stayed where it
        // fell asleep, 28 mm above its grasp, with its fingers frozen open.
        for body in &link_bodies {
            let rb = &mut physics.bodies[*body];
            rb.set_gravity_scale(0.0, false);
            *rb.activation_mut() = RigidBodyActivation::cannot_sleep();
        }
        // Joints, in the URDF's order.
        let mut joint_handles = std::collections::HashMap::new();
        let mut any_handle = None;
        for joint in loaded.joints {
            let name = urdf.joints[joint.source_urdf_joint_index()].name.clone();
            let (b1, b2) = (link_bodies[joint.link1], link_bodies[joint.link2]);
            let handle = physics
                .multibody_joints
                .insert(b1, b2, joint.joint, false)
                .ok_or_else(|| format!("joint {name} could not join the multibody"))?;
            any_handle.get_or_insert(handle);
            joint_handles.insert(name, handle);
        }
        let handle = any_handle.ok_or("the URDF has no joints")?;
        let palm = link_names
            .iter()
            .position(|n| n == "palm")
            .map(|i| link_bodies[i])
            .ok_or("the URDF has no link named palm")?;

        // The root link becomes fixed only when the multibody next updates its root type; do it
        // now, so that the free root's six coordinates are gone before dof indices are read.
        {
            let PhysicsWorld {
                multibody_joints,
                bodies,
                ..
            } = &mut *physics;
            let mb = multibody_joints.get_mut(handle).ok_or("no multibody")?.0;
            mb.forward_kinematics(bodies, true);
        }
        let lookup = |name: &str| -> Result<JointRef, String> {
            let h = joint_handles
                .get(name)
                .ok_or_else(|| format!("the URDF has no joint {name}"))?;
            let (mb, link) = physics
                .multibody_joints
                .get(*h)
                .ok_or_else(|| format!("joint {name} is not in a multibody"))?;
            let dof = mb.link(link).map(|l| l.assembly_id()).unwrap_or(0);
            Ok(JointRef { link, dof })
        };
        let arm = arm_names
            .iter()
            .map(|n| lookup(n))
            .collect::<Result<Vec<_>, _>>()?;
        let spread = [lookup("f1_spread")?, lookup("f2_spread")?];
        let proximal = [
            lookup("f1_proximal")?,
            lookup("f2_proximal")?,
            lookup("f3_proximal")?,
        ];
        let distal = [
            lookup("f1_distal")?,
            lookup("f2_distal")?,
            lookup("f3_distal")?,
        ];
        let hand = model.hand();
        let limits = model.arm().limits();
        let robot = Self {
            link_names,
            link_bodies,
            link_colliders,
            palm,
            handle,
            arm,
            arm_velocity_limits: limits.iter().map(|l| l.velocity).collect(),
            arm_limits: limits.iter().map(|l| (l.lower, l.upper)).collect(),
            spread,
            proximal,
            distal,
            distal_ratios: [0, 1, 2].map(|f| hand.fingers()[f].distal_per_proximal),
            proximal_limits: {
                let l = hand.fingers()[0].proximal_limit;
                (l.lower, l.upper)
            },
            spread_limits: hand
                .spread()
                .first()
                .map(|s| (s.limit.lower, s.limit.upper))
                .unwrap_or((0.0, 0.0)),
        };

        let mb = robot.multibody_mut(physics);
        mb.set_self_contacts_enabled(false);
        // The Barrett coupling: the distal joint turns a third of the proximal one (the 42°
        // offset is in the URDF's distal origin), and finger 2's spread mirrors finger 1's.
        for ((p, d), finger) in proximal.iter().zip(&distal).zip(hand.fingers()) {
            mb.add_dof_coupling(coupling(*p, *d, finger.distal_per_proximal));
        }
        mb.add_dof_coupling(coupling(spread[0], spread[1], 1.0));
        for (joint, limit) in robot.arm.iter().zip(&limits) {
            let servo = Motor {
                model: MotorModel::AccelerationBased,
                stiffness: params.arm_stiffness,
                damping: params.arm_damping,
                max_force: limit.effort,
            };
            servo.install(mb, *joint);
            // The controller clamps every arm target to the joint's limits and the stiff servo
            // tracks it within millimetres, so rapier's limit constraint on an arm joint never
            // acts; it is dropped because each one costs a solve with the 15-DOF mass matrix
            // in every step.
            let data = &mut mb.link_mut(joint.link).expect("link").joint.data;
            data.limit_axes.remove(JointAxesMask::ANG_X);
        }
        let finger = Motor {
            model: MotorModel::ForceBased,
            stiffness: params.finger_stiffness,
            damping: params.finger_damping,
            max_force: params.finger_max_torque,
        };
        for joint in proximal {
            finger.install(mb, joint);
        }
        let spread_drive = Motor {
            model: MotorModel::ForceBased,
            stiffness: params.spread_stiffness,
            damping: 1.0,
            max_force: params.spread_max_torque,
        };
        spread_drive.install(mb, spread[0]);
        robot.set_arm_posture(physics, arm_posture);
        Ok(robot)
    }

    fn multibody_mut<'a>(&self, physics: &'a mut PhysicsWorld) -> &'a mut Multibody {
        physics
            .multibody_joints
            .get_mut(self.handle)
            .expect("the robot's multibody")
            .0
    }

    fn multibody<'a>(&self, physics: &'a PhysicsWorld) -> &'a Multibody {
        physics
            .multibody_joints
            .get(self.handle)
            .expect("the robot's multibody")
            .0
    }

    /// URDF names of the robot's links, in the order of every per-link list.
    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// Colliders of each link.
    pub fn link_colliders(&self) -> &[Vec<ColliderHandle>] {
        &self.link_colliders
    }

    /// Every link's pose, world frame.
    pub fn world_from_links(&self, physics: &PhysicsWorld) -> Vec<Isometry3<f64>> {
        self.link_bodies
            .iter()
            .map(|b| from_pose(physics.bodies[*b].position()))
            .collect()
    }

    /// The palm (hand frame), world frame.
    pub fn world_from_hand(&self, physics: &PhysicsWorld) -> Isometry3<f64> {
        from_pose(physics.bodies[self.palm].position())
    }

    fn coordinate(mb: &Multibody, joint: JointRef) -> f64 {
        mb.link(joint.link)
            .map(|l| l.joint().coords()[ANG_X] as f64)
            .unwrap_or(0.0)
    }

    /// Arm joint angles j1..j7, rad.
    pub fn arm_angles(&self, physics: &PhysicsWorld) -> Vec<f64> {
        let mb = self.multibody(physics);
        self.arm.iter().map(|j| Self::coordinate(mb, *j)).collect()
    }

    /// Proximal angles of the three fingers, rad.
    pub fn proximal_angles(&self, physics: &PhysicsWorld) -> [f64; 3] {
        let mb = self.multibody(physics);
        self.proximal.map(|j| Self::coordinate(mb, j))
    }

    /// The spread angle, rad.
    pub fn spread_angle(&self, physics: &PhysicsWorld) -> f64 {
        Self::coordinate(self.multibody(physics), self.spread[0])
    }

    /// Moves the arm to `posture` at once (before the first step).
    fn set_arm_posture(&self, physics: &mut PhysicsWorld, posture: &[f64]) {
        let mb = self.multibody_mut(physics);
        let mut displacement: Vec<Real> = vec![0.0; mb.ndofs()];
        for (joint, q) in self.arm.iter().zip(posture) {
            displacement[joint.dof] = *q as Real;
        }
        mb.apply_displacements(&displacement);
        let PhysicsWorld {
            multibody_joints,
            bodies,
            ..
        } = physics;
        let mb = multibody_joints.get_mut(self.handle).expect("multibody").0;
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, false);
    }

    /// Puts every joint at the given angles at once, without simulating (for geometric checks):
    /// arm `arm` (rad), proximal angles `proximal` with their coupled distal angles, `spread`.
    pub fn pose_kinematically(
        &self,
        physics: &mut PhysicsWorld,
        arm: &[f64],
        proximal: &[f64; 3],
        spread: f64,
    ) {
        let mut wanted: Vec<(JointRef, f64)> =
            self.arm.iter().copied().zip(arm.iter().copied()).collect();
        wanted.push((self.spread[0], spread));
        wanted.push((self.spread[1], spread));
        for (f, angle) in proximal.iter().enumerate() {
            wanted.push((self.proximal[f], *angle));
            wanted.push((self.distal[f], angle * self.distal_ratios[f]));
        }
        let PhysicsWorld {
            multibody_joints,
            bodies,
            ..
        } = physics;
        let mb = multibody_joints.get_mut(self.handle).expect("multibody").0;
        let mut displacement: Vec<Real> = vec![0.0; mb.ndofs()];
        for (joint, q) in wanted {
            displacement[joint.dof] = q as Real - Self::coordinate(mb, joint) as Real;
        }
        mb.apply_displacements(&displacement);
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, false);
    }

    /// Sets the arm servo targets: positions `targets` (rad, clamped to the joint limits) and
    /// feed-forward velocities `velocities` (rad/s, clamped to the velocity limits).
    pub fn drive_arm(&self, physics: &mut PhysicsWorld, targets: &[f64], velocities: &[f64]) {
        let mb = self.multibody_mut(physics);
        for (k, joint) in self.arm.iter().enumerate() {
            let (lo, hi) = self.arm_limits[k];
            let limit = self.arm_velocity_limits[k];
            retarget(
                mb,
                *joint,
                targets[k].clamp(lo, hi),
                velocities[k].clamp(-limit, limit),
            );
        }
    }

    /// Sets the proximal motor targets (rad, clamped to the limits) and the spread target.
    pub fn drive_fingers(&self, physics: &mut PhysicsWorld, proximal: &[f64; 3], spread: f64) {
        let (lo, hi) = self.proximal_limits;
        let (slo, shi) = self.spread_limits;
        let mb = self.multibody_mut(physics);
        for (joint, target) in self.proximal.iter().zip(proximal) {
            // A target a little past the closed limit lets a finger there keep squeezing.
            retarget(mb, *joint, target.clamp(lo, hi + 0.5), 0.0);
        }
        retarget(mb, self.spread[0], spread.clamp(slo, shi), 0.0);
    }

    /// Sets how far each proximal joint may open: its lower limit becomes `floors[f]` (rad,
    /// clamped to the joint's range) where given, the joint's own lower limit otherwise. This is
    /// the BH8's worm gear: a stopped finger cannot be pushed open, only closed further.
    pub fn set_proximal_floors(&self, physics: &mut PhysicsWorld, floors: &[Option<f64>; 3]) {
        let (lo, hi) = self.proximal_limits;
        let mb = self.multibody_mut(physics);
        for (joint, floor) in self.proximal.iter().zip(floors) {
            let floor = floor.map_or(lo, |f| f.clamp(lo, hi));
            let data = &mut mb.link_mut(joint.link).expect("link").joint.data;
            data.set_limits(JointAxis::AngX, [floor as Real, hi as Real]);
        }
    }

    /// The proximal angle range, rad.
    pub fn proximal_limits(&self) -> (f64, f64) {
        self.proximal_limits
    }

    /// Whether `collider` belongs to the hand (palm or a finger) rather than the arm.
    pub fn is_hand_link(&self, link: usize) -> bool {
        let name = &self.link_names[link];
        name == "palm" || name.starts_with('f')
    }
}

/// A position motor's settings.
struct Motor {
    model: MotorModel,
    stiffness: f64,
    damping: f64,
    max_force: f64,
}

impl Motor {
    /// Puts this motor on `joint`, targeting 0 until retargeted.
    fn install(&self, mb: &mut Multibody, joint: JointRef) {
        let data = &mut mb.link_mut(joint.link).expect("link").joint.data;
        data.set_motor_model(JointAxis::AngX, self.model);
        data.set_motor_position(
            JointAxis::AngX,
            0.0,
            self.stiffness as Real,
            self.damping as Real,
        );
        data.set_motor_max_force(JointAxis::AngX, self.max_force as Real);
    }
}

/// Moves the target of `joint`'s motor to `position` (rad) and `velocity` (rad/s), keeping its
/// gains.
fn retarget(mb: &mut Multibody, joint: JointRef, position: f64, velocity: f64) {
    let data = &mut mb.link_mut(joint.link).expect("link").joint.data;
    let (stiffness, damping) = data
        .motor(JointAxis::AngX)
        .map(|m| (m.stiffness, m.damping))
        .unwrap_or((0.0, 0.0));
    data.set_motor(
        JointAxis::AngX,
        position as Real,
        velocity as Real,
        stiffness,
        damping,
    );
}

fn coupling(driver: JointRef, driven: JointRef, ratio: f64) -> MultibodyDofCoupling {
    MultibodyDofCoupling {
        link1: driver.link,
        dof1: 0,
        axis1: ANG_X,
        link2: driven.link,
        dof2: 0,
        axis2: ANG_X,
        coeff: ratio as Real,
        offset: 0.0,
    }
}
