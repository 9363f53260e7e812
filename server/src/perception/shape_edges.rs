//! The edges of one shape in its part frame: feature edges, and contours seen from a viewpoint.
//!
//! Primitives are handled analytically: box edges and cylinder rims are creases of 90°
//! (kept when the dihedral threshold is below that), cylinder and capsule sides and spheres have
//! contours where the line of sight grazes the surface. Meshes are handled in `mesh_edges`.

use nalgebra::{Point3, Vector3};

use super::edge_point::{EdgeKind, EdgePoint, orthonormal_pair, sample_circle, sample_segment};
use super::mesh_edges::mesh_edges;
use crate::scene::{EcvdSettings, Shape};

/// From where the contours of curved surfaces are taken.
#[derive(Debug, Clone, Copy)]
pub enum View<'a> {
    /// One camera at this point of the part frame.
    Eye(Point3<f64>),
    /// All around, for an object model: cylinder and capsule sides get generator lines at every
    /// `spacing` of their circumference; spheres, capsule ends and meshes the contours seen from
    /// each of these eye points (part frame).
    AllAround(&'a [Point3<f64>]),
}

/// Appends the edges of `shape` (in its part frame) as seen by `view`.
pub fn shape_edges(
    shape: &Shape,
    view: View<'_>,
    settings: &EcvdSettings,
    out: &mut Vec<EdgePoint>,
) {
    let spacing = settings.spacing;
    let creases = settings.dihedral_threshold < std::f64::consts::FRAC_PI_2;
    match shape {
        Shape::Box { half_extents: h } => {
            if !creases {
                return;
            }
            for axis in 0..3 {
                let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
                for (sb, sc) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                    let mut lo = Point3::origin();
                    lo[b] = sb * h[b];
                    lo[c] = sc * h[c];
                    let mut hi = lo;
                    lo[axis] = -h[axis];
                    hi[axis] = h[axis];
                    sample_segment(lo, hi, spacing, EdgeKind::Feature, out);
                }
            }
        }
        Shape::Cylinder {
            radius,
            half_length,
        } => {
            if creases {
                for z in [-half_length, *half_length] {
                    let centre = Point3::new(0.0, 0.0, z);
                    sample_circle(
                        centre,
                        Vector3::x(),
                        Vector3::y(),
                        *radius,
                        spacing,
                        EdgeKind::Feature,
                        |_| true,
                        out,
                    );
                }
            }
            side_generators(*radius, *half_length, view, spacing, out);
        }
        Shape::Capsule {
            radius,
            half_length,
        } => {
            side_generators(*radius, *half_length, view, spacing, out);
            for (z, sign) in [(-half_length, -1.0), (*half_length, 1.0)] {
                let centre = Point3::new(0.0, 0.0, z);
                let on_cap = move |p: &Point3<f64>| sign * (p.z - z) >= 0.0;
                for eye in eyes(view) {
                    sphere_contour(centre, *radius, &eye, spacing, on_cap, out);
                }
            }
        }
        Shape::Sphere { radius } => {
            for eye in eyes(view) {
                sphere_contour(Point3::origin(), *radius, &eye, spacing, |_| true, out);
            }
        }
        Shape::Mesh(mesh) => mesh_edges(mesh, view, settings, out),
    }
}

/// The eye points of a view.
pub fn eyes(view: View<'_>) -> Vec<Point3<f64>> {
    match view {
        View::Eye(eye) => vec![eye],
        View::AllAround(points) => points.to_vec(),
    }
}

/// Generator lines of a z-axis cylinder side: the two silhouette lines seen from an eye, or
/// lines all around at `spacing` for a model.
fn side_generators(
    radius: f64,
    half_length: f64,
    view: View<'_>,
    spacing: f64,
    out: &mut Vec<EdgePoint>,
) {
    let mut line = |angle: f64| {
        let (s, c) = angle.sin_cos();
        let a = Point3::new(radius * c, radius * s, -half_length);
        let b = Point3::new(radius * c, radius * s, half_length);
        sample_segment(a, b, spacing, EdgeKind::Contour, out);
    };
    match view {
        View::Eye(eye) => {
            let d = eye.x.hypot(eye.y);
            if d > radius {
                let towards = eye.y.atan2(eye.x);
                let half_angle = (radius / d).acos();
                line(towards + half_angle);
                line(towards - half_angle);
            }
        }
        View::AllAround(_) => {
            let n = ((std::f64::consts::TAU * radius / spacing).round() as usize).max(3);
            for i in 0..n {
                line(std::f64::consts::TAU * i as f64 / n as f64);
            }
        }
    }
}

/// The silhouette circle of a sphere seen from `eye`, samples filtered by `keep`.
fn sphere_contour(
    centre: Point3<f64>,
    radius: f64,
    eye: &Point3<f64>,
    spacing: f64,
    keep: impl Fn(&Point3<f64>) -> bool,
    out: &mut Vec<EdgePoint>,
) {
    let to_eye = eye - centre;
    let d = to_eye.norm();
    if d <= radius {
        return;
    }
    let w = to_eye / d;
    let (u, v) = orthonormal_pair(&w);
    let circle_centre = centre + w * (radius * radius / d);
    let circle_radius = radius * (1.0 - (radius / d).powi(2)).sqrt();
    sample_circle(
        circle_centre,
        u,
        v,
        circle_radius,
        spacing,
        EdgeKind::Contour,
        keep,
        out,
    );
}
