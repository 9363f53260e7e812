//! The learner routes: create, list, inspect, ask, tell, merit landscape, delete.

use super::AppState;
use super::error::{ApiError, ErrorBody};
use super::json::{ApiJson, ApiQuery, OptionalJson, is_decimal, is_index, strict_list};
use crate::lab::{CreateLearner, LearnerId, LearnerView};
use crate::learner::{Landscape, Observation, Suggestion};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Most candidates listed in an ask answer.
const MAX_CANDIDATES: usize = 10;

/// Body of `POST /api/learners`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateLearnerRequest {
    /// One `[lo, hi]` per dimension, lo < hi.
    #[schema(schema_with = super::openapi::bounds_schema)]
    pub bounds: Vec<[f64; 2]>,
    /// Prior standard deviation σ_a of the reward, in [1e-6, 1e6] (default 0.75).
    #[schema(minimum = 1e-6, maximum = 1e6)]
    pub signal_std: Option<f64>,
    /// Observation noise standard deviation σ_s, in [1e-4, 1e6] (default 0.1).
    #[schema(minimum = 1e-4, maximum = 1e6)]
    pub noise_std: Option<f64>,
    /// Kernel width per dimension, in that dimension's units, each in [1e-9, 1e9]; as many as
    /// `bounds` has (default 15 % of each range).
    #[schema(schema_with = super::openapi::kernel_widths_schema)]
    pub kernel_widths: Option<Vec<f64>>,
    /// Prior observations, e.g. demonstrated grasps with their rewards.
    pub initial: Option<Vec<ObservationIn>>,
    /// Fit the kernel widths by maximum marginal likelihood (default false): to `initial` at
    /// creation, then to all observations after every tell up to 128 of them and once more at
    /// 256 (each fit is committed with the observation that triggered it; a tell that refits
    /// takes about 0.1 s at 100 observations and 1.4 s at 256).
    pub fit_widths: Option<bool>,
}

/// An observation sent by a client.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObservationIn {
    /// The action, one value per dimension, inside the bounds.
    #[schema(min_items = 1)]
    pub x: Vec<f64>,
    /// The reward, in [0, 1].
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub reward: f64,
}

/// Body of `POST /api/learners/{id}/ask`: currently no options (send `{}` or nothing).
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AskRequest {}

/// The learner's hyperparameters.
#[derive(Debug, Serialize, ToSchema)]
pub struct Hyperparameters {
    /// σ_a.
    pub signal_std: f64,
    /// σ_s.
    pub noise_std: f64,
    /// Kernel widths in use (fitted ones when `fit_widths`).
    pub kernel_widths: Vec<f64>,
    /// Whether the widths are fitted to the data (`kernel_widths` is then the latest fit).
    pub fit_widths: bool,
}

/// The best observation so far (highest posterior mean).
#[derive(Debug, Serialize, ToSchema)]
pub struct Best {
    /// Sequence number of the observation.
    pub seq: i64,
    /// The action.
    pub x: Vec<f64>,
    /// Its observed reward.
    pub reward: f64,
    /// The model's expected reward there.
    pub mean: f64,
}

/// A stored observation.
#[derive(Debug, Serialize, ToSchema)]
pub struct ObservationOut {
    /// Sequence number, from 0.
    pub seq: i64,
    /// The action.
    pub x: Vec<f64>,
    /// The reward.
    pub reward: f64,
    /// `prior` (given at creation) or `trial` (told).
    pub source: String,
    /// When it was stored (RFC 3339 UTC).
    pub created_at: String,
}

/// A learner's settings and state.
#[derive(Debug, Serialize, ToSchema)]
pub struct LearnerSummary {
    /// The learner's id.
    pub id: String,
    /// Creation time (RFC 3339 UTC).
    pub created_at: String,
    /// Number of dimensions.
    pub dim: usize,
    /// Action bounds.
    pub bounds: Vec<[f64; 2]>,
    /// GP hyperparameters.
    pub hyperparameters: Hyperparameters,
    /// Number of observations (prior and told).
    pub observation_count: usize,
    /// The best observation, if any.
    pub best: Option<Best>,
}

