//! A grasp skill: the DMPs of a reach, a hand turn and every finger, learned from one
//! demonstration and sharing one canonical system.

use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};

use super::basis::GaussianBasis;
use super::canonical::CanonicalSystem;
use super::demonstration::Demonstration;
use super::dmp::{Dmp, DmpParams};
use super::error::MotionError;
use super::orientation_dmp::OrientationDmp;
use super::task_frame::TaskFrame;

/// The learned controller of Sec. 3.1–3.2 for one demonstration.
///
/// The reaching DMPs are learned in the demonstration's own task frame (approach = the palm
/// normal of its last sample), so that they can be replayed in the task frame of any new grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSkill {
    params: DmpParams,
    basis: GaussianBasis,
    duration: f64,
    reach_in_task: [Dmp; 3],
    orientation: OrientationDmp,
    fingers: Vec<Dmp>,
    training_frame: TaskFrame,
    training_goal_in_world: Point3<f64>,
    training_world_from_hand: [UnitQuaternion<f64>; 2],
}

/// Hand z, the palm normal: the direction in which a hand in this orientation approaches.
pub fn approach_of(world_from_hand: &UnitQuaternion<f64>) -> Unit<Vector3<f64>> {
    Unit::new_normalize(world_from_hand * Vector3::z())
}

impl GraspSkill {
    /// Learns every DMP from `demo` by locally weighted regression (Sec. 3.1); τ is the
    /// demonstration's duration.
    pub fn learn(demo: &Demonstration, params: &DmpParams) -> Result<Self, MotionError> {
        validate(params)?;
        let basis = GaussianBasis::new(params.basis_count, params.alpha_x);
        let tau = demo.duration();
        let clock = CanonicalSystem::new(params.alpha_x, tau);
        let t0 = demo.times()[0];
        let phases: Vec<f64> = demo.times().iter().map(|t| clock.phase(t - t0)).collect();
        let n = demo.len();
        let start = demo.hand_in_world()[0];
        let goal = demo.hand_in_world()[n - 1];
        let frame = TaskFrame::new(start, goal, approach_of(&demo.world_from_hand()[n - 1]));
        let in_task: Vec<Vector3<f64>> = demo
            .hand_in_world()
            .iter()
            .map(|p| frame.point_in_task(p))
            .collect();
        let reach_axis = |axis: usize| {
            let q: Vec<f64> = in_task.iter().map(|p| p[axis]).collect();
            let (qd, qdd) = demo.derivatives(&q);
            Dmp::learn(&basis, params, tau, &phases, &q, &qd, &qdd)
        };
        let reach_in_task = [reach_axis(0), reach_axis(1), reach_axis(2)];

        let task_from_world = frame.world_from_task().inverse();
        let task_q: Vec<UnitQuaternion<f64>> = demo
            .world_from_hand()
            .iter()
            .map(|q| UnitQuaternion::from_rotation_matrix(&task_from_world) * q)
            .collect();
        let (omega, omega_dot) = demo.angular_derivatives();
        let omega_task: Vec<Vector3<f64>> = omega.iter().map(|w| task_from_world * w).collect();
        let omega_dot_task: Vec<Vector3<f64>> =
            omega_dot.iter().map(|w| task_from_world * w).collect();
        let orientation = OrientationDmp::learn(
            &basis,
            params,
            tau,
            &phases,
            &task_q,
            &omega_task,
            &omega_dot_task,
        );

        let fingers = (0..demo.finger_count())
            .map(|f| {
                let q: Vec<f64> = demo.finger_angles().iter().map(|s| s[f]).collect();
                let (qd, qdd) = demo.derivatives(&q);
                Dmp::learn(&basis, params, tau, &phases, &q, &qd, &qdd)
            })
            .collect();
        Ok(Self {
            params: *params,
            basis,
            duration: tau,
            reach_in_task,
            orientation,
            fingers,
            training_frame: frame,
            training_goal_in_world: goal,
            training_world_from_hand: [demo.world_from_hand()[0], demo.world_from_hand()[n - 1]],
        })
    }

    /// The gains the skill was learned with.
    pub fn params(&self) -> &DmpParams {
        &self.params
    }

    /// The basis functions shared by every DMP of the skill.
    pub fn basis(&self) -> &GaussianBasis {
        &self.basis
    }

    /// The demonstrated duration τ_T, seconds.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The reaching DMPs along x_p, y_p, z_p of the task frame.
    pub fn reach_in_task(&self) -> &[Dmp; 3] {
        &self.reach_in_task
    }

    /// The orientation DMP.
    pub fn orientation(&self) -> &OrientationDmp {
        &self.orientation
    }

    /// One DMP per demonstrated finger channel.
    pub fn fingers(&self) -> &[Dmp] {
        &self.fingers
    }

    /// The task frame of the demonstration.
    pub fn training_frame(&self) -> &TaskFrame {
        &self.training_frame
    }

    /// The demonstrated start and goal hand positions (world frame of the recording).
    pub fn training_positions(&self) -> [Point3<f64>; 2] {
        [
            self.training_frame.start_in_world(),
            self.training_goal_in_world,
        ]
    }

    /// The demonstrated start and goal orientations, world_from_hand.
    pub fn training_orientations(&self) -> [UnitQuaternion<f64>; 2] {
        self.training_world_from_hand
    }

    /// The demonstrated start and goal angles of each finger, radians.
    pub fn training_finger_angles(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.fingers.iter().map(|d| d.training_start()).collect(),
            self.fingers.iter().map(|d| d.training_goal()).collect(),
        )
    }
}

fn validate(params: &DmpParams) -> Result<(), MotionError> {
    let positive = [
        ("alpha_z", params.alpha_z),
        ("beta_z", params.beta_z),
        ("alpha_x", params.alpha_x),
    ];
    for (name, value) in positive {
        if !(value > 0.0 && value.is_finite()) {
            return Err(MotionError::BadParameter {
                name,
                value,
                valid: "(0, inf)",
            });
        }
    }
    if !(2..=500).contains(&params.basis_count) {
        return Err(MotionError::BadParameter {
            name: "basis_count",
            value: params.basis_count as f64,
            valid: "[2, 500]",
        });
    }
    Ok(())
}
