//! Feature and contour edges of a triangle mesh, from face adjacency and normals.

use std::collections::{HashMap, HashSet};

use nalgebra::{Point3, Vector3};

use super::edge_point::{EdgeKind, EdgePoint, sample_segment};
use super::shape_edges::{View, eyes};
use crate::scene::{EcvdSettings, TriMesh};

/// Appends the edges of `mesh` (part frame): every boundary edge and every edge whose two face
/// normals differ by more than the dihedral threshold, plus the smooth edges between a face
/// turned towards an eye and one turned away (the silhouette).
pub fn mesh_edges(
    mesh: &TriMesh,
    view: View<'_>,
    settings: &EcvdSettings,
    out: &mut Vec<EdgePoint>,
) {
    // Weld vertices by position first: OBJ loaders split vertices by normal or texture
    // coordinate, which would make every edge look like a boundary.
    let mut welded: HashMap<[i64; 3], u32> = HashMap::new();
    let mut points: Vec<Point3<f64>> = Vec::new();
    let index: Vec<u32> = mesh
        .vertices()
        .iter()
        .map(|v| {
            let key = [v.x, v.y, v.z].map(|c| (c * 1e6).round() as i64);
            *welded.entry(key).or_insert_with(|| {
                points.push(*v);
                (points.len() - 1) as u32
            })
        })
        .collect();
    let mut normals = Vec::new();
    let mut edges: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| index[i as usize]);
        let n = (points[b as usize] - points[a as usize])
            .cross(&(points[c as usize] - points[a as usize]));
        let Some(n) = n.try_normalize(1e-15) else {
            continue;
        };
        let f = normals.len();
        normals.push(n);
        for (p, q) in [(a, b), (b, c), (c, a)] {
            edges.entry((p.min(q), p.max(q))).or_default().push(f);
        }
    }
    let cos_threshold = settings.dihedral_threshold.cos();
    let eye_points = eyes(view);
    let mut keys: Vec<_> = edges.keys().copied().collect();
    // Sort so that the output order, and with it every seeded noise draw, is reproducible.
    keys.sort_unstable();
    let mut seen = HashSet::new();
    for key in keys {
        let faces = &edges[&key];
        let (a, b) = (points[key.0 as usize], points[key.1 as usize]);
        let feature = faces.len() != 2 || normals[faces[0]].dot(&normals[faces[1]]) < cos_threshold;
        if feature {
            sample_segment(a, b, settings.spacing, EdgeKind::Feature, out);
            continue;
        }
        let (n1, n2): (Vector3<f64>, Vector3<f64>) = (normals[faces[0]], normals[faces[1]]);
        let mid = Point3::from((a.coords + b.coords) / 2.0);
        let silhouette = eye_points.iter().any(|eye| {
            let to_eye = eye - mid;
            n1.dot(&to_eye) * n2.dot(&to_eye) < 0.0
        });
        if silhouette && seen.insert(key) {
            sample_segment(a, b, settings.spacing, EdgeKind::Contour, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed unit-ish cube as 12 triangles with vertices split per face, as OBJ files do.
    fn split_cube() -> TriMesh {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
                let base = vertices.len() as u32;
                for (sb, sc) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let mut p = Point3::origin();
                    p[axis] = sign * 0.05;
                    p[b] = sb * 0.05;
                    p[c] = sc * 0.05;
                    vertices.push(p);
                }
                let quad = if sign > 0.0 {
                    [0, 1, 2, 0, 2, 3]
                } else {
                    [0, 2, 1, 0, 3, 2]
                };
                triangles.push([base + quad[0], base + quad[1], base + quad[2]]);
                triangles.push([base + quad[3], base + quad[4], base + quad[5]]);
            }
        }
        TriMesh::new(vertices, triangles, "cube").unwrap()
    }

    #[test]
    fn a_cube_mesh_has_twelve_feature_edges_and_no_diagonals() {
        let mut out = Vec::new();
        let eye = [Point3::new(1.0, 0.3, 0.2)];
        mesh_edges(
            &split_cube(),
            View::AllAround(&eye),
            &EcvdSettings::default(),
            &mut out,
        );
        // 12 edges of 10 cm at 5 mm spacing; the flat face diagonals are neither.
        assert_eq!(out.len(), 12 * 20);
        assert!(out.iter().all(|p| p.kind == EdgeKind::Feature));
    }
}
