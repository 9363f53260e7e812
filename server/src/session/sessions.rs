//! The hosted sessions: created, listed, deleted by id, and rebuilt from the store at start-up
//! (runs cut off by a crash are marked interrupted first).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, RwLock};

use super::attempt::load_scene_skill;
use super::error::SessionError;
use super::grasp_session::{GraspSession, SessionParts, SessionView, stored_runs};
use super::prior::{prior_observations, scene_demonstrated_grasps};
use super::robot_factory::{ArmLimits, Backend, RobotFactory};
use super::spec::{
    SESSION_NOISE_STD, SESSION_SIGNAL_STD, SessionId, SessionSettings, SessionSpec, trial_seed,
};
use crate::lab::{CreateLearner, DemonstrationId, Demonstrations, LabError, LearnerId, Learners};
use crate::motion::GraspSkill;
use crate::scene::{Scene, SceneLibrary, SceneName};
use crate::store::{SessionRecord, Store, now_rfc3339};
use crate::telemetry::{RecordingSinks, SessionRecording};

/// What an emergency stop reached.
#[derive(Debug, Clone)]
pub struct EmergencyStop {
    /// Every run that was active, with `stop_requested` set, by session.
    pub runs: Vec<(SessionId, super::grasp_session::RunView)>,
    /// Every connected driver and when its `stopped` came back.
    pub drivers: Vec<crate::robot::remote::StopReport>,
    /// How long the whole stop took, s.
    pub elapsed: f64,
}

/// Every hosted session.
pub struct Sessions {
    store: Arc<Store>,
    learners: Arc<Learners>,
    /// The uploaded demonstrations a session may reach with instead of its scene's.
    demonstrations: Arc<Demonstrations>,
    scenes: Arc<SceneLibrary>,
    factory: Arc<dyn RobotFactory>,
    hosted: RwLock<BTreeMap<SessionId, Arc<GraspSession>>>,
    /// Where session recordings go: `recordings/` in the store's data directory (none for an
    /// in-memory store).
    recordings: Option<PathBuf>,
    /// What every session recording streams to besides its file.
    sinks: RecordingSinks,
}

/// The directory of session recordings inside the data directory.
pub const RECORDINGS_DIR: &str = "recordings";

impl Sessions {
    /// Marks the runs a crash cut off as interrupted, then rebuilds every stored session (its
    /// scene, skill and a fresh robot from `factory`). A session whose scene can no longer be
    /// loaded stays in the store and is logged, not hosted. Recordings go to their files only.
    pub fn load(
        store: Arc<Store>,
        learners: Arc<Learners>,
        demonstrations: Arc<Demonstrations>,
        scenes: Arc<SceneLibrary>,
        factory: Arc<dyn RobotFactory>,
    ) -> Result<Self, SessionError> {
        Self::load_with_sinks(
            store,
            learners,
            demonstrations,
            scenes,
            factory,
            RecordingSinks::default(),
        )
    }

    /// Like [`load`](Self::load), every session recording (the rebuilt ones too) also streaming
    /// to `sinks`.
    pub fn load_with_sinks(
        store: Arc<Store>,
        learners: Arc<Learners>,
        demonstrations: Arc<Demonstrations>,
        scenes: Arc<SceneLibrary>,
        factory: Arc<dyn RobotFactory>,
        sinks: RecordingSinks,
    ) -> Result<Self, SessionError> {
        let interrupted = store.interrupt_running_runs(&now_rfc3339())?;
        if interrupted > 0 {
            tracing::warn!(
                interrupted,
                "runs cut off by the last shutdown marked interrupted"
            );
        }
        let sessions = Self {
            store: store.clone(),
            learners,
            demonstrations,
            scenes,
            factory,
            hosted: RwLock::new(BTreeMap::new()),
            recordings: store.data_dir().map(|d| d.join(RECORDINGS_DIR)),
            sinks,
        };
        for record in store.sessions()? {
            let id = record.id.clone();
            match sessions.rebuild(record) {
                Ok(session) => {
                    write(&sessions.hosted).insert(session.id().clone(), Arc::new(session));
                }
                Err(e) => tracing::error!(session = %id, "stored session not hosted: {e}"),
            }
        }
        Ok(sessions)
    }

    fn rebuild(&self, record: SessionRecord) -> Result<GraspSession, SessionError> {
        let backend = Backend::parse(&record.backend)
            .ok_or_else(|| SessionError::Setup(format!("unknown backend {:?}", record.backend)))?;
        let settings: SessionSettings = serde_json::from_str(&record.settings)
            .map_err(|e| SessionError::Setup(format!("stored settings are corrupt: {e}")))?;
        let scene = self.scene(&record.scene)?;
        let skill = self
            .skill(&scene, &settings)
            .map_err(|e| SessionError::Setup(e.to_string()))?;
        let robot = self
            .factory
            .build(backend, &settings, &scene, trial_seed(record.seed, 1))
            .map_err(|e| SessionError::Setup(e.to_string()))?;
        let committed = self.store.trial_count(&record.id)?;
        let parts = SessionParts {
            recording: self.recording(&record, &scene, robot.as_ref()),
            oracle: self.oracle(&record.scene),
            awaiting: awaiting_trial(&self.store, &record.id, committed)?,
            committed,
            runs: stored_runs(&self.store, &record.id)?,
            record,
            backend,
            settings,
            scene,
            skill,
            robot,
        };
        Ok(GraspSession::new(
            parts,
            self.store.clone(),
            self.learners.clone(),
        ))
    }

