//! Tests of sessions on the dummy robot: the loop commits, tells and reports every trial, runs
//! are one at a time and stop on request, and everything survives a reload.

use std::sync::Arc;
use std::time::{Duration, Instant};

use super::*;
use crate::lab::{Demonstrations, Learners};
use crate::robot::{DummyRobot, Robot, RobotError};
use crate::scene::{Scene, SceneLibrary};
use crate::store::Store;

/// Dummy robots whose reward sites are the scene's demonstrated grasps; with `operator_judged`,
/// robots that measure no reward, as a driver whose operator judges every trial.
struct DummyFactory {
    operator_judged: bool,
}

impl RobotFactory for DummyFactory {
    fn build(
        &self,
        _backend: Backend,
        _settings: &SessionSettings,
        scene: &Scene,
        seed: u64,
    ) -> Result<Box<dyn Robot>, RobotError> {
        let sites =
            scene_demonstrated_grasps(scene).map_err(|e| RobotError::Backend(e.to_string()))?;
        let robot = DummyRobot::new(scene.clone(), &sites, 0.03, seed);
        Ok(if self.operator_judged {
            Box::new(OperatorJudged(robot))
        } else {
            Box::new(robot)
        })
    }
}

fn lab(store: &Arc<Store>) -> (Arc<Learners>, Sessions) {
    lab_of(store, false)
}

/// A lab whose sessions' robots leave every reward to the operator.
fn operator_lab(store: &Arc<Store>) -> (Arc<Learners>, Sessions) {
    lab_of(store, true)
}

fn lab_of(store: &Arc<Store>, operator_judged: bool) -> (Arc<Learners>, Sessions) {
    let learners = Arc::new(Learners::load(store.clone()).unwrap());
    let sessions = Sessions::load(
        store.clone(),
        learners.clone(),
        Arc::new(Demonstrations::load(store.clone()).unwrap()),
        Arc::new(SceneLibrary::shipped()),
        Arc::new(DummyFactory { operator_judged }),
    )
    .unwrap();
    (learners, sessions)
}

fn spec(scene: &str) -> SessionSpec {
    SessionSpec {
        scene: scene.into(),
        backend: Backend::Sim,
        seed: 3,
        settings: SessionSettings {
            learner: LearnerOptions::default(),
            use_demonstrations: true,
            demonstration: None,
            driver: None,
            limits: ArmLimits::Simulator,
        },
    }
}

