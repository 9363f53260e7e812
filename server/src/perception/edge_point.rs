//! A sampled point on a geometric edge, before visibility, noise and drop-outs are applied.

use nalgebra::{Point3, Vector3};

/// What made an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeKind {
    /// A crease between faces whose normals differ by more than the dihedral threshold.
    Feature,
    /// The silhouette of a curved surface as seen from a viewpoint.
    Contour,
}

/// One sample on an edge, in the frame of the shape that produced it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgePoint {
    /// Position, metres.
    pub position: Point3<f64>,
    /// Unit direction of the edge.
    pub direction: Vector3<f64>,
    /// Feature or contour edge.
    pub kind: EdgeKind,
}

/// Appends samples of the segment `a`–`b`, one per `spacing` (at least one), centred in their
/// intervals so that joined segments keep an even spacing.
pub fn sample_segment(
    a: Point3<f64>,
    b: Point3<f64>,
    spacing: f64,
    kind: EdgeKind,
    out: &mut Vec<EdgePoint>,
) {
    let along = b - a;
    let length = along.norm();
    if length < 1e-12 {
        return;
    }
    let n = ((length / spacing).round() as usize).max(1);
    let direction = along / length;
    out.extend((0..n).map(|i| EdgePoint {
        position: a + along * ((i as f64 + 0.5) / n as f64),
        direction,
        kind,
    }));
}

/// Appends samples of the circle of `radius` about `centre` in the plane spanned by the
/// orthonormal `u`, `v`, keeping only those for which `keep` holds.
#[allow(clippy::too_many_arguments)]
pub fn sample_circle(
    centre: Point3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    radius: f64,
    spacing: f64,
    kind: EdgeKind,
    keep: impl Fn(&Point3<f64>) -> bool,
    out: &mut Vec<EdgePoint>,
) {
    let n = ((std::f64::consts::TAU * radius / spacing).round() as usize).max(3);
    for i in 0..n {
        let a = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
        let (s, c) = a.sin_cos();
        let position = centre + (u * c + v * s) * radius;
        if keep(&position) {
            out.push(EdgePoint {
                position,
                direction: -u * s + v * c,
                kind,
            });
        }
    }
}

/// Two unit vectors completing `w` (unit) to an orthonormal basis.
pub fn orthonormal_pair(w: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if w.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = w.cross(&helper).normalize();
    (u, w.cross(&u))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_evenly_spaced_along_segments_and_circles() {
        let mut out = Vec::new();
        sample_segment(
            Point3::origin(),
            Point3::new(0.1, 0.0, 0.0),
            0.005,
            EdgeKind::Feature,
            &mut out,
        );
        assert_eq!(out.len(), 20);
        assert!((out[1].position.x - out[0].position.x - 0.005).abs() < 1e-12);
        out.clear();
        sample_circle(
            Point3::origin(),
            Vector3::x(),
            Vector3::y(),
            0.05,
            0.005,
            EdgeKind::Feature,
            |_| true,
            &mut out,
        );
        assert_eq!(out.len(), 63);
        for p in &out {
            assert!((p.position.coords.norm() - 0.05).abs() < 1e-12);
            assert!(p.direction.dot(&p.position.coords).abs() < 1e-12);
        }
    }
}
