//! Triangle meshes for object parts, loaded from OBJ (tobj) or STL (stl_io) files.

use std::path::Path;

use nalgebra::Point3;

/// Why a mesh file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file's extension is neither `.obj` nor `.stl`.
    #[error("mesh file {path:?} must end in .obj or .stl")]
    UnknownFormat {
        /// The offending path.
        path: String,
    },
    /// The file could not be read or parsed.
    #[error("cannot read mesh {path:?}: {reason}")]
    Read {
        /// The file that failed.
        path: String,
        /// What the loader reported.
        reason: String,
    },
    /// The file holds no triangles, or an index points past the vertices.
    #[error(
        "mesh {path:?} has {triangles} triangles and {vertices} vertices; it needs at least one valid triangle"
    )]
    Empty {
        /// The file.
        path: String,
        /// Triangles found.
        triangles: usize,
        /// Vertices found.
        vertices: usize,
    },
}

/// An indexed triangle mesh in its part frame, metres, with shared vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A mesh from vertices and triangles; fails when empty or when an index is out of range.
    pub fn new(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
        path: &str,
    ) -> Result<Self, MeshError> {
        let n = vertices.len();
        if triangles.is_empty() || triangles.iter().flatten().any(|&i| i as usize >= n) {
            return Err(MeshError::Empty {
                path: path.to_owned(),
                triangles: triangles.len(),
                vertices: n,
            });
        }
        Ok(Self {
            vertices,
            triangles,
        })
    }

    /// Loads an OBJ or STL file and multiplies its coordinates by `scale`.
    pub fn load(path: &Path, scale: f64) -> Result<Self, MeshError> {
        let shown = path.display().to_string();
        let read_err = |reason: String| MeshError::Read {
            path: shown.clone(),
            reason,
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let (vertices, triangles) = match ext.as_deref() {
            Some("obj") => {
                let options = tobj::LoadOptions {
                    single_index: true,
                    triangulate: true,
                    ..Default::default()
                };
                let (models, _) =
                    tobj::load_obj(path, &options).map_err(|e| read_err(e.to_string()))?;
                let mut vertices = Vec::new();
                let mut triangles = Vec::new();
                for model in models {
                    let base = vertices.len() as u32;
                    let m = model.mesh;
                    vertices.extend(m.positions.chunks_exact(3).map(|p| {
                        Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale
                    }));
                    triangles.extend(
                        m.indices
                            .chunks_exact(3)
                            .map(|t| [base + t[0], base + t[1], base + t[2]]),
                    );
                }
                (vertices, triangles)
            }
            Some("stl") => {
                let mut file = std::fs::File::open(path).map_err(|e| read_err(e.to_string()))?;
                let mesh = stl_io::read_stl(&mut file).map_err(|e| read_err(e.to_string()))?;
                let vertices = mesh
                    .vertices
                    .iter()
                    .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])) * scale)
                    .collect();
                let triangles = mesh
                    .faces
                    .iter()
                    .map(|f| f.vertices.map(|i| i as u32))
                    .collect();
                (vertices, triangles)
            }
            _ => return Err(MeshError::UnknownFormat { path: shown }),
        };
        Self::new(vertices, triangles, &shown)
    }

    /// Vertices in the part frame, metres.
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_obj_and_stl_and_rejects_other_files() {
        let dir = tempfile::tempdir().unwrap();
        let obj = dir.path().join("tri.obj");
        std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let m = TriMesh::load(&obj, 0.5).unwrap();
        assert_eq!(m.triangles().len(), 1);
        assert!((m.vertices()[1].x - 0.5).abs() < 1e-12);

        let stl = dir.path().join("tri.stl");
        let tri = stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
            vertices: [
                stl_io::Vertex::new([0.0, 0.0, 0.0]),
                stl_io::Vertex::new([1.0, 0.0, 0.0]),
                stl_io::Vertex::new([0.0, 1.0, 0.0]),
            ],
        };
        let mut f = std::fs::File::create(&stl).unwrap();
        stl_io::write_stl(&mut f, [tri].iter()).unwrap();
        drop(f);
        assert_eq!(TriMesh::load(&stl, 1.0).unwrap().triangles().len(), 1);

        let ply = dir.path().join("tri.ply");
        std::fs::write(&ply, "").unwrap();
        assert!(matches!(
            TriMesh::load(&ply, 1.0),
            Err(MeshError::UnknownFormat { .. })
        ));
        assert!(TriMesh::new(vec![], vec![[0, 1, 2]], "x").is_err());
    }
}
