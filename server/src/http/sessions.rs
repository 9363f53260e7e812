//! The session routes: create, list, inspect and delete sessions; run one trial or a background
//! run; page through trials; watch a session's events over a WebSocket.

use std::time::Duration;

use axum::Json;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::Response;
use serde::{Deserialize, Serialize};
use tokio::sync::broadcast;
use utoipa::ToSchema;

use super::AppState;
use super::error::{ApiError, ErrorBody};
use super::json::{ApiBytes, ApiJson, ApiQuery, IgnoredBody, is_json};
use super::learners::{MeritQuery, MeritSlice, merit_slice};
use crate::scene::parse_demonstrated_grasps;
use crate::session::{
    ArmLimits, Backend, LearnerOptions, RunId, RunView, SessionEvent, SessionId, SessionSettings,
    SessionSpec, SessionView, TrialRecord, TrialTrajectories, UploadedGrasp,
};

/// Most trials one page lists.
const MAX_PAGE: u32 = 1000;

/// How long one event frame may take to send before the client counts as gone, s.
const SEND_TIMEOUT: Duration = Duration::from_secs(5);

/// Overrides of the session learner's GP.
#[derive(Debug, Default, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionLearnerIn {
    /// Prior standard deviation σ_a of the reward, in [1e-6, 1e6] (default 0.2 in sessions,
    /// below the paper's 0.75: see the README's "bench grasp").
    #[schema(minimum = 1e-6, maximum = 1e6)]
    pub signal_std: Option<f64>,
    /// Observation noise standard deviation σ_s, in [1e-4, 1e6] (default 0.2 in sessions).
    #[schema(minimum = 1e-4, maximum = 1e6)]
    pub noise_std: Option<f64>,
    /// Kernel width per grasp parameter `[x, y, z, rx, ry, rz]`, m and rad (default: fitted to
    /// the demonstrated grasps by marginal likelihood and refitted after every trial, or 15 %
    /// of each range without them).
    #[schema(schema_with = super::openapi::grasp_kernel_widths_schema)]
    pub kernel_widths: Option<Vec<f64>>,
}

/// Body of `POST /api/sessions`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateSessionRequest {
    /// The scene (a shipped or uploaded scene name; one that does not exist is refused with 422).
    #[schema(pattern = "^[a-z0-9-]{1,64}$")]
    pub scene: String,
    /// The robot backend: `sim` or `remote` (default `sim`).
    #[schema(value_type = Option<BackendIn>)]
    pub backend: Option<String>,
    /// A `remote` session's driver, `ws://HOST:PORT` (`grasplab driver`, or a lab's own; see
    /// `server/docs/driver-protocol.md`); the server connects at each trial and reconnects when
    /// the connection was lost. Required for `remote`, refused for `sim`.
    #[schema(example = "ws://127.0.0.1:9100")]
    pub driver: Option<String>,
    /// Seed of the trials' object placements and sensor noise, 0 to 2^63 − 1 (default 1).
    #[serde(default, deserialize_with = "super::json::whole_i63")]
    #[schema(minimum = 0, maximum = 9223372036854775807_u64)]
    pub seed: Option<u64>,
    /// Learner overrides.
    pub learner: Option<SessionLearnerIn>,
    /// Use the scene's demonstrated grasps as the learner's prior data (default true).
    pub use_demonstrations: Option<bool>,
    /// An uploaded demonstration's id (`POST /api/demonstrations`): the session reaches with
    /// the skill learned from it instead of the scene's motion demonstration.
    #[schema(pattern = "^[A-Za-z0-9_-]{1,64}$")]
    pub demonstration: Option<String>,
    /// The limits a `sim` session's arm is timed to and checked against: `simulator` (default:
    /// 100 × the URDF speeds, reaches run as planned) or `real` (the PA-10's URDF speeds and
    /// 20 rad/s², reaches slowed as the lab's arm would run them). A `remote` robot's are its
    /// driver's, so `real` is refused there.
    #[schema(value_type = Option<ArmLimitsIn>)]
    pub limits: Option<String>,
}

/// The arm limits a simulated session can have.
#[derive(Debug, ToSchema)]
#[schema(rename_all = "lowercase")]
#[allow(dead_code)]
pub enum ArmLimitsIn {
    /// The simulator's own (100 × the URDF speeds, 10⁴ rad/s²).
    Simulator,
    /// The real PA-10's (the URDF speeds, 20 rad/s²).
    Real,
}

/// The robot backends a session can have.
#[derive(Debug, ToSchema)]
#[schema(rename_all = "lowercase")]
#[allow(dead_code)]
pub enum BackendIn {
    /// The rapier simulation.
    Sim,
    /// A robot driver over the driver protocol (`driver` names it).
    Remote,
}

/// The oracle of a session's scene: the best mean reward `grasplab bench landscape` measured
/// over 10 seeds at its best re-evaluated grasp.
#[derive(Debug, Serialize, ToSchema)]
pub struct OracleOut {
    /// The best re-evaluated mean reward.
    pub mean: f64,
    /// Its standard deviation over the re-run seeds.
    pub std: f64,
}

