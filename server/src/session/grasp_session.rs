//! One grasp session: its scene, skill and robot (never shared), its hosted learner, and the
//! hybrid loop of Figure 1 — the learner picks where to grasp, the reactive controller decides
//! how, the robot returns a reward, the learner is told — one trial at a time.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use tokio::sync::broadcast;

use super::error::SessionError;
use super::events::{EVENT_BUFFER, SessionEvent};
use super::prior::prior_observations;
use super::robot_factory::Backend;
use super::single_trial::Executed;
use super::single_trial::observe_plan_execute;
use super::spec::{RunId, SessionId, SessionSettings, trial_seed};
use super::trial_record::{
    Selection, TRAJECTORY_ENCODING, Timings, TrialRecord, TrialTrajectories,
};
use crate::lab::{LearnerId, LearnerView, Learners};
use crate::motion::{GraspSkill, PlanParams};
use crate::robot::{Robot, RobotError, SimParams};
use crate::scene::{DemonstratedGrasp, Oracle, Scene};
use crate::store::ObservationSource;
use crate::store::{RunRecord, SessionRecord, Store, TrialRow, now_rfc3339};
use crate::telemetry::{LearnerFrame, SessionRecording, SessionTrialFrame};

/// What a failed trial's record is made of.
struct FailedTrial<'a> {
    n: u32,
    run: Option<&'a RunId>,
    seed: u64,
    grasp: [f64; 6],
    selection: Selection,
    uploaded: bool,
    reason: String,
    ask_time: f64,
    started: Instant,
}

/// The reason to store a trial as failed when `e` is a robot's fault (a lost or misbehaving
/// driver, a stopped arm, a refused motion, a failed observation or simulator); none when it is
/// a bug of the caller (an invalid plan) or of planning, which fail the trial uncommitted.
fn robot_fault(e: &anyhow::Error) -> Option<String> {
    let robot = e.chain().find_map(|c| c.downcast_ref::<RobotError>())?;
    (!matches!(robot, RobotError::InvalidPlan(_))).then(|| format!("{e:#}"))
}

/// A demonstrated grasp sent by a client: object-frame parameters and, if measured, its reward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UploadedGrasp {
    /// `[x, y, z, rx, ry, rz]` in the object frame (m, rad).
    pub params: [f64; 6],
    /// Its reward in [0, 1]; `None` to measure it on the robot.
    pub reward: Option<f64>,
}

/// What an upload of grasps did.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspUpload {
    /// Grasps with rewards told to the learner as prior data.
    pub told: usize,
    /// Trials run for the grasps without a reward, in order.
    pub trials: Vec<TrialRecord>,
    /// Indexes (in the upload) of grasps without a reward that were not run because the last
    /// trial awaits the operator's reward: the learner must hear of it before the next trial.
    /// Enter that reward and upload them again.
    pub not_run: Vec<usize>,
}

/// Grid points per axis of the merit landscape (grasp x against y) logged per trial.
const MERIT_RESOLUTION: usize = 32;

/// How often a run waiting for the operator's reward looks at its stop flag.
const REWARD_POLL: Duration = Duration::from_millis(50);

/// A run's state as stored and shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Trials are being run.
    Running,
    /// Every requested trial was committed.
    Finished,
    /// Stopped on request after a trial.
    Stopped,
    /// The server died during it.
    Interrupted,
    /// A trial could not run; the run ended there.
    Failed,
}

impl RunState {
    /// The state's name as stored.
    pub fn as_str(self) -> &'static str {
        match self {
            RunState::Running => "running",
            RunState::Finished => "finished",
            RunState::Stopped => "stopped",
            RunState::Interrupted => "interrupted",
            RunState::Failed => "failed",
        }
    }

    fn parse(s: &str) -> Self {
        match s {
            "running" => RunState::Running,
            "finished" => RunState::Finished,
            "stopped" => RunState::Stopped,
            "failed" => RunState::Failed,
            _ => RunState::Interrupted,
        }
    }
}

/// A background run's progress.
#[derive(Debug, Clone, PartialEq)]
pub struct RunView {
    /// The run.
    pub id: RunId,
    /// Trials asked for.
    pub requested: u32,
    /// Trials committed.
    pub completed: u32,
    /// Where it stands.
    pub state: RunState,
    /// Whether a stop was requested.
    pub stop_requested: bool,
    /// Start time, RFC 3339 UTC.
    pub started_at: String,
    /// End time, RFC 3339 UTC.
    pub ended_at: Option<String>,
    /// Why it failed.
    pub error: Option<String>,
    /// The trial the run waits for the operator's reward of, while it does.
    pub awaiting_reward: Option<u32>,
}

