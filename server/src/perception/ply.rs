//! PLY files of ECVD clouds: vertices with position `x y z` and direction `dx dy dz`.
//!
//! Written as ascii or binary_little_endian with `double` coordinates, a `float confidence`
//! and, when any descriptor has one, `uchar red green blue`. Read: both formats, any numeric
//! property type, direction as `dx dy dz` or `nx ny nz`, other elements skipped.
//! We use a small reader of our own: the ply-rs crate has had no release since 2020, and the
//! subset we need (one element, scalar properties) is a few hundred lines.

use std::fmt::Write as _;

use nalgebra::{Point3, Vector3};

use super::cloud::EcvdCloud;
use super::ecvd::Ecvd;

/// The two encodings we write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyFormat {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
}

/// Why a PLY file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlyError {
    /// The header is malformed or unsupported.
    #[error("PLY header line {line}: {message}")]
    Header {
        /// 1-based header line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The vertex element lacks a property we need.
    #[error("PLY vertex element has no property {name:?}")]
    MissingProperty {
        /// The missing property, e.g. "dx".
        name: String,
    },
    /// The body ends early or holds a bad value.
    #[error("PLY {element} {index}: {message}")]
    Body {
        /// Element name.
        element: String,
        /// 0-based element index.
        index: usize,
        /// What is wrong.
        message: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
    fn read_le(self, b: &[u8]) -> f64 {
        match self {
            Self::I8 => f64::from(b[0] as i8),
            Self::U8 => f64::from(b[0]),
            Self::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Self::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Self::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::F64 => f64::from_le_bytes(b[..8].try_into().expect("8 bytes")),
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, kind: Scalar },
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Writes `cloud` as PLY; `comment` goes into a header comment (e.g. the frame's name).
pub fn write_ply(cloud: &EcvdCloud, format: PlyFormat, comment: &str) -> Vec<u8> {
    let with_colour = cloud.ecvds().iter().any(|e| e.colour().is_some());
    let mut header = String::from("ply\n");
    header.push_str(match format {
        PlyFormat::Ascii => "format ascii 1.0\n",
        PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
    });
    for line in comment.lines() {
        let _ = writeln!(header, "comment {line}");
    }
    let _ = writeln!(header, "element vertex {}", cloud.len());
    for name in ["x", "y", "z", "dx", "dy", "dz"] {
        let _ = writeln!(header, "property double {name}");
    }
    header.push_str("property float confidence\n");
    if with_colour {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    header.push_str("end_header\n");
    let mut out = header.into_bytes();
    let channel = |c: f32| (c * 255.0).round().clamp(0.0, 255.0) as u8;
    for e in cloud.ecvds() {
        let p = e.position();
        let d = e.direction();
        let rgb = e.colour().unwrap_or([0.0; 3]).map(channel);
        match format {
            PlyFormat::Ascii => {
                let mut line = format!(
                    "{} {} {} {} {} {} {}",
                    p.x,
                    p.y,
                    p.z,
                    d.x,
                    d.y,
                    d.z,
                    e.confidence() as f32
                );
                if with_colour {
                    let _ = write!(line, " {} {} {}", rgb[0], rgb[1], rgb[2]);
                }
                line.push('\n');
                out.extend_from_slice(line.as_bytes());
            }
            PlyFormat::BinaryLittleEndian => {
                for v in [p.x, p.y, p.z, d.x, d.y, d.z] {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                out.extend_from_slice(&(e.confidence() as f32).to_le_bytes());
                if with_colour {
                    out.extend_from_slice(&rgb);
                }
            }
        }
    }
    out
}

/// Reads an ECVD cloud from PLY bytes (ascii or binary_little_endian).
pub fn read_ply(bytes: &[u8]) -> Result<EcvdCloud, PlyError> {
    let header_err = |line: usize, message: &str| PlyError::Header {
        line,
        message: message.to_owned(),
    };
    // The header is ASCII lines up to and including "end_header\n".
    let mut pos = 0;
    let mut lines = Vec::new();
    loop {
        let Some(rel) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(header_err(lines.len() + 1, "no end_header line"));
        };
        let line = std::str::from_utf8(&bytes[pos..pos + rel])
            .map_err(|_| header_err(lines.len() + 1, "not ASCII"))?
            .trim_end_matches('\r')
            .to_owned();
        pos += rel + 1;
        let done = line.trim() == "end_header";
        lines.push(line);
        if done {
            break;
        }
    }
    if lines.first().map(|l| l.trim()) != Some("ply") {
        return Err(header_err(1, "the file must start with \"ply\""));
    }
    let mut binary = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(1) {
        let n = i + 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", "ascii", _] => binary = Some(false),
            ["format", "binary_little_endian", _] => binary = Some(true),
            ["format", other, _] => {
                return Err(header_err(n, &format!("format {other} is not supported")));
            }
            ["comment", ..] | ["obj_info", ..] | ["end_header"] | [] => {}
            ["element", name, count] => elements.push(Element {
                name: (*name).to_owned(),
                count: count
                    .parse()
                    .map_err(|_| header_err(n, &format!("bad element count {count:?}")))?,
                properties: Vec::new(),
            }),
            ["property", "list", count, item, _name] => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| header_err(n, "property before any element"))?;
                let (Some(count), Some(item)) = (Scalar::parse(count), Scalar::parse(item)) else {
                    return Err(header_err(n, "unknown list property type"));
                };
                element.properties.push(Property::List { count, item });
            }
            ["property", kind, name] => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| header_err(n, "property before any element"))?;
                let kind = Scalar::parse(kind)
                    .ok_or_else(|| header_err(n, &format!("unknown property type {kind:?}")))?;
                element.properties.push(Property::Scalar {
                    name: (*name).to_owned(),
                    kind,
                });
            }
            _ => return Err(header_err(n, &format!("cannot read {line:?}"))),
        }
    }
    let binary = binary.ok_or_else(|| header_err(2, "no format line"))?;
    let vertex = elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| header_err(lines.len(), "no vertex element"))?;
    let names: Vec<Option<&str>> = elements[vertex]
        .properties
        .iter()
        .map(|p| match p {
            Property::Scalar { name, .. } => Some(name.as_str()),
            Property::List { .. } => None,
        })
        .collect();
    let find = |candidates: &[&str]| {
        names
            .iter()
            .position(|n| n.is_some_and(|n| candidates.contains(&n)))
    };
    let need = |candidates: &[&str]| {
        find(candidates).ok_or_else(|| PlyError::MissingProperty {
            name: candidates[0].to_owned(),
        })
    };
    let columns = [
        need(&["x"])?,
        need(&["y"])?,
        need(&["z"])?,
        need(&["dx", "nx"])?,
        need(&["dy", "ny"])?,
        need(&["dz", "nz"])?,
    ];
    let confidence = find(&["confidence"]);
    let colour = match (find(&["red"]), find(&["green"]), find(&["blue"])) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };
    let colour_is_byte = colour.is_some_and(|[r, _, _]| {
        matches!(
            &elements[vertex].properties[r],
            Property::Scalar {
                kind: Scalar::U8,
                ..
            }
        )
    });

    let mut body = Body {
        bytes,
        pos,
        binary,
        tokens: Vec::new(),
    };
    let mut ecvds = Vec::with_capacity(elements[vertex].count);
    for (ei, element) in elements.iter().enumerate() {
        for index in 0..element.count {
            let body_err = |message: String| PlyError::Body {
                element: element.name.clone(),
                index,
                message,
            };
            let values = body.element(element).map_err(body_err)?;
            if ei != vertex {
                continue;
            }
            let v = |c: usize| values[c];
            let mut e = Ecvd::new(
                Point3::new(v(columns[0]), v(columns[1]), v(columns[2])),
                Vector3::new(v(columns[3]), v(columns[4]), v(columns[5])),
            )
            .map_err(|e| body_err(e.to_string()))?;
            if let Some(c) = confidence {
                e = e
                    .with_confidence(v(c))
                    .map_err(|e| body_err(e.to_string()))?;
            }
            if let Some(rgb) = colour {
                let scale = if colour_is_byte { 255.0 } else { 1.0 };
                e = e.with_colour(rgb.map(|c| (v(c) / scale) as f32));
            }
            ecvds.push(e);
        }
        if ei == vertex {
            // Elements after the vertices do not matter to us.
            break;
        }
    }
    Ok(EcvdCloud::new(ecvds))
}

