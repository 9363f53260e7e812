//! Damped least squares inverse kinematics with joint limits and a null-space posture task.

use nalgebra::{DMatrix, DVector, Isometry3, Vector6};

use crate::robot::kinematics::ArmChain;
use crate::robot::model::JointLimit;

/// Pose error (m, with rad mixed in as the error vector is) below which the damping fades out.
const DAMPING_FADE_ERROR: f64 = 0.01;

/// Settings of [`solve`] and [`track`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkParams {
    /// Damping λ of the least squares step Δq = Jᵀ(JJᵀ + λ²I)⁻¹e: larger is steadier near
    /// singularities but slower (m or rad, mixed as the pose error is; default: `0.02`).
    pub damping: f64,
    /// Most iterations per solve (default: `300`).
    pub max_iterations: usize,
    /// The hand position counts as reached within this distance (default: `0.0001 m`).
    pub position_tolerance: f64,
    /// The hand orientation counts as reached within this rotation angle (default: `0.001 rad`).
    pub orientation_tolerance: f64,
    /// Largest change of any joint in one iteration; a larger step is scaled down as a whole
    /// (default: `0.2 rad`).
    pub max_joint_step: f64,
    /// Preferred joint positions for the redundant degree of freedom (rad, one per joint), pursued
    /// in the null space of the hand pose task, so the pose is unaffected (default: `None`).
    pub posture: Option<Vec<f64>>,
    /// Fraction of the posture error removed per iteration, in the null space (default: `0.3`).
    pub posture_gain: f64,
    /// With a posture, a solve goes on after reaching the pose until the null-space posture step
    /// is below this (largest joint change; default: `0.0001 rad`).
    pub posture_tolerance: f64,
    /// [`track`] fails if any joint moves more than this between consecutive path samples, which
    /// would mean a flip rather than a smooth motion (default: `0.1 rad`, 10 rad/s at 100 Hz).
    pub max_sample_jump: f64,
    /// Largest change of any joint from the seed over the whole solve: the joint ranges are
    /// narrowed to `seed ± max_seed_distance` (rad; default `None`: only the joint limits). A
    /// solve seeded from the previous sample of a path then cannot leave that sample's branch.
    pub max_seed_distance: Option<f64>,
}

impl Default for IkParams {
    fn default() -> IkParams {
        IkParams {
            damping: 0.02,
            max_iterations: 300,
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            max_joint_step: 0.2,
            posture: None,
            posture_gain: 0.3,
            posture_tolerance: 1e-4,
            max_sample_jump: 0.1,
            max_seed_distance: None,
        }
    }
}

/// A solved inverse kinematics problem.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions (rad), within the limits.
    pub q: Vec<f64>,
    /// Distance of the hand from the target (m).
    pub position_error: f64,
    /// Rotation angle between the hand and the target orientation (rad).
    pub orientation_error: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// Why inverse kinematics failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The pose was not reached within the iterations (unreachable, or limits in the way).
    #[error(
        "IK did not converge in {iterations} iterations: position error {position_error} m, orientation error {orientation_error} rad"
    )]
    NotConverged {
        /// Distance left at the best iterate (m).
        position_error: f64,
        /// Rotation angle left at the best iterate (rad).
        orientation_error: f64,
        /// Iterations used.
        iterations: usize,
        /// The best joint positions found (rad).
        best_q: Vec<f64>,
    },
    /// The seed, or the posture, has the wrong number of joints.
    #[error("joint vector of length {got} for a {expected}-joint chain")]
    WrongLength {
        /// The chain's joint count.
        expected: usize,
        /// The vector's length.
        got: usize,
    },
    /// A sample of a tracked path was not reached.
    #[error("path sample {index}: {source}")]
    Sample {
        /// Index of the sample in the path.
        index: usize,
        /// Why it failed.
        source: Box<IkError>,
    },
    /// A joint jumped between two consecutive path samples.
    #[error("path sample {index}: joint {joint} jumps by {jump} rad (more than {limit} rad)")]
    Jump {
        /// Index of the sample in the path.
        index: usize,
        /// Index of the joint.
        joint: usize,
        /// The jump (rad).
        jump: f64,
        /// [`IkParams::max_sample_jump`] (rad).
        limit: f64,
    },
}

