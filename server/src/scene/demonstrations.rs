//! Demonstrated grasps: a CSV of object-frame grasp parameters with rewards.
//!
//! Format: lines starting with `#` are comments; the first other line is the header
//! `x,y,z,rx,ry,rz,reward`; each following line is one grasp (see `GraspSpace` for the meaning of
//! the six parameters) and its reward in [0, 1].

/// One demonstrated grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemonstratedGrasp {
    /// `[x, y, z, rx, ry, rz]` in the object frame (metres, radians).
    pub params: [f64; 6],
    /// Reward in [0, 1].
    pub reward: f64,
}

/// Why a demonstrated-grasps file is malformed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemonstrationsError {
    /// The header line is not `x,y,z,rx,ry,rz,reward`.
    #[error("line {line}: header must be x,y,z,rx,ry,rz,reward, found {found:?}")]
    BadHeader {
        /// 1-based line number.
        line: usize,
        /// The header found.
        found: String,
    },
    /// A row does not have seven numbers.
    #[error("line {line}, column {column}: {reason}")]
    BadValue {
        /// 1-based line number.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        reason: String,
    },
    /// The file has a header but no grasps.
    #[error("no grasps in the file")]
    Empty,
}

const HEADER: [&str; 7] = ["x", "y", "z", "rx", "ry", "rz", "reward"];

/// Parses the CSV text of demonstrated grasps.
pub fn parse_demonstrated_grasps(
    text: &str,
) -> Result<Vec<DemonstratedGrasp>, DemonstrationsError> {
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((line, header)) = rows.next() else {
        return Err(DemonstrationsError::Empty);
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    if names != HEADER {
        return Err(DemonstrationsError::BadHeader {
            line,
            found: header.to_owned(),
        });
    }
    let mut grasps = Vec::new();
    for (line, row) in rows {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != 7 {
            return Err(DemonstrationsError::BadValue {
                line,
                column: cells.len().min(7),
                reason: format!("expected 7 columns, found {}", cells.len()),
            });
        }
        let mut values = [0.0; 7];
        for (column, (cell, value)) in cells.iter().zip(values.iter_mut()).enumerate() {
            *value = cell
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| DemonstrationsError::BadValue {
                    line,
                    column: column + 1,
                    reason: format!("{}: {cell:?} is not a finite number", HEADER[column]),
                })?;
        }
        if !(0.0..=1.0).contains(&values[6]) {
            return Err(DemonstrationsError::BadValue {
                line,
                column: 7,
                reason: format!("reward {} is outside [0, 1]", values[6]),
            });
        }
        grasps.push(DemonstratedGrasp {
            params: [
                values[0], values[1], values[2], values[3], values[4], values[5],
            ],
            reward: values[6],
        });
    }
    if grasps.is_empty() {
        return Err(DemonstrationsError::Empty);
    }
    Ok(grasps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rows_and_names_bad_cells() {
        let ok = "# comment\nx,y,z,rx,ry,rz,reward\n0,0,0.1,0,0,0.5,0.8\n";
        let g = parse_demonstrated_grasps(ok).unwrap();
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].params[5], 0.5);
        let bad = "x,y,z,rx,ry,rz,reward\n0,0,zero,0,0,0,0.5\n";
        assert_eq!(
            parse_demonstrated_grasps(bad).unwrap_err(),
            DemonstrationsError::BadValue {
                line: 2,
                column: 3,
                reason: "z: \"zero\" is not a finite number".into()
            }
        );
        assert!(parse_demonstrated_grasps("x,y\n").is_err());
        assert!(parse_demonstrated_grasps("x,y,z,rx,ry,rz,reward\n0,0,0,0,0,0,2\n").is_err());
    }
}