    /// Opens the session's recording; one that cannot be opened is logged and the session runs
    /// without it.
    fn recording(
        &self,
        record: &SessionRecord,
        scene: &Scene,
        robot: &dyn crate::robot::Robot,
    ) -> Option<SessionRecording> {
        let dir = self.recordings.as_ref()?;
        SessionRecording::create(
            dir,
            &record.id,
            &record.scene,
            scene,
            robot.robot_model(),
            &self.sinks,
        )
        .map_err(|e| tracing::warn!(session = %record.id, "no recording: {e:#}"))
        .ok()
    }

    /// The skill a session with `settings` reaches with: the uploaded demonstration's when it
    /// names one, else the one learned from the scene's motion demonstration.
    fn skill(&self, scene: &Scene, settings: &SessionSettings) -> Result<GraspSkill, SessionError> {
        match &settings.demonstration {
            Some(id) => {
                let id = DemonstrationId::parse(id)
                    .map_err(|e| SessionError::Invalid(format!("demonstration: {e}")))?;
                let view = self
                    .demonstrations
                    .view(&id)
                    .map_err(|e| SessionError::Invalid(format!("demonstration: {e}")))?;
                Ok(view.skill.as_ref().clone())
            }
            None => load_scene_skill(scene).map_err(|e| SessionError::Invalid(e.to_string())),
        }
    }

    /// The measured oracle of scene `name`, when the library knows one.
    fn oracle(&self, name: &str) -> Option<crate::scene::Oracle> {
        self.scenes.oracle(&SceneName::new(name).ok()?)
    }

    fn scene(&self, name: &str) -> Result<Scene, SessionError> {
        let parsed =
            SceneName::new(name).map_err(|e| SessionError::Invalid(format!("scene: {e}")))?;
        Ok(self
            .scenes
            .load(&parsed)
            .map_err(|e| SessionError::Invalid(format!("scene: {e}")))?
            .scene)
    }

    /// Validates the spec, builds the session's robot and skill, creates its learner (the
    /// scene's grasp space as bounds, the demonstrated grasps as prior data with fitted widths
    /// unless disabled or overridden) and stores the session.
    pub fn create(&self, spec: SessionSpec) -> Result<Arc<GraspSession>, SessionError> {
        if spec.seed > i64::MAX as u64 {
            return Err(SessionError::Invalid(format!(
                "seed: {} exceeds {}",
                spec.seed,
                i64::MAX
            )));
        }
        match (spec.backend, &spec.settings.driver) {
            (Backend::Remote, None) => {
                return Err(SessionError::Invalid(
                    "driver: a remote session needs its driver's URL, ws://HOST:PORT".into(),
                ));
            }
            (Backend::Sim, Some(_)) => {
                return Err(SessionError::Invalid(
                    "driver: only a remote session has a driver".into(),
                ));
            }
            (Backend::Remote, Some(url)) => {
                crate::robot::remote::check_driver_url(url).map_err(SessionError::Invalid)?
            }
            (Backend::Sim, None) => {}
        }
        if spec.backend == Backend::Remote && spec.settings.limits != ArmLimits::Simulator {
            return Err(SessionError::Invalid(
                "limits: a remote robot is held to the limits its driver declares in its hello"
                    .into(),
            ));
        }
        let scene = self.scene(&spec.scene)?;
        let skill = self.skill(&scene, &spec.settings).map_err(|e| match e {
            SessionError::Invalid(m) if spec.settings.demonstration.is_none() => {
                SessionError::Invalid(format!("scene {}: {m}", spec.scene))
            }
            other => other,
        })?;
        let robot = self
            .factory
            .build(
                spec.backend,
                &spec.settings,
                &scene,
                trial_seed(spec.seed, 1),
            )
            .map_err(|e| SessionError::Setup(e.to_string()))?;
        let prior = if spec.settings.use_demonstrations {
            let grasps = scene_demonstrated_grasps(&scene)
                .map_err(|e| SessionError::Invalid(format!("scene {}: {e}", spec.scene)))?;
            prior_observations(&scene, &grasps)
                .map_err(|e| SessionError::Invalid(format!("scene {}: {e}", spec.scene)))?
        } else {
            Vec::new()
        };
        let space = scene.grasp_space();
        let options = &spec.settings.learner;
        let learner = CreateLearner {
            bounds: space
                .lo()
                .iter()
                .zip(space.hi())
                .map(|(&lo, hi)| [lo, hi])
                .collect(),
            signal_std: Some(options.signal_std.unwrap_or(SESSION_SIGNAL_STD)),
            noise_std: Some(options.noise_std.unwrap_or(SESSION_NOISE_STD)),
            kernel_widths: options.kernel_widths.clone(),
            fit_widths: options.kernel_widths.is_none() && !prior.is_empty(),
            initial: prior,
        };
        let (learner_id, _) = self.learners.create(learner).map_err(|e| match e {
            LabError::Invalid(inner) => SessionError::Invalid(format!("learner: {inner}")),
            other => SessionError::Lab(other),
        })?;
        let record = SessionRecord {
            id: SessionId::random().to_string(),
            created_at: now_rfc3339(),
            scene: spec.scene.clone(),
            backend: spec.backend.as_str().into(),
            seed: spec.seed,
            learner_id: learner_id.to_string(),
            settings: serde_json::to_string(&spec.settings).expect("plain data serialises"),
        };
        if let Err(e) = self.store.insert_session(&record) {
            // Nothing was acknowledged: take the learner back so no orphan remains.
            let _ = self.learners.delete(&learner_id);
            return Err(e.into());
        }
        let recording = self.recording(&record, &scene, robot.as_ref());
        let session = Arc::new(GraspSession::new(
            SessionParts {
                recording,
                oracle: self.oracle(&record.scene),
                record,
                backend: spec.backend,
                settings: spec.settings,
                scene,
                skill,
                robot,
                committed: 0,
                awaiting: None,
                runs: Vec::new(),
            },
            self.store.clone(),
            self.learners.clone(),
        ));
        write(&self.hosted).insert(session.id().clone(), session.clone());
        tracing::info!(session = %session.id(), learner = %learner_id, scene = %spec.scene, "session created");
        Ok(session)
    }

