//! The grasp planner: one learned skill, a start pose, a grasp pose and the scene's ECVDs in; the
//! hand and finger trajectory out (Sec. 3: DMPs in the task frame, amplitude rule, detractor
//! fields, preshaping), integrated with one fixed step.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::amplitude::AmplitudeRule;
use super::basis::GaussianBasis;
use super::canonical::CanonicalSystem;
use super::detractor::{self, DetractorParams, Strength};
use super::detractor_edges::{DetractorEdges, EdgeGroup, FieldScratch, FingerGains};
use super::dmp::{Dmp, DmpState};
use super::error::MotionError;
use super::hand::HandKinematics;
use super::orientation_dmp::{OrientationDmp, OrientationState};
use super::preshape::{PreshapeParams, preshape_angles};
use super::skill::{GraspSkill, approach_of};
use super::task_frame::TaskFrame;
use crate::perception::Ecvd;

/// Where a grasp starts and where it must end.
#[derive(Debug, Clone, Copy)]
pub struct PlanRequest<'a> {
    /// The hand pose at the start, at rest.
    pub world_from_hand_start: Isometry3<f64>,
    /// The grasp pose from the learner; its palm normal (hand z) is the approach direction.
    pub world_from_hand_grasp: Isometry3<f64>,
    /// The scene's ECVDs in the world frame, the target's (and the table's) and the clutter's;
    /// may be empty. The hand keeps clear of all of them; the fingers open around the target's
    /// and the preshape reads its contact planes from them.
    pub ecvds_in_world: &'a [Ecvd],
    /// Per ECVD of `ecvds_in_world`: whether it is clutter ("ECVDs pertaining to the scene
    /// rather than the object", Sec. 3.3), as [`SceneRepresentation::clutter_flags`] flags them;
    /// ECVDs past its end are the target's, so `&[]` means no clutter. The fingertips also keep
    /// clear of clutter and the fingers close near it.
    ///
    /// [`SceneRepresentation::clutter_flags`]: crate::perception::SceneRepresentation::clutter_flags
    pub clutter: &'a [bool],
    /// Finger proximal angles at the start, rad (default: the demonstration's first sample).
    pub finger_start: Option<&'a [f64]>,
}

/// How a plan is generalised and integrated.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanParams {
    /// Amplitude rule of every DMP (default robust, η = `0.25`).
    pub amplitude: AmplitudeRule,
    /// Amplitude rule of the sideways reaching DMPs along y_p and z_p (default standard).
    ///
    /// y_p is built so that the sideways displacement is never negative, so the standard rule
    /// cannot mirror the motion; it scales the demonstrated sideways motion with the sideways
    /// distance, where the robust rule would add a sideways swing of about the demonstrated size
    /// to a grasp straight ahead. Set it to the robust rule to apply Sec. 3.2 to every axis.
    pub lateral_amplitude: AmplitudeRule,
    /// Duration τ of the motion, s (default: the demonstration's duration).
    pub duration: Option<f64>,
    /// Fixed integration step, s (default `0.01`).
    pub dt: f64,
    /// Length of the plan in units of τ; the tail lets every DMP settle on its goal (default `1.5`).
    pub horizon: f64,
    /// Spread angle of the hand, rad (default `0`).
    pub spread: f64,
    /// Detractor fields, or None to plan with the attractor only (default: on, default gains).
    pub detractors: Option<DetractorParams>,
    /// Contact-plane estimation of the preshape (defaults of [`PreshapeParams`]).
    pub preshape: PreshapeParams,
    /// Finger goals overriding the preshape, rad (default: none).
    pub finger_goals: Option<Vec<f64>>,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            amplitude: AmplitudeRule::default(),
            lateral_amplitude: AmplitudeRule::Standard,
            duration: None,
            dt: 0.01,
            horizon: 1.5,
            spread: 0.0,
            detractors: Some(DetractorParams::default()),
            preshape: PreshapeParams::default(),
            finger_goals: None,
        }
    }
}

impl PlanParams {
    /// Sets detractor parameters by name (`DetractorParams::set`), on the default detractors
    /// when the plan had none; for tuning the reactive controller from the CLI.
    pub fn override_detractors(&mut self, overrides: &[(String, f64)]) -> Result<(), String> {
        if overrides.is_empty() {
            return Ok(());
        }
        let mut detractors = self.detractors.unwrap_or_default();
        for (name, value) in overrides {
            detractors.set(name, *value)?;
        }
        self.detractors = Some(detractors);
        Ok(())
    }
}

/// A planned grasp: one sample per fixed step from `t = 0` to `horizon · τ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Time stamps, s.
    pub times: Vec<f64>,
    /// Hand poses, world_from_hand.
    pub world_from_hand: Vec<Isometry3<f64>>,
    /// Proximal angle of every finger, rad, per sample (within the hand's limits).
    pub finger_angles: Vec<Vec<f64>>,
    /// The preshape goal of every finger, rad.
    pub finger_goals: Vec<f64>,
    /// The spread angle, rad, constant over the plan.
    pub spread: f64,
    /// The task frame's rotation (columns x_p, y_p, z_p in the world).
    pub world_from_task: Rotation3<f64>,
    /// The duration τ used, s.
    pub duration: f64,
}

impl Plan {
    /// The hand positions in the world frame.
    pub fn hand_in_world(&self) -> Vec<Point3<f64>> {
        self.world_from_hand
            .iter()
            .map(|p| Point3::from(p.translation.vector))
            .collect()
    }
}

/// Plans a grasp with `skill` from the request's start to its grasp pose for `hand`.
pub fn plan(
    skill: &GraspSkill,
    request: &PlanRequest<'_>,
    params: &PlanParams,
    hand: &dyn HandKinematics,
) -> Result<Plan, MotionError> {
    let edges = DetractorEdges::new(request.ecvds_in_world, request.clutter);
    // On one of rayon's threads: the step's two sides of the sums are then a join within the
    // pool (the other thread steals one side), instead of a hand-off from outside it and back at
    // every step.
    rayon::scope(|_| plan_with(skill, request, params, hand, &edges))
}