/// A background run's progress.
#[derive(Debug, Serialize, ToSchema)]
pub struct RunOut {
    /// The run's id.
    pub id: String,
    /// Trials asked for.
    pub requested: u32,
    /// Trials committed.
    pub completed: u32,
    /// `running`, `finished`, `stopped`, `interrupted` (the server died during it) or `failed`.
    pub state: String,
    /// Whether a stop was requested (the run ends after its current trial).
    pub stop_requested: bool,
    /// Start time (RFC 3339 UTC).
    pub started_at: String,
    /// End time (RFC 3339 UTC).
    pub ended_at: Option<String>,
    /// Why it failed.
    pub error: Option<String>,
    /// The trial the run waits for the operator's reward of (`POST
    /// /api/sessions/{id}/trials/{n}/reward`), while it does; null otherwise.
    pub awaiting_reward: Option<u32>,
}

/// A session.
#[derive(Debug, Serialize, ToSchema)]
pub struct SessionOut {
    /// The session's id.
    pub id: String,
    /// Creation time (RFC 3339 UTC).
    pub created_at: String,
    /// The scene.
    pub scene: String,
    /// The robot backend.
    pub backend: String,
    /// A `remote` session's driver URL; null for `sim`.
    pub driver: Option<String>,
    /// The seed.
    pub seed: u64,
    /// The hosted learner (`GET /api/learners/{learner_id}`).
    pub learner_id: String,
    /// Whether the scene's demonstrated grasps are prior data.
    pub use_demonstrations: bool,
    /// The uploaded demonstration the session reaches with; null: the scene's own.
    pub demonstration: Option<String>,
    /// The limits a `sim` session's arm is timed to: `simulator` or `real`; null for `remote`,
    /// whose driver declares its arm's.
    #[schema(value_type = Option<ArmLimitsIn>)]
    pub limits: Option<String>,
    /// The scene's measured oracle, when the server knows one (shipped scenes with a landscape
    /// report); learning is judged by how close the last trials' rewards come to it.
    pub oracle: Option<OracleOut>,
    /// The learner overrides given.
    pub learner: SessionLearnerIn,
    /// Committed trials.
    pub trials: u32,
    /// The trial that awaits the operator's reward, if one does (then no other trial starts
    /// until it is entered); null otherwise.
    pub awaiting_reward: Option<u32>,
    /// The active run, if any.
    pub active_run: Option<String>,
    /// Every run, oldest first.
    pub runs: Vec<RunOut>,
    /// The Rerun recording (`.rrd`) this server process writes the session's trials to, relative
    /// to nothing: the path on the server's disk (under `<data dir>/recordings/`).
    pub recording: Option<String>,
    /// Where a Rerun viewer connects to the session's live recording,
    /// `rerun+http://HOST:PORT/proxy`; open it in the bundled web viewer as
    /// `/viewer/?url=<this, URL-encoded>`. Null when the server runs without gRPC
    /// (`--rerun-grpc false`) or its limit of gRPC servers is reached.
    #[schema(example = "rerun+http://127.0.0.1:43121/proxy")]
    pub rerun_url: Option<String>,
}

/// Body of `POST /api/sessions/{id}/runs`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StartRunRequest {
    /// Trials to run, 1 to 10000.
    #[serde(deserialize_with = "super::json::whole_u32")]
    #[schema(minimum = 1, maximum = 10000)]
    pub trials: u32,
}

/// Wall-clock times of a trial's steps, s, and its trial time.
#[derive(Debug, Serialize, ToSchema)]
pub struct TimingsOut {
    /// The learner's mode search.
    pub ask: f64,
    /// Observing the scene.
    pub observe: f64,
    /// Planning the reactive and unreactive approaches.
    pub plan: f64,
    /// The robot's execution.
    pub execute: f64,
    /// Telling the learner.
    pub commit: f64,
    /// The whole trial.
    pub total: f64,
    /// Simulated trial time.
    pub trial_time: f64,
}

