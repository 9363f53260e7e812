//! A rigid object of a scene: parts, mass, friction and placement.

use nalgebra::Isometry3;

use super::placement::Placement;
use super::shape::Part;

/// A validated object (mass > 0, friction >= 0, at least one part).
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub(super) name: String,
    pub(super) mass: f64,
    pub(super) friction: f64,
    pub(super) parts: Vec<Part>,
    pub(super) placement: Placement,
}

impl Object {
    /// Unique name within its scene.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Mass, kilograms.
    pub fn mass(&self) -> f64 {
        self.mass
    }
    /// Coulomb friction coefficient.
    pub fn friction(&self) -> f64 {
        self.friction
    }
    /// Parts, posed in the object frame.
    pub fn parts(&self) -> &[Part] {
        &self.parts
    }
    /// Nominal placement and its randomisation.
    pub fn placement(&self) -> &Placement {
        &self.placement
    }
    /// Radius of a sphere about the object origin that contains every part, metres.
    pub fn bounding_radius(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| p.object_from_part.translation.vector.norm() + p.shape.bounding_radius())
            .fold(0.0, f64::max)
    }
    /// `world_from_part` for every part when the object sits at `world_from_object`.
    pub fn world_from_parts(&self, world_from_object: &Isometry3<f64>) -> Vec<Isometry3<f64>> {
        self.parts
            .iter()
            .map(|p| world_from_object * p.object_from_part)
            .collect()
    }
}