/// A learner with all its observations.
#[derive(Debug, Serialize, ToSchema)]
pub struct LearnerDetail {
    /// Settings and state.
    #[serde(flatten)]
    pub summary: LearnerSummary,
    /// Every observation, in order.
    pub observations: Vec<ObservationOut>,
}

/// A local maximum of the merit.
#[derive(Debug, Serialize, ToSchema)]
pub struct Candidate {
    /// Where.
    pub x: Vec<f64>,
    /// μ there.
    pub mean: f64,
    /// σ there.
    pub std: f64,
    /// μ + σ there.
    pub merit: f64,
    /// Number of starts whose ascent ended here.
    pub starts: usize,
}

/// The answer to ask.
#[derive(Debug, Serialize, ToSchema)]
pub struct AskResponse {
    /// The action to try next.
    pub x: Vec<f64>,
    /// Expected reward μ(x).
    pub mean: f64,
    /// Latent standard deviation σ(x) of the expected reward.
    pub std: f64,
    /// Merit μ + σ.
    pub merit: f64,
    /// μ / M.
    pub exploitation: f64,
    /// Number of distinct local maxima found.
    pub maxima: usize,
    /// The paper's criterion: μ(x) exceeds the merit of every other maximum.
    pub converged: bool,
    /// The best maxima (at most 10), best first.
    pub candidates: Vec<Candidate>,
    /// Number of observations the answer is based on.
    pub observation_count: usize,
    /// Time the search took, in milliseconds.
    pub elapsed_ms: f64,
}

/// Body of `POST /api/learners/{id}/tell`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TellRequest {
    /// The action tried, one value per dimension, inside the bounds.
    #[schema(min_items = 1)]
    pub x: Vec<f64>,
    /// Its reward, in [0, 1].
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub reward: f64,
}

/// Query of the merit landscape.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct MeritQuery {
    /// One or two different comma-separated dimension indices below the learner's dimension
    /// (default `0,1`, or `0` in 1-D).
    #[param(pattern = "^[0-9]{1,4}(,[0-9]{1,4})?$")]
    pub dims: Option<String>,
    /// Grid points per axis, 2 to 256 (default 64).
    #[param(minimum = 2, maximum = 256)]
    pub resolution: Option<usize>,
    /// Comma-separated point the slice goes through, one number per dimension, inside the
    /// bounds (default: the best observation).
    #[param(
        pattern = "^-?[0-9]+(\\.[0-9]+)?([eE][-+]?[0-9]+)?(,-?[0-9]+(\\.[0-9]+)?([eE][-+]?[0-9]+)?)*$"
    )]
    pub at: Option<String>,
}

/// The merit landscape on a slice.
#[derive(Debug, Serialize, ToSchema)]
pub struct MeritSlice {
    /// Dimensions varied.
    pub dims: Vec<usize>,
    /// Point the slice goes through.
    pub at: Vec<f64>,
    /// Grid coordinates per varied dimension.
    pub axes: Vec<Vec<f64>>,
    /// μ, row-major with the first dimension fastest.
    pub mean: Vec<f64>,
    /// σ, same layout.
    pub std: Vec<f64>,
    /// M = μ + σ, same layout.
    pub merit: Vec<f64>,
}

impl From<Landscape> for MeritSlice {
    fn from(l: Landscape) -> Self {
        Self {
            dims: l.dims,
            at: l.at,
            axes: l.axes,
            mean: l.mean,
            std: l.std,
            merit: l.merit,
        }
    }
}

fn summary(v: &LearnerView) -> LearnerSummary {
    let r = &v.record;
    LearnerSummary {
        id: r.id.clone(),
        created_at: r.created_at.clone(),
        dim: r.bounds.dim(),
        bounds: r.bounds.intervals().to_vec(),
        hyperparameters: Hyperparameters {
            signal_std: r.params.signal_std,
            noise_std: r.params.noise_std,
            kernel_widths: r.params.kernel_widths.clone(),
            fit_widths: r.fit_widths,
        },
        observation_count: v.observations.len(),
        best: v.best.map(|(i, mean)| {
            let o = &v.observations[i];
            Best {
                seq: o.seq,
                x: o.x.clone(),
                reward: o.reward,
                mean,
            }
        }),
    }
}

