//! ECVD extraction from scene geometry, as a stereo edge system looking through one camera sees it.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::cloud::EcvdCloud;
use super::ecvd::Ecvd;
use super::edge_point::{EdgeKind, EdgePoint};
use super::noise::perturb;
use super::occlusion::{Occluders, Owner};
use super::shape_edges::{View, shape_edges};
use crate::scene::{Camera, Scene, SceneInstance, Shape};

/// A descriptor with the ground truth of where it came from (for tests and evaluation; a real
/// vision system knows neither).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledEcvd {
    /// The reported descriptor, in the world frame.
    pub ecvd: Ecvd,
    /// Index of the object it lies on in the scene's objects, `None` for the table.
    pub owner: Owner,
    /// Whether it is a crease or a contour.
    pub kind: EdgeKind,
}

/// Why extraction could not run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExtractError {
    /// The scene has no camera of that name.
    #[error("the scene has no camera named {name:?}")]
    UnknownCamera {
        /// The requested name.
        name: String,
    },
}

/// The true (noise-free) edge points visible from `camera`, in the world, with their owners.
pub fn visible_edges(
    scene: &Scene,
    instance: &SceneInstance,
    camera: &Camera,
    occluders: &Occluders,
) -> Vec<(EdgePoint, Owner)> {
    let settings = scene.ecvd();
    let eye_in_world = camera.position_in_world();
    let table = Shape::Box {
        half_extents: scene.table().half_extents(),
    };
    let mut solids: Vec<(Owner, &Shape, nalgebra::Isometry3<f64>)> =
        vec![(None, &table, scene.table().world_from_table())];
    for (i, (object, world_from_object)) in scene
        .objects()
        .iter()
        .zip(instance.world_from_objects())
        .enumerate()
    {
        for part in object.parts() {
            solids.push((
                Some(i),
                &part.shape,
                world_from_object * part.object_from_part,
            ));
        }
    }
    let mut visible = Vec::new();
    let mut points_in_part = Vec::new();
    for (owner, shape, world_from_part) in solids {
        points_in_part.clear();
        let eye_in_part = world_from_part.inverse_transform_point(&eye_in_world);
        shape_edges(shape, View::Eye(eye_in_part), settings, &mut points_in_part);
        for p in &points_in_part {
            let position = world_from_part * p.position;
            if camera.sees(&position)
                && occluders.visible(&eye_in_world, &position, settings.occlusion_tolerance)
            {
                let direction: Vector3<f64> = world_from_part * p.direction;
                visible.push((
                    EdgePoint {
                        position,
                        direction,
                        kind: p.kind,
                    },
                    owner,
                ));
            }
        }
    }
    visible
}

/// The descriptors one camera reports for a scene instance, with labels. `stream` separates the
/// noise of different cameras sharing one seed.
pub fn extract_labelled(
    scene: &Scene,
    instance: &SceneInstance,
    camera: &Camera,
    seed: u64,
    stream: u64,
) -> Vec<LabelledEcvd> {
    let occluders = Occluders::new(scene, instance);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    visible_edges(scene, instance, camera, &occluders)
        .into_iter()
        .filter_map(|(p, owner)| {
            perturb(p.position, p.direction, scene.ecvd(), &mut rng).map(|ecvd| LabelledEcvd {
                ecvd,
                owner,
                kind: p.kind,
            })
        })
        .collect()
}

