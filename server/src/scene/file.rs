//! The scene file as written in TOML: plain serde types, checked afterwards by `validate`.
//!
//! Every field is documented with its unit and default; `scenes/README.md` is the reference
//! section generated from the same facts. Unknown keys are rejected so a typo is an error.

use serde::{Deserialize, Serialize};

use super::ecvd_settings::EcvdSettings;

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Free text shown to users (default: empty).
    #[serde(default)]
    pub description: String,
    /// Name of the object in `objects` that the robot should grasp.
    pub target: String,
    /// The table; its top face is the world plane z = 0, centred on the world origin.
    pub table: TableFile,
    /// The target and the clutter, each with its placement in the world.
    pub objects: Vec<ObjectFile>,
    /// One or more cameras (a stereo rig counts as one camera: it reports 3-D edges).
    pub cameras: Vec<CameraFile>,
    /// Grasp parameter bounds and demonstrated grasps, in the target's object frame.
    pub grasp: GraspFile,
    /// The demonstrated reach-to-grasp motion.
    pub motion: MotionFile,
    /// The robot model.
    pub robot: RobotFile,
    /// ECVD extraction settings (every field has a default).
    #[serde(default)]
    pub ecvd: EcvdSettings,
}

/// The table: a box whose top face is the plane z = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableFile {
    /// Extent along x and y and thickness along z, metres.
    pub size: [f64; 3],
    /// Coulomb friction coefficient of the top (default 0.6).
    #[serde(default = "default_table_friction")]
    pub friction: f64,
}

fn default_table_friction() -> f64 {
    0.6
}

/// A rigid object: a composition of parts with one mass and one friction coefficient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// Unique name within the scene.
    pub name: String,
    /// Total mass, kilograms (> 0).
    pub mass: f64,
    /// Coulomb friction coefficient (>= 0).
    pub friction: f64,
    /// The primitives and meshes making up the object, each posed in the object frame.
    pub parts: Vec<PartFile>,
    /// Where the object frame lies in the world, and how it is randomised.
    pub placement: PlacementFile,
}

/// One part of an object. Cylinders and capsules have their axis along the part's local z.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum PartFile {
    /// A box of full extents `size` (metres), centred on its pose.
    Box {
        /// Full extents along local x, y, z, metres.
        size: [f64; 3],
        /// Centre in the object frame, metres (default origin).
        #[serde(default)]
        position: [f64; 3],
        /// Orientation in the object frame as roll, pitch, yaw (URDF convention), radians.
        #[serde(default)]
        rpy: [f64; 3],
    },
    /// A solid cylinder along local z, centred on its pose.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Full length along local z, metres.
        length: f64,
        /// Centre in the object frame, metres (default origin).
        #[serde(default)]
        position: [f64; 3],
        /// Orientation in the object frame as roll, pitch, yaw, radians.
        #[serde(default)]
        rpy: [f64; 3],
    },
    /// A capsule along local z: a cylinder of `length` with hemispheres of `radius` on both ends.
    Capsule {
        /// Radius, metres.
        radius: f64,
        /// Distance between the two hemisphere centres, metres.
        length: f64,
        /// Centre in the object frame, metres (default origin).
        #[serde(default)]
        position: [f64; 3],
        /// Orientation in the object frame as roll, pitch, yaw, radians.
        #[serde(default)]
        rpy: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius, metres.
        radius: f64,
        /// Centre in the object frame, metres (default origin).
        #[serde(default)]
        position: [f64; 3],
    },
    /// A triangle mesh from an OBJ or STL file (by extension).
    Mesh {
        /// Relative path of the mesh file (see "File references" in scenes/README.md).
        file: String,
        /// Uniform scale applied to the file's coordinates (default 1: the file is in metres).
        #[serde(default = "default_scale")]
        scale: f64,
        /// Pose of the mesh's frame in the object frame, metres (default origin).
        #[serde(default)]
        position: [f64; 3],
        /// Orientation in the object frame as roll, pitch, yaw, radians.
        #[serde(default)]
        rpy: [f64; 3],
    },
}

fn default_scale() -> f64 {
    1.0
}

/// The nominal pose of an object in the world and its randomisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementFile {
    /// Origin of the object frame in the world, metres.
    pub position: [f64; 3],
    /// Orientation of the object frame in the world as roll, pitch, yaw, radians (default 0).
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Uniform randomisation around the nominal pose (default none).
    #[serde(default)]
    pub randomise: RandomiseFile,
}

/// Half-widths of uniform perturbations added to a placement.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomiseFile {
    /// Half-width per world axis, metres (default 0): position += U(-w, w).
    #[serde(default)]
    pub position: [f64; 3],
    /// Half-width per roll, pitch, yaw, radians (default 0), applied to the nominal rpy.
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// A camera (for stereo: the rig's left camera) reporting 3-D edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// Unique name within the scene, `[a-z0-9-]{1,64}`.
    pub name: String,
    /// Optical centre in the world, metres.
    pub position: [f64; 3],
    /// A point on the optical axis, in the world, metres.
    pub look_at: [f64; 3],
    /// World direction that appears up in the image (default +z).
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Horizontal field of view, radians (default 1.0, in (0, π)).
    #[serde(default = "default_fov")]
    pub fov: f64,
    /// Image width over height (default 4/3).
    #[serde(default = "default_aspect")]
    pub aspect: f64,
    /// Nearest and farthest distance along the optical axis at which edges are reconstructed,
    /// metres (default [0.2, 3.0]).
    #[serde(default = "default_range")]
    pub range: [f64; 2],
}

fn default_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}
fn default_fov() -> f64 {
    1.0
}
fn default_aspect() -> f64 {
    4.0 / 3.0
}
fn default_range() -> [f64; 2] {
    [0.2, 3.0]
}

/// The grasp parameter space of the target object.
///
/// Six numbers `[x, y, z, rx, ry, rz]`: the palm centre in the object frame (metres), then the
/// rotation vector (axis times angle, radians) that turns the nominal hand orientation into the
/// grasp's: `object_from_hand = (x, y, z) · R(nominal_rpy) · exp(rx, ry, rz)`; the rotation vector
/// is expressed in the nominal hand frame (z out of the palm towards the object, y along the
/// fingers, Figure 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspFile {
    /// Orientation of the hand in the object frame at zero rotation vector, as roll, pitch, yaw,
    /// radians (default [π, 0, 0]: the palm faces down the object's −z, a top grasp).
    #[serde(default = "default_nominal_rpy")]
    pub nominal_rpy: [f64; 3],
    /// Lower bounds of `[x, y, z, rx, ry, rz]` (metres, radians).
    pub lo: [f64; 6],
    /// Upper bounds of `[x, y, z, rx, ry, rz]`; each must exceed its lower bound.
    pub hi: [f64; 6],
    /// Relative path of the demonstrated-grasps CSV (see scenes/grasps/README section).
    pub demonstrations: String,
}

fn default_nominal_rpy() -> [f64; 3] {
    [std::f64::consts::PI, 0.0, 0.0]
}

/// The demonstrated motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionFile {
    /// Relative path of the demonstration file, e.g. `demonstrations/reach-to-grasp.csv`.
    pub demonstration: String,
}

/// The robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Relative path of the URDF, e.g. `robots/pa10-barrett.urdf`.
    pub urdf: String,
    /// Pose of the robot's base in the world, metres (default [0, -0.6, 0]).
    #[serde(default = "default_base")]
    pub base_position: [f64; 3],
}

fn default_base() -> [f64; 3] {
    [0.0, -0.6, 0.0]
}
