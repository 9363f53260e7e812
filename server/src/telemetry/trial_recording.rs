//! One trial as a Rerun recording: the table, objects and robot links moving on a `trial_time`
//! timeline, the planned hand paths, the ECVDs, clutter contacts and finger angles as plots.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Vector3};
use rerun::{
    Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, LineStrips3D, Mesh3D, Points3D,
    Quaternion, RecordingStream, Scalars, TextDocument, Transform3D,
};

use crate::motion::Plan;
use crate::robot::{RobotModel, SceneObservation, TrialOutcome};
use crate::scene::{Scene, SceneInstance, Shape};

/// What a trial recording shows; everything but the scene and outcome is optional.
pub struct TrialRecording<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Where its objects started.
    pub instance: &'a SceneInstance,
    /// The robot, for its link geometry.
    pub model: Option<&'a RobotModel>,
    /// What the robot saw.
    pub observation: Option<&'a SceneObservation>,
    /// The executed plan.
    pub plan: Option<&'a Plan>,
    /// The approach without detractors or preshaping.
    pub unreactive_plan: Option<&'a Plan>,
    /// The result.
    pub outcome: &'a TrialOutcome,
}

/// Writes `recording` to an .rrd file at `path`.
pub fn write_trial(path: &Path, recording: &TrialRecording<'_>) -> anyhow::Result<()> {
    let rec = rerun::RecordingStreamBuilder::new("grasplab").save(path)?;
    log_trial(&rec, recording)?;
    rec.flush_blocking()?;
    Ok(())
}