fn wait_until_idle(session: &GraspSession, run: &RunId) -> RunView {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let view = session.run(run).unwrap();
        if view.state != RunState::Running {
            return view;
        }
        assert!(Instant::now() < deadline, "the run did not end: {view:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn trials_are_told_committed_and_reported_and_survive_a_reload() {
    let dir = tempfile::tempdir().unwrap();
    let store = Arc::new(Store::open(dir.path()).unwrap());
    let (id, learner, prior) = {
        let (learners, sessions) = lab(&store);
        let session = sessions.create(spec("wooden-box")).unwrap();
        let learner = session.learner().clone();
        let prior = learners.view(&learner).unwrap().observations.len();
        assert!(prior > 0, "the demonstrated grasps are the prior data");
        let mut events = session.subscribe();
        let rrd = session.view().recording.expect("a file store records");
        assert!(rrd.starts_with(dir.path().join(RECORDINGS_DIR)));
        let before = std::fs::metadata(&rrd).unwrap().len();
        let first = session.run_one().unwrap();
        let second = session.run_one().unwrap();
        assert!(
            std::fs::metadata(&rrd).unwrap().len() > before,
            "trials are recorded"
        );
        assert_eq!((first.n, second.n), (1, 2));
        assert_eq!(first.seed, trial_seed(3, 1));
        assert!(session.scene().grasp_space().contains(&first.grasp));
        let told = learners.view(&learner).unwrap();
        assert_eq!(told.observations.len(), prior + 2);
        assert_eq!(told.observations[prior].x, first.grasp.to_vec());
        assert_eq!(told.observations[prior].reward, first.reward);
        assert_eq!(first.observation_seq, prior as i64);
        let kinds: Vec<&str> = std::iter::from_fn(|| events.try_recv().ok())
            .map(|e| match e {
                SessionEvent::TrialStarted { .. } => "started",
                SessionEvent::LearnerUpdated { .. } => "learner",
                SessionEvent::TrialFinished { .. } => "finished",
                _ => "other",
            })
            .collect();
        assert_eq!(
            kinds,
            [
                "started", "learner", "finished", "started", "learner", "finished"
            ]
        );
        (session.id().clone(), learner, prior)
    };
    let (learners, sessions) = lab(&store);
    let session = sessions.get(&id).unwrap();
    assert_eq!(session.view().trials, 2);
    assert_eq!(
        learners.view(&learner).unwrap().observations.len(),
        prior + 2
    );
    let listed = session.trials(0, 10).unwrap();
    assert_eq!(listed.iter().map(|t| t.n).collect::<Vec<_>>(), [1, 2]);
    let (detail, trajectories) = session.trial_detail(2).unwrap();
    assert_eq!(detail, listed[1]);
    assert!(!trajectories.planned.times.is_empty());
    assert_eq!(
        trajectories.planned.times.len(),
        trajectories.planned.positions_in_world.len()
    );
    assert!(trajectories.unreactive.is_some());
    assert!(matches!(
        session.trial_detail(3),
        Err(SessionError::NotFound(_))
    ));
    assert_eq!(session.run_one().unwrap().n, 3, "numbering continues");
    let outside = UploadedGrasp {
        params: [9.0; 6],
        reward: None,
    };
    let measure = UploadedGrasp {
        params: listed[0].grasp,
        reward: None,
    };
    assert!(matches!(
        session.add_grasps(&[measure, outside]),
        Err(SessionError::Invalid(_))
    ));
    assert_eq!(session.view().trials, 3, "a refused upload runs nothing");
    let upload = session.add_grasps(&[measure]).unwrap();
    assert_eq!(upload.told, 0);
    let measured = &upload.trials[0];
    assert_eq!(
        (measured.n, measured.uploaded, measured.grasp),
        (4, true, measure.params)
    );
    let observations = learners.view(&learner).unwrap().observations;
    assert_eq!(observations.len(), prior + 4);
    assert_eq!(observations[prior + 3].reward, measured.reward);
}

#[test]
fn one_run_at_a_time_and_a_stop_ends_it_after_a_trial() {
    let store = Arc::new(Store::in_memory().unwrap());
    let (_, sessions) = lab(&store);
    let session = sessions.create(spec("wooden-box")).unwrap();
    let run = session.start_run(1000).unwrap();
    assert!(matches!(session.start_run(1), Err(SessionError::Busy(_))));
    assert!(matches!(session.run_one(), Err(SessionError::Busy(_))));
    assert!(matches!(
        sessions.delete(session.id()),
        Err(SessionError::Busy(_))
    ));
    while session.run(&run.id).unwrap().completed < 2 {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(session.stop_run(&run.id).unwrap().stop_requested);
    let ended = wait_until_idle(&session, &run.id);
    assert_eq!(ended.state, RunState::Stopped);
    assert!((2..1000).contains(&ended.completed), "{ended:?}");
    assert_eq!(
        store.run_trial_count(run.id.as_str()).unwrap(),
        ended.completed
    );
    assert_eq!(
        store.runs(session.id().as_str()).unwrap()[0].state,
        "stopped"
    );
    assert_eq!(session.view().active_run, None);
    let again = session.start_run(1).unwrap();
    assert_eq!(
        wait_until_idle(&session, &again.id).state,
        RunState::Finished
    );
    assert!(matches!(
        session.start_run(0),
        Err(SessionError::Invalid(_))
    ));
    sessions.delete(session.id()).unwrap();
    assert!(sessions.is_empty());
    assert_eq!(store.trial_count(session.id().as_str()).unwrap(), 0);
}

#[test]
fn refused_sessions_leave_nothing_behind() {
    let store = Arc::new(Store::in_memory().unwrap());
    let (learners, sessions) = lab(&store);
    assert!(matches!(
        sessions.create(spec("no-such-scene")),
        Err(SessionError::Invalid(_))
    ));
    let mut bad = spec("wooden-box");
    bad.settings.learner.kernel_widths = Some(vec![0.1]);
    assert!(matches!(
        sessions.create(bad),
        Err(SessionError::Invalid(_))
    ));
    assert!(sessions.is_empty());
    assert!(learners.is_empty());
    assert!(store.sessions().unwrap().is_empty());
}

#[test]
fn a_session_reaches_with_its_uploaded_demonstration_after_a_reload_too() {
    use crate::motion::formats;
    use crate::motion::generator::{ReachToGraspShape, reach_to_grasp};
    let store = Arc::new(Store::in_memory().unwrap());
    // A slower reach than the scene's, so that its skill differs from the scene's.
    let slow = ReachToGraspShape {
        movement: 1.6,
        ..ReachToGraspShape::default()
    };
    let csv = formats::to_csv(&reach_to_grasp(&slow), "a slower reach");
    let (demo, uploaded) = Demonstrations::load(store.clone())
        .unwrap()
        .upload("slow.csv", csv.into_bytes())
        .unwrap();
    let id = {
        let (_, sessions) = lab(&store);
        let plain = sessions.create(spec("wooden-box")).unwrap();
        let mut with_demo = spec("wooden-box");
        with_demo.settings.demonstration = Some(demo.to_string());
        let session = sessions.create(with_demo).unwrap();
        assert_eq!(*session.skill(), *uploaded.skill);
        assert_ne!(*plain.skill(), *uploaded.skill);
        assert_eq!(
            session.view().settings.demonstration.as_deref(),
            Some(demo.as_str())
        );
        session.run_one().unwrap();
        session.id().clone()
    };
    let (_, sessions) = lab(&store);
    let session = sessions.get(&id).unwrap();
    assert_eq!(*session.skill(), *uploaded.skill);
    assert_eq!(session.view().trials, 1);
}

#[test]
fn a_session_naming_an_unknown_demonstration_is_refused_and_leaves_nothing() {
    let store = Arc::new(Store::in_memory().unwrap());
    let (learners, sessions) = lab(&store);
    for id in ["no-such-demo", "not an id!"] {
        let mut bad = spec("wooden-box");
        bad.settings.demonstration = Some(id.into());
        let Err(err) = sessions.create(bad) else {
            panic!("a session naming demonstration {id:?} was created");
        };
        assert!(
            matches!(&err, SessionError::Invalid(m) if m.starts_with("demonstration: ")),
            "{err}"
        );
    }
    assert!(sessions.is_empty());
    assert!(learners.is_empty());
    assert!(store.sessions().unwrap().is_empty());
}

#[test]
fn a_session_in_a_clutter_scene_carries_its_objects_measured_oracle() {
    let store = Arc::new(Store::in_memory().unwrap());
    let learners = Arc::new(Learners::load(store.clone()).unwrap());
    let oracles = SceneLibrary::shipped_oracle_dir();
    let sessions = Sessions::load(
        store.clone(),
        learners,
        Arc::new(Demonstrations::load(store.clone()).unwrap()),
        Arc::new(SceneLibrary::shipped().with_oracle_dir(&oracles)),
        Arc::new(DummyFactory {
            operator_judged: false,
        }),
    )
    .unwrap();
    let clutter = sessions.create(spec("wooden-box-clutter")).unwrap();
    let expected = crate::scene::read_oracle(&oracles, &["wooden-box-clutter", "wooden-box"])
        .unwrap()
        .expect("the box's landscape report is shipped");
    assert_eq!(clutter.view().oracle, Some(expected));
    assert!(clutter.view().oracle.unwrap().mean > 0.5);
}

/// A dummy robot that measures no reward.
struct OperatorJudged(DummyRobot);

impl Robot for OperatorJudged {
    fn kind(&self) -> crate::robot::RobotKind {
        self.0.kind()
    }

    fn world_from_hand_rest(&self) -> nalgebra::Isometry3<f64> {
        self.0.world_from_hand_rest()
    }

    fn observe(&self) -> Result<crate::robot::SceneObservation, RobotError> {
        self.0.observe()
    }

    fn execute(
        &self,
        attempt: &crate::robot::GraspAttempt,
    ) -> Result<crate::robot::TrialOutcome, RobotError> {
        let mut outcome = self.0.execute(attempt)?;
        outcome.reward = 0.0;
        outcome.awaits_operator = true;
        Ok(outcome)
    }

    fn reset(&self, seed: u64) -> Result<(), RobotError> {
        self.0.reset(seed)
    }
}

#[test]
fn a_trial_without_a_measured_reward_waits_for_the_operators_and_only_then_tells_the_learner() {
    let dir = tempfile::tempdir().unwrap();
    let store = Arc::new(Store::open(dir.path()).unwrap());
    let (id, learner, prior) = {
        let (learners, sessions) = operator_lab(&store);
        let session = sessions.create(spec("wooden-box")).unwrap();
        let learner = session.learner().clone();
        let prior = learners.view(&learner).unwrap().observations.len();
        let mut events = session.subscribe();
        let first = session.run_one().unwrap();
        assert!(first.awaiting_reward, "{first:?}");
        assert_eq!((first.n, first.reward, first.observation_seq), (1, 0.0, -1));
        assert_eq!(session.view().awaiting_reward, Some(1));
        assert_eq!(learners.view(&learner).unwrap().observations.len(), prior);
        assert!(matches!(
            events.try_recv(),
            Ok(SessionEvent::TrialStarted { n: 1, .. })
        ));
        assert!(matches!(
            events.try_recv(),
            Ok(SessionEvent::TrialAwaitingReward { trial, .. }) if trial.n == 1
        ));
        // Nothing else starts while it waits, and nothing is changed by being refused.
        assert!(matches!(session.run_one(), Err(SessionError::Busy(_))));
        assert!(matches!(session.start_run(2), Err(SessionError::Busy(_))));
        for bad in [f64::NAN, -0.1, 1.5, f64::INFINITY] {
            assert!(matches!(
                session.enter_reward(1, bad),
                Err(SessionError::Invalid(_))
            ));
        }
        assert!(matches!(
            session.enter_reward(2, 0.5),
            Err(SessionError::NotFound(_))
        ));
        assert!(matches!(
            session.enter_reward(0, 0.5),
            Err(SessionError::NotFound(_))
        ));
        assert_eq!(session.view().trials, 1);
        assert_eq!(learners.view(&learner).unwrap().observations.len(), prior);
        (session.id().clone(), learner, prior)
    };
    // A restart keeps the trial waiting.
    let (learners, sessions) = operator_lab(&store);
    let session = sessions.get(&id).unwrap();
    assert_eq!(session.view().awaiting_reward, Some(1));
    assert!(session.trials(0, 1).unwrap()[0].awaiting_reward);
    let mut events = session.subscribe();
    let done = session.enter_reward(1, 0.75).unwrap();
    assert_eq!((done.reward, done.awaiting_reward), (0.75, false));
    assert!(done.reward_entered_at.is_some());
    assert_eq!(done.observation_seq, prior as i64);
    let told = learners.view(&learner).unwrap().observations;
    assert_eq!(told.len(), prior + 1);
    assert_eq!(
        (told[prior].x.clone(), told[prior].reward),
        (done.grasp.to_vec(), 0.75)
    );
    assert!(matches!(
        events.try_recv(),
        Ok(SessionEvent::TrialFinished { trial, .. }) if trial.reward == 0.75
    ));
    assert_eq!(
        session.trials(0, 1).unwrap()[0],
        done,
        "committed as answered"
    );
    assert_eq!(session.view().awaiting_reward, None);
    // Once is enough: a second reward is refused and changes nothing.
    assert!(matches!(
        session.enter_reward(1, 0.25),
        Err(SessionError::Conflict(_))
    ));
    assert_eq!(
        learners.view(&learner).unwrap().observations.len(),
        prior + 1
    );
    assert_eq!(session.trials(0, 1).unwrap()[0].reward, 0.75);
}

#[test]
fn an_operators_reward_the_learner_heard_before_a_crash_is_not_told_twice() {
    let dir = tempfile::tempdir().unwrap();
    let store = Arc::new(Store::open(dir.path()).unwrap());
    let (id, learner, prior, grasp) = {
        let (learners, sessions) = operator_lab(&store);
        let session = sessions.create(spec("wooden-box")).unwrap();
        let learner = session.learner().clone();
        let prior = learners.view(&learner).unwrap().observations.len();
        let first = session.run_one().unwrap();
        assert!(first.awaiting_reward);
        // The first entry's tell, committed; the server dies before the trial's update.
        learners.tell(&learner, &first.grasp, 0.75).unwrap();
        (session.id().clone(), learner, prior, first.grasp)
    };
    let (learners, sessions) = operator_lab(&store);
    let session = sessions.get(&id).unwrap();
    assert_eq!(session.view().awaiting_reward, Some(1));
    // The operator enters it again, with another value: the learner's stands, told once.
    let done = session.enter_reward(1, 0.5).unwrap();
    assert_eq!((done.reward, done.awaiting_reward), (0.75, false));
    assert_eq!(done.observation_seq, prior as i64);
    let told = learners.view(&learner).unwrap().observations;
    assert_eq!(told.len(), prior + 1, "told once");
    assert_eq!(
        (told[prior].x.clone(), told[prior].reward),
        (grasp.to_vec(), 0.75)
    );
    assert_eq!(session.trials(0, 1).unwrap()[0], done);
    // A later trial of the same session is told as usual.
    let second = session.run_one().unwrap();
    session.enter_reward(second.n, 0.25).unwrap();
    assert_eq!(
        learners.view(&learner).unwrap().observations.len(),
        prior + 2
    );
}

#[test]
fn uploaded_grasps_after_one_that_awaits_the_operators_reward_are_listed_not_run() {
    let dir = tempfile::tempdir().unwrap();
    let store = Arc::new(Store::open(dir.path()).unwrap());
    let (learners, sessions) = operator_lab(&store);
    let session = sessions.create(spec("wooden-box")).unwrap();
    let prior = learners.view(session.learner()).unwrap().observations.len();
    let grasp = |x: f64, reward| UploadedGrasp {
        params: [x, -0.02, 0.14, 0.0, 0.0, 0.0],
        reward,
    };
    let upload = session
        .add_grasps(&[grasp(0.0, None), grasp(0.01, Some(0.5)), grasp(0.02, None)])
        .unwrap();
    assert_eq!(upload.told, 1);
    assert_eq!(upload.trials.len(), 1);
    assert!(upload.trials[0].awaiting_reward && upload.trials[0].uploaded);
    assert_eq!(upload.not_run, vec![2]);
    assert_eq!(session.view().trials, 1);
    assert_eq!(
        learners.view(session.learner()).unwrap().observations.len(),
        prior + 1
    );
    // Once the reward is in, the grasp left over runs.
    session.enter_reward(1, 0.4).unwrap();
    let again = session.add_grasps(&[grasp(0.02, None)]).unwrap();
    assert_eq!((again.trials.len(), again.not_run.len()), (1, 0));
}

#[test]
fn a_run_waits_for_each_operators_reward_and_a_stop_while_it_waits_ends_it() {
    let store = Arc::new(Store::in_memory().unwrap());
    let (_, sessions) = operator_lab(&store);
    let session = sessions.create(spec("wooden-box")).unwrap();
    let run = session.start_run(3).unwrap();
    let waiting_for = |n: u32| {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let view = session.run(&run.id).unwrap();
            if view.awaiting_reward == Some(n) {
                return view;
            }
            assert!(Instant::now() < deadline, "never waited for {n}: {view:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    };
    let view = waiting_for(1);
    assert_eq!((view.state, view.completed), (RunState::Running, 1));
    session.enter_reward(1, 1.0).unwrap();
    waiting_for(2);
    session.stop_run(&run.id).unwrap();
    let ended = wait_until_idle(&session, &run.id);
    assert_eq!((ended.state, ended.completed), (RunState::Stopped, 2));
    assert_eq!(ended.awaiting_reward, None);
    // The trial keeps waiting after its run ended, and its reward can still be entered.
    assert_eq!(session.view().awaiting_reward, Some(2));
    assert_eq!(session.enter_reward(2, 0.0).unwrap().reward, 0.0);
    assert!(matches!(
        session.enter_reward(1, 0.5),
        Err(SessionError::Conflict(_))
    ));
}