/// The detractor sums a plan reads at each step: [`DetractorEdges`]' own, or in tests the
/// reference sums of [`detractor`] over the same edges.
///
/// Shared between threads: a step's fields at the palm and at the fingertips are summed side by
/// side, each side with its own scratch.
trait FieldSums: Sync {
    /// The plan's edges.
    fn edges(&self) -> &DetractorEdges;
    /// `Σ r_i c_hi / Σ r_i` over `group` at `q`, world frame.
    fn reaching(
        &self,
        scratch: &mut FieldScratch,
        group: EdgeGroup,
        q: &Point3<f64>,
        params: &DetractorParams,
    ) -> Vector3<f64>;
    /// `Σ r_i g_i c_fi / Σ r_i` over every edge at a fingertip, world frame, each edge's gain
    /// `g_i` by its group.
    fn finger(
        &self,
        scratch: &mut FieldScratch,
        gains: FingerGains,
        tip: &Point3<f64>,
        world_from_finger: &Matrix3<f64>,
        params: &DetractorParams,
    ) -> f64;
}

impl FieldSums for DetractorEdges {
    fn edges(&self) -> &DetractorEdges {
        self
    }
    fn reaching(
        &self,
        scratch: &mut FieldScratch,
        group: EdgeGroup,
        q: &Point3<f64>,
        params: &DetractorParams,
    ) -> Vector3<f64> {
        self.reaching_field(scratch, group, q, params)
    }
    fn finger(
        &self,
        scratch: &mut FieldScratch,
        gains: FingerGains,
        tip: &Point3<f64>,
        world_from_finger: &Matrix3<f64>,
        params: &DetractorParams,
    ) -> f64 {
        self.finger_field(scratch, gains, tip, world_from_finger, params)
    }
}

/// [`plan`] with the detractor sums of `fields`.
fn plan_with(
    skill: &GraspSkill,
    request: &PlanRequest<'_>,
    params: &PlanParams,
    hand: &dyn HandKinematics,
    fields: &impl FieldSums,
) -> Result<Plan, MotionError> {
    check(params)?;
    let dmp_params = *skill.params();
    let basis = skill.basis();
    let tau = params.duration.unwrap_or(skill.duration());
    let clock = CanonicalSystem::new(dmp_params.alpha_x, tau);
    let steps = (params.horizon * tau / params.dt).ceil() as usize;

    // Sec. 3.2: the reach runs in the frame of this grasp's start, goal and approach.
    let start = Point3::from(request.world_from_hand_start.translation.vector);
    let goal = Point3::from(request.world_from_hand_grasp.translation.vector);
    let frame = TaskFrame::new(
        start,
        goal,
        approach_of(&request.world_from_hand_grasp.rotation),
    );
    let world_from_task = frame.world_from_task();
    let task_from_world = world_from_task.inverse();
    let goal_in_task = frame.point_in_task(&goal);
    let reach = skill.reach_in_task();
    let amplitude: [f64; 3] = std::array::from_fn(|i| {
        let rule = if i == 0 {
            params.amplitude
        } else {
            params.lateral_amplitude
        };
        reach[i].amplitude(rule, 0.0, goal_in_task[i])
    });

    // Fingers: one DMP per finger of the hand, goals from the preshape (Sec. 3.1).
    let fingers = finger_dmps(skill, hand)?;
    let (finger_start, finger_goals) = finger_ends(
        skill,
        request,
        params,
        hand,
        fields.edges().ecvds(EdgeGroup::Target),
        fingers.len(),
    );
    let finger_amplitude: Vec<f64> = (0..fingers.len())
        .map(|f| fingers[f].amplitude(params.amplitude, finger_start[f], finger_goals[f]))
        .collect();
    let hand_from_finger: Vec<Isometry3<f64>> = (0..fingers.len())
        .map(|f| hand.hand_from_finger(f, params.spread))
        .collect();
    let (open, closed) = hand.proximal_limits();

    let mut reactive = params
        .detractors
        .filter(|_| !fields.edges().is_empty(EdgeGroup::Every))
        .map(|d| Reactive::new(d, basis, &clock, fields.edges(), &hand_from_finger));

    let goal_rotation = request.world_from_hand_grasp.rotation;
    let mut reach_state = [DmpState::default(); 3];
    let mut turn = OrientationState {
        world_from_hand: request.world_from_hand_start.rotation,
        omega_in_world: Vector3::zeros(),
    };
    let mut finger_state: Vec<DmpState> = finger_start
        .iter()
        .map(|&y| DmpState {
            y,
            ..DmpState::default()
        })
        .collect();

    let mut out = Plan {
        times: Vec::with_capacity(steps + 1),
        world_from_hand: Vec::with_capacity(steps + 1),
        finger_angles: Vec::with_capacity(steps + 1),
        finger_goals: finger_goals.clone(),
        spread: params.spread,
        world_from_task,
        duration: tau,
    };
    let factor = clock.step_factor(params.dt);
    let mut x = 1.0;
    let record = |out: &mut Plan, k: usize, pose: Isometry3<f64>, fingers: &[DmpState]| {
        out.times.push(k as f64 * params.dt);
        out.world_from_hand.push(pose);
        out.finger_angles
            .push(fingers.iter().map(|s| s.y.clamp(open, closed)).collect());
    };
    let pose_of = |reach_state: &[DmpState; 3], q: UnitQuaternion<f64>| {
        let p = frame.point_in_world(&Vector3::new(
            reach_state[0].y,
            reach_state[1].y,
            reach_state[2].y,
        ));
        Isometry3::from_parts(Translation3::from(p.coords), q)
    };
    let mut pose = pose_of(&reach_state, turn.world_from_hand);
    record(&mut out, 0, pose, &finger_state);
    let mut psi = vec![0.0; basis.len()];
    let mut finger_push = vec![0.0; fingers.len()];
    for k in 1..=steps {
        // One set of activations per step serves every DMP: they share the clock.
        basis.activations_into(x, &mut psi);
        // The detractor fields of Sec. 3.3 at this step's hand pose and fingers.
        let push_in_task = match &mut reactive {
            Some(r) => r
                .pushes(
                    fields,
                    hand,
                    &pose,
                    &finger_state,
                    &psi,
                    x,
                    &mut finger_push,
                )
                .map_or(Vector3::zeros(), |(push, v_r)| {
                    r.capped(task_from_world * push * v_r, tau)
                }),
            None => Vector3::zeros(),
        };
        // Reach (Eq. 3 plus the detractor, in the task frame).
        for i in 0..3 {
            reach_state[i] = reach[i].step_with(
                &dmp_params,
                &psi,
                reach_state[i],
                x,
                tau,
                goal_in_task[i],
                amplitude[i],
                push_in_task[i],
                params.dt,
            );
        }
        // Hand orientation: the forcing learned in the demonstration's task frame, replayed in
        // this one.
        let forcing = world_from_task * skill.orientation().forcing_in_task_from(&psi, x);
        turn = OrientationDmp::step(&dmp_params, turn, tau, &goal_rotation, &forcing, params.dt);
        for f in 0..fingers.len() {
            finger_state[f] = fingers[f].step_with(
                &dmp_params,
                &psi,
                finger_state[f],
                x,
                tau,
                finger_goals[f],
                finger_amplitude[f],
                finger_push[f],
                params.dt,
            );
        }
        x *= factor;
        pose = pose_of(&reach_state, turn.world_from_hand);
        record(&mut out, k, pose, &finger_state);
    }
    Ok(out)
}