/// One committed trial, without trajectories.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrialOut {
    /// Number in the session, from 1.
    pub n: u32,
    /// The run it belonged to.
    pub run: Option<String>,
    /// Placement and sensor seed.
    pub seed: u64,
    /// The grasp `[x, y, z, rx, ry, rz]`, object frame (m, rad).
    pub grasp: [f64; 6],
    /// μ at selection.
    pub mean: f64,
    /// σ at selection.
    pub std: f64,
    /// Merit μ + σ at selection.
    pub merit: f64,
    /// μ / M at selection.
    pub exploitation: f64,
    /// The convergence criterion held at selection.
    pub converged: bool,
    /// Distinct maxima of the merit found at selection.
    pub maxima: usize,
    /// Reward in [0, 1].
    pub reward: f64,
    /// Lifted and held.
    pub lifted: bool,
    /// How far the object rose, m.
    pub object_rise: f64,
    /// In the hand at the end.
    pub held_at_end: bool,
    /// Dropped during lift or hold.
    pub dropped: bool,
    /// The reach stopped before grasping.
    pub aborted: bool,
    /// Robot–clutter contacts during the reactive reach.
    pub clutter_contacts: usize,
    /// Clutter objects touched.
    pub clutter_objects: Vec<String>,
    /// Whether the approach without detractors and preshaping would have hit clutter.
    pub reverse_check_hit: Option<bool>,
    /// Support of the pose estimate: the sum of its matches' Tukey weights (a robust count of
    /// the observed descriptors it explains, ≥ 0).
    pub pose_support: f64,
    /// The learner observation this trial told.
    pub observation_seq: i64,
    /// Whether the grasp was uploaded to be measured rather than chosen by the learner.
    pub uploaded: bool,
    /// Timings.
    pub timings: TimingsOut,
    /// Commit time (RFC 3339 UTC).
    pub created_at: String,
    /// Why the trial failed, when a robot fault interrupted it (the driver lost or silent, an
    /// error, an emergency stop) or the safety check refused its motion: the learner was not
    /// told, `reward` is 0 and the measurements false by convention. Null for a trial that ran.
    pub failure: Option<String>,
    /// The robot measured no reward and the trial awaits the operator's (`POST
    /// /api/sessions/{id}/trials/{n}/reward`): `reward` is 0 and the learner is not told until
    /// then; the measurements (`lifted`, `object_rise`, `held_at_end`, `dropped`) are the
    /// robot's.
    pub awaiting_reward: bool,
    /// When the operator entered the reward (RFC 3339 UTC); null when the robot measured it.
    pub reward_entered_at: Option<String>,
}

/// Body of `POST /api/sessions/{id}/trials/{n}/reward`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EnterRewardRequest {
    /// The operator's reward, in [0, 1].
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub reward: f64,
}

/// One trial with its trajectories.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrialDetailOut {
    /// The summary.
    #[serde(flatten)]
    pub trial: TrialOut,
    /// Planned (`planned`, `unreactive`) and executed hand paths: times (s), palm positions in
    /// the world (m), palm orientations `[w, x, y, z]`, finger angles (rad); the executed
    /// samples' phases and object positions. The stored trajectory record, as promised.
    #[schema(value_type = Object)]
    pub trajectories: TrialTrajectories,
}

/// A page of trials.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrialPage {
    /// Committed trials in the session.
    pub total: u32,
    /// Trials skipped.
    pub offset: u32,
    /// Page size asked for.
    pub limit: u32,
    /// The trials, in order.
    pub trials: Vec<TrialOut>,
}

/// Paging of the trial list.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TrialsQuery {
    /// Trials to skip (default 0).
    #[param(minimum = 0, maximum = 4294967295_u64)]
    pub offset: Option<u32>,
    /// Page size, 1 to 1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<u32>,
}

pub(super) fn run_out(r: &RunView) -> RunOut {
    RunOut {
        id: r.id.to_string(),
        requested: r.requested,
        completed: r.completed,
        state: r.state.as_str().into(),
        stop_requested: r.stop_requested,
        started_at: r.started_at.clone(),
        ended_at: r.ended_at.clone(),
        error: r.error.clone(),
        awaiting_reward: r.awaiting_reward,
    }
}

fn session_out(v: &SessionView) -> SessionOut {
    let l = &v.settings.learner;
    SessionOut {
        id: v.id.to_string(),
        created_at: v.created_at.clone(),
        scene: v.scene.clone(),
        backend: v.backend.as_str().into(),
        driver: v.settings.driver.clone(),
        seed: v.seed,
        learner_id: v.learner.to_string(),
        use_demonstrations: v.settings.use_demonstrations,
        demonstration: v.settings.demonstration.clone(),
        limits: (v.backend == Backend::Sim).then(|| v.settings.limits.as_str().into()),
        oracle: v.oracle.as_ref().map(|o| OracleOut {
            mean: o.mean,
            std: o.std,
        }),
        learner: SessionLearnerIn {
            signal_std: l.signal_std,
            noise_std: l.noise_std,
            kernel_widths: l.kernel_widths.clone(),
        },
        trials: v.trials,
        awaiting_reward: v.awaiting_reward,
        active_run: v.active_run.as_ref().map(|r| r.to_string()),
        runs: v.runs.iter().map(run_out).collect(),
        recording: v.recording.as_ref().map(|p| p.display().to_string()),
        rerun_url: v.rerun_url.clone(),
    }
}

fn trial_out(t: &TrialRecord) -> TrialOut {
    let s = &t.selection;
    let tm = &t.timings;
    TrialOut {
        n: t.n,
        run: t.run.clone(),
        seed: t.seed,
        grasp: t.grasp,
        mean: s.mean,
        std: s.std,
        merit: s.merit,
        exploitation: s.exploitation,
        converged: s.converged,
        maxima: s.maxima,
        reward: t.reward,
        lifted: t.lifted,
        object_rise: t.object_rise,
        held_at_end: t.held_at_end,
        dropped: t.dropped,
        aborted: t.aborted,
        clutter_contacts: t.clutter_contacts,
        clutter_objects: t.clutter_objects.clone(),
        reverse_check_hit: t.reverse_check_hit,
        pose_support: t.pose_support,
        observation_seq: t.observation_seq,
        uploaded: t.uploaded,
        timings: TimingsOut {
            ask: tm.ask,
            observe: tm.observe,
            plan: tm.plan,
            execute: tm.execute,
            commit: tm.commit,
            total: tm.total,
            trial_time: tm.trial_time,
        },
        created_at: t.created_at.clone(),
        failure: t.failure.clone(),
        awaiting_reward: t.awaiting_reward,
        reward_entered_at: t.reward_entered_at.clone(),
    }
}

