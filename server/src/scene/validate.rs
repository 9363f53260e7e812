//! Checks a parsed scene file field by field and builds the [`Scene`], naming every bad field.

use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{Point3, UnitQuaternion, Vector3};

use super::camera::Camera;
use super::demonstrations::parse_demonstrated_grasps;
use super::file::{PartFile, SceneFile};
use super::file_ref::FileRef;
use super::grasp_space::GraspSpace;
use super::mesh::TriMesh;
use super::name::SceneName;
use super::object::Object;
use super::placement::Placement;
use super::pose::isometry_from_rpy;
use super::shape::{Part, Shape};
use super::table::Table;
use super::validated_scene::{Scene, ValidatedScene};
use super::warning::{FieldIssue, SceneError};

/// Collects the problems of one document.
struct Checker {
    errors: Vec<FieldIssue>,
    warnings: Vec<FieldIssue>,
}

impl Checker {
    fn error(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.errors.push(FieldIssue::new(field, message));
    }
    fn positive(&mut self, field: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.error(field, format!("must be > 0, found {value}"));
        }
    }
    fn non_negative(&mut self, field: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.error(field, format!("must be >= 0, found {value}"));
        }
    }
    fn finite(&mut self, field: &str, values: &[f64]) {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            self.error(field, format!("must be finite, found {v}"));
        }
    }
    fn file_ref(&mut self, field: &str, reference: &str) -> FileRef {
        FileRef::new(reference).unwrap_or_else(|message| {
            self.error(field, message);
            FileRef::new("invalid").expect("a plain name is a valid reference")
        })
    }
    fn existing(&mut self, field: &str, reference: &FileRef, roots: &[PathBuf]) -> Option<PathBuf> {
        let found = reference.resolve(roots);
        if found.is_none() {
            self.warnings.push(FieldIssue::new(
                field,
                format!(
                    "{:?} was not found (yet); it is needed before the scene is run",
                    reference.as_str()
                ),
            ));
        }
        found
    }
}