/// A comfortable elbow-up PA-10 configuration (rad, j1..j7): the palm points down (hand z = −base z)
/// at about (0, 0.35, 0.40) m in the base frame, i.e. 0.35 m in front of the base, towards the
/// table (+y), and 0.40 m above the base, with the wrist far from its limits.
pub fn home_posture() -> Vec<f64> {
    HOME_POSTURE.to_vec()
}

/// See [`home_posture`].
// Found with `solve` for the palm-down target (0, 0.35, 0.40) m; j2 + j4 + j6 = −π.
const HOME_POSTURE: [f64; 7] = [0.0, 0.2847, 0.0, -2.1641, 0.0, -1.2621, 0.0];

/// Pose error of the hand at `base_from_hand` towards `base_from_target` in base coordinates:
/// position difference (m) and rotation vector (rad), matching the Jacobian's rows.
fn pose_error(base_from_hand: &Isometry3<f64>, base_from_target: &Isometry3<f64>) -> Vector6<f64> {
    let linear = base_from_target.translation.vector - base_from_hand.translation.vector;
    let angular = (base_from_target.rotation * base_from_hand.rotation.inverse()).scaled_axis();
    Vector6::new(
        linear.x, linear.y, linear.z, angular.x, angular.y, angular.z,
    )
}

/// One iteration's step: the damped least squares step towards the pose and the null-space
/// posture step, with joints at a limit they would cross removed from the problem.
fn step(
    chain: &ArmChain,
    limits: &[JointLimit],
    q: &[f64],
    error: &Vector6<f64>,
    params: &IkParams,
) -> (DVector<f64>, DVector<f64>) {
    let n = chain.dof();
    let jacobian = chain.jacobian(q);
    let mut locked = vec![false; n];
    loop {
        let mut free = DMatrix::from_iterator(6, n, jacobian.iter().copied());
        for (i, _) in locked.iter().enumerate().filter(|(_, l)| **l) {
            free.column_mut(i).fill(0.0);
        }
        let svd = free.svd(true, true);
        let (u, v_t) = match (&svd.u, &svd.v_t) {
            (Some(u), Some(v_t)) => (u, v_t),
            _ => unreachable!("SVD computed with u and v_t"),
        };
        // The damping fades over the last centimetre of pose error: far from the target it keeps
        // steps steady near singularities, close to it (where the linearisation is good) it
        // would only slow convergence, notably with a joint locked at its limit.
        let fade = (error.norm() / DAMPING_FADE_ERROR).min(1.0);
        let lambda2 = (params.damping * fade).powi(2);
        let largest = svd.singular_values.max();
        let mut task = DVector::zeros(n);
        let mut null = DMatrix::identity(n, n);
        for (k, &sigma) in svd.singular_values.iter().enumerate() {
            let v = v_t.row(k).transpose();
            task += &v * (sigma / (sigma * sigma + lambda2) * u.column(k).dot(error));
            // Directions with a vanishing singular value are in the null space.
            if sigma > 1e-9 * largest.max(1.0) {
                null -= &v * v.transpose();
            }
        }
        let posture = match &params.posture {
            Some(posture) => {
                let mut pull = DVector::from_iterator(
                    n,
                    posture
                        .iter()
                        .zip(q)
                        .map(|(p, q)| params.posture_gain * (p - q)),
                );
                for (i, _) in locked.iter().enumerate().filter(|(_, l)| **l) {
                    pull[i] = 0.0;
                }
                let mut projected = null * pull;
                for (i, _) in locked.iter().enumerate().filter(|(_, l)| **l) {
                    projected[i] = 0.0;
                }
                projected
            }
            None => DVector::zeros(n),
        };
        // Lock joints the (length-limited) step would push past a limit, and solve again
        // without them; the unlimited step far from the target would lock joints needlessly.
        let largest = (&task + &posture).amax();
        let scale = if largest > params.max_joint_step {
            params.max_joint_step / largest
        } else {
            1.0
        };
        let mut newly_locked = false;
        for i in 0..n {
            let next = q[i] + scale * (task[i] + posture[i]);
            if !locked[i] && !limits[i].contains(next) {
                locked[i] = true;
                newly_locked = true;
            }
        }
        if !newly_locked || locked.iter().all(|l| *l) {
            return (task, posture);
        }
    }
}