/// Create a session: a scene, a robot of its own and a hosted learner (the scene's grasp space
/// as bounds, its demonstrated grasps as prior data).
#[utoipa::path(post, path = "/api/sessions", tag = "sessions", request_body = CreateSessionRequest,
    responses((status = 201, description = "Created", body = SessionOut),
              (status = 400, description = "Unreadable body", body = ErrorBody),
              (status = 422, description = "A value is not acceptable", body = ErrorBody)))]
pub async fn create_session(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<CreateSessionRequest>,
) -> Result<(StatusCode, Json<SessionOut>), ApiError> {
    let backend_name = req.backend.as_deref().unwrap_or("sim");
    let backend = Backend::parse(backend_name).ok_or_else(|| {
        ApiError::invalid(format!(
            "backend: {backend_name:?} is not a backend (known: \"sim\", \"remote\")"
        ))
    })?;
    let limits_name = req.limits.as_deref().unwrap_or("simulator");
    let limits = ArmLimits::parse(limits_name).ok_or_else(|| {
        ApiError::invalid(format!(
            "limits: {limits_name:?} are not arm limits (known: \"simulator\", \"real\")"
        ))
    })?;
    let learner = req.learner.unwrap_or_default();
    let spec = SessionSpec {
        scene: req.scene,
        backend,
        seed: req.seed.unwrap_or(1),
        settings: SessionSettings {
            learner: LearnerOptions {
                signal_std: learner.signal_std,
                noise_std: learner.noise_std,
                kernel_widths: learner.kernel_widths,
            },
            use_demonstrations: req.use_demonstrations.unwrap_or(true),
            demonstration: req.demonstration,
            driver: req.driver,
            limits,
        },
    };
    let sessions = state.sessions.clone();
    let session = tokio::task::spawn_blocking(move || sessions.create(spec)).await??;
    Ok((StatusCode::CREATED, Json(session_out(&session.view()))))
}

/// List the sessions.
#[utoipa::path(get, path = "/api/sessions", tag = "sessions",
    responses((status = 200, description = "Every session, oldest first", body = Vec<SessionOut>)))]
pub async fn list_sessions(State(state): State<AppState>) -> Json<Vec<SessionOut>> {
    Json(state.sessions.list().iter().map(session_out).collect())
}

/// One session with its runs.
#[utoipa::path(get, path = "/api/sessions/{id}", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 200, body = SessionOut), (status = 404, body = ErrorBody)))]
pub async fn get_session(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<SessionOut>, ApiError> {
    let id = SessionId::parse(&id)?;
    Ok(Json(session_out(&state.sessions.get(&id)?.view())))
}

/// Delete an idle session with its runs, trials and learner.
#[utoipa::path(delete, path = "/api/sessions/{id}", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody),
              (status = 409, description = "A run or trial is active", body = ErrorBody)))]
pub async fn delete_session(
    State(state): State<AppState>,
    Path(id): Path<String>,
    _: IgnoredBody,
) -> Result<StatusCode, ApiError> {
    let id = SessionId::parse(&id)?;
    let sessions = state.sessions.clone();
    tokio::task::spawn_blocking(move || sessions.delete(&id)).await??;
    Ok(StatusCode::NO_CONTENT)
}

/// Run one trial (ask → observe → plan → execute → tell → commit) and return it once committed.
/// A trial a robot fault interrupted, or whose motion the safety check refused, is committed
/// as failed (`failure` says why) and its learner is not told. A trial whose robot measured no
/// reward is committed with `awaiting_reward` set; the learner is told the operator's reward
/// (`POST /api/sessions/{id}/trials/{n}/reward`).
#[utoipa::path(post, path = "/api/sessions/{id}/trials", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 201, body = TrialOut), (status = 404, body = ErrorBody),
              (status = 409, description = "A run is active, or a trial awaits the operator's reward", body = ErrorBody),
              (status = 500, description = "The trial could not run; nothing was committed", body = ErrorBody)))]
pub async fn run_trial(
    State(state): State<AppState>,
    Path(id): Path<String>,
    _: IgnoredBody,
) -> Result<(StatusCode, Json<TrialOut>), ApiError> {
    let id = SessionId::parse(&id)?;
    let session = state.sessions.get(&id)?;
    let trial = tokio::task::spawn_blocking(move || session.run_one()).await??;
    Ok((StatusCode::CREATED, Json(trial_out(&trial))))
}