/// The start and goal angles of every finger, rad: the request's start or the demonstration's,
/// the parameters' goals or the preshape's from the target's edges `targets_in_world`. A
/// demonstration or request with fewer angles than fingers lends its first to the rest.
fn finger_ends(
    skill: &GraspSkill,
    request: &PlanRequest<'_>,
    params: &PlanParams,
    hand: &dyn HandKinematics,
    targets_in_world: &[Ecvd],
    count: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (training_start, training_goal) = skill.training_finger_angles();
    let widen = |v: &[f64]| -> Vec<f64> {
        (0..count)
            .map(|f| v.get(f).or(v.first()).copied().unwrap_or(0.0))
            .collect()
    };
    let start = request
        .finger_start
        .map(widen)
        .unwrap_or_else(|| widen(&training_start));
    let goals = match &params.finger_goals {
        Some(g) => widen(g),
        None => preshape_angles(
            hand,
            params.spread,
            &request.world_from_hand_grasp,
            targets_in_world,
            &widen(&training_goal),
            &params.preshape,
        ),
    };
    (start, goals)
}

/// The reactive part of a plan (Sec. 3.3): gains, strengths, and the fingertips of the step.
struct Reactive<'a> {
    params: DetractorParams,
    /// The hand's field as it acts at the fingertips (σ_d = `tip_width`).
    at_tips: DetractorParams,
    reach_strength: Strength,
    finger_strength: Strength,
    hand_from_finger: &'a [Isometry3<f64>],
    has_target: bool,
    has_clutter: bool,
    /// Per finger: its tip and its frame's rotation, world frame.
    tips: Vec<(Point3<f64>, Matrix3<f64>)>,
    /// The fields of the step, and their values (a finger's in x).
    fields: Vec<Field>,
    values: Vec<Vector3<f64>>,
    /// Per thread that sums a step's fields.
    scratch: [FieldScratch; 2],
}

/// One of the detractor fields a step sums.
#[derive(Debug, Clone, Copy)]
enum Field {
    /// The hand's field over every edge, at the palm.
    Palm,
    /// The hand's field over the clutter, at a fingertip.
    TipClearance(usize),
    /// A finger's field over every edge, at its tip.
    Finger(usize),
}

impl<'a> Reactive<'a> {
    fn new(
        params: DetractorParams,
        basis: &GaussianBasis,
        clock: &CanonicalSystem,
        edges: &DetractorEdges,
        hand_from_finger: &'a [Isometry3<f64>],
    ) -> Self {
        Self {
            params,
            at_tips: DetractorParams {
                reach_width: params.tip_width,
                ..params
            },
            reach_strength: Strength::reaching(basis, clock),
            finger_strength: Strength::fingers(basis, clock),
            hand_from_finger,
            has_target: !edges.is_empty(EdgeGroup::Target),
            has_clutter: !edges.is_empty(EdgeGroup::Clutter),
            tips: Vec::with_capacity(hand_from_finger.len()),
            fields: Vec::new(),
            values: Vec::new(),
            scratch: Default::default(),
        }
    }

    /// `push` (a DMP's external term, acceleration · τ²) scaled down to the detractor's largest
    /// acceleration, direction kept.
    fn capped(&self, push: Vector3<f64>, tau: f64) -> Vector3<f64> {
        let limit = self.params.max_acceleration * tau * tau;
        let norm = push.norm();
        if norm > limit {
            push * (limit / norm)
        } else {
            push
        }
    }

