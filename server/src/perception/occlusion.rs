//! Occlusion by ray casting against the scene's solids, through parry3d.
//!
//! This is the one place where our f64 nalgebra geometry meets parry's f32 glam API
//! (DESIGN.md): shapes are converted once when the occluder set is built, rays on every query.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use parry3d::math::Vec3;
use parry3d::query::Ray;
use parry3d::shape::SharedShape;

use crate::scene::{Scene, SceneInstance, Shape};

fn vec3(v: &Vector3<f64>) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

/// One solid in the world, with a bounding sphere for cheap rejection.
struct Solid {
    owner: Option<usize>,
    shape: SharedShape,
    world_from_shape: Isometry3<f64>,
    /// Radius and half length of a cylinder (part frame = `world_from_part`), cast exactly.
    exact_cylinder: Option<(f64, f64, Isometry3<f64>)>,
    centre_in_world: Point3<f64>,
    radius: f64,
    supports_inside_test: bool,
}

/// Which object a solid belongs to: `Some(index)` into the scene's objects, `None` for the table.
pub type Owner = Option<usize>;

/// The solids of a scene instance (table and every object part), ready for ray casts.
pub struct Occluders {
    solids: Vec<Solid>,
}

/// parry cylinders and capsules run along y; ours along z.
fn y_from_z() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2)
}

fn solid(owner: Owner, shape: &Shape, world_from_part: Isometry3<f64>) -> Solid {
    let (parry_shape, part_from_shape, inside) = match shape {
        Shape::Box { half_extents } => (
            SharedShape::cuboid(
                half_extents.x as f32,
                half_extents.y as f32,
                half_extents.z as f32,
            ),
            Isometry3::identity(),
            true,
        ),
        Shape::Cylinder {
            radius,
            half_length,
        } => (
            SharedShape::cylinder(*half_length as f32, *radius as f32),
            Isometry3::from_parts(nalgebra::Translation3::identity(), y_from_z().inverse()),
            true,
        ),
        Shape::Capsule {
            radius,
            half_length,
        } => (
            SharedShape::capsule(
                Vec3::new(0.0, 0.0, -*half_length as f32),
                Vec3::new(0.0, 0.0, *half_length as f32),
                *radius as f32,
            ),
            Isometry3::identity(),
            true,
        ),
        Shape::Sphere { radius } => (
            SharedShape::ball(*radius as f32),
            Isometry3::identity(),
            true,
        ),
        Shape::Mesh(mesh) => {
            let vertices = mesh.vertices().iter().map(|v| vec3(&v.coords)).collect();
            let shape = SharedShape::trimesh(vertices, mesh.triangles().to_vec())
                .expect("validated meshes have triangles");
            (shape, Isometry3::identity(), false)
        }
    };
    let world_from_shape = world_from_part * part_from_shape;
    let exact_cylinder = match shape {
        Shape::Cylinder {
            radius,
            half_length,
        } => Some((*radius, *half_length, world_from_part)),
        _ => None,
    };
    Solid {
        owner,
        shape: parry_shape,
        world_from_shape,
        exact_cylinder,
        centre_in_world: Point3::from(world_from_part.translation.vector),
        radius: shape.bounding_radius() + 1e-3,
        supports_inside_test: inside,
    }
}

/// First time of impact ≥ 0 of the ray `origin + t·dir` with the solid z-axis cylinder of
/// `radius` and `half_length` (0 when the origin is inside).
///
/// parry3d 0.31 casts rays on cylinders by GJK on the support map, which misplaces hits of
/// grazing rays by millimetres (in a test, 8 of 63 rim points of a cylinder seen from above were
/// reported hidden), so cylinders get this exact intersection instead.
fn ray_cylinder(
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    radius: f64,
    half_length: f64,
) -> Option<f64> {
    let r2 = radius * radius;
    let radial = |t: f64| (origin.x + t * dir.x).powi(2) + (origin.y + t * dir.y).powi(2);
    if radial(0.0) <= r2 && origin.z.abs() <= half_length {
        return Some(0.0);
    }
    let mut best: Option<f64> = None;
    let mut consider = |t: f64| {
        if t >= 0.0 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    let a = dir.x * dir.x + dir.y * dir.y;
    if a > 1e-15 {
        let b = 2.0 * (origin.x * dir.x + origin.y * dir.y);
        let c = origin.x * origin.x + origin.y * origin.y - r2;
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / (2.0 * a);
            if (origin.z + t * dir.z).abs() <= half_length {
                consider(t);
            }
        }
    }
    if dir.z.abs() > 1e-15 {
        for z in [-half_length, half_length] {
            let t = (z - origin.z) / dir.z;
            if radial(t) <= r2 {
                consider(t);
            }
        }
    }
    best
}