fn detail(v: &LearnerView) -> LearnerDetail {
    LearnerDetail {
        summary: summary(v),
        observations: v
            .observations
            .iter()
            .map(|o| ObservationOut {
                seq: o.seq,
                x: o.x.clone(),
                reward: o.reward,
                source: match o.source {
                    crate::store::ObservationSource::Prior => "prior".into(),
                    crate::store::ObservationSource::Trial => "trial".into(),
                },
                created_at: o.created_at.clone(),
            })
            .collect(),
    }
}

fn ask_response(s: Suggestion, observation_count: usize, elapsed_ms: f64) -> AskResponse {
    AskResponse {
        candidates: s
            .candidates
            .iter()
            .take(MAX_CANDIDATES)
            .map(|m| Candidate {
                x: m.x.clone(),
                mean: m.mean,
                std: m.std,
                merit: m.merit,
                starts: m.starts,
            })
            .collect(),
        x: s.x,
        mean: s.mean,
        std: s.std,
        merit: s.merit,
        exploitation: s.exploitation,
        maxima: s.maxima,
        converged: s.converged,
        observation_count,
        elapsed_ms,
    }
}

/// The numbers of a comma-separated query list whose items all pass `item` (which admits only
/// what `T` parses).
fn parse_list<T: std::str::FromStr>(
    field: &str,
    text: &str,
    item: fn(&str) -> bool,
    what: &str,
) -> Result<Vec<T>, ApiError> {
    strict_list(field, text, item, what)?
        .into_iter()
        .map(|p| {
            p.parse::<T>().map_err(|_| {
                ApiError::bad_request("invalid_query", format!("{field}: {p:?} is not {what}"))
            })
        })
        .collect()
}

/// Create a learner.
#[utoipa::path(post, path = "/api/learners", tag = "learners", request_body = CreateLearnerRequest,
    responses((status = 201, description = "Created", body = LearnerSummary),
              (status = 400, description = "Unreadable body", body = ErrorBody),
              (status = 422, description = "A value is not acceptable (also: lo < hi in every \
               bound, `kernel_widths` and every `initial` x as long as `bounds`, every x inside \
               the bounds); nothing is stored", body = ErrorBody)))]
pub async fn create_learner(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<CreateLearnerRequest>,
) -> Result<(StatusCode, Json<LearnerSummary>), ApiError> {
    let spec = CreateLearner {
        bounds: req.bounds,
        signal_std: req.signal_std,
        noise_std: req.noise_std,
        kernel_widths: req.kernel_widths,
        initial: req
            .initial
            .unwrap_or_default()
            .into_iter()
            .map(|o| Observation {
                x: o.x,
                reward: o.reward,
            })
            .collect(),
        fit_widths: req.fit_widths.unwrap_or(false),
    };
    let learners = state.learners.clone();
    let (id, view) = tokio::task::spawn_blocking(move || learners.create(spec)).await??;
    tracing::info!(learner = %id, dim = view.record.bounds.dim(), "learner created");
    Ok((StatusCode::CREATED, Json(summary(&view))))
}

/// List the learners.
#[utoipa::path(get, path = "/api/learners", tag = "learners",
    responses((status = 200, description = "Every learner, oldest first", body = Vec<LearnerSummary>)))]
pub async fn list_learners(State(state): State<AppState>) -> Json<Vec<LearnerSummary>> {
    Json(state.learners.list().iter().map(summary).collect())
}

