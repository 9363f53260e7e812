//! The demonstration routes: upload a recorded grasp (CSV, JSON or C3D), list, inspect.

use super::AppState;
use super::error::{ApiError, ErrorBody};
use crate::lab::{DemonstrationId, DemonstrationLabError, DemonstrationView};
use crate::motion::{BarrettHand, reproduce};
use axum::Json;
use axum::extract::multipart::MultipartRejection;
use axum::extract::{Multipart, Path, State};
use axum::http::StatusCode;
use serde::Serialize;
use utoipa::ToSchema;

impl From<DemonstrationLabError> for ApiError {
    fn from(e: DemonstrationLabError) -> Self {
        match e {
            DemonstrationLabError::NotFound(_) => {
                Self::new(StatusCode::NOT_FOUND, "not_found", e.to_string())
            }
            DemonstrationLabError::UnknownFormat(_) => Self::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported_format",
                e.to_string(),
            ),
            DemonstrationLabError::BadFile(_) | DemonstrationLabError::Motion(_) => Self::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_demonstration",
                e.to_string(),
            ),
            DemonstrationLabError::Store(inner) => Self::internal(&inner),
        }
    }
}

/// The multipart form of an upload: one part, `file`.
#[derive(ToSchema, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
pub struct DemonstrationUpload {
    /// The demonstration file; its name's extension (.csv, .json, .c3d) gives the format.
    #[schema(value_type = String, format = Binary)]
    file: Vec<u8>,
}

/// Root-mean-square error of the learned skill on its own demonstration.
#[derive(Debug, Serialize, ToSchema)]
pub struct FitOut {
    /// Hand position RMSE, m.
    pub position_rmse: f64,
    /// Hand orientation RMSE, rad.
    pub orientation_rmse: f64,
    /// Finger angle RMSE, rad.
    pub finger_rmse: f64,
}

/// A stored demonstration and its fit.
#[derive(Debug, Serialize, ToSchema)]
pub struct DemonstrationSummary {
    /// The demonstration's id (use it in `POST /api/motions/plan`).
    pub id: String,
    /// Upload time (RFC 3339 UTC).
    pub created_at: String,
    /// The uploaded file's name.
    pub file_name: String,
    /// `csv`, `json` or `c3d`.
    pub format: String,
    /// Number of samples.
    pub samples: usize,
    /// Duration τ of the demonstration, s.
    pub duration: f64,
    /// Number of finger channels.
    pub fingers: usize,
    /// How well the learned DMPs reproduce it.
    pub fit: FitOut,
}

/// The learned DMP weights.
#[derive(Debug, Serialize, ToSchema)]
pub struct DmpOut {
    /// Spring gain α_z.
    pub alpha_z: f64,
    /// Spring ratio β_z.
    pub beta_z: f64,
    /// Phase decay α_x (τ ẋ = −α_x x, τ = duration).
    pub alpha_x: f64,
    /// Number of basis functions M.
    pub basis_count: usize,
    /// Reaching weights along x_p (approach), y_p, z_p of the task frame.
    pub reach_weights: Vec<Vec<f64>>,
    /// Orientation weights per task axis.
    pub orientation_weights: Vec<Vec<f64>>,
    /// Weights per finger.
    pub finger_weights: Vec<Vec<f64>>,
}

/// A trajectory: hand poses in the world frame and finger angles, with time stamps.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrajectoryOut {
    /// Time stamps, s.
    pub times: Vec<f64>,
    /// Hand positions, m, world frame.
    pub positions: Vec<[f64; 3]>,
    /// Hand orientations world_from_hand as `[w, x, y, z]`.
    pub orientations: Vec<[f64; 4]>,
    /// Proximal angle of every finger, rad.
    pub fingers: Vec<Vec<f64>>,
}

/// A demonstration with its weights and reproduced trajectory.
#[derive(Debug, Serialize, ToSchema)]
pub struct DemonstrationDetail {
    /// Id, file and fit.
    #[serde(flatten)]
    pub summary: DemonstrationSummary,
    /// The learned weights.
    pub dmp: DmpOut,
    /// The skill run from the demonstrated start to the demonstrated goal, every 10 ms.
    pub reproduced: TrajectoryOut,
}

/// The time between samples of trajectories sent to clients, s.
pub(super) const SAMPLE_INTERVAL: f64 = 0.01;

/// A plan's samples every [`SAMPLE_INTERVAL`] (plus the last one).
pub(super) fn trajectory(plan: &crate::motion::Plan) -> TrajectoryOut {
    let dt = if plan.times.len() > 1 {
        plan.times[1] - plan.times[0]
    } else {
        SAMPLE_INTERVAL
    };
    let every = ((SAMPLE_INTERVAL / dt).round() as usize).max(1);
    let last = plan.times.len().saturating_sub(1);
    let keep: Vec<usize> = (0..plan.times.len())
        .filter(|k| k % every == 0 || *k == last)
        .collect();
    TrajectoryOut {
        times: keep.iter().map(|&k| plan.times[k]).collect(),
        positions: keep
            .iter()
            .map(|&k| plan.world_from_hand[k].translation.vector.into())
            .collect(),
        orientations: keep
            .iter()
            .map(|&k| {
                let q = plan.world_from_hand[k].rotation;
                [q.w, q.i, q.j, q.k]
            })
            .collect(),
        fingers: keep
            .iter()
            .map(|&k| plan.finger_angles[k].clone())
            .collect(),
    }
}