/// Validates `file` and builds the scene; relative references resolve against `roots`.
pub(super) fn validate(file: SceneFile, roots: &[PathBuf]) -> Result<ValidatedScene, SceneError> {
    let mut c = Checker {
        errors: Vec::new(),
        warnings: Vec::new(),
    };

    for (i, s) in file.table.size.iter().enumerate() {
        c.positive(&format!("table.size[{i}]"), *s);
    }
    c.non_negative("table.friction", file.table.friction);
    let table = Table {
        size: file.table.size,
        friction: file.table.friction,
    };

    if file.objects.is_empty() {
        c.error("objects", "must list at least the target object");
    }
    let mut names = HashSet::new();
    let mut objects = Vec::new();
    for (i, o) in file.objects.iter().enumerate() {
        let at = format!("objects[{i}]");
        if o.name.trim().is_empty() {
            c.error(format!("{at}.name"), "must not be empty");
        } else if !names.insert(o.name.as_str()) {
            c.error(
                format!("{at}.name"),
                format!("{:?} is used by an earlier object", o.name),
            );
        }
        c.positive(&format!("{at}.mass"), o.mass);
        c.non_negative(&format!("{at}.friction"), o.friction);
        if o.parts.is_empty() {
            c.error(format!("{at}.parts"), "must have at least one part");
        }
        let parts = o
            .parts
            .iter()
            .enumerate()
            .filter_map(|(j, p)| part(&mut c, &format!("{at}.parts[{j}]"), p, roots))
            .collect();
        let pl = &o.placement;
        c.finite(&format!("{at}.placement.position"), &pl.position);
        c.finite(&format!("{at}.placement.rpy"), &pl.rpy);
        for (k, w) in pl.randomise.position.iter().enumerate() {
            c.non_negative(&format!("{at}.placement.randomise.position[{k}]"), *w);
        }
        for (k, w) in pl.randomise.rpy.iter().enumerate() {
            c.non_negative(&format!("{at}.placement.randomise.rpy[{k}]"), *w);
        }
        objects.push(Object {
            name: o.name.clone(),
            mass: o.mass,
            friction: o.friction,
            parts,
            placement: Placement {
                position: pl.position,
                rpy: pl.rpy,
                position_halfwidth: pl.randomise.position,
                rpy_halfwidth: pl.randomise.rpy,
            },
        });
    }
    let target = file.objects.iter().position(|o| o.name == file.target);
    if target.is_none() {
        c.error(
            "target",
            format!("{:?} names no object in objects", file.target),
        );
    }

    if file.cameras.is_empty() {
        c.error("cameras", "must list at least one camera");
    }
    let mut camera_names = HashSet::new();
    let mut cameras = Vec::new();
    for (i, k) in file.cameras.iter().enumerate() {
        let at = format!("cameras[{i}]");
        if let Err(e) = SceneName::new(&k.name) {
            c.error(
                format!("{at}.name"),
                e.to_string().replace("scene name", "camera name"),
            );
        } else if !camera_names.insert(k.name.as_str()) {
            c.error(
                format!("{at}.name"),
                format!("{:?} is used by an earlier camera", k.name),
            );
        }
        c.finite(&format!("{at}.position"), &k.position);
        c.finite(&format!("{at}.look_at"), &k.look_at);
        c.finite(&format!("{at}.up"), &k.up);
        if !(k.fov.is_finite() && k.fov > 0.0 && k.fov < std::f64::consts::PI) {
            c.error(
                format!("{at}.fov"),
                format!("must lie in (0, π) radians, found {}", k.fov),
            );
        }
        c.positive(&format!("{at}.aspect"), k.aspect);
        if !(k.range[0] > 0.0 && k.range[1] > k.range[0] && k.range[1].is_finite()) {
            c.error(
                format!("{at}.range"),
                format!("must satisfy 0 < near < far, found {:?}", k.range),
            );
        }
        match Camera::look_at(
            k.name.clone(),
            Point3::from(k.position),
            Point3::from(k.look_at),
            Vector3::from(k.up),
            k.fov,
            k.aspect,
            k.range,
        ) {
            Some(camera) => cameras.push(camera),
            None => c.error(
                format!("{at}.look_at"),
                "must differ from position, and up must not be parallel to the optical axis",
            ),
        }
    }

    let g = &file.grasp;
    c.finite("grasp.nominal_rpy", &g.nominal_rpy);
    c.finite("grasp.lo", &g.lo);
    c.finite("grasp.hi", &g.hi);
    for i in 0..6 {
        if g.lo[i] >= g.hi[i] {
            c.error(
                format!("grasp.hi[{i}]"),
                format!("must exceed grasp.lo[{i}] = {}, found {}", g.lo[i], g.hi[i]),
            );
        }
    }
    let grasp_space = GraspSpace {
        lo: g.lo,
        hi: g.hi,
        object_from_nominal_hand: UnitQuaternion::from_euler_angles(
            g.nominal_rpy[0],
            g.nominal_rpy[1],
            g.nominal_rpy[2],
        ),
    };
    let grasp_demonstrations = c.file_ref("grasp.demonstrations", &g.demonstrations);
    if let Some(path) = c.existing("grasp.demonstrations", &grasp_demonstrations, roots) {
        match std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|t| parse_demonstrated_grasps(&t).map_err(|e| e.to_string()))
        {
            Ok(grasps) => {
                if let Some(k) = grasps.iter().position(|d| !grasp_space.contains(&d.params)) {
                    c.warnings.push(FieldIssue::new(
                        "grasp.demonstrations",
                        format!("grasp {} lies outside grasp.lo..grasp.hi", k + 1),
                    ));
                }
            }
            Err(message) => c.error("grasp.demonstrations", message),
        }
    }

    let motion_demonstration = c.file_ref("motion.demonstration", &file.motion.demonstration);
    c.existing("motion.demonstration", &motion_demonstration, roots);
    let robot_urdf = c.file_ref("robot.urdf", &file.robot.urdf);
    if !robot_urdf.as_str().ends_with(".urdf") {
        c.error(
            "robot.urdf",
            format!("{:?} must end in .urdf", robot_urdf.as_str()),
        );
    }
    c.existing("robot.urdf", &robot_urdf, roots);
    c.finite("robot.base_position", &file.robot.base_position);

    let e = &file.ecvd;
    if !(e.spacing.is_finite() && e.spacing >= 0.0005) {
        c.error(
            "ecvd.spacing",
            format!("must be >= 0.0005 m, found {}", e.spacing),
        );
    }
    if !(e.dihedral_threshold > 0.0 && e.dihedral_threshold < std::f64::consts::PI) {
        c.error(
            "ecvd.dihedral_threshold",
            format!("must lie in (0, π) radians, found {}", e.dihedral_threshold),
        );
    }
    c.non_negative("ecvd.position_noise", e.position_noise);
    c.non_negative("ecvd.direction_noise", e.direction_noise);
    if !(0.0..1.0).contains(&e.dropout) {
        c.error(
            "ecvd.dropout",
            format!("must lie in [0, 1), found {}", e.dropout),
        );
    }
    c.non_negative("ecvd.occlusion_tolerance", e.occlusion_tolerance);
    if !(1..=500).contains(&e.model_views) {
        c.error(
            "ecvd.model_views",
            format!("must lie in 1..=500, found {}", e.model_views),
        );
    }

    match target {
        Some(target) if c.errors.is_empty() => Ok(ValidatedScene {
            scene: Scene {
                file,
                table,
                objects,
                target,
                cameras,
                grasp_space,
                grasp_demonstrations,
                motion_demonstration,
                robot_urdf,
                roots: roots.to_vec(),
            },
            warnings: c.warnings,
        }),
        _ => Err(SceneError::Invalid { issues: c.errors }),
    }
}

