//! The task frame of Sec. 3.2 (Figure 5), in which the reaching DMPs run.
//!
//! `x_p` is the direction in which the hand travels during its final approach (the palm normal
//! of the grasp pose, hand z). The paper writes `x_p = −a` with the arrow a drawn from the object
//! back towards the approaching hand; both name the same axis. `y_p` is the part of `g − s`
//! orthogonal to `x_p`, normalised, and `z_p = x_p × y_p`.

use nalgebra::{Matrix3, Point3, Rotation3, Unit, Vector3};

/// A right-handed frame with origin at the start of the reach; `world_from_task` maps task
/// coordinates to world ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskFrame {
    world_from_task: Rotation3<f64>,
    start_in_world: Point3<f64>,
}

impl TaskFrame {
    /// The task frame for a reach from `start_in_world` to `goal_in_world` whose final approach
    /// travels along `approach_in_world`. When `g − s` is parallel to the approach, `y_p` is
    /// taken orthogonal to the approach in the plane of the world axis least aligned with it.
    pub fn new(
        start_in_world: Point3<f64>,
        goal_in_world: Point3<f64>,
        approach_in_world: Unit<Vector3<f64>>,
    ) -> Self {
        let x_p = approach_in_world.into_inner();
        let d = goal_in_world - start_in_world;
        let mut lateral = d - x_p * d.dot(&x_p);
        if lateral.norm() < 1e-9 {
            let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
            let least = axes
                .iter()
                .min_by(|a, b| a.dot(&x_p).abs().total_cmp(&b.dot(&x_p).abs()))
                .copied()
                .unwrap_or_else(Vector3::z);
            lateral = least - x_p * least.dot(&x_p);
        }
        let y_p = lateral.normalize();
        let z_p = x_p.cross(&y_p);
        let world_from_task =
            Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x_p, y_p, z_p]));
        Self {
            world_from_task,
            start_in_world,
        }
    }

    /// The rotation R with columns `x_p, y_p, z_p`.
    pub fn world_from_task(&self) -> Rotation3<f64> {
        self.world_from_task
    }

    /// The start of the reach, the frame's origin, in world coordinates.
    pub fn start_in_world(&self) -> Point3<f64> {
        self.start_in_world
    }

    /// A world point in task coordinates.
    pub fn point_in_task(&self, point_in_world: &Point3<f64>) -> Vector3<f64> {
        self.world_from_task.inverse() * (point_in_world - self.start_in_world)
    }

    /// A task-coordinate point in the world.
    pub fn point_in_world(&self, point_in_task: &Vector3<f64>) -> Point3<f64> {
        self.start_in_world + self.world_from_task * point_in_task
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_follow_figure_5() {
        let s = Point3::new(0.0, 0.0, 0.0);
        let g = Point3::new(1.0, 1.0, 0.0);
        let frame = TaskFrame::new(s, g, Unit::new_normalize(Vector3::x()));
        let r = frame.world_from_task();
        assert!((r * Vector3::x() - Vector3::x()).norm() < 1e-12);
        assert!((r * Vector3::y() - Vector3::y()).norm() < 1e-12);
        let g_task = frame.point_in_task(&g);
        assert!((g_task - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((frame.point_in_world(&g_task) - g).norm() < 1e-12);
        // Degenerate: the goal straight ahead still gives a proper rotation.
        let f = TaskFrame::new(
            s,
            Point3::new(0.0, 0.0, 1.0),
            Unit::new_normalize(Vector3::z()),
        );
        assert!((f.world_from_task().matrix().determinant() - 1.0).abs() < 1e-12);
    }
}