pub(super) fn quaternion(pose: &Isometry3<f64>) -> Quaternion {
    let q = pose.rotation.quaternion();
    Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

pub(super) fn position(p: &Vector3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

pub(super) fn transform(pose: &Isometry3<f64>) -> Transform3D {
    Transform3D::from_translation_rotation(position(&pose.translation.vector), quaternion(pose))
}

/// Logs `shape` posed at `frame_from_part` under `entity` (static).
fn log_shape(
    rec: &RecordingStream,
    entity: &str,
    shape: &Shape,
    frame_from_part: &Isometry3<f64>,
    colour: Color,
) -> anyhow::Result<()> {
    let centre = position(&frame_from_part.translation.vector);
    let rotation = quaternion(frame_from_part);
    match shape {
        Shape::Box { half_extents } => rec.log_static(
            entity,
            &Boxes3D::from_centers_and_half_sizes([centre], [position(half_extents)])
                .with_quaternions([rotation])
                .with_colors([colour]),
        )?,
        Shape::Cylinder {
            radius,
            half_length,
        } => rec.log_static(
            entity,
            &Cylinders3D::from_lengths_and_radii([2.0 * *half_length as f32], [*radius as f32])
                .with_centers([centre])
                .with_quaternions([rotation])
                .with_colors([colour]),
        )?,
        Shape::Capsule {
            radius,
            half_length,
        } => {
            // A Rerun capsule runs from its translation along +z.
            let start = frame_from_part * Point3::new(0.0, 0.0, -half_length);
            rec.log_static(
                entity,
                &Capsules3D::from_lengths_and_radii([2.0 * *half_length as f32], [*radius as f32])
                    .with_translations([position(&start.coords)])
                    .with_quaternions([rotation])
                    .with_colors([colour]),
            )?
        }
        Shape::Sphere { radius } => rec.log_static(
            entity,
            &Ellipsoids3D::from_centers_and_radii([centre], [*radius as f32]).with_colors([colour]),
        )?,
        Shape::Mesh(mesh) => {
            let vertices: Vec<[f32; 3]> = mesh
                .vertices()
                .iter()
                .map(|v| position(&(frame_from_part * v).coords))
                .collect();
            rec.log_static(
                entity,
                &Mesh3D::new(vertices)
                    .with_triangle_indices(mesh.triangles().iter().copied())
                    .with_albedo_factor(colour.0),
            )?
        }
    }
    Ok(())
}

/// Logs the collision geometry of every URDF link under `world/robot/<link>` (static).
pub(super) fn log_robot(rec: &RecordingStream, model: &RobotModel) -> anyhow::Result<()> {
    let colour = Color::from_rgb(190, 190, 200);
    for link in &model.urdf().links {
        for (i, collision) in link.collision.iter().enumerate() {
            let o = &collision.origin;
            let link_from_shape = crate::scene::isometry_from_rpy(o.xyz.0, o.rpy.0);
            let shape = match &collision.geometry {
                urdf_rs::Geometry::Box { size } => Shape::Box {
                    half_extents: Vector3::new(size[0], size[1], size[2]) / 2.0,
                },
                urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                    radius: *radius,
                    half_length: length / 2.0,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                    radius: *radius,
                    half_length: length / 2.0,
                },
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                urdf_rs::Geometry::Mesh { .. } => continue,
            };
            let entity = format!("world/robot/{}/shape{i}", link.name);
            log_shape(rec, &entity, &shape, &link_from_shape, colour)?;
        }
    }
    Ok(())
}

pub(super) fn path_strip(plan: &Plan) -> Vec<[f32; 3]> {
    plan.world_from_hand
        .iter()
        .map(|p| position(&p.translation.vector))
        .collect()
}

/// Logs the world's axes, the table and every object's parts (static; the objects' poses are
/// the caller's): target orange, clutter blue-grey.
pub(super) fn log_scene(rec: &RecordingStream, scene: &Scene) -> anyhow::Result<()> {
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let table = scene.table();
    log_shape(
        rec,
        "world/table",
        &Shape::Box {
            half_extents: table.half_extents(),
        },
        &table.world_from_table(),
        Color::from_rgb(150, 110, 70),
    )?;
    for (index, object) in scene.objects().iter().enumerate() {
        let colour = if index == scene.target_index() {
            Color::from_rgb(230, 160, 40)
        } else {
            Color::from_rgb(120, 140, 170)
        };
        for (p, part) in object.parts().iter().enumerate() {
            let entity = format!("world/objects/{}/part{p}", object.name());
            log_shape(rec, &entity, &part.shape, &part.object_from_part, colour)?;
        }
    }
    Ok(())
}

/// Logs everything in `recording` to `rec`.
pub fn log_trial(rec: &RecordingStream, recording: &TrialRecording<'_>) -> anyhow::Result<()> {
    let scene = recording.scene;
    let outcome = recording.outcome;
    log_scene(rec, scene)?;
    for (index, object) in scene.objects().iter().enumerate() {
        let entity = format!("world/objects/{}", object.name());
        rec.log_static(
            entity,
            &transform(&recording.instance.world_from_objects()[index]),
        )?;
    }
    if let Some(model) = recording.model {
        log_robot(rec, model)?;
    }

    if let Some(observation) = recording.observation {
        let strips: Vec<[[f32; 3]; 2]> = observation
            .ecvds_in_world
            .iter()
            .map(|e| {
                let p = e.position().coords;
                let d = e.direction().into_inner() * 0.004;
                [position(&(p - d)), position(&(p + d))]
            })
            .collect();
        rec.log_static(
            "world/ecvds",
            &LineStrips3D::new(strips)
                .with_radii([0.0008])
                .with_colors([Color::from_rgb(40, 200, 255)]),
        )?;
    }
    if let Some(plan) = recording.plan {
        rec.log_static(
            "world/plan/reactive",
            &LineStrips3D::new([path_strip(plan)])
                .with_radii([0.002])
                .with_colors([Color::from_rgb(60, 220, 90)]),
        )?;
    }
    if let Some(plan) = recording.unreactive_plan {
        rec.log_static(
            "world/plan/unreactive",
            &LineStrips3D::new([path_strip(plan)])
                .with_radii([0.0015])
                .with_colors([Color::from_rgb(230, 70, 60)]),
        )?;
    }
    if !outcome.clutter_contacts.is_empty() {
        let points: Vec<[f32; 3]> = outcome
            .clutter_contacts
            .iter()
            .map(|c| c.first_point_in_world.map(|v| v as f32))
            .collect();
        let labels: Vec<String> = outcome
            .clutter_contacts
            .iter()
            .map(|c| format!("{} ↔ {}", c.robot_link, c.object))
            .collect();
        rec.log_static(
            "world/contacts",
            &Points3D::new(points)
                .with_radii([0.006])
                .with_colors([Color::from_rgb(255, 40, 40)])
                .with_labels(labels),
        )?;
    }
    rec.log_static(
        "summary",
        &TextDocument::new(serde_json::to_string_pretty(&summary(outcome))?),
    )?;

    let object_names: Vec<&str> = scene.objects().iter().map(|o| o.name()).collect();
    for sample in &outcome.samples {
        rec.set_duration_secs("trial_time", sample.time);
        for (name, pose) in outcome.link_names.iter().zip(&sample.world_from_links) {
            rec.log(format!("world/robot/{name}"), &transform(pose))?;
        }
        for (name, pose) in object_names.iter().zip(&sample.world_from_objects) {
            rec.log(format!("world/objects/{name}"), &transform(pose))?;
        }
        rec.log(
            "world/hand",
            &Points3D::new([position(&sample.world_from_hand.translation.vector)])
                .with_radii([0.004]),
        )?;
        for (f, angle) in sample.fingers.iter().skip(1).enumerate() {
            rec.log(format!("fingers/f{}", f + 1), &Scalars::single(*angle))?;
        }
        rec.log(
            "object/height",
            &Scalars::single(sample.world_from_object.translation.vector.z),
        )?;
    }
    Ok(())
}

/// The outcome without its trajectories, for the recording's text panel.
fn summary(outcome: &TrialOutcome) -> serde_json::Value {
    let mut value = serde_json::to_value(outcome).unwrap_or_default();
    if let Some(map) = value.as_object_mut() {
        map.remove("samples");
        map.remove("link_names");
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::PlanParams;
    use crate::robot::{DummyRobot, Robot};
    use crate::scene::{SceneLibrary, SceneName};
    use crate::session::{load_scene_skill, plan_attempt};

    #[test]
    fn a_dummy_trial_is_written_as_an_rrd_file() {
        let scene = SceneLibrary::shipped()
            .load(&SceneName::new("paddle-clutter").unwrap())
            .unwrap()
            .scene;
        let skill = load_scene_skill(&scene).unwrap();
        let robot = DummyRobot::new(scene.clone(), &[], 0.03, 1);
        let observation = robot.observe().unwrap();
        let planned = plan_attempt(
            &scene,
            &skill,
            &observation,
            &robot.world_from_hand_rest(),
            &[-0.13, -0.025, 0.06, 0.0, 0.0, 0.0],
            &PlanParams::default(),
        )
        .unwrap();
        let outcome = robot.execute(&planned.attempt).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trial.rrd");
        write_trial(
            &path,
            &TrialRecording {
                scene: &scene,
                instance: &scene.instance(1),
                model: None,
                observation: Some(&observation),
                plan: Some(&planned.attempt.plan),
                unreactive_plan: planned.attempt.unreactive_plan.as_ref(),
                outcome: &outcome,
            },
        )
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.len() > 10_000, "{} bytes", bytes.len());
        // Rerun files start with the "RRF2" magic.
        assert_eq!(&bytes[..4], b"RRF2");
    }
}
