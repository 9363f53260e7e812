//! CSV demonstrations.
//!
//! Format: lines starting with `#` and blank lines are ignored; the first other line is a header
//! naming the columns, in any order:
//! - `t`: time stamp, s (strictly increasing);
//! - `px`, `py`, `pz`: hand (palm centre) position in the world frame, m;
//! - `qw`, `qx`, `qy`, `qz`: hand orientation world_from_hand as a quaternion (normalised on read);
//! - `f1` … `fN` (optional): proximal joint angle of each finger, rad, 0 = open.
//!
//! Orientation columns may be left out together (the hand keeps the identity orientation).

use nalgebra::{Point3, Quaternion, UnitQuaternion};

use super::error::DemonstrationError;
use crate::motion::Demonstration;

const REQUIRED: [&str; 4] = ["t", "px", "py", "pz"];
const ORIENTATION: [&str; 4] = ["qw", "qx", "qy", "qz"];

/// Parses a CSV demonstration (see the module documentation for the columns).
pub fn from_csv(text: &str) -> Result<Demonstration, DemonstrationError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or(DemonstrationError::MissingField {
        field: "header".into(),
    })?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |name: &str| names.iter().position(|n| *n == name);
    let mut fingers = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let known = REQUIRED.contains(name) || ORIENTATION.contains(name);
        let finger = name.strip_prefix('f').and_then(|n| n.parse::<usize>().ok());
        match finger {
            Some(k) if k >= 1 => fingers.push((k, i)),
            _ if known => {}
            _ => {
                return Err(DemonstrationError::Parse {
                    line: header_line,
                    column: i + 1,
                    field: name.to_string(),
                    message: "unknown column (expected t, px, py, pz, qw, qx, qy, qz, f1…fN)"
                        .into(),
                });
            }
        }
    }
    fingers.sort();
    for (expected, (k, i)) in fingers.iter().enumerate() {
        if *k != expected + 1 {
            return Err(DemonstrationError::Parse {
                line: header_line,
                column: i + 1,
                field: format!("f{k}"),
                message: format!(
                    "finger columns must be numbered f1…fN without gaps, f{} is missing",
                    expected + 1
                ),
            });
        }
    }
    let required: Vec<usize> = REQUIRED
        .iter()
        .map(|n| {
            find(n).ok_or(DemonstrationError::MissingField {
                field: n.to_string(),
            })
        })
        .collect::<Result<_, _>>()?;
    let orientation: Vec<Option<usize>> = ORIENTATION.iter().map(|n| find(n)).collect();
    let has_orientation = orientation.iter().any(Option::is_some);
    if has_orientation && let Some(k) = orientation.iter().position(Option::is_none) {
        return Err(DemonstrationError::MissingField {
            field: ORIENTATION[k].to_string(),
        });
    }

    let (mut times, mut positions, mut orientations, mut angles) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (line, row) in lines {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(DemonstrationError::Parse {
                line,
                column: cells.len().min(names.len()) + 1,
                field: names.get(cells.len()).unwrap_or(&"").to_string(),
                message: format!("{} values, the header has {}", cells.len(), names.len()),
            });
        }
        let value = |i: usize| -> Result<f64, DemonstrationError> {
            let v: f64 = cells[i].parse().map_err(|_| DemonstrationError::Parse {
                line,
                column: i + 1,
                field: names[i].to_string(),
                message: format!("`{}` is not a number", cells[i]),
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(DemonstrationError::Parse {
                    line,
                    column: i + 1,
                    field: names[i].to_string(),
                    message: "not a finite number".into(),
                })
            }
        };
        times.push(value(required[0])?);
        positions.push(Point3::new(
            value(required[1])?,
            value(required[2])?,
            value(required[3])?,
        ));
        if has_orientation {
            let c: Vec<f64> = orientation
                .iter()
                .map(|i| value(i.unwrap_or(0)))
                .collect::<Result<_, _>>()?;
            let q = Quaternion::new(c[0], c[1], c[2], c[3]);
            if q.norm() < 1e-9 {
                return Err(DemonstrationError::Parse {
                    line,
                    column: orientation[0].unwrap_or(0) + 1,
                    field: "qw".into(),
                    message: "the quaternion has zero length".into(),
                });
            }
            orientations.push(UnitQuaternion::from_quaternion(q));
        } else {
            orientations.push(UnitQuaternion::identity());
        }
        angles.push(
            fingers
                .iter()
                .map(|(_, i)| value(*i))
                .collect::<Result<Vec<_>, _>>()?,
        );
        // Strictly increasing time, reported at its line rather than its sample index.
        let n = times.len();
        if n > 1 && times[n - 1] <= times[n - 2] {
            return Err(DemonstrationError::Parse {
                line,
                column: required[0] + 1,
                field: "t".into(),
                message: format!(
                    "time {} s does not increase on {} s",
                    times[n - 1],
                    times[n - 2]
                ),
            });
        }
    }
    Ok(Demonstration::new(times, positions, orientations, angles)?)
}

/// Writes a demonstration as CSV with every column (the inverse of [`from_csv`]).
pub fn to_csv(demo: &Demonstration, comment: &str) -> String {
    let mut out = String::new();
    for line in comment.lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    out.push_str("t,px,py,pz,qw,qx,qy,qz");
    for f in 1..=demo.finger_count() {
        out.push_str(&format!(",f{f}"));
    }
    out.push('\n');
    for k in 0..demo.len() {
        let p = demo.hand_in_world()[k];
        let q = demo.world_from_hand()[k];
        out.push_str(&format!(
            "{:.4},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            demo.times()[k],
            p.x,
            p.y,
            p.z,
            q.w,
            q.i,
            q.j,
            q.k
        ));
        for a in &demo.finger_angles()[k] {
            out.push_str(&format!(",{a:.6}"));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::generator::{ReachToGraspShape, reach_to_grasp};

    #[test]
    fn csv_round_trips_the_generated_demonstration() {
        let demo = reach_to_grasp(&ReachToGraspShape::default());
        let back = from_csv(&to_csv(&demo, "test")).unwrap();
        assert_eq!(back.len(), demo.len());
        assert_eq!(back.finger_count(), 3);
        let err = (back.hand_in_world()[40] - demo.hand_in_world()[40]).norm();
        assert!(err < 1e-5);
    }

    #[test]
    fn csv_errors_name_line_column_and_field() {
        let text = "# a comment\nt,px,py,pz,f1\n0,0,0,0,0\n0.1,0,zero,0,0\n";
        let err = from_csv(text).unwrap_err();
        assert_eq!(err.location(), Some((4, 3, "py")), "{err}");
        let err = from_csv("t,px,py,pz,speed\n").unwrap_err();
        assert_eq!(err.location(), Some((1, 5, "speed")));
        let err = from_csv("t,px,py\n0,0,0\n").unwrap_err();
        assert_eq!(err, DemonstrationError::MissingField { field: "pz".into() });
        let rows: String = (0..6)
            .map(|k| format!("{},0,0,0\n", if k == 3 { 0 } else { k }))
            .collect();
        let err = from_csv(&format!("t,px,py,pz\n{rows}")).unwrap_err();
        assert_eq!(err.location(), Some((5, 1, "t")), "{err}");
    }
}