/// A read-only view of a session.
#[derive(Debug, Clone)]
pub struct SessionView {
    /// The session.
    pub id: SessionId,
    /// Creation time, RFC 3339 UTC.
    pub created_at: String,
    /// The scene's name.
    pub scene: String,
    /// The robot backend.
    pub backend: Backend,
    /// The session's seed.
    pub seed: u64,
    /// Its hosted learner.
    pub learner: LearnerId,
    /// The options it was created with.
    pub settings: SessionSettings,
    /// Committed trials.
    pub trials: u32,
    /// The active background run, if any.
    pub active_run: Option<RunId>,
    /// Every run, oldest first.
    pub runs: Vec<RunView>,
    /// The Rerun recording this process writes the session's trials to, if any.
    pub recording: Option<std::path::PathBuf>,
    /// Where viewers connect to the session's live recording
    /// (`rerun+http://HOST:PORT/proxy`), when it is served over gRPC.
    pub rerun_url: Option<String>,
    /// The scene's measured oracle (best re-evaluated mean reward), when one is known.
    pub oracle: Option<Oracle>,
    /// The trial that waits for the operator's reward, if one does (at most one at a time).
    pub awaiting_reward: Option<u32>,
}

struct ActiveRun {
    id: RunId,
    stop: Arc<AtomicBool>,
}

/// One hosted session.
pub struct GraspSession {
    id: SessionId,
    record: SessionRecord,
    backend: Backend,
    settings: SessionSettings,
    learner: LearnerId,
    scene: Scene,
    skill: GraspSkill,
    plan_params: PlanParams,
    sim_params: SimParams,
    store: Arc<Store>,
    learners: Arc<Learners>,
    events: broadcast::Sender<SessionEvent>,
    /// Held for the whole of a trial: the robot runs one trial at a time, and trial numbers are
    /// handed out under it. The robot lives inside so that nothing can reach it otherwise.
    robot: Mutex<Box<dyn Robot>>,
    /// Trials committed so far (the next is `committed + 1`); written only under `robot`.
    committed: AtomicU32,
    /// The committed trial that waits for the operator's reward, if any. While one waits no
    /// other trial starts, so it is always the last committed one. Entering the reward holds
    /// this lock from the check to the commit, so a reward is entered once.
    awaiting: Mutex<Option<u32>>,
    /// Signalled when the awaited reward was entered (a run waits on it with `awaiting`).
    reward_entered: Condvar,
    active: Mutex<Option<ActiveRun>>,
    runs: Mutex<Vec<RunView>>,
    recording: Option<SessionRecording>,
    oracle: Option<Oracle>,
}

/// The parts a session is built from.
pub(super) struct SessionParts {
    pub record: SessionRecord,
    pub backend: Backend,
    pub settings: SessionSettings,
    pub scene: Scene,
    pub skill: GraspSkill,
    pub robot: Box<dyn Robot>,
    pub committed: u32,
    /// The last committed trial, when it waits for the operator's reward.
    pub awaiting: Option<u32>,
    pub runs: Vec<RunView>,
    pub recording: Option<SessionRecording>,
    pub oracle: Option<Oracle>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic during a trial leaves nothing half-written: the store rolls back and the robot
    // rebuilds its world per trial.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl GraspSession {
    pub(super) fn new(parts: SessionParts, store: Arc<Store>, learners: Arc<Learners>) -> Self {
        let (events, _) = broadcast::channel(EVENT_BUFFER);
        Self {
            id: SessionId::from_stored(parts.record.id.clone()),
            learner: LearnerId::from_stored(parts.record.learner_id.clone()),
            backend: parts.backend,
            settings: parts.settings,
            record: parts.record,
            scene: parts.scene,
            skill: parts.skill,
            plan_params: PlanParams::default(),
            sim_params: SimParams::default(),
            store,
            learners,
            events,
            robot: Mutex::new(parts.robot),
            committed: AtomicU32::new(parts.committed),
            awaiting: Mutex::new(parts.awaiting),
            reward_entered: Condvar::new(),
            active: Mutex::new(None),
            runs: Mutex::new(parts.runs),
            recording: parts.recording,
            oracle: parts.oracle,
        }
    }

    /// The session's id.
    pub fn id(&self) -> &SessionId {
        &self.id
    }

    /// The session's hosted learner.
    pub fn learner(&self) -> &LearnerId {
        &self.learner
    }

    /// The session's scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The reach-to-grasp skill the session plans with (its uploaded demonstration's or the
    /// scene's).
    pub fn skill(&self) -> &GraspSkill {
        &self.skill
    }

    /// Events from now on. A subscriber that falls [`EVENT_BUFFER`] events behind sees
    /// `Lagged` and should give up; the loop never waits for it.
    pub fn subscribe(&self) -> broadcast::Receiver<SessionEvent> {
        self.events.subscribe()
    }

    fn emit(&self, event: SessionEvent) {
        // No subscriber is not an error: events are for whoever watches.
        let _ = self.events.send(event);
    }

