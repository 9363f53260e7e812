//! An early-cognitive-vision descriptor: a short 3-D edge segment with a position and a direction.

use nalgebra::{Isometry3, Point3, Unit, Vector3};

/// Why a descriptor could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EcvdError {
    /// A coordinate of the position is NaN or infinite.
    #[error("ECVD position {position:?} is not finite")]
    NonFinitePosition {
        /// The offending position, in metres.
        position: [f64; 3],
    },
    /// The direction is not finite or too short to normalise.
    #[error("ECVD direction {direction:?} is not a finite non-zero vector")]
    BadDirection {
        /// The offending direction.
        direction: [f64; 3],
    },
    /// The confidence lies outside [0, 1].
    #[error("ECVD confidence {confidence} is outside [0, 1]")]
    BadConfidence {
        /// The offending confidence.
        confidence: f64,
    },
}

/// One edge descriptor (Figure 4 of the paper): the position of a short edge segment and its unit
/// direction, in the frame the owning cloud names (world, object or hand).
///
/// An edge has no orientation of its own: `direction` and `-direction` describe the same edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecvd {
    position: Point3<f64>,
    direction: Unit<Vector3<f64>>,
    colour: Option<[f32; 3]>,
    confidence: f64,
}

impl Ecvd {
    /// A descriptor at `position` (metres) along `direction` (any non-zero length), with full
    /// confidence and no colour.
    pub fn new(position: Point3<f64>, direction: Vector3<f64>) -> Result<Self, EcvdError> {
        if !position.coords.iter().all(|c| c.is_finite()) {
            return Err(EcvdError::NonFinitePosition {
                position: [position.x, position.y, position.z],
            });
        }
        let norm = direction.norm();
        if !norm.is_finite() || norm < 1e-12 {
            return Err(EcvdError::BadDirection {
                direction: [direction.x, direction.y, direction.z],
            });
        }
        Ok(Self {
            position,
            direction: Unit::new_unchecked(direction / norm),
            colour: None,
            confidence: 1.0,
        })
    }

    /// The same descriptor with an RGB colour (each channel in [0, 1]).
    pub fn with_colour(mut self, colour: [f32; 3]) -> Self {
        self.colour = Some(colour.map(|c| c.clamp(0.0, 1.0)));
        self
    }

    /// The same descriptor with a confidence in [0, 1].
    pub fn with_confidence(mut self, confidence: f64) -> Result<Self, EcvdError> {
        if !(0.0..=1.0).contains(&confidence) {
            return Err(EcvdError::BadConfidence { confidence });
        }
        self.confidence = confidence;
        Ok(self)
    }

    /// Position of the edge segment's centre, in metres, in the cloud's frame.
    pub fn position(&self) -> Point3<f64> {
        self.position
    }

    /// Unit direction of the edge, in the cloud's frame.
    pub fn direction(&self) -> Unit<Vector3<f64>> {
        self.direction
    }

    /// Colour of the edge, if the vision system reported one.
    pub fn colour(&self) -> Option<[f32; 3]> {
        self.colour
    }

    /// Confidence in [0, 1] (1 for model edges and when the source reports none).
    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// The descriptor expressed in another frame: `b_from_a * self` for a descriptor in frame a.
    pub fn transformed(&self, b_from_a: &Isometry3<f64>) -> Self {
        Self {
            position: b_from_a * self.position,
            direction: Unit::new_unchecked(b_from_a.rotation * self.direction.into_inner()),
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_is_normalised_and_bad_values_rejected() {
        let e = Ecvd::new(Point3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 3.0, 0.0)).unwrap();
        assert!((e.direction().norm() - 1.0).abs() < 1e-12);
        assert!(Ecvd::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::x()).is_err());
        assert!(Ecvd::new(Point3::origin(), Vector3::zeros()).is_err());
        assert!(e.with_confidence(1.5).is_err());
    }

    #[test]
    fn transform_moves_position_and_turns_direction() {
        let e = Ecvd::new(Point3::new(1.0, 0.0, 0.0), Vector3::x()).unwrap();
        let b_from_a = Isometry3::new(
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::z() * std::f64::consts::FRAC_PI_2,
        );
        let t = e.transformed(&b_from_a);
        assert!((t.position() - Point3::new(0.0, 1.0, 1.0)).norm() < 1e-12);
        assert!((t.direction().into_inner() - Vector3::y()).norm() < 1e-12);
    }
}
