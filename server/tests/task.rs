//! The simulated grasping task as a learner meets it, through the batch runner of
//! `bench landscape` and `demonstrations grasps`: a good grasp lifts the object, a grasp beside
//! it does not, and a batch of trials is the same on one thread and on two.

use grasplab::scene::{SceneLibrary, SceneName};
use grasplab::session::trial_batch::{BatchResources, TrialJob, TrialSummary, run_batch, run_job};

/// The shipped scene `name`'s batch resources.
fn load(name: &str) -> BatchResources {
    let scene = SceneLibrary::shipped()
        .load(&SceneName::new(name).unwrap())
        .unwrap()
        .scene;
    BatchResources::for_scene(scene).unwrap()
}

/// Runs one trial, which must not fail to observe or plan.
fn run(task: &BatchResources, grasp: [f64; 6], seed: u64) -> TrialSummary {
    let t = run_job(&task.setup(), TrialJob { grasp, seed });
    assert!(t.error.is_none(), "{grasp:?}: {:?}", t.error);
    t
}

/// Good grasps: across the box's width from above, the pinch centred on it (the simulator's own
/// tests lift the box with it).
const GOOD: [(&str, [f64; 6]); 1] = [("wooden-box", [0.0, -0.025, 0.14, 0.0, 0.0, 0.0])];

#[test]
fn a_good_grasp_of_each_object_lifts_it() {
    for (scene, grasp) in GOOD {
        let t = run(&load(scene), grasp, 1);
        assert!(t.lifted, "{scene}: {t:?}");
        assert!(t.reward > 0.3, "{scene}: reward {}", t.reward);
    }
}

#[test]
fn a_grasp_beside_each_object_does_not_lift_it() {
    for (scene, _) in GOOD {
        let task = load(scene);
        // The bounds' corner farthest from the object frame's origin in x and y, palm highest.
        let (lo, hi) = (task.scene.grasp_space().lo(), task.scene.grasp_space().hi());
        let corner = |i: usize| {
            if hi[i].abs() > lo[i].abs() {
                hi[i]
            } else {
                lo[i]
            }
        };
        let grasp = [corner(0), corner(1), hi[2], 0.0, 0.0, 0.0];
        let t = run(&task, grasp, 1);
        assert!(!t.lifted && t.reward == 0.0, "{scene} {grasp:?}: {t:?}");
    }
}

#[test]
fn a_batch_is_the_same_on_one_thread_and_on_two() {
    let task = load("wooden-box");
    let jobs = [
        TrialJob {
            grasp: GOOD[0].1,
            seed: 2,
        },
        TrialJob {
            grasp: [0.03, -0.02, 0.15, 0.1, 0.0, 0.2],
            seed: 3,
        },
    ];
    let strip = |mut v: Vec<TrialSummary>| {
        for t in &mut v {
            t.wall_time = 0.0;
        }
        v
    };
    let one = strip(run_batch(&task.setup(), &jobs, 1, &|_| {}));
    let two = strip(run_batch(&task.setup(), &jobs, 2, &|_| {}));
    assert_eq!(one, two);
    assert_eq!(one[0].job, jobs[0]);
}