/// Checks one part and builds it; `None` after recording an error.
fn part(c: &mut Checker, at: &str, p: &PartFile, roots: &[PathBuf]) -> Option<Part> {
    let errors_before = c.errors.len();
    let (position, rpy, shape) = match p {
        PartFile::Box {
            size,
            position,
            rpy,
        } => {
            for (k, s) in size.iter().enumerate() {
                c.positive(&format!("{at}.size[{k}]"), *s);
            }
            let half_extents = Vector3::from(*size) / 2.0;
            (*position, *rpy, Some(Shape::Box { half_extents }))
        }
        PartFile::Cylinder {
            radius,
            length,
            position,
            rpy,
        } => {
            c.positive(&format!("{at}.radius"), *radius);
            c.positive(&format!("{at}.length"), *length);
            let shape = Shape::Cylinder {
                radius: *radius,
                half_length: length / 2.0,
            };
            (*position, *rpy, Some(shape))
        }
        PartFile::Capsule {
            radius,
            length,
            position,
            rpy,
        } => {
            c.positive(&format!("{at}.radius"), *radius);
            c.positive(&format!("{at}.length"), *length);
            let shape = Shape::Capsule {
                radius: *radius,
                half_length: length / 2.0,
            };
            (*position, *rpy, Some(shape))
        }
        PartFile::Sphere { radius, position } => {
            c.positive(&format!("{at}.radius"), *radius);
            (*position, [0.0; 3], Some(Shape::Sphere { radius: *radius }))
        }
        PartFile::Mesh {
            file,
            scale,
            position,
            rpy,
        } => {
            c.positive(&format!("{at}.scale"), *scale);
            let reference = c.file_ref(&format!("{at}.file"), file);
            let shape = match reference.resolve(roots) {
                // A mesh is geometry the scene cannot do without, so unlike the other references
                // a missing or broken mesh is an error.
                None => {
                    c.error(format!("{at}.file"), format!("{file:?} was not found"));
                    None
                }
                Some(path) => match TriMesh::load(&path, *scale) {
                    Ok(mesh) => Some(Shape::Mesh(Arc::new(mesh))),
                    Err(e) => {
                        c.error(format!("{at}.file"), e.to_string());
                        None
                    }
                },
            };
            (*position, *rpy, shape)
        }
    };
    c.finite(&format!("{at}.position"), &position);
    c.finite(&format!("{at}.rpy"), &rpy);
    if c.errors.len() > errors_before {
        return None;
    }
    Some(Part {
        object_from_part: isometry_from_rpy(position, rpy),
        shape: shape?,
    })
}