    /// Tells the event's listeners how far run `id` has come (`awaiting_reward`: the trial
    /// it waits on for the operator's reward).
    fn emit_run_progress(
        &self,
        id: &RunId,
        completed: u32,
        requested: u32,
        state: RunState,
        awaiting_reward: Option<u32>,
    ) {
        self.emit(SessionEvent::RunProgress {
            session: self.id.to_string(),
            run: id.to_string(),
            completed,
            requested,
            state: state.as_str().into(),
            awaiting_reward,
        });
    }

    /// The session's settings, trial count and runs; never waits for a trial in progress.
    pub fn view(&self) -> SessionView {
        SessionView {
            id: self.id.clone(),
            created_at: self.record.created_at.clone(),
            scene: self.record.scene.clone(),
            backend: self.backend,
            seed: self.record.seed,
            learner: self.learner.clone(),
            settings: self.settings.clone(),
            trials: self.committed.load(Ordering::SeqCst),
            active_run: lock(&self.active).as_ref().map(|a| a.id.clone()),
            runs: lock(&self.runs).clone(),
            recording: self.recording.as_ref().map(|r| r.path().to_path_buf()),
            rerun_url: self
                .recording
                .as_ref()
                .and_then(|r| r.grpc_url())
                .map(str::to_owned),
            oracle: self.oracle.clone(),
            awaiting_reward: *lock(&self.awaiting),
        }
    }

    /// Whether a run is active or a trial is running (a busy session cannot be deleted).
    pub fn is_busy(&self) -> bool {
        lock(&self.active).is_some() || self.robot.try_lock().is_err()
    }

    /// Runs one trial outside any run; refused while a run is active.
    pub fn run_one(&self) -> Result<TrialRecord, SessionError> {
        if let Some(active) = lock(&self.active).as_ref() {
            return Err(SessionError::Busy(format!(
                "session {} is running {}; stop it or wait",
                self.id, active.id
            )));
        }
        self.trial(None)
    }

    /// The loop's one turn: ask → observe → place the grasp with the estimated pose → plan
    /// (reactive, and unreactive for the reverse check) → execute → reward → tell → commit →
    /// events. The ask does not depend on the observation (the grasp is in the object frame),
    /// so it comes first. The learner's observation is committed before the trial row; a crash
    /// between the two leaves an observation the learner learned from and no trial, never a
    /// trial the learner was not told.
    fn trial(&self, run: Option<&RunId>) -> Result<TrialRecord, SessionError> {
        self.trial_of(run, None)
    }

    /// A trial of the learner's choice, or of `chosen` (an uploaded grasp to measure).
    fn trial_of(
        &self,
        run: Option<&RunId>,
        chosen: Option<[f64; 6]>,
    ) -> Result<TrialRecord, SessionError> {
        let started = Instant::now();
        let robot = lock(&self.robot);
        self.refuse_while_awaiting()?;
        let n = self.committed.load(Ordering::SeqCst) + 1;
        self.emit(SessionEvent::TrialStarted {
            session: self.id.to_string(),
            n,
            run: run.map(|r| r.to_string()),
        });
        let result = self.attempt(robot.as_ref(), n, run, started, chosen);
        match &result {
            Ok(record) if record.awaiting_reward => {
                self.committed.store(n, Ordering::SeqCst);
                self.emit(SessionEvent::TrialAwaitingReward {
                    session: self.id.to_string(),
                    trial: Box::new(record.clone()),
                });
            }
            Ok(record) => {
                self.committed.store(n, Ordering::SeqCst);
                self.emit(SessionEvent::TrialFinished {
                    session: self.id.to_string(),
                    trial: Box::new(record.clone()),
                });
            }
            Err(e) => {
                tracing::warn!(session = %self.id, n, "trial failed: {e}");
                self.emit(SessionEvent::TrialFailed {
                    session: self.id.to_string(),
                    n,
                    error: e.to_string(),
                });
            }
        }
        result
    }