    /// The pushes at hand pose `pose` with fingers `fingers` and phase `x` (activations `psi`):
    /// each finger's into `finger_push`, strength included (positive closes), and the hand's,
    /// world frame, without its strength v_r, with v_r; None while the hand's field is off.
    #[allow(clippy::too_many_arguments)]
    fn pushes(
        &mut self,
        fields: &impl FieldSums,
        hand: &dyn HandKinematics,
        pose: &Isometry3<f64>,
        fingers: &[DmpState],
        psi: &[f64],
        x: f64,
        finger_push: &mut [f64],
    ) -> Option<(Vector3<f64>, f64)> {
        let v_r = self.reach_strength.at_from(psi, x);
        let v_f = self.finger_strength.at_from(psi, x);
        let reaching = v_r > detractor::MIN_STRENGTH;
        let near_clutter = reaching && self.has_clutter;
        // The fingers' field, one blend over every edge (Sec. 3.3): the target's edges open the
        // fingers with the fingers' strength and, while the hand reaches, with the reach's
        // (`reach_opening`); near clutter the fingers close instead ("a similar potential
        // function can be employed to force the hand closed"), with the reach's strength, as the
        // clutter is passed during the reach. The edges nearest a tip decide which it does.
        let gains = FingerGains {
            target: if self.has_target {
                v_f + self.params.reach_opening * v_r
            } else {
                0.0
            },
            clutter: if near_clutter {
                -self.params.clutter_closing * v_r
            } else {
                0.0
            },
        };
        let fingers_on =
            gains.target > detractor::MIN_STRENGTH || -gains.clutter > detractor::MIN_STRENGTH;
        // The fingertips once per step: the hand's push at the tips and the fingers' own fields
        // read the same tips.
        self.tips.clear();
        // (Near clutter the tips are needed even with both finger gains set to 0.)
        if near_clutter || fingers_on {
            for (s, hand_from_finger) in fingers.iter().zip(self.hand_from_finger) {
                let world_from_finger = pose * hand_from_finger;
                self.tips.push((
                    world_from_finger * hand.tip_in_finger(s.y),
                    *world_from_finger.rotation.to_rotation_matrix().matrix(),
                ));
            }
        }
        // The step's fields, each summed on its own and combined below in a fixed order, so
        // that how they are shared between the threads changes no bit of the result.
        self.fields.clear();
        if reaching {
            self.fields.push(Field::Palm);
            // The open fingers reach 12–15 cm beyond the palm: clutter that only they would
            // touch pushes the hand too, through the same field evaluated at each tip.
            if near_clutter {
                self.fields
                    .extend((0..self.tips.len()).map(Field::TipClearance));
            }
        }
        if fingers_on {
            self.fields.extend((0..self.tips.len()).map(Field::Finger));
        }
        self.values.clear();
        self.values.resize(self.fields.len(), Vector3::zeros());
        let every = fields.edges().len(EdgeGroup::Every);
        let clutter = fields.edges().len(EdgeGroup::Clutter);
        let cost = |f: &Field| match f {
            Field::TipClearance(_) => clutter,
            Field::Palm | Field::Finger(_) => every,
        };
        let sum = |scratch: &mut FieldScratch, field: &Field| match *field {
            Field::Palm => fields.reaching(
                scratch,
                EdgeGroup::Every,
                &Point3::from(pose.translation.vector),
                &self.params,
            ),
            Field::TipClearance(k) => {
                fields.reaching(scratch, EdgeGroup::Clutter, &self.tips[k].0, &self.at_tips)
            }
            Field::Finger(k) => {
                let (tip, r) = &self.tips[k];
                Vector3::x() * fields.finger(scratch, gains, tip, r, &self.params)
            }
        };
        let sum_all =
            |scratch: &mut FieldScratch, fields: &[Field], values: &mut [Vector3<f64>]| {
                for (field, value) in fields.iter().zip(values) {
                    *value = sum(scratch, field);
                }
            };
        // Two sides of about equal numbers of terms, one on each core.
        let total: usize = self.fields.iter().map(cost).sum();
        let mut first = 0;
        let mut first_cost = 0;
        while first < self.fields.len() && 2 * (first_cost + cost(&self.fields[first])) <= total {
            first_cost += cost(&self.fields[first]);
            first += 1;
        }
        let first = first.max(1).min(self.fields.len());
        let (fields_a, fields_b) = self.fields.split_at(first);
        let (values_a, values_b) = self.values.split_at_mut(first);
        let [scratch_a, scratch_b] = &mut self.scratch;
        if fields_b.is_empty() {
            sum_all(scratch_a, fields_a, values_a);
        } else {
            rayon::join(
                || sum_all(scratch_a, fields_a, values_a),
                || sum_all(scratch_b, fields_b, values_b),
            );
        }
        let mut push = Vector3::zeros();
        finger_push.fill(0.0);
        for (field, value) in self.fields.iter().zip(&self.values) {
            match *field {
                Field::Palm => push = *value,
                Field::TipClearance(_) => push += value * self.params.tip_gain,
                // The field opens the fingers where positive (it lowers the proximal angle).
                Field::Finger(k) => finger_push[k] = -value.x,
            }
        }
        reaching.then_some((push, v_r))
    }
}

/// One DMP per finger of the hand: the demonstrated ones, one channel shared by all fingers, or
/// none (a plain spring to the preshape).
fn finger_dmps(skill: &GraspSkill, hand: &dyn HandKinematics) -> Result<Vec<Dmp>, MotionError> {
    let n = hand.finger_count();
    let demo = skill.fingers();
    match demo.len() {
        0 => Ok(vec![
            Dmp::from_weights(
                vec![0.0; skill.basis().len()],
                0.0,
                0.0
            );
            n
        ]),
        1 => Ok(vec![demo[0].clone(); n]),
        m if m == n => Ok(demo.to_vec()),
        m => Err(MotionError::HandMismatch {
            demonstrated: m,
            hand: n,
        }),
    }
}