    /// One session.
    pub fn get(&self, id: &SessionId) -> Result<Arc<GraspSession>, SessionError> {
        read(&self.hosted)
            .get(id)
            .cloned()
            .ok_or_else(|| SessionError::NotFound(format!("no session with id {:?}", id.as_str())))
    }

    /// The emergency stop: every active run of every session asked to stop after its current
    /// trial, and `stop` to every connected driver (each arm stops at once; a remote trial in
    /// progress fails with the reason). Waits up to `wait` for the drivers' answers.
    pub fn emergency_stop(&self, wait: std::time::Duration) -> EmergencyStop {
        let started = std::time::Instant::now();
        // The runs' stop flags first (microseconds): a run whose trial the driver's stop
        // interrupts then ends at once instead of starting another.
        let mut runs = Vec::new();
        for view in self.list() {
            let Some(run) = view.active_run else { continue };
            let Ok(session) = self.get(&view.id) else {
                continue;
            };
            if let Ok(run) = session.stop_run(&run) {
                runs.push((view.id.clone(), run));
            }
        }
        let drivers = self.factory.emergency_stop("emergency stop", wait);
        EmergencyStop {
            runs,
            drivers,
            elapsed: started.elapsed().as_secs_f64(),
        }
    }

    /// Every session, oldest first.
    pub fn list(&self) -> Vec<SessionView> {
        let all: Vec<_> = read(&self.hosted).values().cloned().collect();
        let mut views: Vec<SessionView> = all.iter().map(|s| s.view()).collect();
        views.sort_by(|a, b| a.created_at.cmp(&b.created_at));
        views
    }

    /// Number of hosted sessions.
    pub fn len(&self) -> usize {
        read(&self.hosted).len()
    }

    /// True when no session is hosted.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Deletes an idle session with its runs, trials and learner.
    pub fn delete(&self, id: &SessionId) -> Result<(), SessionError> {
        let mut hosted = write(&self.hosted);
        let session = hosted.get(id).cloned().ok_or_else(|| {
            SessionError::NotFound(format!("no session with id {:?}", id.as_str()))
        })?;
        if session.is_busy() {
            return Err(SessionError::Busy(format!(
                "session {id} is running; stop its run first"
            )));
        }
        self.store.delete_session(id.as_str())?;
        hosted.remove(id);
        drop(hosted);
        match self.learners.delete(session.learner()) {
            Ok(()) | Err(LabError::NotFound(_)) => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    /// The learner of a session.
    pub fn learner(&self, id: &SessionId) -> Result<LearnerId, SessionError> {
        Ok(self.get(id)?.learner().clone())
    }
}

/// The last of a stored session's `committed` trials when it awaits the operator's reward: a
/// restart keeps it waiting. (Only the last can: no trial starts while one waits.)
fn awaiting_trial(
    store: &Store,
    session_id: &str,
    committed: u32,
) -> Result<Option<u32>, SessionError> {
    let Some(n) = committed.checked_sub(1) else {
        return Ok(None);
    };
    let Some(last) = store.trials(session_id, n, 1)?.into_iter().next() else {
        return Ok(None);
    };
    let record: super::TrialRecord = serde_json::from_str(&last.summary).map_err(|e| {
        SessionError::Setup(format!("trial {}'s stored summary is corrupt: {e}", last.n))
    })?;
    Ok(record.awaiting_reward.then_some(last.n))
}

fn read<T>(l: &RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    l.read().unwrap_or_else(|e| e.into_inner())
}

fn write<T>(l: &RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    l.write().unwrap_or_else(|e| e.into_inner())
}