impl Occluders {
    /// The table and all objects of `scene` placed as `instance` says.
    pub fn new(scene: &Scene, instance: &SceneInstance) -> Self {
        let mut solids = vec![solid(
            None,
            &Shape::Box {
                half_extents: scene.table().half_extents(),
            },
            scene.table().world_from_table(),
        )];
        for (i, (object, world_from_object)) in scene
            .objects()
            .iter()
            .zip(instance.world_from_objects())
            .enumerate()
        {
            for part in object.parts() {
                solids.push(solid(
                    Some(i),
                    &part.shape,
                    world_from_object * part.object_from_part,
                ));
            }
        }
        Self { solids }
    }

    /// The parts of one object alone, in its own frame (for the all-around model).
    pub fn of_object(object: &crate::scene::Object) -> Self {
        Self {
            solids: object
                .parts()
                .iter()
                .map(|p| solid(Some(0), &p.shape, p.object_from_part))
                .collect(),
        }
    }

    /// Whether `point` is seen from `eye`: no solid is hit more than `tolerance` metres before it.
    pub fn visible(&self, eye: &Point3<f64>, point: &Point3<f64>, tolerance: f64) -> bool {
        let to_point = point - eye;
        let distance = to_point.norm();
        if distance <= tolerance {
            return true;
        }
        let dir = to_point / distance;
        let max_toi = distance - tolerance;
        self.solids.iter().all(|s| {
            // Cheap rejection: skip solids whose bounding sphere the segment misses.
            let to_centre = s.centre_in_world - eye;
            let along = to_centre.dot(&dir).clamp(0.0, max_toi);
            if (to_centre - dir * along).norm() > s.radius {
                return true;
            }
            if let Some((radius, half_length, world_from_part)) = &s.exact_cylinder {
                let origin = world_from_part.inverse_transform_point(eye);
                let d = world_from_part.inverse_transform_vector(&dir);
                return ray_cylinder(&origin, &d, *radius, *half_length)
                    .is_none_or(|t| t > max_toi);
            }
            let local_origin = s.world_from_shape.inverse_transform_point(eye);
            let local_dir = s.world_from_shape.inverse_transform_vector(&dir);
            let ray = Ray::new(vec3(&local_origin.coords), vec3(&local_dir));
            s.shape.cast_local_ray(&ray, max_toi as f32, true).is_none()
        })
    }

    /// Whether `point` lies deeper than `depth` inside a solid other than the one at index
    /// `except` (meshes are never counted, as their orientation is not checked).
    pub fn buried(&self, point: &Point3<f64>, depth: f64, except: Option<usize>) -> bool {
        self.solids.iter().enumerate().any(|(i, s)| {
            if !s.supports_inside_test
                || except == Some(i)
                || (point - s.centre_in_world).norm() > s.radius
            {
                return false;
            }
            let local = s.world_from_shape.inverse_transform_point(point);
            let proj = s.shape.project_local_point(vec3(&local.coords), false);
            let gap = (proj.point - vec3(&local.coords)).length();
            proj.is_inside && f64::from(gap) > depth
        })
    }

    /// Owner of each solid, for tests and diagnostics.
    pub fn owners(&self) -> Vec<Owner> {
        self.solids.iter().map(|s| s.owner).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinders_run_along_part_z_after_the_parry_conversion() {
        let cylinder = Shape::Cylinder {
            radius: 0.05,
            half_length: 0.1,
        };
        let occluders = Occluders {
            solids: vec![solid(None, &cylinder, Isometry3::identity())],
        };
        let eye = Point3::new(1.0, 0.0, 0.09);
        // Behind the cylinder at z = 0.09 (inside its length): hidden.
        assert!(!occluders.visible(&eye, &Point3::new(-1.0, 0.0, 0.09), 0.002));
        // Above its top face (z = 0.12): visible.
        let high = Point3::new(1.0, 0.0, 0.12);
        assert!(occluders.visible(&high, &Point3::new(-1.0, 0.0, 0.12), 0.002));
        // A point on the near surface itself is visible.
        assert!(occluders.visible(&eye, &Point3::new(0.05, 0.0, 0.09), 0.002));
        assert!(occluders.buried(&Point3::new(0.0, 0.0, 0.05), 0.01, None));
        assert!(!occluders.buried(&Point3::new(0.0, 0.0, 0.099), 0.01, None));
    }
}
