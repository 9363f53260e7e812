//! C3D motion-capture demonstrations, as a VICON system exports them (read with `c3dio`).
//!
//! Markers, by label (case-insensitive, surrounding spaces ignored):
//! - `HAND` (required): the palm centre;
//! - `HAND_X`, `HAND_Y` (optional, together): points along the hand's x and y axes from `HAND`;
//!   the orientation is built from them by Gram–Schmidt (hand z = x × y, the palm normal). Without
//!   them the hand keeps the identity orientation;
//! - `TIP1` … `TIPN` (optional): finger tips, converted to proximal angles by the hand model's
//!   inverse kinematics (finger frames at spread 0).
//!
//! Units follow `POINT:UNITS` (`mm` or `m`); time stamps come from `POINT:RATE`. A marker with a
//! negative residual (not seen by any camera) is an error naming its frame and label.

use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

use super::error::DemonstrationError;
use crate::motion::Demonstration;
use crate::motion::hand::HandKinematics;

/// Label of the palm-centre marker.
pub const C3D_HAND_MARKER: &str = "HAND";
/// Label of the marker along hand x.
pub const C3D_HAND_X_MARKER: &str = "HAND_X";
/// Label of the marker along hand y.
pub const C3D_HAND_Y_MARKER: &str = "HAND_Y";
/// Prefix of the finger-tip markers (`TIP1`, `TIP2`, …).
pub const C3D_TIP_PREFIX: &str = "TIP";

