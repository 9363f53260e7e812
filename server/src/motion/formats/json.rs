//! JSON demonstrations.
//!
//! Format: `{"samples": [{"t": 0.0, "position": [x, y, z], "orientation": [w, x, y, z],
//! "fingers": [f1, …]}, …]}` with the units and frames of the CSV format: seconds, metres in the
//! world frame, world_from_hand as a quaternion (optional, identity when absent), proximal finger
//! angles in radians (optional). Unknown fields are refused.

use nalgebra::{Point3, Quaternion, UnitQuaternion};
use serde::Deserialize;

use super::error::DemonstrationError;
use crate::motion::Demonstration;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    samples: Vec<Sample>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Sample {
    t: f64,
    position: [f64; 3],
    #[serde(default)]
    orientation: Option<[f64; 4]>,
    #[serde(default)]
    fingers: Vec<f64>,
}

/// Parses a JSON demonstration (see the module documentation).
pub fn from_json(text: &str) -> Result<Demonstration, DemonstrationError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let file: File = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        DemonstrationError::Parse {
            line: inner.line(),
            column: inner.column(),
            field,
            message: inner.to_string(),
        }
    })?;
    let n = file.samples.len();
    let (mut times, mut positions, mut orientations, mut fingers) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (k, s) in file.samples.into_iter().enumerate() {
        times.push(s.t);
        positions.push(Point3::from(s.position));
        let q = match s.orientation {
            Some([w, x, y, z]) => {
                let q = Quaternion::new(w, x, y, z);
                if q.norm().is_nan() || q.norm() <= 1e-9 {
                    return Err(DemonstrationError::Parse {
                        line: 0,
                        column: 0,
                        field: format!("samples[{k}].orientation"),
                        message: "the quaternion has zero length".into(),
                    });
                }
                UnitQuaternion::from_quaternion(q)
            }
            None => UnitQuaternion::identity(),
        };
        orientations.push(q);
        fingers.push(s.fingers);
    }
    Ok(Demonstration::new(times, positions, orientations, fingers)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_demonstration_is_read() {
        let samples: Vec<String> = (0..6)
            .map(|k| {
                format!(
                    r#"{{"t": {}, "position": [{}, 0, 0], "fingers": [0.5]}}"#,
                    k as f64 * 0.1,
                    k
                )
            })
            .collect();
        let demo = from_json(&format!(r#"{{"samples": [{}]}}"#, samples.join(","))).unwrap();
        assert_eq!(demo.len(), 6);
        assert_eq!(demo.finger_count(), 1);
    }

    #[test]
    fn json_errors_name_line_column_and_field() {
        let text = "{\"samples\": [\n {\"t\": 0, \"position\": [0, 0, 0]},\n {\"t\": 1, \"position\": [0, \"x\", 0]}\n]}";
        let err = from_json(text).unwrap_err();
        let (line, column, field) = err.location().unwrap();
        assert_eq!((line, field), (3, "samples[1].position[1]"), "{err}");
        assert!(column > 20);
    }
}
