//! `bench grasp`'s library part end to end on the simulated robot: one short session in the
//! cluttered wooden-box scene yields the table, the trial CSV and Figure 12 as PNG and SVG, and
//! the same runs read back from the store.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use grasplab::lab::{Demonstrations, Learners};
use grasplab::scene::SceneLibrary;
use grasplab::session::grasp_benchmark::{
    BenchmarkParams, ObjectPlan, from_store, read_oracle, run, write_outputs,
};
use grasplab::session::{BackendFactory, LearnerOptions, Sessions};
use grasplab::store::Store;

#[test]
fn one_short_run_writes_the_table_the_trials_and_figure_12() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("lab-data");
    std::fs::create_dir_all(&data).unwrap();
    let store = Arc::new(Store::open(&data).unwrap());
    let learners = Arc::new(Learners::load(store.clone()).unwrap());
    let scenes = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let sessions = Sessions::load(
        store.clone(),
        learners.clone(),
        Arc::new(Demonstrations::load(store.clone()).unwrap()),
        Arc::new(SceneLibrary::new(scenes, Some(&data))),
        Arc::new(BackendFactory::default()),
    )
    .unwrap();
    let plan = ObjectPlan::new("wooden-box", true, Some(1), Some(2));
    let params = BenchmarkParams {
        objects: vec![plan.clone()],
        threads: 2,
        seed: 5,
        // Not the sessions' defaults (0.5, 0.2): the run, its read-back and the report say so.
        learner: LearnerOptions {
            signal_std: Some(0.6),
            noise_std: Some(0.25),
            kernel_widths: None,
        },
    };
    let seen = AtomicUsize::new(0);
    let mut result = run(&sessions, &params, &|p, _| {
        assert_eq!(p.scene, "wooden-box-clutter");
        seen.fetch_add(1, Ordering::SeqCst);
    })
    .unwrap();
    assert_eq!(seen.load(Ordering::SeqCst), 2, "a callback per trial");
    let runs = &result.objects[0].runs;
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].seed, 5);
    assert_eq!(runs[0].trials.len(), 2);
    assert!(
        runs[0].trials.iter().all(|t| t.reverse_check_hit.is_some()),
        "a clutter scene reverse-checks every trial"
    );
    assert_eq!(sessions.len(), 1, "the run is an ordinary hosted session");
    assert_eq!((runs[0].signal_std, runs[0].noise_std), (0.6, 0.25));
    let session = &sessions.list()[0];
    let learner = learners.view(&session.learner).unwrap().record.params;
    assert_eq!((learner.signal_std, learner.noise_std), (0.6, 0.25));
    let rebuilt = from_store(&store, &params).unwrap();
    assert!(rebuilt.rebuilt);
    let back = &rebuilt.objects[0].runs[0];
    assert_eq!(
        back.trials, runs[0].trials,
        "--report-only reads back the committed trials"
    );
    assert_eq!(
        (back.signal_std, back.noise_std),
        (0.6, 0.25),
        "and the settings of their learner"
    );

    let oracles = dir.path().join("landscapes");
    std::fs::create_dir_all(oracles.join("wooden-box")).unwrap();
    std::fs::write(
        oracles.join("wooden-box/reevaluated.csv"),
        "rank,index,x,y,z,rx,ry,rz,first_reward,mean,std,lifts\n1,0,0,0,0,0,0,0,0.5,0.5000,0.1000,10\n",
    )
    .unwrap();
    result.objects[0].oracle = read_oracle(&oracles, &plan).unwrap();
    assert_eq!(result.objects[0].oracle.as_ref().unwrap().mean, 0.5);

    let out = dir.path().join("out");
    let written = write_outputs(&result, &out).unwrap();
    assert_eq!(written.len(), 4);
    let md = std::fs::read_to_string(out.join("grasp-bench.md")).unwrap();
    for text in [
        "## wooden-box (1 × 2 trials, scene wooden-box-clutter)",
        "| run (seed) | first 10 | last 10 | converged from (first) |",
        "| 5 |",
        "| mean |",
        "0.500",
        "wooden-box/reevaluated.csv",
        "learner σ_a 0.6, σ_s 0.25",
    ] {
        assert!(md.contains(text), "no {text:?} in\n{md}");
    }
    let last = result.objects[0].runs[0].figures().last;
    assert!(
        md.contains(&format!("{:.0} %", 100.0 * last / 0.5)),
        "last 10 / oracle in\n{md}"
    );
    let csv = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        3,
        "a header and a row per trial:\n{csv}"
    );
    let svg = std::fs::read_to_string(out.join("figure12.svg")).unwrap();
    assert!(svg.contains("Trial") && svg.contains("wooden-box-clutter"));
    assert!(
        svg.contains("σ_a = 0.6"),
        "the far-merit line at the runs' σ_a"
    );
    let png = std::fs::read(out.join("figure12.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 10_000,
        "{} bytes",
        png.len()
    );
}