/// A page of committed trials (summaries, no trajectories).
#[utoipa::path(get, path = "/api/sessions/{id}/trials", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"), TrialsQuery),
    responses((status = 200, body = TrialPage), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn list_trials(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<TrialsQuery>,
) -> Result<Json<TrialPage>, ApiError> {
    let id = SessionId::parse(&id)?;
    let offset = q.offset.unwrap_or(0);
    let limit = q.limit.unwrap_or(100);
    if !(1..=MAX_PAGE).contains(&limit) {
        return Err(ApiError::invalid(format!(
            "limit: {limit} is not between 1 and {MAX_PAGE}"
        )));
    }
    let session = state.sessions.get(&id)?;
    let (total, trials) = tokio::task::spawn_blocking(move || {
        let trials = session.trials(offset, limit)?;
        Ok::<_, crate::session::SessionError>((session.view().trials, trials))
    })
    .await??;
    Ok(Json(TrialPage {
        total,
        offset,
        limit,
        trials: trials.iter().map(trial_out).collect(),
    }))
}

/// One committed trial with its planned and executed trajectories.
#[utoipa::path(get, path = "/api/sessions/{id}/trials/{n}", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"),
           ("n" = u32, Path, description = "Trial number, from 1", minimum = 1)),
    responses((status = 200, body = TrialDetailOut), (status = 404, body = ErrorBody)))]
pub async fn get_trial(
    State(state): State<AppState>,
    Path((id, n)): Path<(String, String)>,
) -> Result<Json<TrialDetailOut>, ApiError> {
    let id = SessionId::parse(&id)?;
    let n = trial_number(&n)?;
    let session = state.sessions.get(&id)?;
    let (trial, trajectories) =
        tokio::task::spawn_blocking(move || session.trial_detail(n)).await??;
    Ok(Json(TrialDetailOut {
        trial: trial_out(&trial),
        trajectories,
    }))
}

/// Enter the operator's reward of a trial that awaits it (the robot measured none): the learner
/// is told, the trial is committed with the reward, and a run waiting for it continues.
#[utoipa::path(post, path = "/api/sessions/{id}/trials/{n}/reward", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"),
           ("n" = u32, Path, description = "Trial number, from 1", minimum = 1)),
    request_body = EnterRewardRequest,
    responses((status = 200, description = "The trial, completed", body = TrialOut),
              (status = 404, body = ErrorBody),
              (status = 409, description = "The trial does not await a reward (it has one, or it \
               failed); nothing changed", body = ErrorBody),
              (status = 422, description = "The reward is not in [0, 1]; nothing changed", body = ErrorBody)))]
pub async fn enter_reward(
    State(state): State<AppState>,
    Path((id, n)): Path<(String, String)>,
    ApiJson(req): ApiJson<EnterRewardRequest>,
) -> Result<Json<TrialOut>, ApiError> {
    let id = SessionId::parse(&id)?;
    let n = trial_number(&n)?;
    let session = state.sessions.get(&id)?;
    let trial = tokio::task::spawn_blocking(move || session.enter_reward(n, req.reward)).await??;
    Ok(Json(trial_out(&trial)))
}

/// Start a background run of trials on a thread of its own (one run per session at a time).
#[utoipa::path(post, path = "/api/sessions/{id}/runs", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    request_body = StartRunRequest,
    responses((status = 202, description = "Started", body = RunOut), (status = 404, body = ErrorBody),
              (status = 409, description = "A run is active already, or a trial awaits the operator's reward", body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn start_run(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(req): ApiJson<StartRunRequest>,
) -> Result<(StatusCode, Json<RunOut>), ApiError> {
    let id = SessionId::parse(&id)?;
    let session = state.sessions.get(&id)?;
    let run = tokio::task::spawn_blocking(move || session.start_run(req.trials)).await??;
    Ok((StatusCode::ACCEPTED, Json(run_out(&run))))
}

/// A run's progress.
#[utoipa::path(get, path = "/api/sessions/{id}/runs/{run}", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"), ("run" = String, Path, description = "Run id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 200, body = RunOut), (status = 404, body = ErrorBody)))]
pub async fn get_run(
    State(state): State<AppState>,
    Path((id, run)): Path<(String, String)>,
) -> Result<Json<RunOut>, ApiError> {
    let id = SessionId::parse(&id)?;
    let run = RunId::parse(&run)?;
    Ok(Json(run_out(&state.sessions.get(&id)?.run(&run)?)))
}

/// Stop a run after its current trial (an ended run is returned as it is).
#[utoipa::path(post, path = "/api/sessions/{id}/runs/{run}/stop", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"), ("run" = String, Path, description = "Run id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 200, body = RunOut), (status = 404, body = ErrorBody)))]
pub async fn stop_run(
    State(state): State<AppState>,
    Path((id, run)): Path<(String, String)>,
    _: IgnoredBody,
) -> Result<Json<RunOut>, ApiError> {
    let id = SessionId::parse(&id)?;
    let run = RunId::parse(&run)?;
    Ok(Json(run_out(&state.sessions.get(&id)?.stop_run(&run)?)))
}

/// One demonstrated grasp of an upload.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GraspIn {
    /// `[x, y, z, rx, ry, rz]` in the object frame (m, rad), inside the scene's grasp space.
    #[schema(min_items = 6, max_items = 6)]
    pub x: [f64; 6],
    /// Its reward in [0, 1]; leave it out to have the session run the grasp on its robot and
    /// tell the measured reward.
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub reward: Option<f64>,
}

/// JSON body of `POST /api/sessions/{id}/grasps`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UploadGraspsRequest {
    /// The grasps, at least one.
    #[schema(min_items = 1)]
    pub grasps: Vec<GraspIn>,
}