    fn attempt(
        &self,
        robot: &dyn Robot,
        n: u32,
        run: Option<&RunId>,
        started: Instant,
        chosen: Option<[f64; 6]>,
    ) -> Result<TrialRecord, SessionError> {
        let seed = trial_seed(self.record.seed, n);
        let t = Instant::now();
        let (grasp, selection, candidates) = match chosen {
            Some(grasp) => (grasp, self.selection_at(&grasp)?, Vec::new()),
            None => {
                let s = self.learners.ask(&self.learner)?;
                let grasp: [f64; 6] = s.x.as_slice().try_into().map_err(|_| {
                    SessionError::Setup(format!("the learner has {} dimensions, not 6", s.x.len()))
                })?;
                let selection = Selection {
                    mean: s.mean,
                    std: s.std,
                    merit: s.merit,
                    exploitation: s.exploitation,
                    converged: s.converged,
                    maxima: s.maxima,
                };
                let candidates = s
                    .candidates
                    .iter()
                    .filter_map(|m| {
                        <[f64; 6]>::try_from(m.x.as_slice())
                            .ok()
                            .map(|x| (x, m.merit))
                    })
                    .collect::<Vec<_>>();
                (grasp, selection, candidates)
            }
        };
        let ask_time = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let executed = robot
            .reset(seed)
            .map_err(anyhow::Error::from)
            .and_then(|()| {
                observe_plan_execute(robot, &self.scene, &self.skill, &grasp, &self.plan_params)
            });
        let executed = match executed {
            Ok(executed) => executed,
            Err(e) => {
                let Some(reason) = robot_fault(&e) else {
                    return Err(SessionError::Trial(format!("{e:#}")));
                };
                let failed = FailedTrial {
                    n,
                    run,
                    seed,
                    grasp,
                    selection,
                    uploaded: chosen.is_some(),
                    reason,
                    ask_time,
                    started,
                };
                return self.commit_failed(failed);
            }
        };
        let pass_time = t.elapsed().as_secs_f64();
        let outcome = &executed.outcome;
        let t = Instant::now();
        // Without a measured reward there is nothing to tell yet: the operator's reward is told
        // when it is entered (`enter_reward`).
        let told = if outcome.awaits_operator {
            None
        } else {
            Some(self.learners.tell(&self.learner, &grasp, outcome.reward)?)
        };
        let observation_seq = told
            .as_ref()
            .and_then(|v| v.observations.last())
            .map_or(-1, |o| o.seq);
        let trajectories = TrialTrajectories::new(
            &executed.planned.attempt.plan,
            executed.planned.attempt.unreactive_plan.as_ref(),
            outcome,
        );
        let mut record = TrialRecord {
            n,
            run: run.map(|r| r.to_string()),
            seed,
            grasp,
            selection,
            uploaded: chosen.is_some(),
            reward: outcome.reward,
            lifted: outcome.lift.lifted(&self.sim_params.reward),
            object_rise: outcome.lift.object_rise,
            held_at_end: outcome.lift.held_at_end,
            dropped: outcome.lift.dropped,
            aborted: outcome.abort.is_some(),
            clutter_contacts: outcome.clutter_contacts.len(),
            clutter_objects: {
                let mut objects: Vec<String> = outcome
                    .clutter_contacts
                    .iter()
                    .map(|c| c.object.clone())
                    .collect();
                objects.sort();
                objects.dedup();
                objects
            },
            reverse_check_hit: outcome.reverse_check.as_ref().map(|r| r.would_hit),
            pose_support: executed.observation.support,
            observation_seq,
            timings: Timings {
                ask: ask_time,
                observe: executed.observe_time,
                plan: executed.plan_time,
                execute: (pass_time - executed.observe_time - executed.plan_time).max(0.0),
                commit: 0.0,
                total: 0.0,
                trial_time: outcome.trial_time,
            },
            created_at: now_rfc3339(),
            failure: None,
            awaiting_reward: outcome.awaits_operator,
            reward_entered_at: None,
        };
        // The commit's own duration cannot be inside what it commits; it is the tell's.
        record.timings.commit = t.elapsed().as_secs_f64();
        record.timings.total = started.elapsed().as_secs_f64();
        self.store.insert_trial(
            &TrialRow {
                session_id: self.id.to_string(),
                n,
                run_id: record.run.clone(),
                reward: record.reward,
                created_at: record.created_at.clone(),
                summary: serde_json::to_string(&record).expect("plain data serialises"),
            },
            TRAJECTORY_ENCODING,
            &trajectories.encode(),
        )?;
        if record.awaiting_reward {
            // Set before anyone hears of the trial, so that its reward can be entered at once.
            *lock(&self.awaiting) = Some(n);
        }
        if let Some(recording) = &self.recording {
            self.record(recording, n, &executed, &selection, &candidates);
        }
        if let Some(view) = told {
            self.emit_learner_updated(&view);
        }
        Ok(record)
    }

    /// Refuses a new trial while one waits for the operator's reward: the learner must hear of
    /// it before it chooses again.
    fn refuse_while_awaiting(&self) -> Result<(), SessionError> {
        match *lock(&self.awaiting) {
            Some(n) => Err(SessionError::Busy(format!(
                "trial {n} of session {} awaits the operator's reward; enter it first \
                 (POST /api/sessions/{}/trials/{n}/reward)",
                self.id, self.id
            ))),
            None => Ok(()),
        }
    }

