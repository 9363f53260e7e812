//! Criterion benchmark of the grasp planner: one full grasp (reach, hand turn, three fingers)
//! among 1000 ECVDs, with detractors and preshaping (target: under 2 ms).
// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::motion::generator::{ReachToGraspShape, reach_to_grasp};
use grasplab::motion::{BarrettHand, DmpParams, GraspSkill, PlanParams, PlanRequest, plan};
use grasplab::perception::Ecvd;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How many of the scene's ECVDs belong to the box-shaped object; the rest are clutter.
const OBJECT_EDGES: usize = 600;

/// 1000 ECVDs: a box-shaped object around the grasp (the first 600) and clutter in the
/// workspace (the last 400).
fn scene(grasp: &Point3<f64>) -> Vec<Ecvd> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..1000)
        .map(|k| {
            let centre = if k < OBJECT_EDGES {
                grasp + Vector3::new(0.08, 0.0, 0.0)
            } else {
                Point3::new(0.4, -0.1, 0.2)
            };
            let spread = if k < OBJECT_EDGES { 0.05 } else { 0.3 };
            let p = centre + Vector3::from_fn(|_, _| rng.random_range(-spread..spread));
            let d =
                Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)) + Vector3::new(0.0, 0.0, 1e-3);
            Ecvd::new(p, d).expect("finite edge")
        })
        .collect()
}

fn bench_plan(c: &mut Criterion) {
    let shape = ReachToGraspShape::default();
    let skill = GraspSkill::learn(&reach_to_grasp(&shape), &DmpParams::default()).expect("learns");
    let hand = BarrettHand::default();
    let grasp = Isometry3::from_parts(
        Translation3::new(0.5, 0.1, 0.2),
        UnitQuaternion::from_euler_angles(0.2, std::f64::consts::FRAC_PI_2, 0.0),
    );
    let ecvds = scene(&Point3::from(grasp.translation.vector));
    let clutter: Vec<bool> = (0..ecvds.len()).map(|k| k >= OBJECT_EDGES).collect();
    let request = PlanRequest {
        world_from_hand_start: Isometry3::from_parts(
            shape.start_in_world.coords.into(),
            shape.world_from_hand_start,
        ),
        world_from_hand_grasp: grasp,
        ecvds_in_world: &ecvds,
        clutter: &clutter,
        finger_start: None,
    };
    let params = PlanParams::default();
    // The object's edges as the target's, the workspace's as clutter: every field of the planner.
    c.bench_function("plan_full_grasp_1000_ecvds", |b| {
        b.iter(|| plan(&skill, std::hint::black_box(&request), &params, &hand).expect("plans"))
    });
    // All 1000 as the target's, the workload measured before the planner knew clutter.
    let no_clutter = PlanRequest {
        clutter: &[],
        ..request
    };
    c.bench_function("plan_full_grasp_1000_ecvds_no_clutter", |b| {
        b.iter(|| plan(&skill, std::hint::black_box(&no_clutter), &params, &hand).expect("plans"))
    });
}

criterion_group!(benches, bench_plan);
criterion_main!(benches);