/// One learner with its observations.
#[utoipa::path(get, path = "/api/learners/{id}", tag = "learners",
    params(("id" = String, Path, description = "Learner id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 200, body = LearnerDetail), (status = 404, body = ErrorBody)))]
pub async fn get_learner(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<LearnerDetail>, ApiError> {
    let id = LearnerId::parse(&id)?;
    Ok(Json(detail(&state.learners.view(&id)?)))
}

/// Delete a learner and its observations.
#[utoipa::path(delete, path = "/api/learners/{id}", tag = "learners",
    params(("id" = String, Path, description = "Learner id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody)))]
pub async fn delete_learner(
    State(state): State<AppState>,
    Path(id): Path<String>,
    _: super::json::IgnoredBody,
) -> Result<StatusCode, ApiError> {
    let id = LearnerId::parse(&id)?;
    let learners = state.learners.clone();
    tokio::task::spawn_blocking(move || learners.delete(&id)).await??;
    Ok(StatusCode::NO_CONTENT)
}

/// Ask for the next action: the best local maximum of μ + σ.
#[utoipa::path(post, path = "/api/learners/{id}/ask", tag = "learners",
    params(("id" = String, Path, description = "Learner id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    request_body(content = AskRequest, description = "Optional: `{}` or no body at all"),
    responses((status = 200, body = AskResponse), (status = 404, body = ErrorBody)))]
pub async fn ask(
    State(state): State<AppState>,
    Path(id): Path<String>,
    OptionalJson(_options): OptionalJson<AskRequest>,
) -> Result<Json<AskResponse>, ApiError> {
    let id = LearnerId::parse(&id)?;
    let learners = state.learners.clone();
    let (s, n, ms) = tokio::task::spawn_blocking(move || {
        let t0 = std::time::Instant::now();
        let s = learners.ask(&id)?;
        let n = learners.view(&id)?.observations.len();
        Ok::<_, crate::lab::LabError>((s, n, t0.elapsed().as_secs_f64() * 1e3))
    })
    .await??;
    Ok(Json(ask_response(s, n, ms)))
}

/// Tell the reward of a tried action. The observation is committed before the answer.
#[utoipa::path(post, path = "/api/learners/{id}/tell", tag = "learners",
    params(("id" = String, Path, description = "Learner id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    request_body = TellRequest,
    responses((status = 200, body = LearnerSummary), (status = 404, body = ErrorBody),
              (status = 422, description = "x has another length than the bounds or lies outside \
               them, or the reward is outside [0, 1]; nothing is stored", body = ErrorBody)))]
pub async fn tell(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(req): ApiJson<TellRequest>,
) -> Result<Json<LearnerSummary>, ApiError> {
    let id = LearnerId::parse(&id)?;
    let learners = state.learners.clone();
    let view =
        tokio::task::spawn_blocking(move || learners.tell(&id, &req.x, req.reward)).await??;
    Ok(Json(summary(&view)))
}

/// μ, σ and M on a 1-D or 2-D slice, for plotting the merit landscape.
#[utoipa::path(get, path = "/api/learners/{id}/merit", tag = "learners",
    params(("id" = String, Path, description = "Learner id", pattern = "^[A-Za-z0-9_-]{1,64}$"), MeritQuery),
    responses((status = 200, body = MeritSlice), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn merit(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<MeritQuery>,
) -> Result<Json<MeritSlice>, ApiError> {
    let id = LearnerId::parse(&id)?;
    merit_slice(&state, id, q).await
}

/// The merit slice of learner `id` for query `q` (the learner and the session routes share it).
pub(super) async fn merit_slice(
    state: &AppState,
    id: LearnerId,
    q: MeritQuery,
) -> Result<Json<MeritSlice>, ApiError> {
    let dim = state.learners.view(&id)?.record.bounds.dim();
    let dims = match &q.dims {
        Some(text) => parse_list::<usize>("dims", text, is_index, "a dimension index")?,
        None if dim == 1 => vec![0],
        None => vec![0, 1],
    };
    let at =
        q.at.as_deref()
            .map(|t| parse_list::<f64>("at", t, is_decimal, "a decimal number"))
            .transpose()?;
    let resolution = q.resolution.unwrap_or(64);
    let learners = state.learners.clone();
    let slice = tokio::task::spawn_blocking(move || learners.landscape(&id, &dims, resolution, at))
        .await??;
    Ok(Json(slice.into()))
}