    /// The operator's reward for trial `n`, which awaits it: the learner is told, the trial is
    /// committed with the reward, and a run waiting for it continues. Refused, with nothing
    /// changed, for a reward outside [0, 1], an unknown trial, or a trial that does not await
    /// a reward (it has one, or it failed).
    pub fn enter_reward(&self, n: u32, reward: f64) -> Result<TrialRecord, SessionError> {
        if !(reward.is_finite() && (0.0..=1.0).contains(&reward)) {
            return Err(SessionError::Invalid(format!(
                "reward: {reward} is not in [0, 1]"
            )));
        }
        // Held to the end: a second reward for the same trial waits, then finds it done.
        let mut awaiting = lock(&self.awaiting);
        let mut record = self.stored_trial(n)?;
        if *awaiting != Some(n) || !record.awaiting_reward {
            return Err(SessionError::Conflict(match &record.failure {
                Some(f) => format!("trial {n} failed ({f}); it has no reward to enter"),
                None => format!(
                    "trial {n} has its reward already ({}); it does not await one",
                    record.reward
                ),
            }));
        }
        let t = Instant::now();
        // As for a measured reward: the learner's observation is committed before the trial,
        // so a crash between the two leaves a trial still awaiting (the operator enters it
        // again, and `tell_once` does not tell it twice), never a completed trial the learner
        // was not told.
        let (view, reward, seq) = self.tell_once(&record, reward)?;
        record.reward = reward;
        record.awaiting_reward = false;
        record.reward_entered_at = Some(now_rfc3339());
        record.observation_seq = seq;
        record.timings.commit += t.elapsed().as_secs_f64();
        let summary = serde_json::to_string(&record).expect("plain data serialises");
        if !self
            .store
            .update_trial(self.id.as_str(), n, reward, &summary)?
        {
            return Err(SessionError::NotFound(format!(
                "session {} has no trial {n} (deleted meanwhile)",
                self.id
            )));
        }
        *awaiting = None;
        drop(awaiting);
        self.reward_entered.notify_all();
        tracing::info!(session = %self.id, n, reward, "operator's reward entered");
        if let Some(recording) = &self.recording
            && let Err(e) = recording.log_entered_reward(n, reward)
        {
            tracing::warn!(session = %self.id, n, "recording the entered reward: {e}");
        }
        self.emit(SessionEvent::TrialFinished {
            session: self.id.to_string(),
            trial: Box::new(record.clone()),
        });
        self.emit_learner_updated(&view);
        Ok(record)
    }

    /// Tells the learner the operator's reward for the awaiting trial `record` unless it holds
    /// it already: an observation from a trial, of the trial's grasp (bit for bit), stored after
    /// the trial was. That is what a crash between the tell and the trial's update leaves; the
    /// operator's next entry then completes the trial with the reward the learner learned
    /// (the first entry's, which the operator never saw acknowledged) instead of a second
    /// observation. Returns the learner's view, the reward and the observation's sequence
    /// number.
    fn tell_once(
        &self,
        record: &TrialRecord,
        reward: f64,
    ) -> Result<(LearnerView, f64, i64), SessionError> {
        let view = self.learners.view(&self.learner)?;
        let told = view
            .observations
            .iter()
            .rev()
            .find(|o| {
                o.source == ObservationSource::Trial
                    && o.x == record.grasp
                    && o.created_at >= record.created_at
            })
            .map(|o| (o.reward, o.seq));
        if let Some((told, seq)) = told {
            if told != reward {
                tracing::warn!(
                    session = %self.id,
                    n = record.n,
                    told,
                    entered = reward,
                    "the learner was told this trial's reward before a crash; that reward stands"
                );
            }
            return Ok((view, told, seq));
        }
        let view = self.learners.tell(&self.learner, &record.grasp, reward)?;
        let seq = view.observations.last().map_or(-1, |o| o.seq);
        Ok((view, reward, seq))
    }

    /// Tells the event's listeners that the session's learner now holds `view`'s data.
    fn emit_learner_updated(&self, view: &LearnerView) {
        self.emit(SessionEvent::LearnerUpdated {
            session: self.id.to_string(),
            learner: self.learner.to_string(),
            observations: view.observations.len(),
            best_mean: view.best.map(|(_, mean)| mean),
        });
    }