/// The cloud, in the world frame, that camera `camera` reports of the scene instance drawn with
/// `seed`; the seed fixes both the placement (`scene.instance(seed)`) and the noise.
pub fn extract(scene: &Scene, camera: &str, seed: u64) -> Result<EcvdCloud, ExtractError> {
    let index = scene
        .cameras()
        .iter()
        .position(|c| c.name() == camera)
        .ok_or_else(|| ExtractError::UnknownCamera {
            name: camera.to_owned(),
        })?;
    let instance = scene.instance(seed);
    let labelled = extract_labelled(
        scene,
        &instance,
        &scene.cameras()[index],
        seed,
        index as u64,
    );
    Ok(EcvdCloud::new(
        labelled.into_iter().map(|l| l.ecvd).collect(),
    ))
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;

    use super::super::observation::Observation;
    use super::super::test_scenes;
    use super::*;

    /// Distance from `p` to the segment `a`–`b`.
    fn to_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
        let ab = b - a;
        let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
        (p - (a + ab * t)).norm()
    }

    /// The 12 edges of an axis-aligned box of half extents `h` centred at `c`.
    fn box_edges(c: Point3<f64>, h: Vector3<f64>) -> Vec<(Point3<f64>, Point3<f64>)> {
        let mut edges = Vec::new();
        for axis in 0..3 {
            let (b, d) = ((axis + 1) % 3, (axis + 2) % 3);
            for (sb, sd) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let mut lo = c;
                lo[b] += sb * h[b];
                lo[d] += sd * h[d];
                let mut hi = lo;
                lo[axis] -= h[axis];
                hi[axis] += h[axis];
                edges.push((lo, hi));
            }
        }
        edges
    }

    const FLOATING_BOX: &str = r#"
