//! The geometric primitives an object is composed of, each posed in the object frame.

use std::sync::Arc;

use nalgebra::{Isometry3, Vector3};

use super::mesh::TriMesh;

/// A solid shape in its own part frame. Cylinders and capsules have their axis along local z.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box centred on the part frame.
    Box {
        /// Half extents along x, y, z, metres (all > 0).
        half_extents: Vector3<f64>,
    },
    /// A cylinder along z, centred on the part frame.
    Cylinder {
        /// Radius, metres (> 0).
        radius: f64,
        /// Half the length along z, metres (> 0).
        half_length: f64,
    },
    /// A capsule along z: hemispheres centred at z = ±half_length.
    Capsule {
        /// Radius, metres (> 0).
        radius: f64,
        /// Half the distance between the hemisphere centres, metres (> 0).
        half_length: f64,
    },
    /// A sphere centred on the part frame.
    Sphere {
        /// Radius, metres (> 0).
        radius: f64,
    },
    /// A triangle mesh in the part frame.
    Mesh(Arc<TriMesh>),
}

impl Shape {
    /// Radius of a sphere about the part origin that contains the shape, metres.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Shape::Box { half_extents } => half_extents.norm(),
            Shape::Cylinder {
                radius,
                half_length,
            } => radius.hypot(*half_length),
            Shape::Capsule {
                radius,
                half_length,
            } => radius + half_length,
            Shape::Sphere { radius } => *radius,
            Shape::Mesh(m) => m
                .vertices()
                .iter()
                .map(|v| v.coords.norm())
                .fold(0.0, f64::max),
        }
    }
}

/// One part of an object: a shape and where it sits.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// Pose of the part frame in the object frame.
    pub object_from_part: Isometry3<f64>,
    /// The shape in the part frame.
    pub shape: Shape,
}