/// The joint ranges a solve from `seed` keeps to: the chain's limits, narrowed to
/// `seed ± distance` when a distance is given.
fn ranges(chain: &ArmChain, seed: &[f64], distance: Option<f64>) -> Vec<JointLimit> {
    let limits = chain.limits();
    let Some(d) = distance else {
        return limits;
    };
    limits
        .into_iter()
        .zip(seed)
        .map(|(l, q)| JointLimit {
            lower: l.lower.max(q - d),
            upper: l.upper.min(q + d),
            ..l
        })
        .collect()
}

/// Joint positions (rad) that put the hand at `base_from_hand_target` (the palm frame in the base
/// frame), starting from `q_seed` (rad; clamped into the limits first). Damped least squares on
/// the pose error, joints clamped into their limits after every step (and a joint at a limit is
/// left out of the step that would push it further), plus, with [`IkParams::posture`], a
/// null-space pull towards the posture for the redundant degree of freedom.
pub fn solve(
    chain: &ArmChain,
    base_from_hand_target: &Isometry3<f64>,
    q_seed: &[f64],
    params: &IkParams,
) -> Result<IkSolution, IkError> {
    let n = chain.dof();
    for len in [Some(q_seed.len()), params.posture.as_ref().map(Vec::len)]
        .into_iter()
        .flatten()
    {
        if len != n {
            return Err(IkError::WrongLength {
                expected: n,
                got: len,
            });
        }
    }
    let mut q = chain.clamp(q_seed);
    let limits = ranges(chain, &q, params.max_seed_distance);
    let clamp =
        |q: &[f64]| -> Vec<f64> { q.iter().zip(&limits).map(|(q, l)| l.clamp(*q)).collect() };
    // Best iterate so far by the larger of the two errors relative to their tolerances.
    let mut best: Option<(f64, IkSolution)> = None;
    for iteration in 0..=params.max_iterations {
        let error = pose_error(&chain.base_from_hand(&q), base_from_hand_target);
        let position_error = error.fixed_rows::<3>(0).norm();
        let orientation_error = error.fixed_rows::<3>(3).norm();
        let solution = IkSolution {
            q: q.clone(),
            position_error,
            orientation_error,
            iterations: iteration,
        };
        let score = (position_error / params.position_tolerance)
            .max(orientation_error / params.orientation_tolerance);
        let reached = score <= 1.0;
        if iteration == params.max_iterations {
            if reached {
                return Ok(solution);
            }
            break;
        }
        let (task, posture) = step(chain, &limits, &q, &error, params);
        if reached && posture.amax() < params.posture_tolerance {
            return Ok(solution);
        }
        if best.as_ref().is_none_or(|(s, _)| score < *s) {
            best = Some((score, solution));
        }
        let mut dq = task + posture;
        let largest = dq.amax();
        if largest > params.max_joint_step {
            dq *= params.max_joint_step / largest;
        }
        for (qi, dqi) in q.iter_mut().zip(dq.iter()) {
            *qi += dqi;
        }
        q = clamp(&q);
    }
    let (_, best) = best.unwrap_or_else(|| unreachable!("at least one iteration is scored"));
    Err(IkError::NotConverged {
        position_error: best.position_error,
        orientation_error: best.orientation_error,
        iterations: params.max_iterations,
        best_q: best.q,
    })
}

