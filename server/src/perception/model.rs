//! The ECVD model of an object, all around, in the object frame (what pose estimation matches).

use nalgebra::Point3;

use super::cloud::EcvdCloud;
use super::ecvd::Ecvd;
use super::occlusion::Occluders;
use super::shape_edges::{View, shape_edges};
use crate::scene::{EcvdSettings, Object};

/// `count` points spread evenly over a sphere of `radius` about `centre` (a Fibonacci lattice).
fn viewpoints(centre: Point3<f64>, radius: f64, count: usize) -> Vec<Point3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            centre + nalgebra::Vector3::new(r * a.cos(), r * a.sin(), z) * radius
        })
        .collect()
}

/// The noise-free descriptors of `object` seen from all around, in the object frame: every
/// feature edge, generator lines all around cylinder and capsule sides, and the contours of
/// spheres, capsule ends and meshes from `settings.model_views` viewpoints. Edges buried inside
/// another part of the object (where parts overlap) are left out, since no camera can see them.
pub fn object_model(object: &Object, settings: &EcvdSettings) -> EcvdCloud {
    let eyes_in_object = viewpoints(
        Point3::origin(),
        object.bounding_radius() + 1.0,
        settings.model_views,
    );
    let parts = Occluders::of_object(object);
    let mut ecvds = Vec::new();
    let mut points = Vec::new();
    for (index, part) in object.parts().iter().enumerate() {
        let eyes_in_part: Vec<Point3<f64>> = eyes_in_object
            .iter()
            .map(|e| part.object_from_part.inverse_transform_point(e))
            .collect();
        points.clear();
        shape_edges(
            &part.shape,
            View::AllAround(&eyes_in_part),
            settings,
            &mut points,
        );
        for p in &points {
            let position = part.object_from_part * p.position;
            if parts.buried(&position, settings.occlusion_tolerance, Some(index)) {
                continue;
            }
            if let Ok(e) = Ecvd::new(position, part.object_from_part * p.direction) {
                ecvds.push(e);
            }
        }
    }
    EcvdCloud::new(ecvds)
}

#[cfg(test)]
mod tests {
    use super::super::test_scenes;
    use super::*;

    #[test]
    fn the_model_covers_the_paddle_all_around_and_leaves_out_buried_edges() {
        let scene = test_scenes::shipped("paddle");
        let model = object_model(scene.target(), scene.ecvd());
        let parts = Occluders::of_object(scene.target());
        assert!(
            model
                .ecvds()
                .iter()
                .all(|e| !parts.buried(&e.position(), 0.002, None))
        );
        let on_rim = |e: &&Ecvd, z: f64| {
            let p = e.position();
            (p.z - z).abs() < 1e-9 && (p.x.hypot(p.y) - 0.075).abs() < 1e-9
        };
        // Both rims, all around except where the handle swallows them.
        for z in [-0.006, 0.006] {
            let rim: Vec<_> = model.ecvds().iter().filter(|e| on_rim(e, z)).collect();
            assert!(
                rim.len() > 85 && rim.len() < 94,
                "{} rim descriptors",
                rim.len()
            );
            assert!(
                !rim.iter()
                    .any(|e| e.position().x < -0.07 && e.position().y.abs() < 0.01)
            );
            assert!(rim.iter().any(|e| e.position().x > 0.07));
        }
        // Generator lines all around the blade's side, each along the blade normal.
        let side = model
            .ecvds()
            .iter()
            .filter(|e| {
                e.position().z.abs() < 0.006 - 1e-9
                    && (e.position().x.hypot(e.position().y) - 0.075).abs() < 1e-9
            })
            .count();
        assert!(side > 150, "{side} side descriptors");
    }
}