    /// Waits until trial `n`'s reward is entered (true) or the run is asked to stop (false).
    fn wait_for_reward(&self, n: u32, stop: &AtomicBool) -> bool {
        let mut awaiting = lock(&self.awaiting);
        while *awaiting == Some(n) {
            if stop.load(Ordering::SeqCst) {
                return false;
            }
            awaiting = self
                .reward_entered
                .wait_timeout(awaiting, REWARD_POLL)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        true
    }

    /// One committed trial's summary (read from the store: trial `n` may be committed a moment
    /// before the count says so).
    fn stored_trial(&self, n: u32) -> Result<TrialRecord, SessionError> {
        let not_found = || SessionError::NotFound(format!("session {} has no trial {n}", self.id));
        let offset = n.checked_sub(1).ok_or_else(not_found)?;
        let row = self
            .store
            .trials(self.id.as_str(), offset, 1)?
            .into_iter()
            .next()
            .filter(|r| r.n == n)
            .ok_or_else(not_found)?;
        decode_summary(&row.summary, n)
    }

    /// Commits a trial a robot fault interrupted (or whose motion was refused) as failed with
    /// its reason. The learner is not told: a fault says nothing about the grasp.
    fn commit_failed(&self, f: FailedTrial<'_>) -> Result<TrialRecord, SessionError> {
        tracing::warn!(session = %self.id, n = f.n, "trial failed: {}", f.reason);
        let record = TrialRecord {
            n: f.n,
            run: f.run.map(|r| r.to_string()),
            seed: f.seed,
            grasp: f.grasp,
            selection: f.selection,
            uploaded: f.uploaded,
            reward: 0.0,
            lifted: false,
            object_rise: 0.0,
            held_at_end: false,
            dropped: false,
            aborted: false,
            clutter_contacts: 0,
            clutter_objects: Vec::new(),
            reverse_check_hit: None,
            pose_support: 0.0,
            observation_seq: -1,
            timings: Timings {
                ask: f.ask_time,
                observe: 0.0,
                plan: 0.0,
                execute: 0.0,
                commit: 0.0,
                total: f.started.elapsed().as_secs_f64(),
                trial_time: 0.0,
            },
            created_at: now_rfc3339(),
            failure: Some(f.reason),
            awaiting_reward: false,
            reward_entered_at: None,
        };
        self.store.insert_trial(
            &TrialRow {
                session_id: self.id.to_string(),
                n: f.n,
                run_id: record.run.clone(),
                reward: record.reward,
                created_at: record.created_at.clone(),
                summary: serde_json::to_string(&record).expect("plain data serialises"),
            },
            TRAJECTORY_ENCODING,
            &TrialTrajectories::default().encode(),
        )?;
        Ok(record)
    }

    /// Logs a committed trial to the session's recording. A recording that fails is logged and
    /// the trial stands: telemetry never undoes a committed trial.
    fn record(
        &self,
        recording: &SessionRecording,
        n: u32,
        executed: &Executed,
        s: &Selection,
        candidates: &[([f64; 6], f64)],
    ) {
        let space = self.scene.grasp_space();
        let candidates: Vec<(nalgebra::Point3<f64>, f64)> = candidates
            .iter()
            .map(|&(x, merit)| {
                let world_from_hand =
                    executed.observation.world_from_object * space.object_from_hand(&x);
                (
                    nalgebra::Point3::from(world_from_hand.translation.vector),
                    merit,
                )
            })
            .collect();
        let landscape = self
            .learners
            .landscape(&self.learner, &[0, 1], MERIT_RESOLUTION, None)
            .map_err(|e| tracing::warn!(session = %self.id, "merit landscape: {e}"))
            .ok();
        let frame = SessionTrialFrame {
            n,
            observation: &executed.observation,
            plan: &executed.planned.attempt.plan,
            unreactive_plan: executed.planned.attempt.unreactive_plan.as_ref(),
            outcome: &executed.outcome,
            learner: LearnerFrame {
                reward: (!executed.outcome.awaits_operator).then_some(executed.outcome.reward),
                mean: s.mean,
                std: s.std,
                exploitation: s.exploitation,
                candidates_in_world: &candidates,
                merit_grid: landscape
                    .as_ref()
                    .map(|l| (MERIT_RESOLUTION, l.merit.as_slice())),
            },
        };
        if let Err(e) = recording.log_trial(&frame) {
            tracing::warn!(session = %self.id, n, "recording the trial: {e:#}");
        }
    }

    /// The learner's view at a grasp it did not choose: μ and σ there, no maxima.
    fn selection_at(&self, grasp: &[f64; 6]) -> Result<Selection, SessionError> {
        let (mean, std) = self.learners.predict(&self.learner, grasp)?;
        let merit = mean + std;
        Ok(Selection {
            mean,
            std,
            merit,
            exploitation: if merit > 0.0 { mean / merit } else { 0.0 },
            converged: false,
            maxima: 0,
        })
    }

    /// Adds demonstrated grasps to the learner's data: a grasp with a reward is told as prior
    /// data; one without is run on the robot first (a committed trial marked `uploaded`) and
    /// told its measured reward. Every grasp is checked before anything changes; refused while a
    /// run is active.
    pub fn add_grasps(&self, grasps: &[UploadedGrasp]) -> Result<GraspUpload, SessionError> {
        let space = self.scene.grasp_space();
        for (i, g) in grasps.iter().enumerate() {
            if !space.contains(&g.params) {
                return Err(SessionError::Invalid(format!(
                    "grasps[{i}]: {:?} lies outside the scene's grasp space [{:?}, {:?}]",
                    g.params,
                    space.lo(),
                    space.hi()
                )));
            }
            if let Some(r) = g
                .reward
                .filter(|r| !(r.is_finite() && (0.0..=1.0).contains(r)))
            {
                return Err(SessionError::Invalid(format!(
                    "grasps[{i}].reward: {r} is not in [0, 1]"
                )));
            }
        }
        if let Some(active) = lock(&self.active).as_ref() {
            return Err(SessionError::Busy(format!(
                "session {} is running {}; stop it or wait",
                self.id, active.id
            )));
        }
        if grasps.iter().any(|g| g.reward.is_none()) {
            self.refuse_while_awaiting()?;
        }
        let rewarded: Vec<DemonstratedGrasp> = grasps
            .iter()
            .filter_map(|g| {
                g.reward.map(|reward| DemonstratedGrasp {
                    params: g.params,
                    reward,
                })
            })
            .collect();
        let mut told = 0;
        for o in prior_observations(&self.scene, &rewarded)
            .map_err(|e| SessionError::Invalid(e.to_string()))?
        {
            self.learners
                .tell_from(&self.learner, &o.x, o.reward, ObservationSource::Prior)?;
            told += 1;
        }
        let mut trials: Vec<TrialRecord> = Vec::new();
        let mut not_run = Vec::new();
        for (i, g) in grasps
            .iter()
            .enumerate()
            .filter(|(_, g)| g.reward.is_none())
        {
            if trials.last().is_some_and(|t| t.awaiting_reward) {
                not_run.push(i);
                continue;
            }
            trials.push(self.trial_of(None, Some(g.params))?);
        }
        Ok(GraspUpload {
            told,
            trials,
            not_run,
        })
    }

    /// Starts a background run of `trials` trials on a thread of its own; refused while another
    /// run is active.
    pub fn start_run(self: &Arc<Self>, trials: u32) -> Result<RunView, SessionError> {
        if !(1..=10_000).contains(&trials) {
            return Err(SessionError::Invalid(format!(
                "trials: {trials} is not between 1 and 10000"
            )));
        }
        let mut active = lock(&self.active);
        if let Some(a) = active.as_ref() {
            return Err(SessionError::Busy(format!(
                "session {} is already running {}",
                self.id, a.id
            )));
        }
        self.refuse_while_awaiting()?;
        let id = RunId::random();
        let record = RunRecord {
            id: id.to_string(),
            session_id: self.id.to_string(),
            requested: trials,
            state: RunState::Running.as_str().into(),
            started_at: now_rfc3339(),
            ended_at: None,
            error: None,
        };
        self.store.insert_run(&record)?;
        let stop = Arc::new(AtomicBool::new(false));
        *active = Some(ActiveRun {
            id: id.clone(),
            stop: stop.clone(),
        });
        let view = RunView {
            id: id.clone(),
            requested: trials,
            completed: 0,
            state: RunState::Running,
            stop_requested: false,
            started_at: record.started_at,
            ended_at: None,
            error: None,
            awaiting_reward: None,
        };
        lock(&self.runs).push(view.clone());
        drop(active);
        self.emit(SessionEvent::SessionState {
            session: self.id.to_string(),
            state: "running".into(),
        });
        let session = self.clone();
        let spawned = std::thread::Builder::new()
            .name(format!(
                "session-run-{}",
                &id.as_str()[..8.min(id.as_str().len())]
            ))
            .spawn(move || session.drive(id, trials, stop));
        if let Err(e) = spawned {
            // Without a thread the run never starts: end it now so the session is not stuck.
            self.finish_run(&view.id, RunState::Failed, Some(format!("no thread: {e}")));
            return Err(SessionError::Setup(format!(
                "starting the run's thread: {e}"
            )));
        }
        Ok(view)
    }

    fn drive(&self, id: RunId, trials: u32, stop: Arc<AtomicBool>) {
        tracing::info!(session = %self.id, run = %id, trials, "run started");
        let mut completed = 0;
        let mut end = (RunState::Finished, None);
        while completed < trials {
            if stop.load(Ordering::SeqCst) {
                end = (RunState::Stopped, None);
                break;
            }
            match self.trial(Some(&id)) {
                Ok(record) => {
                    completed += 1;
                    self.update_run(&id, |r| r.completed = completed);
                    // A robot fault ends the run: someone must look at the robot first.
                    if let Some(reason) = record.failure {
                        end = (
                            RunState::Failed,
                            Some(format!("trial {}: {reason}", record.n)),
                        );
                        break;
                    }
                    if record.awaiting_reward {
                        self.update_run(&id, |r| r.awaiting_reward = Some(record.n));
                        self.emit_run_progress(
                            &id,
                            completed,
                            trials,
                            RunState::Running,
                            Some(record.n),
                        );
                        let entered = self.wait_for_reward(record.n, &stop);
                        self.update_run(&id, |r| r.awaiting_reward = None);
                        // A stop (or an emergency stop) while waiting ends the run; the trial
                        // keeps waiting for its reward, which can be entered later.
                        if !entered {
                            end = (RunState::Stopped, None);
                            break;
                        }
                    }
                    self.emit_run_progress(&id, completed, trials, RunState::Running, None);
                }
                Err(e) => {
                    end = (RunState::Failed, Some(e.to_string()));
                    break;
                }
            }
        }
        // A stop that arrived during the last trial still finished the run.
        self.finish_run(&id, end.0, end.1);
        tracing::info!(session = %self.id, run = %id, completed, state = end.0.as_str(), "run ended");
    }

    fn finish_run(&self, id: &RunId, state: RunState, error: Option<String>) {
        let ended_at = now_rfc3339();
        if let Err(e) = self
            .store
            .end_run(id.as_str(), state.as_str(), &ended_at, error.as_deref())
        {
            // The run stays `running` in the store and is marked interrupted at the next start.
            tracing::error!(session = %self.id, run = %id, "recording the run's end: {e}");
        }
        let mut completed = 0;
        let mut requested = 0;
        self.update_run(id, |r| {
            r.state = state;
            r.ended_at = Some(ended_at.clone());
            r.error = error.clone();
            completed = r.completed;
            requested = r.requested;
        });
        *lock(&self.active) = None;
        self.emit_run_progress(id, completed, requested, state, None);
        self.emit(SessionEvent::SessionState {
            session: self.id.to_string(),
            state: "idle".into(),
        });
    }

    fn update_run(&self, id: &RunId, f: impl FnOnce(&mut RunView)) {
        if let Some(r) = lock(&self.runs).iter_mut().find(|r| &r.id == id) {
            f(r);
        }
    }

    /// A run's progress.
    pub fn run(&self, id: &RunId) -> Result<RunView, SessionError> {
        lock(&self.runs)
            .iter()
            .find(|r| &r.id == id)
            .cloned()
            .ok_or_else(|| SessionError::NotFound(format!("session {} has no run {id}", self.id)))
    }

    /// Asks an active run to stop after its current trial; a run that already ended is shown
    /// as it is.
    pub fn stop_run(&self, id: &RunId) -> Result<RunView, SessionError> {
        let view = self.run(id)?;
        if let Some(active) = lock(&self.active).as_ref().filter(|a| &a.id == id) {
            active.stop.store(true, Ordering::SeqCst);
            self.update_run(id, |r| r.stop_requested = true);
            return self.run(id);
        }
        Ok(view)
    }

    /// Committed trials, `limit` of them from number `offset + 1`.
    pub fn trials(&self, offset: u32, limit: u32) -> Result<Vec<TrialRecord>, SessionError> {
        self.store
            .trials(self.id.as_str(), offset, limit)?
            .iter()
            .map(|row| decode_summary(&row.summary, row.n))
            .collect()
    }

    /// One committed trial with its trajectories.
    pub fn trial_detail(&self, n: u32) -> Result<(TrialRecord, TrialTrajectories), SessionError> {
        let (row, encoding, bytes) = self.store.trial(self.id.as_str(), n)?.ok_or_else(|| {
            SessionError::NotFound(format!("session {} has no trial {n}", self.id))
        })?;
        if encoding != TRAJECTORY_ENCODING {
            return Err(SessionError::Setup(format!(
                "trial {n}'s trajectories are stored as {encoding:?}, which this build cannot read"
            )));
        }
        let trajectories = TrialTrajectories::decode(&bytes).map_err(|e| {
            SessionError::Setup(format!("trial {n}'s stored trajectories are corrupt: {e}"))
        })?;
        Ok((decode_summary(&row.summary, n)?, trajectories))
    }
}

fn decode_summary(summary: &str, n: u32) -> Result<TrialRecord, SessionError> {
    serde_json::from_str(summary)
        .map_err(|e| SessionError::Setup(format!("trial {n}'s stored summary is corrupt: {e}")))
}

/// The runs of a stored session as views, with their committed trial counts.
pub(super) fn stored_runs(store: &Store, session_id: &str) -> Result<Vec<RunView>, SessionError> {
    store
        .runs(session_id)?
        .into_iter()
        .map(|r| {
            Ok(RunView {
                completed: store.run_trial_count(&r.id)?,
                id: RunId::from_stored(r.id),
                requested: r.requested,
                state: RunState::parse(&r.state),
                stop_requested: false,
                started_at: r.started_at,
                ended_at: r.ended_at,
                error: r.error,
                awaiting_reward: None,
            })
        })
        .collect()
}