/// Joint targets (rad, one vector per sample) that follow `base_from_hand_path` (palm frames in
/// the base frame, e.g. a planned hand path sampled at 100 Hz), each sample solved from the
/// previous one's solution (the first from `q_start`), so the trajectory is continuous.
///
/// Fails naming the sample that was not reached ([`IkError::Sample`]) or at which a joint moved
/// more than [`IkParams::max_sample_jump`] from the previous sample ([`IkError::Jump`]; not checked
/// between `q_start` and the first sample).
pub fn track(
    chain: &ArmChain,
    base_from_hand_path: &[Isometry3<f64>],
    q_start: &[f64],
    params: &IkParams,
) -> Result<Vec<Vec<f64>>, IkError> {
    let mut trajectory: Vec<Vec<f64>> = Vec::with_capacity(base_from_hand_path.len());
    let mut q = q_start.to_vec();
    for (index, target) in base_from_hand_path.iter().enumerate() {
        let solution = solve(chain, target, &q, params).map_err(|e| IkError::Sample {
            index,
            source: Box::new(e),
        })?;
        if let Some(previous) = trajectory.last() {
            let jumps = previous.iter().zip(&solution.q).map(|(a, b)| (b - a).abs());
            if let Some((joint, jump)) = jumps
                .enumerate()
                .find(|(_, jump)| *jump > params.max_sample_jump)
            {
                return Err(IkError::Jump {
                    index,
                    joint,
                    jump,
                    limit: params.max_sample_jump,
                });
            }
        }
        q = solution.q.clone();
        trajectory.push(solution.q);
    }
    Ok(trajectory)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::kinematics::tests::{pa10, random_q};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Palm down: hand z along −base z (hand x along base x).
    fn palm_down_at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    fn assert_reached(chain: &ArmChain, q: &[f64], target: &Isometry3<f64>, params: &IkParams) {
        let error = pose_error(&chain.base_from_hand(q), target);
        assert!(
            error.fixed_rows::<3>(0).norm() <= params.position_tolerance * 1.0001,
            "{error}"
        );
        assert!(
            error.fixed_rows::<3>(3).norm() <= params.orientation_tolerance * 1.0001,
            "{error}"
        );
        assert!(chain.within_limits(q), "{q:?}");
    }

    #[test]
    fn home_posture_points_the_palm_down_in_front_of_the_base_elbow_up() {
        let chain = pa10();
        let home = home_posture();
        assert!(chain.within_limits(&home));
        let base_from_hand = chain.base_from_hand(&home);
        let p = base_from_hand.translation.vector;
        assert!(p.x.abs() < 0.02 && (0.33..=0.37).contains(&p.y), "{p}");
        assert!((0.35..=0.45).contains(&p.z), "{p}");
        let hand_z = base_from_hand.rotation * Vector3::z();
        assert!(
            hand_z.dot(&-Vector3::z()) > 2f64.to_radians().cos(),
            "{hand_z}"
        );
        // Elbow up: the elbow (j4) lies above the line from the shoulder (j2) to the wrist (j6).
        let frames = chain.base_from_joint_frames(&home);
        let (shoulder, elbow, wrist) = (
            frames[1].translation,
            frames[3].translation,
            frames[5].translation,
        );
        assert!(
            elbow.z > 0.5 * (shoulder.z + wrist.z) + 0.1,
            "{elbow} {shoulder} {wrist}"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(17), ..ProptestConfig::default() })]

        #[test]
        fn reaches_forward_kinematics_targets_from_a_nearby_seed(seed in any::<u64>()) {
            let chain = pa10();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let q = random_q(&chain, &mut rng, 0.9);
            let seed_q: Vec<f64> = q.iter().map(|q| q + rng.random_range(-0.2..0.2)).collect();
            let target = chain.base_from_hand(&q);
            let params = IkParams::default();
            let solution = solve(&chain, &target, &seed_q, &params);
            prop_assert!(solution.is_ok(), "{solution:?}");
            assert_reached(&chain, &solution.unwrap().q, &target, &params);
        }

        #[test]
        fn reaches_forward_kinematics_targets_from_home(seed in any::<u64>()) {
            let chain = pa10();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            // Targets in the working region in front of the robot: home ± 0.6 rad per joint.
            let home = home_posture();
            let near_home: Vec<f64> = home.iter().map(|h| h + rng.random_range(-0.6..0.6)).collect();
            let q = chain.clamp(&near_home);
            let target = chain.base_from_hand(&q);
            let params = IkParams::default();
            let solution = solve(&chain, &target, &home, &params);
            prop_assert!(solution.is_ok(), "{solution:?}");
            assert_reached(&chain, &solution.unwrap().q, &target, &params);
        }

        #[test]
        fn solutions_and_best_guesses_stay_within_the_limits(
            x in -1.2f64..1.2, y in -1.2f64..1.2, z in -0.5f64..1.6, seed in any::<u64>(),
        ) {
            let chain = pa10();
            let q_seed = random_q(&chain, &mut ChaCha8Rng::seed_from_u64(seed), 1.0);
            let params = IkParams { max_iterations: 60, ..IkParams::default() };
            let q = match solve(&chain, &palm_down_at(x, y, z), &q_seed, &params) {
                Ok(solution) => solution.q,
                Err(IkError::NotConverged { best_q, .. }) => best_q,
                Err(e) => panic!("{e}"),
            };
            prop_assert!(chain.within_limits(&q), "{q:?}");
        }
    }

    #[test]
    fn an_unreachable_target_reports_the_residuals_and_the_best_guess() {
        let chain = pa10();
        let params = IkParams::default();
        match solve(
            &chain,
            &palm_down_at(0.0, 3.0, 0.3),
            &home_posture(),
            &params,
        ) {
            Err(IkError::NotConverged {
                position_error,
                best_q,
                iterations,
                ..
            }) => {
                // The arm reaches about 1.2 m from the shoulder.
                assert!(position_error > 1.5, "{position_error}");
                assert_eq!(iterations, params.max_iterations);
                assert!(chain.within_limits(&best_q));
            }
            other => panic!("expected NotConverged, got {other:?}"),
        }
    }

    #[test]
    fn a_seed_of_the_wrong_length_is_an_error() {
        let chain = pa10();
        let result = solve(
            &chain,
            &palm_down_at(0.0, 0.4, 0.3),
            &[0.0; 6],
            &IkParams::default(),
        );
        assert_eq!(
            result,
            Err(IkError::WrongLength {
                expected: 7,
                got: 6
            })
        );
    }

    #[test]
    fn posture_pulls_the_redundant_joints_without_moving_the_hand() {
        let chain = pa10();
        let home = home_posture();
        let target = chain.base_from_hand(&home);
        let mut posture = home.clone();
        posture[2] += 0.5;
        let params = IkParams {
            posture: Some(posture.clone()),
            ..IkParams::default()
        };
        let solution = solve(&chain, &target, &home, &params).expect("pose reachable");
        assert_reached(&chain, &solution.q, &target, &params);
        let distance = |q: &[f64]| {
            q.iter()
                .zip(&posture)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        assert!(
            distance(&solution.q) < distance(&home) - 0.1,
            "{} vs {}",
            distance(&solution.q),
            distance(&home)
        );
        assert!((solution.q[2] - home[2]).abs() > 0.1, "{:?}", solution.q);
    }

    #[test]
    fn track_follows_a_straight_palm_down_line_smoothly() {
        let chain = pa10();
        let (start, end) = (
            Vector3::<f64>::new(0.0, 0.40, 0.30),
            Vector3::new(0.1, 0.65, 0.15),
        );
        // 0.2 m/s sampled at 100 Hz: 2 mm per sample.
        let samples = ((end - start).norm() / 0.002).ceil() as usize;
        assert!((end - start).norm() > 0.3);
        let path: Vec<Isometry3<f64>> = (0..=samples)
            .map(|k| {
                let p = start.lerp(&end, k as f64 / samples as f64);
                palm_down_at(p.x, p.y, p.z)
            })
            .collect();
        let params = IkParams {
            posture: Some(home_posture()),
            ..IkParams::default()
        };
        let trajectory = track(&chain, &path, &home_posture(), &params).expect("line reachable");
        assert_eq!(trajectory.len(), path.len());
        for (q, target) in trajectory.iter().zip(&path) {
            assert_reached(&chain, q, target, &params);
        }
        let max_jump = trajectory
            .windows(2)
            .flat_map(|w| {
                w[0].iter()
                    .zip(&w[1])
                    .map(|(a, b)| (b - a).abs())
                    .collect::<Vec<_>>()
            })
            .fold(0.0, f64::max);
        assert!(
            max_jump < 0.05,
            "largest joint jump between samples {max_jump} rad"
        );
    }

    #[test]
    fn track_names_the_sample_it_cannot_reach() {
        let chain = pa10();
        let path = [palm_down_at(0.0, 0.40, 0.30), palm_down_at(0.0, 3.0, 0.30)];
        let params = IkParams {
            max_iterations: 50,
            ..IkParams::default()
        };
        match track(&chain, &path, &home_posture(), &params) {
            Err(IkError::Sample { index, source }) => {
                assert_eq!(index, 1);
                assert!(matches!(*source, IkError::NotConverged { .. }));
            }
            other => panic!("expected a Sample error, got {other:?}"),
        }
    }
}