fn summary(v: &DemonstrationView) -> DemonstrationSummary {
    DemonstrationSummary {
        id: v.record.id.clone(),
        created_at: v.record.created_at.clone(),
        file_name: v.record.file_name.clone(),
        format: v.record.format.clone(),
        samples: v.demonstration.len(),
        duration: v.demonstration.duration(),
        fingers: v.demonstration.finger_count(),
        fit: FitOut {
            position_rmse: v.fit.position_rmse,
            orientation_rmse: v.fit.orientation_rmse,
            finger_rmse: v.fit.finger_rmse,
        },
    }
}

/// Upload a demonstration: the file is parsed, a skill learned and the file stored; a broken
/// file is refused with the line, column and field at fault, and nothing is stored.
#[utoipa::path(post, path = "/api/demonstrations", tag = "motion",
    request_body(content = DemonstrationUpload, content_type = "multipart/form-data"),
    responses((status = 201, description = "Stored and learned", body = DemonstrationSummary),
              (status = 400, description = "No file part, or a form that cannot be read", body = ErrorBody),
              (status = 415, description = "Not a multipart form, or a file type other than .csv, .json, .c3d", body = ErrorBody),
              (status = 422, description = "The file is broken (names line, column, field)", body = ErrorBody)))]
pub async fn upload_demonstration(
    State(state): State<AppState>,
    headers: axum::http::HeaderMap,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<(StatusCode, Json<DemonstrationSummary>), ApiError> {
    let mut multipart = multipart.map_err(|r| {
        let form = headers
            .get(axum::http::header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.starts_with("multipart/form-data"));
        // A form without its boundary is malformed; anything else is another media type.
        let status = if form {
            StatusCode::BAD_REQUEST
        } else {
            StatusCode::UNSUPPORTED_MEDIA_TYPE
        };
        ApiError::new(status, "not_multipart", r.body_text())
    })?;
    let mut file = None;
    while let Some(field) = multipart.next_field().await.map_err(multipart_error)? {
        if field.name() == Some("file") {
            let name = field.file_name().unwrap_or("").to_owned();
            let bytes = field.bytes().await.map_err(multipart_error)?;
            file = Some((name, bytes.to_vec()));
        }
    }
    let (name, bytes) = file.ok_or_else(|| {
        ApiError::bad_request("missing_file", "the form has no part named `file`")
    })?;
    let demos = state.demonstrations.clone();
    let (_, view) = tokio::task::spawn_blocking(move || demos.upload(&name, bytes)).await??;
    Ok((StatusCode::CREATED, Json(summary(&view))))
}

/// A part that cannot be read: cut off at the body limit (413 naming it) or malformed (400).
fn multipart_error(e: axum::extract::multipart::MultipartError) -> ApiError {
    match e.status() {
        StatusCode::PAYLOAD_TOO_LARGE => super::json::too_large(),
        _ => ApiError::bad_request("unreadable_body", e.body_text()),
    }
}

/// Every demonstration, oldest first.
#[utoipa::path(get, path = "/api/demonstrations", tag = "motion",
    responses((status = 200, body = Vec<DemonstrationSummary>)))]
pub async fn list_demonstrations(State(state): State<AppState>) -> Json<Vec<DemonstrationSummary>> {
    Json(state.demonstrations.list().iter().map(summary).collect())
}

/// One demonstration with its DMP weights and reproduced trajectory.
#[utoipa::path(get, path = "/api/demonstrations/{id}", tag = "motion",
    params(("id" = String, Path, description = "Demonstration id", pattern = "^[A-Za-z0-9_-]{1,64}$")),
    responses((status = 200, body = DemonstrationDetail), (status = 404, body = ErrorBody)))]
pub async fn get_demonstration(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<DemonstrationDetail>, ApiError> {
    let view = state.demonstrations.view(&DemonstrationId::parse(&id)?)?;
    let skill = view.skill.clone();
    let plan = tokio::task::spawn_blocking(move || reproduce(&skill, &BarrettHand::default()))
        .await?
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    let s = &view.skill;
    let p = s.params();
    Ok(Json(DemonstrationDetail {
        summary: summary(&view),
        dmp: DmpOut {
            alpha_z: p.alpha_z,
            beta_z: p.beta_z,
            alpha_x: p.alpha_x,
            basis_count: p.basis_count,
            reach_weights: s
                .reach_in_task()
                .iter()
                .map(|d| d.weights().to_vec())
                .collect(),
            orientation_weights: s.orientation().weights().to_vec(),
            finger_weights: s.fingers().iter().map(|d| d.weights().to_vec()).collect(),
        },
        reproduced: trajectory(&plan),
    }))
}
