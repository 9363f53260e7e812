//! Benchmarks of perception: ECVD extraction of a cluttered scene and pose estimation
//! (targets: under 50 ms each).

use std::hint::black_box;

use criterion::{Criterion, criterion_main};
use grasplab::perception::{
    Observation, PoseEstimationParams, estimate_pose, extract, object_model,
};
use grasplab::scene::{SceneLibrary, SceneName};

fn perception(c: &mut Criterion) {
    let scene = SceneLibrary::shipped()
        .load(&SceneName::new("paddle-clutter").expect("valid name"))
        .expect("shipped scene loads")
        .scene;
    c.bench_function("extract paddle-clutter front camera", |b| {
        b.iter(|| extract(black_box(&scene), "front", black_box(3)).expect("camera exists"))
    });
    let model = object_model(scene.target(), scene.ecvd());
    let instance = scene.instance(3);
    let mut observation = Observation::new();
    observation.add_view(&scene, &instance, 0, 3);
    let cloud = observation.cloud_in_world();
    let initial = scene.nominal_instance().world_from_target();
    let params = PoseEstimationParams::default();
    c.bench_function("estimate pose paddle-clutter front camera", |b| {
        b.iter(|| estimate_pose(black_box(&model), black_box(&cloud), &initial, &params))
    });
    c.bench_function("object model paddle", |b| {
        b.iter(|| object_model(black_box(scene.target()), scene.ecvd()))
    });
}

// criterion_group! generates an undocumented public function.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::perception);
}
criterion_main!(group::benches);