/// What an upload of grasps did.
#[derive(Debug, Serialize, ToSchema)]
pub struct GraspUploadOut {
    /// Grasps with rewards told to the learner as prior data.
    pub told: usize,
    /// The trials run for grasps without a reward (committed, marked `uploaded`).
    pub trials: Vec<TrialOut>,
    /// Indexes (in the upload) of grasps without a reward not run because the last trial
    /// awaits the operator's reward (a driver that measures none); enter it
    /// (`POST .../trials/{n}/reward`) and upload them again.
    pub not_run: Vec<usize>,
}

/// Upload demonstrated grasps that join the learner's data. JSON (`{"grasps": [{"x": [...],
/// "reward": r}]}`) or CSV (`text/csv`, the scene format: header `x,y,z,rx,ry,rz,reward`).
/// A grasp with a reward is told as prior data; a JSON grasp without one is run on the session's
/// robot first (a committed trial) and told its measured reward. Every grasp is checked before
/// anything changes. On a robot whose operator enters the rewards, the first such trial waits
/// for the reward and the grasps after it are listed in `not_run`.
#[utoipa::path(post, path = "/api/sessions/{id}/grasps", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    request_body(content(
        (UploadGraspsRequest = "application/json"),
        (String = "text/csv", example = "x,y,z,rx,ry,rz,reward\n0.01,0,0.1,0,0,0,0.25\n"))),
    responses((status = 200, body = GraspUploadOut), (status = 404, body = ErrorBody),
              (status = 409, description = "A run is active", body = ErrorBody),
              (status = 422, description = "A grasp outside the scene's grasp space, a reward \
               outside [0, 1], or a CSV that is not the scene format; nothing is told", body = ErrorBody)))]
pub async fn upload_grasps(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: axum::http::HeaderMap,
    ApiBytes(body): ApiBytes,
) -> Result<Json<GraspUploadOut>, ApiError> {
    let id = SessionId::parse(&id)?;
    let session = state.sessions.get(&id)?;
    let content_type = headers
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let csv = content_type.starts_with("text/csv");
    if !csv && !is_json(content_type) {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            format!("grasps come as `application/json` or `text/csv`, not {content_type:?}"),
        ));
    }
    let grasps: Vec<UploadedGrasp> = if csv {
        let text = std::str::from_utf8(&body)
            .map_err(|_| ApiError::bad_request("unreadable_body", "the CSV is not UTF-8"))?;
        parse_demonstrated_grasps(text)
            .map_err(|e| ApiError::invalid(format!("grasps CSV: {e}")))?
            .into_iter()
            .map(|g| UploadedGrasp {
                params: g.params,
                reward: Some(g.reward),
            })
            .collect()
    } else {
        let req: UploadGraspsRequest = serde_json::from_slice(&body)
            .map_err(|e| ApiError::bad_request("malformed_json", format!("grasps body: {e}")))?;
        req.grasps
            .into_iter()
            .map(|g| UploadedGrasp {
                params: g.x,
                reward: g.reward,
            })
            .collect()
    };
    if grasps.is_empty() {
        return Err(ApiError::invalid("grasps: at least one grasp is needed"));
    }
    let upload = tokio::task::spawn_blocking(move || session.add_grasps(&grasps)).await??;
    Ok(Json(GraspUploadOut {
        told: upload.told,
        trials: upload.trials.iter().map(trial_out).collect(),
        not_run: upload.not_run,
    }))
}

/// μ, σ and M of the session's learner on a 1-D or 2-D slice through the grasp space
/// (dimensions 0–5 are x, y, z, rx, ry, rz; default `0,1` through the best observation).
#[utoipa::path(get, path = "/api/sessions/{id}/merit", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"), MeritQuery),
    responses((status = 200, body = MeritSlice), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn merit(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<MeritQuery>,
) -> Result<Json<MeritSlice>, ApiError> {
    let id = SessionId::parse(&id)?;
    let learner = state.sessions.learner(&id)?;
    merit_slice(&state, learner, q).await
}

/// Query of `GET /api/sessions/{id}/ecvd`.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SessionEcvdQuery {
    /// The trial whose placement and sensor noise the cloud shows, from 1 up to the next trial
    /// to run (default: the last committed trial, 1 before any); a later one is not found.
    #[param(minimum = 1, maximum = 4294967295_u64)]
    pub trial: Option<u32>,
    /// Camera name, one of the scene's `cameras` (default: the scene's first camera); another
    /// is not found.
    pub camera: Option<String>,
    /// `json` (default), `ply` (binary little-endian) or `ply-ascii`.
    #[param(inline, value_type = Option<super::scenes::EcvdFormat>)]
    pub format: Option<String>,
}

