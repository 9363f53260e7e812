//! A cloud of ECVDs in one frame, and its plain serialisable form for JSON.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::ecvd::{Ecvd, EcvdError};

/// A set of descriptors in one frame; the frame is named by the variable holding it
/// (`cloud_in_world`, `model_in_object`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EcvdCloud {
    ecvds: Vec<Ecvd>,
}

impl EcvdCloud {
    /// A cloud of these descriptors.
    pub fn new(ecvds: Vec<Ecvd>) -> Self {
        Self { ecvds }
    }
    /// The descriptors.
    pub fn ecvds(&self) -> &[Ecvd] {
        &self.ecvds
    }
    /// Number of descriptors.
    pub fn len(&self) -> usize {
        self.ecvds.len()
    }
    /// Whether the cloud is empty.
    pub fn is_empty(&self) -> bool {
        self.ecvds.is_empty()
    }
    /// The cloud in frame b: `b_from_a * self` for a cloud in frame a.
    pub fn transformed(&self, b_from_a: &Isometry3<f64>) -> Self {
        Self {
            ecvds: self.ecvds.iter().map(|e| e.transformed(b_from_a)).collect(),
        }
    }
    /// Appends the descriptors of `other` (in the same frame).
    pub fn extend(&mut self, other: EcvdCloud) {
        self.ecvds.extend(other.ecvds);
    }
    /// The plain form for JSON.
    pub fn to_view(&self, frame: &str) -> CloudView {
        CloudView {
            frame: frame.to_owned(),
            ecvds: self.ecvds.iter().map(EcvdView::from).collect(),
        }
    }
}

/// One descriptor as plain JSON values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EcvdView {
    /// Position, metres.
    pub position: [f64; 3],
    /// Unit direction.
    pub direction: [f64; 3],
    /// RGB in [0, 1], if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<[f32; 3]>,
    /// Confidence in [0, 1].
    pub confidence: f64,
}

impl From<&Ecvd> for EcvdView {
    fn from(e: &Ecvd) -> Self {
        let p = e.position();
        let d = e.direction();
        Self {
            position: [p.x, p.y, p.z],
            direction: [d.x, d.y, d.z],
            colour: e.colour(),
            confidence: e.confidence(),
        }
    }
}

impl TryFrom<&EcvdView> for Ecvd {
    type Error = EcvdError;
    fn try_from(v: &EcvdView) -> Result<Self, EcvdError> {
        let e = Ecvd::new(Point3::from(v.position), Vector3::from(v.direction))?
            .with_confidence(v.confidence)?;
        Ok(match v.colour {
            Some(c) => e.with_colour(c),
            None => e,
        })
    }
}

/// A cloud as plain JSON values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CloudView {
    /// Name of the frame the positions are in (e.g. "world").
    pub frame: String,
    /// The descriptors.
    pub ecvds: Vec<EcvdView>,
}