[[objects]]
name = "target"
mass = 1.0
friction = 0.5
parts = [{ shape = "box", size = [0.2, 0.1, 0.06] }]
[objects.placement]
position = [0.0, 0.0, 0.5]
"#;

    #[test]
    fn a_box_yields_descriptors_on_its_twelve_edges_and_nowhere_else() {
        // Two cameras on opposite corners see complementary sets of nine edges each.
        let cameras = r#"
[[cameras]]
name = "upper"
position = [0.6, 0.5, 0.9]
look_at = [0.0, 0.0, 0.5]
[[cameras]]
name = "lower"
position = [-0.6, -0.5, 0.1]
look_at = [0.0, 0.0, 0.5]
"#;
        let scene = test_scenes::scene(FLOATING_BOX, cameras, "");
        let instance = scene.nominal_instance();
        let edges = box_edges(Point3::new(0.0, 0.0, 0.5), Vector3::new(0.1, 0.05, 0.03));
        let one_view = extract_labelled(&scene, &instance, &scene.cameras()[0], 0, 0);
        let both = Observation::all_cameras(&scene, &instance, 0);
        let mut hit_one = [0usize; 12];
        let mut hit_both = [0usize; 12];
        for (labelled, hits) in [
            (one_view.as_slice(), &mut hit_one),
            (both.labelled(), &mut hit_both),
        ] {
            for l in labelled.iter().filter(|l| l.owner == Some(0)) {
                let p = l.ecvd.position();
                let (k, d) = edges
                    .iter()
                    .enumerate()
                    .map(|(k, (a, b))| (k, to_segment(&p, a, b)))
                    .min_by(|x, y| x.1.total_cmp(&y.1))
                    .unwrap();
                assert!(d < 1e-9, "descriptor {p} is {d} m off every edge");
                // The direction runs along that edge.
                let along = (edges[k].1 - edges[k].0).normalize();
                assert!(l.ecvd.direction().dot(&along).abs() > 1.0 - 1e-9);
                hits[k] += 1;
            }
        }
        assert_eq!(hit_one.iter().filter(|&&n| n > 0).count(), 9, "{hit_one:?}");
        assert!(hit_both.iter().all(|&n| n > 0), "{hit_both:?}");
        // Each fully visible 20 cm edge carries 40 descriptors at 5 mm spacing.
        assert!(hit_one.contains(&40));
    }

    #[test]
    fn a_cylinder_yields_its_rims_and_the_two_contours_seen_from_the_camera() {
        let cylinder = r#"
[[objects]]
name = "target"
mass = 1.0
friction = 0.5
parts = [{ shape = "cylinder", radius = 0.05, length = 0.2 }]
[objects.placement]
position = [0.0, 0.0, 0.5]
"#;
        let cameras = r#"
[[cameras]]
name = "front"
position = [0.0, -0.8, 0.8]
look_at = [0.0, 0.0, 0.5]
"#;
        let scene = test_scenes::scene(cylinder, cameras, "");
        let instance = scene.nominal_instance();
        let eye = scene.cameras()[0].position_in_world();
        let cloud = extract_labelled(&scene, &instance, &scene.cameras()[0], 0, 0);
        let contours: Vec<_> = cloud
            .iter()
            .filter(|l| l.kind == EdgeKind::Contour)
            .collect();
        assert_eq!(contours.len(), 2 * 40, "two full generator lines of 20 cm");
        for l in &contours {
            let p = l.ecvd.position();
            let radial = Vector3::new(p.x, p.y, 0.0);
            assert!((radial.norm() - 0.05).abs() < 1e-9);
            // The line of sight grazes the surface: it is perpendicular to the surface normal.
            assert!((p - eye).normalize().dot(&radial.normalize()).abs() < 1e-9);
            assert!(l.ecvd.direction().z.abs() > 1.0 - 1e-9);
        }
        // One contour on each side of the camera.
        assert!(contours.iter().any(|l| l.ecvd.position().x > 0.04));
        assert!(contours.iter().any(|l| l.ecvd.position().x < -0.04));
        // The top rim is seen whole (the camera looks down on it), the bottom rim only in front.
        let top = cloud
            .iter()
            .filter(|l| l.kind == EdgeKind::Feature && l.ecvd.position().z > 0.55)
            .count();
        let bottom: Vec<_> = cloud
            .iter()
            .filter(|l| l.kind == EdgeKind::Feature && l.ecvd.position().z < 0.45)
            .collect();
        assert_eq!(top, 63);
        assert!(!bottom.is_empty() && bottom.len() < 40);
        assert!(bottom.iter().all(|l| l.ecvd.position().y < 0.0));
    }

    #[test]
    fn an_occluded_edge_is_absent() {
        // A wall between the camera and the lower half of the box hides the box's front bottom
        // edge; the front top edge stays visible.
        let objects = format!(
            "{FLOATING_BOX}{}",
            r#"
[[objects]]
name = "wall"
mass = 1.0
friction = 0.5
parts = [{ shape = "box", size = [0.5, 0.01, 0.1] }]
[objects.placement]
position = [0.0, -0.2, 0.435]
"#
        );
        let cameras = r#"
[[cameras]]
name = "front"
position = [0.0, -1.0, 0.5]
look_at = [0.0, 0.0, 0.5]
"#;
        let edges = box_edges(Point3::new(0.0, 0.0, 0.5), Vector3::new(0.1, 0.05, 0.03));
        // Edges along x (axis 0, then y and z signs): [0] front bottom, [1] front top, [2] back bottom.
        let (bottom_front, top_front, back_bottom) = (edges[0], edges[1], edges[2]);
        assert!(bottom_front.0.y < 0.0 && bottom_front.0.z < 0.5);
        assert!(top_front.0.y < 0.0 && top_front.0.z > 0.5);
        let count_on = |scene: &Scene, edge: &(Point3<f64>, Point3<f64>)| {
            extract_labelled(scene, &scene.nominal_instance(), &scene.cameras()[0], 0, 0)
                .iter()
                .filter(|l| {
                    l.owner == Some(0) && to_segment(&l.ecvd.position(), &edge.0, &edge.1) < 1e-9
                })
                .count()
        };
        let open = test_scenes::scene(FLOATING_BOX, cameras, "");
        assert_eq!(count_on(&open, &bottom_front), 40);
        let walled = test_scenes::scene(&objects, cameras, "");
        assert_eq!(count_on(&walled, &bottom_front), 0);
        assert_eq!(count_on(&walled, &top_front), 40);
        // The box's back edges are hidden by the box itself.
        assert!(back_bottom.0.y > 0.0 && back_bottom.0.z < 0.5);
        assert_eq!(count_on(&open, &back_bottom), 0);
    }

    #[test]
    fn extraction_is_deterministic_for_a_seed() {
        let scene = test_scenes::shipped("paddle-clutter");
        let a = extract(&scene, "front", 7).unwrap();
        let b = extract(&scene, "front", 7).unwrap();
        let c = extract(&scene, "front", 8).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.len() > 500, "only {} descriptors", a.len());
        assert!(matches!(
            extract(&scene, "back", 7),
            Err(ExtractError::UnknownCamera { .. })
        ));
    }
}