/// Parses a C3D file's bytes into a demonstration; finger tips go through `hand`.
pub fn from_c3d(
    bytes: &[u8],
    hand: &dyn HandKinematics,
) -> Result<Demonstration, DemonstrationError> {
    let c3d = c3dio::C3d::from_bytes(bytes).map_err(|e| DemonstrationError::Parse {
        line: 0,
        column: 0,
        field: "c3d".into(),
        message: format!("not a readable C3D file: {e:?}"),
    })?;
    let points = &c3d.points;
    let labels: Vec<String> = points
        .labels
        .iter()
        .map(|l| l.trim().to_ascii_uppercase())
        .collect();
    let find = |name: &str| labels.iter().position(|l| l == name);
    let hand_col = find(C3D_HAND_MARKER).ok_or(DemonstrationError::MissingField {
        field: format!("marker {C3D_HAND_MARKER}"),
    })?;
    let axes = match (find(C3D_HAND_X_MARKER), find(C3D_HAND_Y_MARKER)) {
        (Some(x), Some(y)) => Some((x, y)),
        (None, None) => None,
        (None, _) => {
            return Err(DemonstrationError::MissingField {
                field: format!("marker {C3D_HAND_X_MARKER}"),
            });
        }
        (_, None) => {
            return Err(DemonstrationError::MissingField {
                field: format!("marker {C3D_HAND_Y_MARKER}"),
            });
        }
    };
    let mut tips = Vec::new();
    while let Some(col) = find(&format!("{C3D_TIP_PREFIX}{}", tips.len() + 1)) {
        tips.push(col);
    }
    let units: String = points
        .units
        .iter()
        .collect::<String>()
        .trim()
        .to_ascii_lowercase();
    let scale = match units.as_str() {
        "mm" | "" => 0.001,
        "m" => 1.0,
        "cm" => 0.01,
        other => {
            return Err(DemonstrationError::Parse {
                line: 0,
                column: 0,
                field: "POINT:UNITS".into(),
                message: format!("unknown unit `{other}` (expected mm, cm or m)"),
            });
        }
    };
    let rate = points.frame_rate as f64;
    if !(rate > 0.0 && rate.is_finite()) {
        return Err(DemonstrationError::Parse {
            line: 0,
            column: 0,
            field: "POINT:RATE".into(),
            message: format!("frame rate {rate} Hz is not positive"),
        });
    }
    let frames = points.rows();
    let marker = |frame: usize, col: usize| -> Result<Point3<f64>, DemonstrationError> {
        let m = &points.points[frame][col];
        let p = Point3::new(m.point[0] as f64, m.point[1] as f64, m.point[2] as f64) * scale;
        if m.residual < 0.0 || !p.coords.iter().all(|c| c.is_finite()) {
            return Err(DemonstrationError::Parse {
                line: frame + 1,
                column: col + 1,
                field: labels[col].clone(),
                message: "marker not tracked in this frame".into(),
            });
        }
        Ok(p)
    };
    let (mut times, mut positions, mut orientations, mut fingers) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for frame in 0..frames {
        let palm = marker(frame, hand_col)?;
        let world_from_hand = match axes {
            Some((xc, yc)) => {
                let x = (marker(frame, xc)? - palm)
                    .try_normalize(1e-9)
                    .ok_or_else(|| DemonstrationError::Parse {
                        line: frame + 1,
                        column: xc + 1,
                        field: labels[xc].clone(),
                        message: "marker coincides with HAND".into(),
                    })?;
                let y_raw = marker(frame, yc)? - palm;
                let y = (y_raw - x * x.dot(&y_raw))
                    .try_normalize(1e-9)
                    .ok_or_else(|| DemonstrationError::Parse {
                        line: frame + 1,
                        column: yc + 1,
                        field: labels[yc].clone(),
                        message: "marker is in line with HAND and HAND_X".into(),
                    })?;
                let z: Vector3<f64> = x.cross(&y);
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                    Matrix3::from_columns(&[x, y, z]),
                ))
            }
            None => UnitQuaternion::identity(),
        };
        let hand_from_world =
            nalgebra::Isometry3::from_parts(palm.coords.into(), world_from_hand).inverse();
        let mut angles = Vec::with_capacity(tips.len());
        for (f, col) in tips.iter().enumerate() {
            let finger = f.min(hand.finger_count().saturating_sub(1));
            let finger_from_hand = hand.hand_from_finger(finger, 0.0).inverse();
            let tip_in_finger = finger_from_hand * (hand_from_world * marker(frame, *col)?);
            angles.push(hand.proximal_from_tip(&tip_in_finger));
        }
        times.push(frame as f64 / rate);
        positions.push(palm);
        orientations.push(world_from_hand);
        fingers.push(angles);
    }
    Ok(Demonstration::new(times, positions, orientations, fingers)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::generator::{ReachToGraspShape, reach_to_grasp};
    use crate::motion::hand::BarrettHand;
    use c3dio::data::MarkerPoint;

    /// Writes the generated demonstration as a VICON-like C3D file (markers in millimetres).
    fn write_c3d(path: &std::path::Path, with_gap: bool) {
        let hand = BarrettHand::default();
        let demo = reach_to_grasp(&ReachToGraspShape::default());
        let mut c3d = c3dio::C3d::new();
        // c3dio writes a parameter section per group and expects each group to exist.
        for group in [
            "POINT",
            "ANALOG",
            "FORCE_PLATFORM",
            "EVENT",
            "EVENT_CONTEXT",
            "MANUFACTURER",
            "SEG",
        ] {
            c3d.parameters.insert_group(group, String::new());
        }
        c3d.points.labels = ["HAND", "HAND_X", "HAND_Y", "TIP1", "TIP2", "TIP3"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        c3d.points.descriptions = vec![String::new(); 6];
        c3d.points.units = ['m', 'm', ' ', ' '];
        c3d.points.frame_rate = 100.0;
        c3d.points.scale_factor = 1.0;
        c3d.points.first_frame = 1;
        c3d.points.last_frame = demo.len() as u16;
        for k in 0..demo.len() {
            let pose = nalgebra::Isometry3::from_parts(
                demo.hand_in_world()[k].coords.into(),
                demo.world_from_hand()[k],
            );
            let mut row = vec![
                pose * Point3::origin(),
                pose * Point3::new(0.05, 0.0, 0.0),
                pose * Point3::new(0.0, 0.05, 0.0),
            ];
            for f in 0..3 {
                let tip =
                    hand.hand_from_finger(f, 0.0) * hand.tip_in_finger(demo.finger_angles()[k][f]);
                row.push(pose * tip);
            }
            let row: Vec<MarkerPoint> = row
                .iter()
                .enumerate()
                .map(|(col, p)| MarkerPoint {
                    point: [
                        (p.x * 1000.0) as f32,
                        (p.y * 1000.0) as f32,
                        (p.z * 1000.0) as f32,
                    ],
                    residual: if with_gap && k == 7 && col == 4 {
                        -1.0
                    } else {
                        0.5
                    },
                    cameras: [true; 7],
                })
                .collect();
            c3d.points.points.push_row(row);
        }
        c3d.write_path(path.to_path_buf())
            .expect("c3dio writes the file");
    }

    #[test]
    fn c3d_markers_give_the_hand_pose_and_finger_angles() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("reach.c3d");
        write_c3d(&path, false);
        let bytes = std::fs::read(&path).unwrap();
        let demo = from_c3d(&bytes, &BarrettHand::default()).unwrap();
        let truth = reach_to_grasp(&ReachToGraspShape::default());
        assert_eq!(demo.len(), truth.len());
        assert_eq!(demo.finger_count(), 3);
        for k in [0, 40, 80, truth.len() - 1] {
            assert!((demo.times()[k] - truth.times()[k]).abs() < 1e-6);
            assert!((demo.hand_in_world()[k] - truth.hand_in_world()[k]).norm() < 1e-4);
            assert!(demo.world_from_hand()[k].angle_to(&truth.world_from_hand()[k]) < 1e-3);
            for f in 0..3 {
                let err = (demo.finger_angles()[k][f] - truth.finger_angles()[k][f]).abs();
                assert!(err < 5e-3, "finger {f} at {k}: {err}");
            }
        }
    }

    #[test]
    fn untracked_c3d_marker_is_named_with_its_frame() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("gap.c3d");
        write_c3d(&path, true);
        let err = from_c3d(&std::fs::read(&path).unwrap(), &BarrettHand::default()).unwrap_err();
        assert_eq!(err.location(), Some((8, 5, "TIP2")), "{err}");
        assert!(from_c3d(b"not a c3d file at all", &BarrettHand::default()).is_err());
    }
}