/// The ECVD cloud a camera reports of the session's scene as placed in one of its trials
/// (seed = session seed · 10000 + trial), in the world frame: the same cloud and shape as
/// `GET /api/scenes/{name}/ecvd?seed=…`.
#[utoipa::path(get, path = "/api/sessions/{id}/ecvd", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"), SessionEcvdQuery),
    responses((status = 200, description = "The cloud as JSON, or as a PLY file with format=ply or ply-ascii",
               content((super::scenes::CloudOut = "application/json"), (super::scenes::PlyFile = "application/octet-stream"))),
              (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn get_ecvd(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<SessionEcvdQuery>,
) -> Result<Response, ApiError> {
    let id = SessionId::parse(&id)?;
    let format = super::scenes::ecvd_format(query.format.as_deref())?;
    let session = state.sessions.get(&id)?;
    let view = session.view();
    let next = view.trials.saturating_add(1);
    let n = query.trial.unwrap_or(view.trials.max(1));
    if n == 0 {
        return Err(ApiError::invalid("trial: trials count from 1"));
    }
    // A trial beyond the next one has no placement yet: like an unknown trial, not found.
    if n > next {
        return Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("trial: {n} is not between 1 and {next} (the next trial)"),
        ));
    }
    let seed = crate::session::trial_seed(view.seed, n);
    let cloud = tokio::task::spawn_blocking(move || {
        let scene = session.scene();
        let camera = match query.camera {
            Some(c) => c,
            None => scene.cameras()[0].name().to_owned(),
        };
        crate::perception::extract(scene, &camera, seed)
            .map_err(|e| super::scenes::camera_error(&camera, e))
    })
    .await??;
    super::scenes::cloud_response(&cloud, format, seed)
}

/// The session's events as a WebSocket of JSON text frames, each an object with a `type`:
/// `trial_started` {session, n, run}, `trial_finished` {session, trial: the trial summary},
/// `trial_awaiting_reward` {session, trial: the summary of a committed trial whose reward the
/// operator is to enter}, `trial_failed` {session, n, error}, `learner_updated` {session,
/// learner, observations, best_mean}, `run_progress` {session, run, completed, requested,
/// state, awaiting_reward}, `session_state` {session, state}. No trajectories. A client that falls 256 events behind, or takes over 5 s
/// to take one frame, is closed (code 1008); the session never waits for it.
#[utoipa::path(get, path = "/api/sessions/{id}/events", tag = "sessions",
    params(("id" = String, Path, description = "Session id", pattern = "^[A-Za-z0-9_-]{1,64}$"),
           ("Connection" = String, Header, description = "The WebSocket handshake (RFC 6455)", pattern = "^[Uu]pgrade$"),
           ("Upgrade" = String, Header, description = "The WebSocket handshake", pattern = "^websocket$"),
           ("Sec-WebSocket-Version" = String, Header, description = "The WebSocket handshake", pattern = "^13$"),
           ("Sec-WebSocket-Key" = String, Header, description = "The WebSocket handshake: 16 random bytes in base64", pattern = "^[A-Za-z0-9+/]{22}==$")),
    responses((status = 101, description = "Switching to the WebSocket protocol"),
              (status = 400, description = "Not a WebSocket handshake", body = ErrorBody),
              (status = 404, body = ErrorBody)))]
pub async fn events(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let id = SessionId::parse(&id)?;
    let receiver = state.sessions.get(&id)?.subscribe();
    let ws = ws.map_err(|r| ApiError::bad_request("not_a_websocket_upgrade", r.body_text()))?;
    Ok(ws.on_upgrade(move |socket| forward_events(socket, receiver)))
}

async fn forward_events(mut socket: WebSocket, mut events: broadcast::Receiver<SessionEvent>) {
    loop {
        tokio::select! {
            event = events.recv() => match event {
                Ok(event) => {
                    let text = serde_json::to_string(&event).expect("plain data serialises");
                    let sent = tokio::time::timeout(SEND_TIMEOUT, socket.send(Message::Text(text.into()))).await;
                    if !matches!(sent, Ok(Ok(()))) {
                        break;
                    }
                }
                Err(broadcast::error::RecvError::Lagged(missed)) => {
                    tracing::warn!(missed, "event client fell behind; closing it");
                    let _ = socket
                        .send(Message::Close(Some(CloseFrame {
                            code: axum::extract::ws::close_code::POLICY,
                            reason: format!("fell {missed} events behind").into(),
                        })))
                        .await;
                    break;
                }
                Err(broadcast::error::RecvError::Closed) => break,
            },
            incoming = socket.recv() => match incoming {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                Some(Ok(_)) => {}
            },
        }
    }
}