fn check(params: &PlanParams) -> Result<(), MotionError> {
    if !(params.dt > 0.0 && params.dt <= 0.05) {
        return Err(MotionError::BadParameter {
            name: "dt",
            value: params.dt,
            valid: "(0, 0.05] s",
        });
    }
    if !(params.horizon >= 1.0 && params.horizon <= 5.0) {
        return Err(MotionError::BadParameter {
            name: "horizon",
            value: params.horizon,
            valid: "[1, 5] (units of tau)",
        });
    }
    if let Some(d) = params.duration
        && !(d > 0.05 && d < 60.0)
    {
        return Err(MotionError::BadParameter {
            name: "duration",
            value: d,
            valid: "(0.05, 60) s",
        });
    }
    if let AmplitudeRule::Robust { eta } = params.amplitude
        && !(0.0..=1.0).contains(&eta)
    {
        return Err(MotionError::BadParameter {
            name: "eta",
            value: eta,
            valid: "[0, 1]",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::dmp::DmpParams;
    use crate::motion::fit::fit_error;
    use crate::motion::generator::{ReachToGraspShape, reach_to_grasp};
    use crate::motion::hand::BarrettHand;
    use nalgebra::Vector2;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    fn skill() -> GraspSkill {
        GraspSkill::learn(
            &reach_to_grasp(&ReachToGraspShape::default()),
            &DmpParams::default(),
        )
        .unwrap()
    }

    fn pose(p: [f64; 3], q: UnitQuaternion<f64>) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), q)
    }

    /// The default demonstration's start pose.
    fn start() -> Isometry3<f64> {
        let s = ReachToGraspShape::default();
        Isometry3::from_parts(s.start_in_world.coords.into(), s.world_from_hand_start)
    }

    /// The grasp from the side, 0.55 m ahead, that the detractor tests plan to.
    fn side_grasp() -> Isometry3<f64> {
        pose(
            [0.55, 0.05, 0.20],
            UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        )
    }

    /// A request from the demonstration's start to `grasp` among no edges.
    fn bare_request<'a>(grasp: &Isometry3<f64>) -> PlanRequest<'a> {
        PlanRequest {
            world_from_hand_start: start(),
            world_from_hand_grasp: *grasp,
            ecvds_in_world: &[],
            clutter: &[],
            finger_start: None,
        }
    }

    /// A wall of vertical clutter edges at x = `x`, spanning y in [y0, y1] and z in [0, 0.5].
    fn clutter(x: f64, y0: f64, y1: f64) -> Vec<Ecvd> {
        let mut out = Vec::new();
        for i in 0..=10 {
            for j in 0..=10 {
                let y = y0 + (y1 - y0) * i as f64 / 10.0;
                let z = 0.05 * j as f64;
                out.push(Ecvd::new(Point3::new(x, y, z), Vector3::z()).unwrap());
            }
        }
        out
    }

    fn final_errors(plan: &Plan, grasp: &Isometry3<f64>) -> (f64, f64, f64) {
        let last = plan.world_from_hand.last().unwrap();
        let fingers = plan.finger_angles.last().unwrap();
        let finger_err = fingers
            .iter()
            .zip(&plan.finger_goals)
            .map(|(a, g)| (a - g).abs())
            .fold(0.0, f64::max);
        (
            (last.translation.vector - grasp.translation.vector).norm(),
            last.rotation.angle_to(&grasp.rotation),
            finger_err,
        )
    }

    /// The direction of the last `length` metres of the hand path.
    fn final_direction(plan: &Plan, length: f64) -> Vector3<f64> {
        let path = plan.hand_in_world();
        let end = path[path.len() - 1];
        let before = path
            .iter()
            .rev()
            .find(|p| (*p - end).norm() > length)
            .unwrap();
        (end - before).normalize()
    }

    #[test]
    fn demonstration_is_reproduced_within_5_mm() {
        let demo = reach_to_grasp(&ReachToGraspShape::default());
        let skill = GraspSkill::learn(&demo, &DmpParams::default()).unwrap();
        let fit = fit_error(&skill, &demo, &BarrettHand::default()).unwrap();
        assert!(fit.position_rmse < 5e-3, "{fit:?}");
        assert!(fit.orientation_rmse < 0.02, "{fit:?}");
        // The demonstrated fingers travel 0.85 rad (open wide, then close past upright).
        assert!(fit.finger_rmse < 0.02, "{fit:?}");
    }

    #[test]
    fn final_approach_is_within_10_degrees_of_the_grasp_approach() {
        let skill = skill();
        let hand = BarrettHand::default();
        let grasps = [
            pose(
                [0.55, 0.05, 0.20],
                UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
            ),
            pose(
                [0.40, 0.25, 0.10],
                UnitQuaternion::from_euler_angles(0.0, 2.4, 0.5),
            ),
            pose(
                [0.70, -0.10, 0.30],
                UnitQuaternion::from_euler_angles(0.3, 1.2, -0.4),
            ),
        ];
        for grasp in grasps {
            let request = PlanRequest {
                world_from_hand_start: start(),
                world_from_hand_grasp: grasp,
                ecvds_in_world: &[],
                clutter: &[],
                finger_start: None,
            };
            let plan = plan(&skill, &request, &PlanParams::default(), &hand).unwrap();
            let approach = grasp.rotation * Vector3::z();
            let angle = final_direction(&plan, 0.02).angle(&approach);
            assert!(
                angle < 10f64.to_radians(),
                "{:.1} degrees",
                angle.to_degrees()
            );
        }
    }

    #[test]
    fn detractors_keep_the_hand_further_from_clutter_and_it_still_arrives() {
        let skill = skill();
        let hand = BarrettHand::default();
        let grasp = side_grasp();
        let mut request = bare_request(&grasp);
        let without = plan(
            &skill,
            &request,
            &PlanParams {
                detractors: None,
                ..PlanParams::default()
            },
            &hand,
        )
        .unwrap();
        // A vertical clutter edge 4 cm beside the undisturbed path, at 40 % of the motion.
        let path = without.hand_in_world();
        let k = (0.4 * without.duration / 0.01) as usize;
        let heading = (path[k + 1] - path[k - 1]).xy().normalize();
        let beside = path[k].xy() + Vector2::new(heading.y, -heading.x) * 0.04;
        let ecvds: Vec<Ecvd> = (0..=20)
            .map(|j| {
                Ecvd::new(
                    Point3::new(beside.x, beside.y, 0.025 * j as f64),
                    Vector3::z(),
                )
                .unwrap()
            })
            .collect();
        request.ecvds_in_world = &ecvds;
        let with = plan(&skill, &request, &PlanParams::default(), &hand).unwrap();
        let clearance = |plan: &Plan| {
            plan.hand_in_world()
                .iter()
                .flat_map(|p| ecvds.iter().map(move |e| ((p - e.position()).xy()).norm()))
                .fold(f64::MAX, f64::min)
        };
        let (c_with, c_without) = (clearance(&with), clearance(&without));
        assert!(
            c_with > c_without + 0.01,
            "with {c_with} m, without {c_without} m"
        );
        let (dp, dq, df) = final_errors(&with, &grasp);
        assert!(dp < 1e-3 && dq < 0.01 && df < 0.01, "{dp} {dq} {df}");
    }

    #[test]
    fn detractor_overrides_set_named_fields_and_refuse_unknown_names() {
        let mut params = PlanParams {
            detractors: None,
            ..PlanParams::default()
        };
        params.override_detractors(&[]).unwrap();
        assert_eq!(
            params.detractors, None,
            "no overrides keep a plan unreactive"
        );
        params
            .override_detractors(&[("max_acceleration".into(), 5.0)])
            .unwrap();
        assert_eq!(params.detractors.unwrap().max_acceleration, 5.0);
        let before = params.detractors;
        assert!(params.override_detractors(&[("nope".into(), 1.0)]).is_err());
        assert_eq!(
            params.detractors, before,
            "a refused override changes nothing"
        );
    }

    #[test]
    fn the_detractor_adds_at_most_its_largest_acceleration_to_the_reach() {
        let skill = skill();
        let hand = BarrettHand::default();
        let grasp = side_grasp();
        let mut request = bare_request(&grasp);
        // A vertical clutter edge 3 cm beside the hand at rest: the push is at its strongest
        // from the first step.
        let at_rest = start().translation.vector;
        let ecvds: Vec<Ecvd> = (0..=20)
            .map(|j| {
                let p = Point3::new(at_rest.x, at_rest.y + 0.03, 0.025 * j as f64);
                Ecvd::new(p, Vector3::z()).unwrap()
            })
            .collect();
        let flags = vec![true; ecvds.len()];
        request.ecvds_in_world = &ecvds;
        request.clutter = &flags;
        let peak_acceleration = |max_acceleration: Option<f64>| {
            let detractors = max_acceleration.map(|a| DetractorParams {
                max_acceleration: a,
                ..DetractorParams::default()
            });
            let params = PlanParams {
                detractors,
                ..PlanParams::default()
            };
            let path = plan(&skill, &request, &params, &hand)
                .unwrap()
                .hand_in_world();
            path.windows(3)
                .map(|w| ((w[2] - w[1]) - (w[1] - w[0])).norm() / (params.dt * params.dt))
                .fold(0.0, f64::max)
        };
        let nominal = peak_acceleration(None);
        let uncapped = peak_acceleration(Some(1e9));
        let capped = peak_acceleration(Some(5.0));
        assert!(
            uncapped > nominal + 15.0,
            "uncapped {uncapped} m/s², nominal {nominal}"
        );
        // The cap bounds the push; the DMP's own spring and damping still answer the detour.
        assert!(
            capped <= nominal + 1.5 * 5.0,
            "capped {capped} m/s², nominal {nominal}"
        );
    }

    /// The closest any fingertip of `plan` comes to `edges`.
    fn closest_tip(plan: &Plan, hand: &BarrettHand, edges: &[Ecvd]) -> f64 {
        let mut closest = f64::INFINITY;
        for (pose, angles) in plan.world_from_hand.iter().zip(&plan.finger_angles) {
            for (f, a) in angles.iter().enumerate() {
                let tip = pose * hand.hand_from_finger(f, plan.spread) * hand.tip_in_finger(*a);
                for e in edges {
                    closest = closest.min((e.position() - tip).norm());
                }
            }
        }
        closest
    }

    #[test]
    fn clutter_keeps_the_fingertips_further_away_than_the_same_edges_on_the_target() {
        let skill = skill();
        let hand = BarrettHand::default();
        let grasp = side_grasp();
        let mut request = bare_request(&grasp);
        let bare = plan(&skill, &request, &PlanParams::default(), &hand).unwrap();
        // A short vertical edge 3 cm beside where a fingertip passes at 40 % of the motion,
        // further from the palm than the palm's own field reaches.
        let k = (0.4 * bare.duration / 0.01) as usize;
        let pose_k = bare.world_from_hand[k];
        let tip = pose_k
            * hand.hand_from_finger(0, bare.spread)
            * hand.tip_in_finger(bare.finger_angles[k][0]);
        let outward = (tip - Point3::from(pose_k.translation.vector)).normalize();
        let at = tip + outward * 0.03;
        let edges: Vec<Ecvd> = (-4..=4)
            .map(|j| Ecvd::new(at + Vector3::z() * (0.01 * j as f64), Vector3::z()).unwrap())
            .collect();
        request.ecvds_in_world = &edges;
        let as_target = plan(&skill, &request, &PlanParams::default(), &hand).unwrap();
        let all_clutter = vec![true; edges.len()];
        request.clutter = &all_clutter;
        let as_clutter = plan(&skill, &request, &PlanParams::default(), &hand).unwrap();
        let (near_target, near_clutter) = (
            closest_tip(&as_target, &hand, &edges),
            closest_tip(&as_clutter, &hand, &edges),
        );
        assert!(
            near_clutter > near_target + 0.005,
            "clutter {near_clutter:.3} m, target {near_target:.3} m"
        );
        let (position, angle, _) = final_errors(&as_clutter, &grasp);
        assert!(
            position < 0.005 && angle < 0.05,
            "{position} m, {angle} rad"
        );
    }

    #[test]
    fn finger_detractor_opens_the_fingers_near_edges_and_they_still_reach_their_goals() {
        let skill = skill();
        let hand = BarrettHand::default();
        let grasp = pose(
            [0.55, 0.05, 0.20],
            UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        );
        // Edges of an object face a finger length in front of the palm.
        let mut ecvds = Vec::new();
        for i in 0..=12 {
            for j in 0..=12 {
                let (y, z) = (-0.06 + 0.01 * i as f64, 0.14 + 0.01 * j as f64);
                ecvds.push(Ecvd::new(Point3::new(0.645, 0.05 + y, z), Vector3::y()).unwrap());
            }
        }
        let request = PlanRequest {
            world_from_hand_start: start(),
            world_from_hand_grasp: grasp,
            ecvds_in_world: &ecvds,
            clutter: &[],
            finger_start: None,
        };
        let goals = Some(vec![0.5; 3]);
        let with = plan(
            &skill,
            &request,
            &PlanParams {
                finger_goals: goals.clone(),
                ..PlanParams::default()
            },
            &hand,
        )
        .unwrap();
        let without = plan(
            &skill,
            &request,
            &PlanParams {
                finger_goals: goals,
                detractors: None,
                ..PlanParams::default()
            },
            &hand,
        )
        .unwrap();
        let opened = with
            .finger_angles
            .iter()
            .zip(&without.finger_angles)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| b - a))
            .fold(f64::MIN, f64::max);
        assert!(
            opened > 0.02,
            "the detractor opened a finger by {opened} rad at most"
        );
        let (_, _, df) = final_errors(&with, &grasp);
        assert!(df < 0.01, "finger error {df} rad");
    }

    /// The reference sums of [`detractor`] over a plan's edges: the planner as it summed its
    /// fields before [`DetractorEdges`] had sums of its own.
    struct ReferenceSums {
        edges: DetractorEdges,
    }

    impl FieldSums for ReferenceSums {
        fn edges(&self) -> &DetractorEdges {
            &self.edges
        }
        fn reaching(
            &self,
            _: &mut FieldScratch,
            group: EdgeGroup,
            q: &Point3<f64>,
            params: &DetractorParams,
        ) -> Vector3<f64> {
            let mut scratch = detractor::Scratch::default();
            detractor::reaching_field(q, self.edges.ecvds(group), params, &mut scratch)
        }
        fn finger(
            &self,
            _: &mut FieldScratch,
            gains: FingerGains,
            tip: &Point3<f64>,
            world_from_finger: &Matrix3<f64>,
            params: &DetractorParams,
        ) -> f64 {
            let per_edge = gains.per_edge(&self.edges);
            let edges = self.edges.ecvds(EdgeGroup::Every);
            detractor::finger_field(
                tip,
                world_from_finger,
                edges,
                &per_edge,
                params,
                &mut detractor::Scratch::default(),
            )
        }
    }

    /// The largest differences between two plans of the same length: hand position (m), hand
    /// orientation (rad), finger angle (rad).
    fn plan_differences(a: &Plan, b: &Plan) -> (f64, f64, f64) {
        assert_eq!(a.times, b.times);
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..a.times.len() {
            let (pa, pb) = (a.world_from_hand[k], b.world_from_hand[k]);
            worst.0 = worst
                .0
                .max((pa.translation.vector - pb.translation.vector).norm());
            worst.1 = worst.1.max(pa.rotation.angle_to(&pb.rotation));
            for (fa, fb) in a.finger_angles[k].iter().zip(&b.finger_angles[k]) {
                worst.2 = worst.2.max((fa - fb).abs());
            }
        }
        worst
    }

    /// Plans `request` with the planner's sums and with the reference sums and checks that the
    /// two plans agree within 1e-9 (m, rad) at every sample, with the same finger goals.
    fn assert_fast_sums_plan_as_the_reference(request: &PlanRequest<'_>) {
        let skill = skill();
        let hand = BarrettHand::default();
        let params = PlanParams::default();
        let fast = plan(&skill, request, &params, &hand).unwrap();
        let reference = ReferenceSums {
            edges: DetractorEdges::new(request.ecvds_in_world, request.clutter),
        };
        let exact = plan_with(&skill, request, &params, &hand, &reference).unwrap();
        assert_eq!(fast.finger_goals, exact.finger_goals);
        let (dp, dq, df) = plan_differences(&fast, &exact);
        assert!(
            dp < 1e-9 && dq < 1e-9 && df < 1e-9,
            "the plans differ by {dp:e} m, {dq:e} rad (hand), {df:e} rad (fingers)"
        );
        // The fields did act: without them the plan is another one.
        let bare = plan(
            &skill,
            request,
            &PlanParams {
                detractors: None,
                ..PlanParams::default()
            },
            &hand,
        )
        .unwrap();
        let (moved, _, _) = plan_differences(&fast, &bare);
        assert!(
            moved > 1e-3,
            "the detractors moved the hand by {moved} m only"
        );
    }

    /// The benchmark's scene (`benches/motion.rs`): 600 edges of a box around the grasp, then 400
    /// of clutter in the workspace, and its grasp.
    fn bench_scene() -> (Vec<Ecvd>, Isometry3<f64>) {
        use rand::{Rng, SeedableRng};
        let grasp = pose(
            [0.5, 0.1, 0.2],
            UnitQuaternion::from_euler_angles(0.2, std::f64::consts::FRAC_PI_2, 0.0),
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let ecvds = (0..1000)
            .map(|k| {
                let (centre, spread) = if k < 600 {
                    (Point3::new(0.58, 0.1, 0.2), 0.05)
                } else {
                    (Point3::new(0.4, -0.1, 0.2), 0.3)
                };
                let p = centre + Vector3::from_fn(|_, _| rng.random_range(-spread..spread));
                let d = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0))
                    + Vector3::new(0.0, 0.0, 1e-3);
                Ecvd::new(p, d).unwrap()
            })
            .collect();
        (ecvds, grasp)
    }

    #[test]
    fn fast_detractor_sums_plan_as_the_reference_sums_in_the_benchmark_scene() {
        let (ecvds, grasp) = bench_scene();
        let clutter: Vec<bool> = (0..ecvds.len()).map(|k| k >= 600).collect();
        let mut request = bare_request(&grasp);
        request.ecvds_in_world = &ecvds;
        request.clutter = &clutter;
        assert_fast_sums_plan_as_the_reference(&request);
        request.clutter = &[];
        assert_fast_sums_plan_as_the_reference(&request);
    }

    #[test]
    fn a_plan_is_the_same_bit_for_bit_on_one_thread_and_on_two() {
        let (ecvds, grasp) = bench_scene();
        let clutter: Vec<bool> = (0..ecvds.len()).map(|k| k >= 600).collect();
        let mut request = bare_request(&grasp);
        request.ecvds_in_world = &ecvds;
        let (skill, hand, params) = (skill(), BarrettHand::default(), PlanParams::default());
        let on = |threads: usize, request: &PlanRequest<'_>| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| plan(&skill, request, &params, &hand).unwrap())
        };
        for flags in [&clutter[..], &[]] {
            request.clutter = flags;
            let one = on(1, &request);
            assert_eq!(one, on(2, &request));
            // Every field of the step was on at some point: the hand's push moved the plan.
            let bare = plan(&skill, &bare_request(&grasp), &params, &hand).unwrap();
            assert!(plan_differences(&one, &bare).0 > 1e-3);
        }
    }

    #[test]
    fn fast_detractor_sums_plan_as_the_reference_sums_in_the_shipped_paddle_clutter_scene() {
        use crate::perception::{ClutterParams, Observation, SceneRepresentation, object_model};
        use crate::scene::{SceneLibrary, SceneName};
        let scene = SceneLibrary::shipped()
            .load(&SceneName::new("paddle-clutter").unwrap())
            .unwrap()
            .scene;
        let instance = scene.instance(1);
        let observed = Observation::all_cameras(&scene, &instance, 1).cloud_in_world();
        let model = object_model(scene.target(), scene.ecvd());
        let representation =
            SceneRepresentation::new(observed, &model, instance.world_from_target());
        let ecvds: Vec<Ecvd> = representation.all().map(|(e, _)| *e).collect();
        let clutter = representation.clutter_flags(&ClutterParams::default());
        assert!(
            clutter.iter().filter(|c| **c).count() > 100,
            "clutter is seen"
        );
        // The best of the scene's demonstrated grasps (scenes/grasps/paddle.csv).
        let object_from_hand = scene
            .grasp_space()
            .object_from_hand(&[-0.1510, -0.0325, 0.0512, -0.0447, -0.2173, -0.2620]);
        let grasp = instance.world_from_target() * object_from_hand;
        let mut request = bare_request(&grasp);
        request.ecvds_in_world = &ecvds;
        request.clutter = &clutter;
        assert_fast_sums_plan_as_the_reference(&request);
    }

    #[test]
    #[ignore = "measurement: run with --ignored --nocapture"]
    fn measure_edges_inside_the_cut_off() {
        let (ecvds, grasp) = bench_scene();
        let clutter: Vec<bool> = (0..ecvds.len()).map(|k| k >= 600).collect();
        let mut request = bare_request(&grasp);
        request.ecvds_in_world = &ecvds;
        request.clutter = &clutter;
        let skill = skill();
        let hand = BarrettHand::default();
        let p = plan(&skill, &request, &PlanParams::default(), &hand).unwrap();
        let edges = DetractorEdges::new(&ecvds, &clutter);
        let d = DetractorParams::default();
        for cut in [25.0, 21.0, 13.8, 7.0] {
            let mut counts = [(0usize, 0usize); 4];
            for (pose, angles) in p.world_from_hand.iter().zip(&p.finger_angles) {
                let q = Point3::from(pose.translation.vector);
                let lw: Vec<f64> = edges
                    .ecvds(EdgeGroup::Every)
                    .iter()
                    .map(|e| -d.reach_weight_scale * (e.position() - q).norm_squared())
                    .collect();
                let max = lw.iter().cloned().fold(f64::MIN, f64::max);
                counts[0].0 += lw.iter().filter(|l| **l >= max - cut).count();
                counts[0].1 += lw.len();
                for (f, a) in angles.iter().enumerate() {
                    let wf = pose * hand.hand_from_finger(f, 0.0);
                    let tip = wf * hand.tip_in_finger(*a);
                    let r = *wf.rotation.to_rotation_matrix().matrix();
                    let hw = r
                        * Matrix3::from_diagonal(&Vector3::from(d.finger_weight_scales))
                        * r.transpose();
                    for (slot, group, fing) in [
                        (1, EdgeGroup::Clutter, false),
                        (2, EdgeGroup::Target, true),
                        (3, EdgeGroup::Clutter, true),
                    ] {
                        let lw: Vec<f64> = edges
                            .ecvds(group)
                            .iter()
                            .map(|e| {
                                let v = e.position() - tip;
                                if fing {
                                    -v.dot(&(hw * v))
                                } else {
                                    -d.reach_weight_scale * v.norm_squared()
                                }
                            })
                            .collect();
                        let max = lw.iter().cloned().fold(f64::MIN, f64::max);
                        counts[slot].0 += lw.iter().filter(|l| **l >= max - cut).count();
                        counts[slot].1 += lw.len();
                    }
                }
            }
            println!(
                "cut {cut}: palm/every {:.3}, tip reach/clutter {:.3}, finger/target {:.3}, finger/clutter {:.3}",
                counts[0].0 as f64 / counts[0].1 as f64,
                counts[1].0 as f64 / counts[1].1 as f64,
                counts[2].0 as f64 / counts[2].1 as f64,
                counts[3].0 as f64 / counts[3].1 as f64
            );
        }
    }

    fn config() -> Config {
        Config {
            cases: 24,
            rng_seed: RngSeed::Fixed(4),
            failure_persistence: None,
            ..Config::default()
        }
    }

    proptest! {
        #![proptest_config(config())]

        #[test]
        fn every_goal_is_reached_with_and_without_detractors(
            offset in prop::array::uniform3(-0.3f64..0.3),
            euler in prop::array::uniform3(-1.5f64..1.5),
            with_detractors in any::<bool>(),
            wall in 0.2f64..0.6,
        ) {
            let skill = skill();
            let hand = BarrettHand::default();
            let goal = [0.55 + offset[0], 0.05 + offset[1], 0.2 + offset[2]];
            let grasp = pose(goal, UnitQuaternion::from_euler_angles(euler[0], euler[1], euler[2]));
            let ecvds = clutter(wall, -0.5, 0.5);
            let request = PlanRequest {
                world_from_hand_start: start(),
                world_from_hand_grasp: grasp,
                ecvds_in_world: &ecvds,
                clutter: &[],
                finger_start: None,
            };
            let params = PlanParams {
                detractors: with_detractors.then(DetractorParams::default),
                ..PlanParams::default()
            };
            let plan = plan(&skill, &request, &params, &hand).unwrap();
            let (dp, dq, df) = final_errors(&plan, &grasp);
            prop_assert!(dp < 1e-3, "position error {} m", dp);
            prop_assert!(dq < 0.01, "orientation error {} rad", dq);
            prop_assert!(df < 0.01, "finger error {} rad", df);
        }
    }
}
