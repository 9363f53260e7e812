//! Demonstration file formats: CSV, JSON and C3D motion capture, each parsed from bytes.

mod c3d;
mod csv;
mod error;
mod json;

pub use c3d::{C3D_HAND_MARKER, C3D_HAND_X_MARKER, C3D_HAND_Y_MARKER, C3D_TIP_PREFIX, from_c3d};
pub use csv::{from_csv, to_csv};
pub use error::DemonstrationError;
pub use json::from_json;

/// The format of a demonstration file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemonstrationFormat {
    /// Comma-separated values with a header (see [`from_csv`]).
    Csv,
    /// JSON (see [`from_json`]).
    Json,
    /// C3D motion capture (see [`from_c3d`]).
    C3d,
}

impl DemonstrationFormat {
    /// The format named by a file name's extension (`.csv`, `.json`, `.c3d`, any case).
    pub fn from_file_name(name: &str) -> Option<Self> {
        let ext = name.rsplit('.').next()?.to_ascii_lowercase();
        match ext.as_str() {
            "csv" => Some(Self::Csv),
            "json" => Some(Self::Json),
            "c3d" => Some(Self::C3d),
            _ => None,
        }
    }
}

/// Parses a demonstration in `format` from `bytes`; C3D finger tips go through `hand`.
pub fn parse(
    format: DemonstrationFormat,
    bytes: &[u8],
    hand: &dyn super::hand::HandKinematics,
) -> Result<super::Demonstration, DemonstrationError> {
    let text = || {
        std::str::from_utf8(bytes).map_err(|e| DemonstrationError::Parse {
            line: 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|b| **b == b'\n')
                .count(),
            column: 0,
            field: String::new(),
            message: "the file is not UTF-8 text".into(),
        })
    };
    match format {
        DemonstrationFormat::Csv => from_csv(text()?),
        DemonstrationFormat::Json => from_json(text()?),
        DemonstrationFormat::C3d => from_c3d(bytes, hand),
    }
}
