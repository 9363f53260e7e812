//! Scene geometry for display: every shape with its world pose, as plain serialisable values.

use nalgebra::Isometry3;
use serde::Serialize;

use super::instance::SceneInstance;
use super::shape::Shape;
use super::validated_scene::Scene;

/// A pose as a position (metres) and a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseView {
    /// Translation, metres.
    pub position: [f64; 3],
    /// Rotation as a unit quaternion `[x, y, z, w]`.
    pub quaternion: [f64; 4],
}

impl From<&Isometry3<f64>> for PoseView {
    fn from(p: &Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.coords;
        Self {
            position: [t.x, t.y, t.z],
            quaternion: [q.x, q.y, q.z, q.w],
        }
    }
}

/// A shape in its part frame. Cylinders and capsules have their axis along z.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ShapeView {
    /// A box.
    Box {
        /// Half extents, metres.
        half_extents: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Half length, metres.
        half_length: f64,
    },
    /// A capsule along z.
    Capsule {
        /// Radius, metres.
        radius: f64,
        /// Half the distance between the hemisphere centres, metres.
        half_length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, metres.
        radius: f64,
    },
    /// A triangle mesh.
    Mesh {
        /// Vertices, metres.
        vertices: Vec<[f64; 3]>,
        /// Triangles as vertex indices.
        triangles: Vec<[u32; 3]>,
    },
}

/// One part placed in the world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartView {
    /// Pose of the part frame in the world.
    pub world_from_part: PoseView,
    /// The shape.
    pub shape: ShapeView,
}

/// One object placed in the world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectView {
    /// Name.
    pub name: String,
    /// Whether this is the object to grasp.
    pub target: bool,
    /// Mass, kilograms.
    pub mass: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Pose of the object frame in the world.
    pub world_from_object: PoseView,
    /// Its parts, posed in the world.
    pub parts: Vec<PartView>,
}

/// A camera for display.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraView {
    /// Name.
    pub name: String,
    /// Pose in the world (z along the optical axis, y down in the image).
    pub world_from_camera: PoseView,
    /// Horizontal field of view, radians.
    pub fov: f64,
    /// Near and far range, metres.
    pub range: [f64; 2],
}

/// Everything a viewer needs to draw a scene instance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneGeometry {
    /// The scene's description.
    pub description: String,
    /// The table box.
    pub table: PartView,
    /// All objects, target included.
    pub objects: Vec<ObjectView>,
    /// All cameras.
    pub cameras: Vec<CameraView>,
    /// Grasp parameter lower bounds `[x, y, z, rx, ry, rz]` in the target's object frame.
    pub grasp_lo: [f64; 6],
    /// Grasp parameter upper bounds.
    pub grasp_hi: [f64; 6],
}

fn shape_view(shape: &Shape) -> ShapeView {
    match shape {
        Shape::Box { half_extents } => ShapeView::Box {
            half_extents: (*half_extents).into(),
        },
        Shape::Cylinder {
            radius,
            half_length,
        } => ShapeView::Cylinder {
            radius: *radius,
            half_length: *half_length,
        },
        Shape::Capsule {
            radius,
            half_length,
        } => ShapeView::Capsule {
            radius: *radius,
            half_length: *half_length,
        },
        Shape::Sphere { radius } => ShapeView::Sphere { radius: *radius },
        Shape::Mesh(m) => ShapeView::Mesh {
            vertices: m.vertices().iter().map(|v| [v.x, v.y, v.z]).collect(),
            triangles: m.triangles().to_vec(),
        },
    }
}

impl SceneGeometry {
    /// The geometry of `scene` with its objects where `instance` puts them.
    pub fn new(scene: &Scene, instance: &SceneInstance) -> Self {
        let objects = scene
            .objects()
            .iter()
            .zip(instance.world_from_objects())
            .enumerate()
            .map(|(i, (o, world_from_object))| ObjectView {
                name: o.name().to_owned(),
                target: i == scene.target_index(),
                mass: o.mass(),
                friction: o.friction(),
                world_from_object: world_from_object.into(),
                parts: o
                    .parts()
                    .iter()
                    .map(|p| PartView {
                        world_from_part: (&(world_from_object * p.object_from_part)).into(),
                        shape: shape_view(&p.shape),
                    })
                    .collect(),
            })
            .collect();
        Self {
            description: scene.file().description.clone(),
            table: PartView {
                world_from_part: (&scene.table().world_from_table()).into(),
                shape: ShapeView::Box {
                    half_extents: scene.table().half_extents().into(),
                },
            },
            objects,
            cameras: scene
                .cameras()
                .iter()
                .map(|c| CameraView {
                    name: c.name().to_owned(),
                    world_from_camera: (&c.world_from_camera()).into(),
                    fov: c.fov(),
                    range: c.range(),
                })
                .collect(),
            grasp_lo: scene.grasp_space().lo(),
            grasp_hi: scene.grasp_space().hi(),
        }
    }
}