/// A trial number from its path segment; anything else names no trial (404).
fn trial_number(n: &str) -> Result<u32, ApiError> {
    n.parse().map_err(|_| {
        ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("trial {n:?} is not a trial number"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{send, test_app};
    use axum::http::StatusCode;

    #[tokio::test]
    async fn bad_session_requests_are_refused_by_name_and_change_nothing() {
        let (app, store) = test_app();
        for (body, field) in [
            (r#"{"scene": "no-such-scene"}"#, "scene"),
            (r#"{"scene": "wooden-box", "backend": "real"}"#, "backend"),
            (r#"{"scene": "wooden-box", "seeds": 2}"#, "seeds"),
            (
                r#"{"scene": "wooden-box", "learner": {"kernel_widths": [0.1]}}"#,
                "learner",
            ),
            (
                r#"{"scene": "wooden-box", "seed": 9223372036854775808}"#,
                "seed",
            ),
        ] {
            let (s, v) = send(&app, "POST", "/api/sessions", body).await;
            assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{body}: {v}");
            assert!(
                v["message"].as_str().unwrap().contains(field),
                "{body}: {v}"
            );
        }
        assert!(store.sessions().unwrap().is_empty());
        assert!(store.learners().unwrap().is_empty());
        let (s, v) = send(&app, "POST", "/api/sessions/nope/trials", "").await;
        assert_eq!(
            (s, v["error"].as_str()),
            (StatusCode::NOT_FOUND, Some("not_found"))
        );
    }

    #[tokio::test]
    async fn a_sessions_learner_is_an_ordinary_hosted_learner() {
        let (app, _) = test_app();
        let (s, session) = send(
            &app,
            "POST",
            "/api/sessions",
            r#"{"scene": "wooden-box", "seed": 4}"#,
        )
        .await;
        assert_eq!(s, StatusCode::CREATED, "{session}");
        let id = session["id"].as_str().unwrap();
        let learner = session["learner_id"].as_str().unwrap();
        let (s, l) = send(&app, "GET", &format!("/api/learners/{learner}"), "").await;
        assert_eq!(s, StatusCode::OK);
        assert_eq!(l["dim"], 6);
        assert!(l["observation_count"].as_u64().unwrap() > 0, "{l}");
        assert_eq!(l["hyperparameters"]["fit_widths"], true);
        let (s, v) = send(
            &app,
            "POST",
            &format!("/api/sessions/{id}/runs"),
            r#"{"trials": 0}"#,
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        let (s, v) = send(
            &app,
            "GET",
            &format!("/api/sessions/{id}/trials?limit=0"),
            "",
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        let (s, v) = send(&app, "GET", &format!("/api/sessions/{id}/trials"), "").await;
        assert_eq!((s, v["total"].as_u64()), (StatusCode::OK, Some(0)));
        let (s, _) = send(&app, "GET", &format!("/api/sessions/{id}/trials/1"), "").await;
        assert_eq!(s, StatusCode::NOT_FOUND);
        let (s, _) = send(&app, "GET", &format!("/api/sessions/{id}/runs/nope"), "").await;
        assert_eq!(s, StatusCode::NOT_FOUND);
        let (s, m) = send(
            &app,
            "GET",
            &format!("/api/sessions/{id}/merit?dims=3,5&resolution=4"),
            "",
        )
        .await;
        assert_eq!(s, StatusCode::OK, "{m}");
        assert_eq!(
            (m["dims"].clone(), m["merit"].as_array().unwrap().len()),
            (serde_json::json!([3, 5]), 16)
        );
        let (s, m) = send(&app, "GET", &format!("/api/sessions/{id}/merit?dims=6"), "").await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{m}");
        let before = l["observation_count"].as_u64().unwrap();
        let grasps = format!("/api/sessions/{id}/grasps");
        let (s, v) = send(&app, "POST", &grasps, r#"{"grasps": [{"x": [0, 0, 0.1, 0, 0, 0], "reward": 0.5}, {"x": [9, 0, 0.1, 0, 0, 0], "reward": 0.5}]}"#).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        assert!(v["message"].as_str().unwrap().contains("grasps[1]"), "{v}");
        let (s, v) = send(
            &app,
            "POST",
            &grasps,
            r#"{"grasps": [{"x": [0, 0, 0.1, 0, 0, 0], "reward": 1.5}]}"#,
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        let (_, l) = send(&app, "GET", &format!("/api/learners/{learner}"), "").await;
        assert_eq!(
            l["observation_count"].as_u64().unwrap(),
            before,
            "refused uploads change nothing"
        );
        let (s, v) = send(
            &app,
            "POST",
            &grasps,
            r#"{"grasps": [{"x": [0, 0, 0.1, 0, 0, 0], "reward": 0.5}]}"#,
        )
        .await;
        assert_eq!((s, v["told"].as_u64()), (StatusCode::OK, Some(1)), "{v}");
        let mut csv = super::super::test_support::request(
            "POST",
            &grasps,
            "x,y,z,rx,ry,rz,reward\n0.01,0,0.1,0,0,0,0.25\n",
        );
        csv.headers_mut()
            .insert("content-type", "text/csv".parse().unwrap());
        let (s, v) = super::super::test_support::call(&app, csv).await;
        assert_eq!((s, v["told"].as_u64()), (StatusCode::OK, Some(1)), "{v}");
        let (_, l) = send(&app, "GET", &format!("/api/learners/{learner}"), "").await;
        assert_eq!(l["observation_count"].as_u64().unwrap(), before + 2);
        assert_eq!(l["observations"][before as usize + 1]["source"], "prior");
        let (s, _) = send(&app, "DELETE", &format!("/api/sessions/{id}"), "").await;
        assert_eq!(s, StatusCode::NO_CONTENT);
        let (s, _) = send(&app, "GET", &format!("/api/learners/{learner}"), "").await;
        assert_eq!(
            s,
            StatusCode::NOT_FOUND,
            "the session's learner went with it"
        );
    }
}
