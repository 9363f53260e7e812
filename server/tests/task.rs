//! The simulated grasping task as a learner meets it, through the batch runner of
//! `bench landscape` and `demonstrations grasps`: a good grasp lifts the object, a grasp beside
//! it does not, a reverse check hits clutter standing in the unreactive fingers' path, and a
//! batch of trials is the same on one thread and on two.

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
/// tests lift the box with it); the watering can by its body's rim from above (0.63–0.71 over
/// seeds 1–3).
const GOOD: [(&str, [f64; 6]); 2] = [
    ("wooden-box", [0.0, -0.025, 0.14, 0.0, 0.0, 0.0]),
    ("watering-can", [0.0, -0.025, 0.18, 0.0, 0.0, 0.0]),
];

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

/// Copies the directory tree `from` into `to`.
fn copy_tree(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn a_reverse_check_hits_clutter_standing_where_the_unreactive_fingers_pass() {
    // The box's first demonstrated grasp in `wooden-box-clutter`: the approach without
    // detractors or preshaping sweeps the open fingers through the wine bottle standing in the
    // approach corridor; the reactive reach passes it untouched and still takes the box. With
    // the bottle moved to the far corner of the table the reverse check passes too.
    let grasp = [0.0272, -0.0419, 0.1540, -0.1352, -0.0401, 0.0921];
    let shipped = run(&load("wooden-box-clutter"), grasp, 2);
    assert_eq!(shipped.reverse_hit, Some(true), "{shipped:?}");
    assert!(!shipped.clutter_contact, "{shipped:?}");
    assert!(shipped.reward > 0.4, "{shipped:?}");

    let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&scenes, dir.path());
    let file = dir.path().join("wooden-box-clutter.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let in_corridor = "position = [0.12, -0.14, 0.0]";
    assert!(
        text.contains(in_corridor),
        "the shipped wine bottle's placement changed"
    );
    std::fs::write(
        &file,
        text.replace(in_corridor, "position = [-0.5, 0.3, 0.0]"),
    )
    .unwrap();
    let scene = SceneLibrary::new(dir.path(), None)
        .load(&SceneName::new("wooden-box-clutter").unwrap())
        .unwrap()
        .scene;
    let moved = run(&BatchResources::for_scene(scene).unwrap(), grasp, 2);
    assert_eq!(moved.reverse_hit, Some(false), "{moved:?}");
}