/// A cursor over the PLY body.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    binary: bool,
    tokens: Vec<String>,
}

impl Body<'_> {
    /// The scalar property values of the next element (lists are skipped and yield NaN).
    fn element(&mut self, element: &Element) -> Result<Vec<f64>, String> {
        let mut values = Vec::with_capacity(element.properties.len());
        if self.binary {
            for p in &element.properties {
                match p {
                    Property::Scalar { kind, .. } => values.push(self.binary_value(*kind)?),
                    Property::List { count, item } => {
                        let n = self.binary_value(*count)? as usize;
                        self.take(n * item.size())?;
                        values.push(f64::NAN);
                    }
                }
            }
        } else {
            // One element per line in ascii.
            let rest = &self.bytes[self.pos..];
            let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            let line = std::str::from_utf8(&rest[..end]).map_err(|_| "not ASCII".to_owned())?;
            self.pos += (end + 1).min(rest.len());
            self.tokens = line.split_whitespace().map(str::to_owned).collect();
            let mut tokens = std::mem::take(&mut self.tokens).into_iter();
            let mut next = || -> Result<f64, String> {
                let t = tokens.next().ok_or("the line has too few values")?;
                t.parse::<f64>()
                    .map_err(|_| format!("{t:?} is not a number"))
            };
            for p in &element.properties {
                match p {
                    Property::Scalar { .. } => values.push(next()?),
                    Property::List { .. } => {
                        let n = next()? as usize;
                        for _ in 0..n {
                            next()?;
                        }
                        values.push(f64::NAN);
                    }
                }
            }
        }
        Ok(values)
    }

    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        if self.pos + n > self.bytes.len() {
            return Err("the file ends early".into());
        }
        let slice = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(slice)
    }

    fn binary_value(&mut self, kind: Scalar) -> Result<f64, String> {
        let b = self.take(kind.size())?;
        Ok(kind.read_le(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> EcvdCloud {
        EcvdCloud::new(vec![
            Ecvd::new(Point3::new(0.1, -0.2, 0.3), Vector3::new(1.0, 2.0, 3.0)).unwrap(),
            Ecvd::new(Point3::new(1e-7, 5.0, -3.25), Vector3::z())
                .unwrap()
                .with_confidence(0.5)
                .unwrap()
                .with_colour([1.0, 0.0, 0.2]),
        ])
    }

    #[test]
    fn ply_round_trips_in_both_formats() {
        let original = cloud();
        for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            let bytes = write_ply(&original, format, "frame world");
            let back = read_ply(&bytes).unwrap();
            assert_eq!(back.len(), original.len());
            for (a, b) in original.ecvds().iter().zip(back.ecvds()) {
                assert_eq!(a.position(), b.position(), "{format:?}");
                assert!((a.direction().into_inner() - b.direction().into_inner()).norm() < 1e-15);
                assert!((a.confidence() - b.confidence()).abs() < 1e-7);
                match (a.colour(), b.colour()) {
                    (Some(x), Some(y)) => {
                        assert!((0..3).all(|i| (x[i] - y[i]).abs() < 1.0 / 255.0))
                    }
                    (None, Some(y)) => assert_eq!(y, [0.0; 3]),
                    other => panic!("colour lost: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn reads_foreign_files_with_normals_floats_and_extra_elements() {
        let mut bytes = b"ply\nformat binary_little_endian 1.0\ncomment from elsewhere\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        for v in [0.5f32, 0.25, -1.0, 0.0, 0.0, 2.0] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.extend_from_slice(&[3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        let c = read_ply(&bytes).unwrap();
        assert_eq!(c.len(), 1);
        assert_eq!(c.ecvds()[0].position(), Point3::new(0.5, 0.25, -1.0));
        assert_eq!(c.ecvds()[0].direction().into_inner(), Vector3::z());

        let ascii = "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nproperty double dx\nproperty double dy\nproperty double dz\nend_header\n0 0 0 1 0 0\n1 1 1 0 1 0\n";
        assert_eq!(read_ply(ascii.as_bytes()).unwrap().len(), 2);
    }

    #[test]
    fn broken_files_are_rejected_with_the_reason() {
        assert!(matches!(read_ply(b"obj\n"), Err(PlyError::Header { .. })));
        let no_dir = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n";
        assert_eq!(
            read_ply(no_dir.as_bytes()),
            Err(PlyError::MissingProperty { name: "dx".into() })
        );
        let short = String::from_utf8(write_ply(&cloud(), PlyFormat::Ascii, "")).unwrap();
        let cut = &short[..short.len() - 10];
        assert!(matches!(
            read_ply(cut.as_bytes()),
            Err(PlyError::Body { index: 1, .. })
        ));
        let binary = write_ply(&cloud(), PlyFormat::BinaryLittleEndian, "");
        assert!(matches!(
            read_ply(&binary[..binary.len() - 3]),
            Err(PlyError::Body { .. })
        ));
        let zero_dir = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float dx\nproperty float dy\nproperty float dz\nend_header\n0 0 0 0 0 0\n";
        assert!(matches!(
            read_ply(zero_dir.as_bytes()),
            Err(PlyError::Body { index: 0, .. })
        ));
        assert!(matches!(
            read_ply(b"ply\nformat binary_big_endian 1.0\nend_header\n"),
            Err(PlyError::Header { line: 2, .. })
        ));
    }
}
